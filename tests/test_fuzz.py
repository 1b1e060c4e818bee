"""Property-based fuzzing of ``check`` (issue 10): random and mutated configs and IFS files.

Documents are written as YAML text by a small emitter, so that raw tokens which PyYAML reads in
its own ways (``1e150``, ``.nan``, ``0x1F``, ``2001-02-30``, ``!!python/...``, anchors and
aliases) reach the loader as they are; the text is then sometimes mutated (cut, spliced,
lines repeated).  Every outcome of ``check`` must be exit 0 (nothing on stderr) or exit 2 with
exactly one line on stderr: never a traceback, another status, a hang, or a file written.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
from datetime import timedelta
from pathlib import Path

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pipeline.cli import main

from .conftest import REPO

PER_RUN_S = 10      # a check that takes longer than this counts as a hang


class Raw(str):
    """A YAML token written as it is (unquoted): ``1e150``, ``*a``, ``!!binary x``."""


def emit(value: object) -> str:
    """Flow-style YAML text for ``value`` (JSON for plain scalars, which is YAML)."""
    if isinstance(value, Raw):
        return str(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{emit(k)}: {emit(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(emit(v) for v in value) + "]"
    return json.dumps(value, ensure_ascii=False)


def bomb(levels: int, width: int) -> Raw:
    rows = [f"&b0 [" + ", ".join(['"lol"'] * width) + "]"]
    rows += [f"&b{k} [" + ", ".join([f"*b{k - 1}"] * width) + "]" for k in range(1, levels)]
    return Raw("[" + ", ".join(rows) + "]")


def nest(depth: int, kind: str) -> Raw:
    if kind == "list":
        return Raw("[" * depth + "1" + "]" * depth)
    return Raw("{a: " * depth + "1" + "}" * depth)


TOKENS = [
    "1e150", "1.0e+150", "1.0e+308", "-1e400", "1e-400", "1e5", "-2E-3", ".5e1", "1e", "e5",
    ".nan", ".NaN", ".inf", "-.inf", "+.inf", "nan", "inf", "NaN", "Infinity", "0x1F", "0o17",
    "0b101", "017", "1_000", "1:30", "190:20:30", "2001-12-14", "2001-02-30",
    "2001-12-14t21:59:43.10-05:00", "~", "null", "yes", "no", "on", "off", "Y", "true",
    "'quoted'", '"dq"', "-", ".", "0", "-0", "0.0", "4" * 60, "9" * 400, "-" + "7" * 30,
    "!!binary aGVsbG8=", "!!binary ???", "!!float 1e999", "!!int 0x_", "!!str 3",
    "!!timestamp 2001-02-30", "!!python/object/apply:os.system ['echo hacked']",
    "!!python/name:os.system", "!custom tag", "!!set {a, b}", "!!omap [a: 1]",
    "!!pairs [a: 1]", "&x 1", "*x", "*undefined", "? complex", "|", ">", "'\\x00'",
    '"\\x00"', '"\\e[31m"', '"\\u2028"', '"\\t"', "[", "]", "{", "}", "&a [*a]",
]
tokens = st.sampled_from(TOKENS).map(Raw)
small_numbers = st.floats(-1, 1, allow_nan=False)
coordinates = st.floats(-10, 10, allow_nan=False)
plain = st.one_of(
    st.none(), st.booleans(), st.integers(-10**25, 10**25), st.floats(),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=20),     # unicode, controls too
    st.text(alphabet=st.characters(categories=["L", "N", "P", "Zs"]), max_size=12),
)
scalars = st.one_of(plain, tokens, small_numbers, coordinates)
bombs = st.builds(bomb, st.integers(2, 9), st.integers(2, 9))
nests = st.builds(nest, st.sampled_from([5, 40, 5000]), st.sampled_from(["list", "map"]))


@st.composite
def values(draw, depth: int = 1):
    """Any value: mostly scalars and tokens, then lists and mappings (unicode keys), and now
    and then an alias bomb or a deep nest."""
    kind = draw(st.integers(0, 19))     # (Hypothesis favours small draws: rare ones are high)
    if kind == 19:
        return draw(st.one_of(bombs, nests))
    if depth == 0 or kind < 12:
        return draw(scalars)
    if kind < 15:
        return draw(st.lists(values(depth - 1), max_size=4))
    return draw(st.dictionaries(st.one_of(st.text(max_size=10), tokens, plain),
                                values(depth - 1), max_size=3))


# A well-formed 2-D row (entries <= 0.7, a contraction more often than not).
good_rows = st.tuples(st.lists(small_numbers, min_size=4, max_size=4),
                      st.lists(coordinates, min_size=2, max_size=2)).map(
    lambda parts: [x * 0.7 for x in parts[0]] + parts[1])


def maps(dimension: int):
    """A well-formed row, a row of anything, or a {linear, translation} of ``dimension``."""
    row = st.lists(st.one_of(small_numbers, coordinates, scalars), min_size=5, max_size=7)
    entries = st.one_of(small_numbers.map(lambda x: x / dimension), scalars)
    square = st.lists(st.lists(entries, min_size=dimension, max_size=dimension),
                      min_size=dimension, max_size=dimension)
    mapping = st.fixed_dictionaries(
        {"linear": square,
         "translation": st.lists(st.one_of(coordinates, coordinates, scalars),
                                 min_size=dimension, max_size=dimension)})
    return st.one_of(good_rows, row, mapping) if dimension == 2 else mapping


@st.composite
def ifs_documents(draw) -> dict:
    dimension = draw(st.sampled_from([1, 2, 2, 2, 3]))
    doc: dict = {}
    if draw(st.booleans()):
        doc["name"] = draw(st.one_of(st.sampled_from(["a", "tree-2", "x.y"]), scalars))
    kind = draw(st.integers(0, 9))
    if kind < 5:
        doc["maps"] = draw(st.lists(good_rows, min_size=1, max_size=4))
    elif kind < 9:
        doc["maps"] = draw(st.lists(maps(dimension), min_size=1, max_size=5))
    else:
        doc["maps"] = draw(values())
    if draw(st.integers(0, 3)) == 3:
        doc["weights"] = draw(st.one_of(
            st.lists(st.one_of(st.floats(0, 5), st.floats(0, 5), scalars),
                     min_size=len(doc["maps"]) if isinstance(doc["maps"], list) else 0,
                     max_size=6), values()))
    if draw(st.integers(0, 3)) == 3:
        doc[draw(st.one_of(st.sampled_from(["source", "description", "colour"]),
                           st.text(max_size=8)))] = draw(values())
    return doc


CONFIG_KEYS = [
    "name", "description", "correspondence", "extra_turns", "frames", "fps", "seed", "style",
    "points", "points.count", "locus", "locus.resolution", "locus.tolerance", "path",
    "path.mode", "path.ease", "scene", "scene.point_radius", "scene.cloud_thickness",
    "scene.cloud_media", "render", "render.width", "render.height", "render.quality",
    "render.antialias", "render.threads", "render.workers", "render.retries", "render.timeout",
    "render.executor", "render.address", "cluster", "cluster.queue", "cluster.memory",
    "cluster.walltime", "cluster.jobs", "movie", "movie.crf", "movie.contact_columns",
    "movie.contact_frames", "rendr", "ñame", "初期", "",
]
# Values each key may well hold (so that a good share of the examples pass).
GOOD_VALUES = {
    "name": ["fuzz-2", "a_b"], "description": ["a morph", None], "correspondence": ["auto"],
    "extra_turns": [0, 1, -2], "frames": [2, 24], "fps": [1, 30], "seed": [0, 7],
    "style": ["cloud", "tree", "points"], "points": [{}, {"count": 500}],
    "points.count": [100, 5000], "locus": [{"resolution": 8}], "locus.resolution": [4, 16],
    "locus.tolerance": [0.01, 0.05], "path": [{"mode": "diagonal"}],
    "path.mode": ["connected", "diagonal"], "path.ease": [True, False], "scene": [{}],
    "scene.point_radius": [0.5, 2], "scene.cloud_thickness": [0.1],
    "scene.cloud_media": ["lit", "scattering"], "render": [{"width": 320, "height": 180}],
    "render.width": [160, 320], "render.height": [90, 16], "render.quality": [0, 11],
    "render.antialias": [0, 0.3], "render.threads": [1, 4], "render.workers": [0, 2],
    "render.retries": [0, 20], "render.timeout": [1, 60.5], "render.executor": ["local"],
    "render.address": ["tcp://host:8786", None], "cluster": [{"jobs": 2}],
    "cluster.queue": ["gpu", None], "cluster.memory": ["4GB", "500MB"],
    "cluster.walltime": ["01:00:00"], "cluster.jobs": [1, 10], "movie": [{"crf": 20}],
    "movie.crf": [0, 51], "movie.contact_columns": [1, 6], "movie.contact_frames": [1, 24],
}

# initial/final: files written for the example, the library, and paths that are not IFS files.
GOOD_PATHS = ["ifs/a.yaml", "ifs/b.yaml", "ifs/sierpinski.yaml", "ifs/terdragon.yaml",
              "été/ü.yaml", "with space.yaml", "ifs/../ifs/a.yaml"]
ODD_PATHS = ["c.yaml", "fifo", "folder", "", ".", "..", "/", "~", "/dev/zero", "/dev/null",
             "/dev/urandom", "/etc/passwd", "nowhere.yaml", "a" * 300, "a/" * 2100, "a\x00b",
             "\n", "-", "ifs/a.yaml\n", "*" * 3, "ifs/sierpinski-tetrahedron.yaml"]


@st.composite
def configs(draw) -> dict:
    doc: dict = {"name": "fuzz"}
    for end in ("initial", "final"):
        choice = draw(st.integers(0, 19))
        if choice < 12:
            doc[end] = draw(st.sampled_from(GOOD_PATHS))
        elif choice < 15:
            doc[end] = draw(st.sampled_from(ODD_PATHS))
        elif choice < 19:
            doc[end] = draw(ifs_documents())
        else:
            doc[end] = draw(values())
    for _ in range(draw(st.integers(0, 3))):
        key = draw(st.sampled_from(CONFIG_KEYS))
        good = GOOD_VALUES.get(key)
        value = draw(st.sampled_from(good) if good and draw(st.booleans()) else values())
        section, _, leaf = key.partition(".")
        if leaf:
            part = doc.setdefault(section, {})
            if isinstance(part, dict):
                part[leaf] = value
        else:
            doc[key] = value
    if draw(st.integers(0, 19)) == 19:
        doc.pop(draw(st.sampled_from(["name", "initial", "final"])), None)
    return doc


# Mutation fuzzing: a valid IFS and config, with a few of their values replaced, removed or
# added (none, often: the valid ones must pass).
BASE_IFS = {"name": "a", "source": "test",
            "maps": [[0.5, 0, 0, 0.5, 0, 0], [0.5, 0, 0, 0.5, 0.5, 0],
                     {"linear": [[0.5, 0], [0, 0.5]], "translation": [0.25, 0.4]}],
            "weights": [1, 1, 1]}
BASE_CONFIG = {"name": "fuzz", "initial": "ifs/a.yaml", "final": "ifs/b.yaml",
               "correspondence": "auto", "frames": 24, "style": "tree",
               "locus": {"resolution": 16, "tolerance": 0.01},
               "render": {"width": 320, "height": 180, "workers": 1}}


def positions(doc, found=None) -> list:
    """Every (container, key) of a document, nested ones included."""
    found = [] if found is None else found
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for key, value in items:
        found.append((doc, key))
        if isinstance(value, (dict, list)) and value:
            positions(value, found)
    return found


def mutated(base: dict):
    @st.composite
    def strategy(draw) -> dict:
        doc = json.loads(json.dumps(base))
        for _ in range(draw(st.integers(0, 3))):
            container, key = draw(st.sampled_from(positions(doc)))
            operation = draw(st.integers(0, 3))
            if operation == 0 and key in ("initial", "final"):
                container[key] = draw(st.one_of(st.sampled_from(GOOD_PATHS + ODD_PATHS),
                                                mutated(BASE_IFS)))
            elif operation <= 1:
                container[key] = draw(values())
            elif operation == 2:
                del container[key]
                if not doc:
                    break
            elif isinstance(container, dict):
                container[draw(st.one_of(st.sampled_from(CONFIG_KEYS), st.text(max_size=8),
                                         tokens))] = draw(values())
            else:
                container.append(draw(values()))
        return doc
    return strategy()


SNIPPETS = ["&a ", "*a", "<<: *a\n", "? [a]\n: 1\n", "---\n", "...\n", "%YAML 1.1\n",
            "\t", "{", "}", "[", "]", ": ", "- ", "#", "'", '"', "\\", "!!python/tuple [1]",
            "\x00", "\ufeff", "\u2028", "\x85", "name: again\n", "&a [*a]", "\r\n"]


@st.composite
def texts(draw, documents) -> str:
    """YAML text of a document (flow or block style), sometimes mutated."""
    doc = draw(documents)
    if draw(st.booleans()):
        text = emit(doc) + "\n"
    else:
        text = "".join(f"{emit(k)}: {emit(v)}\n" for k, v in doc.items()) \
            if isinstance(doc, dict) else emit(doc) + "\n"
    for _ in range(draw(st.integers(1, 2)) if draw(st.integers(0, 3)) == 3 else 0):
        at = draw(st.integers(0, len(text)))
        what = draw(st.integers(0, 3))
        if what == 0:
            text = text[:at] + draw(st.sampled_from(SNIPPETS)) + text[at:]
        elif what == 1:
            text = text[:at]
        elif what == 2:
            lines = text.splitlines(keepends=True)
            if lines:
                k = draw(st.integers(0, len(lines) - 1))
                text = "".join(lines[:k + 1] + lines[k:])
        else:
            text = text[:at] + text[at + draw(st.integers(1, 20)):]
    return text


def snapshot(root: Path) -> dict:
    """Every entry under root: its type, size, mtime and (for files) a content digest."""
    seen = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            info = path.lstat()
            digest = ""
            if path.is_file() and not path.is_symlink():
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
            seen[str(path.relative_to(root))] = (info.st_mode, info.st_size,
                                                info.st_mtime_ns, digest)
    return seen


def write_case(root: Path, config: str, ifs_a: str, ifs_b: str) -> Path:
    (root / "ifs").mkdir()
    (root / "ifs" / "a.yaml").write_text(ifs_a, encoding="utf-8")
    (root / "ifs" / "b.yaml").write_text(ifs_b, encoding="utf-8")
    (root / "été").mkdir()
    (root / "été" / "ü.yaml").write_text(ifs_a, encoding="utf-8")
    (root / "with space.yaml").write_text(ifs_b, encoding="utf-8")
    (root / "folder").mkdir()
    os.mkfifo(root / "fifo")
    path = root / "c.yaml"
    path.write_text(config, encoding="utf-8")
    return path


class Hung(Exception):
    pass


def _alarm(signum, frame):
    raise Hung(f"check took more than {PER_RUN_S} s")


def check_in_process(config: Path, output: Path) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, PER_RUN_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                contextlib.chdir(config.parent):
            status = main(["check", str(config), "--output", str(output)])
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return status, out.getvalue(), err.getvalue()


def assert_clean_outcome(status: int, err: str) -> None:
    assert "Traceback" not in err, err
    assert status in (0, 2), (status, err)
    if status == 0:
        assert err == "", err
    else:
        assert err.endswith("\n") and err.count("\n") == 1 and len(err.splitlines()) == 1, err
        assert err.startswith("error: "), err


IFS_TEXTS = texts(st.one_of(mutated(BASE_IFS), ifs_documents()))
CASES = st.tuples(texts(st.one_of(mutated(BASE_CONFIG), configs())), IFS_TEXTS, IFS_TEXTS)
LIBRARY = REPO / "configs"

# Cases that the generated ones reach only now and then, always tried first: the valid pair,
# and one of each kind of input that once ended in a traceback, a hang or memory exhaustion.
GOOD_CONFIG = emit(BASE_CONFIG) + "\n"
GOOD_IFS = emit(BASE_IFS) + "\n"
ALWAYS = [
    (GOOD_CONFIG, GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG[:-2] + f", locus: {nest(5000, 'list')}}}\n", GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG, f"name: a\nmaps: {nest(5000, 'map')}\n", GOOD_IFS),
    (GOOD_CONFIG[:-2] + f", correspondence: {bomb(9, 9)}}}\n", GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG, f"name: a\nmaps: [[0.5, 0, 0, 0.5, 0, 0]]\nsource: {bomb(9, 9)}\n", GOOD_IFS),
    (GOOD_CONFIG, "name: a\nmaps: [[0.5, 0, 0, 0.5, 1.0e+308, 0], [0.5, 0, 0, 0.5, 0, 0]]\n",
     GOOD_IFS),
    (GOOD_CONFIG, "name: a\nmaps: [[0.5, 0, 0, 0.5, 1.0e+150, 0]]\n", GOOD_IFS),
    (GOOD_CONFIG, "name: a\nmaps: [{1: 2, a: 3}]\n", GOOD_IFS),
    (GOOD_CONFIG[:-2] + ", frames: 2001-02-30}\n", GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG[:-2] + f", seed: {'9' * 5000}}}\n", GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG.replace("ifs/a.yaml", "fifo"), GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG.replace("ifs/a.yaml", "/dev/zero"), GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG.replace("ifs/a.yaml", "a/" * 2100), GOOD_IFS, GOOD_IFS),
    (GOOD_CONFIG + "name: again\n", GOOD_IFS, GOOD_IFS),
]


def always(test):
    for case in reversed(ALWAYS):
        test = example(case)(test)
    return test


@settings(max_examples=200, derandomize=True, database=None, deadline=timedelta(seconds=5),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.filter_too_much])
@always
@given(CASES)
def test_check_on_fuzzed_configs_is_ok_or_one_line(case):
    config_text, ifs_a, ifs_b = case
    library_before = snapshot(LIBRARY)
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        config = write_case(root, config_text, ifs_a, ifs_b)
        output = root / "output"
        before = snapshot(root)
        status, _, err = check_in_process(config, output)
        assert_clean_outcome(status, err)
        assert snapshot(root) == before, "check wrote or changed a file"
        assert not output.exists()
    assert snapshot(LIBRARY) == library_before


@settings(max_examples=8, derandomize=True, database=None, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@example(ALWAYS[1])
@example(ALWAYS[5])
@example(ALWAYS[11])
@given(CASES)
def test_check_on_fuzzed_configs_end_to_end(case):
    """The same in a real process: no traceback reaches the user, whatever the input."""
    config_text, ifs_a, ifs_b = case
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        config = write_case(root, config_text, ifs_a, ifs_b)
        output = root / "output"
        before = snapshot(root)
        result = subprocess.run([sys.executable, "-m", "pipeline", "check", str(config),
                                 "--output", str(output)], cwd=root, capture_output=True,
                                text=True, timeout=60,
                                env={**os.environ, "PYTHONPATH": str(REPO)})
        assert_clean_outcome(result.returncode, result.stderr)
        assert snapshot(root) == before and not output.exists()
