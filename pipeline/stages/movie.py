"""The movie stage: the contact sheet, then the frames encoded to NAME.mp4."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ..formats.contact import contact_frames, contact_sheet
from ..formats.errors import StageFailed
from ..tools.ffmpeg import MovieError, encode_movie

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_movie"]


def compute_movie(run: "Pipeline") -> None:
    config, ws = run.config, run.ws
    started = time.time()
    # The contact sheet first and the movie last: the movie is what a person waits for, so it
    # appears only when everything else of the stage is there.
    chosen = contact_frames(config.frames, config.movie.contact_frames)
    contact_sheet([ws.frame_png(k) for k in chosen], ws.contact,
                  columns=config.movie.contact_columns)
    try:
        encode_movie(str(ws.frames_dir / "frame_%04d.png"), ws.movie, fps=config.fps,
                     crf=config.movie.crf, frames=config.frames)
    except MovieError as exc:
        raise StageFailed(str(exc)) from None
    run.say(f"movie: {ws.movie} ({config.frames} frames at {config.fps} fps), "
            f"{time.time() - started:.1f} s")
