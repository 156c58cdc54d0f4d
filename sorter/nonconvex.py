"""Exact visibility for non-convex and disconnected meshes (image-space MPVO).

MPVO's adjacency graph orders cells that share faces; across a concavity, or
between two pieces of a mesh, a ray leaves the mesh through a boundary face
and enters it again through another, and nothing in the graph orders the two
cells.  Following Cook, Max, Silva & Williams (2004, "Image-space visibility
ordering for cell projection volume rendering of unstructured data"), the
boundary faces are scan-converted at the rendering resolution: per pixel the
boundary fragments are sorted by depth, and for every fragment where the ray
*exits* the mesh followed by one where it *enters* it again, an edge is added
from the exiting cell to the entering cell.  With these edges an order
satisfies every sampled ray: consecutive cells along a ray share a face (an
adjacency edge) or meet across a gap (a boundary edge).  Cells that overlap
cyclically along the view now form cycles, which the search breaks by
releasing cells, as any cycle.

Why this rather than an XMPVO-style sweep: the extra edges feed the same
device search unchanged (a list of extra successors), the cost is one
rasterisation of the boundary per view, and exactness is defined by exactly
the rays the renderer draws.

:func:`boundary_edges` here is the numpy pass: the oracle, and the pass of
the numpy engine.  The OpenCL engine runs the same pass on the device
(:mod:`tetsprite.sorter.boundary_cl`); both share the host part,
:func:`project_boundary`, and give the same edges.

Both passes leave out, before rasterising, the parts of boundary faces that
cannot take part in any edge (:mod:`tetsprite.sorter.boundary_cull`: per
tile of the image, no exit in front of an entry face, no entry behind an
exit face); ``boundary_edges(..., cull=False)`` is the plain pass that
rasterises every face whole, the reference of that cull.

``depth_order_edges`` is the MPVONC-style heuristic: the cells behind
front-facing boundary faces are chained in the depth order of those faces'
centroids (the order in which MPVONC releases sources); no resolution, and
no guarantee.
"""

from typing import NamedTuple, Optional

import numpy as np

from . import twin
from .view import Perspective, local_projection
from .view.vectors import dot3

__all__ = ["boundary_edges", "boundary_geometry", "project_boundary", "project_points",
           "view_constants", "depth_order_edges", "extra_edges", "ExtraEdges", "BoundaryGeometry",
           "ProjectedBoundary", "ViewConstants"]


class ExtraEdges:
    """Extra successors of the search: the edges ``src[i] -> succ[i]``
    among ``m`` cells, made by :func:`extra_edges`.

    Two forms, both from the same edges, so that a view costs in proportion
    to its ``k`` edges rather than to the ``m`` cells:

    - sparse, what the OpenCL engine uploads: ``src`` (k,) int32 ascending,
      ``succ`` (k,) int32 the target of each (in the given order among the
      edges of one source), ``dst`` (k,) int32 the targets ascending;
    - dense, what the numpy engine reads, computed on first use: ``start``
      (m+1,) int32 the CSR row starts (the targets of cell ``c`` are
      ``succ[start[c]:start[c + 1]]``) and ``indeg`` (m,) int32 the extra
      in-degree of each cell.
    """

    __slots__ = ("m", "src", "succ", "dst", "_start", "_indeg")

    def __init__(self, m, src, succ, dst):
        self.m, self.src, self.succ, self.dst = int(m), src, succ, dst
        self._start = self._indeg = None

    def __len__(self):
        return len(self.src)

    @property
    def start(self):
        if self._start is None:
            self._start = np.searchsorted(self.src, np.arange(self.m + 1)).astype(np.int32)
        return self._start

    @property
    def indeg(self):
        if self._indeg is None:
            self._indeg = np.bincount(self.dst, minlength=self.m).astype(np.int32)
        return self._indeg


_CHUNK = 2_000_000   # candidate (triangle, pixel) pairs per rasterisation chunk


