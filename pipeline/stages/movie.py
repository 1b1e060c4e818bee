"""The movie stage: the contact sheet, then the frames encoded to NAME.mp4."""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

from ..formats.contact import contact_frames, contact_sheet
from ..formats.errors import StageFailed
from ..formats.images import image_problem
from ..tools.ffmpeg import MovieError, encode_movie

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_movie"]


# At most this many bad frames are named in the one line that reports them.
_NAMED = 3


def check_frames(run: "Pipeline") -> None:
    """Every frame the movie reads decodes completely at the configured size, or StageFailed.

    The render stage re-renders frames that fail this check before the movie stage runs; a
    frame that still fails here stops the movie rather than being dropped (ffmpeg would show
    its neighbour twice) or shown damaged.
    """
    config, ws = run.config, run.ws
    width, height = config.render.width, config.render.height

    def problem_of(k: int) -> str | None:
        png = ws.frame_png(k)
        try:
            st = png.stat()
        except OSError:
            st = None
        if st is not None and run.verified_frames.get(str(png)) == (st.st_mtime_ns, st.st_size):
            return None         # rendered and decoded whole by this process, unchanged since
        return image_problem(png, width, height)

    bad = [(k, problem) for k in range(config.frames) if (problem := problem_of(k))]
    if bad:
        named = "; ".join(f"frame {k}: {ws.frame_png(k)} {problem}" for k, problem in bad[:_NAMED])
        more = f"; and {len(bad) - _NAMED} more" if len(bad) > _NAMED else ""
        raise StageFailed(f"{len(bad)} frame(s) cannot go into the movie: {named}{more}")


def compute_movie(run: "Pipeline") -> None:
    config, ws = run.config, run.ws
    started = time.time()
    check_frames(run)
    # ffmpeg encodes while this process makes the contact sheet beside it (the sheet's decoding
    # and scaling would otherwise be seconds of the movie's wall time outside ffmpeg); the movie
    # is renamed into place only when ffmpeg is done, and the stamp only after both.
    encoding: dict = {}

    def encode() -> None:
        began = time.time()
        try:
            encode_movie(ws.frames_dir, ws.movie, fps=config.fps, crf=config.movie.crf,
                         frames=config.frames)
        except BaseException as exc:        # raised on this stage's own thread below
            encoding["error"] = exc
        encoding["seconds"] = time.time() - began

    encoder = threading.Thread(target=encode, name="ffmpeg")
    encoder.start()
    try:
        chosen = contact_frames(config.frames, config.movie.contact_frames)
        contact_sheet([ws.frame_png(k) for k in chosen], ws.contact,
                      columns=config.movie.contact_columns)
    finally:
        encoder.join()
    error = encoding.get("error")
    if isinstance(error, MovieError):
        raise StageFailed(str(error)) from None
    if error is not None:
        raise error
    run.record_time("ffmpeg", encoding["seconds"])
    run.say(f"movie: {ws.movie} ({config.frames} frames at {config.fps} fps), "
            f"{time.time() - started:.1f} s")
