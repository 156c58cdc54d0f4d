"""Rays through a tetrahedral mesh: which cells each ray crosses, in depth order.

Each face plane is computed once from its three vertices in ascending index
order, ``n = (p_b - p_a) x (p_c - p_a)``, ``d = n . p_a``, so the two cells
sharing a face use bit-identical planes: one cell's exit is exactly the next
cell's entry.  A ray lying in a face plane (a face seen edge-on: axis-aligned
views of grids have thousands, and pixel rays may run exactly along grid
edges) is assigned as if it were displaced by one fixed infinitesimal vector,
the same for every plane, so exactly one of the cells around that face or
edge gets it: no gap, no double count.

Rays that share a direction (orthographic) or an origin (perspective) are
binned by their footprint on a plane across the view; a tet is tested only
against the rays whose footprint falls in its projected bounding box.  Other
ray sets are tested against every tet (slow, but right).

This is the geometry behind the exact reference renderer and the ray-order
check of a visibility order (``sorter.check.ray_order_violations``).
"""

import numpy as np

from .memory import check_memory
from .mesh import orientations

__all__ = ["ray_cells", "tet_planes", "trace"]

# Face i of a tet is opposite its vertex i, its vertices in increasing local
# order.  For a positively oriented cell the normal (p1 - p0) x (p2 - p0) of
# that order points out of the cell for faces 0 and 2, into it for 1 and 3.
_FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
_ODD_FACE_SIGN = np.array([1, -1, 1, -1], dtype=np.int8)
_CANDIDATES_PER_CHUNK = 400_000


#: Bytes held per candidate (ray, cell) pair at the end of :func:`trace`.
CROSSING_BYTES = 70

