"""The preview stage: the film's path drawn by the density renderer (pipeline/scene/flame.py)
in seconds, without POV-Ray, to preview/frame_NNNN.png and preview.mp4.

It shares every stage before the points with the POV-Ray film (the same correspondence, loci
and path), so the preview shows exactly the motion the film will have; every frame draws the
same random words (the config's seed), framed once for the whole film.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..formats.errors import StageFailed
from ..formats.images import write_image
from ..formats.path_csv import read_path
from ..maths import splat
from ..maths.ifs import compiled_chaos_game_loaded, load_compiled_chaos_game
from ..maths.parallel import interleaved_map
from ..scene.flame import render_density
from ..tools.ffmpeg import MovieError, encode_movie
from .density_scenes import film_picture_bounds, frame_view, tone
from .path import planned_frame_ifs

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_preview"]


def _render(frames: np.ndarray, run: "Pipeline", planned, bounds: np.ndarray) -> None:
    p, settings = run.config.preview, tone(run)
    for k in frames:
        image = render_density(planned_frame_ifs(run, planned, k), width=p.width,
                               height=p.height, bounds=bounds, seed=run.config.seed,
                               view=frame_view(run, k), **settings)
        write_image(run.ws.preview_png(k), image, compression=1)


def preview_loads(run: "Pipeline") -> list:
    """The compiled chaos game and splatting loop."""
    return ([] if compiled_chaos_game_loaded() else [load_compiled_chaos_game]) \
        + ([] if splat.loaded() else [splat.load])


def compute_preview(run: "Pipeline") -> None:
    config, ws = run.config, run.ws
    started = time.time()
    planned = read_path(ws.path_csv)
    # Loaded once here, before the workers fork, rather than once in each of them.
    for load in preview_loads(run):
        load()
    bounds = film_picture_bounds(run, planned, width=config.preview.width,
                                 height=config.preview.height)
    interleaved_map(_render, config.frames, run, planned, bounds)
    try:
        encode_movie(ws.preview_dir, ws.preview_movie, fps=config.fps, crf=config.movie.crf,
                     frames=config.frames)
    except MovieError as exc:
        raise StageFailed(str(exc)) from None
    run.say(f"preview: {ws.preview_movie} ({config.frames} frames, {config.preview.width} x "
            f"{config.preview.height}, {config.preview.samples_per_pixel:g} samples per "
            f"pixel), {time.time() - started:.1f} s")
