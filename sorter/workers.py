"""Host threads for the blocked numpy passes of the mesh and topology builds.

numpy releases the GIL inside its large loops (ufuncs, ``take``, fancy-index
assignment, ``sort``), so the independent blocks of one pass run in parallel
on a few threads.  Each block writes only its own slice of the outputs, so
the result is the same bytes whatever the number of threads.

The number of threads is ``TETSPRITE_THREADS`` when set, else the CPUs this
process may run on (at most :data:`MAX_THREADS`).
"""

import logging
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, List, Sequence, TypeVar

import numpy as np

__all__ = ["threads", "map_blocks", "filled", "MAX_THREADS"]

#: Threads used when ``TETSPRITE_THREADS`` is not set, at most.
MAX_THREADS = 8

T = TypeVar("T")
log = logging.getLogger(__name__)
_warned = set()


def threads() -> int:
    """Threads for one blocked pass (>= 1)."""
    text = os.environ.get("TETSPRITE_THREADS", "").strip()
    if text.isdigit() and int(text) > 0:
        return int(text)
    if text and text not in _warned:
        _warned.add(text)
        log.warning("TETSPRITE_THREADS=%r is not a positive integer: using the CPUs available",
                    text)
    try:
        have = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        have = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, have))


def map_blocks(fn: Callable[[int], T], starts: Sequence[int], workers: int = 0) -> List[T]:
    """``[fn(s) for s in starts]``, the calls spread over ``workers`` threads
    (``0``: :func:`threads`).  Results come back in the order of ``starts``;
    an exception in any call is raised here."""
    starts = list(starts)
    workers = min(workers or threads(), len(starts))
    if workers <= 1:
        return [fn(s) for s in starts]
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="tetsprite") as pool:
        return list(pool.map(fn, starts))


def filled(n: int, value: int, workers: int = 0, dtype=np.int32) -> np.ndarray:
    """(n,) ``dtype`` array of ``value``, filled in blocks over threads (the
    first touch of fresh memory, its page faults, is most of the cost)."""
    out = np.empty(n, dtype=dtype)
    step = max(1 << 20, -(-n // max(1, workers or threads())))
    map_blocks(lambda s: out[s:s + step].fill(value), range(0, n, step), workers)
    return out
