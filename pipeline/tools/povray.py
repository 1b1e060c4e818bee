"""POV-Ray: the one module that runs it.

Rendering is one function that builds an argument list for ``subprocess.run`` (never a shell
string).  A frame is written to a temporary name and renamed when POV-Ray has finished, and a
per-frame digest (a hash of the .pov, its data and the render stage's digest, which covers the
render settings, the style files and this code) records what it was rendered from, so an
unchanged frame is never rendered twice.

This module imports only the standard library: ``python -m pipeline render-frame`` runs once
per group of frames under ``make -j`` and must start fast.
"""

from __future__ import annotations

import hashlib
import os
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from ..formats.files import read_text_or_none, write_atomic
from ..formats.workspace import Workspace

__all__ = ["RenderError", "FrameJob", "frame_job", "povray_command", "render_frame", "POVRAY"]

POVRAY = os.environ.get("POVRAY", "povray")
_TAIL_LINES = 8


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

    def is_fresh(self, digest: str | None = None) -> bool:
        """The PNG exists and was rendered from these inputs (``digest``, if already known)."""
        return Path(self.png).is_file() and \
            read_text_or_none(self.stamp) == (digest or self.digest())


def frame_job(ws: Workspace, frame: int, *, style: str, settings: dict, stage_digest: str,
              scenes_dir: Path) -> FrameJob:
    """The job for ``frame`` of the config whose outputs are in ``ws``."""
    return FrameJob(frame=frame, pov=str(ws.frame_pov(frame)),
                    data=str(ws.frame_data(frame, style)), png=str(ws.frame_png(frame)),
                    log=str(ws.frame_log(frame)), stamp=str(ws.frame_stamp(frame)),
                    scenes_dir=str(scenes_dir), settings=dict(settings),
                    stage_digest=stage_digest)


def povray_command(pov: Path, png: Path, settings: dict, scenes_dir: Path) -> list[str]:
    """The POV-Ray 3.7 command line for one frame (headless, PNG, no display)."""
    args = [POVRAY, f"+I{pov.name}", f"+O{png}", f"+W{settings['width']}",
            f"+H{settings['height']}", "+FN", "-D", "-P", "-V", "+GA",
            f"+Q{settings['quality']}", f"+WT{settings.get('threads', 1)}", f"+L{scenes_dir}"]
    antialias = float(settings.get("antialias", 0))
    # Non-recursive, non-jittered antialiasing: the same scene always gives the same pixels,
    # at any thread count (+AM2 costs far more on scenes of many tiny spheres).
    args += [f"+A{antialias:g}", "+AM1", "+R2", "-J"] if antialias > 0 else ["-A"]
    return args


def render_frame(job: FrameJob, *, threads: int = 1, retries: int = 0,
                 timeout: float | None = None) -> str:
    """Render one frame unless it is fresh; returns 'skipped' or 'rendered'.

    Raises
    ------
    RenderError
        After ``retries`` further attempts have failed too.
    """
    digest = job.digest()          # hashes the frame's inputs: once per call
    if job.is_fresh(digest):
        return "skipped"
    pov, png, log = Path(job.pov), Path(job.png), Path(job.log)
    if not pov.is_file():
        raise RenderError(job.frame, pov, "scene file is missing")
    settings = dict(job.settings, threads=threads)
    png.parent.mkdir(parents=True, exist_ok=True)
    # A per-process temporary name: POV-Ray writes its PNG only at the end, and the rename
    # below is the moment the frame becomes finished.
    png = png.resolve()
    temp = png.parent / f".{png.stem}.{socket.gethostname()}.{os.getpid()}.partial.png"
    attempt = 0
    while True:
        attempt += 1
        started = time.time()
        command = povray_command(pov, temp, settings, Path(job.scenes_dir))
        try:
            result = subprocess.run(command, cwd=pov.parent, capture_output=True, text=True,
                                    errors="replace")
            output, code = result.stdout + result.stderr, result.returncode
        except FileNotFoundError:
            output, code = f"{POVRAY}: command not found", 127
        ok = code == 0 and temp.is_file() and temp.stat().st_size > 0
        seconds = time.time() - started
        header = (f"frame {job.frame} host {socket.gethostname()} attempt {attempt} "
                  f"seconds {seconds:.2f} exit {code}\ncommand: {' '.join(command)}\n")
        write_atomic(log, header + output)
        if ok:
            os.replace(temp, png)
            write_atomic(job.stamp, digest)
            return "rendered"
        temp.unlink(missing_ok=True)
        if attempt > retries:
            raise RenderError(job.frame, pov, _message_tail(output) or f"exit status {code}", log)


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
