"""Morph configs: one typed model that holds every default and every rule, validated at load.

A config ``configs/NAME.yaml``::

    name: cloud                      # a plain identifier; outputs go to OUTPUT/NAME/
    keyframes:                       # two or more IFS: a file (relative to the config's
      - ifs/cloud-cumulus.yaml       #   folder, then to configs/), an inline IFS mapping,
      - {ifs: ifs/cloud-stratus.yaml, hold: 12}   # or either with its own hold
      - ifs/cloud-puffs.yaml
    loop: false                      # true: and back to the first, to play on repeat
    hold: 1                          # frames each keyframe is shown (frames counts them)
    fit: false                       # true: every keyframe scaled to a unit box on y = 0
    quality: draft                   # draft | final (full HD, antialiased, blurred; its own
                                     #   folder OUTPUT/NAME-final/)
    correspondence: auto             # auto | geometric | [j_0, j_1, ...] (map k of a keyframe
                                     #   becomes map j_k of the next), or a list of those,
                                     #   one per segment
    extra_turns: 0                   # whole turns added to every rotation (2-D)
    frames: 96
    fps: 24
    seed: 1
    style: cloud                     # cloud | tree | points | density (flame-style, no POV-Ray)
    points: {count: 30000}
    locus: {resolution: 64, tolerance: 0.005}
    path: {mode: connected, ease: true, route: roomy, pacing: shape}
    motion_blur: {samples: 1, shutter: 0.5}   # sub-frames per frame (1: none), open fraction
    render: {width: 480, height: 270, quality: 9, antialias: 0, threads: 1, workers: 0,
             retries: 3, executor: local, address: null}   # executor: local | dask
    cluster: {queue: null, cores: 2, memory: 4GB, walltime: "01:00:00", jobs: 4}  # SLURM
    movie: {crf: 18, contact_columns: 6}

Each section is a frozen dataclass below; each field's default and rule sit together in its
``setting(...)``, and nothing else in the package repeats them (the command line's flags check
their values with :func:`check_setting`).  Every rule is checked when the file is loaded; an
error names the file, the key path and the rule (``configs/cloud.yaml: render.width: must be
an even integer >= 16 and <= 16384, got 641``).  A loaded config is read as attributes:
``config.render.width``, ``config.frames``; ``config.keyframes`` are the loaded IFS.
``initial: A`` with ``final: B`` is the same film as ``keyframes: [A, B]``.
"""

from __future__ import annotations

import dataclasses
import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..maths.connectivity import DEFAULT_TOLERANCE
from ..maths.ifs import IFS
from ..maths.pacing import PACINGS
from ..maths.path import ROUTES
from ..maths.sequence import fitted, segment_ends
from .checkout import CONFIG_DIR
from .errors import InputError, key_label, kind_of
from .ifs_file import NAME_PATTERN, ifs_to_document, load_ifs, load_yaml, parse_ifs

__all__ = [
    "STYLES",
    "Settings",
    "RenderSettings",
    "MorphConfig",
    "load_config",
    "resolve_config_path",
    "check_setting",
]

STYLES = ("cloud", "tree", "points", "density")
SCHEDULER_ADDRESS = r"(tcp|tls|inproc|ucx)://\S+"

Rule = Callable[[Any], "str | None"]


# --- rules: each returns None when a value is fine, else the rule it breaks ----------------

def _integer(low: int, high: int | None = None, *, even: bool = False) -> Rule:
    kind = "an even integer" if even else "an integer"
    rule = f"must be {kind} >= {low}" + (f" and <= {high}" if high is not None else "")

    def check(value: Any) -> str | None:
        if isinstance(value, bool) or not isinstance(value, int):
            return rule
        if value < low or (high is not None and value > high) or (even and value % 2):
            return rule
        return None
    return check


def _real(low: float, high: float, *, open_low: bool = False) -> Rule:
    rule = f"must be a number {'>' if open_low else '>='} {low} and <= {high}"

    def check(value: Any) -> str | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return rule
        if not (value > low if open_low else value >= low) or not value <= high:
            return rule
        return None
    return check


def _choice(*options: str) -> Rule:
    def check(value: Any) -> str | None:
        return None if value in options else f"must be one of {', '.join(options)}"
    return check


def _boolean(value: Any) -> str | None:
    return None if isinstance(value, bool) else "must be true or false"


def _identifier(value: Any) -> str | None:
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value) or "." in value:
        return "must be a plain identifier (letters, digits, _ and -)"
    return None


