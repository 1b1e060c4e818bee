"""Image reading and writing through OpenImageIO.

OpenImageIO reports some failures only through ``has_error`` (a PNG whose writes hit a full
disk still returns True from ``write_image`` and ``close``), so every call here checks it too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .files import WriteError, atomic_path
from .png import png_problem

__all__ = ["read_image", "write_image", "image_problem"]

def _one_line(text: str) -> str:
    """The first line of a library's message, for messages that must fit one line."""
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    return lines[0] if lines else ""


def _errors(item) -> str:
    """What OpenImageIO recorded against ``item`` (an ImageInput or ImageOutput), cleared."""
    flag = item.has_error
    return item.geterror() if (flag() if callable(flag) else flag) else ""


def read_image(path: str | Path, *, as_bytes: bool = False) -> np.ndarray:
    """Pixels as a float32 (height, width, channels) array in [0, 1], or with ``as_bytes``
    an 8-bit image's own values as uint8."""
    image = oiio.ImageInput.open(str(path))
    if image is None:
        raise OSError(f"{path}: cannot be read as an image ({_one_line(oiio.geterror())})")
    try:
        pixels = image.read_image(format="uint8" if as_bytes else "float")
        error = _errors(image)
    finally:
        image.close()
    if pixels is None or error:
        raise OSError(f"{path}: cannot be read as an image "
                      f"({_one_line(error or oiio.geterror()) or 'no pixels'})")
    return np.asarray(pixels, dtype=np.uint8 if as_bytes else np.float32)


def image_problem(path: str | Path, width: int, height: int) -> str | None:
    """Why the image at ``path`` is not a complete ``width`` x ``height`` image, or None.

    Complete means OpenImageIO decodes every pixel without an error (and, for a ``.png``, that
    the file is a PNG whose every chunk is whole and passes its CRC).  The answer reads after
    the file's name: ``frames/frame_0004.png is truncated: ...``.
    """
    path = Path(path)
    if path.suffix.lower() == ".png":
        # Checked before the decoder sees the file, so that a damaged frame is described
        # exactly and libpng does not print its own complaint on stderr.
        if not path.is_file():
            return "is missing"
        problem = png_problem(path, width, height)
        if problem:
            return problem
    elif not path.is_file():
        return "is missing"
    image = oiio.ImageInput.open(str(path))
    if image is None:
        return f"cannot be read as an image ({_one_line(oiio.geterror())})"
    try:
        spec = image.spec()
        if (spec.width, spec.height) != (width, height):
            return f"is {spec.width} x {spec.height}, not the configured {width} x {height}"
        pixels = image.read_image()
        error = _errors(image)
    finally:
        image.close()
    if pixels is None or error:
        return f"does not decode completely ({_one_line(error or oiio.geterror()) or 'no pixels'})"
    return None


def write_image(path: str | Path, pixels: np.ndarray, *, compression: int | None = None) -> None:
    """Write an (height, width, channels) array as an 8-bit image, atomically.

    Floats are taken as [0, 1]; uint8 as they are.  ``compression`` is zlib's level for a PNG
    (OpenImageIO's default, 6, when None): a film's frames written by the hundred take 1.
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
        if compression is not None:
            spec.attribute("png:compressionLevel", int(compression))
        ok = bool(out.open(str(temp), spec)) and bool(out.write_image(pixels))
        error = _errors(out) or ("" if ok else out.geterror())
        ok = bool(out.close()) and ok
        error = error or _errors(out)
        if ok and not error:
            # Read back: what is renamed into place must be the whole image.  A PNG's check
            # inflates all of it and checks every chunk, which is complete for a file this
            # library has just written (decoding it again as well took the contact sheet
            # 0.08 s, after the last frame).
            error = (png_problem(temp, width, height) if Path(path).suffix.lower() == ".png"
                     else image_problem(temp, width, height)) or ""
        if not ok or error:
            refused = _system_refusal(temp)
            if refused is not None:
                raise WriteError(path, refused.strerror or str(refused), refused.errno)
            raise WriteError(path, _one_line(error) or "the image library gave no reason")


def _system_refusal(temp: Path) -> OSError | None:
    """The operating system's error that stopped an image write, found by meeting it again.

    OpenImageIO says only "could only write 3935/8192 bytes", not why.  Appending to the
    temporary file (which is removed afterwards) meets the same full disk, quota or file-size
    limit, and Python gives its errno and reason.  None when the append succeeds: the failure
    was not the file system's.
    """
    try:
        with open(temp, "ab") as handle:
            handle.write(bytes(1 << 16))
    except OSError as exc:
        return exc
    return None
