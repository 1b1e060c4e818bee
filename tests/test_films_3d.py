"""The 3-D films: the shipped 3-D configs, small, from the locus to real POV-Ray frames.

Each shipped 3-D config is shrunk (6 frames, a 12 x 12 locus, few points, 96 x 54 pixels) in a
temporary copy and run through the whole pipeline.  Its loci are certified like a 2-D film's
and its path stays connected (also through a 3-D locus that is mostly disconnected, where
every frame's IFS is certified again); its frames change from one to the next; and none is
blank: each
is compared with the same scene rendered without the attractor (an empty data file), which
must differ in a good share of the pixels, and only inside the picture's margin, so nothing
leaves the frame while the camera turns.  An orbit turns the view of the same points, and
``orbit: 0`` writes exactly the scenes of a config without a camera section.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import yaml

from pipeline.engine.runner import Pipeline
from pipeline.formats.checkout import SCENES_DIR
from pipeline.formats.config import load_config
from pipeline.formats.ifs_file import load_ifs
from pipeline.formats.images import read_image
from pipeline.formats.locus_npz import read_locus
from pipeline.formats.path_csv import read_path
from pipeline.maths.connectivity import is_connected
from pipeline.scene.framing import camera_angle
from pipeline.scene.pov import frame_pov
from pipeline.tools.povray import povray_command

from .conftest import REPO

pytestmark = pytest.mark.slow

FRAMES = 6
SMALL = {"frames": FRAMES, "locus": {"resolution": 12},
         "render": {"width": 96, "height": 54, "workers": 2}}
# A 3-D cloud's density is a histogram of its points in a volume: too few and it is dust.
POINTS = {"tree-3d": 3000, "clouds-3d": 20000}
# A pixel shows the attractor (or its shadow) when it differs from the empty scene by this.
SHOWN = 0.06
# The share of pixels that must show it in every frame, and that two frames in a row must
# differ in.
MIN_SHOWN = 0.01
MIN_CHANGED = 0.002
# The picture's margin (the styles leave 8 % free on every side): rows and columns this far in
# from the edge show nothing of the attractor.
BORDER = 2


def small_config(tmp_path, name: str, **changes) -> "object":
    """The shipped configs/NAME.yaml, shrunk (and with ``changes``), as a temporary config.

    Its keyframes are named relative to configs/, where a config's IFS files are also looked
    for, so the copy finds them from anywhere.
    """
    doc = yaml.safe_load((REPO / "configs" / f"{name}.yaml").read_text())
    doc.update(SMALL)
    doc["points"] = {"count": POINTS[name]}
    for key, value in changes.items():
        if value is None:
            doc.pop(key, None)
        else:
            doc[key] = value
    path = tmp_path / f"{name}-small.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_config(path)


def render_all(config, output) -> Pipeline:
    pipeline = Pipeline(config, output, quiet=True)
    pipeline.update("render", list(range(config.frames)), workers=2, progress=False)
    return pipeline


def empty_scene(pipeline: Pipeline, frame: int):
    """Frame ``frame``'s scene rendered with no attractor: the same camera, lights, sky and
    ground, with the frame's data replaced by an empty one (no spheres, a zero density)."""
    ws, config = pipeline.ws, pipeline.config
    data = ws.frame_data(frame, config.style)
    stem = f"empty_{frame:04d}"
    empty = data.with_name(stem + data.suffix)
    if config.style == "cloud":
        raw = data.read_bytes()
        empty.write_bytes(raw[:6] + bytes(len(raw) - 6))      # df3: sizes, then all zero
    else:
        n = pipeline.sequence.n_maps
        empty.write_text(f"#declare PieceSize = array[{n}] {{{', '.join(['0'] * n)}}};\n"
                         f"#declare Piece = array[{n}];\n")
    pov = ws.frame_pov(frame).with_name(stem + ".pov")
    pov.write_text(ws.frame_pov(frame).read_text().replace(data.name, empty.name))
    png = pov.with_suffix(".png")
    settings = {"width": config.render.width, "height": config.render.height,
                "quality": config.render.quality, "antialias": config.render.antialias}
    subprocess.run(povray_command(pov, png, settings, SCENES_DIR), cwd=pov.parent,
                   check=True, capture_output=True)
    return read_image(png)


