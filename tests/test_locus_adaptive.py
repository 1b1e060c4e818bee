"""The adaptive locus (`locus.refine: adaptive`): the same verdicts as the full grid, for less."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pipeline.engine.keys import digest, key_documents
from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import InputError
from pipeline.formats.locus_npz import read_locus
from pipeline.maths import locus as locus_module
from pipeline.maths.connectivity import connected_batch
from pipeline.maths.locus import connectedness_locus
from pipeline.maths.sequence import build_sequence

from .conftest import REPO, run_pipeline

GOLDEN_CASES = sorted((REPO / "tests" / "configs").glob("*.yaml"))
SHIPPED = sorted((REPO / "configs").glob("*.yaml"))
AGREEMENT = 0.999          # the goal at 512 x 512; measured at 128 x 128: every cell agrees
DECIDED_AT_128 = 0.5       # share of the cells decided at 128 x 128 (measured: 0.42)


def family_of(path):
    """A config and its first segment's family, maps paired by geometry (enough to compare
    two ways of computing one locus)."""
    config = load_config(path)
    sequence = build_sequence(list(config.keyframes), [None] * (len(config.keyframes) - 1),
                              loop=config.loop, extra_turns=config.extra_turns)
    return config, sequence.families[0]


def assert_closed(result):
    """The invariants of the refinement: boundaries run between decided cells, and every
    filled-in cell's decided 4-neighbours have its verdict."""
    value, decided = result.connected, result.decided
    for a, b, da, db in ((value[:, 1:], value[:, :-1], decided[:, 1:], decided[:, :-1]),
                         (value[1:], value[:-1], decided[1:], decided[:-1])):
        assert (da & db)[a != b].all()


@pytest.mark.parametrize("path", GOLDEN_CASES + SHIPPED, ids=lambda p: p.stem)
def test_adaptive_is_the_full_grid_at_every_golden_and_shipped_resolution(path):
    config, family = family_of(path)
    r, tol = config.locus.resolution, config.locus.tolerance
    assert config.locus.refine == "adaptive"
    # Up to 126 cells a side the coarse lattice is the grid itself.
    assert locus_module._coarse_step(r) == 1
    full = connectedness_locus(family, resolution=r, tolerance=tol, refine="full")
    adaptive = connectedness_locus(family, resolution=r, tolerance=tol, refine="adaptive")
    np.testing.assert_array_equal(adaptive.connected, full.connected)
    assert adaptive.decided.all()


def test_refine_full_is_a_plain_grid_of_connected_batch():
    config, family = family_of(REPO / "tests" / "configs" / "points-dragon.yaml")
    r, tol = config.locus.resolution, config.locus.tolerance
    grid = np.linspace(0.0, 1.0, r)
    linear, translation = family.linear(grid), family.translation(grid)
    vi, ui = np.meshgrid(np.arange(r), np.arange(r), indexing="ij")
    expected = connected_batch(linear[ui.ravel()], translation[vi.ravel()],
                               tolerance=tol).reshape(r, r)
    for workers in (1, 2):
        result = connectedness_locus(family, resolution=r, tolerance=tol, workers=workers,
                                     refine="full")
        np.testing.assert_array_equal(result.connected, expected)
        assert result.decided.all()
    with pytest.raises(ValueError, match="refine must be one of adaptive, full"):
        connectedness_locus(family, resolution=r, tolerance=tol, refine="lazy")


def test_adaptive_agrees_on_a_locus_with_a_boundary_and_decides_far_fewer_cells():
    config, family = family_of(REPO / "configs" / "dragon-sierpinski.yaml")
    tol = config.locus.tolerance
    full = connectedness_locus(family, resolution=128, tolerance=tol, refine="full")
    adaptive = connectedness_locus(family, resolution=128, tolerance=tol, refine="adaptive")
    assert 0.5 < full.connected.mean() < 0.95               # a real boundary to follow
    assert (adaptive.connected == full.connected).mean() >= AGREEMENT
    assert adaptive.decided.mean() <= DECIDED_AT_128
    # Every decided cell holds the full grid's own verdict.
    np.testing.assert_array_equal(adaptive.connected[adaptive.decided],
                                  full.connected[adaptive.decided])
    assert_closed(adaptive)


