"""Cells -> conforming tetrahedra: the smallest-vertex rule, every cell type,
collapsed and quadratic cells, diagonals chosen by glued-on triangles."""
import itertools

import numpy as np
import pytest

from tetsprite.sorter.cells import (FACES, Split, cell_faces, linearise, rows_in, split_cells,
                          subdivide_tetra10)
from tetsprite.sorter.mesh import signed_volumes

HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
VOXEL = HEX[[0, 1, 3, 2, 4, 5, 7, 6]]
WEDGE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float)
PYRAMID = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]], float)


def prism(k):
    a = 2 * np.pi * np.arange(k) / k
    ring = np.column_stack([np.cos(a), np.sin(a)])
    return np.vstack([np.column_stack([ring, np.zeros(k)]), np.column_stack([ring, np.ones(k)])])


def polygon_area(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


REFERENCE = {  # kind: (points, volume)
    "hexahedron": (HEX, 1.0), "voxel": (VOXEL, 1.0), "wedge": (WEDGE, 0.5),
    "pyramid": (PYRAMID, 1 / 3), "penta_prism": (prism(5), polygon_area(prism(5)[:5])),
    "hexa_prism": (prism(6), polygon_area(prism(6)[:6])),
}
N_TETS = {"hexahedron": 6, "voxel": 6, "wedge": 3, "pyramid": 2, "penta_prism": 9,
          "hexa_prism": 12}


def vol6(points, tets):
    return signed_volumes(points, tets)


def face_keys(tets):
    f = tets[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3)
    keys, counts = np.unique(np.sort(f, axis=1), axis=0, return_counts=True)
    return {tuple(k): int(c) for k, c in zip(keys, counts)}


def test_every_hexahedron_labelling_gives_six_positive_tets_on_smallest_vertex_diagonals():
    perms = np.array(list(itertools.permutations(range(8))))   # all 40,320 labellings
    sp = split_cells("hexahedron", perms)
    assert isinstance(sp, Split) and sp.n_collapsed == 0 and len(sp.steiner) == 0
    assert len(sp.tets) == 6 * len(perms)
    where = np.argsort(perms, axis=1)                           # global id -> local node
    p = HEX[where[sp.cell[:, None], sp.tets]]                   # (t, 4, 3)
    v = np.einsum("ij,ij->i", p[:, 1] - p[:, 0], np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))
    assert v.min() > 0                                          # no flat or inverted tet
    assert np.allclose(np.bincount(sp.cell, v / 6), 1.0)        # volume of the cube
    # every quad face is cut along the diagonal through its smallest vertex
    for c in (0, 1234, 40319):
        keys = face_keys(sp.tets[sp.cell == c])
        boundary = {k for k, n in keys.items() if n == 1}
        assert len(boundary) == 12
        for f in FACES["hexahedron"]:
            q = perms[c, list(f)]
            r = int(np.argmin(q))
            diag = {q[r], q[(r + 2) % 4]}
            halves = [k for k in boundary if set(k) <= set(q)]
            assert len(halves) == 2 and all(diag <= set(k) for k in halves)


@pytest.mark.parametrize("kind", list(REFERENCE))
def test_reference_cells_split_into_positive_tets_of_the_cell_volume(kind):
    pts, volume = REFERENCE[kind]
    rng = np.random.default_rng(7)
    for _ in range(20):                     # any global numbering of the nodes
        ids = rng.permutation(len(pts))
        glob = np.empty_like(pts)
        glob[ids] = pts
        sp = split_cells(kind, ids[None, :])
        assert len(sp.tets) == N_TETS[kind] and sp.n_collapsed == 0
        v = vol6(glob, sp.tets) / 6
        assert v.min() > 1e-9
        assert np.isclose(v.sum(), volume)


def test_vtk_reference_cells_are_positively_ordered_by_our_faces():
    vtk = pytest.importorskip("vtkmodules.vtkCommonDataModel")
    cells = {"hexahedron": vtk.vtkHexahedron, "voxel": vtk.vtkVoxel, "wedge": vtk.vtkWedge,
             "pyramid": vtk.vtkPyramid, "penta_prism": vtk.vtkPentagonalPrism,
             "hexa_prism": vtk.vtkHexagonalPrism}
    for kind, cls in cells.items():
        c = cls()
        n = c.GetNumberOfPoints()
        pc = np.array(c.GetParametricCoords()[:3 * n]).reshape(n, 3)
        sp = split_cells(kind, np.arange(n)[None, :])
        assert vol6(pc, sp.tets).min() > 0, kind


