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


# The ways the compiled loops load (pipeline/maths/native.py): built ahead of time, or numba's
# JIT (PIPELINE_KERNELS=jit).  Tests of the loops play both.
KERNEL_KINDS = ("native", "jit")


def require_native_kernels():
    """The module of loops built ahead of time, built now if this checkout has none for its
    sources (``make setup`` builds it); skipped, with the reason, where it cannot be built."""
    from pipeline.maths import native
    module = native.load()
    if module is None:
        built = subprocess.run([sys.executable, "-m", "pipeline.maths.native_build"],
                               cwd=REPO, capture_output=True, text=True,
                               env={k: v for k, v in os.environ.items()
                                    if k != native.ENVIRONMENT})
        native._looked = False
        module = native.load()
        if module is None:
            pytest.skip("the loops could not be compiled ahead of time here: "
                        + (built.stderr.strip() or built.stdout.strip()))
    return module


def kernel_environment(kind: str) -> dict:
    """The environment of a child process whose loops load the ``kind`` way."""
    from pipeline.maths import native
    if kind == "native":
        require_native_kernels()
        return {k: v for k, v in os.environ.items() if k != native.ENVIRONMENT}
    return {**os.environ, native.ENVIRONMENT: "jit"}
