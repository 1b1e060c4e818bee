"""Every accepted input completes within a stated memory bound: the largest map count."""

import platform
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pipeline.formats.ifs_file import MAX_MAPS

# What one process may hold for the largest accepted IFS; `make bench` reports the whole
# movie's peak for it.
MEMORY_BOUND_MB = 300


_GRID_MORPH = """
    import math
    import numpy as np
    from pipeline.engine.allocator import keep_freed_memory
    keep_freed_memory()              # as the command line does
    from pipeline.maths.connectivity import connected_batch
    from pipeline.maths.ifs import IFS, default_weights
    from pipeline.maths.morph import build_morph
    n = {n}
    k = math.ceil(math.sqrt(n))
    angle = 0.3 * np.sin(np.arange(n))
    c, s = np.cos(angle) * 1.05 / k, np.sin(angle) * 1.05 / k
    linear = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    shift = np.stack([np.arange(n) % k, np.arange(n) // k], -1) / k
    a = IFS("a", linear, shift, default_weights(linear))
    b = IFS("b", linear * 0.9, shift * 0.97, default_weights(linear))
    family = build_morph(a, b)
    u = np.tile([0.0, 1.0], {batch} // 2)
    verdict = connected_batch(family.linear(u), family.translation(u[::-1]))
    # VmHWM, not ru_maxrss: on Linux a child keeps its parent's high-water mark.
    peak = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
    print(verdict.tolist(), int(peak.split()[1]) // 1024)
"""


def _grid_morph_peak(batch: int) -> tuple[list[bool], int]:
    """A grid of MAX_MAPS small squares, morphed into a slightly shrunk copy: the map pairing
    (an assignment over MAX_MAPS^2 costs) and certified connectedness of ``batch`` IFS of the
    family, in a fresh process.  Returns the verdicts and the process's peak in MB."""
    code = textwrap.dedent(_GRID_MORPH).format(n=MAX_MAPS, batch=batch)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=300, check=True)
    verdict, peak_mb = result.stdout.rsplit("]", 1)
    return [word.strip() == "True" for word in verdict.strip("[").split(",")], int(peak_mb)


def test_the_largest_accepted_map_count_stays_within_the_memory_bound():
    verdict, peak_mb = _grid_morph_peak(4)
    assert any(verdict)
    assert peak_mb < MEMORY_BOUND_MB, f"peak {peak_mb} MB"


def test_a_larger_batch_of_many_maps_needs_no_more_memory():
    # A correspondence search scores whole coarse grids of such IFS at once: the chunks keep
    # the first round's children within the bound, so the same two IFS five times over cost
    # what they cost once.  (With chunks sized by candidate pairs alone, five times over
    # peaked about 100 MB higher.)
    _, small = _grid_morph_peak(2)
    verdict, large = _grid_morph_peak(10)
    assert any(verdict)
    assert large < small + 40, f"10 IFS peaked at {large} MB, 2 at {small} MB"


_REUSE = """
    import resource, sys
    import numpy as np
    from pipeline.engine.allocator import keep_freed_memory
    kept = keep_freed_memory() if sys.argv[1] == "keep" else None
    def step():                      # six arrays of 4 MB alive at once, then freed
        arrays = [np.ones(1 << 19) for _ in range(6)]
        return sum(float(a.sum()) for a in arrays)
    step()                           # the heap grows once
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(10):
        step()
    print(kept, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _page_faults(mode: str) -> tuple[str, int]:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(_REUSE), mode],
                            capture_output=True, text=True, timeout=60, check=True)
    kept, faults = result.stdout.split()
    return kept, int(faults)


def _huge_pages_always() -> bool:
    try:
        return "[always]" in Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text()
    except OSError:
        return False


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_freed_arrays_are_reused_without_faulting_their_pages_in_again():
    # 60 arrays of 4 MB (1,024 pages each): memory given back to the kernel faults every
    # page in again, kept memory none of them.
    kept, faults = _page_faults("keep")
    assert kept == "True"
    assert faults < 1000, faults
    if not _huge_pages_always():        # with huge pages everywhere the default faults little
        assert _page_faults("default")[1] > 10 * 1024   # what the default costs