def _optional_string(value: Any) -> str | None:
    return None if value is None or isinstance(value, str) else "must be a string"


def _ifs_reference(value: Any) -> str | None:
    if isinstance(value, (str, dict)):
        return None
    return "must be a path to an IFS file or an inline IFS mapping"


def _optional_ifs_reference(value: Any) -> str | None:
    return None if value is None else _ifs_reference(value)


def _keyframes(value: Any) -> str | None:
    rule = ("must be a list of two or more IFS (a file, an inline IFS mapping, or "
            "{ifs: ..., hold: N})")
    if value is None:
        return None
    if not isinstance(value, list) or len(value) < 2:
        return rule
    for entry in value:
        if isinstance(entry, dict) and "ifs" in entry:
            if set(entry) - {"ifs", "hold"} or _ifs_reference(entry["ifs"]):
                return rule
            if "hold" in entry and _integer(1, 100000)(entry["hold"]):
                return rule
        elif _ifs_reference(entry):
            return rule
    return None


CORRESPONDENCE_MODES = ("auto", "geometric")


def _map_list(value: Any) -> bool:
    return (isinstance(value, list) and bool(value)
            and all(isinstance(j, int) and not isinstance(j, bool) and j >= 0 for j in value))


def _correspondence(value: Any) -> str | None:
    rule = ("must be auto, geometric or a list of map indices [j_0, j_1, ...] (integers "
            ">= 0), or a list of those with one per segment")
    if value in CORRESPONDENCE_MODES or _map_list(value):
        return None
    if (isinstance(value, list) and value
            and all(v in CORRESPONDENCE_MODES or _map_list(v) for v in value)):
        return None
    return rule


def _pattern(regex: str, rule: str, *, optional: bool = False) -> Rule:
    compiled = re.compile(regex)

    def check(value: Any) -> str | None:
        if optional and value is None:
            return None
        if not isinstance(value, str) or not compiled.fullmatch(value):
            return rule
        return None
    return check


_REQUIRED: Any = object()

QUALITIES = ("draft", "final")
# What `quality: final` (or `--quality final`, `make movie QUALITY=final`) sets wherever the
# config does not set the key itself: full HD with antialiasing, points enough that a
# full-size frame shows no grain, and motion blur.  Per style where styles differ.
POINTS = {"draft": {"cloud": 60_000, "tree": 30_000, "points": 30_000, "density": 5_000},
          "final": {"cloud": 600_000, "tree": 240_000, "points": 240_000, "density": 5_000}}
# The density style draws its own points, as many per pixel as preview.samples_per_pixel says
# (the points stage's serve only the framing); the final film draws more.
QUALITY_PRESETS: dict[str, dict[str, Any]] = {
    "draft": {},                      # the defaults: 480 x 270, no antialiasing, no blur
    "final": {
        "render": {"width": 1920, "height": 1080, "antialias": 0.3},
        "motion_blur": {"samples": 8, "shutter": 0.5},
        "scene": {"cloud_detail": 3.0},
    },
}
# The folder a final render goes to: OUTPUT/NAME-final/, so that switching presets never
# throws away the other's frames.
FINAL_SUFFIX = "-final"


def _with_preset(doc: dict, quality: str) -> dict:
    """``doc`` over the preset's values: a key the config writes wins."""
    preset = dict(QUALITY_PRESETS[quality])
    style = doc.get("style")
    # A style that is not one is reported by its own rule, after this.
    style = style if isinstance(style, str) and style in POINTS[quality] else "points"
    preset["points"] = {"count": POINTS[quality][style]}
    if quality == "final" and style == "density":
        preset["preview"] = {"samples_per_pixel": 200.0}
    merged = dict(doc)
    for key, values in preset.items():
        written = doc.get(key)
        if isinstance(written, dict) or written is None:
            merged[key] = {**values, **(written or {})}
    return merged


def setting(default: Any, rule: Rule) -> Any:
    """A config key: its default (or required) and its rule, in one place."""
    return field(default=default, metadata={"rule": rule})


def section(cls: type) -> Any:
    """A nested mapping of keys, itself a dataclass of settings."""
    return field(default_factory=cls, metadata={"section": cls})


# --- the model ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PointsSettings:
    count: int = setting(30000, _integer(100, 5_000_000))


