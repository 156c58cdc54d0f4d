"""Exact clipping by a plane and the k-d tree partition (numpy, no GL)."""

import numpy as np
import pytest

from tetsprite.sorter import TetMesh, Topology, grid_tets
from tetsprite.sorter.clip import clip_mesh
from tetsprite.sorter.hard_cases import ring
from tetsprite.sorter.mesh import signed_volumes
from tetsprite.sorter.partition import kd_partition


def _ball(n=400, seed=1):
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    pts = np.vstack([d * rng.random((n, 1)) ** (1 / 3), d[:100]])
    return TetMesh(pts, Delaunay(pts).simplices, drop_degenerate=True)


def _jittered_grid(n=5, seed=2):
    rng = np.random.default_rng(seed)
    p, t = grid_tets(n, scheme=5)
    inner = (np.abs(p - 0.5) < 0.45).all(axis=1)
    return TetMesh(p + 0.03 * rng.standard_normal(p.shape) * inner[:, None], t)


def _linear(p):
    return 0.3 + 1.7 * p[:, 0] - 0.6 * p[:, 1] + 2.2 * p[:, 2]


def _volume(points, tets):
    return float(np.abs(signed_volumes(points, tets)).sum()) / 6.0


def _boundary_area(points, tets):
    topo = Topology(TetMesh(points, tets, rel_volume_tol=1e-20))
    tri = topo.mesh.points[topo.boundary_triangles()]
    return 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                      axis=1).sum())


MESHES = {"jittered grid": _jittered_grid, "ball": _ball, "ring": ring}


@pytest.mark.parametrize("name", sorted(MESHES))
@pytest.mark.parametrize("axis,value", [(0, 0.37), (1, 0.55), (2, 0.0123)])
def test_clip_conserves_volume_area_and_field(name, axis, value):
    mesh = MESHES[name]()
    pts, tets = mesh.points, mesh.tets
    value = float(pts[:, axis].min() + value * np.ptp(pts[:, axis]))
    res = clip_mesh(pts, tets, axis, value, {"f": _linear(pts)})
    assert res.n_cut > 0
    (pb, tb, fb, sb), (pa, ta, fa, sa) = res.below, res.above
    # pieces on the right side, positively oriented
    assert (pb[np.unique(tb), axis] <= value).all() and (pa[np.unique(ta), axis] >= value).all()
    assert (signed_volumes(pb, tb) > 0).all() and (signed_volumes(pa, ta) > 0).all()
    # volumes conserved in total and per source cell
    v0 = _volume(pts, tets)
    assert _volume(pb, tb) + _volume(pa, ta) == pytest.approx(v0, rel=1e-12)
    per = np.zeros(len(tets))
    np.add.at(per, sb, np.abs(signed_volumes(pb, tb)) / 6)
    np.add.at(per, sa, np.abs(signed_volumes(pa, ta)) / 6)
    np.testing.assert_allclose(per, np.abs(signed_volumes(pts, tets)) / 6, rtol=1e-9, atol=1e-15)
    # the field is the same linear function at every point of both halves
    np.testing.assert_allclose(fb["f"], _linear(pb), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fa["f"], _linear(pa), rtol=0, atol=1e-12)
    # no cracks: glued back together (shared new points) the halves are one
    # conforming mesh with the input's boundary area
    allp = np.vstack([pb, pa])
    key, inv = np.unique(np.round(allp, 12), axis=0, return_inverse=True)
    glued = np.vstack([tb, ta + len(pb)])
    glued = inv.ravel()[glued]
    a_in = _boundary_area(pts, tets)
    assert _boundary_area(key, glued) == pytest.approx(a_in, rel=1e-10)
    # and each half's boundary: its part of the input boundary plus the section
    assert _boundary_area(pb, tb) + _boundary_area(pa, ta) > a_in


