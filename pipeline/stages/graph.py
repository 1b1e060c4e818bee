"""The stage graph, declared once.

Every stage of a film is one :class:`Stage` in :data:`STAGES`: its name, what it depends on
(upstream stages, config keys, files of the checkout), what it writes under OUTPUT/NAME/, and
the function that computes it.  Everything else is derived from this table by
``pipeline.engine``: the stage keys and stamps (freshness), the locks, the per-config Make
include (its rules and goals), ``plan``, the stage commands of the command line, and
``python -m pipeline stages``.  The code of a stage is part of its inputs: the source of the
module that holds its function, and of every module of this package that it imports, is hashed
into its key, so a change to that code makes the stage and everything after it stale.

Adding a stage is one declaration here and one function in a module of its own.

Standard library only: the Make plan step and the per-frame render command read this table.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Stage", "STAGES", "stage", "upstream", "downstream", "FRAME_STAGE"]


@dataclass(frozen=True)
class Stage:
    """One stage of the film."""

    name: str
    doc: str
    """What it computes, in one line (help texts)."""
    run: str
    """'module:function' that computes it: ``function(run)`` for a whole stage, or
    ``function(job, ...)`` for one frame of a per-frame stage."""
    after: tuple[str, ...] = ()
    """Upstream stages: brought up to date first; their digests are part of this one's key."""
    config: tuple[str, ...] = ()
    """Config keys it reads ('render.width', a whole section 'locus', an IFS 'initial')."""
    files: tuple[str, ...] = ()
    """Files of the checkout it reads (globs relative to the checkout: POV-Ray's styles)."""
    writes: tuple[str, ...] = ()
    """Its outputs under OUTPUT/NAME/ ('{frame}' is frame_NNNN, '{name}' the config's name,
    '{locus}' each segment's locus stem: locus, or locus_00, locus_01, ...)."""
    per_frame: bool = False
    """One job per frame, each keyed by the content of that frame's input files rather than by
    the upstream digests: a frame whose scene did not change is not rendered again."""
    goal: str = ""
    """Its Make goal (default: the name; its command-line verb is always the name)."""
    part_of: str = ""
    """Another stage whose goal and command bring this one up to date too, after it (the
    report is part of the movie: `make movie` writes it)."""
    stream: str = ""
    """'module:function' that computes the stage frame by frame, yielding each frame's number
    once its files are written: the per-frame stage after it then starts on each frame at once
    instead of waiting for the last (``function(run)``, a generator)."""
    loads: str = ""
    """'module:function' naming what the stage loads into its process before it works, which
    does not depend on the stages before it (numba's kernels, a library): ``function(run)``
    returns those loaders, none when nothing is left to load.  A film's process calls them
    while a forked process computes the loci (``Pipeline.update``)."""

    @property
    def make_goal(self) -> str:
        return self.goal or self.name


STAGES: tuple[Stage, ...] = (
    Stage("correspondence", "choose which map becomes which, segment by segment "
          "(correspondence.json)",
          run="pipeline.stages.correspondence:compute_correspondence",
          # locus.resolution: the candidates are scored on min(13, resolution) cells a side
          # (a change above 13 also reruns the search, the price of a plain key).
          config=("keyframes", "loop", "correspondence", "extra_turns", "locus.tolerance",
                  "locus.resolution"),
          writes=("correspondence.json",)),
    Stage("locus", "compute each segment's connectedness locus (locus.npz, or locus_KK.npz)",
          run="pipeline.stages.locus:compute_locus", after=("correspondence",),
          config=("locus",),
          writes=("{locus}.npz",)),
    Stage("path", "plan the connected path (path.csv, locus.png, ifs/frame_NNNN.yaml)",
          run="pipeline.stages.path:compute_path", after=("locus",),
          loads="pipeline.stages.path:path_loads",
          config=("path", "frames", "hold"),
          writes=("path.csv", "{locus}.png", "ifs/{frame}.yaml")),
    Stage("points", "write per-frame point data (points/frame_NNNN.ply)",
          run="pipeline.stages.points:compute_points", after=("path",),
          loads="pipeline.stages.points:points_loads",
          config=("points", "motion_blur", "seed"),
          writes=("points/bounds.npz", "points/{frame}.ply")),
    Stage("scenes", "write per-frame POV-Ray scenes (scenes/frame_NNNN.pov)",
          run="pipeline.stages.scenes:compute_scenes", after=("points",),
          config=("style", "scene", "camera", "seed", "preview"),
          writes=("scenes/{frame}.pov",), stream="pipeline.stages.scenes:scene_frames"),
    Stage("render", "render frames with POV-Ray (frames/frame_NNNN.png)",
          run="pipeline.tools.povray:render_frame", after=("scenes",),
          config=("render.width", "render.height", "render.quality", "render.antialias"),
          files=("scenes/*.inc",),
          writes=("frames/{frame}.png", "logs/{frame}.log"),
          per_frame=True, goal="frames"),
    Stage("movie", "assemble the movie and the contact sheet (NAME.mp4, contact.png)",
          run="pipeline.stages.movie:compute_movie", after=("render",),
          config=("fps", "movie", "frames"),
          writes=("{name}.mp4", "contact.png")),
    Stage("report", "write the run's report page (report.html)",
          run="pipeline.stages.report:compute_report", after=("movie",),
          config=("description", "render.executor"),
          writes=("report.html",), part_of="movie"),
    Stage("preview", "film the path with the density renderer, no POV-Ray (preview.mp4)",
          run="pipeline.stages.preview:compute_preview", after=("path",),
          loads="pipeline.stages.preview:preview_loads",
          config=("preview", "seed", "camera", "fps", "movie.crf"),
          writes=("preview/{frame}.png", "preview.mp4")),
)

_BY_NAME = {s.name: s for s in STAGES}
# The one per-frame stage: what renders each frame.
FRAME_STAGE = next(s.name for s in STAGES if s.per_frame)


def stage(name: str) -> Stage:
    return _BY_NAME[name]


def upstream(name: str) -> list[Stage]:
    """Every stage ``name`` depends on, directly or not, in table order."""
    seen: set[str] = set()
    todo = list(stage(name).after)
    while todo:
        up = todo.pop()
        if up not in seen:
            seen.add(up)
            todo.extend(stage(up).after)
    return [s for s in STAGES if s.name in seen]


def downstream(name: str) -> list[Stage]:
    """Every stage that depends on ``name``, directly or not, in table order."""
    return [s for s in STAGES if name in {u.name for u in upstream(s.name)}]