class BoundaryGeometry(NamedTuple):
    """The boundary faces of a mesh, the view-independent part of the
    boundary pass (computed once per mesh by :func:`boundary_geometry`).

    tri : (nb, 3, 3) float64, the outward-oriented boundary triangles (user
    coordinates); cells : (nb,) int32, the cell behind each; normal : (nb, 3)
    float64, ``(p1 - p0) x (p2 - p0)`` (outward, not normalised); bound :
    (nb,) float64, the rounding bound below which a face counts as edge-on;
    size : float, the diagonal of the mesh's bounding box; points : (nv, 3)
    float64, the boundary's vertices, and corner : (nb, 3) int64, each
    triangle's corners among them (a view projects each vertex once).
    """
    tri: np.ndarray
    cells: np.ndarray
    normal: np.ndarray
    bound: np.ndarray
    size: float
    points: np.ndarray
    corner: np.ndarray


class ProjectedBoundary(NamedTuple):
    """The boundary triangles of one view that face the eye or away from it,
    in pixel coordinates: x, y, z (k, 3) float64 (depth along the view, from
    the eye in perspective, triangles clipped at the near plane there);
    cells (k,) int32; facing (k,) int8, +1 where a ray leaves the mesh
    through the triangle, -1 where it enters."""
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    cells: np.ndarray
    facing: np.ndarray


def boundary_geometry(topo) -> BoundaryGeometry:
    """The :class:`BoundaryGeometry` of a :class:`Topology`."""
    mesh = topo.mesh
    ids = topo.boundary_triangles()
    tri = mesh.points[ids]                                 # (nb, 3, 3) user coordinates
    p0, p1, p2 = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(p1 - p0, p2 - p0)                         # outward normals
    bound = np.linalg.norm(n, axis=1) * (np.abs(p0).sum(axis=1) + 1.0) * 1e-14
    size = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    verts, corner = np.unique(ids, return_inverse=True)
    return BoundaryGeometry(tri, topo.boundary_cells(), n, bound, size, mesh.points[verts],
                            corner.reshape(ids.shape).astype(np.int64))


class ViewConstants(NamedTuple):
    """What the boundary pass needs of a :class:`PixelGrid`: origin (the image
    centre, or the eye), right, up, forward ((3,) tuples of floats, the
    camera's basis), sx, sy (:attr:`PixelGrid.half_extent`), width, height,
    persp.  The numpy pass and the device pass project with these numbers."""
    origin: tuple
    right: tuple
    up: tuple
    forward: tuple
    sx: float
    sy: float
    width: int
    height: int
    persp: bool


_last_view = [None, None]     # the last grid and its constants (views repeat)


def view_constants(grid) -> ViewConstants:
    """The :class:`ViewConstants` of ``grid`` (the last one memoised)."""
    if _last_view[0] == grid:
        return _last_view[1]
    right, up, f = grid.camera.basis()
    sx, sy = grid.half_extent
    vc = ViewConstants(*(tuple(float(c) for c in v) for v in (grid.origin, right, up, f)),
                       float(sx), float(sy), int(grid.width), int(grid.height), bool(grid.persp))
    _last_view[:] = [grid, vc]
    return vc


def _dot(a0, a1, a2, v):
    """a0 * v[0] + a1 * v[1] + a2 * v[2], elementwise in this order (the device
    pass evaluates the same expression, operation for operation)."""
    return a0 * v[0] + a1 * v[1] + a2 * v[2]


def _facing(geom, vc):
    """+1 where the ray leaves the mesh through the boundary face (back-facing),
    -1 where it enters (front-facing), 0 edge-on; (nb,) int8."""
    n, p0 = geom.normal, geom.tri[:, 0]
    if vc.persp:
        o = vc.origin
        s = n[:, 0] * (p0[:, 0] - o[0]) + n[:, 1] * (p0[:, 1] - o[1]) + n[:, 2] * (p0[:, 2] - o[2])
    else:
        s = _dot(n[:, 0], n[:, 1], n[:, 2], vc.forward)
    return np.where(s > geom.bound, 1, np.where(s < -geom.bound, -1, 0)).astype(np.int8)


def project_points(p, vc: ViewConstants):
    """Points (k, 3) float64 (user coordinates) -> pixel coordinates x, y and
    depth z, (k,) float64 each, as :meth:`PixelGrid.project` defines them,
    evaluated elementwise in a fixed order (the device pass's order)."""
    o = vc.origin
    q0, q1, q2 = p[:, 0] - o[0], p[:, 1] - o[1], p[:, 2] - o[2]
    a, b, z = _dot(q0, q1, q2, vc.right), _dot(q0, q1, q2, vc.up), _dot(q0, q1, q2, vc.forward)
    if vc.persp:
        with np.errstate(divide="ignore", invalid="ignore"):
            a, b = a / z, b / z
    return (a / vc.sx + 1.0) * 0.5 * vc.width, (1.0 - b / vc.sy) * 0.5 * vc.height, z


