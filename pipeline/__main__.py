import atexit
import os
import sys
import threading

from .cli import main

try:
    status = main()
except BrokenPipeError:
    # The reader went away (`python -m pipeline stages | head`): nothing more can be said to it;
    # stdout goes to /dev/null so that the exit's own flush does not fail again.
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    sys.exit(1)
# Once nothing but this thread is left, the interpreter's own teardown only frees memory, and
# with numba's kernels loaded that takes 0.15 to 0.25 s at the end of every film, after its last
# file is written.  Every file is written and closed by then (write_atomic), so the process
# ends at once, after the exit handlers that libraries registered (temporary folders).  With
# another thread or a child process still there (a Dask client's loop), under a tracer or a
# profiler, or with a status that is not a number, the usual exit runs instead.
children = sys.modules.get("multiprocessing")
if (threading.active_count() == 1 and not (children and children.active_children())
        and sys.gettrace() is None and sys.getprofile() is None
        and (status is None or isinstance(status, int))):
    atexit._run_exitfuncs()
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:      # None: the descriptor was closed when Python started
                stream.flush()
    except (OSError, ValueError):       # a closed or broken pipe: the usual exit reports it
        sys.exit(status)
    os._exit(0 if status is None else int(status) & 0xFF)
sys.exit(status)
