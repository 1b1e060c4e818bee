"""The scenes stage for ``style: density``: each frame's .flame.json (its IFS, the film's
framing, the seed and the tone of the ``preview`` section), which the render stage draws with
the density renderer instead of POV-Ray (pipeline/scene/flame.py)."""

from __future__ import annotations

import json
import time
from typing import TYPE_CHECKING

import numpy as np

from ..formats.files import write_if_changed
from ..formats.path_csv import read_path
from ..maths.parallel import interleaved_map
from ..scene.flame import film_bounds, picture_box, scene_document, view_rotation
from .path import frame_ifs, frame_ifs_name

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_density_scenes", "frame_view"]


def frame_view(run: "Pipeline", k: int) -> np.ndarray | None:
    """The picture plane of frame k: the first two axes, turned by the camera's orbit about
    the vertical in 3-D (orbit x k / frames degrees, as the POV-Ray camera turns)."""
    orbit = run.config.camera.orbit
    if run.config.dimension < 3 or not orbit:
        return None
    return view_rotation(azimuth=-orbit * k / run.config.frames)


def _frame(run: "Pipeline", planned, k: int):
    return frame_ifs(run.sequence, int(planned.segment[k]), planned.u[k], planned.v[k],
                     name=frame_ifs_name(run.config.name, k))


def _boxes(frames: np.ndarray, run: "Pipeline", planned) -> np.ndarray:
    return np.array([picture_box(_frame(run, planned, k), view=frame_view(run, k),
                                 seed=run.config.seed) for k in frames])


def _write(frames: np.ndarray, run: "Pipeline", planned, bounds: np.ndarray) -> None:
    settings = {key: getattr(run.config.preview, key) for key in (
        "samples_per_pixel", "supersample", "brightness", "gamma", "colour_speed",
        "filter_radius", "smoothing")}
    for k in frames:
        document = scene_document(_frame(run, planned, k), bounds=bounds, seed=run.config.seed,
                                  settings=settings, view=frame_view(run, k))
        write_if_changed(run.ws.frame_data(k, "density"), json.dumps(document) + "\n")


def compute_density_scenes(run: "Pipeline") -> None:
    config = run.config
    started = time.time()
    planned = read_path(run.ws.path_csv)
    run.sequence                 # built before the workers fork, not once in each of them
    boxes = np.empty((config.frames, 4))
    for share, part in interleaved_map(_boxes, config.frames, run, planned):
        boxes[share] = part
    bounds = film_bounds(boxes, width=config.render.width, height=config.render.height)
    interleaved_map(_write, config.frames, run, planned, bounds)
    run.say(f"scenes: {config.frames} frames (density), {time.time() - started:.1f} s")
