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
