"""The exact mode's boundary pass on the OpenCL device against the numpy pass
(its oracle): the same extra edges and fragment counts on the non-convex hard
cases, on random orthographic and perspective views and on real meshes, with
every slab and edge-set size the budget can force; and orders free of
ray-order violations through the sorter."""
import logging

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tetsprite import sorter
from tetsprite.sorter import PixelGrid, nonconvex
from tetsprite.sorter.check import ray_order_violations
from tetsprite.sorter.hard_cases import pinwheel, ring, spherical_hole, two_blocks
from tetsprite.testing import data_file, random_views

pytestmark = pytest.mark.opencl

MESHES = {"two blocks": two_blocks, "ring": ring, "spherical hole": spherical_hole,
          "pinwheel": pinwheel}
VIEWS = [dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(1, 0.3, 0.2)), dict(view_dir=(0, 0, -1)),
         dict(view_dir=(1, 0, 0)), dict(eye=(2.0, 1.8, 3.7)), dict(eye=(0.5, 0.5, 0.5)),
         dict(eye=(0.5, 0.5, 1.02))]


_PASSES = {}


def _pass(boundary_env, name, mesh_fn):
    """One Topology and BoundaryPass per hard-case mesh for the module."""
    from tetsprite.sorter.boundary_cl import BoundaryPass
    if name not in _PASSES:
        topo = sorter.Topology(mesh_fn())
        _PASSES[name] = (topo, BoundaryPass(boundary_env, topo))
    return _PASSES[name]


def assert_same_edges(topo, bp, grid):
    # the numpy pass culling as the device pass did (the same fragments), and
    # the same edges as the plain pass that rasterises every face whole
    dsrc, ddst, dfrag = bp.edges(grid)
    src, dst, nfrag = nonconvex.boundary_edges(topo, grid, cull=bp.last["cull"])
    plain = nonconvex.boundary_edges(topo, grid, cull=False)
    assert np.array_equal(plain[0], src) and np.array_equal(plain[1], dst), grid
    assert dsrc.dtype == np.int32 and ddst.dtype == np.int32
    assert dfrag == nfrag, (grid, dfrag, nfrag)
    assert np.array_equal(dsrc, src) and np.array_equal(ddst, dst), \
        (grid, sorted(set(zip(src.tolist(), dst.tolist())) ^ set(zip(dsrc.tolist(), ddst.tolist()))))
    return len(src)


@pytest.mark.parametrize("name", MESHES)
def test_same_edges_as_numpy_on_the_hard_cases(boundary_env, name):
    topo, bp = _pass(boundary_env, name, MESHES[name])
    total = 0
    for view in VIEWS:
        for w, h in ((96, 96), (61, 37)):
            total += assert_same_edges(topo, bp, PixelGrid.covering(topo.mesh, width=w, height=h,
                                                                    **view))
    assert total > 0          # the views do see gaps along the rays


_view = random_views()


@given(name=st.sampled_from(sorted(MESHES)), view=_view,
       size=st.tuples(st.integers(1, 70), st.integers(1, 70)))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
def test_same_edges_as_numpy_on_random_views(boundary_env, name, view, size):
    topo, bp = _pass(boundary_env, name, MESHES[name])
    try:
        grid = PixelGrid.covering(topo.mesh, width=size[0], height=size[1], **view)
    except ValueError:            # an eye on the mesh's centre has no framing direction
        return
    assert_same_edges(topo, bp, grid)


# post.vtk: folded cells (a defect of the file) leave a few violations whichever
# pass makes the edges; its edges are compared all the same
@pytest.mark.parametrize("rel, rays_ok", [("spx/spx.inp", True), ("sfepy/elbow.mesh", True),
                                          ("sfepy/wheelset.vtk", True),
                                          ("post_vtk/post.vtk", False)])
def test_same_edges_on_real_meshes_and_no_ray_order_violations(boundary_env, rel, rays_ok):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    from tetsprite.sorter.view import Camera
    mesh = sorter.read_mesh(data_file(rel), drop_degenerate=True)
    topo = sorter.Topology(mesh)
    bp = BoundaryPass(boundary_env, topo)
    s = sorter.Sorter(topo, backend="opencl")
    eye = tuple(mesh.bounds[1] * 1.5 - mesh.bounds[0] * 0.5)
    for cam in (Camera.orbit(mesh, 30, 20), Camera.framing(mesh, eye=eye)):
        assert_same_edges(topo, bp, PixelGrid.from_camera(cam, 256, 256))
        grid = PixelGrid.from_camera(cam, 64, 64)
        res = s.sort(mode="exact", grid=grid, **grid.view)
        if rays_ok and res.released == 0:
            assert ray_order_violations(topo, res.order, grid)["violations"] == 0, rel


