"""The two paths of the device boundary pass (banded: one launch, the
device lists each band's triangles; binned: rows counted on the host) give
the numpy pass's edges and fragment counts, whatever the band count, and
when a band's fragment scratch or the edge set must grow mid-view."""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import PixelGrid, nonconvex
from tetsprite.sorter.hard_cases import pinwheel, ring, spherical_hole, two_blocks

pytestmark = pytest.mark.opencl

VIEWS = [dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(1, 0.3, 0.2)), dict(view_dir=(0, 0, -1)),
         dict(eye=(2.0, 1.8, 3.7)), dict(eye=(0.5, 0.5, 1.02))]


def same_as_numpy(topo, bp, grid):
    # the numpy pass culling as the device pass did (the same fragments), and
    # the same edges as the plain pass that rasterises every face whole
    dsrc, ddst, dfrag = bp.edges(grid)
    src, dst, nfrag = nonconvex.boundary_edges(topo, grid, cull=bp.last["cull"])
    plain = nonconvex.boundary_edges(topo, grid, cull=False)
    assert np.array_equal(plain[0], src) and np.array_equal(plain[1], dst), grid
    assert dfrag == nfrag, (grid, bp.last, dfrag, nfrag)
    assert np.array_equal(dsrc, src) and np.array_equal(ddst, dst), (grid, bp.last)
    return len(src)


@pytest.mark.parametrize("path", ["banded", "binned"])
@pytest.mark.parametrize("mesh_fn", [two_blocks, ring, spherical_hole, pinwheel])
def test_each_path_gives_the_numpy_edges(boundary_env, path, mesh_fn):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(mesh_fn())
    bp = BoundaryPass(boundary_env, topo, path=path)
    total = 0
    for view in VIEWS:
        for w, h in ((96, 96), (61, 37), (5, 130)):
            total += same_as_numpy(topo, bp, PixelGrid.covering(topo.mesh, width=w, height=h,
                                                                **view))
            assert bp.last["path"] == path
    assert total > 0


@pytest.mark.parametrize("n_bands", [1, 3, 7, None])
def test_any_number_of_bands_gives_the_same_edges(boundary_env, n_bands):
    # None: one row per band (what a GPU device gets)
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(ring())
    bp = BoundaryPass(boundary_env, topo, path="banded")
    bp.n_bands = n_bands
    for view in VIEWS[:4]:
        assert same_as_numpy(topo, bp, PixelGrid.covering(topo.mesh, width=80, height=70,
                                                          **view)) > 0


@pytest.mark.parametrize("cull", [False, True])
def test_a_short_band_scratch_or_edge_set_grows_and_the_view_runs_again(boundary_env, cull):
    # the scratch holds a row's candidates: with the cull, those of the boxes left
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(spherical_hole())
    grid = PixelGrid.covering(topo.mesh, width=120, height=90, view_dir=(0.2, 0.1, 1.0))
    bp = BoundaryPass(boundary_env, topo, path="banded", cull=cull)
    bp.scratch, bp.edge_cap = 4, 2
    n = same_as_numpy(topo, bp, grid)
    assert n > 2 and bp.edge_cap > 2
    assert bp.last["cull"] == cull
    assert bp.last["kept_candidates"] == bp.last["candidates"] or cull
    assert bp.scratch > 4 and bp.scratch >= bp.last["kept_candidates"] / grid.height
    # the grown buffers serve the next views as they are
    scratch, cap = bp.scratch, bp.edge_cap
    for view in VIEWS[1:3]:
        same_as_numpy(topo, bp, PixelGrid.covering(topo.mesh, width=120, height=90, **view))
    assert bp.scratch >= scratch and bp.edge_cap >= cap


def test_auto_takes_the_banded_path_unless_the_budget_is_short(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(ring())
    grid = PixelGrid.covering(topo.mesh, width=120, height=90, view_dir=(0.2, 0.1, 1.0))
    bp = BoundaryPass(boundary_env, topo)
    same_as_numpy(topo, bp, grid)
    assert bp.last["path"] == "banded" and bp.last["slabs"] == 1
    # a budget below the banded path's lists: the binned path, in slabs
    row = 12 * int(bp.last["candidates"] / grid.height) + 8 * (grid.width + 1)
    small = BoundaryPass(boundary_env, topo, budget_bytes=12 * bp.last["bins"] + 6 * row)
    same_as_numpy(topo, small, grid)
    assert small.last["path"] == "binned" and small.last["slabs"] > 1


def test_an_unknown_path_is_refused(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    with pytest.raises(ValueError, match="path must be one of"):
        BoundaryPass(boundary_env, sorter.Topology(two_blocks()), path="tiled")



def test_banded_path_with_narrow_and_wide_boxes_gives_the_numpy_edges(boundary_env):
    # boxes under 3 columns are their own span, wider ones get the row's span:
    # both kinds over these views, the numpy edges either way
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = sorter.Topology(spherical_hole())
    bp = BoundaryPass(boundary_env, topo, path="banded")
    narrow = wide = 0
    for w, h in ((40, 30), (300, 240)):
        for view in VIEWS[:4]:
            grid = PixelGrid.covering(topo.mesh, width=w, height=h, **view)
            pb = nonconvex.project_boundary(nonconvex.boundary_geometry(topo), grid)
            i0, i1, j0, j1 = nonconvex.pixel_boxes(pb.x, pb.y, w, h)
            cols = (i1 - i0 + 1)[(i1 >= i0) & (j1 >= j0)]
            narrow, wide = narrow + int((cols < 3).sum()), wide + int((cols >= 3).sum())
            same_as_numpy(topo, bp, grid)
    assert narrow > 0 and wide > 0, (narrow, wide)
