"""The exact mode for non-convex and disconnected meshes: zero ray-order
violations at the rendering resolution; MPVO alone is not enough there."""
import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.testing import data_file
from tetsprite.sorter.check import ray_order_violations
from tetsprite.sorter import PixelGrid
from tetsprite.sorter.hard_cases import pinwheel, ring, spherical_hole, two_blocks


MESHES = {"two blocks": two_blocks, "ring": ring, "spherical hole": spherical_hole}
VIEWS = [dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(1, 0.3, 0.2)), dict(view_dir=(0, 0, -1)),
         dict(eye=(2.0, 1.8, 3.7)), dict(eye=(0.5, 0.5, 0.5))]


@pytest.mark.parametrize("name", MESHES)
def test_exact_mode_has_no_ray_order_violations(name, backend):
    mesh = MESHES[name]()
    topo = sorter.Topology(mesh)
    assert not topo.is_convex
    s = sorter.Sorter(topo, backend=backend)
    worst_mpvo = 0
    for view in VIEWS:
        grid = PixelGrid.covering(mesh, width=96, height=96, **view)
        res = s.sort(mode="exact", grid=grid, **view)
        assert res.mode == "exact" and res.released == 0
        assert ray_order_violations(topo, res.order, grid)["violations"] == 0, view
        assert sorter.check_order(topo, res.order, **view) == 0
        mpvo = s.sort(mode="mpvo", **view)
        worst_mpvo = max(worst_mpvo, ray_order_violations(topo, mpvo.order, grid)["violations"])
    assert worst_mpvo > 0          # the check sees what MPVO alone gets wrong


def test_auto_mode_chooses_by_convexity():
    pts, tets = sorter.grid_tets(3)
    convex = sorter.Sorter(sorter.TetMesh(pts, tets), backend="numpy")
    assert convex.topo.is_convex and convex.sort(view_dir=(1, 2, 3)).mode == "mpvo"
    blocks = sorter.Sorter(two_blocks(), backend="numpy")
    res = blocks.sort(view_dir=(0.2, 0.1, 1))
    assert res.mode == "exact" and res.extra_edges > 0 and "boundary" in res.timings
    with pytest.raises(ValueError, match="mode"):
        blocks.sort(view_dir=(0, 0, 1), mode="fast")


def test_mpvonc_heuristic_is_an_order(backend):
    mesh = ring()
    topo = sorter.Topology(mesh)
    res = sorter.Sorter(topo, backend=backend).sort(view_dir=(0.2, 0.1, 1.0), mode="mpvonc")
    assert np.array_equal(np.sort(res.order), np.arange(mesh.n_cells)) and res.mode == "mpvonc"


def test_pinwheel_cycle_is_broken_by_a_release(backend):
    mesh = pinwheel()
    topo = sorter.Topology(mesh)
    grid = PixelGrid.covering(mesh, view_dir=(0, 0, -1), width=64, height=64)
    res = sorter.Sorter(topo, backend=backend).sort(view_dir=(0, 0, -1), mode="exact", grid=grid)
    assert res.extra_edges == 3          # each stick over the next
    assert res.released > 0 and sorted(res.order.tolist()) == [0, 1, 2]
    # the adjacency graph alone sees nothing
    assert sorter.Sorter(topo, backend=backend).sort(view_dir=(0, 0, -1), mode="mpvo").n_levels == 1


def test_real_non_convex_meshes_exact(backend):
    for rel, kw in [("spx/spx.inp", {"drop_degenerate": True}), ("comb/comb_tets.vtu", {})]:
        mesh = sorter.read_mesh(data_file(rel), **kw)
        topo = sorter.Topology(mesh)
        s = sorter.Sorter(topo, backend=backend)
        for view in (dict(view_dir=(1, 0.3, 0.2)), dict(eye=tuple(mesh.bounds[1] * 1.5 - mesh.bounds[0] * 0.5))):
            grid = PixelGrid.covering(mesh, width=64, height=64, **view)
            res = s.sort(grid=grid, **view)
            assert res.mode == "exact"
            rv = ray_order_violations(topo, res.order, grid)
            assert rv["violations"] == 0, (rel, view, rv)


def test_pixel_grid_matches_contract_rays():
    g = PixelGrid.ortho((0, 0, -1), (0, 1, 0), (0, 0, 0), 1.0, 4, 2)
    o, d, tmin = g.rays()
    assert tmin is None and np.allclose(d, [0, 0, -1])
    # pixel (0, 0): left column, top row
    assert np.allclose(o[0], [(0.5 / 4 * 2 - 1) * 2, 1 - 0.5 / 2 * 2, 0])
    x, y, z = g.project(o[:1] + 3 * d[:1])
    assert np.allclose([x[0], y[0], z[0]], [0.5, 0.5, 3])
    gp = PixelGrid.perspective((0, 0, 5), (0, 0, 0), (0, 1, 0), 60, 8, 8)
    o, d, tmin = gp.rays()
    x, y, z = gp.project(o + 2.0 * d)
    assert tmin == 0.0
    assert np.allclose(x, np.tile(np.arange(8) + 0.5, 8)) and np.allclose(y, np.repeat(np.arange(8) + 0.5, 8))
    with pytest.raises(ValueError, match="parallel"):
        PixelGrid.ortho((0, 1, 0), (0, 2, 0), (0, 0, 0), 1, 4, 4)


