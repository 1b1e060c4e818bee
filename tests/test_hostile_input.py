"""Hostile and odd input: YAML that is huge, deep, repeated or overflowing, files that are not
files, system files given as IFS, and empty or reversed frame ranges (issue 10)."""

import json
import os
import re
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest
import yaml

from pipeline.engine.frames import parse_frame_range, parse_shard
from pipeline.formats.config import load_config
from pipeline.formats.errors import EXCERPT_CHARS, InputError, excerpt
from pipeline.formats.ifs_file import MAX_COORDINATE, MAX_FILE_BYTES, load_ifs, load_yaml

from .conftest import REPO, run_pipeline

SIERPINSKI = str(REPO / "configs/ifs/sierpinski.yaml")
GOOD_IFS = "name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n  - [0.5, 0, 0, 0.5, 0.5, 0]\n"


def config_text(**overrides) -> str:
    doc = {"name": "t", "initial": SIERPINSKI, "final": SIERPINSKI}
    doc.update(overrides)
    return yaml.safe_dump(doc)


def one_line(result) -> str:
    """The single line of a refused command's stderr (exit 2, no traceback)."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


# --- alias bombs -----------------------------------------------------------------------------

def bomb(levels: int = 9, width: int = 9) -> list[str]:
    """Anchors a, b, ... each a list of ``width`` aliases of the one before: width**levels."""
    names = [f"l{k}" for k in range(levels)]
    rows = [f"&{names[0]} [" + ", ".join(['"lol"'] * width) + "]"]
    rows += [f"&{names[k]} [" + ", ".join([f"*{names[k - 1]}"] * width) + "]"
             for k in range(1, levels)]
    return rows


def bomb_block(indent: str) -> str:
    """The bomb as the items of a block list (its last item is the whole bomb)."""
    return "".join(f"{indent}- {row}\n" for row in bomb())


def anchors_then(key: str) -> str:
    """A document whose ``key`` holds the whole bomb, the anchors defined in ``key`` itself."""
    return f"{key}: [{', '.join(bomb())}]\n"


IFS_BOMBS = {
    "maps": "name: t\nmaps:\n" + bomb_block("  "),
    "maps-last": "name: t\nmaps: [[0.5, 0, 0, 0.5, 0, 0], " + ", ".join(bomb()) + "]\n",
    "weights": GOOD_IFS + anchors_then("weights"),
    "name": anchors_then("name"),
    "source": GOOD_IFS + anchors_then("source"),
    "unknown-key": GOOD_IFS + anchors_then("colour"),
    "translation": "name: t\nmaps:\n  - {linear: [[0.5, 0], [0, 0.5]], translation: "
                   f"[{', '.join(bomb())}]}}\n",
    "mapping": "name: t\nmaps:\n  - &m0 {a: lol, b: lol, c: lol, d: lol, e: lol, f: lol, "
               "g: lol, h: lol, i: lol}\n"
               + "".join(f"  - &m{k} {{" + ", ".join(f"{c}: *m{k - 1}" for c in "abcdefghi")
                         + "}\n" for k in range(1, 9)),
}
CONFIG_BOMBS = {
    "correspondence": config_text() + anchors_then("correspondence"),
    "render.width": config_text() + f"render: {{width: [{', '.join(bomb())}]}}\n",
    "description": config_text() + anchors_then("description"),
    "unknown-key": config_text() + anchors_then("colour"),
    "inline-initial": "name: t\nfinal: " + SIERPINSKI + "\ninitial:\n  maps:\n"
                      + bomb_block("    "),
    "nested": config_text() + f"scene: {{a: {{b: [[[{', '.join(bomb())}]]]}}}}\n",
}


def refuse_quickly(load, path) -> InputError:
    """``load(path)`` raises InputError within 1 s and 100 MB (traced Python memory)."""
    tracemalloc.start()
    started = time.perf_counter()
    try:
        with pytest.raises(InputError) as info:
            load(path)
        elapsed = time.perf_counter() - started
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert elapsed < 1.0, f"{elapsed:.2f} s"
    assert peak < 100e6, f"{peak / 1e6:.0f} MB"
    message = str(info.value)
    assert "\n" not in message and len(message) < 300, message
    assert "too large" in message and "aliases" in message, message   # refused as a bomb
    return info.value


@pytest.mark.parametrize("where", sorted(IFS_BOMBS))
def test_alias_bomb_in_an_ifs_file_is_refused_in_a_second(write, where):
    path = write("bomb.yaml", IFS_BOMBS[where])
    refuse_quickly(load_ifs, path)


@pytest.mark.parametrize("where", sorted(CONFIG_BOMBS))
def test_alias_bomb_in_a_config_is_refused_in_a_second(write, where):
    path = write("bomb.yaml", CONFIG_BOMBS[where])
    refuse_quickly(load_config, path)


def test_alias_bomb_check_command_time_and_peak_memory(write):
    """End to end, a whole process: the refusal itself takes < 1 s and the process < 100 MB."""
    path = write("bomb.yaml", CONFIG_BOMBS["correspondence"])
    probe = ("import resource, sys, time\n"
             "from pipeline.cli import main\n"
             "started = time.perf_counter()\n"
             f"status = main(['check', {str(path)!r}])\n"
             "elapsed = time.perf_counter() - started\n"
             # VmHWM: this process's own peak (ru_maxrss may count the parent's, from before
             # exec).
             "peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
             "try:\n"
             "    status_text = open('/proc/self/status').read()\n"
             "    peak = int(status_text.split('VmHWM:')[1].split()[0]) * 1024\n"
             "except (OSError, IndexError):\n"
             "    pass\n"
             "print(status, elapsed, peak)\n")
    result = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True,
                            text=True, timeout=60)
    status, elapsed, peak = result.stdout.split()
    assert int(status) == 2 and len(result.stderr.splitlines()) == 1, result.stderr
    assert "too large" in result.stderr and "aliases" in result.stderr
    assert float(elapsed) < 1.0 and int(peak) < 100 * 2**20, (elapsed, peak)


def test_aliases_that_stay_small_are_fine(write):
    path = write("a.yaml", "name: t\nmaps:\n  - &half [0.5, 0, 0, 0.5, 0, 0]\n  - *half\n"
                 "  - [0.5, 0, 0, 0.5, 0.5, 0]\n")
    assert load_ifs(path).n_maps == 3


def test_a_document_that_contains_itself_is_refused(write):
    path = write("a.yaml", "name: t\nmaps: &m [0.5, *m]\n")
    with pytest.raises(InputError, match=r"inside the value it names"):
        load_ifs(path)


def test_excerpt_is_bounded_for_huge_and_recursive_values():
    loop: list = []
    loop.append(loop)
    huge = [list(range(1000))] * 1000
    for value in (loop, huge, "x" * 10**6, 10**5000, {"k" * 999: huge}):
        started = time.perf_counter()
        text = excerpt(value)
        assert len(text) <= EXCERPT_CHARS and time.perf_counter() - started < 0.05


# --- nesting, duplicate keys -----------------------------------------------------------------

@pytest.mark.parametrize("nest", ["[" * 10000 + "]" * 10000,
                                  "{a: " * 10000 + "1" + "}" * 10000,
                                  "".join(f"\n{' ' * (k + 2)}- " for k in range(1000)) + "1"])
def test_deeply_nested_input_is_one_line_not_a_recursion_error(write, nest):
    path = write("deep.yaml", f"name: t\nmaps: {nest}\n")
    with pytest.raises(InputError, match=r"nested deeper than \d+ levels"):
        load_ifs(path)
    assert "nested deeper" in one_line(run_pipeline("inspect", path))
    config = write("deep-config.yaml", config_text() + f"locus: {nest}\n")
    assert "nested deeper" in one_line(run_pipeline("check", config))


@pytest.mark.parametrize("text, key, line, first", [
    (GOOD_IFS + "name: u\n", "name", 5, 1),
    ("name: t\nmaps: [[0.5, 0, 0, 0.5, 0, 0]]\nweights: [1]\nweights: [2]\n", "weights", 4, 3),
    ("name: t\nmaps:\n  - {linear: [[0.5, 0], [0, 0.5]], translation: [0, 0],\n"
     "     linear: [[0.1, 0], [0, 0.1]]}\n", r"maps\[0\]\.linear", 4, 3),
])
def test_duplicate_keys_in_an_ifs_are_named_with_their_line(write, text, key, line, first):
    path = write("dup.yaml", text)
    with pytest.raises(InputError, match=rf": {key}: duplicate key at line {line}, first "
                                         rf"given at line {first}$"):
        load_ifs(path)


def test_duplicate_keys_in_a_config_are_named_with_their_line(write):
    path = write("dup.yaml", config_text() + "render:\n  width: 320\n  height: 180\n"
                 "  width: 640\n")
    with pytest.raises(InputError, match=r"render\.width: duplicate key at line 7, first given "
                                         r"at line 5"):
        load_config(path)
    inline = write("dup2.yaml", f"name: t\nfinal: {SIERPINSKI}\ninitial:\n  name: a\n"
                   "  maps: [[0.5, 0, 0, 0.5, 0, 0]]\n  name: b\n")
    with pytest.raises(InputError, match=r"initial\.name: duplicate key at line 6"):
        load_config(inline)
    assert "duplicate key" in one_line(run_pipeline("check", path))


def test_merge_keys_still_override_without_a_duplicate_error(write):
    path = write("merge.yaml", config_text() + "render: &r {width: 320, height: 180}\n"
                 "movie: {crf: 20}\nscene: {point_radius: 2.0}\n")
    assert load_config(path).render.width == 320
    doc = load_yaml(write("m.yaml", "a: &a {x: 1, y: 2}\nb: {<<: *a, x: 3}\n"))
    assert doc["b"] == {"x": 3, "y": 2}


def test_python_tags_are_still_refused(write, tmp_path):
    flag = tmp_path / "ran"
    path = write("evil.yaml", f"name: t\nmaps: !!python/object/apply:os.system "
                 f"['touch {flag}']\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_ifs(path)
    assert not flag.exists()


# --- numbers: exponents, overflow along the whole chain ---------------------------------------

@pytest.mark.parametrize("text, value", [("1e5", 1e5), ("-2E-3", -2e-3), ("+3e2", 300.0),
                                         ("1.5e3", 1500.0), (".5e1", 5.0), ("2e+2", 200.0)])
def test_exponent_forms_without_a_dot_are_numbers(write, text, value):
    doc = load_yaml(write("n.yaml", f"x: {text}\n"))
    assert isinstance(doc["x"], float) and doc["x"] == value
    path = write("t.yaml", f"name: t\nmaps:\n  - [0.5, 0, 0, 0.5, {text}, 0]\n")
    assert load_ifs(path).translation[0, 0] == value


@pytest.mark.parametrize("text, shown", [("1e150", "1e+150"), ("1.0e+150", "1e+150"),
                                         ("1.0e+308", "1e+308"), ("-1e7", "-10000000.0"),
                                         ("12345678901234567890123", "12345678901234567890123")])
def test_translations_that_would_overflow_are_refused_with_the_bound(write, text, shown):
    path = write("big.yaml", f"name: t\nmaps:\n  - [0.5, 0, 0, 0.5, 0, 0]\n"
                 f"  - [0.5, 0, 0, 0.5, {text}, 0]\n")
    message = (re.escape(f"{path}: maps[1][4]: must be a number with |x| <= 1e+06, got {shown}")
               + "$")
    with pytest.raises(InputError, match=message):
        load_ifs(path)
    mapping = write("big3.yaml", "name: t\nmaps:\n  - {linear: [[0.5, 0], [0, 0.5]], "
                    f"translation: [{text}, 0]}}\n")
    with pytest.raises(InputError, match=r"maps\[0\]\.translation\[0\]: must be a number with "
                                         r"\|x\| <= 1e\+06"):
        load_ifs(mapping)
    assert "1e+06" in one_line(run_pipeline("inspect", path))


def test_linear_entries_and_weights_are_bounded_too(write):
    path = write("l.yaml", "name: t\nmaps:\n  - [1e300, 0, 0, 0.5, 0, 0]\n")
    with pytest.raises(InputError, match=r"maps\[0\]\[0\]: must be a number with"):
        load_ifs(path)
    path = write("w.yaml", GOOD_IFS + "weights: [1.0e+308, 1.0e+308]\n")
    with pytest.raises(InputError, match=r"weights\[0\]: must be a number with"):
        load_ifs(path)


def test_an_attractor_far_from_the_origin_is_refused_with_the_bound(write):
    # |t| = 1e4 is allowed, but with s = 0.995 the attractor reaches 2e6 from the origin.
    path = write("far.yaml", "name: t\nmaps:\n  - [0.995, 0, 0, 0.995, 10000, 0]\n"
                 "  - [0.5, 0, 0, 0.5, 0, 0]\n")
    with pytest.raises(InputError, match=r"maps: the attractor must lie within 1e\+06 of the "
                                         r"origin.*got 2e\+06"):
        load_ifs(path)


def test_the_largest_accepted_values_stay_finite_through_the_chain(write):
    """Ends at the bound: every frame's points, box, framing and scene text are finite."""
    from pipeline.maths.ifs import attractor_bbox, chaos_game
    from pipeline.maths.morph import build_morph
    from pipeline.scene.framing import scene_bounds
    from pipeline.scene.pov import frame_pov
    t = 0.3 * MAX_COORDINATE
    far = load_ifs(write("far.yaml", f"name: far\nmaps:\n  - [0.5, 0, 0, 0.5, {t}, {-t}]\n"
                          f"  - [0.5, 0, 0, 0.5, {-t}, {t}]\n  - [0.0, 0.5, -0.5, 0, 0, {t}]\n"))
    family = build_morph(load_ifs(SIERPINSKI), far, name="m")
    boxes = []
    for u, v in ((0, 0), (0.3, 0.7), (0.5, 0.5), (1, 1)):
        ifs = family.at(u, v, name="f")
        points, _ = chaos_game(ifs, 5000, rng=np.random.default_rng(0))
        assert np.all(np.isfinite(points.astype(np.float32)))
        box = np.zeros((2, 3))
        box[:, :2] = attractor_bbox(ifs, n_points=5000)
        boxes.append(box)
    bounds = scene_bounds(np.array(boxes), 2, thickness=0.25)
    assert np.all(np.isfinite(bounds)) and np.abs(bounds).max() < 1e9
    pov = frame_pov(frame=0, frames=2, style="points", dimension=2, roles=np.ones(3),
                    bounds=bounds, frame_box=boxes[0], seed=0, point_radius=1.0,
                    data_file="d.inc")
    assert "inf" not in pov and "nan" not in pov


