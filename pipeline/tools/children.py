"""The external programs a run has started, and stopping them all at once.

Every external program the pipeline starts (POV-Ray, ffmpeg) is registered while it runs, so
that a signal (``pipeline.engine.signals``) can kill them all within moments.  Children are
started in their own session (``start_new_session=True``) so that killing one kills its whole
process group, and so that a terminal's Ctrl-C reaches only this process, which decides.

Standard library only.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading

__all__ = ["Interrupted", "kill_process_group", "register_child", "unregister_child",
           "request_stop", "stop_requested", "clear_stop", "check_stop"]


class Interrupted(KeyboardInterrupt):
    """A signal asked this process to stop: no further POV-Ray run, no retry.

    A ``KeyboardInterrupt``, so that everything that unwinds on Ctrl-C unwinds on it too.
    """

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    def __reduce__(self):       # from a forked worker to its parent (pipeline.maths.parallel)
        return Interrupted, (self.signum,)


_children: set[subprocess.Popen] = set()
# Re-entrant: the signal handler runs in the main thread, which may hold it already.
_children_lock = threading.RLock()
_stop_signal: int | None = None


def kill_process_group(process: subprocess.Popen) -> None:
    """SIGKILL ``process`` and its process group (its own group when started with
    ``start_new_session=True``, else the process alone)."""
    if process.returncode is not None:          # reaped: its pid may belong to another now
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        if os.getpgid(process.pid) == process.pid:
            os.killpg(process.pid, signal.SIGKILL)
            return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        process.kill()


def register_child(process: subprocess.Popen) -> None:
    """Kill ``process`` (and its process group) when the run is stopped by a signal.

    Killed at once when a stop was already requested (it started just after the signal).
    """
    with _children_lock:
        _children.add(process)
        stopping = _stop_signal is not None
    if stopping:
        kill_process_group(process)


def unregister_child(process: subprocess.Popen) -> None:
    with _children_lock:
        _children.discard(process)


def request_stop(signum: int = signal.SIGINT) -> None:
    """Stop the run: kill every registered child and let no attempt start or be retried."""
    global _stop_signal
    with _children_lock:
        if _stop_signal is None:
            _stop_signal = signum
        children = list(_children)
    for process in children:
        kill_process_group(process)


def stop_requested() -> int | None:
    """The signal that stopped the run, or None."""
    return _stop_signal


def clear_stop() -> None:
    """Forget a stop (for a library caller that handled the interruption and goes on)."""
    global _stop_signal
    with _children_lock:
        _stop_signal = None


def check_stop() -> None:
    """Raise :class:`Interrupted` when a stop was requested."""
    if _stop_signal is not None:
        raise Interrupted(_stop_signal)
