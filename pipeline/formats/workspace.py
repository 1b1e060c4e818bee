"""Where one config's files live under OUTPUT/NAME/: the one place that names them.

Standard library only: the per-frame render command and the Make plan step import it and must
start fast.
"""

from __future__ import annotations

from pathlib import Path

from .errors import InputError
from .files import read_text_or_none, write_atomic

__all__ = ["Workspace", "frame_name", "DATA_SUFFIX"]

# The data file a style's scene reads beside its .pov: a df3 density for clouds, sphere unions
# otherwise.  The density style has no POV-Ray scene: its one scene file is the frame's IFS,
# framing and tone for the density renderer.
DATA_SUFFIX = {"cloud": ".df3", "tree": ".spheres.inc", "points": ".spheres.inc",
               "density": ".flame.json"}


def frame_name(frame: int) -> str:
    """``frame_NNNN``, the stem of every per-frame file."""
    return f"frame_{frame:04d}"


class Workspace:
    """The files of one config under OUTPUT/NAME/."""

    def __init__(self, output: str | Path, name: str, *, segments: int = 1):
        # Absolute: POV-Ray runs inside the scenes folder, and Make and cluster jobs may start
        # elsewhere; a relative output path would point somewhere else for them.
        self.root = Path(output).resolve() / name
        self.keys = self.root / "keys"
        self.stamps = self.root / ".stamps"
        self.locks = self.root / ".locks"
        self.segments = segments
        self.correspondence_json = self.root / "correspondence.json"
        self.path_csv = self.root / "path.csv"
        self.ifs_dir = self.root / "ifs"
        self.points_dir = self.root / "points"
        self.scenes_dir = self.root / "scenes"
        self.frames_dir = self.root / "frames"
        self.logs_dir = self.root / "logs"
        self.movie = self.root / f"{name}.mp4"
        self.contact = self.root / "contact.png"
        self.bounds = self.points_dir / "bounds.npz"
        self.preview_dir = self.root / "preview"
        self.preview_movie = self.root / "preview.mp4"
        self.report = self.root / "report.html"
        self.timings = self.root / "timings.json"

    def claim(self, config_file: str | Path) -> None:
        """Record that ``config_file`` owns this folder; refuse another config of the same name.

        Two configs with one ``name`` would otherwise overwrite each other's outputs here.
        """
        owner_file = self.root / ".config"
        me = str(Path(config_file).resolve())
        owner = read_text_or_none(owner_file)
        if owner is None:
            write_atomic(owner_file, me)
            owner = read_text_or_none(owner_file)
        if owner != me:
            raise InputError(config_file, "name", f"'{self.root.name}' is already the name of "
                             f"{owner}, whose outputs are in {self.root}: give this config "
                             "another name or another OUTPUT (or remove that folder)")

    def locus_stem(self, segment: int) -> str:
        """``locus`` for a film of one segment, ``locus_KK`` (from 00) for each of several."""
        return "locus" if self.segments == 1 else f"locus_{segment:02d}"

    def locus_stems(self) -> list[str]:
        return [self.locus_stem(k) for k in range(self.segments)]

    def locus_npz(self, segment: int = 0) -> Path:
        return self.root / f"{self.locus_stem(segment)}.npz"

    def locus_png(self, segment: int = 0) -> Path:
        return self.root / f"{self.locus_stem(segment)}.png"

    def stamp(self, stage: str) -> Path:
        """Written last by a finished stage: the digest of what it was computed from."""
        return self.stamps / f"{stage}.key"

    def key_file(self, stage: str) -> Path:
        """The stage's inputs as JSON, rewritten only when they change (Make's prerequisite)."""
        return self.keys / f"{stage}.json"

    def frame_stamp(self, frame: int) -> Path:
        return self.stamps / "frames" / f"{frame_name(frame)}.key"

    def frame_ifs(self, frame: int) -> Path:
        return self.ifs_dir / f"{frame_name(frame)}.yaml"

    def frame_ply(self, frame: int) -> Path:
        return self.points_dir / f"{frame_name(frame)}.ply"

    def frame_pov(self, frame: int) -> Path:
        return self.scenes_dir / f"{frame_name(frame)}.pov"

    def frame_scene(self, frame: int, style: str) -> Path:
        """The file a frame is rendered from: its .pov, or the density style's .flame.json."""
        return self.frame_data(frame, style) if style == "density" else self.frame_pov(frame)

    def frame_data(self, frame: int, style: str) -> Path:
        return self.scenes_dir / f"{frame_name(frame)}{DATA_SUFFIX[style]}"

    def frame_png(self, frame: int) -> Path:
        return self.frames_dir / f"{frame_name(frame)}.png"

    def preview_png(self, frame: int) -> Path:
        return self.preview_dir / f"{frame_name(frame)}.png"

    def frame_log(self, frame: int) -> Path:
        return self.logs_dir / f"{frame_name(frame)}.log"
