import json

import numpy as np
import yaml

from pipeline.formats.ifs_file import load_ifs

from .conftest import REPO, run_pipeline


def test_morph_at_prints_an_ifs_that_inspect_reads_back(tmp_path):
    result = run_pipeline("morph", "dragon-sierpinski", "--at", "0.25", "0.75")
    assert result.returncode == 0, result.stderr
    path = tmp_path / "t.yaml"
    path.write_text(result.stdout)
    ifs = load_ifs(path)
    assert ifs.n_maps == 3
    inspected = run_pipeline("inspect", path, "--json")
    assert inspected.returncode == 0, inspected.stderr
    assert json.loads(inspected.stdout)["maps"] == 3


def test_morph_ends_are_the_config_ifs(tmp_path):
    final = load_ifs(REPO / "configs/ifs/sierpinski.yaml")
    doc = yaml.safe_load(run_pipeline("morph", "dragon-sierpinski", "--at", "1", "1",
                                      check=True).stdout)
    rows = np.array(doc["maps"])
    expected = np.concatenate([final.linear.reshape(-1, 4), final.translation], axis=1)
    # same maps, possibly in the family's order
    for row in rows:
        assert np.min(np.abs(expected - row).max(axis=1)) <= 1e-12


def test_morph_rejects_out_of_range():
    result = run_pipeline("morph", "dragon-sierpinski", "--at", "1.5", "0")
    assert result.returncode == 2 and "must be between 0 and 1" in result.stderr


def test_unknown_config_is_one_line():
    result = run_pipeline("check", "no-such-config")
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "config not found" in result.stderr


def test_inspect_text_and_connectivity_fields():
    result = run_pipeline("inspect", REPO / "configs/ifs/cantor-dust.yaml", "--json", check=True)
    report = json.loads(result.stdout)
    assert report["connected"] is False and report["tolerance"] <= 1 / 200
    text = run_pipeline("inspect", REPO / "configs/ifs/sierpinski.yaml", check=True).stdout
    assert "3 maps" in text and "connected    yes" in text


def test_command_line_values_are_checked(tmp_path, write):
    result = run_pipeline("inspect", REPO / "configs/ifs/sierpinski.yaml", "--seed", "-1")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    result = run_pipeline("inspect", REPO / "configs/ifs/sierpinski.yaml", "--png",
                          tmp_path / "preview.txt")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    for frames in ("3-", ",", "x"):
        result = run_pipeline("render", "dragon-sierpinski", "--frames", frames,
                              "--output", tmp_path)
        assert result.returncode == 2 and "--frames" in result.stderr, frames


def test_names_with_a_trailing_newline_are_refused(write):
    from pipeline.formats.config import load_config
    from pipeline.formats.errors import InputError
    import pytest
    path = write("c.yaml", f'name: "cloud\\n"\ninitial: {REPO}/configs/ifs/sierpinski.yaml\n'
                 f"final: {REPO}/configs/ifs/sierpinski.yaml\n")
    with pytest.raises(InputError, match="name: must be a plain identifier"):
        load_config(path)


def test_the_exit_keeps_the_status_and_the_output_and_is_quiet_when_the_reader_leaves():
    # The command's process ends at once once nothing else runs (pipeline/__main__.py): what
    # it printed must all arrive, with its status, and a reader that stops early (`| head`)
    # gets no traceback.
    import subprocess
    import sys
    listed = subprocess.run([sys.executable, "-m", "pipeline", "stages"], cwd=REPO,
                            capture_output=True, text=True)
    assert listed.returncode == 0 and listed.stdout.rstrip().endswith("compute_preview")
    assert len(listed.stdout.splitlines()) > 20
    closed = subprocess.run([sys.executable, "-m", "pipeline", "stages"], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert closed.returncode == 0 and closed.stderr == ""
    head = subprocess.run(f"{sys.executable} -m pipeline stages | head -1", shell=True,
                          cwd=REPO, capture_output=True, text=True)
    assert head.stdout.count("\n") == 1 and "Traceback" not in head.stderr, head.stderr
    no_stdout = subprocess.run(f"{sys.executable} -m pipeline stages >&-", shell=True,
                               cwd=REPO, capture_output=True, text=True)
    assert no_stdout.returncode == 0 and "Traceback" not in no_stdout.stderr, no_stdout.stderr
