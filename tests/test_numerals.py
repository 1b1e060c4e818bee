"""The scenes' numbers written by the compiled loop (pipeline.maths.numerals): Python's
``%.6g`` byte for byte, and the tree and points styles' sphere files the same text with it and
without it."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.formats.ifs_file import load_ifs
from pipeline.maths import native
from pipeline.maths.ifs import chaos_game
from pipeline.maths.numerals import NUMBER_BYTES, POWERS
from pipeline.scene import spheres

from .conftest import REPO, require_native_kernels

_PREFIX = np.frombuffer(b"<", np.uint8)
_SUFFIX = np.frombuffer(b">\n", np.uint8)


def _compiled(rows: np.ndarray) -> bytes | None:
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    out = np.empty(rows.size * (NUMBER_BYTES + 1) + len(rows) * 3 + 8, np.uint8)
    written = require_native_kernels().numerals_rows(rows, _PREFIX, ord(","), _SUFFIX,
                                                     POWERS, out)
    return None if written < 0 else out[:written].tobytes()


def _python(rows: np.ndarray) -> bytes:
    return "".join("<" + ",".join("%.6g" % v for v in row) + ">\n"
                   for row in rows.tolist()).encode()


def _near_tie(value: float) -> bool:
    """Whether the double's exact value lies within 1e-9 of half-way between two six-digit
    roundings (exact ties included)."""
    from decimal import Decimal
    exact = abs(Decimal(value))
    scaled = exact.scaleb(5 - exact.adjusted())
    return abs(scaled - int(scaled) - Decimal("0.5")) < Decimal("1e-9")


def _float32(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def _sweep(first: int, last: int, step: int) -> np.ndarray:
    """float32 values bit pattern by bit pattern, both signs."""
    values = np.arange(first, last, step, dtype=np.uint32).view(np.float32).astype(np.float64)
    return np.concatenate([values, -values])


CASES = {
    # Points as a chaos game gives them, at every scale a film may have.
    **{f"random-{scale:g}": _float32(np.random.default_rng(int(i)).standard_normal(60000)
                                     * scale)
       for i, scale in enumerate((1e-9, 1e-5, 1e-3, 0.1, 1.0, 7.0, 300.0, 2e4, 1e5))},
    # Every 101st float32 in [2^-32, 4): rounding and notation at each binade.
    "sweep": _sweep(0x2f800000, 0x40800000, 101),
    # Dyadic values (Sierpinski's points are k / 2^n): exact halves at the seventh digit,
    # rounded to the even digit (0.001953125 -> 0.00195312).
    "halves": _float32([k / 2.0 ** j for j in range(1, 40) for k in range(1, 400, 2)]),
    # Zeros, powers of ten, the notation's edges and the carry into a new digit.
    "edges": np.array([0.0, -0.0, 1.0, -1.0, 10.0, 1e-4, 1e-5, 9.99999e-5, 9.999995e-5,
                       0.0001, 123456.0, 999999.0, 999999.4, 999999.5, 999999.6, 1e6, 1e-17,
                       0.99999949, 0.9999995, 0.9999996, 12.34375, 2.5, 1 / 3, 2 / 3]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_compiled_numbers_are_pythons_g6(case):
    values = CASES[case]
    sure = []
    for row in np.array_split(values, max(1, len(values) // 500)):
        rows = row[: len(row) // 2 * 2].reshape(-1, 2) if len(row) > 1 else row.reshape(1, 1)
        text = _compiled(rows)
        if text is None:
            # Unsure of a number in these rows: each alone says which, and only the kinds the
            # module names may be (a near-tie that is not exact, a magnitude outside it).
            unsure = [v for v in rows.ravel() if _compiled(np.array([[v]])) is None]
            assert unsure and all(abs(v) < 1e-17 or abs(v) >= 1e6 or _near_tie(v)
                                  for v in unsure), unsure
            continue
        assert text == _python(rows)
        sure.append(len(rows))
    if case != "edges":     # the edges are unsure by design, a few to a row
        assert sum(sure) * 2 >= len(values) * 0.99, "the compiled loop was seldom sure"


def test_what_it_cannot_write_for_sure_it_leaves_to_python():
    for bad in (np.nan, np.inf, -np.inf, 1e-300, 1e300, 9999995.0):
        assert _compiled(np.array([[0.5, bad]])) is None, bad


@pytest.mark.parametrize("name,dimension", [("sierpinski", 2), ("barnsley-fern", 2),
                                            ("tree", 2), ("sierpinski-tetrahedron", 3)])
def test_a_sphere_file_is_the_same_text_with_the_compiled_loop_and_without(
        name, dimension, monkeypatch):
    require_native_kernels()
    ifs = load_ifs(REPO / f"configs/ifs/{name}.yaml")
    points, maps = chaos_game(ifs, 20000, rng=np.random.default_rng(4))
    records = np.zeros(len(points), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"),
                                           ("map", "u1")])
    for i, axis in enumerate("xyz"[:ifs.dimension]):
        records[axis] = points[:, i]
    records["map"] = maps
    records["x"][:3] = [0.0, -0.0, 0.001953125]     # a tie, and both zeros
    compiled = spheres.spheres_inc(records, ifs.n_maps, dimension)
    assert spheres._compiled_body(np.array([[0.25, 0.5]]), spheres._SUFFIX[2]) is not None
    monkeypatch.setattr(native, "load", lambda: None)
    assert spheres._compiled_body(np.array([[0.25, 0.5]]), spheres._SUFFIX[2]) is None
    assert compiled == spheres.spheres_inc(records, ifs.n_maps, dimension)
    assert compiled.count("sphere{<") == len(records)