def shown(image: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """Where ``image`` shows the attractor or its shadow: it differs from the empty scene."""
    return np.abs(image - empty).max(axis=-1) > SHOWN


@pytest.mark.parametrize("name", ["tree-3d", "clouds-3d"])
def test_a_3d_config_renders_connected_changing_frames(tmp_path, name):
    config = small_config(tmp_path, name)
    assert config.dimension == 3
    pipeline = render_all(config, tmp_path / "out")
    ws = pipeline.ws

    # The locus of each segment is decided (certified as in 2-D), and the path stays in it.
    for segment in range(config.segments):
        locus = read_locus(ws.locus_npz(segment))
        assert locus.connected.shape == (12, 12)
        assert locus.connected[0, 0] and locus.connected[-1, -1]
    planned = read_path(ws.path_csv)
    assert len(planned.u) == FRAMES and planned.connected.all()

    frames = [read_image(ws.frame_png(k)) for k in range(FRAMES)]
    assert all(f.shape == (54, 96, 3) for f in frames)
    for k, image in enumerate(frames):
        mask = shown(image, empty_scene(pipeline, k))
        assert mask.mean() > MIN_SHOWN, f"frame {k} is blank ({mask.mean():.4f} shown)"
        # Nothing of the attractor reaches the picture's margin, at any angle of the orbit
        # (the tree's shadow on the ground may).
        edge = np.ones_like(mask)
        edge[BORDER:-BORDER, BORDER:-BORDER] = False
        if config.style == "tree":
            edge[mask.shape[0] // 2:] = False
        assert not (mask & edge).any(), f"frame {k} reaches the edge of the picture"
    for k in range(FRAMES - 1):
        changed = np.abs(frames[k + 1] - frames[k]).max(axis=-1) > SHOWN
        assert changed.mean() > MIN_CHANGED, f"frames {k} and {k + 1} are the same"


def test_an_orbit_turns_the_view_and_orbit_0_changes_nothing(tmp_path):
    fixed = render_all(small_config(tmp_path, "tree-3d", camera=None), tmp_path / "fixed")
    zero = Pipeline(small_config(tmp_path, "tree-3d", camera={"orbit": 0}), tmp_path / "zero",
                    quiet=True)
    zero.update("scenes")
    turned = render_all(small_config(tmp_path, "tree-3d", camera={"orbit": 90}),
                        tmp_path / "turned")
    for k in range(FRAMES):
        # orbit: 0 writes the scenes of a film without a camera section, byte for byte.
        assert zero.ws.frame_pov(k).read_bytes() == fixed.ws.frame_pov(k).read_bytes()
        assert zero.ws.frame_data(k, "tree").read_bytes() == \
            fixed.ws.frame_data(k, "tree").read_bytes()
        assert "Camera" not in fixed.ws.frame_pov(k).read_text()
        # The same points, seen from another side.
        assert turned.ws.frame_ply(k).read_bytes() == fixed.ws.frame_ply(k).read_bytes()
        assert f"#declare CameraAngle = {90 * k / FRAMES:g};" in \
            turned.ws.frame_pov(k).read_text()
    for k in (0, FRAMES - 1):
        a, b = read_image(fixed.ws.frame_png(k)), read_image(turned.ws.frame_png(k))
        assert (np.abs(a - b).max(axis=-1) > SHOWN).mean() > MIN_CHANGED
    # The turned camera keeps the framing of the whole film: its frames differ by the view
    # of the tree, not by where the ground and sky are (the horizon stays in its row).
    first, last = read_image(turned.ws.frame_png(0)), read_image(turned.ws.frame_png(FRAMES - 1))
    assert np.abs(first[:5] - last[:5]).max() < 0.02


# The Sierpinski pyramid (five half-size copies at the corners of a square pyramid, y up):
# into the 3-D tree, most of its locus is disconnected (its pieces part as soon as they turn
# while still at the pyramid's corners), so the path has a region to keep to.
PYRAMID = {"name": "sierpinski-pyramid", "source": "the square-based Sierpinski pyramid",
           "maps": [{"linear": [[0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]], "translation": t}
                    for t in ([-0.25, 0, -0.25], [0.25, 0, -0.25], [0.25, 0, 0.25],
                              [-0.25, 0, 0.25], [0, 0.5 ** 1.5, 0])]}


def test_a_3d_path_keeps_to_the_connected_part_of_its_locus(tmp_path):
    config = small_config(tmp_path, "tree-3d", initial=PYRAMID, correspondence="geometric")
    pipeline = Pipeline(config, tmp_path / "out", quiet=True)
    pipeline.update("path")
    locus = read_locus(pipeline.ws.locus_npz()).connected
    assert 0.1 < locus.mean() < 0.6                  # a region to keep to, and one to avoid
    planned = read_path(pipeline.ws.path_csv)
    assert planned.connected.all() and (planned.clearance > 0).all()
    # Each frame's own IFS, certified again at its exact (u, v).
    for k in range(FRAMES):
        ifs = load_ifs(pipeline.ws.frame_ifs(k))
        assert ifs.dimension == 3
        assert is_connected(ifs.linear, ifs.translation, tolerance=config.locus.tolerance)


def test_the_frame_file_declares_an_orbit_only_when_there_is_one():
    common = dict(frames=96, style="tree", dimension=3, roles=np.ones(2),
                  bounds=np.array([[0.0, 0, 0], [1, 1, 1]]), frame_box=np.zeros((2, 3)),
                  seed=1, point_radius=0.01, data_file="frame_0048.inc")
    assert frame_pov(frame=48, **common) == frame_pov(frame=48, orbit=0.0, **common)
    assert "Camera" not in frame_pov(frame=48, **common)
    text = frame_pov(frame=48, orbit=180.0, **common)
    assert "#declare CameraOrbit = 180;" in text and "#declare CameraAngle = 90;" in text
    # A loop whose orbit is a whole turn: the last frame is one step short of the first again.
    assert camera_angle(95, 96, 360.0) == pytest.approx(360.0 - 3.75)
