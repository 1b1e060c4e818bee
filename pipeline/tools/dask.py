"""Frames on a Dask cluster: a running scheduler, or workers dask-jobqueue starts on SLURM.

Once the path is known the frames are independent, so only the render stage fans out; the
locus, path, points and scenes are computed once, before, by the submitting process.  A node
(scheduler or worker) needs the pinned packages, POV-Ray and the output folder (shared, at the
same path), and nothing of the checkout: the client ships the rest.

- The code: this package's source, zipped as ``pipeline-CODE.zip`` (CODE a hash of its files),
  goes to every worker, those that join later included, through ``distributed``'s
  ``UploadFile`` plugin, which puts it first on the worker's ``sys.path``.  A worker that still
  holds another version of the package (a long-lived cluster, the code edited since) drops it
  and imports the zip's, so a frame is always rendered by the code its key was computed from.
- The tasks: each is ``pickle.loads`` of bytes whose unpickling, on the worker, calls
  :func:`render_frame_task` on plain data.  The scheduler unpickles every task it is sent, and
  so sees only the standard library and bytes: it needs nothing of this package either.
- The styles: the checkout's POV-Ray includes are copied beside the scenes, into
  ``OUTPUT/NAME/scenes/.styles/DIGEST/``, where every worker finds them.
"""

from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import importlib
import os
import pickle
import shutil
import socket
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Iterable

from ..formats.errors import StageFailed
from .povray import FrameJob, RenderError, render_frame

__all__ = ["render_frame_task", "render_on_dask", "package_zip", "ship_styles"]

_PACKAGE = __name__.partition(".")[0]
_PACKAGE_DIR = Path(__file__).resolve().parent.parent
# One switch of the package's version at a time among a worker's threads.
_switch_lock = threading.Lock()


def _zip_name(code: str) -> str:
    return f"{_PACKAGE}-{code}.zip"


def _loaded_from(module: ModuleType, code: str) -> bool:
    """``module`` was imported from the package zip that ``code`` names."""
    return _zip_name(code) in Path(getattr(module, "__file__", None) or "").parts


def _runs_from(code: str) -> bool:
    """This module's own code (not whatever ``sys.modules`` holds now) came from that zip."""
    return _zip_name(code) in Path(__file__).parts


def render_frame_task(fields: dict, threads: int, retries: int, timeout: float,
                      code: str | None = None) -> dict:
    """Render one frame on a worker; returns a plain dict (exceptions do not travel well).

    ``fields`` are the :class:`FrameJob`'s.  With ``code``, the CODE of the ``pipeline-CODE.zip``
    the client uploaded, the frame is rendered by that zip's code: when this module is another
    version of it, the zip's is imported and the frame handed to it.
    """
    if code is not None and not _runs_from(code):
        try:
            shipped = _import_shipped(code)
        except (ImportError, OSError) as exc:
            return {"frame": fields["frame"], "status": "failed", "host": socket.gethostname(),
                    "seconds": 0.0, "error": (fields["pov"], "the code the client uploaded "
                                              f"cannot be imported on this worker: {exc}", None)}
        return shipped.render_frame_task(fields, threads, retries, timeout, code)
    job = FrameJob(**fields)
    started = time.time()
    try:
        status = render_frame(job, threads=threads, retries=retries, timeout=timeout)
        error = None
    except RenderError as exc:
        status, error = "failed", (str(exc.pov), exc.tail, str(exc.log) if exc.log else None)
    return {"frame": job.frame, "status": status, "host": socket.gethostname(),
            "seconds": time.time() - started, "error": error}


def _import_shipped(code: str) -> ModuleType:
    """This module as the zip ``code`` names has it, every other version of the package that
    this process holds dropped first (threads still running old code keep their modules)."""
    name = _zip_name(code)
    with _switch_lock:
        current = sys.modules.get(__name__)
        if current is not None and _loaded_from(current, code):   # another thread switched
            return current
        archive = next((entry for entry in sys.path if os.path.basename(entry) == name), None)
        if archive is None:
            raise ImportError(f"{name} is not on this worker's sys.path")
        for module in [m for m in sys.modules if m == _PACKAGE or m.startswith(_PACKAGE + ".")]:
            del sys.modules[module]
        sys.path.remove(archive)
        sys.path.insert(0, archive)
        importlib.invalidate_caches()
        fresh = importlib.import_module(__name__)
    if not _loaded_from(fresh, code):
        raise ImportError(f"{__name__} came from {fresh.__file__}, not from {name}")
    return fresh


