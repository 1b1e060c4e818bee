"""POV-Ray: the one module that runs it.

Rendering is one function that builds an argument list for ``subprocess.Popen`` (never a shell
string).  A frame is written to a temporary name and renamed when POV-Ray has finished and the
image has been checked whole, and a per-frame digest (a hash of the .pov, its data and the
render stage's digest, which covers the render settings, the style files and this code) records
what it was rendered from, so an unchanged frame is never rendered twice.

What can go wrong with a run, and what is done about it:

- POV-Ray re-splits its options at spaces, quotes, ``;``, ``=`` and ``#``, and mangles names
  that are not ASCII, so it is only ever given names made of our own characters: it runs in
  the frame's scenes folder, reads the ``.pov`` by its bare name, finds the styles through a
  symbolic link beside the scenes (``.styles-HASH``, never the checkout's own path), and
  writes its PNG to standard output (``+O-``), which this module writes to a temporary name
  (``frames/.frame_NNNN.HOST.PID.partial.png``).  Written to a file, POV-Ray also keeps a render
  state file beside it (``.pov-state``), every block of pixels written and flushed as it is
  rendered, for ``+C``: 5 to 7% of each frame's CPU (measured on cloud and tree frames) that
  no film uses, since a stopped frame is rendered again whole.
- An image that does not decode completely at the configured size is a failed attempt, and a
  frame whose PNG is not whole is never fresh, so it is rendered again before the movie.
- A run that takes longer than ``timeout`` seconds has its process group killed and counts as
  a failed attempt.
- A signal (see ``pipeline.engine.signals``) kills every registered child process group at once
  and no attempt is retried after it; the partial files of runs that died are removed by the
  next run (with the ``.pov-state`` files of earlier versions, which had POV-Ray write there).
- A frame being rendered by one process is not rendered by another: each frame is rendered under
  its own lock (``OUTPUT/NAME/.locks/frames/frame_NNNN.lock``), and freshness is checked again
  once the lock is held.
- Several frames may share one POV-Ray (:func:`render_frames`, its animation mode): a driver
  scene beside the frames' scenes (``.frames.HOST.PID.THREAD.pov``) includes each one by
  ``frame_number``, and the PNGs follow one another on standard output.  Each frame is kept
  as it comes, as a frame alone is; what the run did not finish is rendered one frame a
  POV-Ray.  The driver of a run that died is removed by the next run, as its partials are.

This module imports only the standard library: ``python -m pipeline render-frame`` runs once
per group of frames under ``make -j`` and must start fast.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import os
import re
import selectors
import shutil
import signal
import socket
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from ..formats.files import read_text_or_none, write_atomic
from ..formats.png import png_bytes_problem, png_end, png_problem
from ..formats.workspace import Workspace, frame_name
from .children import (Interrupted, check_stop, kill_process_group, register_child,
                       stop_requested, unregister_child)

__all__ = ["RenderError", "FrameJob", "frame_job", "povray_command", "render_frame",
           "render_frames", "remove_stale_partials", "FRAMES_PER_RUN", "POVRAY"]

POVRAY = os.environ.get("POVRAY", "povray")
_TAIL_LINES = 8
# What POV-Ray may be shown on its command line: it splits options at spaces and quotes, reads
# ';' as a comment, '=' as an INI assignment and '#' as a comment, and mangles non-ASCII names.
_SAFE_NAME = re.compile(r"[A-Za-z0-9_./-]+")
_PARTIAL = re.compile(r"\.(?P<frame>frame_\d+)\.(?P<host>.+)\.(?P<pid>\d+)\.partial\.(png|pov-state)")
# The scene that has one POV-Ray render several frames (see render_frames), in the scenes folder.
_DRIVER = re.compile(r"\.frames\.(?P<host>.+)\.(?P<pid>\d+)\.\d+\.pov")
# The most frames one POV-Ray renders in its animation mode (render_frames).  A frame in a
# process of its own pays POV-Ray's start-up again: on the default film, POV-Ray's own
# figures cover 87% of its processes' CPU one frame a process and 89% six frames a process.
# More frames a run would save little more, and the frames a run holds are not the other
# workers' to take until it is done with them.
FRAMES_PER_RUN = 6


class RenderError(RuntimeError):
    """POV-Ray failed on a frame; carries the .pov path and the tail of POV-Ray's output."""

    def __init__(self, frame: int, pov: Path, tail: str, log: Path | None = None):
        self.frame, self.pov, self.tail, self.log = frame, pov, tail, log
        where = f" (log: {log})" if log else ""
        super().__init__(f"frame {frame}: POV-Ray failed on {pov}{where}: {tail}")


