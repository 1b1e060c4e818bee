"""The preview stage: the film's path by the density renderer, encoded, read back."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import yaml

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.images import read_image

from .conftest import REPO

pytestmark = pytest.mark.slow
IFS = REPO / "configs" / "ifs"


def test_preview_films_the_same_path_without_povray(write, tmp_path):
    config = load_config(write("pre.yaml", yaml.safe_dump({
        "name": "pre", "keyframes": [str(IFS / "sierpinski.yaml"), str(IFS / "koch.yaml"),
                                     str(IFS / "levy-c.yaml")],
        "loop": True, "fit": True, "frames": 12, "seed": 5, "style": "points",
        "locus": {"resolution": 16}, "preview": {"width": 160, "height": 90}})))
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("preview")
    frames = [read_image(run.ws.preview_png(k)) for k in range(config.frames)]
    assert all(f.shape == (90, 160, 3) for f in frames)
    assert all(f.max() > 0.3 and (f.mean(axis=2) > 0.05).mean() > 0.01 for f in frames)
    changes = [np.abs(b - a).mean() for a, b in zip(frames, frames[1:])]
    assert min(changes) > 0                                   # it moves
    assert not run.ws.frames_dir.exists()                     # and POV-Ray never ran
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=nb_read_frames,width,height,codec_name",
                            "-of", "json", str(run.ws.preview_movie)],
                           capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert stream["codec_name"] == "h264" and int(stream["nb_read_frames"]) == 12
    assert (stream["width"], stream["height"]) == (160, 90)
    # Same seed, same frames.
    again = Pipeline(config, tmp_path / "again", quiet=True)
    again.update("preview")
    np.testing.assert_array_equal(read_image(again.ws.preview_png(7)), frames[7])
