"""Bringing one config's stages up to date in this process, as the stage table says.

``Pipeline(config, output).update("movie")`` brings every stage before the movie up to date
first, then the movie; each stage runs only when its key changed or its outputs are missing,
under its lock, and writes its stamp last.  The stage functions receive the pipeline itself:
its ``config``, its workspace ``ws``, the film's ``sequence`` (keyframes, map chain, one
morph family per segment) and ``say``.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

from ..formats.checkout import SCENES_DIR
from ..formats.config import MorphConfig
from ..formats.errors import InputError, StageFailed
from ..formats.files import read_text_or_none, write_atomic
from ..formats.workspace import Workspace
from ..formats.correspondence_json import read_pairings
from ..maths.sequence import Sequence, build_sequence
from ..maths.parallel import usable_cores
from ..stages.graph import FRAME_STAGE, STAGES, Stage, downstream, stage, upstream
from ..tools.children import stop_requested
from ..tools.povray import FrameJob, frame_job
from .frames import default_workers, render_local
from .keys import (digest, is_fresh, key_documents, locked, make_prerequisites,
                   stage_outputs, write_key_files)

__all__ = ["Pipeline", "stage_function"]


def stage_function(s: Stage, what: str = "run") -> Callable[..., Any]:
    """The function the table names for ``s`` ('module:function'; ``what`` 'stream' for its
    frame-by-frame generator), imported on first use."""
    module, _, name = getattr(s, what).partition(":")
    return getattr(importlib.import_module(module), name)


def _work_beside_the_render(parent: int, *, main_thread: bool) -> None:
    """Set up this forked process to work beside POV-Ray: with the least CPU the system
    gives, so that it takes only what the render leaves, and ending with its ``parent``.

    Where the kernel groups processes by session for scheduling (autogroup, the default in
    most distributions; POV-Ray runs in sessions of its own), a nice value ranks a process
    only within its session, so this one starts a session of its own and lowers that group.
    Outside the run's process group a kill of the group no longer reaches it, so it asks for
    SIGTERM when the thread that forked it ends (only the main thread: a worker thread may
    end before the work)."""
    try:
        os.setsid()
        Path("/proc/self/autogroup").write_text("19")
    except OSError:         # no autogroup (or not Linux): the process's own nice value below
        pass
    with contextlib.suppress(AttributeError, OSError):
        os.setpriority(os.PRIO_PROCESS, 0, 19)
    if main_thread:
        _end_with(parent)


def _end_with(parent: int) -> None:
    """Ask for SIGTERM when the thread that forked this process ends (Linux; elsewhere
    nothing), and end now if ``parent`` is already gone."""
    if sys.platform.startswith("linux"):
        import ctypes
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
    if os.getppid() != parent:          # it ended before the request was made
        raise SystemExit(1)


_PR_SET_PDEATHSIG = 1


def _flush_output() -> None:
    """Flush what this process printed (before a fork, or an exit that skips it)."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:          # None: the descriptor was closed when Python started
            stream.flush()
