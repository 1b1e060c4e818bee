"""A real Dask scheduler and worker processes on loopback, for the tests and the benchmark.

By default they run as on a machine with this checkout (its venv, whose editable install
imports the package anywhere).  :func:`node_environment` makes what a cluster's node has
instead: the pinned packages and nothing of the checkout.
"""

import contextlib
import os
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import venv
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True)
class Node:
    """Where a node's processes run: a folder outside the checkout, its python and environment."""

    folder: Path
    python: Path
    env: dict


def node_environment(folder: Path) -> Node:
    """A cluster node's Python: the pinned packages of this venv, but not this package.

    A venv without pip whose site-packages names this venv's site-packages in a ``.pth`` file.
    The ``.pth`` files of a folder named that way are not run, and the editable install of the
    checkout is one (``__editable__.fractal_morph-*.pth``), so ``import pipeline`` fails there:
    the node has the packages, and nothing of the checkout.  The environment has no PYTHONPATH.
    """
    folder.mkdir(parents=True, exist_ok=True)
    home = folder / "env"
    venv.EnvBuilder(with_pip=False, symlinks=True).create(home)
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    (home / "lib" / version / "site-packages" / "pinned.pth").write_text(
        sysconfig.get_path("purelib") + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return Node(folder=folder, python=home / "bin" / "python", env=env)


@contextlib.contextmanager
def local_dask_cluster(workers: int = 2, *, node: Node | None = None):
    """Yield (address, worker processes): single-threaded workers without nannies, so a
    worker killed by a test stays dead.

    With ``node``, the scheduler and the workers run as on a cluster's nodes: in its folder,
    with its python and environment.
    """
    from dask.distributed import Client
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    python, cwd = (node.python, node.folder) if node else (sys.executable, REPO)
    env = node.env if node else dict(os.environ)   # the venv's editable install: the package

    def spawn(*args):
        return subprocess.Popen([str(python), "-m", "dask", *args], cwd=cwd, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)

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
