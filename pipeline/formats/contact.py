"""The contact sheet: evenly spaced frames of the movie tiled in one picture."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .images import read_image, write_image

__all__ = ["contact_sheet", "contact_frames"]


def contact_frames(frames: int, count: int) -> list[int]:
    """``count`` evenly spaced frame numbers from the first to the last."""
    count = max(1, min(count, frames))
    return sorted(set(np.rint(np.linspace(0, frames - 1, count)).astype(int).tolist()))


def contact_sheet(images: list[Path], sheet: Path, *, columns: int, gap: int = 4,
                  background: float = 0.1) -> None:
    """Tile the images in a grid (row by row, in order) and write the sheet."""
    # The frames' own 8-bit values, tiled as they are (as floats they came back to the same
    # bytes, through three copies of a sheet four times the size of the frames).
    tiles = [read_image(path, as_bytes=True)[..., :3] for path in images]
    height, width = tiles[0].shape[:2]
    columns = max(1, min(columns, len(tiles)))
    rows = -(-len(tiles) // columns)
    # The background's byte as write_image rounds a float32 value.
    shade = np.clip(np.rint(np.float64(np.float32(background)) * 255.0), 0, 255)
    canvas = np.full((rows * height + (rows + 1) * gap, columns * width + (columns + 1) * gap, 3),
                     shade, dtype=np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        y, x = gap + r * (height + gap), gap + c * (width + gap)
        canvas[y:y + height, x:x + width] = tile[:height, :width]
    # zlib level 1: half the time of the default 6 (0.4 s against 0.8 s for 24 cloud frames),
    # for a file about 40% larger; the sheet is made after the last frame, beside ffmpeg.
    write_image(sheet, canvas, compression=1)