def _clip_near(tri, z, front, near):
    """Perspective: the triangles (n, 3, 3) that straddle the plane depth =
    near (corner depths z (n, 3), front = z > near) clipped to it: each
    becomes the polygon of its corners in front and its edges' crossings
    (in edge order), fanned from its first point into one or two triangles.
    Returns the triangles (n', 3, 3) in the order of the originals and how
    many each gave (n,) int64."""
    n = len(tri)
    poly = np.empty((n, 4, 3))
    cnt = np.zeros(n, dtype=np.int64)
    for i in range(3):                      # the three edges, each for every triangle
        k = (i + 1) % 3
        a, b, za, zb = tri[:, i], tri[:, k], z[:, i], z[:, k]
        here = np.flatnonzero(front[:, i])
        poly[here, cnt[here]] = a[here]
        cnt[here] += 1
        cross = np.flatnonzero(front[:, i] != front[:, k])
        ac, bc, zac, zbc = a[cross], b[cross], za[cross], zb[cross]
        poly[cross, cnt[cross]] = ac + (bc - ac) * (near - zac)[:, None] / (zbc - zac)[:, None]
        cnt[cross] += 1
    two = cnt == 4
    first = np.arange(n) + np.concatenate([[0], np.cumsum(two)[:-1]])
    out = np.empty((n + int(two.sum()), 3, 3))
    out[first] = poly[:, :3]
    out[first[two] + 1] = poly[two][:, [0, 2, 3]]
    return out, 1 + two.astype(np.int64)


def project_boundary(geom: BoundaryGeometry, grid) -> ProjectedBoundary:
    """The boundary of one view (:class:`ProjectedBoundary`) from the mesh's
    :class:`BoundaryGeometry` and a :class:`PixelGrid`: the host part of the
    boundary pass, shared by the numpy pass and the device pass.  Each
    boundary vertex is projected once; in perspective, triangles wholly
    behind the near plane (depth 1e-9 of the mesh's size) are dropped and
    straddling ones clipped to it, placed after the others."""
    vc = view_constants(grid)
    facing = _facing(geom, vc)
    use = np.flatnonzero(facing != 0)
    cells, facing = geom.cells[use], facing[use]
    corner = geom.corner[use]
    X, Y, Z = project_points(geom.points, vc)
    x, y, z = X[corner], Y[corner], Z[corner]
    if grid.persp:
        near = 1e-9 * geom.size
        front = z > near
        keep = front.all(axis=1)
        if not keep.all():
            part = np.flatnonzero(front.any(axis=1) & ~keep)
            tri, reps = _clip_near(geom.tri[use[part]], z[part], front[part], near)
            cx, cy, cz = (v.reshape(-1, 3) for v in project_points(tri.reshape(-1, 3), vc))
            x, y, z = (np.concatenate([v[keep], c]) for v, c in ((x, cx), (y, cy), (z, cz)))
            cells = np.concatenate([cells[keep], np.repeat(cells[part], reps)])
            facing = np.concatenate([facing[keep], np.repeat(facing[part], reps)])
    return ProjectedBoundary(x, y, z, np.ascontiguousarray(cells, dtype=np.int32), facing)


def pixel_boxes(x, y, w, h):
    """The pixel centres each projected triangle's bounding box holds, in an
    image of ``w`` x ``h`` pixels: columns ``i0..i1``, rows ``j0..j1``, each
    (k,) int64 (empty where ``i1 < i0`` or ``j1 < j0``), from x, y (k, 3)."""
    lo, hi = np.minimum, np.maximum          # (cheaper than np.clip on small arrays)
    xmin, xmax = lo(lo(x[:, 0], x[:, 1]), x[:, 2]), hi(hi(x[:, 0], x[:, 1]), x[:, 2])
    ymin, ymax = lo(lo(y[:, 0], y[:, 1]), y[:, 2]), hi(hi(y[:, 0], y[:, 1]), y[:, 2])
    i0 = lo(hi(np.ceil(xmin - 0.5), 0), w).astype(np.int64)
    i1 = lo(hi(np.floor(xmax - 0.5), -1), w - 1).astype(np.int64)
    j0 = lo(hi(np.ceil(ymin - 0.5), 0), h).astype(np.int64)
    j1 = lo(hi(np.floor(ymax - 0.5), -1), h - 1).astype(np.int64)
    return i0, i1, j0, j1