@dataclass(frozen=True)
class FrameJob:
    """Everything one frame's render needs; plain data, so it can travel to any worker."""

    frame: int
    pov: str
    data: str
    png: str
    log: str
    stamp: str
    scenes_dir: str
    settings: dict
    """POV-Ray's settings: width, height, quality, antialias."""
    stage_digest: str
    """The render stage's digest: its settings, the style files and the code that renders."""
    lock: str = ""
    """The frame's lock file (default: OUTPUT/NAME/.locks/frames/frame_NNNN.lock)."""

    def digest(self) -> str:
        """What the frame is rendered from: its .pov, its data and the render stage."""
        h = hashlib.sha256()
        for path in (self.pov, self.data):
            try:
                h.update(Path(path).read_bytes())
            except FileNotFoundError:
                h.update(b"missing")
        h.update(self.stage_digest.encode())
        return h.hexdigest()[:24]

    def image_problem(self) -> str | None:
        """Why the frame's PNG is not a whole image of the configured size (None: it is)."""
        return png_problem(self.png, int(self.settings["width"]), int(self.settings["height"]))

    def is_fresh(self, digest: str | None = None) -> bool:
        """The PNG was rendered from these inputs (``digest``, if already known) and decodes
        completely at the configured width x height."""
        return Path(self.png).is_file() and \
            read_text_or_none(self.stamp) == (digest or self.digest()) and \
            self.image_problem() is None

    def lock_path(self) -> Path:
        if self.lock:
            return Path(self.lock)
        # OUTPUT/NAME/.stamps/frames/frame_NNNN.key -> OUTPUT/NAME/.locks/frames/frame_NNNN.lock
        stamp = Path(self.stamp)
        return stamp.parent.parent.parent / ".locks" / "frames" / f"{stamp.stem}.lock"


def frame_job(ws: Workspace, frame: int, *, style: str, settings: dict, stage_digest: str,
              scenes_dir: Path) -> FrameJob:
    """The job for ``frame`` of the config whose outputs are in ``ws``."""
    return FrameJob(frame=frame, pov=str(ws.frame_scene(frame, style)),
                    data=str(ws.frame_data(frame, style)), png=str(ws.frame_png(frame)),
                    log=str(ws.frame_log(frame)), stamp=str(ws.frame_stamp(frame)),
                    scenes_dir=str(scenes_dir), settings=dict(settings),
                    stage_digest=stage_digest,
                    lock=str(ws.locks / "frames" / f"{frame_name(frame)}.lock"))


def povray_command(pov: Path, png: Path | str, settings: dict, scenes_dir: Path) -> list[str]:
    """The POV-Ray 3.7 command line for one frame (headless, PNG, no display).

    ``png`` and ``scenes_dir`` are passed as they are (``-`` for the PNG on standard output):
    :func:`render_frame` gives names relative to the scenes folder, made of characters POV-Ray
    cannot misread.
    """
    args = [_povray_program(), f"+I{pov.name}", f"+O{png}", f"+W{settings['width']}",
            f"+H{settings['height']}", "+FN", "-D", "-P", "-V", "+GA",
            f"+Q{settings['quality']}", f"+WT{settings.get('threads', 1)}", f"+L{scenes_dir}"]
    antialias = float(settings.get("antialias", 0))
    # Non-recursive, non-jittered antialiasing: the same scene always gives the same pixels,
    # at any thread count (+AM2 costs far more on scenes of many tiny spheres).
    args += [f"+A{antialias:g}", "+AM1", "+R2", "-J"] if antialias > 0 else ["-A"]
    return args