# --- excerpts, system files ------------------------------------------------------------------

SECRET = "root:$6$SECRETHASHxyz:0:0:root:/root:/bin/bash"


def test_error_excerpts_are_short(write):
    path = write("long.yaml", config_text(name="n " * 2500))
    with pytest.raises(InputError) as info:
        load_config(path)
    got = str(info.value).split(", got ", 1)[1]
    assert len(got) <= EXCERPT_CHARS and got.endswith("...")
    path = write("long2.yaml", "name: t\nmaps:\n  - [" + ", ".join(["0.1"] * 5000) + "]\n")
    with pytest.raises(InputError) as info:
        load_ifs(path)
    assert len(str(info.value).split(", got ", 1)[1]) <= EXCERPT_CHARS


@pytest.mark.parametrize("text", [
    SECRET + "\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n",      # a string
    f"{SECRET}::\n" + "bin:*:20228:0:99999:7:::\n",                         # shadow: a mapping
    f"'{SECRET}': 1\nother: 2\n",
    f"- {SECRET}\n",
    f"{SECRET}: [1, 2]\n",
])
def test_a_system_file_as_initial_is_never_quoted(write, capsys, text):
    from pipeline.cli import main
    system = write("passwd", text)
    config = write("c.yaml", config_text(initial=str(system)))
    for argv in (["check", config], ["inspect", system], ["check", system]):
        status = main([str(arg) for arg in argv])
        err = capsys.readouterr().err
        assert status == 2 and len(err.splitlines()) == 1, err
        line = err.replace(str(system), "FILE").replace(str(config), "FILE")
        assert "SECRET" not in line and "root" not in line and "daemon" not in line, line


