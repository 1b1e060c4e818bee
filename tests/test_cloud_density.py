"""The cloud style's density: its blur is scipy.ndimage's to the bit, without importing it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pipeline.scene.density import gaussian_blur

from .conftest import REPO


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
