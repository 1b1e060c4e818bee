"""The locus stage: connectedness of each segment's T(u, v) over the (u, v) grid, to
locus.npz (locus_KK.npz for each segment of a film of several)."""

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
    for k, family in enumerate(run.sequence.families):
        started = time.time()
        locus = connectedness_locus(family, resolution=settings.resolution,
                                    tolerance=settings.tolerance, refine=settings.refine)
        seconds = time.time() - started
        write_locus(run.ws.locus_npz(k), locus)
        decided = (int(locus.decided.sum()) if locus.decided is not None
                   else locus.connected.size)
        which = f" {k}" if run.ws.segments > 1 else ""
        run.say(f"locus{which} {locus.connected.shape[1]} x {locus.connected.shape[0]} "
                f"({settings.refine}): {locus.connected.mean():.0%} connected, "
                f"{seconds:.1f} s, {decided} cells decided "
                f"({decided / max(seconds, 1e-9):.0f} cells/s)")
