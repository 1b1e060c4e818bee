"""The path stage: frames (u_k, v_k) through the connected region, to path.csv, each frame's
IFS to ifs/frame_NNNN.yaml, and the locus with the path over it to locus.png."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from ..formats.locus_npz import read_locus
from ..formats.path_csv import write_path
from ..formats.figures import locus_figure
from ..formats.files import write_if_changed
from ..formats.ifs_file import ifs_to_yaml
from ..formats.images import write_image
from ..formats.workspace import frame_name
from ..maths.connectivity import connected_batch
from ..maths.ifs import IFS
from ..maths.morph import MorphFamily
from ..maths.path import plan_path

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_path", "frame_ifs"]


def frame_ifs(family: MorphFamily, u: float, v: float, *, name: str) -> IFS:
    """A frame's IFS, T(u, v), with the chaos-game weights that every frame is drawn with.

    One set of weights serves the whole movie: every frame replays the same random draws, and
    weights that changed from frame to frame would send a few points to another map each
    frame, where they would sparkle.  Weights shape only the density, not the shape.
    """
    return dataclasses.replace(family.at(u, v, name=name), weights=family.weights(0.5))


def frame_ifs_name(config_name: str, frame: int) -> str:
    return f"{config_name}-{frame_name(frame).replace('_', '-')}"


def compute_path(run: "Pipeline") -> None:
    config, ws, family = run.config, run.ws, run.family
    locus = read_locus(ws.locus_npz)

    def exact_test(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        # The verdict at each frame's own (u, v), not its grid cell's.
        return connected_batch(family.linear(u), family.translation(v),
                               tolerance=config.locus.tolerance)

    planned = plan_path(locus, frames=config.frames, mode=config.path.mode,
                        ease=config.path.ease, test=exact_test)
    if planned.message:
        run.warn(f"{config.file}: {planned.message}")
    for k in range(config.frames):
        ifs = frame_ifs(family, planned.u[k], planned.v[k], name=frame_ifs_name(config.name, k))
        write_if_changed(ws.frame_ifs(k), ifs_to_yaml(ifs))
    write_path(ws.path_csv, planned)
    title = (f"Connectedness locus of {config.name}: {config.initial.name} -> "
             f"{config.final.name}")
    write_image(ws.locus_png, locus_figure(locus, title=title, path_u=planned.u,
                                           path_v=planned.v))
    run.say(f"path: {config.frames} frames, {int(planned.connected.sum())} connected")
