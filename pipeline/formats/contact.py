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
    tiles = [read_image(path)[..., :3] for path in images]
    height, width = tiles[0].shape[:2]
    columns = max(1, min(columns, len(tiles)))
    rows = -(-len(tiles) // columns)
    canvas = np.full((rows * height + (rows + 1) * gap, columns * width + (columns + 1) * gap, 3),
                     background, dtype=np.float32)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        y, x = gap + r * (height + gap), gap + c * (width + gap)
        canvas[y:y + height, x:x + width] = tile[:height, :width]
    # zlib level 1: half the time of the default 6 (0.4 s against 0.8 s for 24 cloud frames),
    # for a file about 40% larger; the sheet is made after the last frame, beside ffmpeg.
    write_image(sheet, canvas, compression=1)
