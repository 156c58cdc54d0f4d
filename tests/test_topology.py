import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter.topology import FACE_VERTS


def two_tets():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    return sorter.TetMesh(pts, [[0, 1, 2, 3], [1, 2, 3, 4]])


def test_two_tets_share_one_face():
    topo = sorter.Topology(two_tets())
    assert topo.n_interior == 1 and len(topo.boundary) == 6
    assert {int(topo.a[0]), int(topo.b[0])} == {0, 1}
    # the normal points out of a into b
    cen = topo.mesh.local_points[topo.mesh.tets].mean(axis=1)
    n = topo.plane32[0, :3].astype(float)
    assert n @ (cen[topo.b[0]] - cen[topo.a[0]]) > 0
    assert np.isclose(np.linalg.norm(n), 1, atol=1e-6)


def test_face_slots_are_opposite_vertices_and_outward():
    mesh = two_tets()
    topo = sorter.Topology(mesh)
    pts = mesh.local_points
    for c, t in enumerate(mesh.tets):
        for j in range(4):
            v = t[FACE_VERTS[j]]
            assert t[j] not in v
            n = np.cross(pts[v[1]] - pts[v[0]], pts[v[2]] - pts[v[0]])
            assert n @ (pts[t[j]] - pts[v[0]]) < 0       # opposite vertex inside
    # the neighbour tables agree with the face pairs
    for f in range(topo.n_interior):
        a, b = topo.a[f], topo.b[f]
        slot = topo.owner[f] & 3
        assert topo.nbr[a, slot] == b and topo.cface[a, slot] == f << 1
        assert b in topo.nbr[a] and a in topo.nbr[b]


@pytest.mark.parametrize("scheme", [5, 6])
def test_grid_face_counts_and_memory(scheme):
    n = 6
    pts, tets = sorter.grid_tets(n, scheme=scheme)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    m = scheme * n ** 3
    boundary = 6 * n * n * 2                # two triangles per boundary quad
    assert len(topo.boundary) == boundary
    assert topo.n_interior == (4 * m - boundary) // 2
    assert (topo.nbr >= 0).sum() == 2 * topo.n_interior
    assert topo.nbytes / m <= 100
    tri = topo.boundary_triangles()
    assert tri.shape == (boundary, 3)
    # boundary triangles are outward: their normals point away from the box centre
    p = topo.mesh.local_points
    nrm = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    assert (np.einsum("ij,ij->i", nrm, p[tri].mean(axis=1)) > 0).all()


def test_rejects_non_mesh():
    with pytest.raises(TypeError, match="TetMesh"):
        sorter.Topology(np.zeros((3, 4)))


def test_large_vertex_ids_take_the_two_key_path():
    pts, tets = sorter.grid_tets(4)
    small = sorter.Topology(sorter.TetMesh(pts, tets))
    # unused points push the vertex ids past 2^21, where one int64 key no longer fits
    padded = np.vstack([np.full((2 ** 21, 3), 0.5), pts])
    big = sorter.Topology(sorter.TetMesh(padded, tets + 2 ** 21))
    assert np.array_equal(small.owner, big.owner)
    assert np.array_equal(small.nbr, big.nbr)
    assert np.array_equal(small.boundary, big.boundary)
