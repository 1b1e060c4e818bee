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
from ..scene.flame import (TONE_KEYS, film_bounds, picture_box, scene_document,
                           view_rotation)
from .path import planned_frame_ifs

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_density_scenes", "frame_view", "film_picture_bounds", "tone"]


def frame_view(run: "Pipeline", k: int) -> np.ndarray | None:
    """The picture plane of frame k: the first two axes, turned by the camera's orbit about
    the vertical in 3-D (orbit x k / frames degrees, as the POV-Ray camera turns)."""
    orbit = run.config.camera.orbit
    if run.config.dimension < 3 or not orbit:
        return None
    return view_rotation(azimuth=-orbit * k / run.config.frames)


def tone(run: "Pipeline") -> dict:
    """The density renderer's tone settings, from the config's ``preview`` section."""
    return {key: getattr(run.config.preview, key) for key in TONE_KEYS}


def _boxes(frames: np.ndarray, run: "Pipeline", planned) -> np.ndarray:
    return np.array([picture_box(planned_frame_ifs(run, planned, k), view=frame_view(run, k),
                                 seed=run.config.seed) for k in frames])


def film_picture_bounds(run: "Pipeline", planned, *, width: int, height: int) -> np.ndarray:
    """One framing for the whole film: every frame's picture box (through its view), a share
    per core, joined at the image's aspect ratio."""
    run.sequence                 # built before the workers fork, not once in each of them
    boxes = np.empty((run.config.frames, 4))
    for share, part in interleaved_map(_boxes, run.config.frames, run, planned):
        boxes[share] = part
    return film_bounds(boxes, width=width, height=height)


def _write(frames: np.ndarray, run: "Pipeline", planned, bounds: np.ndarray) -> None:
    settings = tone(run)
    for k in frames:
        document = scene_document(planned_frame_ifs(run, planned, k), bounds=bounds,
                                  seed=run.config.seed, settings=settings,
                                  view=frame_view(run, k))
        write_if_changed(run.ws.frame_data(k, "density"), json.dumps(document) + "\n")


def compute_density_scenes(run: "Pipeline") -> None:
    config = run.config
    started = time.time()
    planned = read_path(run.ws.path_csv)
    bounds = film_picture_bounds(run, planned, width=config.render.width,
                                 height=config.render.height)
    interleaved_map(_write, config.frames, run, planned, bounds)
    run.say(f"scenes: {config.frames} frames (density), {time.time() - started:.1f} s")
