"""The numpy twin of every kernel stage: the specification and the test oracle.

Each function mirrors one kernel of ``kernels/`` with the same inputs and the
same outputs, written for clarity, and :class:`NumpyEngine` strings them
together behind the interface of the OpenCL engine
(:class:`~tetsprite.sorter.opencl.OpenCLEngine`): ``orient``,
``successors``, ``search`` and the two reads.  The driver
(:mod:`tetsprite.sorter.sort`) runs either engine through one path, and a
test can swap one for the other.
"""

import time

import numpy as np

from .constants import COUNT_MASK, DEC_AB, DEC_BA, DEC_NONE, GAMMA32 as _GAMMA32, GAMMA64, RELEASED_COUNT
from .view import Orthographic, Perspective

__all__ = ["GAMMA32", "GAMMA64", "orient", "decide64", "successors", "bfs",
           "release_candidate", "DEC_NONE", "DEC_AB", "DEC_BA", "NumpyEngine"]

GAMMA32 = np.float32(_GAMMA32)   # relative rounding bound of the float32 fast path


def _check_view(view):
    if not isinstance(view, (Orthographic, Perspective)):
        raise TypeError(f"expected an Orthographic or Perspective projection, got {view!r}")
    return isinstance(view, Perspective), view.vector


def decide64(topo, faces, view):
    """Float64 decision for the interior faces ``faces`` (k,) of ``topo`` seen
    in ``view`` (a :class:`Projection` in the recentred frame).

    Returns (k,) int8 in {DEC_AB, DEC_BA, DEC_NONE}; DEC_NONE when the value
    s = n . w (perspective: n . (p0 - e)) is within the float64 rounding bound,
    |s| <= GAMMA64 |e1| |e2| W (the face is edge-on to the view or its plane
    contains the eye), tested squared as the kernel does.
    """
    persp, w = _check_view(view)
    p0, a, b = topo.face_geometry(faces)
    # the kernel's expressions, operation by operation (kernels/decide.h)
    n = [a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
         a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]]
    if persp:
        q = [w[k] - p0[:, k] for k in range(3)]
        s = -(n[0] * q[0] + n[1] * q[1] + n[2] * q[2])
        g = GAMMA64 * (abs(w[0]) + abs(w[1]) + abs(w[2]) + np.abs(p0[:, 0]) + np.abs(p0[:, 1])
                       + np.abs(p0[:, 2]))
    else:
        s = n[0] * w[0] + n[1] * w[1] + n[2] * w[2]
        g = GAMMA64 * (abs(w[0]) + abs(w[1]) + abs(w[2]))
    aa = a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2]
    bb = b[:, 0] * b[:, 0] + b[:, 1] * b[:, 1] + b[:, 2] * b[:, 2]
    d = np.where(s > 0, DEC_AB, DEC_BA).astype(np.int8)
    d[s * s <= aa * bb * (g * g)] = DEC_NONE
    return d


def orient(topo, view, faces=None):
    """Kernel 1: one decision per interior face.

    Parameters
    ----------
    topo : Topology
    view : Orthographic or Perspective, in the recentred frame
    faces : None, or (k,) int indices of the faces to decide

    Returns
    -------
    dec : (nf,) (or (k,)) int8, +1 edge a -> b, -1 edge b -> a, 0 no edge
    """
    persp, w = _check_view(view)
    p = topo.plane32 if faces is None else topo.plane32[faces]
    v = w.astype(np.float32)
    t = [p[:, k] * v[k] for k in range(3)]
    if persp:
        s = p[:, 3] - (t[0] + t[1] + t[2])
        bound = GAMMA32 * (np.abs(t[0]) + np.abs(t[1]) + np.abs(t[2]) + np.abs(p[:, 3]))
    else:
        s = t[0] + t[1] + t[2]
        bound = GAMMA32 * (np.abs(t[0]) + np.abs(t[1]) + np.abs(t[2]))
    dec = np.where(s > 0, DEC_AB, DEC_BA).astype(np.int8)
    unsure = np.flatnonzero(np.abs(s) <= bound)
    if len(unsure):
        dec[unsure] = decide64(topo, unsure if faces is None else np.asarray(faces)[unsure], view)
    return dec


