import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.maths.ifs import IFS, default_weights

REPO = Path(__file__).resolve().parent.parent

# The tests run `make` as a person does, not as a sub-make of `make test`: an inherited
# jobserver would add its own warnings to what they read.
for _variable in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL"):
    os.environ.pop(_variable, None)


def make_ifs(rows, name="test") -> IFS:
    """An IFS from 2-D rows [a, b, c, d, e, f]."""
    rows = np.asarray(rows, dtype=float)
    linear = rows[:, :4].reshape(-1, 2, 2)
    return IFS(name=name, linear=linear, translation=rows[:, 4:].copy(),
               weights=default_weights(linear))


def run_pipeline(*args, cwd=REPO, check=False, env=None):
    """``python -m pipeline ARGS`` in a subprocess, as a user runs it."""
    result = subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], cwd=cwd,
                            capture_output=True, text=True, env={**os.environ, **(env or {})})
    if check and result.returncode != 0:
        raise AssertionError(f"pipeline {args} failed ({result.returncode}):\n{result.stderr}")
    return result


@pytest.fixture
def write(tmp_path):
    """Write a text file under tmp_path and return its path."""
    def _write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path
    return _write
