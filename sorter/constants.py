"""Constants shared by the host code and the OpenCL kernels: one table.

Every kernel build gets :func:`kernel_defines` as ``-D`` options, so the
kernels' ``ST_*``, ``COUNT_MASK`` or ``FACE_VERTS`` can never drift from the
values the host and the numpy twin use; the kernel sources define none of
them (``kernels/common.h`` stops the build with ``#error`` when one is
missing).
"""

from typing import Dict

import numpy as np

__all__ = [
    "COUNT_MASK", "SUCC_SHIFT", "RELEASED_COUNT", "DEC_NONE", "DEC_AB", "DEC_BA",
    "DEC_UNDECIDED", "GAMMA32", "GAMMA64", "LEVEL_MARGIN", "FACE_VERTS", "ST_HEAD", "ST_TAIL",
    "ST_DONE", "ST_LEVEL_END", "ST_NLEVELS", "ST_STATUS", "ST_LEVEL_CAP", "ST_WORKERS",
    "ST_SIZE", "STATUS_OK", "STATUS_LEVELS_FULL", "ST_PART", "ST_PART_STRIDE", "PO_CLAIM",
    "PO_DONE", "PO_QTAIL", "PO_OBTAIL", "PO_INREAD", "PO_STOLEN", "PO_POLLS", "BND_CELL_BITS", "BND_GEN_SHIFT",
    "BND_GENERATIONS", "BND_ST_EDGES", "BND_ST_FULL", "BND_ST_FRAGS", "BND_ST_SIZE", "BND_PREV_MAX",
    "BND_ST_NEED", "BND_ST_CLIP", "BND_OUT_HEAD", "kernel_defines",
]

# Per-cell search word: the in-degree still to come in the low 28 bits, the
# successor mask (bit j: the neighbour across slot j is behind) in the top 4.
# A cell released to break a cycle gets the count RELEASED_COUNT, which its
# remaining predecessors can never bring down to zero.
COUNT_MASK = 0x0FFFFFFF
SUCC_SHIFT = 28
RELEASED_COUNT = 0x04000000

# Face decisions (one int8 per interior face): edge a -> b, b -> a, none;
# UNDECIDED marks faces the float32 fast path leaves to the float64 path.
DEC_NONE, DEC_AB, DEC_BA, DEC_UNDECIDED = 0, 1, -1, 2

# Relative rounding bounds of the float32 fast path and of the float64 path.
GAMMA32 = 1.0e-6
GAMMA64 = 2.0e-15

# The search stops to let the host grow the level buffer this many entries
# before it is full.
LEVEL_MARGIN = 64

# Outward vertex triples of the four faces of a positively oriented tet:
# face j is opposite vertex j and (p1 - p0) x (p2 - p0) points out of the cell.
FACE_VERTS = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)
FACE_VERTS.setflags(write=False)

# The search state block (int32 entries).  Each counter the workers write has
# a 64-byte cache line of its own, so that a worker waiting on one does not
# steal the line another is updating.
ST_HEAD = 0          # next position of the order to claim
ST_TAIL = 16         # number of cells appended to the order
ST_DONE = 32         # number of cells whose successors were expanded
ST_LEVEL_END = 48    # end of the level being expanded
ST_NLEVELS = 64      # level boundaries recorded in levels[1 ..]
ST_STATUS = 80       # STATUS_OK running or finished, STATUS_LEVELS_FULL
ST_LEVEL_CAP = 81    # capacity of levels[] (entries)
ST_WORKERS = 96      # workers that joined (diagnostics; the owner-partitioned search reads it)
# The owner-partitioned search (kernels/bfs_owners.cl): one cache line per
# partition p at ST_PART + p * ST_PART_STRIDE, with these fields:
ST_PART = 112
ST_PART_STRIDE = 16
PO_CLAIM = 0         # last level whose task of p was claimed (-1 before level 0)
PO_DONE = 1          # last level whose task of p is finished (-1 before level 0)
PO_QTAIL = 2         # cells appended to p's queue
PO_OBTAIL = 3        # decrements p sent the other partition (its outbox fill)
PO_INREAD = 4        # entries of the other partition's outbox p has applied
PO_STOLEN = 5        # diagnostics: tasks of p run by the worker of the other partition
PO_POLLS = 6         # diagnostics: polls of worker p waiting for a level or a task
ST_SIZE = 144
STATUS_OK, STATUS_LEVELS_FULL = 0, 1