def _dot3(a, b):
    """Component-wise dot product over the last axis, in a fixed order (so that
    equal inputs give bit-identical results wherever they occur)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def tet_planes(points, tets):
    """Canonical face planes of each cell.

    points : (n, 3) float64; tets : (m, 4) int
    Returns n (m, 4, 3) float64, d (m, 4) float64 and sign (m, 4) int8: face
    ``i`` (opposite vertex ``i``) is ``n . x = d`` with ``n`` from the face's
    vertices in ascending index order; ``sign`` is +1 where ``n`` points out
    of the cell, -1 where it points in.  ``-sign * (n . x - d)`` is six times
    the cell's volume times the barycentric coordinate of ``x`` for vertex ``i``.

    The signs follow from the cell's orientation (the sign of its volume,
    decided once per cell, exactly: :func:`~tetsprite.sorter.mesh.orientations`) and the parity of the sort that puts each face's
    vertices in ascending order -- never from evaluating a plane at the
    opposite vertex, which rounding gets wrong for slivers (a nearly flat
    cell would then show four exits and no entry).  So the four faces of a
    cell always agree, and two cells sharing a face see it with opposite
    signs.
    """
    tets = np.asarray(tets)
    ids = np.sort(tets[:, _FACES], axis=-1)                       # (m, 4, 3)
    p = points[ids]                                               # (m, 4, 3, 3)
    n = np.cross(p[..., 1, :] - p[..., 0, :], p[..., 2, :] - p[..., 0, :])
    d = _dot3(n, p[..., 0, :])
    # The canonical normal differs from the local-order one by the parity of
    # the sort; the local-order one is outward by _ODD_FACE_SIGN.
    t = tets[:, _FACES]                                           # (m, 4, 3) global ids
    inversions = ((t[..., 0] > t[..., 1]).astype(np.int8) + (t[..., 0] > t[..., 2])
                  + (t[..., 1] > t[..., 2]))
    outward_if_positive = np.where(inversions % 2 == 0, 1, -1) * _ODD_FACE_SIGN
    sign = outward_if_positive * np.where(orientations(points, tets) < 0, -1, 1)[:, None]
    return n, d, sign.astype(np.int8)


def _basis(f):
    """Two unit vectors (3,) float64 completing unit ``f`` to an orthonormal frame."""
    a = np.eye(3)[int(np.argmin(np.abs(f)))]
    e1 = np.cross(f, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(f, e1)


def _footprints(points, tets, origins, dirs, tmin):
    """Footprints of rays (k, 2) and bounding boxes of tets (m, 2, 2) (lo, hi)
    in a common 2D chart, and a (m,) bool mask of tets that can be hit; None
    footprints when the rays share neither a direction nor an origin."""
    m = len(tets)
    keep = np.ones(m, dtype=bool)
    vert = points[tets]                                           # (m, 4, 3)
    if np.ptp(dirs, axis=0).max() == 0:
        f = dirs[0] / np.linalg.norm(dirs[0])
        e1, e2 = _basis(f)
        xy = np.stack([origins @ e1, origins @ e2], axis=-1)
        pv = np.stack([vert @ e1, vert @ e2], axis=-1)            # (m, 4, 2)
        lo, hi = pv.min(axis=1), pv.max(axis=1)
    elif np.ptp(origins, axis=0).max() == 0:
        f = dirs.mean(axis=0)
        nf = np.linalg.norm(f)
        if nf == 0 or (dirs @ (f / nf) / np.linalg.norm(dirs, axis=1)).min() < 0.05:
            return None, None, keep
        f /= nf
        e1, e2 = _basis(f)
        dz = dirs @ f
        xy = np.stack([dirs @ e1 / dz, dirs @ e2 / dz], axis=-1)
        box = _cone_boxes(vert - origins[0], f, e1, e2, rays_only=tmin is not None and tmin >= 0)
        behind = np.isnan(box[:, 0, 0])
        keep &= ~behind
        box[behind] = 0.0
        lo, hi = box[:, 0], box[:, 1]
    else:
        return None, None, keep
    with np.errstate(invalid="ignore"):
        pad = 1e-9 * (hi - lo) + 1e-12 * np.maximum(np.abs(lo), np.abs(hi)) + 1e-300
    pad = np.where(np.isfinite(pad), pad, 0.0)
    return xy, np.stack([lo - pad, hi + pad], axis=1), keep


def _cone_boxes(q, f, e1, e2, rays_only):
    """Bounding boxes (m, 2, 2) of tets seen from the origin, in the chart
    ``(x / z, y / z)`` with ``x, y, z`` the coordinates along ``e1, e2, f``.

    q : (m, 4, 3) float64, vertices relative to the common ray origin.
    rays_only: the rays are half-lines ``t >= 0``; the footprint is then the
    cone over the tet, ``conv{q_i / z_i : z_i > 0} + cone(R)`` with recession
    directions ``R`` from vertices on the plane ``z = 0`` and from pairs of
    vertices on either side of it; the box is infinite wherever a recession
    direction points.  Tets wholly behind the origin get NaN boxes.  For
    whole lines, tets crossing ``z = 0`` get infinite boxes.
    """
    x, y, z = q @ e1, q @ e2, q @ f                               # (m, 4) each
    eps = 1e-12 * (np.abs(q).max() + 1e-300)
    pos, neg = z > eps, z < -eps
    zero = ~pos & ~neg
    if not rays_only:
        cross = ~pos.all(axis=1) & ~neg.all(axis=1)
        safe = np.where(cross[:, None], 1.0, z)
        px, py = x / safe, y / safe
        box = np.stack([np.stack([px.min(1), py.min(1)], -1), np.stack([px.max(1), py.max(1)], -1)], 1)
        box[cross, 0], box[cross, 1] = -np.inf, np.inf
        return box
    safe = np.where(pos, z, 1.0)
    px, py = x / safe, y / safe
    lo = np.stack([np.where(pos, px, np.inf).min(1), np.where(pos, py, np.inf).min(1)], -1)
    hi = np.stack([np.where(pos, px, -np.inf).max(1), np.where(pos, py, -np.inf).max(1)], -1)
    # Recession directions: (4 zero-plane vertices + 16 pairs, m, 2).
    rx, ry, ok = [x.T], [y.T], [zero.T]
    for i in range(4):
        for j in range(4):
            rx.append(z[:, i] * x[:, j] - z[:, j] * x[:, i])
            ry.append(z[:, i] * y[:, j] - z[:, j] * y[:, i])
            ok.append(pos[:, i] & neg[:, j])
    rx, ry, ok = np.vstack(rx), np.vstack(ry), np.vstack(ok)
    lo[:, 0] = np.where((ok & (rx < 0)).any(0), -np.inf, lo[:, 0])
    hi[:, 0] = np.where((ok & (rx > 0)).any(0), np.inf, hi[:, 0])
    lo[:, 1] = np.where((ok & (ry < 0)).any(0), -np.inf, lo[:, 1])
    hi[:, 1] = np.where((ok & (ry > 0)).any(0), np.inf, hi[:, 1])
    none = ~pos.any(axis=1)
    # No vertex in front: wholly behind (culled) or touching the origin's plane.
    full = none & zero.any(axis=1)
    lo[full], hi[full] = -np.inf, np.inf
    box = np.stack([lo, hi], axis=1)
    box[none & ~full] = np.nan
    return box


class _Bins:
    """Rays binned on a uniform 2D grid by footprint (CSR by bin)."""

    def __init__(self, xy):
        k = len(xy)
        self.lo = xy.min(axis=0)
        ext = xy.max(axis=0) - self.lo
        big = float(ext.max())
        if big == 0:
            cell = 1.0
        else:
            cell = max(np.sqrt(2.0 * ext[0] * ext[1] / k), 2.0 * big / k)
        nx, ny = (np.floor(ext / cell) + 1).astype(np.int64)
        while nx * ny > 4 * k + 16:
            cell *= 1.5
            nx, ny = (np.floor(ext / cell) + 1).astype(np.int64)
        self.cell, self.nx, self.ny = cell, int(nx), int(ny)
        b = self.bin_xy(xy, np.floor)
        ids = b[:, 1] * self.nx + b[:, 0]
        self.order = np.argsort(ids, kind="stable")
        counts = np.bincount(ids, minlength=self.nx * self.ny)
        self.counts = counts
        self.start = np.cumsum(counts) - counts
        sat = np.zeros((self.ny + 1, self.nx + 1), dtype=np.int64)
        sat[1:, 1:] = counts.reshape(self.ny, self.nx).cumsum(0).cumsum(1)
        self.sat = sat
        self.hi = xy.max(axis=0)

    def bin_xy(self, p, rnd):
        with np.errstate(invalid="ignore"):
            g = rnd((p - self.lo) / self.cell)
        g = np.clip(np.nan_to_num(g, nan=0.0, posinf=1e18, neginf=-1e18), 0,
                    np.array([self.nx - 1, self.ny - 1]))
        return g.astype(np.int64)

    def rects(self, box):
        """Bin rectangles (m, 2) lo, (m, 2) hi inclusive, and candidate counts (m,)."""
        b0, b1 = self.bin_xy(box[:, 0], np.floor), self.bin_xy(box[:, 1], np.floor)
        s = self.sat
        cand = s[b1[:, 1] + 1, b1[:, 0] + 1] - s[b0[:, 1], b1[:, 0] + 1] \
            - s[b1[:, 1] + 1, b0[:, 0]] + s[b0[:, 1], b0[:, 0]]
        outside = ((box[:, 1] < self.lo) | (box[:, 0] > self.hi)).any(axis=1)
        return b0, b1, np.where(outside, 0, cand)

    def candidates(self, tet_ids, b0, b1):
        """Candidate pairs for tets ``tet_ids`` with bin rects b0, b1: ray ids and
        positions in ``tet_ids``, (q,) int64 each."""
        w = b1[:, 0] - b0[:, 0] + 1
        nb = w * (b1[:, 1] - b0[:, 1] + 1)
        t = np.repeat(np.arange(len(tet_ids)), nb)
        j = np.arange(len(t)) - np.repeat(np.cumsum(nb) - nb, nb)
        bins = (b0[t, 1] + j // w[t]) * self.nx + b0[t, 0] + j % w[t]
        cnt = self.counts[bins]
        pair = np.repeat(np.arange(len(bins)), cnt)
        r = np.arange(len(pair)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        return self.order[self.start[bins[pair]] + r], t[pair]


def _clip(planes, vals, origins, dirs, rays, cells, tmin, scale_pts):
    """Exact ray-tet clipping of candidate pairs.

    planes : :func:`tet_planes` of some cells; vals : (c, 4) float64 their
    vertex values or None; rays, cells : (q,) int64 candidate pairs (cells
    index ``planes``); scale_pts : float, the mesh's coordinate magnitude.

    Returns hit (q,) bool and, for the hits, t_enter, t_exit, s_enter,
    s_exit (h,) float64 (the field values are None without ``vals``).
    """
    n, d, sg = planes[0][cells], planes[1][cells], planes[2][cells]
    o, v = origins[rays][:, None, :], dirs[rays][:, None, :]
    a = _dot3(n, o) - d                                           # (q, 4)
    b = _dot3(n, v)
    sg = sg.astype(np.float64)
    # A ray lying in a face plane (to rounding) is decided as if displaced by
    # (e1, e2, e3), e1 >> e2 >> e3 > 0: it is on the side of the first non-zero
    # component of n.  One displacement for all planes keeps the decisions of
    # the cells around an edge consistent: exactly one of them gets the ray.
    nn = np.sqrt(_dot3(n, n))
    scale = np.abs(o).max(axis=-1) + scale_pts
    inplane = (np.abs(b) <= 1e-13 * nn * np.abs(v).max(axis=-1)) & (np.abs(a) <= 1e-13 * nn * scale)
    lex = np.where(n[..., 0] != 0, np.sign(n[..., 0]),
                   np.where(n[..., 1] != 0, np.sign(n[..., 1]), np.sign(n[..., 2])))
    parallel = inplane | (b == 0)
    slope = np.where(parallel, 0.0, -sg * b)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = -a / b
    t_in = np.where(slope > 0, t, -np.inf).max(axis=1)
    t_out = np.where(slope < 0, t, np.inf).min(axis=1)
    if tmin is not None:
        t_in = np.maximum(t_in, tmin)
    par_ok = np.where(inplane, sg * lex < 0, np.where(parallel, -sg * a > 0, True)).all(axis=1)
    # Crossings shorter than rounding (a ray through a vertex or along an edge
    # grazes the cells around it) are dropped: they carry nothing.
    min_len = 1e-12 * scale[:, 0] / np.abs(v[:, 0]).max(axis=-1)
    # A crossing needs an entry and an exit: a ray seeing no entering face (a
    # flat sliver whose faces all lie within rounding of the ray) misses it.
    hit = par_ok & (t_out - t_in > min_len) & np.isfinite(t_in) & np.isfinite(t_out)
    t_in, t_out = t_in[hit], t_out[hit]
    if vals is None:
        return hit, t_in, t_out, None, None
    val = vals[cells[hit]]                                        # (h, 4)
    w0, sl = (-sg * a)[hit], slope[hit]

    def field_at(tt):
        # Barycentric weights along the ray, normalised by their own sum.
        w = np.maximum(w0 + tt[:, None] * sl, 0.0)
        tot = w.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(tot > 0, (w * val).sum(axis=1) / tot, val.mean(axis=1))

    return hit, t_in, t_out, field_at(t_in), field_at(t_out)


def trace(mesh, origins, dirs, tmin, values=None, progress=False):
    """All (ray, cell) crossings of rays in the mesh's local coordinates.

    origins, dirs : (k, 3) float64 (local coordinates)
    Returns ray (q,) int64, cell (q,) int32, t_enter, t_exit (q,) float64 and,
    with ``values`` (n,) float64, s_enter, s_exit (q,) float64 (else None),
    sorted by (ray, t_enter, t_exit).
    """
    points, tets = mesh.local_points, mesh.tets
    m, k = len(tets), len(origins)
    scale_pts = float(np.abs(points).max())
    xy, box, keep = _footprints(points, tets, origins, dirs, tmin)
    if xy is None:
        xy = np.zeros((k, 2))
        box = np.tile(np.array([[-np.inf, -np.inf], [np.inf, np.inf]]), (m, 1, 1))
    bins = _Bins(xy)
    b0, b1, cand = bins.rects(box)
    cand = np.where(keep, cand, 0)
    live = np.flatnonzero(cand > 0)
    csum = np.cumsum(cand[live])
    if len(csum):     # every candidate pair may be a crossing of 6 float64 columns, sorted
        check_memory(CROSSING_BYTES * int(csum[-1]), f"tracing {k:,} rays through "
                     f"{m:,} cells ({int(csum[-1]):,} candidate crossings)",
                     "use fewer rays (a smaller image)")
    # Chunks of tets holding about _CANDIDATES_PER_CHUNK candidate pairs each.
    cuts = np.searchsorted(csum, np.arange(1, csum[-1] // _CANDIDATES_PER_CHUNK + 1)
                           * _CANDIDATES_PER_CHUNK) if len(csum) else np.array([], int)
    edges = np.unique(np.concatenate([[0], cuts + 1, [len(live)]]).clip(0, len(live)))
    out = []
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(edges) - 1, desc="reference rays", unit="chunk")
    for c0, c1 in zip(edges[:-1], edges[1:]):
        ids = live[c0:c1]
        rays, loc = bins.candidates(ids, b0[ids], b1[ids])
        inside = ((xy[rays] >= box[ids[loc], 0]) & (xy[rays] <= box[ids[loc], 1])).all(axis=1)
        rays, loc = rays[inside], loc[inside]
        planes = tet_planes(points, tets[ids])
        vals = values[tets[ids]] if values is not None else None
        hit, t0, t1, s0, s1 = _clip(planes, vals, origins, dirs, rays, loc, tmin, scale_pts)
        out.append([rays[hit], ids[loc[hit]], t0, t1] + ([s0, s1] if values is not None else []))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    ncol = 6 if values is not None else 4
    cols = [np.concatenate([o[i] for o in out]) if out else np.zeros(0) for i in range(ncol)]
    ray = cols[0].astype(np.int64)
    order = np.lexsort((cols[3], cols[2], ray))
    res = [ray[order], cols[1].astype(np.int32)[order]] + [c[order].astype(np.float64) for c in cols[2:]]
    if values is None:
        res += [None, None]
    return tuple(res)


def _rays_array(origins, directions):
    o = np.asarray(origins, dtype=np.float64)
    v = np.asarray(directions, dtype=np.float64)
    if o.shape[-1:] != (3,) or v.shape[-1:] != (3,):
        raise ValueError(f"origins and directions must have shape (..., 3), got {o.shape}, {v.shape}")
    o, v = np.broadcast_arrays(o, v)
    o, v = o.reshape(-1, 3), v.reshape(-1, 3)
    if not (np.isfinite(o).all() and np.isfinite(v).all()):
        raise ValueError("ray origins and directions must be finite")
    if (np.abs(v).max(axis=1) == 0).any() if len(v) else False:
        raise ValueError("a ray direction has zero length")
    return o, v


def ray_cells(mesh, origins, directions, tmin=None):
    """The cells each ray crosses, sorted by depth (CSR).

    Parameters
    ----------
    mesh : TetMesh
    origins, directions : (..., 3) float, user coordinates; directions need
        not be unit (``t`` is then in units of their length).
    tmin : float or None
        Rays start at ``t = tmin`` (0 for rays from an eye); None: whole lines.

    Returns
    -------
    starts : (k + 1,) int64, ray ``r``'s crossings are ``starts[r]:starts[r+1]``
        (rays in the C order of ``origins``' leading axes)
    cells : (q,) int32
    t_enter, t_exit : (q,) float64, ``t_enter < t_exit``, ascending ``t_enter`` per ray
    """
    o, v = _rays_array(origins, directions)
    ray, cell, t0, t1, _, _ = trace(mesh, mesh.to_local(o), v, tmin)
    return np.searchsorted(ray, np.arange(len(o) + 1)), cell, t0, t1


