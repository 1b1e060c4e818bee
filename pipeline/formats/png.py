"""Is a PNG whole?  A complete decode check with zlib, standard library only.

By hand, with zlib, rather than with OpenImageIO: this runs in the per-frame command (which
must start fast; importing OpenImageIO costs ~25 ms of its ~60 ms), in every worker thread and
on every frame before the movie.  It is also stricter: OpenImageIO (libpng) reads a file whose
IEND chunk was cut off without complaint, and writes libpng's errors to stderr.  Every chunk's
CRC is checked, the size is IHDR's, and the image data must inflate to exactly the bytes that
size needs, with valid filter bytes (tests/test_render_faults.py checks it against OpenImageIO).
"""

from __future__ import annotations

import io
import zlib
from pathlib import Path

__all__ = ["png_problem", "png_bytes_problem", "png_end"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
# Adam7 passes: first column, first row, column step, row step.
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2),
          (0, 1, 1, 2))


def _image_bytes(width: int, height: int, bits_per_pixel: int, interlaced: bool) -> int:
    """The inflated size of the image data: each row is a filter byte and its packed pixels."""
    def rows(w: int, h: int) -> int:
        return h * (1 + (w * bits_per_pixel + 7) // 8) if w and h else 0
    if not interlaced:
        return rows(width, height)
    return sum(rows((width - x0 + dx - 1) // dx, (height - y0 + dy - 1) // dy)
               for x0, y0, dx, dy in _ADAM7)


def png_problem(path: str | Path, width: int, height: int) -> str | None:
    """Why ``path`` is not a complete ``width`` x ``height`` PNG; None when it is one.

    >>> png_problem("/nonexistent.png", 16, 16)
    'cannot be read (No such file or directory)'
    """
    try:
        with open(path, "rb") as f:
            return _png_stream_problem(f, width, height)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"


def png_bytes_problem(data: bytes, width: int, height: int) -> str | None:
    """:func:`png_problem` for a PNG held in memory."""
    return _png_stream_problem(io.BytesIO(data), width, height)


def png_end(data: bytes | bytearray, start: int = 0) -> int | None:
    """Where the PNG that begins at ``start`` of ``data`` ends (after its IEND chunk), from its
    chunks' lengths alone; None while it is incomplete, or when it does not begin as a PNG.
    (Several PNGs one after another in a stream: each one's end is the next one's start.)"""
    if data[start:start + 8] != _PNG_SIGNATURE:
        return None
    at = start + 8
    while at + 8 <= len(data):
        end = at + 12 + int.from_bytes(data[at:at + 4], "big")   # length, type, data, CRC
        if end > len(data):
            return None
        if data[at + 4:at + 8] == b"IEND":
            return end
        at = end
    return None


def _png_stream_problem(f, width: int, height: int) -> str | None:
    if f.read(8) != _PNG_SIGNATURE:
        return "is not a PNG file"
    header = None
    inflate = zlib.decompressobj()
    expected = produced = 0
    stride = 0                  # row length, for the filter-byte check (non-interlaced only)
    needs_palette = False
    while True:
        head = f.read(8)
        if len(head) < 8:
            return "is truncated (no IEND chunk)"
        length, kind = int.from_bytes(head[:4], "big"), head[4:]
        if length > 0x7FFFFFFF:
            return f"has a chunk of impossible length {length}"
        data = f.read(length)
        crc = f.read(4)
        if len(data) < length or len(crc) < 4:
            return f"is truncated (in a {kind.decode('latin-1')!r} chunk)"
        if zlib.crc32(kind + data) != int.from_bytes(crc, "big"):
            return f"is damaged (bad CRC in a {kind.decode('latin-1')!r} chunk)"
        if header is None:
            if kind != b"IHDR" or length != 13:
                return "does not start with an IHDR chunk"
            w, h = int.from_bytes(data[:4], "big"), int.from_bytes(data[4:8], "big")
            depth, colour, _, _, interlace = data[8:13]
            if colour not in _CHANNELS or depth not in _DEPTHS[colour] or interlace > 1:
                return f"has an invalid IHDR (bit depth {depth}, colour type {colour})"
            if (w, h) != (width, height):
                return f"is {w} x {h}, not {width} x {height}"
            header = data
            bits = depth * _CHANNELS[colour]
            expected = _image_bytes(w, h, bits, bool(interlace))
            stride = 0 if interlace else 1 + (w * bits + 7) // 8
            needs_palette = colour == 3
            continue
        if kind == b"PLTE":
            needs_palette = False
        elif kind == b"IDAT":
            if needs_palette:
                return "has no palette before its image data"
            while data and not inflate.eof:
                try:
                    out = inflate.decompress(data, 1 << 20)
                except zlib.error as exc:
                    return f"has corrupt image data ({exc})"
                if stride and out:
                    filters = out[(-produced) % stride::stride]
                    if filters and max(filters) > 4:
                        return "has corrupt image data (bad filter byte)"
                produced += len(out)
                if produced > expected:
                    return "has more image data than its size allows"
                data = inflate.unconsumed_tail
        elif kind == b"IEND":
            if not inflate.eof or produced != expected:
                return f"has incomplete image data ({produced} of {expected} bytes)"
            return None
