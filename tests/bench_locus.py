"""The adaptive locus against the full grid: 512 x 512 of configs/dragon-sierpinski.yaml.

Both runs are ``python -m pipeline locus`` on a temporary config (resolution 512,
``locus.refine: adaptive`` or ``full``), timed from outside, process start included.  Agreement
is the share of cells whose verdicts in the two ``locus.npz`` are equal.  Every differing cell
has its bottleneck gap bracketed by deciding it again at other tolerances: a verdict False at
``t`` proves a gap above ``t``, True at ``t`` a gap at most ``1.1 t`` (see
pipeline/maths/connectivity.py); only cells consistent with the band (tau, 1.1 tau] may differ,
that is whose bracket lies within (tau / 1.1, 1.21 tau], as near as the band lets one tell.

Run alone: ``.venv/bin/python -m tests.bench_locus``.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from pipeline.formats.config import load_config
from pipeline.formats.correspondence_json import read_pairings
from pipeline.maths.connectivity import connected_batch
from pipeline.maths.sequence import build_sequence

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "configs" / "dragon-sierpinski.yaml"
RESOLUTION = 512
GOAL_SECONDS = 10.0
GOAL_AGREEMENT = 0.999
# Tolerance factors, of tau, at which a differing cell is decided again.
BRACKET = np.round(np.arange(0.80, 1.41, 0.02), 2)


def temporary_config(folder: Path, refine: str) -> Path:
    doc = yaml.safe_load(CONFIG.read_text())
    for end in ("initial", "final"):
        doc[end] = str((CONFIG.parent / doc[end]).resolve())
    doc["locus"] = {**doc.get("locus", {}), "resolution": RESOLUTION, "refine": refine}
    path = folder / f"{refine}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run_locus(folder: Path, refine: str) -> tuple[float, np.ndarray, int]:
    """Seconds of ``python -m pipeline locus``, the verdicts, and the cells it decided."""
    config = temporary_config(folder, refine)
    output = folder / f"out-{refine}"
    started = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "pipeline", "locus", str(config),
                             "--output", str(output)], cwd=REPO, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    if result.returncode != 0:
        raise SystemExit(f"pipeline locus ({refine}) failed:\n{result.stderr}")
    found = re.search(r"(\d+) cells decided", result.stderr)
    with np.load(next(output.glob("*/locus.npz"))) as data:
        connected = data["connected"]
    return seconds, connected, int(found.group(1)) if found else connected.size


def gap_bracket(family, tolerance: float, vi: int, ui: int) -> tuple[float, float]:
    """(low, high] in units of tau such that the cell's bottleneck gap lies in it."""
    grid = np.linspace(0.0, 1.0, RESOLUTION)
    linear, translation = family.linear(grid[[ui]]), family.translation(grid[[vi]])
    low, high = 0.0, np.inf
    for factor in BRACKET:
        if connected_batch(linear, translation, tolerance=tolerance * factor)[0]:
            high = min(high, 1.1 * factor)
        else:
            low = max(low, factor)
    return low, high


def bench_adaptive_locus() -> None:
    print(f"\n## Adaptive locus, {RESOLUTION} x {RESOLUTION}, dragon-sierpinski (goal: <= 10 s "
          f"with process start, >= 99.9% agreement with full)")
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        adaptive_s, adaptive, decided = run_locus(folder, "adaptive")
        full_s, full, _ = run_locus(folder, "full")
        # The pairing the runs chose (correspondence: auto), which the brackets must use too.
        pairings = read_pairings(next((folder / "out-full").glob("*/correspondence.json")))
    cells = full.size
    differ = np.argwhere(adaptive != full)
    agreement = 1.0 - len(differ) / cells
    ok = lambda good: "ok" if good else "SLOW"
    print(f"- adaptive: {adaptive_s:.1f} s with process start  "
          f"[{ok(adaptive_s <= GOAL_SECONDS)} vs {GOAL_SECONDS:.0f} s]")
    print(f"- full: {full_s:.1f} s with process start ({full_s / adaptive_s:.1f} x the adaptive "
          f"time; the reference)")
    print(f"- cells decided: {decided} of {cells} ({decided / cells:.1%}; full: 100%)")
    print(f"- agreement: {agreement:.4%} ({len(differ)} cells differ)  "
          f"[{ok(agreement >= GOAL_AGREEMENT)} vs {GOAL_AGREEMENT:.1%}]")
    if len(differ):
        config = load_config(CONFIG)
        family = build_sequence(list(config.keyframes), pairings, loop=config.loop,
                                extra_turns=config.extra_turns).families[0]
        tolerance = config.locus.tolerance
        outside = 0
        for vi, ui in differ:
            low, high = gap_bracket(family, tolerance, int(vi), int(ui))
            inside = low >= 1 / 1.1 - 1e-9 and high <= 1.21 + 1e-9
            outside += not inside
            print(f"  - cell v={vi} u={ui}: full {bool(full[vi, ui])}, adaptive "
                  f"{bool(adaptive[vi, ui])}; gap in ({low:.2f}, {high:.2f}] tau "
                  f"({'within' if inside else 'OUTSIDE'} the band)")
        print(f"- differing cells outside the band: {outside}  [{ok(outside == 0)} vs 0]")
    else:
        print("- differing cells outside the band: 0  [ok vs 0]")


if __name__ == "__main__":
    bench_adaptive_locus()
