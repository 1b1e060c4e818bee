"""Frames: which ones (ranges, shards), rendering them here in parallel, and the per-group
command that Make's generated frame rules run.

Importing this module costs only the standard library: ``python -m pipeline render-frame``
runs once per group of frames under ``make -j`` and must start fast (tqdm is imported where a
progress bar is shown).
"""

from __future__ import annotations

import argparse
import os
import queue
import sys
import threading
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterable

from ..formats.checkout import SCENES_DIR
from ..formats.workspace import Workspace
from ..tools.children import clear_stop, request_stop, stop_requested
from ..tools.povray import (FRAMES_PER_RUN, FrameJob, RenderError, frame_job,
                            remove_stale_partials, render_frame, render_frames)

__all__ = ["render_local", "parse_frame_range", "shard_frames", "parse_shard", "render_frame_parser",
           "render_frame_command"]


# POV-Ray 3.7 idles through most of a small frame's wall time (its front end waits at start-up:
# 0.63 s of wall for 0.009 s of CPU on a one-sphere scene; a default cloud frame is about 0.35
# CPU-seconds in a second of wall), so several run per core to keep the cores busy.  Memory is
# what bounds it: a few tens of MB per POV-Ray at the shipped sizes.
POVRAY_PER_CORE = 8


def default_workers(cores: int, threads: int) -> int:
    """POV-Ray processes at once when render.workers is 0: POVRAY_PER_CORE per core."""
    return max(1, POVRAY_PER_CORE * cores // max(1, threads))


def render_local(jobs: Iterable[FrameJob], *, workers: int, threads: int, retries: int,
                 timeout: float, progress: bool = True,
                 total: int | None = None,
                 on_rendered: Callable[[FrameJob], None] | None = None
                 ) -> tuple[int, list[RenderError]]:
    """Render frames here, ``workers`` POV-Ray processes of ``threads`` threads at a time.

    ``jobs`` may be a list or an iterator that yields each frame when its scene is written
    (the movie renders while the scenes are still being written): a feeder thread takes them
    as they come, so POV-Ray starts on the first scene rather than after the last.  ``total``
    is how many the iterator will yield (for the progress bar).  ``on_rendered(job)`` is
    called for each frame rendered (and checked whole).

    Every frame is attempted even when others fail; returns (frames rendered, errors).
    Threads, not processes: each one only waits for its POV-Ray.  A free worker takes its
    share of the frames waiting (up to ``FRAMES_PER_RUN``) and renders them with one POV-Ray
    (:func:`render_frames`): one at a time while the scenes come in and near the end.

    A frame that another process is rendering (it holds the frame's lock) is put back at the
    end of the queue, to be waited for only when nothing else is left, so no worker sits
    waiting while there is work.  Ctrl-C or SIGTERM stops at once: queued frames are dropped,
    running POV-Rays are killed, nothing is retried (any other exception, from a job's source
    too, drops the queue as well).
    """
    if isinstance(jobs, (list, tuple)):
        jobs = [job for job in jobs if not job.is_fresh()]
        if not jobs:
            return 0, []
        total, checked = len(jobs), True
    else:
        checked = False     # each job's freshness is known once its scene is written
    errors: list[RenderError] = []
    rendered = 0
    meter = _progress(total) if progress and total else None
    stopped_here = False
    # One queue of events for the loop below: jobs from the feeder, finished renders, the
    # feeder's end or its error.  The loop only ever waits on this queue.
    events: queue.Queue = queue.Queue()
    aborted = threading.Event()

    def feed() -> None:
        try:
            for job in jobs:
                if aborted.is_set():            # the render stopped: write no more scenes
                    break
                events.put(("job", job) if checked or not job.is_fresh() else ("fresh", job))
        except BaseException as exc:            # the scenes failed: stop, say why
            events.put(("error", exc))
        else:
            events.put(("end", None))
        finally:
            # A source left half-way is closed here, on its own thread: its stage is not
            # stamped, and its lock is let go.
            close = getattr(jobs, "close", None)
            if close is not None:
                close()

    feeder = threading.Thread(target=feed, name="frame-feeder", daemon=True)
    try:
        slots = max(1, workers)
        with ThreadPoolExecutor(max_workers=slots) as pool:
            running: set[Future] = set()           # runs of POV-Ray, one a worker
            pending: deque[FrameJob] = deque()   # scenes written, no POV-Ray free yet
            busy: list[FrameJob] = []       # rendered by another process: waited for last

            def submit(future: Future) -> None:
                running.add(future)
                future.add_done_callback(lambda f: events.put(("done", f)))

            def frame_done(job: FrameJob, status: str | RenderError) -> None:
                # Each frame as its status is known; its run's "done" follows its frames.
                events.put(("frame", (job, status)))

            def launch() -> None:
                # Each free POV-Ray takes its share of the frames waiting, up to
                # FRAMES_PER_RUN in one run: one at a time while the scenes come in, and
                # again at the end, so that no core is left idle behind a long run.
                while pending and len(running) < slots:
                    size = min(FRAMES_PER_RUN, -(-len(pending) // slots))
                    batch = [pending.popleft() for _ in range(size)]
                    submit(pool.submit(render_frames, batch, threads=threads, retries=retries,
                                       timeout=timeout, on_frame=frame_done))

            feeder.start()
            fed = False
            try:
                while not fed or running or pending or busy:
                    if fed and not running and not pending:   # left: wait for the others
                        for job in busy:
                            submit(pool.submit(_render_waiting, job, threads=threads,
                                               retries=retries, timeout=timeout,
                                               on_frame=frame_done))
                        busy = []
                        continue
                    kind, item = events.get()
                    if kind == "job":
                        pending.append(item)
                    elif kind == "fresh":
                        if meter is not None:
                            meter.update(1)
                    elif kind == "end":
                        fed = True
                    elif kind == "error":
                        raise item
                    elif kind == "frame":
                        job, status = item
                        if isinstance(status, RenderError):
                            errors.append(status)
                            status = "failed"
                        if status == "busy":        # another process renders it: wait last
                            busy.append(job)
                        else:
                            if status == "rendered":
                                rendered += 1
                                if on_rendered is not None:
                                    on_rendered(job)
                            if meter is not None:
                                meter.update(1)
                    else:
                        running.discard(item)
                        item.result()       # raises what went wrong beyond a frame's error
                    launch()
            except BaseException as exc:
                for future in running:
                    future.cancel()
                if isinstance(exc, KeyboardInterrupt) and stop_requested() is None:
                    # Not through the command line's handlers (a library caller's Ctrl-C):
                    # stop the running POV-Rays here, and forget the stop once they are gone.
                    request_stop()
                    stopped_here = True
                raise
    finally:
        aborted.set()
        if feeder.is_alive():
            feeder.join()                   # at most the scene it is writing
        if stopped_here:
            clear_stop()
        if meter is not None:
            meter.close()
    errors.sort(key=lambda e: e.frame)
    return rendered, errors


def _render_waiting(job: FrameJob, *, threads: int, retries: int, timeout: float | None,
                    on_frame: Callable[[FrameJob, str | RenderError], None]) -> None:
    """A frame another process held: waited for under its lock, then rendered if need be."""
    try:
        on_frame(job, render_frame(job, threads=threads, retries=retries, timeout=timeout))
    except RenderError as exc:
        on_frame(job, exc)


class _LogProgress:
    """tqdm's progress line, written as a new line every tenth of the way (for logs)."""

    def __init__(self, total: int):
        import time
        from tqdm import tqdm
        self.total, self.done, self.last = total, 0, -1
        self.started, self.clock, self.format = time.time(), time.time, tqdm.format_meter

    def update(self, n: int) -> None:
        self.done += n
        tenth = 10 * self.done // self.total
        if tenth != self.last:
            self.last = tenth
            line = self.format(self.done, self.total, self.clock() - self.started,
                               prefix="render", unit="frame", ascii=True, ncols=80)
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def _progress(total: int):
    """A live tqdm bar on a terminal; on a log, a line every 10%."""
    if sys.stderr.isatty():
        from tqdm import tqdm
        return tqdm(total=total, desc="render", unit="frame", file=sys.stderr,
                    dynamic_ncols=True)
    return _LogProgress(total)


def parse_frame_range(text: str, frames: int) -> list[int]:
    """'A-B', 'A' or 'A,B,C-D' (inclusive, 0-based) -> sorted frame numbers."""
    chosen: set[int] = set()
    shown = repr(text) if len(text) <= 40 else repr(text[:37]) + "..."
    if not text.replace(",", "").strip():
        raise ValueError(f"--frames: must look like A-B or A,B (0-based), got {shown}")
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        low, _, high = part.partition("-")
        dash = "-" in part
        # ASCII digits only ('²'.isdigit() is true), and few enough to read as an int.
        if (not (low.isascii() and low.isdigit()) or len(low) > 18
                or dash and not (high.isascii() and high.isdigit() and len(high) <= 18)):
            raise ValueError(f"--frames: must look like A-B or A,B (0-based), got {shown}")
        a, b = int(low), int(high) if high else int(low)
        if a > b:
            raise ValueError(f"--frames: in {part}, A must be <= B")
        if b >= frames:
            raise ValueError(f"--frames: {part} is outside 0-{frames - 1}")
        chosen.update(range(a, b + 1))
    return sorted(chosen)


def shard_frames(frames: list[int], index: int, count: int) -> list[int]:
    """The ``index``-th of ``count`` disjoint, balanced subsets (sizes differ by at most 1)."""
    return frames[index::count]


def parse_shard(text: str) -> tuple[int, int]:
    """'I/N' (0 <= I < N) -> (I, N)."""
    index, _, count = text.partition("/")
    shown = repr(text) if len(text) <= 40 else repr(text[:37]) + "..."
    # ASCII digits only ('²'.isdigit() is true), and few enough to read as an int.
    if not all(s.isascii() and s.isdigit() and len(s) <= 18 for s in (index, count)):
        raise ValueError(f"--shard: must be I/N with 0 <= I < N, got {shown}")
    if int(count) < 1 or int(index) >= int(count):
        raise ValueError(f"--shard: must be I/N with 0 <= I < N, got {shown}")
    return int(index), int(count)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, like every other bad input
        self.exit(2, f"{self.prog}: {message}\n")


def render_frame_parser() -> argparse.ArgumentParser:
    """``render-frame``'s arguments: everything a frame needs, written by the Make plan."""
    sub = _Parser(prog="python -m pipeline render-frame",
                  description="render frames of an already planned config (for make)")
    sub.add_argument("root", help="the config's output folder, OUTPUT/NAME")
    sub.add_argument("frames", nargs="+", help="frame numbers")
    sub.add_argument("--style", required=True, help="the config's style")
    sub.add_argument("--width", type=int, required=True)
    sub.add_argument("--height", type=int, required=True)
    sub.add_argument("--quality", type=int, required=True)
    sub.add_argument("--antialias", type=float, required=True)
    sub.add_argument("--threads", type=int, required=True, help="POV-Ray threads")
    sub.add_argument("--retries", type=int, required=True,
                     help="further attempts after a failure")
    sub.add_argument("--timeout", type=float, required=True,
                     help="seconds one POV-Ray run may take (render.timeout)")
    sub.add_argument("--workers", type=int, required=True,
                     help="POV-Ray processes this group runs at once")
    sub.add_argument("--stage-digest", required=True,
                     help="the render stage's digest (settings, styles, code)")
    return sub


def render_frame_command(argv: list[str]) -> int:
    """``python -m pipeline render-frame OUTPUT/NAME N [N ...] ...``: frames for Make's rules.

    Touches a frame that is already fresh so that Make, which compares times, agrees that it
    is done.  Every frame is attempted; the exit status is 1 when any failed.
    """
    args = render_frame_parser().parse_args(argv)
    bad = [f for f in args.frames if not f.isdigit()]
    if bad:
        print(f"error: render-frame: frames must be numbers, got {bad!r}", file=sys.stderr)
        return 2
    root = Path(args.root)
    ws = Workspace(root.parent, root.name)
    settings = {"width": args.width, "height": args.height, "quality": args.quality,
                "antialias": args.antialias}
    remove_stale_partials(ws.frames_dir, scenes_dir=ws.scenes_dir, timeout=args.timeout)
    jobs = [frame_job(ws, int(frame), style=args.style, settings=settings,
                      stage_digest=args.stage_digest, scenes_dir=SCENES_DIR)
            for frame in args.frames]
    # Frames another process is rendering (two makes of one config) come last, waited for.
    _, errors = render_local(jobs, workers=args.workers, threads=args.threads,
                             retries=args.retries, timeout=args.timeout, progress=False)
    for error in errors:
        print(f"error: {error}", file=sys.stderr)
    failed = {error.frame for error in errors}
    for job in jobs:
        if job.frame not in failed:
            os.utime(job.png)
    return 1 if errors else 0
