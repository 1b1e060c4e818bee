"""A real Dask scheduler and worker processes on loopback, for the tests and the benchmark."""

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DASK = str(Path(sys.executable).parent / "dask")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def local_dask_cluster(workers: int = 2):
    """Yield (address, worker processes): single-threaded workers without nannies, so a
    worker killed by a test stays dead."""
    from dask.distributed import Client
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ)          # the package is installed in the venv (pip install -e .)

    def spawn(*args):
        return subprocess.Popen([DASK, *args], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)

    processes = [spawn("scheduler", "--host", "127.0.0.1", "--port", str(port),
                       "--no-dashboard")]
    workers_started = [spawn("worker", address, "--nthreads", "1", "--no-nanny",
                             "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{k}")
                       for k in range(workers)]
    processes += workers_started
    try:
        deadline = time.time() + 60
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(workers, timeout=60)
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.3)
        yield address, workers_started
    finally:
        for process in processes:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
