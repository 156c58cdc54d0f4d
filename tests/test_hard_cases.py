"""Numerical hard cases of the sort: slivers, needles and caps; far-away
coordinates with tiny cells; views perturbed by 1e-7 rad; the eye on or
inside cells."""
import numpy as np
import pytest
from scipy.spatial import Delaunay

from tetsprite import sorter
from tetsprite.sorter import twin as reference
from tetsprite.sorter.hard_cases import sliver_mesh


def test_slivers_are_present_and_sorted_exactly(backend):
    mesh = sliver_mesh()
    topo = sorter.Topology(mesh)
    vol = np.abs(sorter.mesh.signed_volumes(mesh.local_points, mesh.tets))
    assert (vol < 1e-8 * np.median(vol)).sum() > 10         # real slivers
    s = sorter.Sorter(topo, backend=backend)
    rng = np.random.default_rng(1)
    for _ in range(8):
        v = rng.standard_normal(3)
        res = s.sort(view_dir=v, mode="mpvo")
        assert sorter.check_order(topo, res.order, view_dir=v) == 0 or res.released > 0
        e = rng.random(3) * 2 - 0.5
        res = s.sort(eye=e, mode="mpvo")
        assert sorter.check_order(topo, res.order, eye=e) == 0 or res.released > 0


@pytest.mark.parametrize("scheme", [5, 6])
def test_far_coordinates_with_tiny_cells(scheme, backend):
    pts, tets = sorter.grid_tets(6, scheme=scheme)
    near = sorter.Topology(sorter.TetMesh(pts * 1e-3, tets))
    far = sorter.Topology(sorter.TetMesh(pts * 1e-3 + 1e6, tets))
    for v in [(0.3, -0.2, 0.9), (0, 0, 1), (1, 1, 0)]:
        a = sorter.Sorter(near, backend=backend).stages(view_dir=v, mode="mpvo")
        b = sorter.Sorter(far, backend=backend).stages(view_dir=v, mode="mpvo")
        # the far input is the near one rounded at 1e6 (1e-10 absolute): exact
        # ties may tip either way, no decision may flip sign
        differ = a["dec"] != b["dec"]
        assert (a["dec"][differ] == 0).all() or (b["dec"][differ] == 0).all()
        assert not ((a["dec"] * b["dec"]) < 0).any()
        assert sorter.check_order(far, b["result"].order, view_dir=v) == 0
    eye = np.array([2e-3, 3e-3, 1.5e-3])
    b = sorter.Sorter(far, backend=backend).sort(eye=eye + 1e6, mode="mpvo")
    assert sorter.check_order(far, b.order, eye=eye + 1e6) == 0


def test_float32_alone_would_lose_far_cells():
    # without recentring, float32 cannot tell the vertices of these cells apart
    pts, _ = sorter.grid_tets(6)
    p = pts * 1e-3 + 1e6
    assert len(np.unique(p.astype(np.float32), axis=0)) < len(p) // 10
    assert len(np.unique((p - p.mean(axis=0)).astype(np.float32), axis=0)) == len(p)


@pytest.mark.parametrize("tilt", [1e-7, -1e-7, 1e-12])
def test_views_perturbed_from_axes(tilt, backend):
    pts, tets = sorter.grid_tets(7, scheme=6)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    s = sorter.Sorter(topo, backend=backend)
    for v in [(tilt, 0, -1), (1, tilt, 0), (1, 1, tilt), (tilt, tilt, 1)]:
        res = s.sort(view_dir=v)
        assert res.released == 0
        assert sorter.check_order(topo, res.order, view_dir=v) == 0


def test_backends_agree_on_sliver_decisions():
    from tetsprite.sorter.device import opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    topo = sorter.Topology(sliver_mesh(3))
    for v in [(0, 0, 1), (0.1, 0.2, -1), (1e-9, 0, 1)]:
        a = sorter.Sorter(topo, backend="numpy").stages(view_dir=v, mode="mpvo")
        b = sorter.Sorter(topo, backend="opencl").stages(view_dir=v, mode="mpvo")
        assert np.array_equal(a["dec"], b["dec"])


