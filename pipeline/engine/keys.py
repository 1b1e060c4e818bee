"""What each stage depends on, as a document and its digest; stamps, freshness and locks.

A stage's key document holds the config values it reads, the digest of its code, the digest
of the checkout files it reads, and the digests of the stages before it (a per-frame stage
leaves those out: each frame is keyed by the content of its own input files).  The documents
are written to ``keys/STAGE.json`` only when they change, and a finished stage writes its
digest to ``.stamps/STAGE.key``, last, after all its outputs.  A stage is fresh when its stamp
holds the digest of its current inputs and its outputs exist.  Make uses the same files: a
stamp is a target, the key files are its prerequisites.

Standard library only, like the table it reads: the Make plan step runs at every ``make``.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Callable, Iterator

from ..formats.checkout import REPO_ROOT
from ..formats.files import read_text_or_none, write_if_changed
from ..formats.workspace import Workspace, frame_name
from ..stages.graph import STAGES, Stage, stage, upstream
from .code import code_digest

__all__ = ["digest", "files_digest", "key_documents", "write_key_files", "stage_outputs",
           "make_prerequisites", "is_fresh", "locked"]


def digest(document: Any) -> str:
    """A stable hash of a JSON-able document."""
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def files_digest(pattern: str) -> str:
    """A digest of the checkout's files matching ``pattern`` (names and contents)."""
    h = hashlib.sha256()
    for path in sorted(REPO_ROOT.glob(pattern)):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:20]


def key_documents(value: Callable[[str], Any]) -> dict[str, dict]:
    """Every stage's key document, in table order; ``value('render.width')`` reads the config."""
    docs: dict[str, dict] = {}
    for s in STAGES:
        doc: dict[str, Any] = {"config": {key: value(key) for key in s.config},
                               "code": code_digest(s.run.partition(":")[0])}
        if s.files:
            doc["files"] = {pattern: files_digest(pattern) for pattern in s.files}
        after = {up: digest(docs[up]) for up in s.after if not stage(up).per_frame}
        if after and not s.per_frame:
            doc["after"] = after
        docs[s.name] = doc
    return docs


def write_key_files(ws: Workspace, docs: dict[str, dict]) -> bool:
    """Write keys/STAGE.json for every stage (only those that changed); True if any did."""
    changed = False
    for name, doc in docs.items():
        text = json.dumps(doc, sort_keys=True, indent=1) + "\n"
        changed |= write_if_changed(ws.key_file(name), text)
    return changed


def stage_outputs(ws: Workspace, s: Stage, frames: int | None = None) -> list[Path]:
    """The files ``s`` writes: its single outputs, and its per-frame ones when ``frames``."""
    name = ws.root.name
    paths = []
    for pattern in s.writes:
        if "{locus}" in pattern:
            paths += [ws.root / pattern.format(locus=stem) for stem in ws.locus_stems()]
        elif "{frame}" not in pattern:
            paths.append(ws.root / pattern.format(name=name))
        elif frames is not None:
            paths += [ws.root / pattern.format(name=name, frame=frame_name(k))
                      for k in range(frames)]
    return paths


def make_prerequisites(ws: Workspace, s: Stage, frames: int) -> list[Path]:
    """What Make compares a stage's target against (its stamp, or for a per-frame stage, each
    frame's first output).

    A stage after a per-frame stage waits for every frame; a per-frame stage for the stamps of
    the stages before it; any other stage for its own key file and those of all stages before
    it, so that one process brings the whole chain up to date, and for the outputs of the
    stages before it, so that one deleted upstream output is made again by any later goal.
    """
    own = [ws.key_file(s.name)]
    per_frame = [stage(up) for up in s.after if stage(up).per_frame]
    if per_frame:
        return [ws.root / up.writes[0].format(frame=frame_name(k))
                for up in per_frame for k in range(frames)] + own
    if s.per_frame:
        return [ws.stamp(up) for up in s.after] + own
    before = upstream(s.name)
    return ([ws.key_file(up.name) for up in before]
            + [path for up in before for path in stage_outputs(ws, up)] + own)


def is_fresh(ws: Workspace, s: Stage, want: str, frames: int) -> bool:
    """Its stamp holds ``want`` and its outputs are there.

    Agrees with Make, which compares times: a fresh stage whose stamp or outputs (its targets in
    the Make include) are older than one of its prerequisites (a key rewritten by an edit that
    was then undone, an upstream output made again, a frame that was only touched) has them
    touched, or Make would run the stage at every ``make``.
    """
    stamp = ws.stamp(s.name)
    if read_text_or_none(stamp) != want:
        return False
    outputs = stage_outputs(ws, s)
    if not all(path.is_file() for path in outputs):
        return False
    targets = [stamp, *outputs]
    oldest = min(path.stat().st_mtime for path in targets)
    for path in make_prerequisites(ws, s, frames):
        with contextlib.suppress(FileNotFoundError):
            if path.stat().st_mtime > oldest:
                for target in targets:
                    os.utime(target)
                break
    return True


@contextlib.contextmanager
def locked(ws: Workspace, name: str) -> Iterator[None]:
    """An exclusive lock on OUTPUT/NAME/.locks/NAME.lock (flock: released if we die).

    ``fcntl.flock`` by hand rather than a lock library: the kernel drops the lock of a killed
    process, so a lock file left behind never blocks the next run.
    """
    lock = ws.locks / f"{name}.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