def _povray_program() -> str:
    # POV-Ray runs in the scenes folder: a relative path to the program is taken from here.
    return os.path.abspath(POVRAY) if os.sep in POVRAY else POVRAY


def _host() -> str:
    """This host's name, in characters that are safe in a file name POV-Ray is given."""
    return re.sub(r"[^A-Za-z0-9.-]", "_", socket.gethostname()) or "host"


def _pid_is_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:             # another user's process
        return True
    return True


def remove_stale_partials(frames_dir: str | Path, *, scenes_dir: str | Path | None = None,
                          frame: str | None = None, timeout: float | None = None) -> int:
    """Remove the partial files (``.frame_NNNN.HOST.PID.partial.png`` and POV-Ray's
    ``.partial.pov-state``) that no live run is writing, and in ``scenes_dir`` the driver
    scenes of runs of several frames (``.frames.HOST.PID.THREAD.pov``) that no live run
    reads; returns how many were removed.

    A file is stale when its process, on this host, is gone, or (from any host) when it is
    older than twice the render timeout plus a minute: no live attempt lasts that long.  The
    files of this process are left alone here (its own attempts remove theirs), as are those
    of live processes.  ``frame`` ('frame_0003') limits it to one frame's partial files.
    """
    host, me, removed = _host(), os.getpid(), 0
    too_old = 2 * (timeout or 600.0) + 60.0
    folders = [(frames_dir, _PARTIAL)] + ([(scenes_dir, _DRIVER)] if scenes_dir else [])
    for folder, pattern in folders:
        try:
            entries = list(os.scandir(folder))
        except (FileNotFoundError, NotADirectoryError):
            continue
        for entry in entries:
            match = pattern.fullmatch(entry.name)
            if not match or (frame is not None and match.groupdict().get("frame") != frame):
                continue
            owner_host, pid = match["host"], int(match["pid"])
            try:
                age = time.time() - entry.stat(follow_symlinks=False).st_mtime
            except FileNotFoundError:
                continue
            dead = owner_host == host and pid != me and not _pid_is_alive(pid)
            if dead or age > too_old:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(entry.path)
                    removed += 1
    return removed


def _styles_link(scenes: Path, styles: Path) -> str:
    """A relative name, inside ``scenes``, for the checkout's styles folder ``styles``.

    A symbolic link ``.styles-HASH`` (POV-Ray follows it), made atomically when missing or wrong,
    so that the checkout's own path, whatever its characters, never reaches POV-Ray's command
    line.  The name depends on the target, so runs from different checkouts never fight over it.
    """
    target = str(styles.resolve())
    name = f".styles-{hashlib.sha256(target.encode()).hexdigest()[:12]}"
    link = scenes / name
    with contextlib.suppress(OSError):
        if os.readlink(link) == target:
            return name
    temp = scenes / f"{name}.{_host()}.{os.getpid()}.{threading.get_ident()}.tmp"
    try:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temp)
        os.symlink(target, temp)
        os.replace(temp, link)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        if _SAFE_NAME.fullmatch(target):            # no link here, but POV-Ray can read it
            return target
        raise OSError(exc.errno, f"cannot link the styles folder {target} into {scenes} "
                                 f"({exc.strerror})") from None
    return name


@contextlib.contextmanager
def _frame_lock(job: FrameJob, blocking: bool) -> Iterator[bool]:
    """The frame's lock (flock: the kernel drops it if we die); yields False when it is held
    elsewhere and ``blocking`` is False.

    A blocking wait polls, so that a signal stops a worker thread waiting here too.
    """
    path = job.lock_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        pause = 0.01
        while True:
            check_stop()
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise
            if not blocking:
                yield False
                return
            time.sleep(pause)
            pause = min(0.2, pause * 2)
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


