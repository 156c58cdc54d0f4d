"""Exact ties (faces edge-on to the view) and OpenCL vs numpy stage by stage."""
import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import twin as reference
from tetsprite.sorter.view import local_projection

TIE_VIEWS = [(0, 0, -1), (1, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 1), (0, 1, -1),
             (1, 1, 1), (-1, 1, 1), (1, -1, 1), (1e-7, 0, -1), (1, 1e-7, 0), (1, 1, 1 + 1e-7)]


@pytest.fixture(scope="module", params=[5, 6])
def grid(request):
    pts, tets = sorter.grid_tets(7, scheme=request.param, bounds=((-1, 2, 3), (2, 3.5, 4.2)))
    return sorter.Topology(sorter.TetMesh(pts, tets))


@pytest.mark.parametrize("v", TIE_VIEWS)
def test_axis_and_diagonal_views_have_no_violations(grid, v, backend):
    res = sorter.Sorter(grid, backend=backend).sort(view_dir=v)
    assert res.released == 0
    assert sorter.check_order(grid, res.order, view_dir=v) == 0


def test_axis_views_make_many_exact_ties(grid):
    view = local_projection(grid.mesh, (0, 0, -1))
    dec = reference.orient(grid, view)
    assert (dec == 0).sum() > grid.n_interior // 4   # thousands of faces edge-on


def test_eye_on_grid_planes(grid, backend):
    # the eye on many face planes at once (an interior grid vertex)
    eye = grid.mesh.points[len(grid.mesh.points) // 2]
    res = sorter.Sorter(grid, backend=backend).sort(eye=eye)
    assert sorter.check_order(grid, res.order, eye=eye) == 0


def _level_sizes(res):
    return np.diff(res.level_starts).tolist()


@pytest.mark.opencl
@pytest.mark.parametrize("view", [dict(view_dir=(0.3, -0.2, 0.9)), dict(view_dir=(0, 0, 1)),
                                  dict(view_dir=(1, 1, 1)), dict(eye=(0.5, 3.0, 3.5)),
                                  dict(eye=(0.4, 2.7, 3.3))])
@pytest.mark.parametrize("strategy", ["single", "persistent", "levels", "owners", "auto"])
def test_opencl_matches_numpy_stage_by_stage(grid, view, strategy):
    from tetsprite.sorter.device import opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    a = sorter.Sorter(grid, backend="numpy").stages(**view)
    b = sorter.Sorter(grid, backend="opencl", strategy=strategy).stages(**view)
    assert np.array_equal(a["dec"], b["dec"]), "orient"
    assert np.array_equal(a["indeg"], b["indeg"]), "in-degree"
    assert np.array_equal(a["succ"], b["succ"]), "successor masks"
    # successor sets per row, through the neighbour table
    nbr = grid.nbr
    for c in range(0, grid.n_cells, 97):
        sa = {nbr[c, j] for j in range(4) if a["succ"][c] >> j & 1}
        sb = {nbr[c, j] for j in range(4) if b["succ"][c] >> j & 1}
        assert sa == sb
    ra, rb = a["result"], b["result"]
    assert _level_sizes(ra) == _level_sizes(rb), "level sizes"
    for k in range(ra.n_levels):
        s, e = ra.level_starts[k], ra.level_starts[k + 1]
        assert set(ra.order[s:e].tolist()) == set(rb.order[s:e].tolist()), f"level {k}"


def test_float32_fast_path_agrees_with_float64(grid):
    rng = np.random.default_rng(0)
    for _ in range(5):
        v = rng.normal(size=3)
        view = local_projection(grid.mesh, v)
        fast = reference.orient(grid, view)
        exact = reference.decide64(grid, np.arange(grid.n_interior), view)
        assert np.array_equal(fast, exact)


def test_engines_are_interchangeable_stage_by_stage(grid):
    """Both engines have one interface: the same calls, the same results (the
    order compared level by level as sets), and the driver takes either."""
    from tetsprite.sorter.nonconvex import extra_edges
    from tetsprite.sorter.twin import NumpyEngine
    from tetsprite.testing import opencl_ok
    if not opencl_ok():
        pytest.skip("no OpenCL device")
    from tetsprite.sorter.opencl import OpenCLEngine
    engines = [NumpyEngine(grid), OpenCLEngine(grid)]
    view = local_projection(grid.mesh, (0.3, -0.5, 0.8))
    key = lambda cells: view.depth(grid.mesh.local_points[grid.mesh.tets[cells]].mean(axis=1))  # noqa: E731
    m = grid.n_cells
    extra = extra_edges(m, np.zeros(0, np.int32), np.zeros(0, np.int32))
    out = []
    for e in engines:
        e.orient(view)
        dec = e.read_decisions()
        e.successors(extra)
        indeg, succ = e.read_cells()
        order, starts, released, seconds = e.search(key)
        assert set(seconds) == {"orient", "successors", "bfs"}
        assert all(isinstance(v, float) and v >= 0 for v in seconds.values()), seconds
        levels = [frozenset(order[a:b].tolist()) for a, b in zip(starts[:-1], starts[1:])]
        out.append((dec, indeg, succ, levels, released))
    (d0, i0, s0, l0, r0), (d1, i1, s1, l1, r1) = out
    np.testing.assert_array_equal(d0, d1)
    np.testing.assert_array_equal(i0, i1)
    np.testing.assert_array_equal(s0, s1)
    assert l0 == l1 and r0 == r1 == 0
    for e in engines:
        res = sorter.Sorter(grid, engine=e).sort(view_dir=(0.3, -0.5, 0.8))
        assert sorter.check_order(grid, res.order, view_dir=(0.3, -0.5, 0.8)) == 0