# The boundary pass of the exact mode (kernels/boundary.cl).  Its edge set
# holds uint64 keys gen << BND_GEN_SHIFT | src << BND_CELL_BITS | dst (cells
# below 2^29, as the topology requires); a slot whose generation is not the
# view's is free, so the set is cleared once every BND_GENERATIONS views (0
# is never a generation: a zeroed set is empty).  The state words (int64):
# edges found, 1 once the set is full, fragments.  A work-item remembers the
# edges of the previous pixel of its row, BND_PREV_MAX at most, so that runs
# of pixels with the same edge look it up once.
BND_CELL_BITS, BND_GEN_SHIFT, BND_GENERATIONS = 29, 58, 63
BND_ST_EDGES, BND_ST_FULL, BND_ST_FRAGS, BND_ST_SIZE = 0, 1, 2, 3
BND_PREV_MAX = 8
# The banded path's out[] holds its state words, then its edges from word
# BND_OUT_HEAD on: BND_ST_NEED the largest row's candidates (the host grows
# the scratch and runs the view again), BND_ST_CLIP the stamp of a view whose
# projection reached the near plane (the host projects that view itself).
BND_ST_NEED, BND_ST_CLIP, BND_OUT_HEAD = BND_ST_SIZE, BND_ST_SIZE + 1, 8


def kernel_defines() -> Dict[str, str]:
    """The table as OpenCL C preprocessor values: name -> text.

    Unsigned masks carry a ``u`` suffix, float32 bounds an ``f``, negative
    values parentheses, and ``FACE_VERTS_INIT`` is the initialiser of a
    ``[4][3]`` array.
    """
    out = {
        "COUNT_MASK": f"0x{COUNT_MASK:08X}u",
        "SUCC_SHIFT": str(SUCC_SHIFT),
        "RELEASED_COUNT": f"0x{RELEASED_COUNT:08X}u",
        "DEC_NONE": str(DEC_NONE), "DEC_AB": str(DEC_AB), "DEC_BA": f"({DEC_BA})",
        "DEC_UNDECIDED": str(DEC_UNDECIDED),
        "GAMMA32": f"{GAMMA32!r}f", "GAMMA64": repr(GAMMA64),
        "LEVEL_MARGIN": str(LEVEL_MARGIN),
        "FACE_VERTS_INIT": "{" + ",".join("{" + ",".join(str(int(v)) for v in row) + "}"
                                          for row in FACE_VERTS) + "}",
        "STATUS_OK": str(STATUS_OK), "STATUS_LEVELS_FULL": str(STATUS_LEVELS_FULL),
        "ST_SIZE": str(ST_SIZE),
        "BND_CELL_BITS": str(BND_CELL_BITS), "BND_GEN_SHIFT": str(BND_GEN_SHIFT),
        "BND_ST_EDGES": str(BND_ST_EDGES), "BND_ST_FULL": str(BND_ST_FULL),
        "BND_ST_FRAGS": str(BND_ST_FRAGS), "BND_PREV_MAX": str(BND_PREV_MAX),
        "BND_ST_NEED": str(BND_ST_NEED), "BND_ST_CLIP": str(BND_ST_CLIP),
        "BND_OUT_HEAD": str(BND_OUT_HEAD),
    }
    for name in ("ST_HEAD", "ST_TAIL", "ST_DONE", "ST_LEVEL_END", "ST_NLEVELS", "ST_STATUS",
                 "ST_LEVEL_CAP", "ST_WORKERS", "ST_PART", "ST_PART_STRIDE", "PO_CLAIM", "PO_DONE",
                 "PO_QTAIL", "PO_OBTAIL", "PO_INREAD", "PO_STOLEN", "PO_POLLS"):
        out[name] = str(globals()[name])
    return out
