"""Settings shared by the modules of the speed-vs-error benchmark."""

import os

from ..output import atomic_write
from . import cache_dir, data_dir, results_dir

__all__ = ["DATA", "RESULTS", "CACHE", "SCENES", "PEERS", "SORTS", "REFERENCE_SOURCES",
           "TILE_ROWS", "ERROR_FLOOR", "MIN_TIMED_S", "MAX_FRAMES", "QUICK_TIMED_S", "write_file"]

DATA = str(data_dir())
RESULTS = str(results_dir())
CACHE = str(cache_dir())
SCENES = ("seismic", "comb", "delaunay", "spx", "narrow-ball-ortho", "narrow-ball-persp",
          "narrow-grid-ortho", "narrow-grid-persp", "deep-ball-ortho", "pressure-ball-ortho")
PEERS = ("projected", "raycast", "zsweep")
SORTS = ("exact", "mpvo", "centroid", "none")
# Source files whose change invalidates cached references.
REFERENCE_SOURCES = ("renderer/exact.py", "renderer/segments.py", "renderer/transfer.py",
                     "sorter/rays.py")
# Rows per tile of an orthographic reference (bounds its memory: ~1 GB per 64k rays
# through a 1.25M-tet grid).
TILE_ROWS = 128
# Errors are plotted on a log axis; exact zeros are drawn at this floor.
ERROR_FLOOR = 1e-3
# A measurement repeats a frame until it has taken MIN_TIMED_S (at most
# MAX_FRAMES runs).
MIN_TIMED_S = 4.0
MAX_FRAMES = 150
# The same in quick mode.
QUICK_TIMED_S = 0.5


def write_file(path, write):
    """``write(f)`` into ``path`` atomically (:func:`tetsprite.output.atomic_write`),
    making its folder first."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    atomic_write(path, write)
