"""The locus stage: connectedness of T(u, v) over the (u, v) grid, to locus.npz."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ..formats.locus_npz import write_locus
from ..maths.locus import connectedness_locus

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_locus"]


def compute_locus(run: "Pipeline") -> None:
    settings = run.config.locus
    started = time.time()
    locus = connectedness_locus(run.family, resolution=settings.resolution,
                                tolerance=settings.tolerance, refine=settings.refine)
    seconds = time.time() - started
    write_locus(run.ws.locus_npz, locus)
    decided = int(locus.decided.sum()) if locus.decided is not None else locus.connected.size
    run.say(f"locus {locus.connected.shape[1]} x {locus.connected.shape[0]} "
            f"({settings.refine}): {locus.connected.mean():.0%} connected, {seconds:.1f} s, "
            f"{decided} cells decided ({decided / max(seconds, 1e-9):.0f} cells/s)")
