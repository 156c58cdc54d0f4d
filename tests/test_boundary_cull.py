"""The cull of the boundary pass (tetsprite.sorter.boundary_cull): the culled
pass, numpy and device, gives exactly the edges of the plain pass that
rasterises every boundary face whole -- on the hard cases (disconnected
pieces, nested shells, touching pieces with coplanar faces at equal depth,
perspective with the eye near a face or inside a cavity), on random views
and on real meshes -- and it does remove faces and fragments."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tetsprite import sorter
from tetsprite.sorter import PixelGrid, boundary_cull, nonconvex
from tetsprite.sorter.hard_cases import pinwheel, ring, spherical_hole, two_blocks
from tetsprite.testing import data_file, random_views


def nested_shells():
    """A hollow cube (a 6^3 grid, 6 tets per hex, minus the central 4^3 hexes)
    and, inside its cavity, a smaller solid cube that touches nothing."""
    p, t = sorter.grid_tets(6, scheme=6)
    c = p[t].mean(axis=1)
    shell = t[~(np.abs(c - 0.5) < 1 / 3).all(axis=1)]
    q, u = sorter.grid_tets(2, bounds=((0.4, 0.4, 0.4), (0.6, 0.6, 0.6)))
    return sorter.TetMesh(np.vstack([p, q]), np.vstack([shell, u + len(p)]))


def touching_blocks():
    """Two blocks meeting along the plane z = 1 with different grids: the top
    face of one and the bottom face of the other are coplanar, so a ray
    leaves one and enters the other at the same depth."""
    p1, t1 = sorter.grid_tets(2, bounds=((0, 0, 0), (1, 1, 1)))
    p2, t2 = sorter.grid_tets(3, bounds=((0, 0, 1), (1, 1, 2)))
    return sorter.TetMesh(np.vstack([p1, p2]), np.vstack([t1, t2 + len(p1)]))


MESHES = {"two blocks": two_blocks, "ring": ring, "spherical hole": spherical_hole,
          "pinwheel": pinwheel, "nested shells": nested_shells,
          "touching blocks": touching_blocks}
# axis-aligned views put whole faces at one depth; the eyes at (0.5, 0.5, 0.5)
# lie in the cavities, (0.5, 0.5, 1.02) just above a face
VIEWS = [dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(1, 0.3, 0.2)), dict(view_dir=(0, 0, -1)),
         dict(view_dir=(1, 0, 0)), dict(view_dir=(0.3, -0.2, 0.9)), dict(eye=(2.0, 1.8, 3.7)),
         dict(eye=(0.5, 0.5, 0.5)), dict(eye=(0.5, 0.5, 1.02)), dict(eye=(-1.5, 0.4, -2.2))]

_TOPOS = {}


def _topo(name):
    if name not in _TOPOS:
        _TOPOS[name] = sorter.Topology(MESHES[name]())
    return _TOPOS[name]


def _grid(topo, view, w, h):
    try:
        return PixelGrid.covering(topo.mesh, width=w, height=h, **view)
    except ValueError:            # an eye on the mesh's centre has no framing direction
        return None


def assert_culled_numpy_is_plain(topo, grid):
    """The culled numpy pass's edges are the plain pass's; returns (edges,
    culled fragments, plain fragments)."""
    src, dst, n_cull = nonconvex.boundary_edges(topo, grid, cull=True)
    psrc, pdst, n_plain = nonconvex.boundary_edges(topo, grid, cull=False)
    assert np.array_equal(src, psrc) and np.array_equal(dst, pdst), \
        (grid, sorted(set(zip(src.tolist(), dst.tolist()))
                      ^ set(zip(psrc.tolist(), pdst.tolist()))))
    assert n_cull <= n_plain
    return len(src), n_cull, n_plain


def assert_culled_device_is_plain(topo, bp, grid):
    """The device pass, culling, gives the plain pass's edges and the culled
    numpy pass's fragments."""
    dsrc, ddst, dfrag = bp.edges(grid)
    psrc, pdst, _ = nonconvex.boundary_edges(topo, grid, cull=False)
    assert np.array_equal(dsrc, psrc) and np.array_equal(ddst, pdst), (grid, dict(bp.last))
    assert dfrag == nonconvex.boundary_edges(topo, grid, cull=bp.last["cull"])[2], grid
    return len(dsrc)


@pytest.mark.parametrize("name", sorted(MESHES))
def test_culled_numpy_pass_gives_the_plain_edges_on_the_hard_cases(name):
    topo = _topo(name)
    edges = culled = plain = 0
    for view in VIEWS:
        for w, h in ((96, 96), (61, 37), (5, 130)):
            grid = _grid(topo, view, w, h)
            if grid is not None:
                e, c, p = assert_culled_numpy_is_plain(topo, grid)
                edges, culled, plain = edges + e, culled + c, plain + p
    assert edges > 0 and culled <= plain


@pytest.mark.opencl
@pytest.mark.parametrize("name", sorted(MESHES))
def test_culled_device_pass_gives_the_plain_edges_on_the_hard_cases(boundary_env, name):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = _topo(name)
    bp = BoundaryPass(boundary_env, topo, path="banded")
    edges = 0
    for view in VIEWS:
        for w, h in ((96, 96), (61, 37), (5, 130)):
            grid = _grid(topo, view, w, h)
            if grid is not None:
                edges += assert_culled_device_is_plain(topo, bp, grid)
                assert bp.last["cull"] and bp.last["path"] == "banded"
    assert edges > 0


_view = random_views()


