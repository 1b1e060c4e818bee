"""report.html: the page's parts built from known figures, then a real film's page in a real
browser (Debian's headless Chromium, driven over the DevTools protocol; tests/browser.py)."""

import json
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.formats.images import read_image
from pipeline.formats.png import png_problem
from pipeline.formats.report_page import (KeyframeView, ReportData, SegmentView, png_data_uri,
                                          report_html)
from pipeline.stages.report import render_figures

from .browser import Chromium, ensure_chromium
from .conftest import REPO

# The page is judged not blank when its pixels vary at least this much (a blank page is one
# colour; the report's lightest parts alone are far above it).
BLANK_STD = 0.02
# The movie's position after a click: the middle of the frame, to a quarter of a frame.
SEEK_TOLERANCE_FRAMES = 0.25


def _image_bytes(uri: str) -> bytes:
    import base64
    assert uri.startswith("data:image/png;base64,")
    return base64.b64decode(uri.split(",", 1)[1])


def _data(frames=6, *, connected=None, clearance=None, config_text="name: t\n") -> ReportData:
    grid = np.ones((4, 4), bool) if connected is None else connected
    half = frames // 2
    segment = np.array([0] * half + [1] * (frames - half))
    u = np.r_[np.linspace(0, 1, half, endpoint=False), np.linspace(0, 1, frames - half)]
    flags = np.ones(frames, bool)
    flags[1] = False
    return ReportData(
        name="t", description="a <test>", config_file="t.yaml", config_text=config_text,
        frames=frames, fps=8, width=160, height=90, style="points", loop=False,
        movie="t.mp4", movie_bytes=12345, contact="contact.png",
        frame_pattern="frames/frame_{:04d}.png", path_segment=segment, path_u=u, path_v=u,
        path_connected=flags,
        path_clearance=np.full(frames, np.inf) if clearance is None else clearance,
        segments=[SegmentView("a", "b", np.linspace(0, 1, 4), np.linspace(0, 1, 4), grid),
                  SegmentView("b", "c", np.linspace(0, 1, 4), np.linspace(0, 1, 4), grid)],
        keyframes=[KeyframeView("a", "", 3, 1, 0, png_data_uri(np.zeros((2, 2, 3))))],
        stage_times=[("locus", 1.0), ("render", 4.0)])


# --- the page's parts, no browser --------------------------------------------------------


def test_png_data_uri_is_a_whole_png_of_the_pixels(tmp_path):
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, (7, 5, 3), dtype=np.uint8)
    png = tmp_path / "x.png"
    png.write_bytes(_image_bytes(png_data_uri(pixels)))
    assert png_problem(png, 5, 7) is None
    assert np.array_equal(np.rint(read_image(png) * 255).astype(np.uint8), pixels)


def test_page_has_a_point_per_frame_and_the_path_as_json():
    page = report_html(_data(frames=6))
    assert [int(k) for k in re.findall(r'id="point-(\d+)"', page)] == list(range(6))
    assert len(re.findall(r'<svg class="locus"', page)) == 2
    embedded = re.search(r'<script type="application/json" id="report-data">(.*?)</script>',
                         page, re.S).group(1)
    document = json.loads(embedded)
    assert document["frames"] == 6 and document["fps"] == 8
    frame, segment, u, v, connected, clearance = document["path"][1]
    assert (frame, segment, connected, clearance) == (1, 0, False, None)   # inf -> null
    assert 'class="point off"' in page                                       # frame 1


def test_disconnected_cells_are_one_rectangle_per_run():
    grid = np.ones((4, 4), bool)
    grid[0, 1:3] = False              # one run of two cells in the row v = 0
    grid[2, 0] = grid[2, 3] = False   # two runs of one cell in the row v = 2/3
    page = report_html(_data(connected=grid))
    cells = re.search(r'<path class="cells-off" d="([^"]*)"', page).group(1)
    assert cells.count("M") == 3 and cells.count("Z") == 3


def test_page_references_nothing_outside_its_folder():
    page = report_html(_data())
    references = re.findall(r'(?:src|href|poster)="([^"]*)"', page)
    assert references and all(not re.match(r"[a-z]+:", r) or r.startswith("data:")
                              for r in references), references
    assert not any(r.startswith("/") or ".." in r for r in references)
    assert "url(" not in page and "@import" not in page


def test_config_and_names_are_escaped():
    page = report_html(_data(config_text="name: t  # </script><script>alert(1)</script>\n"))
    assert "<script>alert(1)" not in page
    assert "&lt;/script&gt;" in page and "a &lt;test&gt;" in page


def test_json_cannot_close_its_script_element():
    data = _data()
    evil = ReportData(**{**data.__dict__, "segments": [
        SegmentView("</script><b>", "x", s.u, s.v, s.connected) for s in data.segments]})
    page = report_html(evil)
    embedded = page.split('id="report-data">', 1)[1].split("</script>", 1)[0]
    assert json.loads(embedded)["titles"][0].startswith("</script>")


def _log(path: Path, *, started: float, seconds: float, cpu: float) -> Path:
    path.write_text(f"frame 0 host h attempt 1 seconds {seconds:.2f} exit 0 started "
                    f"{started:.3f}\ncommand: povray\n"
                    f"  Render Time:\n    using 1 thread(s) with {cpu:.3f} CPU-seconds total\n")
    return path


