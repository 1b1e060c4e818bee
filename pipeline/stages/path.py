"""The path stage: every frame's segment and (u, v) through the connected regions, to
path.csv, each frame's IFS to ifs/frame_NNNN.yaml, and each segment's locus with its stretch of
the path over it to locus.png (locus_KK.png)."""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING

import numpy as np

from ..formats.files import write_if_changed
from ..formats.figures import load_matplotlib, locus_figure
from ..formats.ifs_file import ifs_to_yaml
from ..formats.images import write_image
from ..formats.locus_npz import read_locus
from ..formats.path_csv import write_path
from ..formats.workspace import frame_name
from ..maths.film import plan_film
from ..maths.ifs import IFS
from ..maths.parallel import interleaved_map
from ..maths.path import PlannedPath, load_route_search

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_path", "path_loads", "planned_frame_ifs", "frame_ifs_name"]


def path_loads(run: "Pipeline") -> list:
    """The routes' graph search."""
    return [] if "scipy.sparse.csgraph" in sys.modules else [load_route_search]


def frame_ifs_name(config_name: str, frame: int) -> str:
    return f"{config_name}-{frame_name(frame).replace('_', '-')}"


def planned_frame_ifs(run: "Pipeline", planned: PlannedPath, k: int) -> IFS:
    """Frame k's IFS: T_segment(u, v) at its place in ``planned``, with the film's one set of
    chaos-game weights (`Sequence.at`: weights that changed from frame to frame would send a
    few points to another map each frame, where they would sparkle)."""
    return run.sequence.at(int(planned.segment[k]), planned.u[k], planned.v[k],
                           name=frame_ifs_name(run.config.name, k))


def _width(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:.3f}"


def _draw_loci(segments: np.ndarray, run: "Pipeline", loci, planned) -> None:
    config, ws, sequence = run.config, run.ws, run.sequence
    for k in segments:
        a, b = sequence.segments[k]
        mine = planned.segment == k
        which = f", segment {k}" if ws.segments > 1 else ""
        title = (f"Connectedness locus of {config.name}{which}: {sequence.keyframes[a].name} "
                 f"-> {sequence.keyframes[b].name}")
        # The segment's frames, and its end: the next keyframe's frame (in the next segment).
        path_u, path_v = planned.u[mine], planned.v[mine]
        if (path_u[-1], path_v[-1]) != (1.0, 1.0):
            path_u, path_v = np.append(path_u, 1.0), np.append(path_v, 1.0)
        write_image(ws.locus_png(k), locus_figure(loci[k], title=title, path_u=path_u,
                                                  path_v=path_v))


def _write_for_people(run: "Pipeline", loci, planned) -> None:
    for k in range(run.config.frames):
        write_if_changed(run.ws.frame_ifs(k), ifs_to_yaml(planned_frame_ifs(run, planned, k)))
    # A locus picture is 0.15 s of matplotlib: a film of several segments draws them on every
    # core, which the pictures often find free only once the frames are rendered.
    load_matplotlib()
    interleaved_map(_draw_loci, run.ws.segments, run, loci, planned)


def compute_path(run: "Pipeline") -> None:
    config, ws, sequence = run.config, run.ws, run.sequence
    loci = [read_locus(ws.locus_npz(k)) for k in range(ws.segments)]
    # What the stages after it load (the points' or the preview's compiled chaos game), loaded
    # now rather than by them: the pacing plays the same game, compiled once loaded (the same
    # numbers, about three times faster).
    run.load_what_follows("path")
    film = plan_film(sequence, loci, frames=config.frames, holds=list(config.holds),
                     loop=config.loop, mode=config.path.mode, route=config.path.route,
                     pacing=config.path.pacing, ease=config.path.ease,
                     tolerance=config.locus.tolerance)
    planned = film.planned
    for message in film.messages:
        run.warn(f"{config.file}: {message}")
    write_path(ws.path_csv, planned)
    # The figures and the per-frame IFS files are for people: no later stage reads them, so
    # they are written beside the points, scenes and render rather than ahead of them.
    run.in_background(_write_for_people, run, loci, planned)
    parts = [f"{r.frames} frames, bottleneck {_width(r.bottleneck)} of widest "
             f"{_width(r.widest)}, length {r.length:.2f} (shortest {r.shortest_length:.2f})"
             for r in film.reports]
    run.say(f"path: {config.frames} frames, {int(planned.connected.sum())} connected; "
            + "; ".join(f"segment {k}: {p}" if len(parts) > 1 else p
                        for k, p in enumerate(parts)))
