"""Volume cells of any common type -> conforming tetrahedra.

Cell types are named as in meshio (``"hexahedron"``, ``"wedge"``, ...) with
VTK's node order for every type (for the wedge, the order of VTK's reference
cell: ``(0, 1, 2)`` and ``(3, 4, 5)`` are the triangles, node ``i`` is joined
to ``i + 3``; see :data:`WEDGE_FROM_MESHIO_VTK` for meshio's VTK readers).

The split rule
--------------
Every polygonal face is triangulated as a fan from its smallest global vertex
id; for a quadrilateral that is the diagonal through its smallest vertex, the
standard rule that makes two cells sharing a face agree on its diagonal
without talking to each other.  The cell is then the cone from its own
smallest vertex ``v`` over the triangles of the faces that do not contain
``v``.  The faces that do contain ``v`` have ``v`` as their smallest vertex,
so their diagonals pass through ``v``: the cone honours every face's
triangulation.  A convex cell is thus always split without a Steiner point
(the hexahedron diagonal configurations that admit no tetrahedralization
never arise under this rule).  A hexahedron gives 6 tetrahedra, a wedge 3, a
pyramid 2, a pentagonal prism 9 and a hexagonal prism 12.  Face windings
below are outward for VTK's reference cells, so the tetrahedra of a properly
ordered cell are positively oriented.

Mixed meshes sometimes glue a tetrahedron (or a wedge's or pyramid's
triangle) onto half of a hexahedron's quad face.  Given those triangles as a
``hint``, the quad is split along the triangle's diagonal instead; the cone is
then taken from a vertex all of whose faces it fits, and where no vertex fits
from an added point at the cell's vertex centroid (a Steiner point; fields
are interpolated there).  Of the 64 diagonal patterns of a hexahedron, 22
have no such vertex; two of them admit no split without an added point at
all, the other 20 would need a split that is not a cone.

Cells that repeat a vertex (hexahedra collapsed into wedges or pyramids, as
hexahedral-only formats encode them) give tetrahedra that repeat a vertex;
those are left out and counted.

Quadratic cells are linearised to their corner vertices; ``tetra10`` can be
subdivided into 8 tetrahedra through its mid-edge nodes instead.
"""

from typing import NamedTuple

import numpy as np

__all__ = [
    "FACES", "VOLUME_TYPES", "LINEAR_OF", "VTK_TYPE_NAMES", "WEDGE_FROM_MESHIO_VTK",
    "Split", "split_cells", "cell_faces", "is_volume_kind", "linearise", "subdivide_tetra10",
    "rows_in",
]

_HEX = ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))


def _prism(k):
    """Outward faces of a k-gonal prism: bottom 0..k-1, top k..2k-1."""
    bottom = tuple(range(k - 1, -1, -1))
    top = tuple(range(k, 2 * k))
    sides = tuple((i, (i + 1) % k, (i + 1) % k + k, i + k) for i in range(k))
    return (bottom, top) + sides


#: Outward faces (local node indices) of each linear volume type, VTK order.
FACES = {
    "hexahedron": _HEX,
    "wedge": ((0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)),
    "pyramid": ((0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)),
    "penta_prism": _prism(5),
    "hexa_prism": _prism(6),
}

#: VTK voxel node order -> hexahedron node order.
VOXEL_TO_HEX = np.array([0, 1, 3, 2, 4, 5, 7, 6])

#: meshio's VTK readers reorder wedges by this (an involution); applying it
#: again gives VTK's own order back.
WEDGE_FROM_MESHIO_VTK = np.array([0, 2, 1, 3, 5, 4])

#: Quadratic (and higher) types -> (linear type, number of corner nodes).
LINEAR_OF = {
    "tetra10": "tetra", "hexahedron20": "hexahedron", "hexahedron24": "hexahedron",
    "hexahedron27": "hexahedron", "wedge12": "wedge", "wedge15": "wedge", "wedge18": "wedge",
    "pyramid13": "pyramid", "pyramid14": "pyramid",
    "line3": "line", "line4": "line", "triangle6": "triangle", "triangle7": "triangle",
    "quad8": "quad", "quad9": "quad", "quad6": "quad",
}

NODES = {"tetra": 4, "hexahedron": 8, "voxel": 8, "wedge": 6, "pyramid": 5,
         "penta_prism": 10, "hexa_prism": 12, "line": 2, "triangle": 3, "quad": 4}

#: Types with volume: linear, and the higher-order ones we linearise.
VOLUME_TYPES = frozenset(["tetra", "voxel", *FACES] + [
    k for k, v in LINEAR_OF.items() if v in ("tetra", "hexahedron", "wedge", "pyramid")])

