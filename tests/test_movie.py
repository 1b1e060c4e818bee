"""The movie, read back with ffprobe and OpenImageIO."""

import json
import subprocess

import numpy as np
import pytest

from pipeline.formats.config import load_config
from pipeline.formats.images import read_image
from pipeline.engine.runner import Pipeline

from .conftest import REPO

pytestmark = pytest.mark.slow


def test_movie_is_h264_yuv420p_faststart_with_every_frame(tmp_path):
    config = load_config(REPO / "tests" / "configs" / "points-dragon.yaml")
    pipeline = Pipeline(config, tmp_path, quiet=True)
    pipeline.update("movie")
    movie = pipeline.ws.movie
    probe = json.loads(subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-show_streams", "-show_format",
         "-of", "json", str(movie)], capture_output=True, text=True, check=True).stdout)
    video = probe["streams"][0]
    assert video["codec_name"] == "h264" and video["pix_fmt"] == "yuv420p"
    assert (video["width"], video["height"]) == (160, 90)
    assert int(video["nb_read_frames"]) == config.frames
    assert video["r_frame_rate"] == f"{config.fps}/1"
    data = movie.read_bytes()
    assert data.find(b"moov") < data.find(b"mdat")        # +faststart: index first
    # The last decoded frame matches the last rendered frame.
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", str(movie), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    decoded = np.frombuffer(raw, np.uint8).reshape(-1, 90, 160, 3) / 255.0
    last = read_image(tmp_path / config.name / "frames" / f"frame_{config.frames - 1:04d}.png")
    assert np.abs(decoded[-1] - last).mean() < 0.03
    assert np.abs(decoded[0] - last).mean() > np.abs(decoded[-1] - last).mean()
    sheet = read_image(tmp_path / config.name / "contact.png")
    assert sheet.shape[0] > 90 and sheet.shape[1] > 160


def test_movie_reads_only_the_configs_frames(tmp_path, write):
    text = (REPO / "tests/configs/points-dragon.yaml").read_text()
    text = text.replace("../../configs/", str(REPO / "configs") + "/")
    Pipeline(load_config(write("a.yaml", text)), tmp_path, quiet=True).update("movie")
    # The same config, edited to fewer frames: the first run's later frames stay on disk.
    fewer = load_config(write("a.yaml", text.replace("frames: 9", "frames: 5")))
    pipeline = Pipeline(fewer, tmp_path, quiet=True)
    pipeline.update("movie")
    movie = pipeline.ws.movie
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-show_entries",
                            "stream=nb_read_frames", "-of", "csv=p=0", str(movie)],
                           capture_output=True, text=True, check=True)
    assert int(probe.stdout.strip()) == 5