# POV-Ray 3.7's last statistics: the trace time and its CPU-seconds.  It prints them once the
# image is written, then waits about 0.35 s for its threads before it says "POV-Ray finished"
# and exits, idle: a frame whose statistics are out and whose image is whole is done then.
_LAST_FIGURES = re.compile(rb"Trace Time:[^\n]*\n[^\n]*CPU-seconds total\n")
# POV-Ray writes its image to standard output through C's buffered stream, which a pipe gets
# whole only at the exit; unbuffered (coreutils' stdbuf, where there is one) it comes before
# the statistics.  Without stdbuf every frame waits for POV-Ray's exit.
_UNBUFFERED = ["stdbuf", "-o0"] if shutil.which("stdbuf") else []
# How long a POV-Ray whose frame is done may take to exit before its group is killed.
_EXIT_GRACE = 30.0


def _run_povray(command: list[str], cwd: Path, timeout: float | None,
                done: Callable[[bytes], bool]) -> tuple[bytes, str, int | None, bool]:
    """Run POV-Ray in its own process group; returns (standard output, its messages (standard
    error), exit status, timed out).

    ``done(image)``, asked once POV-Ray's last statistics are out, says whether the frame is
    whole: then this returns at once, with the status None, and POV-Ray's exit is awaited
    beside the next frames (and its process group killed if it does not come).  On timeout
    the whole group is killed (POV-Ray and anything it started).
    """
    try:
        process = subprocess.Popen(_UNBUFFERED + command, cwd=cwd, stdin=subprocess.DEVNULL,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   start_new_session=True)
    except FileNotFoundError:
        return b"", f"{command[0]}: command not found", 127, False
    except OSError as exc:
        return b"", f"{command[0]}: {exc.strerror or exc}", 126, False
    timed_out = ended_early = False
    out, err = bytearray(), bytearray()
    try:
        register_child(process)     # inside the try: a signal here still kills it below
        try:
            ended_early = _read_until_done(process, out, err, timeout, done)
            if not ended_early:
                process.wait(timeout=None if timeout is None else 5)
        except subprocess.TimeoutExpired:
            timed_out = True
            kill_process_group(process)
            try:
                rest, more = process.communicate(timeout=5)
                out += rest or b""
                err += more or b""
            except subprocess.TimeoutExpired:   # something outside the group holds its pipes
                process.wait()
        return (bytes(out), bytes(err).decode(errors="replace"),
                None if ended_early else process.returncode, timed_out)
    finally:
        _let_go(process, ended_early)


def _let_go(process: subprocess.Popen, done: bool) -> None:
    """A POV-Ray whose frames are all ``done`` exits on its own, awaited beside the next
    frames; any other (failed, out of time, stopped, or a signal on its way) is ended now."""
    if done and stop_requested() is None:
        threading.Thread(target=_await_exit, args=(process,), daemon=True,
                         name="POV-Ray's exit").start()
    else:
        _close(process)


def _read_until_done(process: subprocess.Popen, out: bytearray, err: bytearray,
                     timeout: float | None, done) -> bool:
    """Read POV-Ray's output until both streams end (False) or ``done`` says its frame is
    whole (True); subprocess.TimeoutExpired after ``timeout`` seconds."""
    deadline = None if timeout is None else time.monotonic() + timeout
    figures = False
    with selectors.DefaultSelector() as streams:
        streams.register(process.stdout, selectors.EVENT_READ, out)
        streams.register(process.stderr, selectors.EVENT_READ, err)
        while streams.get_map():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(process.args, timeout)
            for key, _ in streams.select(left):
                chunk = os.read(key.fd, 1 << 16)
                if not chunk:
                    streams.unregister(key.fileobj)
                    continue
                key.data.extend(chunk)
                if key.data is err and not figures:
                    figures = _LAST_FIGURES.search(err) is not None
                    if not figures:
                        continue
                elif not (figures and key.data is out):
                    continue
                # The figures are out: the image was written before them, though its last
                # bytes may still be in the pipe, read in this round or the next.  Once POV-Ray
                # says it has finished, its exit follows at once, and is awaited.
                if b"POV-Ray finished" not in err and done(bytes(out)):
                    return True
    return False


