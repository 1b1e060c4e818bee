"""The movie: frames encoded to H.264 through ffmpeg-python.

ffmpeg never sees the output folder's name, which may hold anything the file system allows
(``%``, which its image2 demuxer reads as a pattern, quotes, ``#``, spaces, non-ASCII): it runs
in the frames' folder, reads ``frame_%04d.png`` there and writes the movie by a relative
``file:`` name.  It can exit 0 after failing to write the movie's index (a full disk), so its
errors are read too, and the movie is put in place only when ffprobe counts exactly the frames
asked for.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
from pathlib import Path

import ffmpeg

from ..formats.files import atomic_path
from .children import kill_process_group, register_child, unregister_child

__all__ = ["MovieError", "encode_movie", "count_frames", "FRAME_PATTERN"]

# workspace.frame_name's file names (frame_0000.png, ...) in image2's pattern syntax.
FRAME_PATTERN = "frame_%04d.png"

# The operating system's reasons a write fails, as ffmpeg prints them (strerror).
_SYSTEM_REASONS = [os.strerror(code) for code in (
    errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO, errno.EROFS, errno.EACCES, errno.EPERM)]


class MovieError(RuntimeError):
    """ffmpeg failed, or its movie is not the one asked for; the message is one line."""


def start_process(args: list[str], cwd: Path) -> subprocess.Popen:
    """Start ffmpeg or ffprobe: the one place this module creates a child process.

    In a session of its own and registered, so that a signal kills it with the rest of the run.
    """
    process = subprocess.Popen(args, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, start_new_session=True)
    register_child(process)
    return process


def _run(args: list[str], cwd: Path) -> tuple[int, str, str]:
    """Run a command to the end: its exit status, stdout and stderr."""
    try:
        process = start_process(args, cwd)
    except FileNotFoundError as exc:
        if exc.filename == args[0]:
            raise MovieError(f"{args[0]} not found: install it (apt-get install -y ffmpeg)") \
                from None
        raise MovieError(f"{cwd}: missing, so {args[0]} cannot run there") from None
    try:
        out, err = process.communicate()
    except BaseException:           # Ctrl-C, or anything else: never leave it running
        kill_process_group(process)
        process.wait()
        raise
    finally:
        unregister_child(process)
    return (process.returncode, out.decode("utf-8", errors="replace"),
            err.decode("utf-8", errors="replace"))


def _encode_args(output: str, *, fps: int, crf: int, frames: int) -> list[str]:
    """The ffmpeg command: FRAME_PATTERN (in the working folder) to ``output``."""
    stream = (ffmpeg.input(FRAME_PATTERN, f="image2", framerate=fps, start_number=0)
              .filter("scale", "trunc(iw/2)*2", "trunc(ih/2)*2")
              .output(output, f="mp4", vcodec="libx264", pix_fmt="yuv420p", crf=crf, r=fps,
                      preset="medium", movflags="+faststart", an=None, vframes=frames)
              # -xerror: a frame that fails to decode stops ffmpeg, rather than being dropped
              # and its neighbour shown twice.
              .global_args("-nostdin", "-hide_banner", "-loglevel", "error", "-xerror")
              .overwrite_output())
    return stream.compile()


def _lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip()]


def _system_failure(movie: Path, lines: list[str], output: str, status: int) -> str | None:
    """One line for a write the operating system refused, when ffmpeg's output has one."""
    if status == -signal.SIGXFSZ:       # a file-size limit: the default action kills ffmpeg
        return (f"{movie}: cannot be written: {os.strerror(errno.EFBIG)} (ffmpeg was stopped "
                f"by SIGXFSZ: the file-size limit, ulimit -f)")
    for line in lines:
        for reason in _SYSTEM_REASONS:
            if reason in line:
                said = line.replace(output, movie.name)
                return f"{movie}: cannot be written: {reason} (ffmpeg: {said})"
    for line in lines:
        if line.startswith(("Error writing", "Error closing")):
            return f"{movie}: cannot be written (ffmpeg: {line.replace(output, movie.name)})"
    return None


def count_frames(movie: str | Path, cwd: Path | None = None, *,
                 shown: Path | None = None) -> int:
    """The number of video frames ffprobe decodes from ``movie``.

    ffprobe runs in ``cwd`` (default: the movie's folder) and reads the movie by a relative
    name; ``shown`` is the name an error gives it (default: ``movie``).
    """
    movie = Path(movie)
    cwd = Path(cwd) if cwd is not None else movie.parent
    shown = shown or movie
    name = "file:" + os.path.relpath(movie, cwd)
    status, out, err = _run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                             "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", name],
                            cwd)
    try:
        if status != 0:
            raise ValueError
        return int(out.strip().splitlines()[0].strip().rstrip(","))
    except (ValueError, IndexError):
        said = " | ".join(line.replace(name, shown.name) for line in _lines(err)[-3:])
        raise MovieError(f"{shown}: ffprobe cannot count its frames "
                         f"({said or f'exit status {status}'})") from None


def encode_movie(frames_dir: str | Path, movie: Path, *, fps: int, crf: int,
                 frames: int) -> None:
    """Encode frame_0000.png .. of ``frames_dir`` into an MP4 that plays everywhere.

    Exactly ``frames`` are read, so frames left over from a longer earlier run are not, and the
    movie is renamed into place only when it holds exactly ``frames`` frames.

    H.264 (libx264) in yuv420p needs even width and height (the scale filter rounds down to
    even, a no-op for the config's even sizes); ``+faststart`` moves the index to the front so
    the movie starts playing before it has downloaded.
    """
    frames_dir, movie = Path(frames_dir).resolve(), Path(movie).resolve()
    with atomic_path(movie, suffix=".mp4") as temp:
        output = "file:" + os.path.relpath(temp, frames_dir)
        status, _, err = _run(_encode_args(output, fps=fps, crf=crf, frames=frames), frames_dir)
        lines = _lines(err)
        failure = _system_failure(movie, lines, output, status)
        if failure:
            raise MovieError(failure)
        if status != 0:
            tail = " | ".join(line.replace(output, movie.name) for line in lines[-4:])
            if not tail:
                tail = (f"killed by signal {-status}" if status < 0 else f"exit status {status}")
            raise MovieError(f"ffmpeg failed writing {movie}: {tail}")
        counted = count_frames(temp, frames_dir, shown=movie)
        if counted != frames:
            raise MovieError(f"{movie}: ffmpeg wrote {counted} frames, not the config's "
                             f"{frames}; the movie is not put in place")