def test_eye_at_cell_centroids(backend):
    pts, tets = sorter.grid_tets(4)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    s = sorter.Sorter(topo, backend=backend)
    for c in (0, 77, 200):
        eye = pts[tets[c]].mean(axis=0)
        res = s.sort(eye=eye)
        assert sorter.check_order(topo, res.order, eye=eye) == 0
        # the cell holding the eye has no cell in front: it is a source
        assert c in res.order[:res.level_starts[1]]


def test_flat_cells_keep_consistent_face_signs():
    """A cell flat to rounding: evaluating each face plane at the opposite
    vertex gets the side wrong (four exits, no entry, and the exact reference
    produced NaN).  Signs from the exact orientation and the face parity make
    the outward area vectors of every cell sum to zero."""
    from tetsprite.sorter import rays
    mesh = sliver_mesh(2)
    assert mesh.flat_cells.any()
    n, d, sg = rays.tet_planes(mesh.local_points, mesh.tets)
    total = (sg[..., None] * n).sum(axis=1)
    scale = np.abs(n).sum(axis=(1, 2))
    assert (np.abs(total).max(axis=1) <= 1e-12 * scale).all()
    side = rays._dot3(n, mesh.local_points[mesh.tets]) - d
    naive = np.where(side < 0, 1, -1)
    assert ((naive != sg).any(axis=1) & mesh.flat_cells).any()     # the case that broke


def test_faces_of_flat_cells_are_decided_from_the_proper_neighbour(backend):
    """A cell flat to rounding folded between proper cells has no trustworthy
    inside: its faces take the plane of the proper cell across them, and the
    order is then right along every pixel ray (87 ray-order violations with
    numpy, 65 with OpenCL, when the flat cell owned its faces)."""
    from tetsprite import Camera
    from tetsprite.sorter.check import ray_order_violations
    mesh = sliver_mesh(2)
    topo = sorter.Topology(mesh)
    flat = mesh.flat_cells
    assert flat.any() and not (flat[topo.a] & ~flat[topo.b]).any()
    cam = Camera.orbit(mesh, 25, 15)
    res = sorter.Sorter(topo, backend=backend).sort(**cam.sort_args())
    assert sorter.check_order(topo, res.order, **cam.sort_args()) == 0
    rv = ray_order_violations(topo, res.order, sorter.PixelGrid(cam, 96, 96))
    assert rv["pairs"] > 40_000 and rv["violations"] == 0, rv


def test_orientation_of_flat_cells_is_exact():
    """Cells whose fourth vertex lies on the plane of the other three up to
    rounding: the orientation agrees with an independent exact computation
    (integers scaled by 2^80), where the float64 determinant is noise."""
    from tetsprite.sorter.mesh import orientations
    rng = np.random.default_rng(7)
    base = rng.random((200, 3, 3))
    st = rng.random((200, 2))
    p3 = base[:, 0] + st[:, :1] * (base[:, 1] - base[:, 0]) + st[:, 1:] * (base[:, 2] - base[:, 0])
    pts = np.concatenate([base, p3[:, None]], axis=1).reshape(-1, 3)
    tets = np.arange(len(pts)).reshape(-1, 4)

    def exact(q):
        z = [[int(x * 2.0 ** 80) for x in row] for row in q]       # exact for these magnitudes
        a, b, c = ([z[k][i] - z[0][i] for i in range(3)] for k in (1, 2, 3))
        det = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
               + a[2] * (b[0] * c[1] - b[1] * c[0]))
        return (det > 0) - (det < 0)

    sign, flat = orientations(pts, tets, flat=True)
    assert flat.mean() > 0.9
    assert [exact(pts[t]) for t in tets] == sign.tolist()