def _await_exit(process: subprocess.Popen) -> None:
    """Let a POV-Ray whose frame is done finish on its own, then forget it."""
    try:
        process.communicate(timeout=_EXIT_GRACE)
    except (subprocess.TimeoutExpired, OSError, ValueError):
        pass
    finally:
        _close(process)


def _close(process: subprocess.Popen) -> None:
    unregister_child(process)
    if process.returncode is None:          # unwinding (a signal), or hung: never leave it
        kill_process_group(process)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(timeout=5)
    for stream in (process.stdout, process.stderr):
        if stream is not None:
            with contextlib.suppress(OSError):
                stream.close()


def render_frame(job: FrameJob, *, threads: int = 1, retries: int = 0,
                 timeout: float | None = None, blocking: bool = True) -> str:
    """Render one frame unless it is fresh; returns 'skipped' or 'rendered', or 'busy' when
    ``blocking`` is False and another process holds the frame's lock.

    POV-Ray runs under the frame's lock, at most ``timeout`` seconds an attempt; an attempt
    fails when POV-Ray fails, runs out of time, or leaves an image that does not decode
    completely at the configured size.

    Raises
    ------
    RenderError
        After ``retries`` further attempts have failed too.
    Interrupted
        When a signal stopped the run (nothing is retried then).
    """
    with contextlib.ExitStack() as lock:
        digest, status = _take(job, lock, blocking)
        if isinstance(status, RenderError):
            raise status
        if status is not None:
            return status
        if job.pov.endswith(DENSITY_SCENE):
            return _render_density_locked(job, digest)
        return _render_locked(job, digest, threads=threads, retries=retries, timeout=timeout)


def _take(job: FrameJob, lock: contextlib.ExitStack,
          blocking: bool) -> tuple[str, str | RenderError | None]:
    """The frame's digest (its inputs hashed: once per call) and, when it is not this
    process's to render, why: 'skipped' (fresh), 'busy' (another process holds its lock and
    ``blocking`` is False) or a RenderError (no scene).  Otherwise (status None) its lock is
    held in ``lock`` and it is still stale."""
    digest = job.digest()
    if job.is_fresh(digest):
        return digest, "skipped"
    if not Path(job.pov).is_file():
        return digest, RenderError(job.frame, Path(job.pov), "scene file is missing")
    if not lock.enter_context(_frame_lock(job, blocking)):
        return digest, "busy"
    if job.is_fresh(digest):        # rendered by another process while we waited
        return digest, "skipped"
    return digest, None


# The density style's scene file: rendered in this process by pipeline/scene/flame.py.
DENSITY_SCENE = ".flame.json"


