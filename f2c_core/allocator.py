"""Keep freed memory inside the process during training (glibc ``malloc`` settings).

A training iteration allocates and frees the same large buffers every time (activations of
[V, H * B, 64] and the InfoNCE logits [H - 1, B, B]: 1-25 MB each). PyTorch's CPU allocator is glibc
``malloc``, which serves blocks that large with ``mmap`` and returns them with ``munmap`` (or trims the heap
top), so every iteration touches fresh pages again: 1,500-1,900 minor page faults per F2C iteration at
V = 1-5 and 10,000-12,000 at V = 24 here, 3-4 ms of a 16-20 ms iteration at V = 1 (bench/README.md). With
a high mmap threshold and no trimming the blocks stay in the heap and are reused: ~0 faults per iteration.

The cost is that the process keeps its peak heap (what one iteration needs) until it exits.
"""
from __future__ import annotations

import ctypes
import ctypes.util

__all__ = ["keep_freed_memory"]

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_MAX = 32 * 1024 * 1024
"""glibc's largest allowed mmap threshold on 64-bit (``DEFAULT_MMAP_THRESHOLD_MAX``): bigger blocks still use mmap."""

_applied = False


def keep_freed_memory(mmap_threshold: int = MMAP_THRESHOLD_MAX, trim_threshold: int = 1 << 40) -> bool:
    """Serve blocks up to ``mmap_threshold`` bytes from the heap and never trim it below ``trim_threshold``.

    Returns True when glibc accepted both settings (idempotent), False elsewhere (another C library: nothing
    changes). Affects the whole process from the call on.
    """
    global _applied
    if _applied:
        return True
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold)) == 1
    ok = mallopt(_M_TRIM_THRESHOLD, min(int(trim_threshold), 2**31 - 1)) == 1 and ok
    _applied = ok
    return ok
