"""`make bench`, pacing: how even each shipped config's motion is, measured on its points.

A step is the mean distance that corresponding points (the same random word in both frames)
move from one frame to the next, and from the last frame back to the first in a loop; steps of
a held keyframe (zero) are left out.  Printed as multiples of the median step: the least and the
largest step, and the largest difference between consecutive steps.  Goals (issue: even pacing):
without ease every step in [0.6, 1.6]; with ease consecutive steps differ by at most 0.25.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.ply import read_ply

REPO = Path(__file__).resolve().parent.parent


def point_steps(points_dir: Path, frames: int, loop: bool) -> np.ndarray:
    xyz = []
    for k in range(frames):
        records = read_ply(points_dir / f"frame_{k:04d}.ply")
        xyz.append(np.stack([records["x"], records["y"], records["z"]], axis=1))
    pairs = list(zip(xyz[:-1], xyz[1:])) + ([(xyz[-1], xyz[0])] if loop else [])
    steps = np.array([np.linalg.norm(b - a, axis=1).mean() for a, b in pairs])
    return steps[steps > 0]


def pacing_figures(steps: np.ndarray) -> tuple[float, float, float]:
    ratio = steps / np.median(steps)
    return float(ratio.min()), float(ratio.max()), float(np.abs(np.diff(ratio)).max())


def bench_pacing() -> None:
    print("\n## Pacing of every shipped config (steps as multiples of the median; goal: with "
          "ease consecutive steps differ by <= 0.25, without ease all in [0.6, 1.6])")
    with tempfile.TemporaryDirectory() as scratch:
        for path in sorted((REPO / "configs").glob("*.yaml")):
            config = load_config(path)
            started = time.time()
            run = Pipeline(config, scratch, quiet=True)
            run.update("points")
            low, high, jump = pacing_figures(point_steps(run.ws.points_dir, config.frames,
                                                         config.loop))
            ease = "loop" if config.loop else ("ease" if config.path.ease else "no ease")
            ok = jump <= 0.25 if ease == "ease" else (low >= 0.6 and high <= 1.6)
            print(f"- {config.name}: {config.frames} frames, {config.segments} segment(s), "
                  f"{ease}: min {low:.2f}, max {high:.2f}, largest consecutive difference "
                  f"{jump:.2f}  [{'ok' if ok else 'MISSED'}] ({time.time() - started:.1f} s to "
                  "the points)")
        sys.stdout.flush()


if __name__ == "__main__":
    bench_pacing()