def render_frames(jobs: list[FrameJob], *, threads: int = 1, retries: int = 0,
                  timeout: float | None = None,
                  on_frame: Callable[[FrameJob, str | RenderError], None] | None = None
                  ) -> list[tuple[FrameJob, str | RenderError]]:
    """Render several frames, with one POV-Ray where it can: each job's status ('skipped',
    'rendered', 'busy': another process holds its lock) or its RenderError, in order.
    ``on_frame(job, status)`` is called as soon as each frame's status is known.

    The frames that need rendering are taken under their locks (never waited for) and given
    to one POV-Ray in its animation mode (``+KFI``/``+KFF``), whose driver scene includes each
    frame's scene by ``frame_number``: the same scenes, the same pixels, one start-up.  Its
    PNGs come one after another on standard output, and each frame is written, stamped and
    logged as soon as its image is whole and its statistics are out.  A frame the run did
    not finish (POV-Ray failed on it, or ran out of time) and every frame after it are then
    rendered one POV-Ray each, with their retries, which name what went wrong.  A density
    frame is drawn here, as :func:`render_frame` draws it.

    Raises Interrupted when a signal stopped the run (the frames finished before are kept).
    """
    status: dict[int, str | RenderError] = {}

    def report(job: FrameJob, result: str | RenderError) -> None:
        status[job.frame] = result
        if on_frame is not None:
            on_frame(job, result)

    with contextlib.ExitStack() as locks:
        todo: list[tuple[FrameJob, str]] = []
        for job in jobs:
            digest, taken = _take(job, locks, blocking=False)
            if taken is not None:
                report(job, taken)
            elif job.pov.endswith(DENSITY_SCENE):   # drawn here, no POV-Ray
                report(job, _render_density_locked(job, digest))
            else:
                todo.append((job, digest))
        if len(todo) > 1:
            _render_batch_locked(todo, threads=threads, timeout=timeout,
                                 kept=lambda job: report(job, "rendered"))
        for job, digest in todo:
            if job.frame in status:         # kept by the run
                continue
            try:
                report(job, _render_locked(job, digest, threads=threads, retries=retries,
                                           timeout=timeout))
            except RenderError as exc:
                report(job, exc)
    return [(job, status[job.frame]) for job in jobs]


def _render_batch_locked(todo: list[tuple[FrameJob, str]], *, threads: int,
                         timeout: float | None, kept: Callable[[FrameJob], None]) -> None:
    """One POV-Ray in animation mode for the frames of ``todo`` (their locks held);
    ``kept(job)`` is called for each frame it finished (written, stamped, logged), as it
    does.  Anything that keeps the run from starting (a name POV-Ray could misread, the
    styles' link) leaves every frame to the single renders, which report it."""
    first = todo[0][0]
    scenes = Path(first.pov).resolve().parent
    if any(Path(job.pov).resolve().parent != scenes or job.settings != first.settings
           or not _SAFE_NAME.fullmatch(Path(job.pov).name) for job, _ in todo):
        return
    try:
        library = _styles_link(scenes, Path(first.scenes_dir))
    except OSError:
        return
    driver = scenes / f".frames.{_host()}.{os.getpid()}.{threading.get_ident()}.pov"
    cases = "".join(f'#case ({i}) #include "{Path(job.pov).name}" #break\n'
                    for i, (job, _) in enumerate(todo))
    settings = dict(first.settings, threads=threads)
    width, height = int(settings["width"]), int(settings["height"])
    command = povray_command(driver, "-", settings, Path(library)) + \
        ["+KFI0", f"+KFF{len(todo) - 1}"]
    frames = " ".join(str(job.frame) for job, _ in todo)
    began = [time.time(), time.monotonic()]

    def finished(k: int, image: bytes, said: str) -> bool:
        """Frame ``k`` of the run: its image and its part of POV-Ray's messages."""
        job, digest = todo[k]
        png = Path(job.png).resolve()
        seconds = time.monotonic() - began[1]
        problem = png_bytes_problem(image, width, height)
        temp = png.parent / f".{png.stem}.{_host()}.{os.getpid()}.partial.png"
        if problem is None:
            png.parent.mkdir(parents=True, exist_ok=True)
            problem = _write_image(image, temp)
        if problem is not None:
            temp.unlink(missing_ok=True)
            return False
        try:
            write_atomic(job.log, f"frame {job.frame} host {socket.gethostname()} attempt 1 "
                                  f"seconds {seconds:.2f} exit 0 started {began[0]:.3f}\n"
                                  f"command: {' '.join(command)}\ncwd: {scenes}\n"
                                  f"run: frame {k + 1} of {len(todo)} of one POV-Ray "
                                  f"(frames {frames})\n" + said)
            os.replace(temp, png)
            write_atomic(job.stamp, digest)
        except OSError:             # rendered alone again, which says what could not be written
            temp.unlink(missing_ok=True)
            return False
        began[:] = [time.time(), time.monotonic()]
        kept(job)
        return True

    try:
        write_atomic(driver, "// Frames rendered by one POV-Ray: its frame_number picks the "
                             "scene.\n#switch (frame_number)\n" + cases + "#end\n")
        _run_batch(command, scenes, timeout, len(todo), finished)
    finally:
        driver.unlink(missing_ok=True)


