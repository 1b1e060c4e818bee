"""interleaved_map: shares in order, the first in this process, and every way a share can end
(an exception, a signal, a kill) handed back here, with no worker left behind."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from pipeline.maths.parallel import interleaved_map, results_in_order
from pipeline.tools.children import Interrupted

from .conftest import REPO


def _where(share, scale):
    return os.getpid(), share * scale


def test_shares_interleave_in_order_and_the_first_runs_here():
    results = interleaved_map(_where, 7, 10, workers=3)
    assert [s.tolist() for s, _ in results] == [[0, 3, 6], [1, 4], [2, 5]]
    assert [r[1].tolist() for _, r in results] == [[0, 30, 60], [10, 40], [20, 50]]
    pids = [r[0] for _, r in results]
    assert pids[0] == os.getpid() and len(set(pids)) == 3


def _labelled(share, prefix):
    return [f"{prefix}{k}:{os.getpid()}" for k in share]


def test_results_come_back_item_by_item_in_order():
    results = results_in_order(_labelled, 5, "item ", workers=2)
    assert [r.split(":")[0] for r in results] == [f"item {k}" for k in range(5)]
    assert len({r.split(":")[1] for r in results}) == 2       # both shares did their part


def test_one_share_forks_nothing():
    ((share, (pid, values)),) = interleaved_map(_where, 3, 1, workers=1)
    assert pid == os.getpid() and share.tolist() == values.tolist() == [0, 1, 2]
    ((_, (pid, _)),) = interleaved_map(_where, 1, 1, workers=4)     # never more than items
    assert pid == os.getpid()


def _fails_in_worker(share):
    if share[0] == 1:
        raise ValueError(f"share {share.tolist()} cannot")
    return share


def test_a_workers_exception_is_raised_here():
    with pytest.raises(ValueError, match=r"share \[1, 3\] cannot"):
        interleaved_map(_fails_in_worker, 4, workers=2)


class _Unpicklable(Exception):
    def __init__(self, message):
        super().__init__(message)
        self.lock = threading.Lock()        # pickle refuses it, whatever else is installed


def _fails_oddly(share):
    if share[0] == 1:
        raise _Unpicklable("held a lock")
    return share


def test_an_exception_pickle_cannot_take_comes_back_by_its_name_and_message():
    with pytest.raises(RuntimeError, match="^_Unpicklable: held a lock$"):
        interleaved_map(_fails_oddly, 4, workers=2)


def _stopped(share):
    if share[0] == 1:
        raise Interrupted(signal.SIGTERM)
    return share


def test_a_stop_in_a_worker_comes_back_as_a_stop():
    with pytest.raises(Interrupted) as caught:
        interleaved_map(_stopped, 4, workers=2)
    assert caught.value.signum == signal.SIGTERM


def _killed(share):
    if share[0] == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return share


def test_a_killed_worker_is_a_one_line_error():
    with pytest.raises(ChildProcessError) as caught:
        interleaved_map(_killed, 4, workers=2)
    assert str(caught.value) == ("a worker process of _killed ended without its result "
                                 "(killed by SIGKILL)")


def _here_fails_while_workers_sleep(share, marker):
    if share[0] == 0:
        raise KeyError("here")
    with open(f"{marker}.{share[0]}.part", "w") as out:      # renamed whole: a worker
        out.write(str(os.getpid()))                         # ended between open and write
    os.replace(f"{marker}.{share[0]}.part", f"{marker}.{share[0]}")     # leaves a .part
    time.sleep(30)
    return share


def test_when_this_share_fails_the_workers_are_ended_at_once(tmp_path):
    marker = str(tmp_path / "worker")
    started = time.monotonic()
    with pytest.raises(KeyError):
        interleaved_map(_here_fails_while_workers_sleep, 3, marker, workers=3)
    assert time.monotonic() - started < 10
    for name in os.listdir(tmp_path):      # any worker that got as far as its pid: gone
        if name.endswith(".part"):
            continue
        pid = int((tmp_path / name).read_text())
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)     # reaped already, not a zombie of this process
        assert not os.path.exists(f"/proc/{pid}")


def test_what_was_printed_before_is_printed_once():
    # Buffered output (a pipe, not a terminal) is flushed before the fork, not copied into
    # every worker and printed again when it exits.
    code = ("import numpy as np\n"
            "from pipeline.maths.parallel import interleaved_map\n"
            "def shout(share):\n"
            "    print('share', share.tolist())\n"
            "print('before', end=' ')\n"
            "interleaved_map(shout, 4, workers=2)\n")
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                            text=True, check=True, timeout=60)
    lines = result.stdout.split()
    assert lines.count("before") == 1
    assert sorted(result.stdout.replace("before ", "").splitlines()) == \
        ["share [0, 2]", "share [1, 3]"]


def test_results_of_any_size_come_back_whole():
    # More than a pipe's buffer (64 KiB): the worker waits for this process to read it.
    big = interleaved_map(lambda share: np.full(300_000, share[0], dtype=np.float64), 2,
                          workers=2)
    assert [r.shape for _, r in big] == [(300_000,), (300_000,)]
    assert (big[1][1] == 1.0).all()