def test_render_efficiency_is_povray_cpu_over_wall_times_cores(tmp_path):
    logs = [_log(tmp_path / f"{k}.log", started=1000.0 + k, seconds=2.0, cpu=1.5)
            for k in range(4)]
    figures = render_figures(logs, render_wall=6.0, cores=2)
    assert figures.frames == 4 and figures.cpu_seconds == pytest.approx(6.0)
    assert figures.efficiency == pytest.approx(6.0 / (6.0 * 2))
    # Frames rendered on Dask ran on other machines' cores: no efficiency is claimed.
    assert render_figures(logs, render_wall=6.0, cores=2, local=False).efficiency is None
    # Without the stage's time, the logs' own span (first start to last end) stands in.
    assert render_figures(logs, render_wall=None, cores=1).wall_seconds == pytest.approx(5.0)


def test_render_efficiency_counts_only_the_last_renders_frames(tmp_path):
    old = [_log(tmp_path / f"old{k}.log", started=10.0 + k, seconds=1.0, cpu=1.0)
           for k in range(3)]
    new = [_log(tmp_path / "new.log", started=5000.0, seconds=2.0, cpu=1.8)]
    figures = render_figures(old + new + [tmp_path / "missing.log"], render_wall=2.1, cores=1)
    assert figures.frames == 1 and figures.cpu_seconds == pytest.approx(1.8)
    assert render_figures([tmp_path / "missing.log"], render_wall=1.0, cores=1) is None


# --- a real film's page in Chromium --------------------------------------------------------


@pytest.fixture(scope="module")
def chromium():
    executable, why = ensure_chromium()
    if executable is None:
        pytest.skip(why)
    return executable


@pytest.fixture(scope="module")
def film(tmp_path_factory):
    """loop-shapes (12 frames at 160 x 90, three segments), filmed and reported, then its
    folder copied elsewhere whole: the page must not depend on where it was made."""
    from pipeline.engine.runner import Pipeline
    from pipeline.formats.config import load_config

    config = load_config(REPO / "tests" / "configs" / "loop-shapes.yaml")
    output = tmp_path_factory.mktemp("report-output")
    pipeline = Pipeline(config, output, quiet=True)
    pipeline.update("report")
    copied = tmp_path_factory.mktemp("copied") / "film"
    shutil.copytree(pipeline.ws.root, copied)
    return config, copied


@pytest.mark.slow
def test_report_is_written_by_the_movie_stage_and_names_its_parts(film):
    config, folder = film
    page = (folder / "report.html").read_text()
    assert f'<source src="{config.name}.mp4" type="video/mp4">' in page
    assert 'src="contact.png"' in page and "frames/frame_0000.png" in page
    assert len(re.findall(r'id="point-\d+"', page)) == config.frames
    assert len(re.findall(r'<svg class="locus"', page)) == config.segments
    assert page.count('<figure class="keyframe">') == len(config.keyframes)
    for stage in ("locus", "path", "render", "movie"):
        assert f'<th scope="row">{stage}</th>' in page
    assert "Render efficiency" in page
    assert '<span class="k">style</span>: points' in page          # the config as written


def _pixels_vary(png: Path) -> float:
    return float(read_image(png)[..., :3].std())


@pytest.mark.slow
def test_report_works_in_chromium_from_disk(film, chromium, tmp_path):
    config, folder = film
    target = 7                                    # not the frame the page starts on (0)
    started = time.monotonic()
    with Chromium(chromium) as browser:
        page = browser.new_page(width=1280, height=900)
        page.goto((folder / "report.html").as_uri())
        # The movie has loaded its data: a decoded frame of the film's size.
        page.wait_for("document.getElementById('movie').readyState >= 2", timeout=20)
        width, height, duration = page.evaluate(
            "(() => { const v = document.getElementById('movie');"
            " return [v.videoWidth, v.videoHeight, v.duration]; })()")
        assert (width, height) == (config.render.width, config.render.height)
        assert duration == pytest.approx(config.frames / config.fps, abs=0.1)
        page.wait_for("[...document.images].filter(i => i.getAttribute('src'))"
                      ".every(i => i.complete && i.naturalWidth > 0)")

        shot = page.screenshot(tmp_path / "report.png", full_page=True)
        assert _pixels_vary(shot) > BLANK_STD, f"the page looks blank: {shot}"

        # Hovering near a point shows that frame, its (u, v) and state, by the cursor.
        page.hover(f"#point-{target}")
        page.wait_for(f"document.getElementById('tooltip').dataset.frame === '{target}'"
                      " && !document.getElementById('tooltip').hidden")
        tip = page.evaluate("document.getElementById('tooltip-text').textContent")
        assert f"frame {target}" in tip and "(u, v)" in tip and "clearance" in tip

        # Clicking it makes it the current frame and scrubs the movie to its middle.
        assert page.evaluate("document.getElementById('frame-number').textContent") == "0"
        page.click(f"#point-{target}")
        page.wait_for(f"document.getElementById('frame-number').textContent === '{target}'")
        src = page.evaluate("document.getElementById('frame-image').src")
        assert src.endswith(f"frames/frame_{target:04d}.png")
        page.wait_for("(() => { const i = document.getElementById('frame-image');"
                      " return i.complete && i.naturalWidth > 0; })()")
        page.wait_for("!document.getElementById('movie').seeking")
        seconds = page.evaluate("document.getElementById('movie').currentTime")
        assert seconds * config.fps == pytest.approx(target + 0.5, abs=SEEK_TOLERANCE_FRAMES)

        # The arrow keys step from there.
        page.press("ArrowRight", "ArrowRight", 39)
        page.wait_for(f"document.getElementById('frame-number').textContent === "
                      f"'{target + 1}'")

        # Nothing but the folder itself (and data: URIs) was asked for.
        outside = [u for u in page.requests
                   if not (u.startswith("data:") or u.startswith(folder.as_uri() + "/"))]
        assert not outside, f"the page reached outside its folder: {outside}"
        assert not page.errors, "console errors:\n" + "\n".join(page.errors)
    assert time.monotonic() - started < 30