@dataclass(frozen=True)
class LocusSettings:
    resolution: int = setting(64, _integer(4, 1024))
    tolerance: float = setting(DEFAULT_TOLERANCE, _real(0.0, 0.05, open_low=True))
    # adaptive: decide a coarse lattice (at least 64 x 64), then only the cells near the
    # locus' boundary or with a weak certificate (pipeline/maths/locus.py); identical to full
    # up to resolution 126.  full: decide every cell.
    refine: str = setting("adaptive", _choice("adaptive", "full"))


@dataclass(frozen=True)
class PathSettings:
    mode: str = setting("connected", _choice("connected", "diagonal"))
    # Slow the first and last steps of a film that is not a loop (pipeline/maths/pacing.py).
    ease: bool = setting(True, _boolean)
    # roomy: keep a margin from the disconnected region; shortest: hug it
    # (pipeline/maths/path.py).
    route: str = setting("roomy", _choice(*ROUTES))
    # shape: equal steps of the shape's own change; uv: equal steps of (u, v) length, with the
    # cosine ease of the whole film (the original planner).
    pacing: str = setting("shape", _choice(*PACINGS))


@dataclass(frozen=True)
class SceneSettings:
    point_radius: float = setting(1.0, _real(0.05, 20.0))
    cloud_thickness: float = setting(0.25, _real(0.01, 2.0))
    # lit: single scattering of sun and sky written out as emitting media (fast);
    # scattering: POV-Ray scattering media with media shadows (about 4x slower).
    cloud_media: str = setting("lit", _choice("lit", "scattering"))
    # Density cells across the picture, as a multiple of the draft's 128 along its longer
    # side (pipeline/scene/density.py); the final preset's 3 shows the small puffs.
    cloud_detail: float = setting(1.0, _real(0.25, 8.0))


@dataclass(frozen=True)
class MotionBlurSettings:
    # Sub-frames each frame integrates (1: no blur), over this fraction of a frame interval
    # centred on the frame's time; the frame's point budget is shared among them.
    samples: int = setting(1, _integer(1, 64))
    shutter: float = setting(0.5, _real(0.0, 1.0, open_low=True))


@dataclass(frozen=True)
class CameraSettings:
    # Degrees the camera turns about the vertical axis through the attractor over the whole
    # film (a loop that comes back to its start looks seamless with a multiple of 360).
    orbit: float = setting(0.0, _real(-3600.0, 3600.0))


@dataclass(frozen=True)
class RenderSettings:
    width: int = setting(480, _integer(16, 16384, even=True))
    height: int = setting(270, _integer(16, 16384, even=True))
    quality: int = setting(9, _integer(0, 11))
    antialias: float = setting(0.0, _real(0.0, 3.0))
    threads: int = setting(1, _integer(1, 256))
    workers: int = setting(0, _integer(0, 1024))      # 0: as many as the cores allow
    retries: int = setting(3, _integer(0, 20))
    # Seconds one POV-Ray run may take before it is killed and counts as a failed attempt;
    # the shipped configs' frames take about a second at their sizes.
    timeout: float = setting(600.0, _real(1.0, 86400.0))
    executor: str = setting("local", _choice("local", "dask"))
    address: str | None = setting(None, _pattern(SCHEDULER_ADDRESS, "must be a scheduler "
                                                 "address such as tcp://host:8786",
                                                 optional=True))


@dataclass(frozen=True)
class PreviewSettings:
    # The density renderer of `make preview` (pipeline/scene/flame.py): a supersampled
    # histogram of the chaos game, log-density tone mapping, colour by map.
    width: int = setting(480, _integer(16, 16384, even=True))
    height: int = setting(270, _integer(16, 16384, even=True))
    samples_per_pixel: float = setting(25.0, _real(0.1, 100000.0))
    supersample: int = setting(2, _integer(1, 4))
    brightness: float = setting(4.0, _real(0.01, 1000.0))
    gamma: float = setting(4.0, _real(0.1, 20.0))
    colour_speed: float = setting(0.5, _real(0.0, 1.0))
    filter_radius: float = setting(0.5, _real(0.0, 8.0))
    # Density estimation (blur where the histogram is sparse): about 0.5 s a frame.
    smoothing: float = setting(0.0, _real(0.0, 20.0))


