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

Cells that repeat a vertex (hexahedra collapsed into wedges or pyramids, as
hexahedral-only formats encode them) give tetrahedra that repeat a vertex;
those are left out and counted.

Quadratic cells are linearised to their corner vertices; ``tetra10`` can be
subdivided into 8 tetrahedra through its mid-edge nodes instead.
"""

import numpy as np

__all__ = [
    "FACES", "VOLUME_TYPES", "LINEAR_OF", "VTK_TYPE_NAMES", "WEDGE_FROM_MESHIO_VTK",
    "split_cells", "cell_faces", "linearise", "subdivide_tetra10",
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


def _fan(g):
    """Fan triangles of polygons from their smallest vertex.

    g : (k, L) int64 global ids of one face per row, in cyclic order.
    Returns (k, L - 2, 3) int64, same winding as the polygon.
    """
    k, L = g.shape
    r = np.argmin(g, axis=1)
    rot = g[np.arange(k)[:, None], (r[:, None] + np.arange(L)) % L]
    j = np.arange(1, L - 1)
    return np.stack([np.repeat(rot[:, :1], L - 2, axis=1), rot[:, j], rot[:, j + 1]], axis=2)


def cell_faces(kind, conn):
    """The triangulated faces of cells, as the split rule triangulates them.

    Parameters
    ----------
    kind : str, a key of :data:`FACES` (or ``"voxel"``)
    conn : (k, nv) int64

    Returns
    -------
    list of (k, L - 2, 3) int64 arrays, one per face: its fan triangles.
    """
    if kind == "voxel":
        kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
    return [_fan(conn[:, list(f)]) for f in FACES[kind]]


def split_cells(kind, conn):
    """Split cells of one linear type into conforming tetrahedra.

    Parameters
    ----------
    kind : str, ``"tetra"``, ``"voxel"`` or a key of :data:`FACES`
    conn : (k, nv) integer array of global vertex ids, VTK node order

    Returns
    -------
    tets : (t, 4) int64, grouped by cell in cell order, positively oriented
        for cells ordered like VTK's reference cells
    cell : (t,) int64, the index (into ``conn``) of the cell of each tet
    n_collapsed : int, tetrahedra left out because the cell repeats a vertex
        (for ``"tetra"`` nothing is left out: that is TetMesh's decision)
    """
    conn = np.asarray(conn, dtype=np.int64)
    k = len(conn)
    if kind == "tetra":
        return conn.copy(), np.arange(k, dtype=np.int64), 0
    if kind == "voxel":
        kind, conn = "hexahedron", conn[:, VOXEL_TO_HEX]
    if kind not in FACES:
        raise ValueError(f"cannot split cells of type {kind!r}")
    rows = np.arange(k)
    apex = conn[rows, np.argmin(conn, axis=1)]
    parts, keep = [], []
    for tri in cell_faces(kind, conn):
        nt = tri.shape[1]
        has_apex = (tri[:, 0, 0] == apex)
        t = np.empty((k, nt, 4), dtype=np.int64)
        t[:, :, 0] = apex[:, None]
        t[:, :, 1:] = tri
        parts.append(t)
        keep.append(np.repeat(~has_apex[:, None], nt, axis=1))
    tets = np.concatenate(parts, axis=1)          # (k, T, 4), per cell
    keep = np.concatenate(keep, axis=1)           # (k, T)
    cell = np.repeat(rows, tets.shape[1]).reshape(k, -1)
    tets, cell = tets[keep], cell[keep]
    s = np.sort(tets, axis=1)
    ok = (s[:, 1:] != s[:, :-1]).all(axis=1)
    return tets[ok], cell[ok].astype(np.int64), int((~ok).sum())