def _run_batch(command: list[str], cwd: Path, timeout: float | None, count: int,
               finished: Callable[[int, bytes, str], bool]) -> None:
    """Run an animation of ``count`` frames; ``finished(k, image, messages)`` is called for
    each frame, in order, once its PNG is whole and its statistics are out, and says whether
    it was kept.  Returns when every frame is kept (POV-Ray's exit is awaited beside the next
    frames, as for one frame), when POV-Ray ends, or when one was not kept or took longer
    than ``timeout`` seconds (POV-Ray's process group is killed then)."""
    try:
        process = subprocess.Popen(_UNBUFFERED + command, cwd=cwd, stdin=subprocess.DEVNULL,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   start_new_session=True)
    except OSError:
        return
    out, err = bytearray(), bytearray()
    kept, image_at, said_at, ended_early = 0, 0, 0, False
    try:
        register_child(process)
        deadline = None if timeout is None else time.monotonic() + timeout
        with selectors.DefaultSelector() as streams:
            streams.register(process.stdout, selectors.EVENT_READ, out)
            streams.register(process.stderr, selectors.EVENT_READ, err)
            while streams.get_map() and kept < count:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return                       # out of time: killed below
                for key, _ in streams.select(left):
                    chunk = os.read(key.fd, 1 << 16)
                    if not chunk:
                        streams.unregister(key.fileobj)
                    else:
                        key.data.extend(chunk)
                # Each frame whose image is whole and whose statistics are out, in order.
                while kept < count:
                    image_end = png_end(out, image_at)
                    figures = _LAST_FIGURES.search(err, said_at)
                    if image_end is None or figures is None:
                        break
                    if not finished(kept, bytes(out[image_at:image_end]),
                                    err[said_at:figures.end()].decode(errors="replace")):
                        return
                    kept, image_at, said_at = kept + 1, image_end, figures.end()
                    deadline = None if timeout is None else time.monotonic() + timeout
        ended_early = kept == count and b"POV-Ray finished" not in err
    finally:
        _let_go(process, ended_early)


def _render_density_locked(job: FrameJob, digest: str) -> str:
    """A frame of the density style: the flame renderer, in this process (loaded on first
    use: the POV-Ray styles' render-frame needs no third-party library)."""
    import json
    from ..scene.flame import render_scene_file
    png, log = Path(job.png).resolve(), Path(job.log)
    started, began = time.monotonic(), time.time()
    try:
        image = render_scene_file(json.loads(Path(job.pov).read_text()),
                                  width=int(job.settings["width"]),
                                  height=int(job.settings["height"]))
    except (OSError, ValueError, KeyError) as exc:
        raise RenderError(job.frame, Path(job.pov), f"density scene unreadable: {exc}") from None
    from ..formats.images import write_image
    write_image(png, image, compression=1)
    write_atomic(log, f"frame {job.frame} host {socket.gethostname()} attempt 1 seconds "
                      f"{time.monotonic() - started:.2f} exit 0 started {began:.3f}\n"
                      f"renderer: density (pipeline/scene/flame.py), in process "
                      f"{os.getpid()}\n")
    write_atomic(job.stamp, digest)
    return "rendered"