@dataclass(frozen=True)
class ClusterSettings:
    queue: str | None = setting(None, _pattern(r"[A-Za-z0-9_.-]+", "must be a partition name",
                                               optional=True))
    account: str | None = setting(None, _pattern(r"[A-Za-z0-9_.-]+", "must be an account name",
                                                 optional=True))
    cores: int = setting(2, _integer(1, 1024))
    memory: str = setting("4GB", _pattern(r"[0-9]+(MB|GB)", "must look like 4GB or 500MB"))
    walltime: str = setting("01:00:00", _pattern(r"[0-9]{1,3}:[0-5][0-9]:[0-5][0-9]",
                                                 "must look like HH:MM:SS"))
    jobs: int = setting(4, _integer(1, 10000))
    # Seconds to wait for a Dask scheduler's first answer before giving up.
    connect_timeout: float = setting(30.0, _real(1.0, 600.0))


@dataclass(frozen=True)
class MovieSettings:
    crf: int = setting(18, _integer(0, 51))
    contact_columns: int = setting(6, _integer(1, 32))
    contact_frames: int = setting(24, _integer(1, 400))


@dataclass(frozen=True)
class Settings:
    """A config document as written, validated, with every default filled in."""

    name: str = setting(_REQUIRED, _identifier)
    description: str | None = setting(None, _optional_string)
    initial: str | dict | None = setting(None, _optional_ifs_reference)
    final: str | dict | None = setting(None, _optional_ifs_reference)
    keyframes: list | None = setting(None, _keyframes)
    loop: bool = setting(False, _boolean)
    hold: int = setting(1, _integer(1, 100000))
    # Move and scale every keyframe so that its attractor's bounding box has its larger side 1
    # and stands on y = 0 (pipeline/maths/sequence.py: fitted): shapes of the library come in
    # every size, and a film through them should not shrink some to a dot.
    fit: bool = setting(False, _boolean)
    # draft: fast settings to look at; final: QUALITY_PRESETS['final'] under every key the
    # config does not write itself, into OUTPUT/NAME-final/.
    quality: str = setting("draft", _choice(*QUALITIES))
    correspondence: str | list = setting("auto", _correspondence)
    extra_turns: int = setting(0, _integer(-8, 8))
    frames: int = setting(96, _integer(2, 100000))
    fps: int = setting(24, _integer(1, 240))
    seed: int = setting(0, _integer(0, 2**32 - 1))
    style: str = setting("points", _choice(*STYLES))
    points: PointsSettings = section(PointsSettings)
    motion_blur: MotionBlurSettings = section(MotionBlurSettings)
    locus: LocusSettings = section(LocusSettings)
    path: PathSettings = section(PathSettings)
    scene: SceneSettings = section(SceneSettings)
    camera: CameraSettings = section(CameraSettings)
    render: RenderSettings = section(RenderSettings)
    preview: PreviewSettings = section(PreviewSettings)
    cluster: ClusterSettings = section(ClusterSettings)
    movie: MovieSettings = section(MovieSettings)


