"""Frames on a real Dask cluster on loopback, batch-array shards, locks and retries."""

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile

import numpy as np
import pytest

from pipeline.formats.config import load_config
from pipeline.formats.images import read_image
from pipeline.engine.runner import Pipeline
from pipeline.tools.dask import package_zip, ship_styles

from .conftest import REPO, run_pipeline
from .dask_local import local_dask_cluster, node_environment
from .slurm_local import SlurmDidNotStart, local_slurm, slurm_missing

pytestmark = pytest.mark.slow
CONFIG = REPO / "tests" / "configs" / "points-dragon.yaml"


@pytest.fixture
def node(tmp_path):
    """What a cluster's node has: the pinned packages, and nothing of the checkout."""
    node = node_environment(tmp_path / "node")
    probe = subprocess.run([node.python, "-c", "import pipeline"], cwd=node.folder, env=node.env,
                           capture_output=True, text=True)
    assert probe.returncode == 1 and "No module named 'pipeline'" in probe.stderr, probe.stderr
    assert "PYTHONPATH" not in node.env
    return node


@pytest.fixture
def dask_cluster(node):
    """A real scheduler and two single-threaded worker processes on 127.0.0.1, running as on
    a cluster's nodes: outside the checkout, unable to import this package."""
    with local_dask_cluster(2, node=node) as cluster:
        yield cluster


def frames_of(root):
    return {p.name: read_image(p) for p in sorted((root / "frames").glob("frame_*.png"))}


def assert_same_frames(local, other, count):
    a, b = frames_of(local), frames_of(other)
    assert list(a) == list(b) and len(a) == count
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def uploads(client):
    """The names of the package zips uploaded to the cluster's workers."""
    return {name for name in client.run_on_scheduler(lambda dask_scheduler:
                                                     list(dask_scheduler.worker_plugins))
            if name.startswith("pipeline-")}


@pytest.fixture(scope="module")
def local_frames(tmp_path_factory):
    """CONFIG's frames rendered by the local executor."""
    config = load_config(CONFIG)
    output = tmp_path_factory.mktemp("local")
    Pipeline(config, output, quiet=True).update("render", workers=2)
    return output / config.name


def test_dask_nodes_without_the_checkout_render_frames_identical_to_local(tmp_path,
                                                                           dask_cluster,
                                                                           local_frames):
    from dask.distributed import Client
    address, _ = dask_cluster
    result = run_pipeline("render", CONFIG, "--output", tmp_path / "dask", "--executor", "dask",
                          "--address", address, "--quiet")
    assert result.returncode == 0, result.stderr
    root = tmp_path / "dask" / "points-dragon"
    assert_same_frames(local_frames, root, 9)
    log = (root / "logs" / "frame_0003.log").read_text()
    assert f"host {socket.gethostname()}" in log and "seconds" in log
    # The styles were read from their copy beside the scenes, not from the checkout.
    link = next((root / "scenes").glob(".styles-*"))
    assert os.readlink(link).startswith(str(root / "scenes" / ".styles") + "/")
    with Client(address) as client:
        # The scheduler never imported the package; the workers run the zip the client uploaded.
        assert client.run_on_scheduler(lambda: [m for m in sys.modules if "pipeline" in m]) == []
        (uploaded,) = uploads(client)
        where = client.run(lambda: sys.modules["pipeline.tools.povray"].__file__)
    assert len(where) == 2 and all(f"/{uploaded}/" in path for path in where.values())


def test_a_worker_holding_other_code_renders_with_the_clients(tmp_path, dask_cluster,
                                                              local_frames):
    # A long-lived cluster whose workers imported an older version of the package: here one
    # whose render_frame fails every frame.
    from dask.distributed import Client
    from distributed.diagnostics.plugin import UploadFile
    address, _ = dask_cluster
    old = tmp_path / "old"
    shutil.copytree(REPO / "pipeline", old / "pipeline",
                    ignore=shutil.ignore_patterns("__pycache__"))
    with (old / "pipeline" / "tools" / "povray.py").open("a") as povray:
        povray.write("\n\ndef render_frame(job, **options):\n"
                     "    raise RenderError(job.frame, Path(job.pov), 'the old code ran')\n")
    archive = tmp_path / "pipeline-old.zip"
    with zipfile.ZipFile(archive, "w") as z:
        for path in sorted((old / "pipeline").rglob("*.py")):
            z.write(path, path.relative_to(old).as_posix())
    with Client(address) as client:
        client.register_plugin(UploadFile(str(archive)), name=archive.name)
        loaded = client.run(lambda: __import__("pipeline.tools.dask") and
                            sys.modules["pipeline.tools.dask"].__file__)
        assert all("/pipeline-old.zip/" in path for path in loaded.values())
        result = run_pipeline("render", CONFIG, "--output", tmp_path / "dask", "--executor",
                              "dask", "--address", address, "--quiet")
        assert result.returncode == 0, result.stderr
        assert_same_frames(local_frames, tmp_path / "dask" / "points-dragon", 9)
        (uploaded,) = uploads(client) - {archive.name}
        loaded = client.run(lambda: sys.modules["pipeline.tools.povray"].__file__)
    assert all(f"/{uploaded}/" in path for path in loaded.values())


