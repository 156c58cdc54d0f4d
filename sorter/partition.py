"""A k-d tree partition of a tetrahedral mesh into P convex pieces (numpy, no GL).

:func:`kd_partition` splits space recursively by axis-aligned planes until
there are ``P`` leaves (any ``P >= 1``): a node that must hold ``p`` leaves
gives ``p // 2`` to the side below its plane and the rest to the side above,
and puts the plane at that quantile of its cells' centroids along its longest
axis, so every leaf ends up with about ``m / P`` cells.  Cells that straddle a
plane are clipped exactly (:mod:`tetsprite.sorter.clip`), so the leaves are
disjoint, each is the mesh intersected with a box (convex where the mesh is
convex), and their union is the input mesh.

Because the leaves are separated by the tree's planes, their visibility order
follows from the view alone (:meth:`Partition.order`): at each node the side
the rays enter first comes first; orthographic: the side the view direction
points away from; perspective: the side the eye lies on.

Leaves of different subtrees can meet with T-junctions (a plane deeper in the
tree cuts the cells on one side of an upper plane only); that does not change
the image, because each leaf is rendered on its own and the field on the
shared plane is the same linear function from both sides.
"""

from dataclasses import dataclass, field as dc_field
from typing import Dict, List, Optional

import numpy as np

from .clip import clip_mesh

__all__ = ["Node", "Leaf", "Partition", "kd_partition", "split_value"]


@dataclass(frozen=True)
class Node:
    """An inner node: the plane ``x[axis] = value``; ``below`` and ``above``
    are child node indices, or ``~leaf`` (negative) for leaves."""

    axis: int
    value: float
    below: int
    above: int


@dataclass
class Leaf:
    """One piece: ``points (n, 3) float64``, ``tets (m, 4) int64``, ``fields``
    dict of ``(n,) float64``, ``source (m,) int64`` (input cell of each cell),
    ``box (2, 3) float64`` (the leaf's region; infinite where unbounded)."""

    points: np.ndarray
    tets: np.ndarray
    fields: Dict[str, np.ndarray]
    source: np.ndarray
    box: np.ndarray

    @property
    def n_cells(self) -> int:
        return len(self.tets)


@dataclass
class Partition:
    """P leaves and the tree of planes that separates them.

    nodes : list of :class:`Node` (``nodes[0]`` is the root; empty when P = 1)
    leaves : list of :class:`Leaf`, leaf ``i`` for rank ``i``
    n_cut : input-or-piece cells split, summed over all planes
    timings : seconds, ``partition`` (choosing planes) and ``clip``
    """

    nodes: List[Node]
    leaves: List[Leaf]
    n_cut: int = 0
    timings: Dict[str, float] = dc_field(default_factory=dict)

    @property
    def n_leaves(self) -> int:
        return len(self.leaves)

    def order(self, view_dir=None, eye=None) -> List[int]:
        """Leaf indices front to back for an orthographic ``view_dir`` or a
        perspective ``eye`` (user coordinates): at every node, rays meet the
        side below the plane first when ``view_dir[axis] > 0`` (orthographic)
        or ``eye[axis] < value`` (perspective)."""
        if (view_dir is None) == (eye is None):
            raise ValueError("order() needs exactly one of view_dir= or eye=")
        if not self.nodes:
            return [0]
        v = None if view_dir is None else np.asarray(view_dir, dtype=np.float64)
        e = None if eye is None else np.asarray(eye, dtype=np.float64)
        out: List[int] = []

        def walk(ref):
            if ref < 0:
                out.append(~ref)
                return
            nd = self.nodes[ref]
            below_first = v[nd.axis] >= 0 if v is not None else e[nd.axis] <= nd.value
            first, second = (nd.below, nd.above) if below_first else (nd.above, nd.below)
            walk(first)
            walk(second)

        walk(0)
        return out

    def order_for(self, cam) -> List[int]:
        """:meth:`order` for a tetsprite Camera."""
        return self.order(eye=cam.eye) if not cam.is_ortho else self.order(view_dir=cam.view_dir)


def split_value(points, tets, axis: int, fraction: float) -> float:
    """The plane position along ``axis`` that leaves about ``fraction`` of the
    cells (by centroid) below it.  Of the vertex coordinates on either side of
    that quantile and the midpoint between them, the one that cuts fewest
    cells is taken: on a structured grid the plane then runs through a layer
    of vertices and cuts nothing; elsewhere it keeps half a vertex gap from
    every vertex (no slivers thinner than that)."""
    x = points[:, axis]
    cx = x[tets].mean(axis=1)
    q = float(np.quantile(cx, fraction))
    u = np.unique(x)
    k = int(np.clip(np.searchsorted(u, q), 1, len(u) - 1))
    lo, hi = float(u[k - 1]), float(u[k])
    cands = [lo, 0.5 * (lo + hi), hi]
    xmin, xmax = x[tets].min(axis=1), x[tets].max(axis=1)
    m = len(tets)

    def cost(c):
        n_cut = int(((xmin < c) & (xmax > c)).sum())
        n_below = int((cx < c).sum())
        return n_cut + abs(n_below - fraction * m)

    return min(cands, key=cost)


def kd_partition(points, tets, n_leaves: int, fields: Optional[Dict[str, np.ndarray]] = None
                 ) -> Partition:
    """Partition the mesh ``points (n, 3) float64, tets (m, 4) int`` (with
    point ``fields``) into ``n_leaves`` pieces by a k-d tree; see the module
    docstring.  Every leaf keeps its own compact points."""
    import time
    if int(n_leaves) != n_leaves or n_leaves < 1:
        raise ValueError(f"n_leaves must be a positive integer, got {n_leaves!r}")
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    fields = {k: np.asarray(v, dtype=np.float64) for k, v in (fields or {}).items()}
    part = Partition(nodes=[], leaves=[None] * int(n_leaves))
    part.timings = {"partition": 0.0, "clip": 0.0}
    box0 = np.array([[-np.inf] * 3, [np.inf] * 3])

    def build(pts, cells, flds, src, box, p, first) -> int:
        if p == 1:
            part.leaves[first] = Leaf(pts, cells, flds, src, box)
            return ~first
        t0 = time.perf_counter()
        p_below = p // 2
        used = pts[np.unique(cells)] if len(cells) else pts
        ext = np.ptp(used, axis=0) if len(used) else np.zeros(3)
        axis = int(np.argmax(ext))
        if len(cells) and ext[axis] > 0:
            value = split_value(pts, cells, axis, p_below / p)
        else:
            value = float(used[0, axis]) if len(used) else 0.0
        part.timings["partition"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        res = clip_mesh(pts, cells, axis, value, flds)
        part.timings["clip"] += time.perf_counter() - t0
        part.n_cut += res.n_cut
        idx = len(part.nodes)
        part.nodes.append(None)
        bb, ba = box.copy(), box.copy()
        bb[1, axis] = value
        ba[0, axis] = value
        pb, tb, fb, sb = res.below
        pa, ta, fa, sa = res.above
        below = build(pb, tb, fb, src[sb], bb, p_below, first)
        above = build(pa, ta, fa, src[sa], ba, p - p_below, first + p_below)
        part.nodes[idx] = Node(axis, float(value), below, above)
        return idx

    build(points, tets, fields, np.arange(len(tets), dtype=np.int64), box0, int(n_leaves), 0)
    return part