def _mixed_mesh():
    """A hexahedron, two wedges and three pyramids filling three unit cubes
    conformingly (they share quads and triangles); VTK node orders."""
    P = {}

    def pid(x, y, z):
        return P.setdefault((x, y, z), len(P))
    hexa = [pid(0, 0, 0), pid(1, 0, 0), pid(1, 1, 0), pid(0, 1, 0),
            pid(0, 0, 1), pid(1, 0, 1), pid(1, 1, 1), pid(0, 1, 1)]
    a, b, c, d = (1, 0), (2, 0), (2, 1), (1, 1)   # cube 2 split along diagonal a-c
    w1 = [pid(*a, 0), pid(*b, 0), pid(*c, 0), pid(*a, 1), pid(*b, 1), pid(*c, 1)]
    w2 = [pid(*a, 0), pid(*c, 0), pid(*d, 0), pid(*a, 1), pid(*c, 1), pid(*d, 1)]
    apex = pid(1, 2, 1)                             # cube 3 = three pyramids on its faces
    pyr = [[pid(0, 1, 0), pid(1, 1, 0), pid(1, 1, 1), pid(0, 1, 1), apex],      # y = 1
           [pid(0, 1, 0), pid(0, 2, 0), pid(1, 2, 0), pid(1, 1, 0), apex],      # z = 0
           [pid(0, 1, 0), pid(0, 1, 1), pid(0, 2, 1), pid(0, 2, 0), apex]]      # x = 0
    pts = np.array(sorted(P, key=P.get), float)
    return pts, {"hexahedron": [hexa], "wedge": [w1, w2], "pyramid": pyr}


def test_mixed_cells_sharing_faces_split_them_alike_for_any_numbering():
    pts0, cells0 = _mixed_mesh()
    rng = np.random.default_rng(3)
    for _ in range(50):
        perm = rng.permutation(len(pts0))
        pts = np.empty_like(pts0)
        pts[perm] = pts0
        tets = np.concatenate([split_cells(k, perm[np.array(c)]).tets for k, c in cells0.items()])
        v = vol6(pts, tets) / 6
        assert abs(np.abs(v).sum() - 3.0) < 1e-12 and np.abs(v).min() > 1e-9
        keys = face_keys(tets)
        assert max(keys.values()) == 2                 # manifold
        boundary = [k for k, n in keys.items() if n == 1]
        # 14 boundary squares of the 3-cube L shape, 2 triangles each
        assert len(boundary) == 28
        for k in boundary:                              # each lies on the outer surface
            xyz = pts[list(k)]
            on = [(xyz[:, i] == xyz[0, i]).all() for i in range(3)]
            assert any(on)


def test_prisms_sharing_polygon_and_quad_faces_conform():
    for k, kind in ((5, "penta_prism"), (6, "hexa_prism")):
        ring = prism(k)
        # two stacked prisms share a polygon; a neighbour shares a side quad
        pts = np.vstack([ring, ring[k:] + [0, 0, 1]])
        side = ring.copy()
        side[:, :2] = 2 * (ring[0, :2] + ring[1, :2]) / 2 - ring[:, :2]   # mirrored over quad 0-1
        pts = np.vstack([pts, side])
        lower = list(range(2 * k))
        upper = list(range(k, 2 * k)) + list(range(2 * k, 3 * k))
        # mirrored neighbour: reuse the shared quad's nodes 0, 1, k, k+1
        m = list(range(3 * k, 5 * k))
        m[0], m[1], m[k], m[k + 1] = 1, 0, k + 1, k
        rng = np.random.default_rng(k)
        for _ in range(30):
            perm = rng.permutation(len(pts))
            P = np.empty_like(pts)
            P[perm] = pts
            conn = perm[np.array([lower, upper])]
            mir = perm[np.array([m])]
            tets = np.concatenate([split_cells(kind, conn).tets, split_cells(kind, mir).tets])
            keys = face_keys(tets)
            assert max(keys.values()) == 2
            v = np.abs(vol6(P, tets)).sum() / 6
            assert np.isclose(v, 3 * polygon_area(ring[:k]))


