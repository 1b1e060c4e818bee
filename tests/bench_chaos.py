"""The chaos game's speed: points per second of ``chaos_game`` for 2-D and 3-D IFS of 3 and 8
maps, in one process (one core), against the numpy reference loop it reproduces bit for bit.

Run alone as ``python -m tests.bench_chaos``; ``tests/bench.py`` calls ``bench_chaos_game``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pipeline.maths.ifs import (COMPILED_MIN_POINTS, IFS, _chaos_game_numpy, chaos_game,
                                default_weights, load_compiled_chaos_game)

REPO = Path(__file__).resolve().parent.parent

GOAL = 50e6             # points per second per core
POINTS = 10_000_000     # per call
FRAME_POINTS = 30_000   # the default config's points a frame
REPEATS = 3


def _random_ifs(dimension: int, n_maps: int) -> IFS:
    """A seeded IFS of contractions (Frobenius norm <= 0.6), weights ~ |det| as by default."""
    rng = np.random.default_rng(100 * dimension + n_maps)
    linear = rng.uniform(-1, 1, (n_maps, dimension, dimension)) * (0.6 / dimension)
    return IFS(f"random-{dimension}d-{n_maps}", linear, rng.uniform(-1, 1, (n_maps, dimension)),
               default_weights(linear))


def _rate(function, ifs: IFS, n_points: int) -> float:
    """Points per second, best of REPEATS after one warm-up call of the same size (which pays
    for loading the kernels and for the first touch of the output's memory)."""
    function(ifs, n_points, rng=np.random.default_rng(0))
    best = float("inf")
    for repeat in range(REPEATS):
        started = time.perf_counter()
        function(ifs, n_points, rng=np.random.default_rng(repeat))
        best = min(best, time.perf_counter() - started)
    return n_points / best


_FIRST_USE = """
import re, time
import numpy
def rss():  # resident KiB now (a child's ru_maxrss would start at its parent's peak)
    return int(re.search(r"VmRSS:\\s+(\\d+)", open("/proc/self/status").read())[1])
before, started = rss(), time.perf_counter()
from pipeline.maths.ifs import load_compiled_chaos_game
load_compiled_chaos_game()
print(time.perf_counter() - started, (rss() - before) / 1024)
"""


def _first_use(kernels: str) -> tuple[float, float]:
    """Seconds and MiB a fresh process spends loading the compiled loop: ``native``, built
    ahead of time, or ``jit``, numba's import and its cached kernels (the first of two runs
    fills numba's cache if this checkout has none yet)."""
    from pipeline.maths import native
    env = {**os.environ, native.ENVIRONMENT: kernels}
    subprocess.run([sys.executable, "-c", _FIRST_USE], cwd=REPO, check=True, capture_output=True,
                   env=env)
    result = subprocess.run([sys.executable, "-c", _FIRST_USE], cwd=REPO, check=True,
                            capture_output=True, text=True, env=env)
    seconds, mib = result.stdout.split()
    return float(seconds), float(mib)


def bench_chaos_game() -> None:
    print("\n## Chaos game (goal: >= 50 M points/s per core)")
    print(f"- one process, {POINTS:,} points a call, best of {REPEATS} after a warm-up call; "
          "numpy: the reference loop it reproduces bit for bit")
    for dimension in (2, 3):
        for n_maps in (3, 8):
            ifs = _random_ifs(dimension, n_maps)
            rate = _rate(chaos_game, ifs, POINTS)
            reference = _rate(_chaos_game_numpy, ifs, POINTS)
            print(f"- {dimension}-D, {n_maps} maps: {rate / 1e6:6.1f} M points/s "
                  f"(numpy {reference / 1e6:5.1f} M points/s, {rate / reference:4.1f} x)  "
                  f"[{'ok' if rate >= GOAL else 'SLOW'}]")
    # A frame of the default movie: 15 rows of 2048 chains after 40 rows of burn-in.
    load_compiled_chaos_game()
    ifs = _random_ifs(2, 3)
    rate, reference = _rate(chaos_game, ifs, FRAME_POINTS), _rate(_chaos_game_numpy, ifs,
                                                                  FRAME_POINTS)
    print(f"- {FRAME_POINTS:,} points a call (a default frame, 2-D, 3 maps, burn-in included): "
          f"{rate / 1e6:.1f} M points/s compiled, numpy {reference / 1e6:.1f} M points/s "
          f"({rate / reference:.1f} x)")
    from pipeline.maths import native
    jit_seconds, jit_mib = _first_use("jit")
    if native.load() is not None:
        seconds, mib = _first_use("native")
        print(f"- loading the loop compiled ahead of time: {seconds:.3f} s and {mib:.0f} MiB a "
              f"process (numba's JIT from its cache: {jit_seconds:.2f} s and {jit_mib:.0f} MiB)")
    else:
        print(f"- loading numba and the cached kernels: {jit_seconds:.2f} s and {jit_mib:.0f} MiB "
              "a process (no loop compiled ahead of time here: see pipeline/maths/native.py)")
    print(f"- a process that has not loaded the loop plays calls under {COMPILED_MIN_POINTS:,} "
          "points with numpy")


if __name__ == "__main__":
    bench_chaos_game()
