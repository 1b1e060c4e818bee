"""Golden frames: rendered frames and numerical outputs held against references.

As in OpenImageIO's own test suite, images are compared by pixels (``ImageBufAlgo.compare``)
with named thresholds, never by file hashes (a PNG carries its render date).  The references in
``tests/golden/<case>/`` are rewritten only by ``make golden`` (which sets
PIPELINE_REGENERATE_GOLDEN=1); ``make test`` only reads them.  On a mismatch the actual, the
reference and a difference image go to ``output/test-failures/<case>/``.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from pipeline.formats.checkout import SCENES_DIR

from pipeline.formats.config import load_config
from pipeline.maths.morph import MorphFamily
from pipeline.formats.workspace import frame_name
from pipeline.formats.path_csv import read_path
from pipeline.stages.points import compute_points
from pipeline.stages.scenes import compute_scenes
from pipeline.tools.povray import render_frame
from pipeline.engine.runner import Pipeline

from .conftest import REPO

pytestmark = [pytest.mark.golden, pytest.mark.slow]

# OpenImageIO's testsuite thresholds (runtest.py), in pixel value units of [0, 1]:
# a pixel differing by more than FAIL counts as failing; the image fails when more than
# FAIL_PERCENT percent of its pixels fail, or when any pixel differs by more than HARD_FAIL.
# WARN only reports.  Rendering here is deterministic (no jitter, fixed seeds), so on one
# machine the difference is exactly zero; these leave room for another build of POV-Ray or
# libpng rounding a few pixels by one level (1/255 = 0.0039), but not for a visible change.
FAIL = 0.004
FAIL_PERCENT = 0.02
HARD_FAIL = 0.012
WARN = 0.008
# Numerical goldens: path positions to this absolute tolerance; the locus may differ in this
# fraction of its cells (a cell exactly on the boundary can flip with floating-point rounding).
PATH_TOL = 1e-9
LOCUS_CELL_FRACTION = 0.01

CASES = ["points-dragon", "tree-grow", "cloud-small", "mirror-sierpinski", "loop-shapes",
         "loop-clouds"]
# The loops' golden frames: every keyframe (the first frame of each segment in path.csv,
# checked below) and frames between them.
LOOP_FRAMES = {"loop-shapes": [0, 1, 2, 4, 7, 9], "loop-clouds": [0, 2, 5, 7, 10, 11]}
GOLDEN = REPO / "tests" / "golden"
FAILURES = REPO / "output" / "test-failures"
REGENERATE = os.environ.get("PIPELINE_REGENERATE_GOLDEN") == "1"


@dataclass
class Verdict:
    failed: bool
    warned: bool
    nfail: int
    maxerror: float
    meanerror: float

    def __str__(self) -> str:
        return (f"{self.nfail} pixels over {FAIL}, max error {self.maxerror:.4f}, "
                f"mean {self.meanerror:.6f}")


def compare_images(actual: Path, reference: Path) -> Verdict:
    """The OpenImageIO comparison with the thresholds above."""
    a, b = oiio.ImageBuf(str(actual)), oiio.ImageBuf(str(reference))
    if a.spec().width != b.spec().width or a.spec().height != b.spec().height:
        return Verdict(True, True, a.spec().width * a.spec().height, 1.0, 1.0)
    result = oiio.ImageBufAlgo.compare(a, b, FAIL, WARN)
    pixels = a.spec().width * a.spec().height
    failed = result.nfail > FAIL_PERCENT / 100.0 * pixels or result.maxerror > HARD_FAIL
    return Verdict(failed, result.nwarn > 0, result.nfail, result.maxerror, result.meanerror)


def keep_failure(case: str, name: str, actual: Path, reference: Path) -> list[Path]:
    """Write actual, reference and |difference| (scaled x 8) for a person to look at."""
    folder = FAILURES / case
    folder.mkdir(parents=True, exist_ok=True)
    kept = [folder / f"{name}.actual.png", folder / f"{name}.reference.png",
            folder / f"{name}.diff.png"]
    shutil.copyfile(actual, kept[0])
    shutil.copyfile(reference, kept[1])
    diff = oiio.ImageBufAlgo.absdiff(oiio.ImageBuf(str(actual)), oiio.ImageBuf(str(reference)))
    diff = oiio.ImageBufAlgo.mul(diff, 8.0)
    diff.write(str(kept[2]))
    return kept


def golden_frames(frames: int, case: str | None = None) -> list[int]:
    return LOOP_FRAMES.get(case) or [0, frames // 2, frames - 1]


def case_config(case: str):
    return load_config(REPO / "tests" / "configs" / f"{case}.yaml")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """Each case rendered once (its golden frames only) into a module-wide folder."""
    root = tmp_path_factory.mktemp("golden")
    done = {}

    def render(case: str) -> Path:
        if case not in done:
            config = case_config(case)
            pipeline = Pipeline(config, root, quiet=True)
            pipeline.update("render", golden_frames(config.frames, case), workers=2,
                            progress=False)
            done[case] = root / config.name
        return done[case]
    return render


@pytest.mark.parametrize("case", CASES)
def test_frames_match_golden(case, rendered):
    out = rendered(case)
    config = case_config(case)
    problems = []
    for k in golden_frames(config.frames, case):
        name = frame_name(k)
        actual, reference = out / "frames" / f"{name}.png", GOLDEN / case / f"{name}.png"
        if REGENERATE:
            reference.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(actual, reference)
            continue
        assert reference.is_file(), f"{reference} is missing: run `make golden`"
        verdict = compare_images(actual, reference)
        if verdict.failed:
            kept = keep_failure(case, name, actual, reference)
            problems.append(f"{case}/{name}: {verdict}; see " + ", ".join(map(str, kept)))
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("case", sorted(LOOP_FRAMES))
def test_the_loops_golden_frames_include_every_keyframe(case, rendered):
    with open(rendered(case) / "path.csv", newline="") as handle:
        segment = [int(r["segment"]) for r in csv.DictReader(handle)]
    keyframes = [0] + [k for k in range(1, len(segment)) if segment[k] != segment[k - 1]]
    assert len(keyframes) == 3
    assert set(keyframes) <= set(LOOP_FRAMES[case])
    assert set(LOOP_FRAMES[case]) - set(keyframes), "and frames between them"


def read_path_csv(path: Path) -> np.ndarray:
    with open(path, newline="") as handle:
        return np.array([[float(r["u"]), float(r["v"]), r["connected"] == "true",
                          int(r.get("segment") or 0)]
                         for r in csv.DictReader(handle)])


@pytest.mark.parametrize("case", CASES)
def test_locus_and_path_match_golden(case, rendered):
    out = rendered(case)
    folder = GOLDEN / case
    loci = sorted(p.name for p in out.glob("locus*.npz"))
    if REGENERATE:
        folder.mkdir(parents=True, exist_ok=True)
        for name in loci:
            shutil.copyfile(out / name, folder / name)
        shutil.copyfile(out / "path.csv", folder / "path.csv")
        return
    assert loci == sorted(p.name for p in folder.glob("locus*.npz"))
    for name in loci:
        with np.load(out / name) as a, np.load(folder / name) as b:
            np.testing.assert_array_equal(a["u"], b["u"])
            np.testing.assert_array_equal(a["v"], b["v"])
            differing = float((a["connected"] != b["connected"]).mean())
            assert differing <= LOCUS_CELL_FRACTION, f"{name}: {differing:.1%} of cells differ"
    actual, reference = read_path_csv(out / "path.csv"), read_path_csv(folder / "path.csv")
    assert actual.shape == reference.shape
    np.testing.assert_allclose(actual[:, :2], reference[:, :2], atol=PATH_TOL)
    np.testing.assert_array_equal(actual[:, 2:], reference[:, 2:])


# --- determinism --------------------------------------------------------------------------

@pytest.mark.skipif(REGENERATE, reason="regenerating references")
def test_same_pixels_run_to_run_and_with_1_or_2_workers(tmp_path, rendered):
    case = "points-dragon"
    config = case_config(case)
    frames = golden_frames(config.frames)
    one = Pipeline(config, tmp_path / "one", quiet=True)
    one.update("render", frames, workers=1, progress=False)
    for k in frames:
        name = f"{frame_name(k)}.png"
        a = oiio.ImageBuf(str(tmp_path / "one" / case / "frames" / name))
        b = oiio.ImageBuf(str(rendered(case) / "frames" / name))
        result = oiio.ImageBufAlgo.compare(a, b, 0.0, 0.0)
        assert result.maxerror == 0.0, name


# --- the goldens catch what matters ---------------------------------------------------------

class ElementwiseFamily(MorphFamily):
    """The interpolation the paper argues against: matrices blended entry by entry."""

    def linear(self, u):
        u = np.atleast_1d(np.asarray(u, dtype=float))[:, None, None, None]
        start = super().linear([0.0])
        end = super().linear([1.0])
        return (1 - u) * start + u * end


def render_middle(pipeline: Pipeline, scenes_dir: Path = SCENES_DIR) -> Path:
    k = golden_frames(pipeline.frames)[1]
    pipeline.update("scenes")
    job = dataclasses.replace(pipeline.frame_jobs([k])[0], scenes_dir=str(scenes_dir))
    render_frame(job)
    return Path(job.png)


def middle_reference(case: str) -> Path:
    return GOLDEN / case / f"{frame_name(golden_frames(case_config(case).frames)[1])}.png"


@pytest.mark.skipif(REGENERATE, reason="regenerating references")
def test_elementwise_interpolation_fails_the_golden(tmp_path):
    case = "points-dragon"
    pipeline = Pipeline(case_config(case), tmp_path, quiet=True)
    sequence = pipeline.sequence
    family = sequence.families[0]
    elementwise = ElementwiseFamily(**{f: getattr(family, f)
                                       for f in family.__dataclass_fields__})
    pipeline._sequence = dataclasses.replace(sequence, families=(elementwise,))
    verdict = compare_images(render_middle(pipeline), middle_reference(case))
    assert verdict.failed, verdict


@pytest.mark.skipif(REGENERATE, reason="regenerating references")
def test_a_moved_path_point_fails_the_golden(tmp_path):
    case = "tree-grow"
    pipeline = Pipeline(case_config(case), tmp_path, quiet=True)
    pipeline.update("path")
    planned = read_path(pipeline.ws.path_csv)
    k = golden_frames(pipeline.frames)[1]
    rows = pipeline.ws.path_csv.read_text().splitlines()
    u, v = float(planned.u[k]) + 0.03, float(planned.v[k]) - 0.03
    rows[k + 1] = f"{k},0,{u!r},{v!r},true,inf"
    pipeline.ws.path_csv.write_text("\n".join(rows) + "\n")
    compute_points(pipeline)                            # downstream of the edited path
    compute_scenes(pipeline)
    verdict = compare_images(render_middle(pipeline), middle_reference(case))
    assert verdict.failed, verdict


def _turn_lights(text: str, degrees: float) -> str:
    """Turn every light about the vertical: each light_source block, and the cloud's sun
    (the cloud style lights its media from a sun direction, not a light_source)."""
    text = re.sub(r"#declare CloudSunDir = (<[^>]*>);",
                  lambda m: f"#declare CloudSunDir = vrotate({m.group(1)}, <0, {degrees}, 0>);",
                  text)
    out, pos = [], 0
    for match in re.finditer(r"light_source\s*\{", text):
        if match.start() < pos:
            continue
        depth, i = 1, match.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(text[i], 0)
            i += 1
        out.append(text[pos:i - 1] + f" rotate <0, {degrees}, 0> ")
        pos = i - 1
    return "".join(out) + text[pos:]


@pytest.mark.skipif(REGENERATE, reason="regenerating references")
@pytest.mark.parametrize("case", ["points-dragon", "cloud-small"])
def test_a_moved_light_fails_the_golden(tmp_path, case):
    scenes = tmp_path / "scenes"
    shutil.copytree(SCENES_DIR, scenes)
    changed = 0
    for inc in scenes.glob("*.inc"):
        text = inc.read_text()
        turned = _turn_lights(text, 50.0)
        changed += turned != text
        inc.write_text(turned)
    assert changed, "no light found in scenes/"
    pipeline = Pipeline(case_config(case), tmp_path / "out", quiet=True)
    verdict = compare_images(render_middle(pipeline, scenes), middle_reference(case))
    assert verdict.failed, verdict
