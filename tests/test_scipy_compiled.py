"""scipy's compiled routines loaded without their packages: scipy's answers to the bit, and
neither scipy.optimize nor scipy.ndimage imported."""

import subprocess
import sys

import numpy as np
import scipy.ndimage as ndimage
from scipy.optimize import linear_sum_assignment as scipy_assignment

from pipeline.maths.path import node_clearance
from pipeline.maths.scipy_compiled import distance_transform_edt, label, linear_sum_assignment

from .conftest import REPO


def test_same_pairings_as_scipy_including_ties_and_rectangles():
    rng = np.random.default_rng(5)
    for shape in ((3, 3), (5, 5), (4, 6), (6, 4), (8, 8)):
        for ties in (False, True):
            cost = rng.random(shape)
            if ties:                        # copies of a map: equal rows, equal columns
                cost = np.round(cost, 1)
                cost[1] = cost[0]
            rows, cols = linear_sum_assignment(cost)
            want_rows, want_cols = scipy_assignment(cost)
            assert rows.tolist() == want_rows.tolist() and cols.tolist() == want_cols.tolist()


def _masks(rng, count):
    """Random grids, discs (many distances tie), and a single disconnected node."""
    for trial in range(count):
        rows = int(rng.integers(2, 70))
        cols = rows if trial % 2 else int(rng.integers(2, 70))
        if trial % 5 == 0:
            yy, xx = np.mgrid[:rows, :cols]
            yield (yy - rows / 2) ** 2 + (xx - cols / 2) ** 2 > (min(rows, cols) / 3) ** 2
        elif trial % 7 == 0:
            mask = np.ones((rows, cols), dtype=bool)
            mask[rng.integers(rows), rng.integers(cols)] = False
            yield mask
        else:
            yield rng.random((rows, cols)) < rng.random()


def test_distances_to_the_background_are_scipys_to_the_bit():
    rng = np.random.default_rng(11)
    for k, mask in enumerate(_masks(rng, 1500)):
        rows, cols = mask.shape
        sampling = ((1.0 / max(rows - 1, 1), 1.0 / max(cols - 1, 1)) if k % 3
                    else (float(rng.random() + 0.1), float(rng.random() + 0.1)))
        got = distance_transform_edt(mask, sampling)
        want = ndimage.distance_transform_edt(mask, sampling=sampling)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), (k, mask.shape)


def test_labels_are_scipys():
    rng = np.random.default_rng(12)
    for k, mask in enumerate(_masks(rng, 1500)):
        structure = np.ones((3, 3), dtype=int) if k % 2 else ndimage.generate_binary_structure(2, 1)
        got = label(mask, structure)
        want, _ = ndimage.label(mask, structure=structure)
        assert got.dtype == want.dtype and np.array_equal(got, want), k


def test_routes_and_pairings_import_neither_scipy_optimize_nor_scipy_ndimage():
    code = ("import sys, numpy as np\n"
            "from pipeline.maths.scipy_compiled import linear_sum_assignment\n"
            "from pipeline.maths.path import node_clearance, widest_bottleneck\n"
            "cols = linear_sum_assignment(np.eye(4))[1].tolist()\n"
            "grid = np.ones((9, 9), dtype=bool); grid[4, 3:6] = False\n"
            "print(','.join(map(str, cols)), round(widest_bottleneck(grid), 6),\n"
            "      'scipy.optimize' in sys.modules, 'scipy.ndimage' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout.split()
    grid = np.ones((9, 9), dtype=bool)
    grid[4, 3:6] = False
    assert 0 < float(out[1]) < np.inf            # the route had to pass the disconnected nodes
    assert out == [",".join(map(str, scipy_assignment(np.eye(4))[1].tolist())), out[1],
                   "False", "False"]
    want = ndimage.distance_transform_edt(grid, sampling=(1 / 8, 1 / 8))
    assert node_clearance(grid).tobytes() == want.tobytes()
