"""Motion blur (sub-frames along the path) and the draft / final quality preset."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.errors import InputError
from pipeline.formats.images import read_image
from pipeline.formats.path_csv import read_path
from pipeline.maths.shutter import positions_at, subframe_times

from .conftest import REPO

IFS = REPO / "configs" / "ifs"


def config_file(write, name, **overrides):
    doc = {"name": name, "keyframes": [str(IFS / "sierpinski.yaml"), str(IFS / "levy-c.yaml")],
           "loop": True, "fit": True, "frames": 12, "seed": 2, "style": "points",
           "points": {"count": 6000}, "locus": {"resolution": 12},
           "render": {"width": 160, "height": 90}}
    doc.update(overrides)
    return write(f"{name}.yaml", yaml.safe_dump(doc))


# --- the preset -------------------------------------------------------------------------------

def test_final_resolves_to_full_hd_antialiased_blurred_in_its_own_folder(write, tmp_path):
    path = write("p.yaml", yaml.safe_dump({"name": "p", "keyframes": [str(IFS / "sierpinski.yaml"),
                                                                      str(IFS / "tree.yaml")],
                                           "style": "tree"}))
    draft, final = load_config(path), load_config(path, quality="final")
    assert (draft.render.width, draft.render.height, draft.render.antialias) == (480, 270, 0.0)
    assert draft.motion_blur.samples == 1 and draft.points.count == 30000
    assert (final.render.width, final.render.height, final.render.antialias) == (1920, 1080, 0.3)
    assert final.motion_blur.samples == 8 and final.points.count == 240000
    assert final.name == "p-final" and draft.name == "p"
    assert Pipeline(final, tmp_path, quiet=True).ws.root == (tmp_path / "p-final").resolve()


def test_an_explicit_key_overrides_the_preset_and_the_command_line_the_config(write):
    path = write("q.yaml", yaml.safe_dump({
        "name": "q", "quality": "final", "style": "cloud",
        "keyframes": [str(IFS / "cloud-cumulus.yaml"), str(IFS / "cloud-stratus.yaml")],
        "render": {"width": 640, "height": 360}, "motion_blur": {"shutter": 0.25}}))
    final = load_config(path)
    assert (final.render.width, final.render.height) == (640, 360)       # written: kept
    assert final.render.antialias == 0.3 and final.points.count == 600000  # not written: preset
    assert (final.motion_blur.samples, final.motion_blur.shutter) == (8, 0.25)
    draft = load_config(path, quality="draft")
    assert draft.name == "q" and draft.motion_blur.samples == 1 and draft.points.count == 60000
    with pytest.raises(InputError, match=r"--quality: must be one of draft, final"):
        load_config(path, quality="best")
    bad = write("b.yaml", yaml.safe_dump({"name": "b", "quality": "best",
                                          "keyframes": [str(IFS / "sierpinski.yaml")] * 2}))
    with pytest.raises(InputError, match=r"b\.yaml: quality: must be one of draft, final"):
        load_config(bad)


# --- sub-frames -------------------------------------------------------------------------------

def test_subframes_run_through_a_keyframe_and_round_a_loop_without_a_jump(write, tmp_path):
    config = load_config(config_file(write, "sub"))
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("path")
    planned = read_path(run.ws.path_csv)
    sequence = run.sequence

    def ifs_at(t):
        s, u, v = positions_at(np.array([t]), planned.segment, planned.u, planned.v, loop=True)
        return sequence.at(int(s[0]), u[0], v[0], name="t")
    keyframe = int(np.flatnonzero(np.diff(planned.segment))[0]) + 1
    for frame in (keyframe, 0):                  # into keyframe 1, and from the last frame to 0
        before, at = ifs_at(frame - 1e-9 if frame else config.frames - 1e-9), ifs_at(frame)
        np.testing.assert_allclose(before.linear, at.linear, atol=1e-7)
        np.testing.assert_allclose(before.translation, at.translation, atol=1e-7)
    times = subframe_times(5, 8, 0.5)
    assert times.min() > 4.75 and times.max() < 5.25 and np.allclose(times.mean(), 5.0)


def render_all(config, tmp_path):
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("render", workers=2, progress=False)
    return [read_image(run.ws.frame_png(k)) for k in range(config.frames)]


def frame_changes(frames):
    return np.array([np.abs(b - a).mean() for a, b in zip(frames, frames[1:] + frames[:1])])


CLOUDS = {"keyframes": [str(IFS / "cloud-cumulus.yaml"), str(IFS / "cloud-stratus.yaml")],
          "style": "cloud", "points": {"count": 20000}}


@pytest.mark.slow
@pytest.mark.parametrize("style, slack", [("cloud", 1.0), ("points", 1.05)])
def test_blurred_frames_differ_from_sharp_ones_and_flicker_no_more(write, tmp_path, style,
                                                                   slack):
    keys = CLOUDS if style == "cloud" else {}
    sharp = render_all(load_config(config_file(write, f"sharp-{style}", **keys)), tmp_path)
    blurred = render_all(load_config(config_file(
        write, f"blurred-{style}", **keys, motion_blur={"samples": 8, "shutter": 1.0})),
        tmp_path)
    differences = [np.abs(a - b).mean() for a, b in zip(sharp, blurred)]
    assert min(differences) > 1e-3                            # every frame is blurred
    # Coherent: sub-frame i draws the same random words in every frame, so consecutive blurred
    # frames change no more than sharp ones.  Measured: a cloud's density averages its
    # sub-frames and changes about 0.88 as much; the points style draws every sub-frame's
    # points and changes as much (within 2%).
    assert frame_changes(blurred).mean() <= slack * frame_changes(sharp).mean()


@pytest.mark.slow
def test_with_nothing_moving_blur_changes_only_noise(write, tmp_path):
    still = {"keyframes": [str(IFS / "sierpinski.yaml")] * 2, "loop": False}
    sharp = render_all(load_config(config_file(write, "still", **still)), tmp_path)
    blurred = render_all(load_config(config_file(write, "still-blur", **still,
                                                 motion_blur={"samples": 8, "shutter": 1.0})),
                         tmp_path)
    moving_sharp = render_all(load_config(config_file(write, "moving")), tmp_path)
    moving_blurred = render_all(load_config(config_file(
        write, "moving-blur", motion_blur={"samples": 8, "shutter": 1.0})), tmp_path)
    noise = np.mean([np.abs(a - b).mean() for a, b in zip(sharp, blurred)])
    motion = np.mean([np.abs(a - b).mean() for a, b in zip(moving_sharp, moving_blurred)])
    # Means of the images agree: the blurred still frame is the same picture, other samples.
    assert abs(sharp[3].mean() - blurred[3].mean()) < 0.01
    assert noise < motion
