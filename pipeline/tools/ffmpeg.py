"""The movie: frames encoded to H.264 through ffmpeg-python."""

from __future__ import annotations

from pathlib import Path

import ffmpeg

from ..formats.files import atomic_path

__all__ = ["MovieError", "encode_movie"]


class MovieError(RuntimeError):
    """ffmpeg failed; carries the tail of its output."""


def encode_movie(frame_pattern: str, movie: Path, *, fps: int, crf: int, frames: int) -> None:
    """Encode frames 0 .. ``frames`` - 1 of ``frame_%04d.png`` into an MP4 that plays everywhere.

    Exactly ``frames`` are read, so frames left over from a longer earlier run are not.

    H.264 (libx264) in yuv420p needs even width and height (the scale filter rounds down to
    even, a no-op for the config's even sizes); ``+faststart`` moves the index to the front so
    the movie starts playing before it has downloaded.
    """
    with atomic_path(movie, suffix=".mp4") as temp:
        stream = (ffmpeg.input(frame_pattern, framerate=fps, start_number=0)
                  .filter("scale", "trunc(iw/2)*2", "trunc(ih/2)*2")
                  .output(str(temp), vcodec="libx264", pix_fmt="yuv420p", crf=crf, r=fps,
                          preset="medium", movflags="+faststart", an=None, vframes=frames)
                  .overwrite_output())
        try:
            stream.run(capture_stdout=True, capture_stderr=True)
        except ffmpeg.Error as exc:
            tail = (exc.stderr or b"").decode(errors="replace").strip().splitlines()[-6:]
            raise MovieError(f"ffmpeg failed writing {movie}: {' | '.join(tail)}") from None
        except FileNotFoundError:
            raise MovieError("ffmpeg not found: install it (apt-get install -y ffmpeg)") from None
