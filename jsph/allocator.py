"""Host allocator settings for XLA:CPU's large buffers (glibc's malloc; a no-op elsewhere).

XLA:CPU takes the buffers of a compiled program from ``malloc``. glibc serves every request
above its mmap threshold (at most 32 MiB by default) with a fresh ``mmap`` and returns it with
``munmap`` on free, so each call of a program whose temporaries exceed 32 MiB faults in and
zeroes those pages again. :func:`keep_large_buffers` raises the mmap and trim thresholds, so
freed buffers stay in the heap and the next call reuses them. It made one call of a jitted
function with a 45 MB intermediate 5.2x faster on this project's 2-core CPU, but whole rollouts of
steps (which allocate their temporaries once per call) showed no difference beyond the machine's
noise (``benchmarks/README.md``, ``bench_allocator.py``). So it is opt-in: ``JSPH_KEEP_BUFFERS=1``
before ``import jsph``, or a call of this function. The cost: the process keeps its peak heap
instead of returning freed buffers to the system.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform

M_TRIM_THRESHOLD = -1  # glibc's mallopt parameter numbers (malloc.h)
M_MMAP_THRESHOLD = -3
LARGE = 2**31 - 1  # mallopt takes an int: about 2 GiB


def keep_large_buffers() -> bool:
    """Make glibc keep freed large buffers for reuse (mmap and trim thresholds about 2 GiB) for
    the rest of the process. Returns True when both settings were applied, False where there
    is no glibc."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    name = ctypes.util.find_library("c") or "libc.so.6"
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, LARGE)) and bool(mallopt(M_TRIM_THRESHOLD, LARGE))