class _Call:
    """``function(*args)``, called when this object is unpickled.

    Pickled, it is the function's module and name, and the arguments: bytes that the scheduler
    passes on untouched, and that the worker's ``pickle.loads`` turns into the call's result.
    """

    def __init__(self, function: Callable[..., Any], *args: Any):
        self.function, self.args = function, args

    def __reduce__(self):
        return self.function, self.args


def package_zip(folder: Path) -> tuple[Path, str]:
    """This package's source zipped into ``folder``: (``folder/pipeline-CODE.zip``, CODE).

    CODE is a hash of every file's name and content, so one source always gives one name (and
    byte-identical zips: sorted names, fixed times).
    """
    files = sorted(p for p in _PACKAGE_DIR.rglob("*.py") if "__pycache__" not in p.parts)
    entries = [(p.relative_to(_PACKAGE_DIR.parent).as_posix(), p.read_bytes()) for p in files]
    h = hashlib.sha256()
    for name, data in entries:
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    code = h.hexdigest()[:16]
    path = Path(folder) / _zip_name(code)
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in entries:
            archive.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), data,
                             compress_type=zipfile.ZIP_DEFLATED)
    return path, code


def ship_styles(styles: Path, scenes: Path) -> Path:
    """A copy of the styles folder ``styles`` in ``scenes/.styles/DIGEST/``, which every worker
    sees (DIGEST a hash of its files); put in place whole, by a rename, or not at all.

    Raises
    ------
    StageFailed
        When the copy cannot be written (one line naming both folders and the reason).
    """
    styles = Path(styles)
    try:
        entries = [(p.name, p.read_bytes()) for p in sorted(styles.iterdir()) if p.is_file()]
    except OSError as exc:
        raise StageFailed(f"cannot read the styles folder {styles}: "
                          f"{exc.strerror or exc}") from None
    h = hashlib.sha256()
    for name, data in entries:
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    target = Path(scenes) / ".styles" / h.hexdigest()[:16]
    if target.is_dir():                 # named by its content: a copy in place is complete
        return target
    temp = target.with_name(f".{target.name}.{socket.gethostname()}.{os.getpid()}.tmp")
    try:
        shutil.rmtree(temp, ignore_errors=True)
        temp.mkdir(parents=True)
        for name, data in entries:
            (temp / name).write_bytes(data)
        try:
            os.rename(temp, target)
        except OSError:
            if not target.is_dir():     # else another run put the same copy in place first
                raise
    except OSError as exc:
        raise StageFailed(f"cannot copy the styles {styles} to {target}: "
                          f"{exc.strerror or exc}") from None
    finally:
        shutil.rmtree(temp, ignore_errors=True)
    return target


def _ship_code(client) -> str:
    """Upload this package's source to every worker, those that join later too; its CODE."""
    from distributed.diagnostics.plugin import UploadFile
    with tempfile.TemporaryDirectory() as folder:
        archive, code = package_zip(Path(folder))
        plugin = UploadFile(str(archive))           # reads the file now
    plugin.idempotent = True                        # one upload per version and cluster
    try:
        client.register_plugin(plugin, name=archive.name)
    except Exception as exc:  # raised on a worker and re-raised here: any kind
        raise StageFailed(f"cannot upload the package to the Dask workers: "
                          f"{exc.__class__.__name__}: {exc}") from None
    return code


