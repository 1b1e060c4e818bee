"""The scenes stage: each frame's .pov (numbers and the style's #include) and its data file
(a df3 density for clouds, unions of spheres otherwise), framed once for the whole movie; with
``camera.orbit`` each frame also declares how far the camera has turned (the styles keep the
framing of the whole movie at every angle)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Iterator

import numpy as np

from ..formats.bounds_npz import read_bounds
from ..formats.files import write_if_changed
from ..formats.ply import read_ply
from ..maths.parallel import interleaved_map
from ..scene.density import cloud_df3, density_shape
from ..scene.framing import scene_bounds
from ..scene.pov import frame_pov
from ..scene.spheres import spheres_inc
from ..tools.children import check_stop

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_scenes", "scene_frames"]


def _write_scene(run: "Pipeline", frame: dict, k: int) -> None:
    """Frame k's data file and .pov, framed by ``frame`` (see :func:`_framing`)."""
    config, ws = run.config, run.ws
    dimension = config.dimension
    data = ws.frame_data(k, config.style)
    records = read_ply(ws.frame_ply(k))
    if config.style == "cloud":
        write_if_changed(data, cloud_df3(records, frame["density_box"], dimension,
                                         shape=frame["shape"]))
    else:
        write_if_changed(data, spheres_inc(records, run.sequence.n_maps, dimension))
    pov = frame_pov(frame=k, frames=config.frames, style=config.style, dimension=dimension,
                    roles=frame["roles"][k], bounds=frame["bounds"],
                    frame_box=frame["boxes"][k], seed=config.seed,
                    point_radius=frame["radius"], data_file=data.name,
                    density_box=frame["density_box"],
                    scattering=config.scene.cloud_media == "scattering",
                    orbit=config.camera.orbit)
    write_if_changed(ws.frame_pov(k), pov)


def _scenes_of_frames(frames: np.ndarray, run: "Pipeline", frame: dict) -> None:
    for k in frames:
        _write_scene(run, frame, k)


def _framing(run: "Pipeline") -> dict:
    """What every frame's scene shares: the whole movie's bounds, the point radius, the cloud's
    density box and grid, and each frame's own box and trunk roles."""
    config = run.config
    boxes, roles = read_bounds(run.ws.bounds)
    bounds = scene_bounds(boxes, config.dimension,
                          thickness=config.scene.cloud_thickness)
    extent = float(np.max((bounds[1] - bounds[0])[:2]))
    # Spheres about as wide as the spacing of points spread over the picture's area.
    radius = config.scene.point_radius * 0.45 * extent / np.sqrt(config.points.count)
    density_box, shape = None, None
    if config.style == "cloud":
        margin = 0.08 * extent
        density_box = bounds.copy()
        # Room for the blur around the points: across the picture, and through the depth of
        # a 3-D cloud (a 2-D one's depth is the rounded thickness, already inside the box).
        sides = 3 if config.dimension >= 3 else 2
        density_box[0, :sides] -= margin
        density_box[1, :sides] += margin
        shape = density_shape(density_box, config.dimension, config.scene.cloud_detail)
    return dict(roles=roles, bounds=bounds, boxes=boxes, radius=radius,
                density_box=density_box, shape=shape)


def compute_scenes(run: "Pipeline") -> None:
    """The whole stage at once, a share of the frames per core."""
    if run.config.style == "density":
        # No POV-Ray scene: each frame's IFS and framing for the density renderer.
        from .density_scenes import compute_density_scenes
        return compute_density_scenes(run)
    started = time.time()
    config = run.config
    interleaved_map(_scenes_of_frames, config.frames, run, _framing(run))
    run.say(f"scenes: {config.frames} frames ({config.style}), {time.time() - started:.1f} s")


def scene_frames(run: "Pipeline") -> Iterator[int]:
    """The stage frame by frame, in order, yielding each frame once its scene is written: the
    movie hands each one to POV-Ray at once, so the render starts on the first scene (in this
    process, beside the POV-Rays, rather than a share per core ahead of them)."""
    if run.config.style == "density":
        compute_scenes(run)
        yield from range(run.config.frames)
        return
    started = time.time()
    config = run.config
    frame = _framing(run)
    for k in range(config.frames):
        check_stop()         # a signal stops the scenes too, not only the POV-Rays
        _write_scene(run, frame, k)
        yield k
    run.say(f"scenes: {config.frames} frames ({config.style}), {time.time() - started:.1f} s, "
            "while rendering")
