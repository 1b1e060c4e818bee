"""Image reading and writing through OpenImageIO."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .files import atomic_path

__all__ = ["read_image", "write_image"]


def read_image(path: str | Path) -> np.ndarray:
    """Pixels as a float32 (height, width, channels) array in [0, 1]."""
    image = oiio.ImageInput.open(str(path))
    if image is None:
        raise OSError(f"{path}: cannot be read as an image ({oiio.geterror()})")
    try:
        pixels = image.read_image(format="float")
    finally:
        image.close()
    if pixels is None:
        raise OSError(f"{path}: cannot be read as an image ({oiio.geterror()})")
    return np.asarray(pixels, dtype=np.float32)


def write_image(path: str | Path, pixels: np.ndarray) -> None:
    """Write an (height, width, channels) array as an 8-bit image, atomically.

    Floats are taken as [0, 1]; uint8 as they are.
    """
    pixels = np.ascontiguousarray(pixels)
    if pixels.dtype != np.uint8:
        pixels = np.clip(np.rint(np.asarray(pixels, dtype=np.float64) * 255.0), 0, 255)
        pixels = pixels.astype(np.uint8)
    height, width, channels = pixels.shape
    with atomic_path(path) as temp:
        out = oiio.ImageOutput.create(str(path))
        if out is None:
            raise OSError(f"{path}: no image format for this file name (use .png)")
        spec = oiio.ImageSpec(width, height, channels, oiio.UINT8)
        if not out.open(str(temp), spec):
            raise OSError(f"{temp}: cannot be written ({out.geterror()})")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise OSError(f"{temp}: cannot be written ({out.geterror()})")