@given(name=st.sampled_from(sorted(MESHES)), view=_view,
       size=st.tuples(st.integers(1, 70), st.integers(1, 70)))
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_culled_numpy_pass_gives_the_plain_edges_on_random_views(name, view, size):
    topo = _topo(name)
    grid = _grid(topo, view, *size)
    if grid is not None:
        assert_culled_numpy_is_plain(topo, grid)


_PASSES = {}


@pytest.mark.opencl
@given(name=st.sampled_from(sorted(MESHES)), view=_view,
       size=st.tuples(st.integers(1, 70), st.integers(1, 70)))
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
def test_culled_device_pass_gives_the_plain_edges_on_random_views(boundary_env, name, view, size):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = _topo(name)
    if name not in _PASSES:
        _PASSES[name] = BoundaryPass(boundary_env, topo)
    grid = _grid(topo, view, *size)
    if grid is not None:
        assert_culled_device_is_plain(topo, _PASSES[name], grid)


REAL = ["mixed_small/tetraMesh.vtk", "mixed_small/CylinderLinear.vtk", "sfepy/elbow.mesh",
        "post_vtk/post.vtk", "spx/spx.inp", "disk_out_ref/disk_out_ref.ex2"]


def _real_grids(mesh, size):
    from tetsprite.sorter.view import Camera
    eye = tuple(mesh.bounds[1] * 1.5 - mesh.bounds[0] * 0.5)
    for cam in (Camera.orbit(mesh, 30, 20), Camera.orbit(mesh, 200, -35, perspective=True),
                Camera.framing(mesh, eye=eye)):
        yield PixelGrid.from_camera(cam, *size)


@pytest.mark.parametrize("rel", REAL)
def test_culled_numpy_pass_gives_the_plain_edges_on_real_meshes(rel):
    mesh = sorter.read_mesh(data_file(rel), drop_degenerate=True)
    topo = sorter.Topology(mesh)
    culled = plain = 0
    for grid in _real_grids(mesh, (160, 128)):
        _, c, p = assert_culled_numpy_is_plain(topo, grid)
        culled, plain = culled + c, plain + p
    assert culled < plain


@pytest.mark.opencl
@pytest.mark.parametrize("rel", REAL)
def test_culled_device_pass_gives_the_plain_edges_on_real_meshes(boundary_env, rel):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    mesh = sorter.read_mesh(data_file(rel), drop_degenerate=True)
    topo = sorter.Topology(mesh)
    bp = BoundaryPass(boundary_env, topo)
    for grid in _real_grids(mesh, (160, 128)):
        assert_culled_device_is_plain(topo, bp, grid)
        assert bp.last["cull"]


def test_the_cull_removes_faces_and_fragments_on_a_mesh_with_a_cavity():
    # seen from outside, the outer cube's front faces have no exit in front of
    # them and its back faces no entry behind them: only the faces in front
    # of and behind the cavity on screen are left (measured: 364 of 664
    # faces, 44 % of the fragments)
    topo = _topo("nested shells")
    grid = PixelGrid.covering(topo.mesh, width=128, height=128, view_dir=(0.2, 0.1, 1.0))
    pb = nonconvex.project_boundary(nonconvex.boundary_geometry(topo), grid)
    boxes = nonconvex.pixel_boxes(pb.x, pb.y, grid.width, grid.height)
    cb = boundary_cull.cull_boxes(pb.z, pb.facing, boxes, grid.width, grid.height)
    assert 0.9 * len(pb.cells) < cb.faces <= len(pb.cells) and 0 < cb.kept < 0.7 * cb.faces
    kept = cb.pixels()
    whole = (np.maximum(boxes[1] - boxes[0] + 1, 0) * np.maximum(boxes[3] - boxes[2] + 1, 0)).sum()
    assert kept < 0.6 * whole
    edges, culled, plain = assert_culled_numpy_is_plain(topo, grid)
    assert edges > 0 and culled < 0.6 * plain
    # a kept box lies within its triangle's box
    t = cb.tri
    assert ((cb.i0 >= boxes[0][t]) & (cb.i1 <= boxes[1][t]) & (cb.i0 <= cb.i1)).all()
    assert ((cb.j0 >= boxes[2][t]) & (cb.j1 <= boxes[3][t]) & (cb.j0 <= cb.j1)).all()


@pytest.mark.opencl
def test_the_device_pass_reports_what_it_culled(boundary_env):
    from tetsprite.sorter.boundary_cl import BoundaryPass
    topo = _topo("nested shells")
    grid = PixelGrid.covering(topo.mesh, width=128, height=128, view_dir=(0.2, 0.1, 1.0))
    culled, plain = BoundaryPass(boundary_env, topo), BoundaryPass(boundary_env, topo, cull=False)
    a, b = culled.edges(grid), plain.edges(grid)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and len(a[0])
    assert a[2] < 0.6 * b[2]
    assert culled.last["cull"] and 0 < culled.last["culled"] < culled.last["triangles"]
    assert culled.last["kept_candidates"] < 0.6 * culled.last["candidates"]
    assert not plain.last["cull"] and plain.last["culled"] == 0
    assert plain.last["kept_candidates"] == plain.last["candidates"]


def test_depth_bounds_hold_every_corner_with_a_margin():
    rng = np.random.default_rng(3)
    z = rng.standard_normal((200, 3)) * 10.0 ** rng.integers(-3, 4, (200, 1))
    lo, hi = boundary_cull.depth_bounds(z)
    zl, zh = z.min(axis=1), z.max(axis=1)
    big = np.abs(z).max(axis=1)
    assert (lo < zl).all() and (hi > zh).all()
    assert (zl - lo <= 2e-9 * big).all() and (hi - zh <= 2e-9 * big).all()
