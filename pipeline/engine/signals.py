"""SIGINT and SIGTERM: stop everything at once, say so in one line, exit 130 or 143.

The command line (``pipeline.cli.main``) handles both signals the same way: the first one
kills every registered child process group (POV-Ray, ffmpeg: see
``pipeline.tools.children.register_child``), sets the stop flag that every render attempt checks
before it starts or is retried, and raises :class:`~pipeline.tools.children.Interrupted` (a
``KeyboardInterrupt``) in the main thread, which unwinds like Ctrl-C: temporary files are
removed on the way out and locks released.  Later signals only kill children again.

Standard library only: ``python -m pipeline render-frame`` installs these handlers too.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

from ..tools.children import Interrupted, request_stop, stop_requested

__all__ = ["STOP_SIGNALS", "stop_on_signals", "interrupted_status"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _handler(signum: int, frame) -> None:
    first = stop_requested() is None
    request_stop(signum)                 # kills the children before anything unwinds
    if first:
        raise Interrupted(signum)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM stop the run (see the module's docstring).

    A signal that was ignored when the process started (``nohup``, a shell's background job)
    stays ignored.  The previous handlers come back afterwards, unless a signal stopped the run
    (the process is on its way out: a second signal must not raise in the middle of that).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for signum in STOP_SIGNALS:
        current = signal.getsignal(signum)
        if current is not signal.SIG_IGN:
            previous[signum] = current
            signal.signal(signum, _handler)
    try:
        yield
    finally:
        if stop_requested() is None:
            for signum, handler in previous.items():
                signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def interrupted_status() -> int:
    """The exit status for a run stopped by a signal: 128 + its number (130 SIGINT, 143
    SIGTERM)."""
    return 128 + int(stop_requested() or signal.SIGINT)