def test_the_shipped_code_and_styles_are_named_by_their_content(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    one, code = package_zip(tmp_path / "a")
    two, again = package_zip(tmp_path / "b")
    assert code == again and one.name == two.name == f"pipeline-{code}.zip"
    assert one.read_bytes() == two.read_bytes()
    names = zipfile.ZipFile(one).namelist()
    assert "pipeline/__init__.py" in names and "pipeline/tools/povray.py" in names
    assert not [n for n in names if "__pycache__" in n or not n.endswith(".py")]
    styles = tmp_path / "styles"
    styles.mkdir()
    (styles / "points.inc").write_text("// one\n")
    first = ship_styles(styles, tmp_path / "scenes")
    assert ship_styles(styles, tmp_path / "scenes") == first
    assert (first / "points.inc").read_text() == "// one\n"
    (styles / "points.inc").write_text("// two\n")
    second = ship_styles(styles, tmp_path / "scenes")
    assert second != first and (second / "points.inc").read_text() == "// two\n"
    assert sorted(p.name for p in (tmp_path / "scenes" / ".styles").iterdir()) == \
        sorted([first.name, second.name])              # no temporary folder left behind


def test_a_killed_worker_costs_no_frame(tmp_path, dask_cluster, write):
    address, workers = dask_cluster
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("many.yaml", text.replace("frames: 9", "frames: 24")
                   .replace("count: 6000", "count: 40000"))
    pipeline = Pipeline(load_config(config), tmp_path, quiet=True)
    pipeline.update("scenes")
    logs = tmp_path / "points-dragon" / "logs"
    outcome = {}

    def render():
        try:
            outcome["rendered"] = pipeline.update("render", executor="dask", address=address)
        except Exception as exc:  # reported below
            outcome["error"] = exc

    thread = threading.Thread(target=render)
    thread.start()
    deadline = time.time() + 120
    while not (logs.exists() and list(logs.glob("*.log"))) and time.time() < deadline:
        time.sleep(0.02)
    os.killpg(workers[0].pid, signal.SIGKILL)     # a worker dies in the middle of the run
    thread.join(300)
    assert "error" not in outcome, outcome.get("error")
    frames = sorted((tmp_path / "points-dragon" / "frames").glob("frame_*.png"))
    assert len(frames) == 24
    for png in frames:
        assert read_image(png).shape == (90, 160, 3)
    assert pipeline.update("render", executor="dask", address=address) == 0   # nothing left to do


def test_shards_in_separate_processes_cover_every_frame_once(tmp_path):
    run_pipeline("scenes", CONFIG, "--output", tmp_path, check=True)
    processes = [subprocess.Popen([sys.executable, "-m", "pipeline", "render", str(CONFIG),
                                   "--output", str(tmp_path), "--shard", f"{i}/3", "--quiet",
                                   "--workers", "1"], cwd=REPO, stderr=subprocess.PIPE,
                                  text=True) for i in range(3)]
    outputs = [p.communicate()[1] for p in processes]
    assert all(p.returncode == 0 for p in processes), outputs
    logs = sorted((tmp_path / "points-dragon" / "logs").glob("*.log"))
    assert [p.stem for p in logs] == [f"frame_{k:04d}" for k in range(9)]
    # each frame rendered exactly once: one attempt line per log, no frame twice
    for log in logs:
        assert log.read_text().count("attempt 1") == 1
    counts = [int(o.split("render: ")[1].split(" frames")[0]) for o in outputs]
    assert sorted(counts) == [3, 3, 3]


def test_concurrent_runs_of_one_config_compute_each_stage_once(tmp_path):
    processes = [subprocess.Popen([sys.executable, "-m", "pipeline", "scenes", str(CONFIG),
                                   "--output", str(tmp_path)], cwd=REPO, stderr=subprocess.PIPE,
                                  text=True) for _ in range(3)]
    outputs = [p.communicate()[1] for p in processes]
    assert all(p.returncode == 0 for p in processes), outputs
    assert sum(o.count("locus 16 x 16") for o in outputs) == 1
    assert sum(o.count("scenes: 9 frames") for o in outputs) == 1
    for pov in (tmp_path / "points-dragon" / "scenes").glob("*.pov"):
        assert pov.read_text().rstrip().endswith('#include "points.inc"')


def test_failing_frame_is_retried_then_reported(tmp_path, monkeypatch):
    # A POV-Ray that fails twice and then works: the retries absorb it.
    counter = tmp_path / "count"
    fake = tmp_path / "povray"
    fake.write_text(f"""#!/bin/bash
n=$(cat {counter} 2>/dev/null || echo 0); echo $((n+1)) > {counter}
if [ "$n" -lt 2 ]; then echo "Possible Parse Error: injected" >&2; exit 1; fi
exec /usr/bin/povray "$@"
""")
    fake.chmod(0o755)
    result = run_pipeline("render", CONFIG, "--output", tmp_path, "--frames", "0", "--quiet",
                          env={"POVRAY": str(fake)})
    assert result.returncode == 0, result.stderr
    assert "attempt 3" in (tmp_path / "points-dragon" / "logs" / "frame_0000.log").read_text()
    counter.write_text("-100")
    result = run_pipeline("render", CONFIG, "--output", tmp_path, "--frames", "1", "--quiet",
                          env={"POVRAY": str(fake)})
    assert result.returncode == 1
    assert "frame 1" in result.stderr and "injected" in result.stderr
    assert "frame_0001.log" in result.stderr
    assert not (tmp_path / "points-dragon" / "frames" / "frame_0001.png").exists()


def test_slurm_scripts_chain_prepare_array_and_movie(tmp_path):
    run_pipeline("slurm", CONFIG, "--output", tmp_path, check=True)
    folder = tmp_path / "points-dragon" / "slurm"
    frames = (folder / "frames.sbatch").read_text()
    assert "#SBATCH --array=0-3" in frames and '--shard "$SLURM_ARRAY_TASK_ID/4"' in frames
    submit = (folder / "submit.sh").read_text()
    assert "--dependency=afterok:$prepare frames.sbatch" in submit
    assert "--dependency=afterok:$frames movie.sbatch" in submit
    for name in ("prepare.sbatch", "frames.sbatch", "movie.sbatch", "submit.sh"):
        check = subprocess.run(["bash", "-n", str(folder / name)], capture_output=True)
        assert check.returncode == 0, (name, check.stderr)
    assert "pipeline scenes" in (folder / "prepare.sbatch").read_text()
    assert "pipeline movie" in (folder / "movie.sbatch").read_text()


@pytest.mark.skipif(slurm_missing() is not None, reason=f"no local SLURM: {slurm_missing()}")
def test_generated_jobs_run_on_a_real_single_node_slurm(tmp_path):
    out = tmp_path / "out"
    with contextlib.ExitStack() as stack:
        try:
            env = stack.enter_context(local_slurm(tmp_path / "slurm"))
        except SlurmDidNotStart as exc:
            pytest.skip(f"a local SLURM could not be started on this machine: {exc}")
        result = subprocess.run(["make", "slurm", f"CONFIG={CONFIG}", f"OUTPUT={out}", "SUBMIT=1"],
                                cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "submitted: prepare" in result.stdout
        movie = out / "points-dragon" / "points-dragon.mp4"
        deadline = time.time() + 300
        while time.time() < deadline:
            queue = subprocess.run(["squeue", "-h"], env=env, capture_output=True, text=True)
            if movie.exists() and not queue.stdout.strip():
                break
            time.sleep(1)
        folder = out / "points-dragon" / "slurm"
        outputs = sorted(p.name for p in folder.glob("*.out"))
        assert movie.is_file(), (outputs, [p.read_text()[-500:] for p in folder.glob("*.out")])
    frames = sorted((out / "points-dragon" / "frames").glob("frame_*.png"))
    assert len(frames) == 9
    assert len([n for n in outputs if n.startswith("frames-")]) == 4     # one per array task
    assert any(n.startswith("prepare-") for n in outputs)
    assert any(n.startswith("movie-") for n in outputs)
    # The array rendered every frame (the movie job found nothing left to render).
    movie_log = next(folder.glob("movie-*.out")).read_text()
    assert "render:" not in movie_log


@pytest.mark.skipif(slurm_missing() is not None, reason=f"no local SLURM: {slurm_missing()}")
def test_slurm_cluster_workers_without_the_checkout_render_frames_identical_to_local(
        tmp_path, node, write, local_frames):
    # No render.address: dask-jobqueue's SLURMCluster runs the scheduler in the submitting
    # process and submits its workers as SLURM jobs, which run the node's python.
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("on-slurm.yaml", text.replace("render: {", "render: {executor: dask, ")
                   + "cluster: {cores: 1, memory: 1GB, jobs: 2, walltime: '00:10:00'}\n")
    logs = node.folder / "dask-logs"
    with contextlib.ExitStack() as stack:
        try:
            slurm = stack.enter_context(local_slurm(tmp_path / "slurm"))
        except SlurmDidNotStart as exc:
            pytest.skip(f"a local SLURM could not be started on this machine: {exc}")
        # What a site sets in dask-jobqueue's configuration: the nodes' python, the
        # scheduler's host (loopback here), where the jobs' logs go.
        env = {**node.env, "SLURM_CONF": slurm["SLURM_CONF"],
               "DASK_JOBQUEUE__SLURM__PYTHON": str(node.python),
               "DASK_JOBQUEUE__SLURM__SCHEDULER_OPTIONS": "{'host': '127.0.0.1'}",
               "DASK_JOBQUEUE__SLURM__LOG_DIRECTORY": str(logs)}
        # The jobs start in the folder they are submitted from: the node's, not the checkout.
        result = subprocess.run([sys.executable, "-m", "pipeline", "render", str(config),
                                 "--output", str(tmp_path / "out")], cwd=node.folder, env=env,
                                capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "(dask on SLURM)" in result.stderr
    assert_same_frames(local_frames, tmp_path / "out" / "points-dragon", 9)
    jobs = sorted(logs.glob("dask-worker-*.err"))
    assert len(jobs) == 2, result.stderr                # one worker per SLURM job
    for job in jobs:
        text = job.read_text()
        assert "Registered to:      tcp://127.0.0.1:" in text, text[-2000:]
        assert "Starting Worker plugin pipeline-" in text, text[-2000:]


@contextlib.contextmanager
def silent_server():
    """A port on loopback that accepts connections and never answers."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    held = []
    stop = threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                pass
    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        server.close()


def test_a_scheduler_that_never_answers_fails_within_the_connect_timeout(tmp_path, write):
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("silent.yaml", text + "cluster: {connect_timeout: 2}\n")
    with silent_server() as address:
        started = time.time()
        result = run_pipeline("render", config, "--output", tmp_path, "--address", address,
                              "--quiet")
        seconds = time.time() - started
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert [line for line in result.stderr.splitlines() if "error" in line] == \
        result.stderr.splitlines()[-1:]                # one line, after the stages' reports
    assert f"Dask scheduler {address} cannot be reached: no answer within 2 s" in result.stderr
    assert seconds < 20                                # the stages before, then 2 s


def test_dask_without_an_address_needs_slurm_and_says_so(tmp_path, write):
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("slurmless.yaml", text.replace("render: {", "render: {executor: dask, "))
    empty = tmp_path / "bin"
    empty.mkdir()                                      # a PATH on which sbatch is not found
    result = run_pipeline("render", config, "--output", tmp_path / "out", "--quiet",
                          env={"PATH": str(empty)})
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert [line for line in result.stderr.splitlines() if "error" in line] == \
        result.stderr.splitlines()[-1:]
    assert "sbatch is not found" in result.stderr and "render.address" in result.stderr


def test_make_honours_the_configs_dask_executor(tmp_path, dask_cluster, write):
    address, _ = dask_cluster
    text = CONFIG.read_text().replace("../../configs/", str(REPO / "configs") + "/")
    config = write("on-dask.yaml", text.replace(
        "render: {", f"render: {{executor: dask, address: '{address}', "))
    result = subprocess.run(["make", "movie", f"CONFIG={config}", f"OUTPUT={tmp_path / 'out'}"],
                            cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert f"(dask at {address})" in result.stderr
    assert "render-frame" not in result.stdout         # no frame group rendered here
    assert len(list((tmp_path / "out" / "points-dragon" / "frames").glob("frame_*.png"))) == 9


def test_a_worker_without_the_uploaded_code_names_what_is_missing(tmp_path):
    # This process runs the checkout's code, and no pipeline-missing.zip is on its sys.path.
    from pipeline.tools.dask import render_frame_task
    fields = {"frame": 4, "pov": str(tmp_path / "frame_0004.pov")}
    result = render_frame_task(fields, 1, 0, 10.0, "missing")
    assert result["status"] == "failed" and result["frame"] == 4
    pov, tail, log = result["error"]
    assert pov == fields["pov"] and log is None
    assert tail == ("the code the client uploaded cannot be imported on this worker: "
                    "pipeline-missing.zip is not on this worker's sys.path")
