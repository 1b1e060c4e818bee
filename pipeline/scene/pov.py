"""The text of one frame's .pov: numeric declarations and the style's #include, nothing else."""

from __future__ import annotations

import numpy as np

from .framing import camera_angle

__all__ = ["frame_pov", "vector"]


def vector(values) -> str:
    """An SDL vector literal <x, y, z> of numbers (never text)."""
    return "<" + ", ".join(f"{float(x):.6g}" for x in values) + ">"


def frame_pov(*, frame: int, frames: int, style: str, dimension: int, roles: np.ndarray,
              bounds: np.ndarray, frame_box: np.ndarray, seed: int, point_radius: float,
              data_file: str, density_box: np.ndarray | None = None,
              scattering: bool = False, orbit: float = 0.0) -> str:
    """The text of one frame's .pov: declarations and the style's #include, nothing else.

    ``orbit`` (degrees over the film) turns the camera about the vertical axis: the frame
    declares CameraOrbit and this frame's CameraAngle.  A film without one declares neither,
    so its scenes are exactly those of a fixed camera.
    """
    lines = [
        "// Generated per frame: numbers only; the scene itself is in the style file.",
        "#version 3.7;",
        f"#declare FrameIndex = {int(frame)};",
        f"#declare FrameCount = {int(frames)};",
        f"#declare Dimension = {int(dimension)};",
        f"#declare MapCount = {len(roles)};",
        f"#declare MapRole = array[{len(roles)}] {{"
        + ", ".join(f"{float(r):.6g}" for r in roles) + "};",
        f"#declare BoundsMin = {vector(bounds[0])};",
        f"#declare BoundsMax = {vector(bounds[1])};",
        f"#declare FrameMin = {vector(frame_box[0])};",
        f"#declare FrameMax = {vector(frame_box[1])};",
        f"#declare Seed = {int(seed)};",
        f"#declare PointRadius = {float(point_radius):.6g};",
    ]
    if density_box is not None:
        lines += [f"#declare DensityMin = {vector(density_box[0])};",
                  f"#declare DensityMax = {vector(density_box[1])};"]
    if scattering:
        lines.append("#declare CloudScattering = 1;")
    if orbit != 0:
        lines += [f"#declare CameraOrbit = {float(orbit):.6g};",
                  f"#declare CameraAngle = {camera_angle(frame, frames, orbit):.6g};"]
    if not all(c.isalnum() or c in "._-" for c in data_file):
        raise ValueError(f"unsafe data file name for SDL: {data_file!r}")
    lines += [f'#declare DataFile = "{data_file}";', f'#include "{style}.inc"', ""]
    return "\n".join(lines)