def test_touching_pieces_that_share_no_vertex(backend):
    """Two blocks meeting along a face with different grids (a non-conforming
    interface): they fill their hull, but the interface is inner boundary, so
    the mesh is not 'convex' for the sort and the exact mode orders across it."""
    p1, t1 = sorter.grid_tets(2, bounds=((0, 0, 0), (1, 1, 1)))
    p2, t2 = sorter.grid_tets(3, bounds=((0, 0, 1), (1, 1, 2)))
    mesh = sorter.TetMesh(np.vstack([p1, p2]), np.vstack([t1, t2 + len(p1)]))
    topo = sorter.Topology(mesh)
    assert not topo.is_convex
    view = dict(view_dir=(0.1, 0.2, 1.0))
    grid = PixelGrid.covering(mesh, width=64, height=64, **view)
    res = sorter.Sorter(topo, backend=backend).sort(grid=grid, **view)
    assert res.mode == "exact" and res.extra_edges > 0
    assert ray_order_violations(topo, res.order, grid)["violations"] == 0


def test_exact_mode_stages_opencl_against_numpy():
    from tetsprite.sorter.device import opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    mesh = ring()
    topo = sorter.Topology(mesh)
    for view in (dict(view_dir=(0.2, 0.1, 1.0)), dict(eye=(2.0, 1.8, 3.7))):
        grid = PixelGrid.covering(mesh, width=64, height=64, **view)
        a = sorter.Sorter(topo, backend="numpy").stages(mode="exact", grid=grid, **view)
        b = sorter.Sorter(topo, backend="opencl").stages(mode="exact", grid=grid, **view)
        assert np.array_equal(a["dec"], b["dec"])
        assert np.array_equal(a["indeg"], b["indeg"]) and np.array_equal(a["succ"], b["succ"])
        ra, rb = a["result"], b["result"]
        assert ra.extra_edges == rb.extra_edges > 0
        assert np.array_equal(ra.level_starts, rb.level_starts)
        for k in range(ra.n_levels):
            s, e = ra.level_starts[k], ra.level_starts[k + 1]
            assert set(ra.order[s:e].tolist()) == set(rb.order[s:e].tolist())


def test_extra_edges_hold_each_cells_edges_in_both_forms():
    from tetsprite.sorter.nonconvex import extra_edges
    rng = np.random.default_rng(7)
    for m, k in ((1, 0), (6, 1), (50, 200), (1000, 30)):
        src = rng.integers(0, m, k).astype(np.int32)
        dst = rng.integers(0, m, k).astype(np.int32)
        x = extra_edges(m, src, dst)
        assert len(x) == k
        # sparse: sources ascending, each edge kept with its target
        assert (np.diff(x.src) >= 0).all() and np.array_equal(x.dst, np.sort(dst))
        assert sorted(zip(x.src.tolist(), x.succ.tolist())) == sorted(zip(src.tolist(), dst.tolist()))
        # dense: the CSR rows and the in-degrees
        assert x.start.shape == (m + 1,) and x.start.dtype == np.int32 and x.start[-1] == k
        for c in range(m):
            got = sorted(x.succ[x.start[c]:x.start[c + 1]].tolist())
            assert got == sorted(dst[src == c].tolist()), (m, k, c)
        assert np.array_equal(x.indeg, np.bincount(dst, minlength=m))
    with pytest.raises(ValueError, match="0..5"):
        extra_edges(6, [0, 6], [1, 2])
    with pytest.raises(ValueError, match="differ in length"):
        extra_edges(6, [0, 1], [1])


@pytest.mark.parametrize("strategy", ["single", "persistent", "owners"])
def test_one_device_sorter_over_views_with_more_fewer_and_no_extra_edges(strategy):
    """The device keeps the extra successors' buffer and the cell flags between
    views: a view with more edges than the last grows it, one with fewer or
    none must not see the last view's.  Every view against a numpy sorter."""
    from tetsprite.sorter.device import opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    mesh = spherical_hole()
    topo = sorter.Topology(mesh)
    dev = sorter.Sorter(topo, backend="opencl", strategy=strategy)
    ref = sorter.Sorter(topo, backend="numpy")
    a, b = dict(view_dir=(0.2, 0.1, 1.0)), dict(eye=(2.0, 1.8, 3.7))
    counts = []
    for view, side, mode in ((a, 24, "exact"), (a, 128, "exact"), (b, 12, "exact"),
                             (b, 96, "mpvo"), (b, 96, "exact"), (a, 24, "exact")):
        grid = PixelGrid.covering(mesh, width=side, height=side, **view)
        rd = dev.sort(mode=mode, grid=grid, **view)
        rr = ref.sort(mode=mode, grid=grid, **view)
        assert rd.extra_edges == rr.extra_edges and rd.released == rr.released
        assert np.array_equal(rd.level_starts, rr.level_starts), (view, side, mode)
        for k in range(rr.n_levels):
            s, e = rr.level_starts[k], rr.level_starts[k + 1]
            assert set(rd.order[s:e].tolist()) == set(rr.order[s:e].tolist()), (view, side, mode, k)
        if mode == "exact":
            assert ray_order_violations(topo, rd.order, grid)["violations"] == 0
        counts.append(rd.extra_edges)
    assert counts[0] < counts[1] and counts[2] < counts[1] and counts[3] == 0 < counts[4]
