"""The points stage: each frame's attractor by the chaos game, to points/frame_NNNN.ply, and
every frame's bounding box and trunk roles (for the scenes) to points/bounds.npz."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..formats.bounds_npz import write_bounds
from ..formats.path_csv import read_path
from ..formats.ply import PLY_DTYPE, write_ply
from ..maths.ifs import (COMPILED_MIN_POINTS, IFS, chaos_game, compiled_chaos_game_loaded,
                         load_compiled_chaos_game)
from ..maths.parallel import interleaved_map
from ..maths.path import PlannedPath
from ..maths.shutter import positions_at, subframe_times
from ..scene.framing import trunk_roles
from .path import frame_ifs_name, planned_frame_ifs

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_points", "frame_points", "points_loads"]


def frame_points(ifs: IFS, count: int, *, seed: int | list[int]) -> np.ndarray:
    """``count`` attractor points of one frame as a PLY_DTYPE record array.

    Every frame draws from a fresh generator seeded with the same ``seed``: the same random
    words are applied to every frame's maps, so a point moves continuously from frame to frame
    instead of jumping (no flicker), and the same config always gives the same points.
    """
    points, produced = chaos_game(ifs, count, rng=np.random.default_rng(seed))
    records = np.zeros(count, dtype=PLY_DTYPE)
    for axis, name in enumerate("xyz"[:min(3, ifs.dimension)]):
        records[name] = points[:, axis]
    records["map"] = produced
    return records


def _points_of_frames(frames: np.ndarray, run: "Pipeline", planned: PlannedPath):
    config, sequence = run.config, run.sequence
    boxes = np.empty((len(frames), 2, 3))
    roles = np.empty((len(frames), sequence.n_maps))
    for i, k in enumerate(frames):
        ifs = planned_frame_ifs(run, planned, k)
        if config.motion_blur.samples == 1:
            records = frame_points(ifs, config.points.count, seed=config.seed)
        else:
            records = _blurred_points(run, planned, k)
        write_ply(run.ws.frame_ply(k), records)
        # Column by column: a reduction down a strided (N, 3) copy is several times slower.
        boxes[i] = [[records[a].min() for a in "xyz"], [records[a].max() for a in "xyz"]]
        roles[i] = trunk_roles(ifs.linear)
    return boxes, roles


def _blurred_points(run: "Pipeline", planned: PlannedPath, k: int) -> np.ndarray:
    """Frame k's points from its sub-frames along the path (pipeline/maths/shutter.py).

    The frame's point budget is shared among the sub-frames, as flam3 does, so a blurred frame
    costs about what a sharp one does; sub-frame i draws the same random words in every frame
    (its own seed, [seed, i]), so a blurred film is as free of flicker as a sharp one.
    """
    config = run.config
    blur = config.motion_blur
    segment, u, v = positions_at(subframe_times(k, blur.samples, blur.shutter),
                                 planned.segment, planned.u, planned.v, loop=config.loop)
    count = config.points.count
    shares = [count // blur.samples + (i < count % blur.samples) for i in range(blur.samples)]
    parts = [frame_points(run.sequence.at(int(segment[i]), u[i], v[i],
                                          name=f"{frame_ifs_name(config.name, k)}-{i}"),
                          shares[i], seed=[config.seed, i])
             for i in range(blur.samples) if shares[i]]
    return np.concatenate(parts)


def points_loads(run: "Pipeline") -> list:
    """The compiled chaos game, for a film whose points are many enough to play it."""
    many = run.config.frames * run.config.points.count >= COMPILED_MIN_POINTS
    return [load_compiled_chaos_game] if many and not compiled_chaos_game_loaded() else []


def compute_points(run: "Pipeline") -> None:
    started = time.time()
    planned = read_path(run.ws.path_csv)
    frames = run.config.frames
    boxes = np.empty((frames, 2, 3))
    roles = np.empty((frames, run.sequence.n_maps))
    # Loaded once here, before the workers fork, rather than once in each of them.
    for load in points_loads(run):
        load()
    # Frames are independent: one share per core, or all but one core would sit idle.
    for share, (b, r) in interleaved_map(_points_of_frames, frames, run, planned):
        boxes[share], roles[share] = b, r
    write_bounds(run.ws.bounds, boxes, roles)
    samples = run.config.motion_blur.samples
    blurred = f" in {samples} sub-frames each" if samples > 1 else ""
    run.say(f"points: {frames} frames x {run.config.points.count} points{blurred}, "
            f"{time.time() - started:.1f} s")
