"""Memory estimates before large allocations.

A step that would allocate more than the machine can give (a topology of a
huge mesh, a 16384x16384 float framebuffer, the exact reference of a big
image) is refused up front with :class:`OutOfMemoryError`, naming the
estimate and the limit, instead of being killed by the kernel halfway.

The limit is the memory available now (``MemAvailable`` of
``/proc/meminfo``), lowered by a cgroup memory limit and by
``RLIMIT_AS``/``RLIMIT_DATA`` where those are set, or the environment
variable ``TETSPRITE_MEMORY_LIMIT`` (bytes; ``4G``, ``512M`` also work).
Where none of these can be read there is no check.
"""

import os
import resource

from ..errors import TetspriteError

__all__ = ["OutOfMemoryError", "available_bytes", "check_memory", "gib"]

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


class OutOfMemoryError(TetspriteError, MemoryError):
    """A step needs more memory than the machine has (the message gives both)."""


def gib(n):
    """``n`` bytes as a short string in GiB (or MiB below 1 GiB)."""
    return f"{n / 2 ** 30:.1f} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.0f} MiB"


def _env_limit():
    text = os.environ.get("TETSPRITE_MEMORY_LIMIT", "").strip().upper().rstrip("B")
    if not text:
        return None
    unit = text[-1] if text[-1] in _UNITS and not text[-1].isdigit() else ""
    try:
        return int(float(text[:len(text) - len(unit)]) * _UNITS[unit])
    except ValueError:
        return None


def _meminfo():
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup():
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            used = None
            for cur in ("/sys/fs/cgroup/memory.current",
                        "/sys/fs/cgroup/memory/memory.usage_in_bytes"):
                try:
                    with open(cur) as f:
                        used = int(f.read().strip())
                    break
                except (OSError, ValueError):
                    continue
            return int(text) - (used or 0)
    return None


def _rlimits():
    out = []
    for name in ("RLIMIT_AS", "RLIMIT_DATA"):
        lim = getattr(resource, name, None)
        if lim is None:
            continue
        soft = resource.getrlimit(lim)[0]
        if soft != resource.RLIM_INFINITY:
            out.append(soft)
    if not out:
        return None
    try:
        with open("/proc/self/statm") as f:
            used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        used = 0
    return min(out) - used


def available_bytes():
    """Bytes this process may still allocate, or None when unknown."""
    env = _env_limit()
    if env is not None:
        return env
    known = [v for v in (_meminfo(), _cgroup(), _rlimits()) if v is not None]
    return max(0, min(known)) if known else None


def check_memory(need, what, fix):
    """Raise :class:`OutOfMemoryError` when ``need`` bytes exceed
    :func:`available_bytes`.

    need : int, the estimate; what : str, the step (``"the topology of 2e9
    tetrahedra"``); fix : str, what the user can do instead.
    """
    have = available_bytes()
    if have is not None and need > have:
        raise OutOfMemoryError(f"{what} needs about {gib(need)} of memory, more than the "
                               f"{gib(have)} available; {fix}")