# The stage the film's process forks to compute while it loads what later stages need.
_LOCI = "locus"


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
        # Work a stage left running beside the stages after it (`in_background`), by stage:
        # the stage counts as done in this process, and is stamped once the work has ended.
        self._started_here: list = []          # (process, pipe) of the running stage
        self._pending: dict[str, tuple[list, str]] = {}
        self._current: str | None = None       # the stage whose function is running
        self._depth = 0
        self._goal: str | None = None          # what the outermost update was asked for
        self._loading_ahead = False            # the loci's forked process (see its method)
        # The stages found or brought up to date in this pass (one update, or the goals of
        # one_pass): each is checked once.  Checking the render means reading and hashing
        # every frame's scene and image, 0.1 to 0.2 s a film.
        self._up_to_date: set[str] = set()
        self._in_pass = False
        # Frames this process rendered and checked whole: {png path: (mtime_ns, size)}.
        self.verified_frames: dict[str, tuple[int, int]] = {}

    def __getstate__(self) -> dict:
        # The stages' worker processes get a copy of this pipeline, without the background
        # work (which stays this process's to wait for).
        state = dict(self.__dict__)
        state.update(_started_here=[], _pending={})
        return state

    # --- what the stage functions use ------------------------------------------------------
    def say(self, message: str) -> None:
        if not self.quiet:
            print(f"{self.config.name}: {message}", file=sys.stderr, flush=True)

    def warn(self, message: str) -> None:
        print(f"warning: {message}", file=sys.stderr, flush=True)

    def in_background(self, work: Callable[..., Any], *args: Any) -> None:
        """Run ``work(*args)`` in a forked process beside the stages that follow, for outputs
        that no later stage reads (the path's pictures and per-frame IFS files, for people):
        the render need not wait for them.  The calling stage is stamped only when the work
        is done, before this update returns; an error in it fails the run then, in one line.
        When the calling stage is what was asked for, nothing follows it: the work is done at
        once, here.

        A process, not a thread: the work is mostly Python (YAML, matplotlib), which on a
        thread would hold this process's interpreter lock against the next stages; and it is
        forked before those stages start threads of their own.  It runs at the lowest
        priority (:func:`_work_beside_the_render`): the points and POV-Ray come first, and it
        takes the moments they leave, finishing during the movie's encoding if need be."""
        if self._current == self._goal:
            work(*args)
            return
        context = multiprocessing.get_context("fork")
        receive, send = context.Pipe(duplex=False)
        parent = os.getpid()
        main_thread = threading.current_thread() is threading.main_thread()

        def guarded() -> None:
            try:
                _work_beside_the_render(parent, main_thread=main_thread)
                work(*args)
            except BaseException as exc:   # one line for the parent to report (short: a
                send.send((str(exc) or type(exc).__name__)[:2000])  # pipe's buffer is finite)
                raise SystemExit(1)
        child = context.Process(target=guarded, name=f"{self._current} (beside the render)",
                                daemon=False)
        child.start()
        send.close()
        self._started_here.append((child, receive))

    def _finish_background(self, unwinding: bool) -> None:
        """Wait for background work and stamp each stage whose work ended well, whether or
        not a later stage failed (``unwinding``: an error or a stop is on its way out, which
        a failure here must not hide).  On a stop the work is ended at once, unstamped."""
        pending, self._pending = self._pending, {}
        stopping = stop_requested() is not None
        failures, stamped = [], []
        for name, (children, want) in pending.items():
            whole = True
            for child, receive in children:
                if stopping:
                    child.terminate()
                child.join()
                if child.exitcode != 0:
                    whole = False
                    said = receive.recv() if receive.poll() else f"exit status {child.exitcode}"
                    failures.append(f"{child.name}: {said}")
                receive.close()
            if whole and not stopping:
                write_atomic(self.ws.stamp(name), want)
                stamped.append(name)
        if failures and not (unwinding or stopping):
            raise StageFailed(failures[0])
        if stamped and not (unwinding or stopping):
            self._touch_what_followed(stamped)

    def _touch_what_followed(self, names: list[str]) -> None:
        """The stages this pass brought up to date after ``names`` are now older than those
        stages' late outputs, which Make compares some of them with: it would run each such
        stage again, to find it fresh (0.2 s a goal).  Their freshness is checked here instead,
        which touches them as it does for any fresh stage older than its prerequisites."""
        late = {path for name in names for path in stage_outputs(self.ws, stage(name))}
        for s in STAGES:
            if self.goes_on_to(s.name) and late.intersection(
                    make_prerequisites(self.ws, s, self.frames)):
                self.is_fresh(s.name)

    def goes_on_to(self, name: str) -> bool:
        """Whether this process's update will bring stage ``name`` up to date: it is what
        was asked for or comes before it."""
        return self._goal is not None and (
            name == self._goal or name in {s.name for s in upstream(self._goal)})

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

    @contextlib.contextmanager
    def one_pass(self):
        """Bring several goals up to date as one pass (a command's goal and the stages that
        are part of it: the movie and its report): a stage that one of them found or made up
        to date is not checked again by the next.  What changes on disk during the pass, by
        another process, is seen by the next update after it."""
        outermost = not self._in_pass
        self._in_pass = True
        finished = False
        try:
            yield self
            finished = True
        finally:
            if outermost:
                self._in_pass = False
                self._up_to_date.clear()
                # Work left running beside the stages (the path's pictures) is awaited once
                # the pass is done: the report is written meanwhile.
                self._finish_background(unwinding=not finished)

    def update(self, name: str, frames: list[int] | None = None, **options: Any) -> int:
        """Bring ``name`` and every stage before it up to date.

        For the per-frame stage, ``frames`` (default: all) and the render ``options`` of
        :meth:`render_frames`; returns the number of frames rendered (0 for other stages).
        """
        if self._depth == 0:
            self._goal = name
        self._depth += 1
        finished = False
        try:
            if self._depth == 1:
                self._load_while_the_loci_are_computed(name)
            done = self._update(name, frames, **options)
            finished = True
            return done
        finally:
            self._depth -= 1
            if self._depth == 0 and not self._in_pass:
                self._up_to_date.clear()
                self._finish_background(unwinding=not finished)

    def _load_while_the_loci_are_computed(self, goal: str) -> None:
        """Load what the stages after the loci will load anyway (their ``loads``: the routes'
        graph search, scipy.sparse.csgraph, 0.3 s, most of it holding the interpreter lock)
        while a forked process brings the correspondence and the loci up to date, rather than
        after.

        The fork comes before any of it is loaded, and only while this process has no other
        thread, so nothing is forked in the middle of loading.  It comes before this process
        asks the later stages what they load, too (that imports their modules, about 0.04 s),
        so the loci start that much sooner.  An error of the input or of a stage in the forked
        process is raised here, as if this process had met it; what it leaves undone otherwise
        (a stop, anything unforeseen) this process finds stale and does again."""
        if (self._loading_ahead or goal == _LOCI or not self.goes_on_to(_LOCI)
                or threading.active_count() > 1):
            return
        self.write_keys()
        if self.is_fresh(_LOCI) or not self._stages_that_load_after(_LOCI):
            return
        _flush_output()
        parent = os.getpid()
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(read_end)
            self._computing_the_loci(parent, write_end)
        os.close(write_end)
        said, reaped = b"", False
        try:
            for load in self._loaders_after(_LOCI):
                load()
            with open(read_end, "rb", closefd=False) as pipe:
                said = pipe.read()
            os.waitpid(pid, 0)
            reaped = True
        except BaseException:                           # a stop, or a loader failed
            if not reaped:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGTERM)
                with contextlib.suppress(ChildProcessError):
                    os.waitpid(pid, 0)
            raise
        finally:
            os.close(read_end)
        if said:
            try:
                error = pickle.loads(said)
            except Exception:           # unreadable: the loci are stale, and done again
                return
            raise error

    def _computing_the_loci(self, parent: int, pipe: int) -> None:
        """The forked process of :meth:`_load_while_the_loci_are_computed`: the loci, as an
        update of their own, and an error of the input or of a stage handed back through
        ``pipe`` for the film's process to raise.  It never returns."""
        status = 1
        try:
            self._loading_ahead, self._depth, self._pending = True, 0, {}
            _end_with(parent)
            self.update(_LOCI)
            status = 0
        except (InputError, StageFailed, OSError) as error:
            with contextlib.suppress(BaseException), open(pipe, "wb", closefd=False) as out:
                out.write(pickle.dumps(error))
        except BaseException:               # a stop, or unforeseen: the film does it again
            pass
        finally:
            with contextlib.suppress(BaseException):
                _flush_output()
            os._exit(status)

    def load_what_follows(self, name: str) -> None:
        """Load now what the stale stages after ``name`` that this update goes on to will
        load anyway (their ``loads``): for a stage that can use it too (the path's pacing
        plays the points' compiled chaos game)."""
        for load in self._loaders_after(name):
            load()

    def _loaders_after(self, name: str) -> list[Callable[[], None]]:
        """The ``loads`` of the stale stages after ``name`` that this update goes on to, each
        loader once."""
        loaders: list[Callable[[], None]] = []
        for s in self._stages_that_load_after(name):
            loaders += [f for f in stage_function(s, "loads")(self) if f not in loaders]
        return loaders

    def _stages_that_load_after(self, name: str) -> list[Stage]:
        """The stale stages after ``name`` that this update goes on to and that name what they
        load (without importing them to ask what)."""
        return [s for s in downstream(name)
                if s.loads and self.goes_on_to(s.name) and not self.is_fresh(s.name)]

    def _update(self, name: str, frames: list[int] | None, **options: Any) -> int:
        s = stage(name)
        self.write_keys()
        whole = not s.per_frame or frames is None
        if whole and name in self._up_to_date:
            return 0
        done = self._bring_up_to_date(s, frames, **options)
        if whole:
            self._up_to_date.add(name)
        return done

    def _bring_up_to_date(self, s: Stage, frames: list[int] | None, **options: Any) -> int:
        name = s.name
        if s.per_frame:
            return self._update_frames(s, frames, **options)
        for up in s.after:
            self.update(up)
        if name in self._pending or self.is_fresh(name):
            return 0
        # Several processes may work on one config at once (array tasks, two `make`s): the
        # first to take the lock computes, and the others find the stage fresh once they get it.
        with locked(self.ws, name):
            if not self.is_fresh(name):
                started = time.time()
                self._started_here, self._current = [], name
                try:
                    stage_function(s)(self)
                finally:
                    self._current = None
                self.record_time(name, time.time() - started)
                if self._started_here:       # stamped when its background work is done
                    self._pending[name] = (self._started_here, self.stage_digest(name))
                    self._started_here = []
                    return 0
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
    def _update_frames(self, s: Stage, frames: list[int] | None, **options: Any) -> int:
        """The per-frame stage and those before it.  Rendered here, it starts while the stage
        that feeds it (one with a ``stream``: the scenes) is still writing: POV-Ray takes each
        frame as soon as its scene exists."""
        local = (options.get("executor") or self.config.render.executor) == "local"
        feed = next((stage(up) for up in s.after if stage(up).stream), None) if local else None
        for up in s.after:
            if feed is None or up != feed.name:
                self.update(up)
        if feed is not None:
            for up in feed.after:
                self.update(up)
            if not self.is_fresh(feed.name):
                _ = self.sequence   # built here, not on the feeder's thread by a scene
                return self.render_frames(frames, source=self._streamed_jobs(feed, frames),
                                          **options)
        return self.render_frames(frames, **options)

    def _streamed_jobs(self, feed: Stage, frames: list[int] | None):
        """The frame jobs of ``frames`` (default: all), each as soon as ``feed`` has written
        its files; ``feed``'s lock is held, and its stamp written, as a whole stage's are."""
        wanted = set(range(self.frames) if frames is None else frames)
        with locked(self.ws, feed.name):
            if self.is_fresh(feed.name):       # another process wrote them meanwhile
                yield from self.frame_jobs(sorted(wanted))
                return
            started = time.time()
            for k in stage_function(feed, "stream")(self):
                if k in wanted:
                    yield self.frame_jobs([k])[0]
            self.record_time(feed.name, time.time() - started)
            write_atomic(self.ws.stamp(feed.name), self.stage_digest(feed.name))

    def render_settings(self) -> dict:
        r = self.config.render
        return {"width": r.width, "height": r.height, "quality": r.quality,
                "antialias": r.antialias}

    def _verified(self, job: FrameJob) -> None:
        """A frame this process rendered and decoded whole (the movie need not decode it
        again while the file is the same)."""
        st = os.stat(job.png)
        self.verified_frames[job.png] = (st.st_mtime_ns, st.st_size)

    def frame_jobs(self, frames: list[int] | None = None) -> list[FrameJob]:
        chosen = range(self.frames) if frames is None else frames
        settings = self.render_settings()
        return [frame_job(self.ws, k, style=self.config.style, settings=settings,
                          stage_digest=self.digests[FRAME_STAGE], scenes_dir=SCENES_DIR)
                for k in chosen]

    def render_frames(self, frames: list[int] | None = None, *, workers: int | None = None,
                      threads: int | None = None, progress: bool = True,
                      executor: str | None = None, address: str | None = None,
                      source=None) -> int:
        """Render the chosen frames that are not fresh; returns how many were rendered.

        ``source``, for a local render, yields the chosen frames' jobs as their scenes are
        written (:meth:`_streamed_jobs`).

        ``executor`` 'local' renders with a pool of POV-Ray processes here; 'dask' submits the
        frames to the Dask scheduler at ``address`` or, without one, to workers that
        dask-jobqueue starts on SLURM (the ``cluster`` settings).
        """
        settings = self.config.render
        threads = threads or settings.threads
        executor = executor or settings.executor
        address = address or settings.address
        started = time.time()
        jobs = self.frame_jobs(frames) if source is None else source
        # What an interrupted or killed run left (only files no live process is writing).
        from ..tools.povray import remove_stale_partials
        remove_stale_partials(self.ws.frames_dir, scenes_dir=self.ws.scenes_dir,
                              timeout=settings.timeout)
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
                                            progress=progress and not self.quiet,
                                            total=self.frames if frames is None else len(frames),
                                            on_rendered=self._verified)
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