async def _probe(address: str, timeout: float) -> None:
    """Ask the scheduler who it is, waiting at most ``timeout`` seconds for each step.

    ``Client(address, timeout=...)`` does not bound the handshake: a port that accepts
    connections but never answers holds it for minutes.
    """
    from distributed.comm import connect
    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity"}), timeout)
        await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def _client(address: str | None, cluster_settings: dict):
    from dask.distributed import Client
    timeout = float(cluster_settings["connect_timeout"])
    if address:
        try:
            asyncio.run(_probe(address, timeout))
        except (asyncio.TimeoutError, TimeoutError):
            raise OSError(f"no answer within {timeout:g} s (cluster.connect_timeout)") from None
        return Client(address, timeout=f"{timeout}s"), None
    if shutil.which("sbatch") is None:
        raise OSError("executor dask without render.address starts its workers on SLURM, "
                      "and sbatch is not found: give render.address (or --address) of a "
                      "running scheduler")
    # The rest (the nodes' python, the scheduler's host or interface, extra directives) is
    # dask-jobqueue's own configuration: jobqueue.slurm.* in ~/.config/dask/ or DASK_JOBQUEUE__*.
    from dask_jobqueue import SLURMCluster
    cluster = SLURMCluster(queue=cluster_settings["queue"], account=cluster_settings["account"],
                           cores=cluster_settings["cores"], processes=cluster_settings["cores"],
                           memory=cluster_settings["memory"],
                           walltime=cluster_settings["walltime"])
    cluster.scale(jobs=cluster_settings["jobs"])
    return Client(cluster), cluster


def render_on_dask(jobs: Iterable[FrameJob], *, address: str | None, cluster_settings: dict,
                   threads: int, retries: int, timeout: float) -> tuple[int, list[RenderError]]:
    """Submit frames to a Dask cluster (at ``address``, or one dask-jobqueue starts on SLURM).

    The styles are copied beside the scenes and the package is uploaded first (see the module's
    notes), so the workers need neither the checkout nor ``PYTHONPATH``.  A frame whose worker
    dies is rescheduled by the scheduler (its ``allowed-failures``) and, should the scheduler
    give up on it, submitted again here, up to ``retries`` times in all; a POV-Ray failure is
    retried inside the task.  Returns (frames rendered, errors), like the local executor.

    Raises
    ------
    OSError
        When the scheduler cannot be reached.
    StageFailed
        When the styles or the code cannot be shipped.
    """
    import dask
    from dask.distributed import as_completed
    from distributed import KilledWorker

    pending = [job for job in jobs if not job.is_fresh()]
    if not pending:
        return 0, []
    # The workers read the styles from a copy beside the scenes, not from the checkout.
    copies: dict[tuple[str, Path], str] = {}
    for job in pending:
        where = (job.scenes_dir, Path(job.pov).parent)
        if where not in copies:
            copies[where] = str(ship_styles(Path(job.scenes_dir), where[1]))
    pending = [dataclasses.replace(job, scenes_dir=copies[job.scenes_dir, Path(job.pov).parent])
               for job in pending]
    with dask.config.set({"distributed.scheduler.allowed-failures": retries}):
        client, cluster = _client(address, cluster_settings)
        try:
            code = _ship_code(client)
            submitted = {}
            attempts = {job.frame: 0 for job in pending}

            def submit(job: FrameJob):
                attempts[job.frame] += 1
                call = _Call(render_frame_task, dataclasses.asdict(job), threads, retries,
                             timeout, code)
                key = f"frame-{job.frame}-{job.digest()}-{attempts[job.frame]}"
                future = client.submit(pickle.loads, pickle.dumps(call), pure=False, key=key)
                submitted[future.key] = job
                return future

            queue = as_completed([submit(job) for job in pending])
            rendered, errors = 0, []
            for future in queue:
                job = submitted[future.key]
                try:
                    result = future.result()
                except Exception as exc:  # its worker died (more often than allowed), or worse
                    if attempts[job.frame] <= retries:
                        queue.add(submit(job))
                        continue
                    what = "worker lost" if isinstance(exc, KilledWorker) else "task failed"
                    errors.append(RenderError(job.frame, Path(job.pov),
                                              f"{what} ({exc.__class__.__name__}: {exc})"))
                    continue
                if result["status"] == "failed":
                    pov, tail, log = result["error"]
                    errors.append(RenderError(job.frame, Path(pov), tail,
                                              Path(log) if log else None))
                elif result["status"] == "rendered":
                    rendered += 1
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    errors.sort(key=lambda e: e.frame)
    return rendered, errors
