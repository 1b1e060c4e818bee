"""Writing outputs so that a killed run never leaves a half-written file that looks finished.

Every output is written to a temporary name in the same folder and renamed into place when
complete (``os.replace`` is atomic on POSIX), and a stage records that it finished by writing
its stamp last.  By hand rather than through a library: a dozen lines, and the temporary names
must keep the extension that POV-Ray and ffmpeg look at and never match a glob for finished
frames.

A write that fails (a full disk, a file-size limit, a read-only or vanished folder) raises
:class:`WriteError`, one line naming the file and the operating system's reason; the temporary
file is removed, so nothing is left in place and the stage that wrote it is not stamped.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

__all__ = ["WriteError", "atomic_path", "reporting", "write_atomic", "write_if_changed",
           "read_text_or_none"]


class WriteError(OSError):
    """A file could not be written: ``PATH: cannot be written: REASON`` on one line.

    An ``OSError`` (``errno`` and ``strerror`` are the system's when it gave them), so whatever
    handles file-system errors handles it, and it pickles whole (Dask sends it back).
    """

    def __init__(self, path: str | Path, reason: str, code: int | None = None):
        reason = " ".join(str(reason).split()) or "unknown error"
        super().__init__(code, reason)
        self.path = Path(path)

    def __str__(self) -> str:
        return f"{self.path}: cannot be written: {self.strerror}"

    def __reduce__(self):
        return (type(self), (self.path, self.strerror, self.errno))


@contextlib.contextmanager
def reporting(path: str | Path) -> Iterator[None]:
    """Turn a system error raised while writing ``path`` into a :class:`WriteError` for it.

    Errors without an errno (messages this package composed itself) pass through unchanged.
    """
    try:
        yield
    except WriteError:
        raise
    except OSError as exc:
        if exc.errno is None:
            raise
        raise WriteError(path, exc.strerror or str(exc), exc.errno) from exc


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    ``suffix`` keeps the extension that tools such as POV-Ray or ffmpeg look at (defaults to
    the target's own suffix).  The temporary name starts with '.' and contains '.partial', so
    no glob for finished frames ever matches it.

    The block writes the temporary file; wrap its writes in :func:`reporting` so that a failure
    names ``path``.  Creating the temporary file and renaming it are reported here.
    """
    path = Path(path)
    with reporting(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, temp = tempfile.mkstemp(prefix=f".{path.stem}.",
                                    suffix=f".partial{suffix or path.suffix}", dir=path.parent)
        os.close(fd)
    temp_path = Path(temp)
    try:
        with reporting(path):
            # mkstemp makes the file private (0600); outputs are ordinary files for every reader.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temp_path, 0o666 & ~umask)
        yield temp_path
        with reporting(path):
            os.replace(temp_path, path)
    finally:
        # Gone already once renamed; a failure to remove it must not hide the error above.
        with contextlib.suppress(OSError):
            temp_path.unlink()


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as temp, reporting(path):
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
