"""Host arrays for the large results of a view (the order of a sort).

Every view returns a new order of ``m`` int32 (the caller keeps it).  Above
glibc's largest mmap threshold (32 MiB, 8.4M cells) each such array is fresh
memory from the kernel whatever allocates it, and numpy advises the kernel to
back arrays of 4 MiB and more with transparent huge pages
(``madvise(MADV_HUGEPAGE)``).  Where transparent huge pages are on "madvise"
with direct compaction on fault (a common default), a fault in such an array
can stall while the kernel assembles a 2 MiB page.  On a 2-core VM (PoCL,
the two taking turns view by view, bench/results/order_memory.md), 6 and 4 of
24 views of 11M- and 17M-tet grids took over 1.5x their median with numpy's
arrays (at most 674 and 1009 ms, medians 378 and 569 ms), none with mappings
of their own, which get no such advice (at most 448 and 722 ms, medians 366
and 516 ms).  An array written once by a copy and read once by the renderer
gains nothing from huge pages.

:func:`result_array` therefore maps such arrays itself; smaller ones come
from numpy as usual (glibc reuses their memory between views).
"""

import mmap

import numpy as np

__all__ = ["result_array", "MAPPED_MIN_BYTES"]

#: Arrays of at least this many bytes get an anonymous mapping of their own
#: (glibc's ``DEFAULT_MMAP_THRESHOLD_MAX`` on 64-bit systems: every larger
#: allocation is a fresh mapping anyway).
MAPPED_MIN_BYTES = 32 << 20


def result_array(n: int, dtype=np.int32) -> np.ndarray:
    """A new writable (n,) array of ``dtype``, contents undefined (as
    ``np.empty``); from a private anonymous memory mapping of its own when it
    holds at least :data:`MAPPED_MIN_BYTES` (released with the array)."""
    dtype = np.dtype(dtype)
    n = int(n)
    if n < 0:
        raise ValueError(f"array length must be >= 0, got {n}")
    nbytes = n * dtype.itemsize
    if nbytes < MAPPED_MIN_BYTES or nbytes == 0 or dtype.hasobject:   # (no empty mapping)
        return np.empty(n, dtype=dtype)
    # private, as numpy's memory is: a child process that forks sees a copy
    flags = {"flags": mmap.MAP_PRIVATE} if hasattr(mmap, "MAP_PRIVATE") else {}
    return np.frombuffer(mmap.mmap(-1, nbytes, **flags), dtype=dtype, count=n)