def test_the_real_password_file_is_not_quoted(write):
    passwd = "/etc/passwd"
    if not os.path.isfile(passwd):
        pytest.skip("no /etc/passwd here")
    with open(passwd, encoding="utf-8", errors="replace") as stream:
        first = stream.readline().strip()
    config = write("c.yaml", config_text(initial=passwd))
    line = one_line(run_pipeline("check", config)).replace(str(config), "FILE")
    assert first not in line and first.split(":")[0] not in line, line
    assert "got a string" in line or "got a mapping" in line, line


def test_a_key_that_is_not_a_plain_name_is_not_quoted(write):
    path = write("c.yaml", config_text() + f"'{SECRET}': 1\n")
    with pytest.raises(InputError, match=r"unknown key \(not a plain name\)") as info:
        load_config(path)
    assert "SECRET" not in str(info.value)
    escape = write("e.yaml", config_text() + 'render: {"\\e[31mred": 1}\n')
    line = one_line(run_pipeline("check", escape))
    assert "\x1b" not in line


# --- files that are not regular files --------------------------------------------------------

def test_devices_fifos_and_folders_are_refused_without_reading(write, tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    for target in (fifo, "/dev/zero", folder):
        if not os.path.exists(target):
            continue
        started = time.perf_counter()
        with pytest.raises(InputError, match="is not a regular file"):
            load_ifs(target)
        assert time.perf_counter() - started < 1
    result = run_pipeline("inspect", fifo)
    assert "is not a regular file" in one_line(result)
    result = run_pipeline("inspect", "/dev/zero")
    assert "is not a regular file" in one_line(result)
    config = write("c.yaml", config_text(initial=str(fifo)))
    assert "is not a regular file" in one_line(run_pipeline("check", config))
    assert "is not a regular file" in one_line(run_pipeline("check", fifo))


def test_files_over_the_size_limit_are_refused(write):
    path = write("big.yaml", GOOD_IFS + "#" * MAX_FILE_BYTES + "\n")
    with pytest.raises(InputError, match=r"is larger than 1048576 bytes \(1 MiB\)"):
        load_ifs(path)
    at_limit = write("ok.yaml", GOOD_IFS + "#" * (MAX_FILE_BYTES - len(GOOD_IFS) - 1) + "\n")
    assert at_limit.stat().st_size == MAX_FILE_BYTES
    assert load_ifs(at_limit).n_maps == 2


def test_odd_ifs_paths_in_a_config_are_one_line(write):
    for value in ("", ".", "a" * 5000, "a\x00b", "/" + "b/" * 3000, "~"):
        path = write("c.yaml", config_text(initial=value))
        with pytest.raises(InputError) as info:
            load_config(path)
        assert len(str(info.value)) < 300


# --- --frames and --shard --------------------------------------------------------------------

@pytest.mark.parametrize("flag, value, message", [
    ("--frames", "", r"--frames: must look like A-B"),
    ("--frames", ",", r"--frames: must look like A-B"),
    ("--shard", "", r"--shard: must be I/N"),
    ("--frames", "5-2", r"--frames: in 5-2, A must be <= B"),
])
def test_empty_and_reversed_frame_ranges_are_refused(tmp_path, flag, value, message):
    output = tmp_path / "out"
    result = run_pipeline("render", "dragon-sierpinski", flag, value, "--output", output)
    assert re.search(message, one_line(result)), result.stderr
    assert not output.exists() or not any(output.rglob("*")), "nothing may be rendered"


def test_frame_range_and_shard_parsing():
    with pytest.raises(ValueError, match="A must be <= B"):
        parse_frame_range("5-2", 10)
    with pytest.raises(ValueError, match="is outside 0-9"):
        parse_frame_range("5-12", 10)
    for text in ("", " ", ",", "²", "1-²", "9" * 5000):
        with pytest.raises(ValueError, match="--frames: must look like"):
            parse_frame_range(text, 10)
    for text in ("", "/", "1/1", "²/3", "0/" + "9" * 5000, "-1/2"):
        with pytest.raises(ValueError, match="--shard: must be I/N"):
            parse_shard(text)
    assert parse_frame_range("0-2,5", 10) == [0, 1, 2, 5] and parse_shard("1/3") == (1, 3)


def test_inspect_json_still_works_on_a_small_file(write):
    result = run_pipeline("inspect", write("ok.yaml", GOOD_IFS), "--json")
    assert result.returncode == 0 and json.loads(result.stdout)["maps"] == 2
