"""Frames on a Dask cluster: a running scheduler, or workers dask-jobqueue starts on SLURM.

Once the path is known the frames are independent, so only the render stage fans out; the
locus, path, points and scenes are computed once, before, by the submitting process.  Every
worker must see the same output folder (a shared file system) and be able to import this
package (the same checkout, on ``PYTHONPATH``).
"""

from __future__ import annotations

import asyncio
import shutil
import socket
import time
from pathlib import Path
from typing import Iterable

from .povray import FrameJob, RenderError, render_frame

__all__ = ["render_frame_task", "render_on_dask"]


def render_frame_task(job: FrameJob, threads: int, retries: int, timeout: float) -> dict:
    """Render one frame on a worker; returns a plain dict (exceptions do not travel well)."""
    started = time.time()
    try:
        status = render_frame(job, threads=threads, retries=retries, timeout=timeout)
        error = None
    except RenderError as exc:
        status, error = "failed", (str(exc.pov), exc.tail, str(exc.log))
    return {"frame": job.frame, "status": status, "host": socket.gethostname(),
            "seconds": time.time() - started, "error": error}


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

    A frame whose worker dies is rescheduled by the scheduler (its ``allowed-failures``) and,
    should the scheduler give up on it, submitted again here, up to ``retries`` times in all; a
    POV-Ray failure is retried inside the task.  Returns (frames rendered, errors), like the
    local executor.

    Raises
    ------
    OSError
        When the scheduler cannot be reached.
    """
    import dask
    from dask.distributed import as_completed

    pending = [job for job in jobs if not job.is_fresh()]
    if not pending:
        return 0, []
    with dask.config.set({"distributed.scheduler.allowed-failures": retries}):
        client, cluster = _client(address, cluster_settings)
        try:
            submitted = {}
            attempts = {job.frame: 0 for job in pending}

            def submit(job: FrameJob):
                attempts[job.frame] += 1
                future = client.submit(render_frame_task, job, threads, retries, timeout,
                                       pure=False,
                                       key=f"frame-{job.frame}-{job.digest()}-{attempts[job.frame]}")
                submitted[future.key] = job
                return future

            queue = as_completed([submit(job) for job in pending])
            rendered, errors = 0, []
            for future in queue:
                job = submitted[future.key]
                try:
                    result = future.result()
                except Exception as exc:  # the frame's worker died, more often than allowed
                    if attempts[job.frame] <= retries:
                        queue.add(submit(job))
                        continue
                    errors.append(RenderError(job.frame, Path(job.pov),
                                              f"worker lost ({exc.__class__.__name__}: {exc})"))
                    continue
                if result["status"] == "failed":
                    pov, tail, log = result["error"]
                    errors.append(RenderError(job.frame, Path(pov), tail, Path(log)))
                elif result["status"] == "rendered":
                    rendered += 1
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    errors.sort(key=lambda e: e.frame)
    return rendered, errors