def test_clip_conforming_on_the_plane():
    """Both sides see the same triangles on the plane."""
    mesh = _ball(300, seed=5)
    res = clip_mesh(mesh.points, mesh.tets, 2, 0.1)
    sides = []
    for pts, tets, _, _ in (res.below, res.above):
        topo = Topology(TetMesh(pts, tets, rel_volume_tol=1e-20))
        tri = topo.mesh.points[topo.boundary_triangles()]
        on = (np.abs(tri[:, :, 2] - 0.1) == 0).all(axis=1)
        sides.append({tuple(sorted(map(tuple, np.round(t, 12)))) for t in tri[on]})
    assert len(sides[0]) > 10 and sides[0] == sides[1]


def test_clip_vertices_on_the_plane():
    """A grid cut along a layer of vertices: nothing is split; a plane through
    some vertices and across other cells gives the one-vertex and
    two-vertex cases, still conforming and volume-conserving."""
    p, t = grid_tets(4, scheme=5)
    res = clip_mesh(p, t, 0, 0.5)
    assert res.n_cut == 0 and res.n_new_points == 0
    assert len(res.below[1]) + len(res.above[1]) == len(t)
    # a diagonal-ish plane in a rotated frame: planes through vertices of a
    # sheared grid
    q = p.copy()
    q[:, 0] += 0.25 * p[:, 1]
    res = clip_mesh(q, t, 0, 0.5)
    assert res.n_cut > 0
    vol = _volume(res.below[0], res.below[1]) + _volume(res.above[0], res.above[1])
    assert vol == pytest.approx(_volume(q, t), rel=1e-12)
    allp = np.vstack([res.below[0], res.above[0]])
    key, inv = np.unique(np.round(allp, 12), axis=0, return_inverse=True)
    glued = inv.ravel()[np.vstack([res.below[1], res.above[1] + len(res.below[0])])]
    assert _boundary_area(key, glued) == pytest.approx(_boundary_area(q, t), rel=1e-10)


@pytest.mark.parametrize("P", [1, 2, 3, 5, 8])
def test_kd_partition_balanced_and_exact(P):
    mesh = _ball(600, seed=3)
    part = kd_partition(mesh.points, mesh.tets, P, {"f": _linear(mesh.points)})
    assert part.n_leaves == P and len(part.nodes) == P - 1
    counts = [lf.n_cells for lf in part.leaves]
    assert min(counts) > 0.6 * sum(counts) / P
    total = sum(_volume(lf.points, lf.tets) for lf in part.leaves)
    assert total == pytest.approx(_volume(mesh.points, mesh.tets), rel=1e-12)
    for lf in part.leaves:
        np.testing.assert_allclose(lf.fields["f"], _linear(lf.points), atol=1e-12)
        used = lf.points[np.unique(lf.tets)]
        assert (used >= lf.box[0]).all() and (used <= lf.box[1]).all()
        # each leaf is a conforming mesh (Topology raises on non-manifold faces)
        Topology(TetMesh(lf.points, lf.tets, rel_volume_tol=1e-20))


def test_partition_order_orthographic_and_perspective():
    mesh = _jittered_grid(6)
    part = kd_partition(mesh.points, mesh.tets, 4)
    for v in [(1, 0.2, 0.3), (-1, 0.5, -0.2), (0.1, -1, 0.4)]:
        order = part.order(view_dir=v)
        assert sorted(order) == [0, 1, 2, 3]
        # a leaf that comes later is never in front: along v, the box centres
        # of consecutive leaves separated by a plane are ordered
        _check_separated(part, order, lambda box_a, box_b, nd: np.sign(v[nd.axis]) >= 0)
    eye = np.array([0.5, 0.5, 0.5])        # inside, between planes
    order = part.order(eye=eye)
    first = part.leaves[order[0]].box
    assert (first[0] <= eye).all() and (eye <= first[1]).all()


def _check_separated(part, order, below_first):
    pos = {leaf: i for i, leaf in enumerate(order)}

    def leaves(ref):
        if ref < 0:
            return [~ref]
        nd = part.nodes[ref]
        return leaves(nd.below) + leaves(nd.above)

    for nd in part.nodes:
        lb, la = leaves(nd.below), leaves(nd.above)
        if below_first(None, None, nd):
            assert max(pos[i] for i in lb) < min(pos[i] for i in la)
        else:
            assert max(pos[i] for i in la) < min(pos[i] for i in lb)
