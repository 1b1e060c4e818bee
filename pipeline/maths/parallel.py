"""Work on interleaved shares of independent items, one forked process per core.

The locus (rows of the grid) and the per-frame stages (frames) both split their items this way:
neighbouring items cost about the same, so interleaved shares balance, and forked workers
inherit everything computed so far instead of pickling it.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable

import numpy as np

__all__ = ["usable_cores", "interleaved_map"]


def usable_cores() -> int:
    """The cores this process may run on (an array task's share, not the whole node)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def interleaved_map(work: Callable[..., Any], count: int, *args: Any,
                    workers: int | None = None) -> list[tuple[np.ndarray, Any]]:
    """``work(share, *args)`` for interleaved shares of ``range(count)``, in parallel.

    Share ``i`` of ``w`` is ``arange(i, count, w)``; ``w`` is ``workers`` (default: the usable
    cores), at most ``count``.  Returns ``[(share, result), ...]`` in share order.  One share
    runs in this process, without a pool.
    """
    workers = max(1, min(workers or usable_cores(), count))
    shares = [np.arange(i, count, workers) for i in range(workers)]
    if workers == 1:
        return [(shares[0], work(shares[0], *args))]
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        results = list(pool.map(work, shares, *[[a] * workers for a in args]))
    return list(zip(shares, results))
