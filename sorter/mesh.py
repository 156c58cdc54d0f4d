"""TetMesh: validated, positively oriented, recentred tetrahedral mesh."""

from fractions import Fraction
from typing import Mapping, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .arrays import readonly
from .errors import (
    DegenerateCellError,
    EmptyMeshError,
    FieldError,
    IndexRangeError,
    NonFiniteError,
    ShapeError,
)
from .workers import map_blocks, threads

__all__ = ["TetMesh", "signed_volumes", "orientations"]


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Six times the signed volume of each tetrahedron.

    Parameters
    ----------
    points : (n, 3) float64
    tets : (m, 4) integer

    Returns
    -------
    (m,) float64, positive for positively oriented cells
    ``det[p1 - p0, p2 - p0, p3 - p0]``.
    """
    p0 = points[tets[:, 0]]
    a = points[tets[:, 1]] - p0
    b = points[tets[:, 2]] - p0
    c = points[tets[:, 3]] - p0
    return np.einsum("ij,ij->i", a, np.cross(b, c))


# Shewchuk's bound for the float64 orientation determinant of differences:
# |det - exact| <= (7 + 56 eps) eps * permanent.  Below it the sign is decided
# exactly.
_ORIENT_BOUND = (7.0 + 56.0 * 2.0 ** -53) * 2.0 ** -53

# Cells whose float64 geometry is evaluated at once (per thread): the ~40
# live 1-D temporaries of a block (~300 B a cell) stay in the caches, which
# makes each numpy pass several times faster than over blocks of 10^6 cells;
# not smaller, so that threads do not queue for the GIL between passes.
_BLOCK = 1 << 16


def _exact_sign(p):
    """Sign of det[p1 - p0, p2 - p0, p3 - p0] for (4, 3) float64 points, exactly."""
    q = [[Fraction(float(x)) for x in row] for row in p]
    a = [q[1][k] - q[0][k] for k in range(3)]
    b = [q[2][k] - q[0][k] for k in range(3)]
    c = [q[3][k] - q[0][k] for k in range(3)]
    det = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
           + a[2] * (b[0] * c[1] - b[1] * c[0]))
    return (det > 0) - (det < 0)


def orientations(points, tets, vol6=None, flat=False):
    """The orientation of each cell, exactly: the sign of
    ``det[p1 - p0, p2 - p0, p3 - p0]`` of the float64 coordinates as given.

    The float64 determinant decides wherever it exceeds its rounding bound;
    the few cells within it (slivers flat to rounding) are decided in exact
    rational arithmetic, so a cell's orientation, and with it the side of
    each face its outward normal points to, is never rounding noise.

    points : (n, 3) float64; tets : (m, 4) int; vol6 : (m,) float64, the
    float64 determinants if already computed.
    Returns (m,) int8 in {-1, 0, 1}, and with ``flat=True`` also (m,) bool:
    the cells decided exactly (flat to float64 rounding).
    """
    m = len(tets)
    sign = np.empty(m, dtype=np.int8)
    unsure = np.empty(m, dtype=bool)
    for s in range(0, m, _BLOCK):
        block = tets[s:s + _BLOCK]
        p = [np.take(points, np.ascontiguousarray(block[:, k]), axis=0) for k in range(4)]
        a, b, c = p[1] - p[0], p[2] - p[0], p[3] - p[0]
        v = (np.einsum("ij,ij->i", a, np.cross(b, c)) if vol6 is None
             else vol6[s:s + len(block)])
        aa, ab, ac = np.abs(a), np.abs(b), np.abs(c)
        perm = (aa[:, 0] * (ab[:, 1] * ac[:, 2] + ab[:, 2] * ac[:, 1])
                + aa[:, 1] * (ab[:, 0] * ac[:, 2] + ab[:, 2] * ac[:, 0])
                + aa[:, 2] * (ab[:, 0] * ac[:, 1] + ab[:, 1] * ac[:, 0]))
        sign[s:s + len(block)] = np.sign(v)
        unsure[s:s + len(block)] = np.abs(v) <= _ORIENT_BOUND * perm
    for i in np.flatnonzero(unsure):
        sign[i] = _exact_sign(points[tets[i]])
    return (sign, unsure) if flat else sign


class _OutOfRange(Exception):
    """A cell refers to a vertex outside the points (reported by TetMesh)."""


def _cell_checks(points, tets, rel_volume_tol, cells32=None):
    """One pass over the cells, in blocks spread over threads: what TetMesh
    needs of each.

    points : (n, 3) float64 (recentred), tets : (m, 4) int.

    Returns (m,) arrays: ``vol6`` float64 (six times the signed volume),
    ``degenerate`` bool (a repeated vertex, or ``|6 V| <= rel_volume_tol *
    L**3`` with ``L`` the longest edge), ``sign`` int8 (the float64
    determinant's sign) and ``unsure`` bool (the determinant within its
    rounding bound: the sign must be decided exactly); with ``cells32``
    (m, 4) int32 given, the cells are copied into it.  A vertex id outside
    the points raises ``_OutOfRange``.  Coordinates are
    handled as columns, so every temporary is a 1-D block; each block
    writes only its own rows, so the result does not depend on the threads.
    """
    m, n = len(tets), len(points)
    vol6 = np.empty(m, dtype=np.float64)
    degenerate = np.empty(m, dtype=bool)
    sign = np.empty(m, dtype=np.int8)
    unsure = np.empty(m, dtype=bool)
    cols = [np.ascontiguousarray(points[:, k]) for k in range(3)]
    workers = threads()
    step = _BLOCK

    def block(s):
        rows = tets[s:s + step]
        if int(rows.min()) < 0 or int(rows.max()) >= n:
            raise _OutOfRange()
        t = [np.ascontiguousarray(rows[:, k]) for k in range(4)]
        e = slice(s, s + len(t[0]))
        if cells32 is not None:
            cells32[e] = tets[e]
        p = [[np.take(c, t[k]) for c in cols] for k in range(4)]
        a, b, c = ([p[k][i] - p[0][i] for i in range(3)] for k in (1, 2, 3))
        v = a[0] * (b[1] * c[2] - b[2] * c[1])
        v -= a[1] * (b[0] * c[2] - b[2] * c[0])
        v += a[2] * (b[0] * c[1] - b[1] * c[0])
        for x in (*a, *b, *c):
            np.abs(x, out=x)                # a, b, c are needed no more as signed
        perm = a[0] * (b[1] * c[2] + b[2] * c[1])
        perm += a[1] * (b[0] * c[2] + b[2] * c[0])
        perm += a[2] * (b[0] * c[1] + b[1] * c[0])
        # the squared longest edge, summed in the order (x + y) + z per edge
        longest2 = np.zeros(len(v))
        d2, tmp = np.empty(len(v)), np.empty(len(v))
        for i, j in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)):
            for k in range(3):
                np.subtract(p[j][k], p[i][k], out=tmp)
                if k:
                    np.multiply(tmp, tmp, out=tmp)
                    d2 += tmp
                else:
                    np.multiply(tmp, tmp, out=d2)
            np.maximum(longest2, d2, out=longest2)
        repeated = t[0] == t[1]
        for i, j in ((0, 2), (0, 3), (1, 2), (1, 3), (2, 3)):
            repeated |= t[i] == t[j]
        vol6[e] = v
        np.sign(v, out=sign[e], casting="unsafe")
        np.abs(v, out=v)
        np.less_equal(v, _ORIENT_BOUND * perm, out=unsure[e])
        # |6V| <= tol L^3, with L^3 as longest2 ** 1.5 exactly; the power is
        # evaluated only near the threshold (L2 sqrt(L2) is within a few ulps)
        np.sqrt(longest2, out=tmp)
        tmp *= longest2
        tmp *= rel_volume_tol * (1.0 + 1e-9)
        near = np.flatnonzero(v <= tmp)
        if len(near):
            repeated[near] |= v[near] <= rel_volume_tol * longest2[near] ** 1.5
        degenerate[e] = repeated

    map_blocks(block, range(0, m, step), workers)
    return vol6, degenerate, sign, unsure


class TetMesh:
    """A tetrahedral mesh with point fields.

    Parameters
    ----------
    points : (n, 3) array_like of float
        Vertex coordinates in the user's frame.
    tets : (m, 4) array_like of int
        Vertex indices of each cell; any orientation.
    fields : dict of str -> (n,) array_like of float, optional
        Scalar fields, one value per point (linear inside each cell).
    drop_degenerate : bool
        Drop cells of zero volume (and cells repeating a vertex) instead of
        raising :class:`DegenerateCellError`; ``n_dropped`` counts them.
    rel_volume_tol : float
        A cell is degenerate when ``|6 V| <= rel_volume_tol * L**3``, with
        ``L`` its longest edge.

    Attributes
    ----------
    points : (n, 3) float64, read-only, user coordinates
    offset : (3,) float64, the recentring offset (bounding-box centre)
    local_points : (n, 3) float64, read-only, ``points - offset``
    tets : (m, 4) int32, read-only, every cell positively oriented
    fields : dict of str -> (n,) float64, read-only arrays
    n_flipped : int, cells whose orientation was reversed
    n_dropped : int, degenerate cells dropped (``drop_degenerate=True``)
    kept_cells : (m,) int64, index in the input of each kept cell
    flat_cells : (m,) bool, cells flat to float64 rounding (kept only with a
        tiny ``rel_volume_tol``): their orientation was decided exactly, and
        the sort decides their faces from the neighbour's side

    The inputs are never modified; all arrays are copies.
    """

    def __init__(self, points: ArrayLike, tets: ArrayLike,
                 fields: Optional[Mapping[str, ArrayLike]] = None, drop_degenerate: bool = False,
                 rel_volume_tol: float = 1e-12) -> None:
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ShapeError(f"points must have shape (n, 3), got {pts.shape}")
        if not (np.issubdtype(pts.dtype, np.floating) or np.issubdtype(pts.dtype, np.integer)):
            raise ShapeError(f"points must be a float array, got dtype {pts.dtype}")
        cells = np.asarray(tets)
        if cells.ndim != 2 or cells.shape[1] != 4:
            raise ShapeError(f"tets must have shape (m, 4), got {cells.shape}")
        if cells.size and not np.issubdtype(cells.dtype, np.integer):
            if np.issubdtype(cells.dtype, np.floating) and np.all(np.mod(cells, 1) == 0):
                cells = cells.astype(np.int64)
            else:
                raise ShapeError(f"tets must be an integer array, got dtype {cells.dtype}")
        n, m = len(pts), len(cells)
        if n == 0 or m == 0:
            raise EmptyMeshError(f"empty mesh: {n} points and {m} cells")
        if n >= 2**31 - 1:
            raise ShapeError(f"too many points for int32 indices: {n}")
        pts = pts.astype(np.float64, copy=True)
        if not np.isfinite(pts).all():
            bad = ~np.isfinite(pts).all(axis=1)
            i = int(np.flatnonzero(bad)[0])
            raise NonFiniteError(
                f"{int(bad.sum())} points have NaN or infinite coordinates "
                f"(first: point {i} = {pts[i].tolist()})")

        self.offset = readonly(0.5 * (pts.min(axis=0) + pts.max(axis=0)))
        local = pts - self.offset
        given = cells
        cells = np.empty((m, 4), dtype=np.int32)   # a copy: the input is never modified
        try:
            vol6, degenerate, sign, unsure = _cell_checks(local, given, rel_volume_tol, cells)
        except _OutOfRange:
            which = np.flatnonzero(((given < 0) | (given >= n)).any(axis=1))
            c = int(which[0])
            raise IndexRangeError(
                f"{len(which)} cells refer to vertices outside 0..{n - 1} "
                f"(first: cell {c} = {given[c].tolist()})") from None
        del given
        if degenerate.any():
            if not drop_degenerate:
                c = int(np.flatnonzero(degenerate)[0])
                raise DegenerateCellError(
                    f"{int(degenerate.sum())} cells have zero volume or repeat a vertex "
                    f"(first: cell {c} = {cells[c].tolist()}, 6V = {vol6[c]:.3g}); "
                    "pass drop_degenerate=True to drop them")
            keep = np.flatnonzero(~degenerate)
            if len(keep) == 0:
                raise EmptyMeshError(f"all {m} cells are degenerate")
            cells, sign, unsure = cells[keep], sign[keep], unsure[keep]
        else:
            keep = np.arange(m)
        self.n_dropped = int(m - len(keep))
        for i in np.flatnonzero(unsure):      # flat to rounding: decided exactly
            sign[i] = _exact_sign(local[cells[i]])
        flat = unsure
        neg = sign < 0
        self.n_flipped = int(neg.sum())
        if self.n_flipped:
            cells[neg, 0], cells[neg, 1] = cells[neg, 1], cells[neg, 0].copy()
        self.kept_cells = readonly(keep)
        self.flat_cells = readonly(flat)
        self.points = readonly(pts)
        self.local_points = readonly(local)
        self.tets = readonly(cells)
        self.fields = {}
        for name, values in (fields or {}).items():
            self.add_field(name, values)

    def add_field(self, name: str, values: ArrayLike) -> None:
        """Attach (or replace) a point field: ``values`` is (n,) float.

        NaN marks a point without a value (rendered transparent: every cell
        touching it is left out); infinite values are refused.
        """
        v = np.asarray(values)
        if v.shape != (self.n_points,):
            raise FieldError(
                f"field {name!r} must have one value per point, shape ({self.n_points},); "
                f"got {v.shape}")
        v = v.astype(np.float64, copy=True)
        if np.isinf(v).any():
            i = int(np.flatnonzero(np.isinf(v))[0])
            raise NonFiniteError(f"field {name!r} has infinite values (first at point {i}); "
                                 "use NaN for points without a value")
        self.fields[name] = readonly(v)

    def field(self, name: str) -> np.ndarray:
        """The point field ``name`` as (n,) float64 (NaN where a point has no
        value); a clear error if absent."""
        if name not in self.fields:
            have = ", ".join(sorted(self.fields)) or "none"
            raise FieldError(f"no field named {name!r} (fields: {have})")
        return self.fields[name]

    def field_range(self, name: str) -> Tuple[float, float]:
        """``(min, max)`` of the field's values that are not NaN, as floats;
        ``(nan, nan)`` when every value is NaN."""
        v = self.field(name)
        fin = v[~np.isnan(v)]
        if not len(fin):
            return float("nan"), float("nan")
        return float(fin.min()), float(fin.max())

    def n_missing(self, name: str) -> int:
        """Points where field ``name`` is NaN (no value)."""
        return int(np.isnan(self.field(name)).sum())

    def default_field(self) -> Optional[str]:
        """The field to show when none is named: the first (by name) whose
        values are not all equal (NaN ignored), else the first field, else
        None."""
        names = sorted(self.fields)
        for name in names:
            lo, hi = self.field_range(name)
            if lo < hi:
                return name
        return names[0] if names else None

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_cells(self) -> int:
        return len(self.tets)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64: bounding-box minimum and maximum, user coordinates
        (read-only; computed once: every view of a sort asks for it)."""
        b = self.__dict__.get("_bounds")
        if b is None:
            b = self.__dict__["_bounds"] = readonly(
                np.stack([self.points.min(axis=0), self.points.max(axis=0)]))
        return b

    def to_local(self, xyz: ArrayLike) -> np.ndarray:
        """User coordinates -> recentred coordinates (float64)."""
        return np.asarray(xyz, dtype=np.float64) - self.offset

    def __repr__(self):
        f = ", ".join(self.fields) or "no fields"
        return f"TetMesh({self.n_points} points, {self.n_cells} tets, {f})"
