"""One device boundary pass kept across views: views of other sizes,
directions and projections, one after the other, give the edges of a fresh
pass and of the numpy pass (the buffers, the edge set's generations and the
kernels' arguments carried from one view to the next change nothing), and a
view that misses the mesh gives no edge and leaves the pass sound."""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import PixelGrid, nonconvex
from tetsprite.sorter.hard_cases import ring, spherical_hole

pytestmark = pytest.mark.opencl

# sizes growing and shrinking, so that buffers sized for one view serve smaller ones
SEQUENCE = [(dict(view_dir=(0.2, 0.1, 1.0)), (200, 150)), (dict(view_dir=(1, 0.3, 0.2)), (40, 30)),
            (dict(eye=(2.0, 1.8, 3.7)), (5, 130)), (dict(view_dir=(0.2, 0.1, 1.0)), (200, 150)),
            (dict(eye=(0.5, 0.5, 1.02)), (97, 61)), (dict(view_dir=(0, 0, -1)), (1, 1)),
            (dict(view_dir=(1, 0.3, 0.2)), (256, 256))]


def _edges_equal(a, b):
    return np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]


@pytest.mark.parametrize("cull", [True, False])
@pytest.mark.parametrize("mesh_fn", [spherical_hole, ring])
def test_a_pass_kept_across_views_gives_the_edges_of_fresh_passes(boundary_env, mesh_fn, cull):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(mesh_fn())
    kept = BoundaryPass(boundary_env, topo, cull=cull)
    total = 0
    for view, (w, h) in SEQUENCE:
        grid = PixelGrid.covering(topo.mesh, width=w, height=h, **view)
        got = kept.edges(grid)
        fresh = BoundaryPass(boundary_env, topo, cull=cull).edges(grid)
        want = nonconvex.boundary_edges(topo, grid, cull=cull)
        assert _edges_equal(got, fresh), (grid, kept.last)
        assert _edges_equal(got, want), (grid, kept.last)
        total += len(got[0])
    assert total > 0


def test_a_view_that_misses_the_mesh_gives_no_edges(boundary_env):
    # the image looks past the mesh: no boundary face has a pixel centre, the
    # cull has nothing to keep, and the next view is still right
    from tetsprite.sorter.boundary_cl import BoundaryPass
    from tetsprite.sorter.boundary_cull import cull_boxes
    topo = sorter.Topology(spherical_hole())
    bp = BoundaryPass(boundary_env, topo)
    centre = topo.mesh.points.mean(axis=0) + np.array([50.0, 0.0, 0.0])
    away = PixelGrid.ortho((0, 0, -1), (0, 1, 0), centre, 0.5, 64, 48)
    pb = nonconvex.project_boundary(bp.geometry, away)
    boxes = nonconvex.pixel_boxes(pb.x, pb.y, away.width, away.height)
    assert cull_boxes(pb.z, pb.facing, boxes, away.width, away.height).faces == 0
    src, dst, frags = bp.edges(away)
    assert len(src) == len(dst) == frags == 0
    assert _edges_equal((src, dst, frags), nonconvex.boundary_edges(topo, away))
    grid = PixelGrid.covering(topo.mesh, width=120, height=90, view_dir=(0.2, 0.1, 1.0))
    got, want = bp.edges(grid), nonconvex.boundary_edges(topo, grid)
    assert len(want[0]) > 0 and _edges_equal(got, want)
