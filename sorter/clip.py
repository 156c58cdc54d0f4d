"""Exact clipping of a tetrahedral mesh by an axis-aligned plane (numpy, no GL).

:func:`clip_mesh` splits every cell that straddles the plane ``x[axis] = c``
into pieces that lie on one side each, so that the two halves of the mesh
are meshes of their own and together cover exactly what the input covered.

Per cell, each vertex is below (``-``), on (``0``) or above (``+``) the plane,
decided exactly in float64 (no tolerance).  A cut edge (one ``-`` and one
``+`` end) gets one new point, shared by every cell around that edge:
``p = a + t (b - a)``, ``t = (c - a[axis]) / (b[axis] - a[axis])``, with the
axis coordinate set to ``c`` exactly, and every field interpolated with the
same ``t``, so the field stays the same linear function in every piece and
the rendered integral does not change.  The six cases of a straddling cell
(counts of ``-``, ``0``, ``+``)::

    1 0 3   tet below, prism above         1 1 2   tet below, pyramid above
    2 0 2   prism below, prism above       2 1 1   pyramid below, tet above
    3 0 1   prism below, tet above         1 2 1   tet below, tet above

Pyramids and prisms are split into tetrahedra by the smallest-vertex rule
(Dompierre et al., "How to subdivide pyramids, prisms and hexahedra into
tetrahedra", IMR 1999): every quadrilateral face is cut by the diagonal
through its vertex of smallest id (ids of the new points follow the input's).
A quadrilateral is shared by the pieces on both sides of the plane (on the
plane) or by the pieces of the two cells sharing an input face (on that
face); both see the same four ids and so the same diagonal: the output is
conforming, with no cracks and no T-junctions.
"""

from typing import Dict, NamedTuple, Optional

import numpy as np

__all__ = ["ClipResult", "clip_mesh", "side_of"]


class ClipResult(NamedTuple):
    """The two halves of a clipped mesh.

    Each half is ``(points, tets, fields, source)``: ``points (n, 3)
    float64``, ``tets (m, 4) int64`` (positively oriented), ``fields`` a dict
    of ``(n,) float64``, ``source (m,) int64`` the input cell each output cell
    came from.  ``below`` holds ``x[axis] <= c``, ``above`` ``x[axis] >= c``.
    ``n_cut``: input cells split; ``n_new_points``: points made on cut edges.
    """

    below: tuple
    above: tuple
    n_cut: int
    n_new_points: int


def side_of(points, axis, value):
    """(n,) int8: -1, 0 or +1 for points below, on, above ``x[axis] = value``."""
    return np.sign(np.asarray(points)[:, axis] - value).astype(np.int8)


def _quad_split(q0, q1, q2, q3):
    """For quads ``q0 q1 q2 q3`` (in cyclic order; (k,) int arrays of ids):
    True where the diagonal is ``q0-q2`` (the smallest of the four ids is q0
    or q2), False where it is ``q1-q3``."""
    return np.minimum(q0, q2) < np.minimum(q1, q3)


def _pyramid(apex, q0, q1, q2, q3):
    """Two tets per pyramid (apex over quad ``q0 q1 q2 q3``), the base cut by
    the smallest-vertex diagonal; returns (2k, 4) int64."""
    d02 = _quad_split(q0, q1, q2, q3)
    t1 = np.where(d02[:, None], np.stack([apex, q0, q1, q2], 1), np.stack([apex, q1, q2, q3], 1))
    t2 = np.where(d02[:, None], np.stack([apex, q0, q2, q3], 1), np.stack([apex, q0, q1, q3], 1))
    return np.concatenate([t1, t2])


def _prism(v):
    """Three tets per prism: ``v`` (k, 6) ids, triangles ``v0 v1 v2`` and
    ``v3 v4 v5`` with lateral edges ``v_i - v_{i+3}``.  The prism is turned so
    that its smallest id is ``v0``; the tet ``v0 v3 v4 v5`` then uses the two
    diagonals through ``v0``, and the pyramid ``v0 | v1 v2 v5 v4`` that is
    left is split by its base's own smallest-vertex diagonal."""
    k = len(v)
    # The 6 symmetries of a triangular prism that bring vertex j to position 0
    # (rotations of the triangles; swapping the two triangles).
    perms = np.array([[0, 1, 2, 3, 4, 5], [1, 2, 0, 4, 5, 3], [2, 0, 1, 5, 3, 4],
                      [3, 5, 4, 0, 2, 1], [4, 3, 5, 1, 0, 2], [5, 4, 3, 2, 1, 0]])
    w = v[np.arange(k)[:, None], perms[np.argmin(v, axis=1)]]
    first = w[:, [0, 3, 4, 5]]
    return np.concatenate([first, _pyramid(w[:, 0], w[:, 1], w[:, 2], w[:, 5], w[:, 4])])


def _oriented(points, tets):
    """``tets`` with the first two vertices swapped where the volume is negative."""
    p = points[tets]
    vol = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])
    out = tets.copy()
    neg = vol < 0
    out[neg, 0], out[neg, 1] = tets[neg, 1], tets[neg, 0]
    return out


