"""The assignment solver loaded without scipy.optimize: the same answers, a lighter import."""

import subprocess
import sys

import numpy as np
from scipy.optimize import linear_sum_assignment as scipy_assignment

from pipeline.maths.assignment import linear_sum_assignment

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


def test_pairing_does_not_import_scipy_optimize():
    code = ("import sys, numpy as np\n"
            "from pipeline.maths.assignment import linear_sum_assignment\n"
            "cols = linear_sum_assignment(np.eye(4))[1].tolist()\n"
            "print(','.join(map(str, cols)), 'scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == [",".join(map(str, scipy_assignment(np.eye(4))[1].tolist())), "False"]
