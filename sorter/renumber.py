"""Locality renumbering: cells ordered along a space-filling curve.

The search stages of a sort are bound by the latency of random accesses
(each expanded cell reads and writes the words of its neighbours).  On an
input numbering without locality (a lexicographic grid, where neighbours
across the slow axis are ``n^2`` ids apart, or a Delaunay mesh in the order
its generator produced) most of those accesses miss every cache level.
Renumbering the cells once, along a Morton (Z-order) curve of their
quantised centroids, puts neighbours a few ids apart, so they share cache
lines and pages.

The sorter builds its topology on the renumbered mesh, runs every per-view
stage on the internal numbering and maps the order back to the user's cell
ids through ``user_ids`` (internal id -> user id).
"""

from typing import Tuple

import numpy as np

from .mesh import TetMesh

__all__ = ["morton_keys", "curve_order", "point_order", "renumbered_mesh", "MORTON_BITS"]

#: Bits per axis of the quantised centroids (3 x 21 = 63 bits per key).
MORTON_BITS = 21

# Cells whose centroids and keys are computed at once: bounds the float64
# temporaries to ~100 MB whatever the mesh size.
_BLOCK = 1 << 21


def _spread3(x: np.ndarray) -> np.ndarray:
    """(k,) uint64 with bit i of ``x`` (k,) uint64 (< 2^21) moved to bit 3i."""
    x = x & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x001F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x001F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
    return x


def morton_keys(xyz: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(k,) uint64 Morton keys of the points ``xyz`` (k, 3) float64, quantised
    to ``MORTON_BITS`` bits per axis over the box ``lo``..``hi`` (3,) float64."""
    scale = (2.0 ** MORTON_BITS - 1) / np.maximum(np.asarray(hi, np.float64) - lo, 1e-300)
    key = np.zeros(len(xyz), dtype=np.uint64)
    for k in range(3):
        q = np.clip((xyz[:, k] - lo[k]) * scale[k], 0, 2.0 ** MORTON_BITS - 1).astype(np.uint64)
        key |= _spread3(q) << np.uint64(k)
    return key


def curve_order(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m,) int64: the cells ``tets`` (m, 4) int of the vertices ``points``
    (n, 3) float64 sorted by the Morton key of their centroids (ties by id)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    m = len(tets)
    keys = np.empty(m, dtype=np.uint64)
    cols = [np.ascontiguousarray(points[:, k]) for k in range(3)]
    for s in range(0, m, _BLOCK):
        block = tets[s:s + _BLOCK]
        c = np.empty((len(block), 3))
        for k in range(3):
            col = cols[k]
            c[:, k] = (np.take(col, block[:, 0]) + np.take(col, block[:, 1])
                       + np.take(col, block[:, 2]) + np.take(col, block[:, 3]))
        keys[s:s + len(block)] = morton_keys(c, 4.0 * lo, 4.0 * hi)
    return np.argsort(keys, kind="stable")


def point_order(points: np.ndarray) -> np.ndarray:
    """(n,) int64: the points (n, 3) float64 sorted by their Morton key."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    n = len(points)
    keys = np.empty(n, dtype=np.uint64)
    for s in range(0, n, _BLOCK):
        keys[s:s + _BLOCK] = morton_keys(points[s:s + _BLOCK], lo, hi)
    return np.argsort(keys, kind="stable")


def renumbered_mesh(mesh: TetMesh) -> Tuple[TetMesh, np.ndarray]:
    """``mesh`` with its cells and points in curve order: ``(TetMesh,
    user_ids)``, where ``user_ids`` (m,) int32 gives the cell of ``mesh``
    each new cell is.

    Each cell keeps its vertex order (hence its slots and orientation) and
    the fields follow their points; only the numbering differs.  Points are
    renumbered too, so that the float64 path of the face decisions (which
    reads a face's vertices) and the topology's face keys read nearby memory.
    """
    order = curve_order(mesh.local_points, mesh.tets)
    user_ids = order.astype(np.int32)
    porder = point_order(mesh.local_points)
    new_id = np.empty(len(porder), dtype=np.int32)
    new_id[porder] = np.arange(len(porder), dtype=np.int32)
    tets = np.take(new_id, np.take(mesh.tets, order, axis=0))
    fields = {k: np.take(v, porder) for k, v in mesh.fields.items()}
    # the cells were validated when ``mesh`` was built: a zero tolerance
    # re-checks nothing that could fail, and keeps every cell
    new = TetMesh(np.take(mesh.points, porder, axis=0), tets, fields=fields, rel_volume_tol=0.0)
    return new, user_ids