def successors(cface, dec):
    """Kernel 2: successor mask and in-degree of every cell.

    Parameters
    ----------
    cface : (m, 4) int32, ``(face << 1) | side`` per slot, -1 on the boundary
    dec : (nf,) int8 face decisions

    Returns
    -------
    indeg : (m,) int32, number of neighbours in front of the cell
    succ : (m,) uint8, bit j set when the neighbour across slot j is behind
    """
    valid = cface >= 0
    d = np.zeros(cface.shape, dtype=np.int8)
    d[valid] = dec[cface[valid] >> 1]
    is_a = (cface & 1) == 0
    front = (d != DEC_NONE) & ((d == DEC_AB) == is_a)
    behind = (d != DEC_NONE) & ~front
    succ = (front * (1 << np.arange(4))).sum(axis=1).astype(np.uint8)
    return behind.sum(axis=1).astype(np.int32), succ


def release_candidate(indeg, placed, depth_key):
    """The cell released to break a cycle: among the unplaced cells the one
    with the smallest current in-degree, then the smallest depth key (nearest
    the eye), then the smallest index.

    indeg : (m,) int; placed : (m,) bool; depth_key : callable(cells) -> float64;
    a ``depth_key.user_ids`` (m,) int attribute (a renumbered sort) makes
    "smallest index" the smallest user id, so that the rule does not depend
    on the internal numbering.
    """
    cand = np.flatnonzero(~placed)
    deg = indeg[cand]
    return release_among(cand[deg == deg.min()], depth_key)


def release_shares(words, per, items, k):
    """The numpy twin of kernels/release.cl: for each share g of the cell
    words ``words`` (m,) uint32 -- cells [g * per, min(m, (g + 1) * per)) --
    the smallest count of an unplaced cell (0xFFFFFFFF when none), how many
    cells of the share have it, and the first ``k`` of them in increasing id,
    each packed as id | successor mask << SUCC_SHIFT.

    Returns (best (items,) uint32, count (items,) int64, lists: ``items``
    arrays of uint32, at most ``k`` long each)."""
    words = np.asarray(words, dtype=np.uint32)
    c = words & np.uint32(COUNT_MASK)
    live = (c != 0) & (c < RELEASED_COUNT)
    v = np.where(live, c, np.uint32(0xFFFFFFFF))
    best = np.full(items, 0xFFFFFFFF, dtype=np.uint32)
    count = np.zeros(items, dtype=np.int64)
    lists = []
    for g in range(items):
        lo, hi = min(g * per, len(words)), min((g + 1) * per, len(words))
        ids = np.zeros(0, dtype=np.int64)
        if hi > lo and v[lo:hi].min() != 0xFFFFFFFF:
            best[g] = v[lo:hi].min()
            ids = lo + np.flatnonzero(v[lo:hi] == best[g])
        count[g] = len(ids)
        ids = ids[:k]
        lists.append((ids.astype(np.uint32) | (words[ids] & ~np.uint32(COUNT_MASK))))
    return best, count, lists


def release_among(cand, depth_key):
    """The rest of :func:`release_candidate`'s rule, over ``cand`` (k,) int,
    the unplaced cells of the smallest in-degree (k >= 1, any order): the
    smallest depth key, then the smallest (user) id."""
    cand = np.asarray(cand, dtype=np.int64)
    if len(cand) > 1:
        key = depth_key(cand)
        cand = cand[key == key.min()]
    ids = getattr(depth_key, "user_ids", None)
    if ids is not None:
        return int(cand[np.argmin(ids[cand])])
    return int(cand.min())


