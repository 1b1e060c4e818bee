import json

import numpy as np
import pytest

from pipeline.formats.errors import InputError
from pipeline.formats.ifs_file import ifs_to_yaml, load_ifs
from pipeline.maths.ifs import chaos_game

from .conftest import REPO, run_pipeline

ROUNDING = 1e-12    # chaos-game points, bbox corners (coordinates up to ~10): rounding only
EDGE_SLACK = 1e-9   # slanted edges: the file's 16-digit sqrt(3)/4 against np.sqrt(3), with room

LIBRARY = sorted((REPO / "configs" / "ifs").glob("*.yaml"))
REQUIRED = ["sierpinski", "heighway-dragon", "terdragon", "levy-c", "koch", "twin-dragon",
            "barnsley-fern", "tree", "maple-leaf", "cantor-dust"]
GOOD = "name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n  - [0.5, 0, 0, 0.5, 0.5, 0]\n"

BAD_FILES = [
    ("not: [valid", r"not valid YAML"),
    ("", r"is empty"),
    ("- 1\n- 2\n", r"must be a mapping"),
    ("name: t\n", r"maps: is missing"),
    ("name: t\nmaps: []\n", r"maps: is empty"),
    ("name: t\nmaps: 3\n", r"maps: must be a list"),
    ("name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0]\n", r"maps\[0\]: a row map must have 6 numbers"),
    ("name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n  - [0.5, zero, 0, 0.5, 0, 0]\n",
     r"maps\[1\]\[1\]: must be a number"),
    ("name: t\nmaps:\n  - [0.5, .nan, 0, 0.5, 0, 0]\n", r"maps\[0\]\[1\]: must be a finite"),
    ("name: t\nmaps:\n  - [0.5, .inf, 0, 0.5, 0, 0]\n", r"maps\[0\]\[1\]: must be a finite"),
    ("name: t\nmaps:\n  - {linear: [[0.5, 0], [0, 0.5, 0]], translation: [0, 0]}\n",
     r"maps\[0\]\.linear: must be square"),
    ("name: t\nmaps:\n  - {linear: [[0.5, 0], [0, 0.5]], translation: [0, 0, 0]}\n",
     r"maps\[0\]\.translation: must be a list of 2 numbers"),
    ("name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n"
     "  - {linear: [[0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]], translation: [0, 0, 0]}\n",
     r"maps\[1\]: has dimension 3 but maps\[0\] has 2"),
    (GOOD + "weights: [1]\n", r"weights: must be a list of 2 numbers"),
    (GOOD + "weights: [1, -1]\n", r"weights\[1\]: must be >= 0"),
    ("name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n  - [1.2, 0, 0, 0.5, 0, 0]\n",
     r"maps\[1\]: is not a contraction"),
    ("!!python/object/apply:os.system ['echo hacked']\n", r"not valid YAML"),
    ("name: t\nmaps: !!python/object/apply:os.system ['echo hacked']\n", r"not valid YAML"),
    ("name: t\ncolour: red\n" + GOOD[8:], r"colour: unknown key"),
]


@pytest.mark.parametrize("text, message", BAD_FILES)
def test_bad_ifs_files_raise_with_file_key_and_rule(write, text, message):
    path = write("bad.yaml", text)
    with pytest.raises(InputError, match=message) as info:
        load_ifs(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("text, message", BAD_FILES[::3])
def test_bad_ifs_files_on_the_command_line(write, text, message):
    path = write("bad.yaml", text)
    result = run_pipeline("inspect", path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert "hacked" not in result.stdout


def test_library_has_the_classics_and_clouds():
    names = {p.stem for p in LIBRARY}
    assert set(REQUIRED) <= names
    assert len([n for n in names if n.startswith("cloud")]) >= 2
    for path in LIBRARY:
        ifs = load_ifs(path)
        assert ifs.name == path.stem
        assert ifs.source, f"{path} needs a source"


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: p.stem)
def test_every_library_ifs_passes_inspect(path, tmp_path):
    result = run_pipeline("inspect", path, "--json", "--png", tmp_path / "p.png")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert set(report) >= {"name", "dimension", "maps", "contraction", "bbox", "connected",
                           "tolerance"}
    ifs = load_ifs(path)
    assert report["maps"] == ifs.n_maps and report["dimension"] == ifs.dimension
    assert 0 < report["contraction"] < 1
    low, high = np.array(report["bbox"])
    assert np.all(high > low - ROUNDING)
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_yaml_round_trip_is_exact():
    for path in LIBRARY:
        ifs = load_ifs(path)
        from pipeline.formats.ifs_file import parse_ifs
        import yaml
        again = parse_ifs(yaml.safe_load(ifs_to_yaml(ifs)), origin="round-trip")
        assert np.array_equal(again.linear, ifs.linear)
        assert np.array_equal(again.translation, ifs.translation)


def test_chaos_game_is_seeded_and_on_the_attractor():
    ifs = load_ifs(REPO / "configs/ifs/sierpinski.yaml")
    a, maps_a = chaos_game(ifs, 5000, rng=np.random.default_rng(3))
    b, maps_b = chaos_game(ifs, 5000, rng=np.random.default_rng(3))
    assert np.array_equal(a, b) and np.array_equal(maps_a, maps_b)
    # Every point of the Sierpinski triangle lies in the unit triangle.
    assert a[:, 1].min() >= -ROUNDING
    assert np.all(a[:, 1] <= np.sqrt(3) * np.minimum(a[:, 0], 1 - a[:, 0]) + EDGE_SLACK)
    # map k put the point into its corner third
    assert np.all(a[maps_a == 1, 0] >= 0.5 - ROUNDING)


def test_the_ifs_yaml_is_the_pure_python_emitters_text():
    # Written with libyaml's emitter where PyYAML has it: the same text as PyYAML's own.
    import yaml

    from pipeline.formats import ifs_file

    class PythonFlowRows(yaml.SafeDumper):
        pass
    PythonFlowRows.add_representer(list, ifs_file._represent_list)
    for path in sorted((REPO / "configs" / "ifs").glob("*.yaml")):
        ifs = ifs_file.load_ifs(path)
        expected = yaml.dump(ifs_file.ifs_to_document(ifs), Dumper=PythonFlowRows,
                             sort_keys=False, allow_unicode=True, width=120)
        assert ifs_file.ifs_to_yaml(ifs) == expected, path