def _fragments(x, y, z, cells, facing, grid, boxes=None):
    """Pixel-centre coverage of projected triangles (k, 3) -> fragments
    (pixel (q,) int64, depth (q,), cell (q,), facing (q,)), in the order of
    the triangles.  Coverage is inclusive on edges (a ray through an edge
    sees both triangles).  ``boxes``: the pixel boxes to test, (tri, i0, i1,
    j0, j1) (n,) int64 each in triangle order (box b holds pixels of
    triangle tri[b]); None: each triangle's :func:`pixel_boxes`."""
    w, h = grid.width, grid.height
    if boxes is None:
        i0, i1, j0, j1 = pixel_boxes(x, y, w, h)
        of = np.arange(len(i0))
    else:
        of, i0, i1, j0, j1 = boxes
    nw, nh = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    area = nw * nh
    live = np.flatnonzero(area > 0)
    csum = np.cumsum(area[live])
    cuts = np.searchsorted(csum, np.arange(_CHUNK, csum[-1] if len(csum) else 0, _CHUNK))
    bounds = np.unique(np.concatenate([[0], cuts + 1, [len(live)]]).clip(0, len(live)))
    out = []
    inv_z = 1.0 / z if grid.persp else None
    for a, b in zip(bounds[:-1], bounds[1:]):
        t = live[a:b]
        cnt = area[t]
        bb = np.repeat(t, cnt)
        local = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        pi = i0[bb] + local % nw[bb]
        pj = j0[bb] + local // nw[bb]
        tt = of[bb]
        px, py = pi + 0.5, pj + 0.5
        X, Y = x[tt], y[tt]
        # barycentric coordinates from edge functions
        e0 = (X[:, 2] - X[:, 1]) * (py - Y[:, 1]) - (Y[:, 2] - Y[:, 1]) * (px - X[:, 1])
        e1 = (X[:, 0] - X[:, 2]) * (py - Y[:, 2]) - (Y[:, 0] - Y[:, 2]) * (px - X[:, 2])
        e2 = (X[:, 1] - X[:, 0]) * (py - Y[:, 0]) - (Y[:, 1] - Y[:, 0]) * (px - X[:, 0])
        tot = e0 + e1 + e2
        inside = (tot != 0) & (((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0)))
        tt, pi, pj = tt[inside], pi[inside], pj[inside]
        l0, l1, l2 = (e[inside] / tot[inside] for e in (e0, e1, e2))
        if grid.persp:
            iz = l0 * inv_z[tt, 0] + l1 * inv_z[tt, 1] + l2 * inv_z[tt, 2]
            depth = 1.0 / iz
        else:
            depth = l0 * z[tt, 0] + l1 * z[tt, 1] + l2 * z[tt, 2]
        out.append((pj * w + pi, depth, cells[tt], facing[tt]))
    if not out:
        return (np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int32), np.zeros(0, np.int8))
    return tuple(np.concatenate([o[k] for o in out]) for k in range(4))