def bfs(nbr, succ, indeg, depth_key, extra=None):
    """Kernel 3: level-synchronous Kahn search, releasing cells on cycles.

    Parameters
    ----------
    nbr : (m, 4) int32, neighbour across each slot (-1 none)
    succ : (m,) uint8, successor bit mask per cell
    indeg : (m,) int, in-degree of each cell, extra edges included (not modified)
    depth_key : callable(cells (k,) int) -> (k,) float64, for releases
    extra : None or (xstart (m+1,), xsucc (k,)), a CSR of extra successors
        (the boundary edges of non-convex meshes)

    Returns
    -------
    order : (m,) int32, level_starts : (levels + 1,) int64, released : int
    """
    m = len(succ)
    indeg = np.array(indeg, dtype=np.int64)
    placed = np.zeros(m, dtype=bool)
    bits = 1 << np.arange(4)
    levels, starts, released = [], [0], 0
    frontier = np.flatnonzero(indeg == 0)
    while True:
        while len(frontier):
            levels.append(frontier)
            starts.append(starts[-1] + len(frontier))
            placed[frontier] = True
            has = (succ[frontier, None] & bits) != 0
            s = nbr[frontier][has]
            if extra is not None:
                xstart, xsucc = extra
                a, b = xstart[frontier], xstart[frontier + 1]
                s = np.concatenate([s, xsucc[_ranges(a, b)]])
            cells, hits = np.unique(s, return_counts=True)
            indeg[cells] -= hits
            frontier = cells[indeg[cells] == 0]
        if starts[-1] == m:
            break
        c = release_candidate(indeg, placed, depth_key)
        indeg[c] = 0
        released += 1
        frontier = np.array([c])
    order = np.concatenate(levels).astype(np.int32) if levels else np.zeros(0, np.int32)
    return order, np.asarray(starts, dtype=np.int64), released


def _ranges(a, b):
    """Concatenation of ``arange(a[i], b[i])`` over i, (sum(b - a),) int64."""
    n = b - a
    if not len(n) or n.sum() == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.repeat(a - np.concatenate([[0], np.cumsum(n)[:-1]]), n)
    return np.arange(n.sum()) + starts


class NumpyEngine:
    """The numpy twin behind the engine interface of the driver.

    ``orient(view)``, ``successors(extra)``, ``search(depth_key)`` ->
    (order, level_starts, released, seconds), ``read_decisions()`` and
    ``read_cells()``: exactly as :class:`~tetsprite.sorter.opencl.OpenCLEngine`,
    with host arrays for state.  ``seconds``: the view's stages (orient,
    successors, bfs) in wall time here, device time there.
    """

    name = "numpy (host)"

    def __init__(self, topo):
        self.topo = topo
        self._dec = self._indeg = self._succ = self._extra = self._boundary = None
        self._ids = None
        self._seconds = {}       # the stage times of the view under way

    def set_user_ids(self, ids):
        """Orders from :meth:`search` in the user's ids: ``ids`` (m,) int, the
        user id of each cell (a renumbered sort); None: cell ids."""
        self._ids = None if ids is None else np.asarray(ids, dtype=np.int32)

    def boundary_edges(self, grid):
        """The exact mode's boundary edges for ``grid``, the numpy pass
        (:func:`tetsprite.sorter.nonconvex.boundary_edges`): ``(src, dst, n_fragments)``."""
        from . import nonconvex
        if self._boundary is None:
            self._boundary = nonconvex.boundary_geometry(self.topo)
        return nonconvex.boundary_edges(self.topo, grid, self._boundary)

    def orient(self, view):
        """Kernel 1: decides every interior face for ``view`` (recentred frame)."""
        t = time.perf_counter()
        self._dec = orient(self.topo, view)
        self._seconds = {"orient": time.perf_counter() - t}

    def successors(self, extra=None):
        """Kernel 2: in-degrees (plus ``extra.indeg``) and successor masks.

        extra : None or an :class:`~tetsprite.sorter.nonconvex.ExtraEdges`
        """
        t = time.perf_counter()
        indeg, self._succ = successors(self.topo.cface, self._dec)
        self._indeg = indeg if extra is None else indeg + extra.indeg
        self._extra = extra
        self._seconds["successors"] = time.perf_counter() - t

    def search(self, depth_key):
        """Kernel 3 and the releases: ``(order (m,) int32, level_starts (k+1,)
        int64, released, seconds)``, ``seconds`` the time of each stage of
        the view (orient, successors, bfs); the order in user ids after
        :meth:`set_user_ids`."""
        t = time.perf_counter()
        extra = None if self._extra is None else (self._extra.start, self._extra.succ)
        order, starts, released = bfs(self.topo.nbr, self._succ, self._indeg, depth_key, extra)
        if self._ids is not None:
            order = np.take(self._ids, order)
        return order, starts, released, dict(self._seconds, bfs=time.perf_counter() - t)

    def read_decisions(self):
        """(nf,) int8, the face decisions of the last :meth:`orient`."""
        return self._dec.copy()

    def read_cells(self):
        """(indeg (m,) int32, extra edges included; succ (m,) uint8) of the last
        :meth:`successors`."""
        return self._indeg.astype(np.int32), self._succ.copy()
