"""Freed memory kept for reuse: the stages' numpy temporaries come from memory already mapped.

A stage makes many short-lived arrays of a few MB (a cloud frame's density is 3 MB a step).
glibc's malloc gives blocks that large their own mapping and unmaps them when freed, or trims
the heap when the top is free, so the next one is mapped again and each of its pages faults
and is zeroed by the kernel: half of a cloud frame's scene time was that (11 of 21 ms, 3,500
page faults).  Blocks up to 32 MB are taken from the heap instead, and the heap is trimmed only
when more than 64 MB at its top are free: each heap keeps at most that much it does not use
(a higher bound kept the correspondence search's memory in the process and its forked
workers, and the 255-map film's process tree peaked at 851 MiB instead of 472 MiB; 64 MB: 485
MiB).  The numbers computed are the same; only where they live.
"""

from __future__ import annotations

import ctypes

__all__ = ["keep_freed_memory"]

# mallopt(3) parameters of glibc.
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
# The largest mmap threshold glibc accepts on 64-bit systems (its DEFAULT_MMAP_THRESHOLD_MAX).
_MMAP_THRESHOLD = 32 << 20
_TRIM_THRESHOLD = 64 << 20


def keep_freed_memory() -> bool:
    """Tell the C library's malloc to keep freed memory (see the module); whether it took.

    Only glibc has these settings; elsewhere nothing changes.
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    # The trim threshold only once the mmap threshold took: set alone, it would also stop
    # glibc raising the mmap threshold by itself, leaving every block above 128 KB mapped.
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD))
