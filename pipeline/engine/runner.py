"""Bringing one config's stages up to date in this process, as the stage table says.

``Pipeline(config, output).update("movie")`` brings every stage before the movie up to date
first, then the movie; each stage runs only when its key changed or its outputs are missing,
under its lock, and writes its stamp last.  The stage functions receive the pipeline itself:
its ``config``, its workspace ``ws``, the film's ``sequence`` (keyframes, map chain, one
morph family per segment) and ``say``.
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

from ..formats.checkout import SCENES_DIR
from ..formats.config import MorphConfig
from ..formats.errors import StageFailed
from ..formats.files import read_text_or_none, write_atomic
from ..formats.workspace import Workspace
from ..formats.correspondence_json import read_pairings
from ..maths.sequence import Sequence, build_sequence
from ..maths.parallel import usable_cores
from ..stages.graph import FRAME_STAGE, Stage, stage
from ..tools.povray import FrameJob, frame_job
from .frames import default_workers, render_local
from .keys import digest, is_fresh, key_documents, locked, write_key_files

__all__ = ["Pipeline", "stage_function"]


def stage_function(s: Stage) -> Callable[..., Any]:
    """The function the table names for ``s`` ('module:function'), imported on first use."""
    module, _, name = s.run.partition(":")
    return getattr(importlib.import_module(module), name)


class Pipeline:
    """One config's stages over one output folder."""

    def __init__(self, config: MorphConfig, output: str | Path = "output", *, quiet=False):
        self.config = config
        self.ws = Workspace(output, config.name, segments=config.segments)
        self.keys = key_documents(config.value)
        self.digests = {name: digest(doc) for name, doc in self.keys.items()}
        self.quiet = quiet
        self._sequence: Sequence | None = None
        self._keys_written = False

    # --- what the stage functions use ------------------------------------------------------
    def say(self, message: str) -> None:
        if not self.quiet:
            print(f"{self.config.name}: {message}", file=sys.stderr, flush=True)

    def warn(self, message: str) -> None:
        print(f"warning: {message}", file=sys.stderr, flush=True)

    @property
    def sequence(self) -> Sequence:
        """The film's keyframes, map chain and families, as the correspondence stage chose
        (brought up to date first)."""
        if self._sequence is None:
            self.update("correspondence")
            c = self.config
            self._sequence = build_sequence(list(c.keyframes),
                                            read_pairings(self.ws.correspondence_json),
                                            loop=c.loop, extra_turns=c.extra_turns,
                                            name=c.name)
        return self._sequence

    @property
    def frames(self) -> int:
        return self.config.frames

    # --- bringing stages up to date --------------------------------------------------------
    def write_keys(self) -> None:
        """Claim the output folder and write keys/STAGE.json (those that changed), once."""
        if not self._keys_written:
            self.ws.claim(self.config.file)
            write_key_files(self.ws, self.keys)
            self._keys_written = True

    def stage_digest(self, name: str) -> str:
        """What ``name``'s stamp must hold to be fresh.

        A stage after a per-frame stage depends on what each frame was made from, which only
        the frames' own stamps know.
        """
        s = stage(name)
        frames = [read_text_or_none(job.stamp) for up in s.after if stage(up).per_frame
                  for job in self.frame_jobs()]
        if not frames:
            return self.digests[name]
        return digest({"stage": self.digests[name], "frames": frames})

    def is_fresh(self, name: str) -> bool:
        return is_fresh(self.ws, stage(name), self.stage_digest(name), self.frames)

    def update(self, name: str, frames: list[int] | None = None, **options: Any) -> int:
        """Bring ``name`` and every stage before it up to date.

        For the per-frame stage, ``frames`` (default: all) and the render ``options`` of
        :meth:`render_frames`; returns the number of frames rendered (0 for other stages).
        """
        s = stage(name)
        self.write_keys()
        for up in s.after:
            self.update(up)
        if s.per_frame:
            return self.render_frames(frames, **options)
        if self.is_fresh(name):
            return 0
        # Several processes may work on one config at once (array tasks, two `make`s): the
        # first to take the lock computes, and the others find the stage fresh once they get it.
        with locked(self.ws, name):
            if not self.is_fresh(name):
                started = time.time()
                stage_function(s)(self)
                self.record_time(name, time.time() - started)
                write_atomic(self.ws.stamp(name), self.stage_digest(name))
        return 0

    def record_time(self, name: str, seconds: float) -> None:
        """Add a stage's wall time to timings.json (what the report page shows)."""
        text = read_text_or_none(self.ws.timings)
        try:
            timings = json.loads(text) if text else {}
        except ValueError:
            timings = {}
        timings[name] = round(seconds, 3)
        write_atomic(self.ws.timings, json.dumps(timings, indent=1) + "\n")

    # --- the per-frame stage ---------------------------------------------------------------
    def render_settings(self) -> dict:
        r = self.config.render
        return {"width": r.width, "height": r.height, "quality": r.quality,
                "antialias": r.antialias}

    def frame_jobs(self, frames: list[int] | None = None) -> list[FrameJob]:
        chosen = range(self.frames) if frames is None else frames
        settings = self.render_settings()
        return [frame_job(self.ws, k, style=self.config.style, settings=settings,
                          stage_digest=self.digests[FRAME_STAGE], scenes_dir=SCENES_DIR)
                for k in chosen]

    def render_frames(self, frames: list[int] | None = None, *, workers: int | None = None,
                      threads: int | None = None, progress: bool = True,
                      executor: str | None = None, address: str | None = None) -> int:
        """Render the chosen frames that are not fresh; returns how many were rendered.

        ``executor`` 'local' renders with a pool of POV-Ray processes here; 'dask' submits the
        frames to the Dask scheduler at ``address`` or, without one, to workers that
        dask-jobqueue starts on SLURM (the ``cluster`` settings).
        """
        settings = self.config.render
        threads = threads or settings.threads
        executor = executor or settings.executor
        address = address or settings.address
        started = time.time()
        jobs = self.frame_jobs(frames)
        # What an interrupted or killed run left (only files no live process is writing).
        from ..tools.povray import remove_stale_partials
        remove_stale_partials(self.ws.frames_dir, timeout=settings.timeout)
        if executor == "dask":
            from ..tools.dask import render_on_dask
            try:
                rendered, errors = render_on_dask(jobs, address=address,
                                                  cluster_settings=self.config.value("cluster"),
                                                  threads=threads, retries=settings.retries,
                                                  timeout=settings.timeout)
            except (OSError, TimeoutError) as exc:
                raise StageFailed(f"Dask scheduler {address or '(SLURM)'} cannot be reached: "
                                  f"{exc}") from None
            where = f"dask at {address}" if address else "dask on SLURM"
        else:
            workers = workers or settings.workers or default_workers(usable_cores(), threads)
            rendered, errors = render_local(jobs, workers=workers, threads=threads,
                                            retries=settings.retries, timeout=settings.timeout,
                                            progress=progress and not self.quiet)
            where = f"{workers} workers x {threads} threads"
        if rendered:
            self.record_time(FRAME_STAGE, time.time() - started)
            self.say(f"render: {rendered} frames in {time.time() - started:.1f} s ({where})")
        if errors:
            for error in errors:
                print(f"error: {error}", file=sys.stderr, flush=True)
            raise StageFailed(f"{len(errors)} frame(s) failed: "
                              + ", ".join(str(e.frame) for e in errors))
        return rendered
