import pytest
import yaml

from pipeline.engine.keys import digest, key_documents

from pipeline.formats.config import load_config
from pipeline.formats.errors import InputError

from .conftest import REPO, run_pipeline

SIERPINSKI = str(REPO / "configs/ifs/sierpinski.yaml")
DRAGON = str(REPO / "configs/ifs/terdragon.yaml")
TETRA = str(REPO / "configs/ifs/sierpinski-tetrahedron.yaml")


def config_text(**overrides):
    doc = {"name": "t", "initial": SIERPINSKI, "final": DRAGON}
    doc.update(overrides)
    return yaml.safe_dump(doc)


BAD_CONFIGS = [
    ({"render": {"width": 641}}, r"render\.width: must be an even integer >= 16.*got 641"),
    ({"render": {"widht": 640}}, r"render\.widht: unknown key \(did you mean 'render\.width'\?\)"),
    ({"frames": "many"}, r"frames: must be an integer >= 2"),
    ({"frames": 1}, r"frames: must be an integer >= 2"),
    ({"fps": 0}, r"fps: must be an integer >= 1"),
    ({"style": "watercolour"}, r"style: must be one of cloud, tree, points"),
    ({"locus": {"tolerance": 0}}, r"locus\.tolerance: must be a number > 0"),
    ({"locus": {"resolution": 2.5}}, r"locus\.resolution: must be an integer"),
    ({"name": "has space"}, r"name: must be a plain identifier"),
    ({"initial": "ifs/nowhere.yaml"}, r"initial: IFS file not found"),
    ({"final": TETRA}, r"final: IFS dimensions differ"),
    ({"correspondence": [0, 0, 1]}, r"correspondence: must not repeat"),
    ({"correspondence": [0, 1]}, r"correspondence: must have one entry per map of keyframe 0"),
    ({"correspondence": [0, 1, 5]}, r"correspondence: indices must be < 3"),
    ({"sed": 3}, r"sed: unknown key \(did you mean 'seed'\?\)"),
    ({"render": [1, 2]}, r"render: must be a mapping"),
    ({"path": {"mode": "zigzag"}}, r"path\.mode: must be one of connected, diagonal"),
    ({"initial": {"maps": [[0.5, 0, 0, 0.5, 0]]}},
     r"initial\.maps\[0\]: a row map must have 6 numbers"),
]


@pytest.mark.parametrize("overrides, message", BAD_CONFIGS)
def test_bad_configs_name_file_and_key(write, overrides, message):
    path = write("bad.yaml", config_text(**overrides))
    with pytest.raises(InputError, match=message) as info:
        load_config(path)
    assert str(info.value).startswith(str(path))


def test_an_input_error_is_the_same_when_handed_to_another_process():
    import pickle
    for error in (InputError("a.yaml", "locus.resolution", "must be at least 2", 1),
                  InputError("a.yaml", None, "is not a mapping")):
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is InputError and str(again) == str(error)
        assert (again.origin, again.key, again.rule, again.got) == \
            (error.origin, error.key, error.rule, error.got)


def test_missing_required_keys(write):
    path = write("bad.yaml", "name: t\nfinal: x.yaml\n")
    with pytest.raises(InputError, match=r"initial: is required"):
        load_config(path)


@pytest.mark.parametrize("overrides, message", BAD_CONFIGS[::4])
def test_check_command_one_line_exit_2(write, overrides, message):
    path = write("bad.yaml", config_text(**overrides))
    result = run_pipeline("check", path)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr


def test_defaults_and_inline_ifs(write):
    path = write("good.yaml", config_text(initial={"maps": [[0.5, 0, 0, 0.5, 0, 0],
                                                             [0.5, 0, 0, 0.5, 0.5, 0]]}))
    config = load_config(path)
    assert config.frames == 96 and config.render.width == 480
    assert config.initial.n_maps == 2


def test_config_by_name_from_configs_folder():
    config = load_config("dragon-sierpinski")
    assert config.name == "dragon-sierpinski"
    assert load_config("dragon-sierpinski.yaml").file == config.file


def test_render_settings_leave_upstream_stages_fresh(write):
    a, b, c = (key_documents(load_config(write(name, text)).value) for name, text in (
        ("a.yaml", config_text()), ("b.yaml", config_text(render={"width": 320})),
        ("c.yaml", config_text(final=SIERPINSKI))))
    for stage in ("locus", "path", "points", "scenes"):
        assert digest(a[stage]) == digest(b[stage])
        assert digest(a[stage]) != digest(c[stage])
    assert digest(a["render"]) != digest(b["render"])


def test_check_prints_summary():
    result = run_pipeline("check", "dragon-sierpinski")
    assert result.returncode == 0, result.stderr
    assert "terdragon" in result.stdout and "sierpinski" in result.stdout