def _render_locked(job: FrameJob, digest: str, *, threads: int, retries: int,
                   timeout: float | None) -> str:
    pov, png, log = Path(job.pov).resolve(), Path(job.png).resolve(), Path(job.log)
    settings = dict(job.settings, threads=threads)
    width, height = int(settings["width"]), int(settings["height"])
    png.parent.mkdir(parents=True, exist_ok=True)
    scenes = pov.parent
    # A per-process temporary name for the PNG POV-Ray writes to standard output: the rename
    # below is the moment the frame becomes finished.
    temp = png.parent / f".{png.stem}.{_host()}.{os.getpid()}.partial.png"
    remove_stale_partials(png.parent, frame=png.stem, timeout=timeout)
    try:
        library = _styles_link(scenes, Path(job.scenes_dir))
    except OSError as exc:
        raise RenderError(job.frame, Path(job.pov), str(exc.strerror or exc)) from None
    if not _SAFE_NAME.fullmatch(pov.name):
        raise RenderError(job.frame, Path(job.pov), "cannot name the scene safely for POV-Ray")
    command = povray_command(pov, "-", settings, Path(library))
    attempt = 0
    try:
        while True:
            check_stop()
            attempt += 1
            started, began = time.monotonic(), time.time()
            image, output, code, timed_out = _run_povray(
                command, scenes, timeout,
                done=lambda image: png_bytes_problem(image, width, height) is None)
            seconds = time.monotonic() - started
            whole = code is None    # checked whole, and its figures out: its exit is awaited
            if whole:
                output += "(done: the image whole and the statistics out; exit not awaited)\n"
                code = 0
            if code != 0 and image and b"\0" not in image:   # words, not (part of) an image
                output = image.decode(errors="replace") + output
            if timed_out:
                problem = f"timed out after {timeout:g} s"
            elif code == 0:
                found = None if whole else png_bytes_problem(image, width, height)
                problem = (f"POV-Ray exited 0 but its image {found}" if found
                           else _write_image(image, temp))
            else:
                problem = None
            stopped = stop_requested()
            if stopped is not None and (code != 0 or problem):
                problem = f"interrupted ({signal.Signals(stopped).name})"
            header = (f"frame {job.frame} host {socket.gethostname()} attempt {attempt} "
                      f"seconds {seconds:.2f} exit {code} started {began:.3f}\n"
                      + (f"failed: {problem}\n" if problem else "")
                      + f"command: {' '.join(command)}\ncwd: {scenes}\n")
            write_atomic(log, header + output)
            if code == 0 and problem is None:
                os.replace(temp, png)
                write_atomic(job.stamp, digest)
                return "rendered"
            temp.unlink(missing_ok=True)
            if stopped is not None:
                raise Interrupted(stopped)
            if attempt > retries:
                tail = problem or _message_tail(output) or f"exit status {code}"
                if attempt > 1:
                    tail += f" ({attempt} attempts)"
                raise RenderError(job.frame, Path(job.pov), tail, log)
    finally:
        temp.unlink(missing_ok=True)


def _write_image(image: bytes, temp: Path) -> str | None:
    """Write the PNG POV-Ray gave on standard output (checked whole) to ``temp``; None, or
    why it could not be written."""
    try:
        with open(temp, "wb") as out:
            out.write(image)
    except OSError as exc:
        return f"its image could not be written to {temp}: {exc.strerror or exc}"
    return None


def _message_tail(output: str) -> str:
    """The end of POV-Ray's message: its error lines if it printed any, else its last lines.

    POV-Ray ends even a failed run with pages of statistics, so the plain last lines rarely
    say what went wrong.
    """
    # Not errors: the banner's "Fatal Stream to console...On", and the notice that a user's
    # own povray.conf is missing.
    lines = [line.strip() for line in output.strip().splitlines()
             if line.strip() and "Stream to console" not in line
             and "user configuration file" not in line]
    errors = [i for i, line in enumerate(lines)
              if "error" in line.lower() or "cannot" in line.lower() or "fatal" in line.lower()]
    if errors:
        # Each error line and the one after it (POV-Ray wraps its parse messages).
        keep = sorted({j for i in errors for j in (i, i + 1) if j < len(lines)})
        return " | ".join(lines[j] for j in keep[:_TAIL_LINES])
    return " | ".join(lines[-_TAIL_LINES:])
