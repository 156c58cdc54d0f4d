"""Argument types and helpers shared by the subcommands (no GL, no OpenCL)."""

import argparse
import math
import re

__all__ = ["vec3", "finite", "size", "load_mesh", "VECTOR_OPTIONS", "join_negative_values",
           "EMBEDDED"]

#: Names that stand for the embedded 1.25M-tet seismic grid instead of a file.
EMBEDDED = ("seismic", "default")

#: Options whose value is x,y,z (which may start with a minus sign).
VECTOR_OPTIONS = ("--view", "--eye", "--target", "--up", "--background")

_NUMBERS = re.compile(r"^-[0-9.]")
#: Named views that start with a minus sign (``--view -y``).
_NEGATIVE_VIEWS = ("-x", "-y", "-z", "-iso")


def vec3(text):
    """``"x,y,z"`` -> a tuple of 3 floats (an argparse type)."""
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers x,y,z, got {text!r}") from None
    if len(v) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers x,y,z, got {text!r}")
    if not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"expected three finite numbers x,y,z, got {text!r}")
    return tuple(v)


def size(text):
    """``"WxH"`` -> (width, height), each in 1..16384."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"a size must look like 512x512, got {text!r}") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise ValueError(f"a size must be between 1x1 and 16384x16384, got {text!r}")
    return w, h


def join_negative_values(argv):
    """``["--view", "-1,0,0"]`` -> ``["--view=-1,0,0"]`` for the options of
    :data:`VECTOR_OPTIONS`, so that argparse does not take a value starting
    with a minus sign for an option."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if a in VECTOR_OPTIONS and (_NUMBERS.match(nxt) or (a == "--view" and nxt in _NEGATIVE_VIEWS)):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def load_mesh(path, drop_degenerate=True):
    """The mesh of ``path`` (or the embedded grid for ``seismic``)."""
    from ..sorter import read_mesh, seismic_grid
    if path in EMBEDDED:
        return seismic_grid()
    return read_mesh(path, drop_degenerate=drop_degenerate)


def finite(text):
    """A finite float (an argparse type): ``inf`` and ``nan`` are usage errors."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v