def test_collapsed_hexahedron_gives_the_tets_of_what_it_collapses_to():
    # a wedge written as a hexahedron: nodes 2 = 3 and 6 = 7 coincide by id
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float)
    for conn in ([0, 1, 2, 2, 3, 4, 5, 5], [5, 4, 3, 3, 2, 1, 0, 0]):
        sp = split_cells("hexahedron", np.array([conn]))
        s = np.sort(sp.tets, axis=1)
        assert (s[:, 1:] != s[:, :-1]).all()
        assert np.isclose(np.abs(vol6(pts, sp.tets)).sum() / 6, 0.5)
    # fully collapsed: nothing left
    sp = split_cells("hexahedron", np.array([[0, 0, 0, 0, 1, 1, 1, 1]]))
    assert len(sp.tets) == 0 and sp.n_collapsed > 0


def test_tetra10_subdivides_into_eight_that_conform_with_the_neighbour():
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)
    edges = {}

    def mid(i, j):
        key = (min(i, j), max(i, j))
        if key not in edges:
            edges[key] = 5 + len(edges)
        return edges[key]

    def tet10(a, b, c, d):
        return [a, b, c, d, mid(a, b), mid(b, c), mid(c, a), mid(a, d), mid(b, d), mid(c, d)]
    conn = np.array([tet10(0, 1, 2, 3), tet10(1, 2, 3, 4)])
    mids = [(corners[i] + corners[j]) / 2 for i, j in sorted(edges, key=edges.get)]
    pts = np.vstack([corners, mids])
    tets, parent = subdivide_tetra10(conn)
    assert len(tets) == 16 and (np.bincount(parent) == 8).all()
    v = np.abs(vol6(pts, tets)) / 6
    big = np.abs(vol6(corners, conn[:, :4])) / 6
    assert np.allclose(np.bincount(parent, v), big) and v.min() > 0
    assert max(face_keys(tets).values()) == 2
    assert linearise("tetra10", conn)[1].tolist() == conn[:, :4].tolist()
    assert linearise("hexahedron20", np.arange(20)[None])[0] == "hexahedron"
    assert linearise("tetra", conn[:, :4])[1] is not None


def test_glued_triangles_choose_the_diagonal_and_a_centre_point_saves_the_rest():
    """All 64 diagonal choices on the six faces of a cube, each forced by a
    tetrahedron glued onto half of the face: the split honours every face;
    where no vertex has all three of its faces' diagonals, a centre point
    is added."""
    ids = np.arange(8)[None, :]
    n_steiner = 0
    for choice in itertools.product((0, 1), repeat=6):
        hint, want = [], []
        for f, r in zip(FACES["hexahedron"], choice):
            q = [f[(r + i) % 4] for i in range(4)]
            hint.append(sorted([q[0], q[1], q[2]]))     # a triangle on the chosen diagonal
            want.append({q[0], q[2]})
        sp = split_cells("hexahedron", ids, hint=np.array(hint), steiner_base=8)
        pts = np.vstack([HEX, HEX.mean(axis=0)]) if len(sp.steiner) else HEX
        v = vol6(pts, sp.tets) / 6
        assert v.min() > 0 and np.isclose(v.sum(), 1.0)
        boundary = [k for k, n in face_keys(sp.tets).items() if n == 1]
        assert len(boundary) == 12
        for f, diag in zip(FACES["hexahedron"], want):
            halves = [k for k in boundary if set(k) <= set(f)]
            assert len(halves) == 2 and all(diag <= set(k) for k in halves)
        n_steiner += len(sp.steiner)
        faces, forced = cell_faces("hexahedron", ids, np.array(hint))
        assert forced[0] == sum(1 for f, d in zip(FACES["hexahedron"], want) if min(f) not in d)
    # 22 patterns have no vertex whose three faces are all cut through it (the two
    # "twisted" ones among them admit no split without an added point at all)
    assert n_steiner == 22


def test_rows_in_matches_a_plain_search():
    rng = np.random.default_rng(0)
    table = np.sort(rng.integers(0, 12, (150, 3)), axis=1)
    query = np.sort(rng.integers(0, 12, (200, 3)), axis=1)
    plain = np.array([(table == q).all(axis=1).any() for q in query])
    assert (rows_in(query, table) == plain).all() and plain.any() and not plain.all()
    assert rows_in(query[:0], table).shape == (0,)
