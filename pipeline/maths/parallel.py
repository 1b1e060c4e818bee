"""Work on interleaved shares of independent items, one forked process per core.

The locus (rows of the grid) and the per-frame stages (frames) both split their items this way:
neighbouring items cost about the same, so interleaved shares balance, and forked workers
inherit everything computed so far instead of pickling it.

The calling process works on the first share itself, and each other share has a process
forked for it alone, which hands its result back through a pipe.  A film calls this half a
dozen times before its first frame; a pool of workers (``concurrent.futures``) cost 15 to
20 ms a call on two cores, about three times what the forks do.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
from typing import Any, Callable

import numpy as np

__all__ = ["usable_cores", "interleaved_map", "results_in_order"]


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
    cores), at most ``count``.  Returns ``[(share, result), ...]`` in share order.  Share 0
    runs in this process; with one share, nothing is forked.

    An exception in any share is raised here (the first share's first); a worker that ends
    without its result (killed) raises ChildProcessError.  When this process stops on an
    exception or a signal, its workers are ended before it goes on.
    """
    workers = max(1, min(workers or usable_cores(), count))
    shares = [np.arange(i, count, workers) for i in range(workers)]
    if workers == 1:
        return [(shares[0], work(shares[0], *args))]
    _flush_output()                             # or a worker would print it again
    forked: list[tuple[int, int]] = []          # (pid, the read end of its pipe)
    try:
        for share in shares[1:]:
            read_end, write_end = os.pipe()
            pid = os.fork()
            if pid == 0:                        # never returns
                os.close(read_end)
                _worker(work, share, args, write_end)
            os.close(write_end)
            forked.append((pid, read_end))
        results = [work(shares[0], *args)]
        while forked:
            results.append(_result(work, *forked.pop(0)))
    finally:
        for pid, read_end in forked:             # on the way out: end what is left
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            os.close(read_end)
    return list(zip(shares, results))


def results_in_order(work: Callable[..., list], count: int, *args: Any,
                     workers: int | None = None) -> list:
    """Item by item, in order, the results of ``work(share, *args)``, which returns a list
    with one result for each item of its share (`interleaved_map`'s shares)."""
    out: list = [None] * count
    for share, results in interleaved_map(work, count, *args, workers=workers):
        for index, result in zip(share, results):
            out[index] = result
    return out


def _flush_output() -> None:
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:          # None: the descriptor was closed when Python started
            stream.flush()


def _worker(work: Callable[..., Any], share: np.ndarray, args: tuple, pipe: int) -> None:
    """The forked process of one share: its result, or its exception, pickled into ``pipe``;
    then it exits at once (nothing of its parent's unwinds or is cleaned up twice)."""
    status = 0
    try:
        # The parent's handlers stop the whole run (they kill the programs it started); here
        # SIGTERM ends this process alone, and Ctrl-C interrupts the work as in any program.
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            outcome = (True, work(share, *args))
        except BaseException as exc:            # a signal's Interrupted too: handed back
            outcome, status = (False, exc), 1
        try:
            data = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
            if status:
                pickle.loads(data)              # an exception must come back as itself
        except Exception as exc:                # a result or exception pickle cannot take
            data = pickle.dumps((False, RuntimeError(
                f"{type(outcome[1]).__name__}: {outcome[1]}" if status
                else f"{type(exc).__name__}: {exc}")))
            status = 1
        with open(pipe, "wb") as out:
            out.write(data)
    except BaseException:
        status = 1
    finally:
        with contextlib.suppress(BaseException):
            _flush_output()
        os._exit(status)


def _result(work: Callable[..., Any], pid: int, read_end: int) -> Any:
    """The result a worker hands back (its exception raised here), once it has exited."""
    try:
        with open(read_end, "rb", closefd=False) as pipe:
            data = pipe.read()
    except BaseException:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
        raise
    finally:
        os.close(read_end)
        _, status = os.waitpid(pid, 0)
    if not data:
        how = (f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
               if os.WIFSIGNALED(status) else f"exit status {os.waitstatus_to_exitcode(status)}")
        raise ChildProcessError(f"a worker process of {getattr(work, '__name__', 'a stage')} "
                                f"ended without its result ({how})")
    ok, value = pickle.loads(data)
    if not ok:
        raise value
    return value