def _validate(doc: dict, cls: type, origin: str, prefix: str = "") -> Any:
    """``cls(**doc)`` after checking every key of ``doc`` against ``cls``'s fields."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in doc:
        if key not in fields:
            # Only a plain name is quoted (and looked up for a hint): a key such as a line of
            # a system file is not.
            label = key_label(key)
            if label is None:
                raise InputError(origin, prefix.rstrip(".") or None, "unknown key (not a "
                                 f"plain name); allowed: {', '.join(fields)}")
            hint = difflib.get_close_matches(label, list(fields), n=1)
            did_you_mean = f" (did you mean '{prefix}{hint[0]}'?)" if hint else ""
            raise InputError(origin, f"{prefix}{label}",
                             f"unknown key{did_you_mean}; allowed: {', '.join(fields)}")
    values = {}
    for key, spec in fields.items():
        path = f"{prefix}{key}"
        if "section" in spec.metadata:
            part = doc.get(key)
            part = {} if part is None else part
            if not isinstance(part, dict):
                raise InputError(origin, path, "must be a mapping", part)
            values[key] = _validate(part, spec.metadata["section"], origin, f"{path}.")
        elif key not in doc:
            if spec.default is _REQUIRED:
                raise InputError(origin, path, "is required")
        else:
            problem = spec.metadata["rule"](doc[key])
            if problem:
                raise InputError(origin, path, problem, doc[key])
            values[key] = doc[key]
    return cls(**values)


def check_setting(key: str, value: Any, *, origin: str, shown_as: str) -> Any:
    """Check ``value`` by the rule of config key ``key`` ('render.workers'); returns it.

    For command-line flags that set what a config key sets: one rule for both.
    """
    cls: type = Settings
    *sections, leaf = key.split(".")
    for name in sections:
        cls = {f.name: f for f in dataclasses.fields(cls)}[name].metadata["section"]
    problem = {f.name: f for f in dataclasses.fields(cls)}[leaf].metadata["rule"](value)
    if problem:
        raise InputError(origin, shown_as, problem, value)
    return value


@dataclass(frozen=True, eq=False)
class MorphConfig:
    """A validated config: its file, its settings, and the keyframes it films.

    Any other attribute reads the settings: ``config.frames``, ``config.render.width``,
    ``config.path.mode`` (the path section; the config's own file is ``config.file``).
    """

    file: Path
    settings: Settings
    keyframes: tuple[IFS, ...]
    holds: tuple[int, ...]
    """Frames each keyframe is shown."""
    sources: tuple[Path, ...] = ()
    """The files it was read from: the config and its IFS files."""

    def __getattr__(self, name: str) -> Any:
        # Only reached for names that are not fields: the settings' keys.
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.settings, name)

    @property
    def initial(self) -> IFS:
        return self.keyframes[0]

    @property
    def final(self) -> IFS:
        return self.keyframes[-1]

    @property
    def dimension(self) -> int:
        return self.keyframes[0].dimension

    def segment_ends(self) -> list[tuple[int, int]]:
        """(from, to) keyframe indices of every segment."""
        return segment_ends(len(self.keyframes), self.settings.loop)

    @property
    def segments(self) -> int:
        return len(self.segment_ends())

    def correspondences(self) -> list[str | list[int]]:
        """Each segment's correspondence: 'auto', 'geometric' or a list of map indices."""
        value = self.settings.correspondence
        if isinstance(value, list) and value and not _map_list(value):
            return list(value)
        return [value] * self.segments

    def correspondence_list(self) -> list[int] | None:
        """The first segment's correspondence when written as indices (else None)."""
        value = self.correspondences()[0]
        return list(value) if isinstance(value, list) else None

    def value(self, key: str) -> Any:
        """The JSON-able value of a key path ('render.width', 'locus', 'keyframes').

        An IFS is given as its document (its maps, not its file name), so that what a stage
        depends on is the maps themselves.
        """
        if key == "keyframes":
            return [ifs_to_document(ifs) for ifs in self.keyframes]
        if key == "hold":
            return list(self.holds)
        value: Any = self
        for name in key.split("."):
            value = getattr(value, name)
        if isinstance(value, IFS):
            return ifs_to_document(value)
        if dataclasses.is_dataclass(value):
            return dataclasses.asdict(value)
        return value


def resolve_config_path(argument: str | Path) -> Path:
    """A config given as a path, or as a name in ``configs/`` (with or without ``.yaml``)."""
    path = Path(argument)
    candidates = [path, CONFIG_DIR / path, CONFIG_DIR / f"{path}.yaml"]
    for candidate in candidates:
        if _existing_file(candidate):
            return candidate
    raise InputError(argument, None, f"config not found (looked in . and {CONFIG_DIR})")


def _existing_file(candidate: Path) -> bool:
    """Whether ``candidate`` names something that is not a folder (a regular file, or a
    device or pipe, which reading then refuses by name); False for a name the system cannot
    look up (too long, a NUL byte, a loop of links)."""
    try:
        return candidate.exists() and not candidate.is_dir()
    except (OSError, ValueError):
        return False


def _load_ifs_reference(value: str | dict, config_path: Path, key: str) -> tuple[IFS, Path | None]:
    """The IFS a config key names, and the file it came from (None when inline)."""
    origin = str(config_path)
    if isinstance(value, dict):
        try:
            return parse_ifs(value, origin=origin, default_name=key), None
        except InputError as exc:
            raise exc.under(key) from None
    if value:
        for base in (config_path.parent, CONFIG_DIR):
            candidate = base / value
            if _existing_file(candidate):
                return load_ifs(candidate), candidate
    raise InputError(origin, key, f"IFS file not found (relative to {config_path.parent} or "
                     f"{CONFIG_DIR})", value)


def _keyframe_references(settings: Settings, origin: str) -> list[tuple[str, Any, int]]:
    """(key path, IFS reference, hold) of every keyframe, from ``keyframes`` or from
    ``initial`` and ``final``."""
    given = [key for key in ("initial", "final") if getattr(settings, key) is not None]
    if settings.keyframes is not None:
        if given:
            raise InputError(origin, given[0], "keyframes replaces initial and final: give "
                             "one or the other")
        found = []
        for k, entry in enumerate(settings.keyframes):
            if isinstance(entry, dict) and "ifs" in entry:
                found.append((f"keyframes[{k}].ifs", entry["ifs"],
                              entry.get("hold", settings.hold)))
            else:
                found.append((f"keyframes[{k}]", entry, settings.hold))
        return found
    for key in ("initial", "final"):
        if getattr(settings, key) is None:
            raise InputError(origin, key, "is required (or keyframes: [A, B, ...])")
    return [(key, getattr(settings, key), settings.hold) for key in ("initial", "final")]


def _check_correspondences(config: MorphConfig, origin: str) -> None:
    written = config.settings.correspondence
    per_segment = isinstance(written, list) and not _map_list(written)
    if per_segment and len(written) != config.segments:
        raise InputError(origin, "correspondence", f"must have one entry per segment "
                         f"({config.segments})", written)
    for k, ((a, b), corr) in enumerate(zip(config.segment_ends(), config.correspondences())):
        if not isinstance(corr, list):
            continue
        key = f"correspondence[{k}]" if per_segment else "correspondence"
        n0, n1 = config.keyframes[a].n_maps, config.keyframes[b].n_maps
        if len(corr) != n0:
            raise InputError(origin, key, f"must have one entry per map of keyframe {a} "
                             f"({n0})", corr)
        if max(corr) >= n1:
            raise InputError(origin, key, f"indices must be < {n1}, the number of maps of "
                             f"keyframe {b}", corr)
        if n0 <= n1 and len(set(corr)) != n0:
            raise InputError(origin, key, f"must not repeat an index when keyframe {a} has no "
                             f"more maps than keyframe {b}", corr)
        if n0 >= n1 and set(corr) != set(range(n1)):
            raise InputError(origin, key, f"must use every map 0..{n1 - 1} of keyframe {b}",
                             corr)


def load_config(argument: str | Path, *, quality: str | None = None) -> MorphConfig:
    """Load, validate and complete a morph config (see the module docstring).

    ``quality`` (from the command line) overrides the config's own ``quality`` key.
    """
    path = resolve_config_path(argument)
    doc = load_yaml(path)
    origin = str(path)
    if doc is None:
        raise InputError(origin, None, "is empty: a config needs name and keyframes (or "
                         "initial and final)")
    # A file that is not a config at all is described by its type only, never quoted.
    if not isinstance(doc, dict):
        raise InputError(origin, None, f"must be a mapping of keys, got {kind_of(doc)}")
    known = [f.name for f in dataclasses.fields(Settings)]
    if not any(key in known for key in doc):
        raise InputError(origin, None, "must be a mapping of config keys (name, keyframes, "
                         "...), got a mapping with none of them")
    if quality is not None:
        check_setting("quality", quality, origin="command line", shown_as="--quality")
    else:
        quality = doc.get("quality", "draft")
        problem = _choice(*QUALITIES)(quality)
        if problem:
            raise InputError(origin, "quality", problem, quality)
    settings = _validate(_with_preset(doc, quality), Settings, origin)
    settings = dataclasses.replace(settings, quality=quality)
    if quality == "final":
        settings = dataclasses.replace(settings, name=settings.name + FINAL_SUFFIX)
    keyframes, holds, files = [], [], []
    for key, reference, hold in _keyframe_references(settings, origin):
        ifs, file = _load_ifs_reference(reference, path, key)
        if settings.fit:
            ifs = fitted(ifs)
        if keyframes and ifs.dimension != keyframes[0].dimension:
            raise InputError(origin, key, f"IFS dimensions differ: the first keyframe is "
                             f"{keyframes[0].dimension}-D, this one {ifs.dimension}-D")
        keyframes.append(ifs)
        holds.append(hold)
        files.append(file)
    if settings.extra_turns and keyframes[0].dimension != 2:
        raise InputError(origin, "extra_turns", "whole turns are defined for 2-D IFS only",
                         settings.extra_turns)
    sources = tuple(dict.fromkeys(p.resolve() for p in [path] + files if p is not None))
    config = MorphConfig(file=path, settings=settings, keyframes=tuple(keyframes),
                         holds=tuple(holds), sources=sources)
    _check_correspondences(config, origin)
    # Every segment needs a step at least, after the held frames.
    moving = settings.frames - sum(h - 1 for h in holds)
    wanted = config.segments + (0 if settings.loop else 1)
    if moving < wanted:
        raise InputError(origin, "frames", f"must leave at least {wanted} frames besides the "
                         f"repeats of held keyframes for {config.segments} segment(s), got "
                         f"{settings.frames} with {settings.frames - moving} repeats",
                         settings.frames)
    return config