#: VTK cell type ids -> names (meshio's where meshio has one).
VTK_TYPE_NAMES = {
    0: "empty", 1: "vertex", 2: "poly_vertex", 3: "line", 4: "poly_line", 5: "triangle",
    6: "triangle_strip", 7: "polygon", 8: "pixel", 9: "quad", 10: "tetra", 11: "voxel",
    12: "hexahedron", 13: "wedge", 14: "pyramid", 15: "penta_prism", 16: "hexa_prism",
    21: "line3", 22: "triangle6", 23: "quad8", 24: "tetra10", 25: "hexahedron20",
    26: "wedge15", 27: "pyramid13", 28: "quad9", 29: "hexahedron27", 30: "quad6",
    31: "wedge12", 32: "wedge18", 33: "hexahedron24", 34: "triangle7", 35: "line4",
    37: "pyramid14", 42: "polyhedron",
}


_VOLUME_WORDS = ("tetra", "hexa", "wedge", "pyramid", "voxel", "prism", "polyhedron")


def is_volume_kind(kind):
    """True for any 3-D cell type name, including those we cannot split
    (``"polyhedron"``, ``"VTK_LAGRANGE_HEXAHEDRON"``, ...)."""
    k = kind.lower()
    return any(w in k for w in _VOLUME_WORDS)


def linearise(kind, conn):
    """Corner vertices of higher-order cells.

    Parameters
    ----------
    kind : str, cell type name
    conn : (k, nv) int64

    Returns
    -------
    (linear type name, (k, nc) int64 corner connectivity); unchanged for
    linear types.
    """
    lin = LINEAR_OF.get(kind)
    if lin is None:
        return kind, conn
    return lin, conn[:, :NODES[lin]]


# tetra10 in VTK order: 4 = (0,1), 5 = (1,2), 6 = (2,0), 7 = (0,3), 8 = (1,3), 9 = (2,3)
_TET10_CHILDREN = np.array([
    (0, 4, 6, 7), (4, 1, 5, 8), (6, 5, 2, 9), (7, 8, 9, 3),
    (4, 9, 5, 8), (4, 9, 8, 7), (4, 9, 7, 6), (4, 9, 6, 5)])


def subdivide_tetra10(conn):
    """Split quadratic tetrahedra into 8 linear ones through their mid-edge nodes.

    Parameters
    ----------
    conn : (k, 10) int64, VTK node order

    Returns
    -------
    tets : (8k, 4) int64, any orientation
    cell : (8k,) int64, the parent of each tetrahedron
    """
    k = len(conn)
    tets = conn[:, _TET10_CHILDREN].reshape(-1, 4)
    return tets, np.repeat(np.arange(k, dtype=np.int64), 8)


def rows_in(query, table):
    """Which rows of ``query`` occur in ``table``.

    query : (q, 3) int64, table : (t, 3) int64, rows sorted within themselves
    Returns (q,) bool.
    """
    if len(query) == 0 or len(table) == 0:
        return np.zeros(len(query), dtype=bool)
    allr = np.concatenate([table, query])
    src = np.concatenate([np.zeros(len(table), bool), np.ones(len(query), bool)])
    order = np.lexsort((src, allr[:, 2], allr[:, 1], allr[:, 0]))
    r, o = allr[order], src[order]
    same = np.concatenate([[False], (r[1:] == r[:-1]).all(axis=1)])
    # a query row is in the table when the run it belongs to starts with a table row
    run = np.cumsum(~same) - 1
    first_is_table = ~o[np.flatnonzero(~same)]
    hit = np.zeros(len(query), dtype=bool)
    hit[order[o] - len(table)] = first_is_table[run[o]]
    return hit


def _fan(g, start=None):
    """Fan triangles of polygons.

    g : (k, L) int64 global ids of one face per row, in cyclic order
    start : (k,) int64 local vertex to fan from (default: the smallest id)
    Returns (k, L - 2, 3) int64, same winding as the polygon.
    """
    k, L = g.shape
    r = np.argmin(g, axis=1) if start is None else start
    rot = g[np.arange(k)[:, None], (r[:, None] + np.arange(L)) % L]
    j = np.arange(1, L - 1)
    return np.stack([np.repeat(rot[:, :1], L - 2, axis=1), rot[:, j], rot[:, j + 1]], axis=2)


def _quad_start(g, hint):
    """Fan start of quads: the smallest vertex, unless a triangle of ``hint``
    lies on the quad, which then decides the diagonal.  Returns (start (k,),
    forced (k,) bool: the hint changed the diagonal)."""
    start = np.argmin(g, axis=1)
    if hint is None or not len(g):
        return start, np.zeros(len(g), bool)
    on = []
    for r in range(2):  # diagonal through local vertices r and r + 2
        t1 = np.sort(g[:, [r, r + 1, r + 2]], axis=1)
        t2 = np.sort(g[:, [r + 2, (r + 3) % 4, r]], axis=1)
        on.append(rows_in(t1, hint) | rows_in(t2, hint))
    want = np.where(on[0] & ~on[1], 0, np.where(on[1] & ~on[0], 1, -1))
    forced = (want >= 0) & (start % 2 != want)
    start = np.where(forced, want, start)
    return start, forced