def boundary_edges(topo, grid, geometry: Optional[BoundaryGeometry] = None, cull: bool = True):
    """Extra visibility edges of a non-convex or disconnected mesh for the
    pixel rays of ``grid`` (a :class:`PixelGrid`): the numpy pass, the
    oracle of the device pass (:mod:`tetsprite.sorter.boundary_cl`).

    ``geometry``: the mesh's :func:`boundary_geometry`, when the caller
    keeps it between views.  ``cull``: leave out the parts of boundary
    faces that cannot pair (:mod:`tetsprite.sorter.boundary_cull`; the same
    edges, fewer fragments); False rasterises every face whole.  Returns
    ``src, dst`` (k,) int32, unique and sorted by (src, dst): ``src`` comes
    before ``dst`` (the ray leaves the mesh through ``src``'s boundary face
    and next enters it through ``dst``'s), and ``n_fragments`` (those
    rasterised).
    """
    pb = project_boundary(geometry or boundary_geometry(topo), grid)
    boxes = None
    if cull:
        from .boundary_cull import cull_boxes
        cb = cull_boxes(pb.z, pb.facing, pixel_boxes(pb.x, pb.y, grid.width, grid.height),
                        grid.width, grid.height)
        boxes = cb[:5]
    frag = _fragments(pb.x, pb.y, pb.z, pb.cells, pb.facing, grid, boxes)
    pix, depth, cell, face = frag
    if grid.persp:
        ok = depth > 0
        pix, depth, cell, face = pix[ok], depth[ok], cell[ok], face[ok]
    # per pixel by depth; at equal depth exits before entries (touching pieces)
    order = np.lexsort((-face, depth, pix))
    pix, depth, cell, face = pix[order], depth[order], cell[order], face[order]
    pair = (pix[1:] == pix[:-1]) & (face[:-1] == 1) & (face[1:] == -1) & (cell[:-1] != cell[1:])
    src, dst = cell[:-1][pair], cell[1:][pair]
    # Two cells sharing a face are already ordered by that face (its plane
    # separates them, so no ray can see them the other way round): a boundary
    # edge between them is redundant, or an artefact of a ray grazing the edge
    # where the boundary turns back on itself.  Cells that only touch (a
    # T-junction, a shared vertex) keep their edge.
    keep = ~(topo.nbr[src] == dst[:, None]).any(axis=1)
    src, dst = src[keep], dst[keep]
    key = np.unique(src.astype(np.int64) * topo.n_cells + dst)
    return (key // topo.n_cells).astype(np.int32), (key % topo.n_cells).astype(np.int32), len(pix)


def depth_order_edges(topo, view_dir=None, eye=None):
    """MPVONC-style heuristic edges: the sources of the adjacency graph that
    lie behind front-facing boundary faces, chained in the depth order of
    those faces' centroids (the order in which MPVONC releases sources).
    Returns ``src, dst`` (k,) int32."""
    mesh = topo.mesh
    view = local_projection(mesh, view_dir, eye)
    persp, w = isinstance(view, Perspective), view.vector
    tri = mesh.local_points[topo.boundary_triangles()]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    cen = tri.mean(axis=1)
    if persp:
        s, depth = np.einsum("ij,ij->i", n, cen - w), np.linalg.norm(cen - w, axis=1)
    else:
        s, depth = dot3(n, w), dot3(cen, w)     # not @: no BLAS thread (dot3)
    front = np.flatnonzero(s < 0)
    cells = topo.boundary_cells()[front][np.argsort(depth[front], kind="stable")]
    _, first = np.unique(cells, return_index=True)
    cells = cells[np.sort(first)]                       # nearest face first, once each
    # keep the sources: no neighbour in front across an interior face
    cf = topo.cface[cells]
    inner = cf >= 0
    dec = np.zeros(cf.shape, dtype=np.int8)
    dec[inner] = twin.orient(topo, view, faces=cf[inner] >> 1)
    behind = (dec != 0) & ((dec == twin.DEC_AB) != ((cf & 1) == 0))
    chain = cells[~behind.any(axis=1)]
    return chain[:-1].astype(np.int32), chain[1:].astype(np.int32)


def extra_edges(m, src, dst) -> ExtraEdges:
    """The edges ``src[i] -> dst[i]`` ((k,) int each, ids below ``m``) as
    :class:`ExtraEdges`: O(k log k), nothing of size ``m`` until the dense
    form is asked for."""
    src = np.asarray(src, dtype=np.int32).ravel()
    dst = np.asarray(dst, dtype=np.int32).ravel()
    if src.shape != dst.shape:
        raise ValueError(f"src and dst differ in length: {len(src)} and {len(dst)}")
    if len(src) and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= m):
        raise ValueError(f"edge ends must lie in 0..{m - 1}")
    order = np.argsort(src, kind="stable")
    return ExtraEdges(m, np.ascontiguousarray(src[order]), np.ascontiguousarray(dst[order]),
                      np.sort(dst))
