"""The cloud style's density: its blur is scipy.ndimage's to the bit, without importing it, and
its df3 is the same bytes whether numpy or the compiled slab loop writes it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pipeline.scene.density import cloud_density, cloud_df3, df3_bytes, gaussian_blur

from .conftest import REPO, require_native_kernels


@pytest.mark.parametrize("seed", range(4))
def test_the_blur_is_scipys_gaussian_filter_to_the_bit(seed):
    from scipy.ndimage import gaussian_filter, gaussian_filter1d
    rng = np.random.default_rng(seed)
    for trial in range(60):
        # Grids shorter than the kernel's radius too (the edges reflect more than once), and
        # counts as well as smooth values (the histograms it is given are counts).
        shape = tuple(int(n) for n in rng.integers(1, 40, size=rng.integers(1, 4)))
        values = rng.random(shape) * float(rng.choice([1e-3, 1.0, 1e3]))
        if trial % 3 == 0:
            values = np.floor(values * 10)
        sigma = float(rng.choice([1.0, 1.6, 1.75, 0.7, 2.3]))
        axis = int(rng.integers(0, len(shape)))
        assert np.array_equal(gaussian_blur(values, sigma), gaussian_filter(values, sigma))
        assert np.array_equal(gaussian_blur(values, sigma, axes=(axis,)),
                              gaussian_filter1d(values, sigma, axis=axis))


def test_a_cloud_density_imports_no_scipy_ndimage():
    # Importing it took 0.2-0.3 s before a cloud's first frame.
    code = ("import sys, numpy as np\n"
            "from pipeline.scene.density import cloud_density\n"
            "rng = np.random.default_rng(0)\n"
            "records = np.zeros(5000, dtype=[('x', 'f4'), ('y', 'f4'), ('z', 'f4')])\n"
            "for a in 'xyz': records[a] = rng.random(5000)\n"
            "box = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])\n"
            "for dimension in (2, 3):\n"
            "    d = cloud_density(records, box, dimension, shape=(8, 16, 24))\n"
            "    assert d.shape == (8, 16, 24) and 0 < d.max() <= 1\n"
            "print('scipy.ndimage' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, check=True)
    assert done.stdout.split() == ["False"]


def _records(rng, count: int) -> np.ndarray:
    records = np.zeros(count, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("map", "u1")])
    # Clustered like an attractor's points, some outside the box, a few on its edges.
    centres = rng.random((5, 2))
    pick = rng.integers(0, 5, count)
    for i, axis in enumerate("xy"):
        records[axis] = centres[pick, i] + rng.normal(0, rng.uniform(0.01, 0.2), count)
    records["x"][:10] = 0.0
    records["y"][10:20] = 1.0
    return records


@pytest.mark.parametrize("seed", range(3))
def test_a_2d_clouds_df3_from_the_compiled_slab_is_numpys_byte_for_byte(seed, monkeypatch):
    from pipeline.maths import native
    assert hasattr(require_native_kernels(), "slab_volume")
    rng = np.random.default_rng(seed)
    box = np.array([[-0.1, -0.2, -0.3], [1.1, 1.0, 0.3]])
    for trial in range(12):
        # The default grid, a finer one (scene.cloud_detail), and depths shorter than the
        # depth blur's radius (its edges reflect more than once).
        shape = ((32, 72, 128), (32, 144, 256), (3, 20, 30), (1, 8, 8))[trial % 4]
        records = _records(rng, int(rng.choice([0, 1, 500, 60_000])))
        compiled = cloud_df3(records, box, 2, shape=shape)
        expected = df3_bytes(cloud_density(records, box, 2, shape=shape))
        assert len(compiled) == 6 + int(np.prod(shape))
        assert compiled == expected, (shape, len(records))
    # Without the built loops the same function takes numpy's way, to the same bytes; a 3-D
    # cloud always does.
    records = _records(rng, 5000)
    compiled = cloud_df3(records, box, 2, shape=(32, 40, 60))
    monkeypatch.setattr(native, "load", lambda: None)
    assert cloud_df3(records, box, 2, shape=(32, 40, 60)) == compiled
    assert cloud_df3(records, box, 3, shape=(8, 16, 24)) == \
        df3_bytes(cloud_density(records, box, 3, shape=(8, 16, 24)))