def cell_faces(kind, conn, hint=None):
    """The triangulated faces of cells, as :func:`split_cells` triangulates them.

    Parameters
    ----------
    kind : str, a key of :data:`FACES` (or ``"voxel"``)
    conn : (k, nv) int64
    hint : (t, 3) int64 sorted triangles of other cells, or None

    Returns
    -------
    faces : list of (k, L - 2, 3) int64 arrays, one per face: its triangles
    forced : (k,) int64, quads per cell whose diagonal a hint triangle chose
    """
    if kind == "voxel":
        kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
    out, forced = [], np.zeros(len(conn), dtype=np.int64)
    for f in FACES[kind]:
        g = conn[:, list(f)]
        if len(f) == 4:
            start, fo = _quad_start(g, hint)
            forced += fo
            out.append(_fan(g, start))
        else:
            out.append(_fan(g))
    return out, forced


class Split(NamedTuple):
    """What :func:`split_cells` returns (see there)."""
    tets: np.ndarray
    cell: np.ndarray
    n_collapsed: int
    steiner: np.ndarray
    n_forced: int


def split_cells(kind, conn, hint=None, steiner_base=0):
    """Split cells of one linear type into conforming tetrahedra.

    Parameters
    ----------
    kind : str, ``"tetra"``, ``"voxel"`` or a key of :data:`FACES`
    conn : (k, nv) integer array of global vertex ids, VTK node order
    hint : (t, 3) int64 or None, sorted vertex triples of the triangle faces
        of the other cells: a quad face with one of them on it is split along
        that triangle's diagonal (a tetrahedron glued onto half a hexahedron's
        face), whatever the smallest-vertex rule says
    steiner_base : int, the id of the first added point (see below)

    Returns
    -------
    Split, a named tuple of
    tets : (t, 4) int64, grouped by cell in cell order, positively oriented
        for cells ordered like VTK's reference cells
    cell : (t,) int64, the index (into ``conn``) of the cell of each tet
    n_collapsed : int, tetrahedra left out because the cell repeats a vertex
        (for ``"tetra"`` nothing is left out: that is TetMesh's decision)
    steiner : (s,) int64, cells that needed an added point at their centre
        (only when a hint forced diagonals no vertex can be coned over);
        added point ``steiner_base + i`` belongs to cell ``steiner[i]``
    n_forced : int, quad faces whose diagonal a hint triangle chose
    """
    conn = np.asarray(conn, dtype=np.int64)
    k = len(conn)
    none = np.zeros(0, dtype=np.int64)
    if kind == "tetra":
        return Split(conn.copy(), np.arange(k, dtype=np.int64), 0, none, 0)
    if kind == "voxel":
        kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
    if kind not in FACES:
        raise ValueError(f"cannot split cells of type {kind!r}")
    faces, forced = cell_faces(kind, conn, hint)
    tris = np.concatenate(faces, axis=1)                      # (k, T, 3)
    # faces of each triangle, to test "a face with the apex has it in all triangles"
    face_of = np.repeat(np.arange(len(faces)), [f.shape[1] for f in faces])
    apex = conn[np.arange(k), np.argmin(conn, axis=1)]
    bad = np.zeros(k, dtype=bool)
    if forced.any():
        bad = ~_coneable(conn, tris, face_of, apex)
        for j in range(conn.shape[1]):            # another vertex may do
            if not bad.any():
                break
            idx = np.flatnonzero(bad)
            ok = _coneable(conn[idx], tris[idx], face_of, conn[idx, j])
            apex[idx[ok]] = conn[idx[ok], j]
            bad[idx[ok]] = False
    steiner = np.flatnonzero(bad)
    apex[steiner] = steiner_base + np.arange(len(steiner))
    t = np.empty(tris.shape[:2] + (4,), dtype=np.int64)
    t[:, :, 0] = apex[:, None]
    t[:, :, 1:] = tris
    keep = ~(tris == apex[:, None, None]).any(axis=2)        # cone over faces without apex
    cell = np.repeat(np.arange(k), tris.shape[1]).reshape(k, -1)
    tets, cell = t[keep], cell[keep]
    srt = np.sort(tets, axis=1)
    ok = (srt[:, 1:] != srt[:, :-1]).all(axis=1)
    return Split(tets[ok], cell[ok].astype(np.int64), int((~ok).sum()), steiner,
                 int(forced.sum()))


def _coneable(conn, tris, face_of, v):
    """(k,) bool: every face that contains ``v`` has ``v`` in all its triangles."""
    has = (tris == v[:, None, None]).any(axis=2)              # (k, T)
    nf = face_of.max() + 1
    face_has = np.zeros((len(conn), nf), dtype=bool)
    face_all = np.ones((len(conn), nf), dtype=bool)
    for f in range(nf):
        cols = face_of == f
        face_has[:, f] = has[:, cols].any(axis=1)
        face_all[:, f] = has[:, cols].all(axis=1)
    return (~face_has | face_all).all(axis=1)
