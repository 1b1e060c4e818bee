"""style: density: a film drawn by the flame renderer instead of POV-Ray, through the same
render stage (fresh frames skipped, one log per frame) and movie."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.images import read_image

from .conftest import REPO

pytestmark = pytest.mark.slow
IFS = REPO / "configs" / "ifs"


def test_a_density_film_renders_without_povray_and_keeps_its_frames(write, tmp_path):
    config = load_config(write("dens.yaml", yaml.safe_dump({
        "name": "dens", "keyframes": [str(IFS / "terdragon.yaml"), str(IFS / "sierpinski.yaml")],
        "frames": 8, "seed": 3, "style": "density", "locus": {"resolution": 12},
        "render": {"width": 192, "height": 108}, "preview": {"samples_per_pixel": 20}})))
    run = Pipeline(config, tmp_path, quiet=True)
    run.update("movie")
    frames = [read_image(run.ws.frame_png(k)) for k in range(config.frames)]
    assert all(f.shape == (108, 192, 3) for f in frames)
    assert all((f.max(axis=2) > 0.1).mean() > 0.02 for f in frames)       # not blank
    assert min(np.abs(b - a).mean() for a, b in zip(frames, frames[1:])) > 0  # it moves
    assert "renderer: density" in run.ws.frame_log(3).read_text()
    assert run.ws.movie.is_file()
    assert run.update("render") == 0                                         # fresh: skipped
    scene = run.ws.frame_data(3, "density")
    scene.write_text(scene.read_text().replace('"seed": 3', '"seed": 4'))
    assert run.update("render", [3]) == 1                  # a changed scene renders again
    assert np.abs(read_image(run.ws.frame_png(3)) - frames[3]).mean() > 0