def test_slabs_and_a_growing_edge_set_give_the_same_edges(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(ring())
    grid = PixelGrid.covering(topo.mesh, width=120, height=90, view_dir=(0.2, 0.1, 1.0))
    whole = BoundaryPass(boundary_env, topo)
    assert_same_edges(topo, whole, grid)
    assert whole.last["slabs"] == 1
    # a budget of a few rows' scratch: many slabs
    row = 12 * int(whole.last["candidates"] / grid.height) + 8 * (grid.width + 1)
    small = BoundaryPass(boundary_env, topo, budget_bytes=12 * whole.last["bins"] + 6 * row)
    assert_same_edges(topo, small, grid)
    assert small.last["slabs"] > 3
    # an edge set that fills up: grown and run again
    tiny = BoundaryPass(boundary_env, topo)
    tiny.edge_cap = 2
    n = assert_same_edges(topo, tiny, grid)
    assert n > 2 and tiny.edge_cap > 2


def test_a_row_over_the_budget_is_refused_with_the_reason(boundary_env):
    from tetsprite import TetspriteError
    from tetsprite.sorter.boundary_cl import BoundaryBudgetError, BoundaryPass
    topo = sorter.Topology(two_blocks())
    bp = BoundaryPass(boundary_env, topo, budget_bytes=4096)
    grid = PixelGrid.covering(topo.mesh, width=400, height=400, view_dir=(0.2, 0.1, 1.0))
    with pytest.raises(BoundaryBudgetError, match=r"at 400x400 needs .* over its budget") as exc:
        bp.edges(grid)
    assert isinstance(exc.value, TetspriteError) and isinstance(exc.value, MemoryError)


def test_the_sorter_takes_the_device_pass_and_orders_every_ray(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    mesh = ring()
    topo = sorter.Topology(mesh)
    s = sorter.Sorter(topo, backend="opencl")
    ref = sorter.Sorter(topo, backend="numpy")
    for view in VIEWS[:5]:
        grid = PixelGrid.covering(mesh, width=80, height=80, **view)
        res = s.sort(mode="exact", grid=grid, **view)
        assert res.extra_edges == ref.sort(mode="exact", grid=grid, **view).extra_edges > 0
        assert ray_order_violations(topo, res.order, grid)["violations"] == 0
    assert isinstance(s.engine._boundary.__self__, BoundaryPass)


def test_a_device_without_64_bit_atomics_falls_back_to_numpy(boundary_env, caplog):
    from tetsprite.sorter import boundary_cl
    from tetsprite.sorter.errors import NoDeviceError

    class NoAtomics:
        has_fp64 = True
        name = "a device without 64-bit atomics"

        class device:
            extensions = "cl_khr_fp64 cl_khr_global_int32_base_atomics"

    assert boundary_cl.device_supports(boundary_env) and not boundary_cl.device_supports(NoAtomics)
    topo = sorter.Topology(two_blocks())
    grid = PixelGrid.covering(topo.mesh, width=48, height=48, view_dir=(0.2, 0.1, 1.0))
    with pytest.raises(NoDeviceError, match="lacks float64 or 64-bit atomics .*for_engine"):
        boundary_cl.BoundaryPass(NoAtomics, topo)
    with caplog.at_level(logging.INFO, logger="tetsprite.sorter.boundary_cl"):
        edges = boundary_cl.for_engine(NoAtomics, topo)
    assert "runs in numpy" in caplog.text
    got, want = edges(grid), nonconvex.boundary_edges(topo, grid)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]) and len(got[0])


def test_boundary_source_inlines_its_row_header_and_ships_it():
    from importlib import resources

    from tetsprite import kernels
    src = kernels.source("boundary")
    assert '#include "' not in src
    # the row work (boundary_row.h) comes before the kernels that call it
    assert src.index("inline void one_row(") < src.index("__kernel void bands(")
    assert src.index("inline int2 row_span(") < src.index("__kernel void bin_fill(")
    assert resources.files("tetsprite.kernels").joinpath("boundary_row.h").is_file()
