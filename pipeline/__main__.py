import os
import sys
import threading

from .cli import main

status = main()
# Once nothing but this thread is left, the interpreter's own teardown only frees memory, and
# with numba's kernels loaded that takes 0.15 to 0.25 s at the end of every film, after its last
# file is written.  Every file is written and closed by then (write_atomic), so the process
# ends at once.  With another thread or a child process still there (a Dask client's loop),
# the usual exit runs their clean-up.
try:
    sys.stdout.flush()
    sys.stderr.flush()
except (OSError, ValueError):    # a closed or broken pipe: the usual exit reports it
    sys.exit(status)
children = sys.modules.get("multiprocessing")
if threading.active_count() == 1 and not (children and children.active_children()):
    os._exit(status if isinstance(status, int) else 0)
sys.exit(status)