def clip_mesh(points, tets, axis: int, value: float,
              fields: Optional[Dict[str, np.ndarray]] = None) -> ClipResult:
    """Split a mesh by the plane ``x[axis] = value``.

    Parameters
    ----------
    points : (n, 3) float64; tets : (m, 4) int; axis : 0, 1 or 2; value : float
    fields : dict of str -> (n,) float, interpolated linearly at new points

    Returns a :class:`ClipResult`; each half keeps only the points its cells
    use (in the input's order, new points after them).  A half may be empty
    (``(0, 4)`` tets).
    """
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    fields = {k: np.asarray(v, dtype=np.float64) for k, v in (fields or {}).items()}
    n = len(points)
    side = side_of(points, axis, value)
    s = side[tets]                                               # (m, 4)
    lo, hi = s.min(axis=1), s.max(axis=1)
    cut = np.flatnonzero((lo < 0) & (hi > 0))
    whole_below = np.flatnonzero(hi <= 0)
    whole_above = np.flatnonzero((lo >= 0) & (hi > 0))

    # Cells to split, their vertices ordered - then 0 then + (stable).
    c = tets[cut]
    sc = s[cut]
    perm = np.argsort(sc, axis=1, kind="stable")
    v = np.take_along_axis(c, perm, axis=1)
    sv = np.take_along_axis(sc, perm, axis=1)
    n_neg = (sv < 0).sum(axis=1)
    n_zero = (sv == 0).sum(axis=1)

    # One new point per cut edge (u, w) with side(u) < 0 < side(w).
    eu = np.repeat(v[:, :, None], 4, axis=2)
    ew = np.repeat(v[:, None, :], 4, axis=1)
    straddle = (sv[:, :, None] < 0) & (sv[:, None, :] > 0)
    keys = eu[straddle] * n + ew[straddle]
    ukeys, inverse = np.unique(keys, return_inverse=True)
    a, b = ukeys // n, ukeys % n
    t = (value - points[a, axis]) / (points[b, axis] - points[a, axis])
    new_pts = points[a] + t[:, None] * (points[b] - points[a])
    new_pts[:, axis] = value
    all_pts = np.vstack([points, new_pts])
    all_fields = {k: np.concatenate([f, f[a] + t * (f[b] - f[a])]) for k, f in fields.items()}
    edge_id = np.full((len(cut), 4, 4), -1, dtype=np.int64)
    edge_id[straddle] = n + inverse.ravel()

    def e(rows, i, j):
        return edge_id[rows, i, j]

    below, above = [], []
    below_src, above_src = [], []

    def put(dst, src, pieces, rows, per):
        dst.append(pieces)
        src.append(np.tile(cut[rows], per))

    # 1 0 3: tet below, prism above
    r = np.flatnonzero((n_neg == 1) & (n_zero == 0))
    if len(r):
        A, B, C, D = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        pb, pc, pd = e(r, 0, 1), e(r, 0, 2), e(r, 0, 3)
        put(below, below_src, np.stack([A, pb, pc, pd], 1), r, 1)
        put(above, above_src, _prism(np.stack([pb, pc, pd, B, C, D], 1)), r, 3)
    # 3 0 1: prism below, tet above
    r = np.flatnonzero((n_neg == 3) & (n_zero == 0))
    if len(r):
        A, B, C, D = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        pa, pb, pc = e(r, 0, 3), e(r, 1, 3), e(r, 2, 3)
        put(above, above_src, np.stack([D, pa, pb, pc], 1), r, 1)
        put(below, below_src, _prism(np.stack([pa, pb, pc, A, B, C], 1)), r, 3)
    # 2 0 2: a prism on each side
    r = np.flatnonzero((n_neg == 2) & (n_zero == 0))
    if len(r):
        A1, A2, B1, B2 = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        p11, p12, p21, p22 = e(r, 0, 2), e(r, 0, 3), e(r, 1, 2), e(r, 1, 3)
        put(below, below_src, _prism(np.stack([A1, p11, p12, A2, p21, p22], 1)), r, 3)
        put(above, above_src, _prism(np.stack([B1, p11, p21, B2, p12, p22], 1)), r, 3)
    # 1 1 2: tet below, pyramid above (apex: the vertex on the plane)
    r = np.flatnonzero((n_neg == 1) & (n_zero == 1))
    if len(r):
        A, Z, B, C = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        pb, pc = e(r, 0, 2), e(r, 0, 3)
        put(below, below_src, np.stack([A, Z, pb, pc], 1), r, 1)
        put(above, above_src, _pyramid(Z, B, C, pc, pb), r, 2)
    # 2 1 1: pyramid below, tet above
    r = np.flatnonzero((n_neg == 2) & (n_zero == 1))
    if len(r):
        A1, A2, Z, B = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        p1, p2 = e(r, 0, 3), e(r, 1, 3)
        put(above, above_src, np.stack([B, Z, p1, p2], 1), r, 1)
        put(below, below_src, _pyramid(Z, A1, A2, p2, p1), r, 2)
    # 1 2 1: a tet on each side
    r = np.flatnonzero((n_neg == 1) & (n_zero == 2))
    if len(r):
        A, Z1, Z2, B = v[r, 0], v[r, 1], v[r, 2], v[r, 3]
        p = e(r, 0, 3)
        put(below, below_src, np.stack([A, Z1, Z2, p], 1), r, 1)
        put(above, above_src, np.stack([B, Z1, Z2, p], 1), r, 1)

    def half(whole, pieces, src):
        cells = np.concatenate([tets[whole]] + pieces) if pieces else tets[whole]
        source = np.concatenate([whole] + src) if src else whole
        used, local = np.unique(cells, return_inverse=True)
        local = local.reshape(cells.shape)
        pts = all_pts[used]
        return (pts, _oriented(pts, local), {k: f[used] for k, f in all_fields.items()},
                source.astype(np.int64))

    return ClipResult(half(whole_below, below, below_src), half(whole_above, above, above_src),
                      int(len(cut)), int(len(ukeys)))
