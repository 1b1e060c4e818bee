"""Writing outputs so that a killed run never leaves a half-written file that looks finished.

Every output is written to a temporary name in the same folder and renamed into place when
complete (``os.replace`` is atomic on POSIX), and a stage records that it finished by writing
its stamp last.  By hand rather than through a library: a dozen lines, and the temporary names
must keep the extension that POV-Ray and ffmpeg look at and never match a glob for finished
frames.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

__all__ = ["atomic_path", "write_atomic", "write_if_changed", "read_text_or_none"]


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    ``suffix`` keeps the extension that tools such as POV-Ray or ffmpeg look at (defaults to
    the target's own suffix).  The temporary name starts with '.' and contains '.partial', so
    no glob for finished frames ever matches it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".partial{suffix or path.suffix}",
                                dir=path.parent)
    os.close(fd)
    temp_path = Path(temp)
    # mkstemp makes the file private (0600); outputs are ordinary files for every reader.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temp_path, 0o666 & ~umask)
    try:
        yield temp_path
        os.replace(temp_path, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            temp_path.unlink()


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as temp:
        if isinstance(data, str):
            temp.write_text(data, encoding="utf-8")
        else:
            temp.write_bytes(data)


def write_if_changed(path: str | Path, data: str | bytes) -> bool:
    """Write ``data`` only when it differs, so the file's mtime means "content changed".

    Make decides staleness by mtimes and the pipeline by content; writing only changes keeps
    the two in agreement.  Returns True when the file was (re)written.
    """
    try:
        current = Path(path).read_bytes()
    except (FileNotFoundError, NotADirectoryError):
        current = None
    if current == (data.encode("utf-8") if isinstance(data, str) else data):
        return False
    write_atomic(path, data)
    return True


def read_text_or_none(path: str | Path) -> str | None:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (FileNotFoundError, NotADirectoryError):
        return None