class Wedge:
    """A family whose locus is a thin wedge: connected iff |v - V0| <= (u - U0) / 16.

    Three maps of the line x -> r x + t_k, t = (0, c, 1): the pieces are [0, rL], [c, c + rL]
    and [1, 1 + rL], L = 1 / (1 - r), which the middle one joins iff 1 - rL <= c <= rL.  With
    rL = 1/2 + w(u), w(u) = (u - U0) / 16, and c = 1/2 + (v - V0), that is |v - V0| <= w(u)
    (widened by the tolerance); for w < 0 nothing joins.  Near its tip, about u = U0, the
    wedge is narrower than a coarse block.
    """

    U0, V0 = 0.3, 0.437

    def linear(self, u):
        rho = 0.5 + (np.asarray(u, dtype=float) - self.U0) / 16    # r L = r / (1 - r)
        r = rho / (1 + rho)
        return np.broadcast_to(r[:, None, None, None], (len(r), 3, 1, 1)).copy()

    def translation(self, v):
        c = 0.5 + (np.asarray(v, dtype=float) - self.V0)
        t = np.stack([np.zeros_like(c), c, np.ones_like(c)], axis=1)
        return t[:, :, None]


def test_a_thin_wedge_is_traced_to_its_tip():
    family = Wedge()
    full = connectedness_locus(family, resolution=256, tolerance=0.005, refine="full")
    adaptive = connectedness_locus(family, resolution=256, tolerance=0.005, refine="adaptive")
    np.testing.assert_array_equal(adaptive.connected, full.connected)
    assert adaptive.decided.mean() < 0.4
    assert_closed(adaptive)
    # The wedge really is thinner than a coarse block near its tip, and is found there.
    columns = full.connected.sum(axis=0)
    thin = (columns > 0) & (columns < locus_module._coarse_step(256))
    assert thin.sum() >= 3 and (adaptive.connected[:, thin] == full.connected[:, thin]).all()


def config_with(write, locus):
    doc = {"name": "t", "initial": str(REPO / "configs/ifs/terdragon.yaml"),
           "final": str(REPO / "configs/ifs/sierpinski.yaml"), "locus": locus}
    return write("c.yaml", yaml.safe_dump(doc))


@pytest.mark.parametrize("bad", ["fast", 1, True, None, ["adaptive"]])
def test_refine_key_is_validated_in_one_line(write, bad):
    path = config_with(write, {"resolution": 16, "refine": bad})
    with pytest.raises(InputError, match=r"locus\.refine: must be one of adaptive, full"):
        load_config(path)
    result = run_pipeline("check", path) if bad == "fast" else None
    if result is not None:
        assert result.returncode == 2
        assert result.stderr.count("\n") == 1 and "locus.refine" in result.stderr


def test_refine_is_part_of_the_locus_key_and_the_stage_honours_it(write, tmp_path):
    documents = {}
    for mode in ("adaptive", "full"):
        config = load_config(config_with(write, {"resolution": 16, "refine": mode}))
        assert config.locus.refine == mode
        documents[mode] = key_documents(config.value)
    assert digest(documents["adaptive"]["locus"]) != digest(documents["full"]["locus"])

    config = load_config(config_with(write, {"resolution": 16, "refine": "full"}))
    run = Pipeline(config, tmp_path / "out", quiet=True)
    run.update("locus")
    stored = read_locus(run.ws.locus_npz())
    expected = connectedness_locus(run.sequence.families[0], resolution=16, tolerance=config.locus.tolerance,
                                   refine="full")
    np.testing.assert_array_equal(stored.connected, expected.connected)
