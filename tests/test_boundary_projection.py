"""The banded boundary pass projects the boundary on the device: the same
edges and fragments as the numpy pass (which projects with the same
expressions), the host projection where a triangle reaches the near plane,
and buffers and kernel arguments kept across views and meshes."""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import PixelGrid, nonconvex
from tetsprite.sorter.hard_cases import pinwheel, ring, spherical_hole, two_blocks

pytestmark = pytest.mark.opencl

OUTSIDE = [dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(-1, 0.3, 0.2)),
           dict(view_dir=(0, 0, -1)), dict(eye=(2.0, 1.8, 3.7)), dict(eye=(-1.5, 0.4, -2.2))]


def same_as_numpy(topo, bp, grid):
    # the numpy pass culling as the device pass did (the same fragments), and
    # the same edges as the plain pass that rasterises every face whole
    dsrc, ddst, dfrag = bp.edges(grid)
    src, dst, nfrag = nonconvex.boundary_edges(topo, grid, cull=bp.last["cull"])
    plain = nonconvex.boundary_edges(topo, grid, cull=False)
    assert np.array_equal(plain[0], src) and np.array_equal(plain[1], dst), grid
    assert dfrag == nfrag, (grid, dict(bp.last), dfrag, nfrag)
    assert np.array_equal(dsrc, src) and np.array_equal(ddst, dst), (grid, dict(bp.last))
    return nfrag


@pytest.mark.parametrize("mesh_fn", [two_blocks, ring, spherical_hole, pinwheel])
def test_the_device_projection_gives_the_numpy_edges(boundary_env, mesh_fn):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(mesh_fn())
    bp = BoundaryPass(boundary_env, topo)
    frags = 0
    for view in OUTSIDE:
        for w, h in ((96, 96), (61, 37)):
            frags += same_as_numpy(topo, bp, PixelGrid.covering(topo.mesh, width=w, height=h,
                                                                **view))
            assert bp.last["path"] == "banded" and bp.last["projected"] == "device"
    assert frags > 0


def test_a_view_reaching_the_near_plane_is_projected_on_the_host(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(spherical_hole())
    bp = BoundaryPass(boundary_env, topo)
    # the eye in the cavity: boundary faces all around it, some behind it
    inside = PixelGrid.perspective((0.5, 0.5, 0.5), (0.5, 0.5, 0.0), (0, 1, 0), 70, 80, 60)
    outside = PixelGrid.covering(topo.mesh, width=80, height=60, eye=(2.0, 1.8, 3.7))
    for grid, where in ((inside, "host"), (outside, "device"), (inside, "host"),
                        (outside, "device")):
        assert same_as_numpy(topo, bp, grid) > 0
        assert bp.last["projected"] == where, (where, dict(bp.last))


def test_buffers_and_arguments_kept_across_views_and_meshes(boundary_env):
    # two meshes' passes on one device, views and image sizes changing and
    # repeating: every view gives its own mesh's numpy edges
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topos = [sorter.Topology(ring()), sorter.Topology(spherical_hole())]
    passes = [BoundaryPass(boundary_env, t) for t in topos]
    seen = set()
    for view, size in [(OUTSIDE[0], (90, 70)), (OUTSIDE[0], (90, 70)), (OUTSIDE[3], (90, 70)),
                       (OUTSIDE[3], (40, 120)), (OUTSIDE[1], (130, 50)), (OUTSIDE[0], (90, 70))]:
        for topo, bp in zip(topos, passes):
            grid = PixelGrid.covering(topo.mesh, width=size[0], height=size[1], **view)
            same_as_numpy(topo, bp, grid)
            seen.add(bp.edges(grid)[2])
    assert len(seen) > 4


def test_the_pass_projects_as_the_grid_does():
    topo = sorter.Topology(spherical_hole())
    geom = nonconvex.boundary_geometry(topo)
    for view in OUTSIDE:
        grid = PixelGrid.covering(topo.mesh, width=70, height=50, **view)
        vc = nonconvex.view_constants(grid)
        assert nonconvex.view_constants(grid) is vc
        x, y, z = nonconvex.project_points(geom.points, vc)
        gx, gy, gz = grid.project(geom.points)
        for a, b in ((x, gx), (y, gy), (z, gz)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)
    other = PixelGrid.covering(topo.mesh, width=71, height=50, **OUTSIDE[-1])
    assert nonconvex.view_constants(other).width == 71


def test_a_new_out_buffer_holds_no_stale_clip_stamp(boundary_env):
    # device memory comes uninitialised: a head holding the stamp of the
    # next view must not send it to the host projection
    from tetsprite.sorter.boundary_cl import BoundaryPass
    from tetsprite.sorter.constants import BND_OUT_HEAD, BND_ST_CLIP
    topo = sorter.Topology(two_blocks())
    grid = PixelGrid.covering(topo.mesh, width=60, height=50, **OUTSIDE[0])
    bp = BoundaryPass(boundary_env, topo)
    cl = boundary_env.cl
    out = bp._buf("b_out", 8 * (BND_OUT_HEAD + bp.edge_cap))
    stale = np.zeros(BND_OUT_HEAD, np.int64)
    stale[BND_ST_CLIP] = bp._stamp + 1
    cl.enqueue_copy(boundary_env.queue, out, stale)
    same_as_numpy(topo, bp, grid)
    assert bp.last["projected"] == "device"
