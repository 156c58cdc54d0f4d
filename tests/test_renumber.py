"""Locality renumbering: the sorter works on cells renumbered along a
space-filling curve and still answers in the user's cell ids, with the same
levels as a sort of the input numbering."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.spatial import Delaunay

from tetsprite import sorter
from tetsprite.sorter import PixelGrid
from tetsprite.sorter.check import ray_order_violations
from tetsprite.sorter.hard_cases import pinwheel, ring, sliver_mesh, two_blocks
from tetsprite.sorter.renumber import curve_order, morton_keys, renumbered_mesh

_CACHE = {}


def _backends():
    from tetsprite.sorter.device import opencl_available
    return ("numpy", "opencl") if opencl_available() else ("numpy",)


def pair(seed, n=150):
    """(user topology, {backend: (plain sorter, renumbering sorter)}) of a
    random Delaunay mesh whose input numbering is shuffled."""
    if seed not in _CACHE:
        rng = np.random.default_rng(seed)
        pts = rng.random((n, 3))
        tets = Delaunay(pts).simplices
        mesh = sorter.TetMesh(pts, tets[rng.permutation(len(tets))], drop_degenerate=True)
        topo = sorter.Topology(mesh)
        _CACHE[seed] = topo, {b: (sorter.Sorter(topo, backend=b),
                                  sorter.Sorter(mesh, backend=b, renumber=True)) for b in _backends()}
    return _CACHE[seed]


def levels_of(res):
    ls = res.level_starts
    return [frozenset(res.order[ls[k]:ls[k + 1]].tolist()) for k in range(len(ls) - 1)]


def test_morton_keys_interleave_the_axes():
    lo, hi = np.zeros(3), np.full(3, 2.0 ** 21 - 1)
    xyz = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [3, 0, 0], [0, 0, 2 ** 20]], float)
    assert morton_keys(xyz, lo, hi).tolist() == [1, 2, 4, 9, 4 << 60]


def test_renumbered_mesh_is_the_same_cells_in_curve_order():
    pts, tets = sorter.grid_tets(16)
    mesh = sorter.TetMesh(pts, tets, fields={"s": np.arange(len(pts)) * 0.5})
    new, ids = renumbered_mesh(mesh)
    assert ids.dtype == np.int32 and np.array_equal(np.sort(ids), np.arange(mesh.n_cells))
    # the same cells, vertex by vertex (the points are renumbered too)
    assert np.array_equal(new.points[new.tets], mesh.points[mesh.tets[ids]])
    assert np.array_equal(new.offset, mesh.offset)
    assert np.array_equal(new.field("s")[new.tets], mesh.field("s")[mesh.tets[ids]])
    # more neighbours within a few cache lines of ids than in the
    # lexicographic grid numbering (0.61 of them on this grid)
    def near(t):
        gap = np.abs(t.nbr - np.arange(t.n_cells)[:, None])[t.nbr >= 0]
        return (gap < 64).mean()
    assert near(sorter.Topology(new)) > near(sorter.Topology(mesh)) + 0.1
    assert np.array_equal(curve_order(mesh.local_points, mesh.tets[:0]), np.zeros(0))


SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
unit = st.floats(-1, 1, allow_nan=False)
vec = st.tuples(unit, unit, unit).filter(lambda v: sum(x * x for x in v) > 1e-6)


@SETTINGS
@given(seed=st.integers(0, 2), v=vec)
def test_orders_are_valid_in_user_ids_with_the_same_levels(seed, v):
    topo, sorters = pair(seed)
    for plain, renum in sorters.values():
        assert renum.user_ids is not None and plain.user_ids is None
        a, b = plain.sort(view_dir=v), renum.sort(view_dir=v)
        assert b.released == 0
        assert sorter.check_order(topo, b.order, view_dir=v) == 0
        assert levels_of(a) == levels_of(b)


@SETTINGS
@given(seed=st.integers(0, 2), e=st.tuples(*[st.floats(-2, 3, allow_nan=False)] * 3))
def test_perspective_orders_are_valid_in_user_ids(seed, e):
    topo, sorters = pair(seed)
    for plain, renum in sorters.values():
        a, b = plain.sort(eye=e), renum.sort(eye=e)
        assert sorter.check_order(topo, b.order, eye=e) == 0
        assert levels_of(a) == levels_of(b)


def test_stages_are_given_in_user_ids(backend):
    topo, sorters = pair(5)
    plain, renum = sorters[backend]
    a, b = plain.stages(view_dir=(0.3, -0.2, 0.9)), renum.stages(view_dir=(0.3, -0.2, 0.9))
    assert np.array_equal(a["indeg"], b["indeg"])
    # the same successor cells, slot by slot (slots are kept by the renumbering)
    bits = 1 << np.arange(4)
    sa = np.where((a["succ"][:, None] & bits) != 0, topo.nbr, -1)
    sb = np.where((b["succ"][:, None] & bits) != 0, topo.nbr, -1)
    assert np.array_equal(sa, sb)


@pytest.mark.parametrize("make", [two_blocks, ring], ids=["two blocks", "ring"])
def test_exact_mode_in_user_ids(make, backend):
    mesh = make()
    topo = sorter.Topology(mesh)
    renum = sorter.Sorter(mesh, backend=backend, renumber=True)
    plain = sorter.Sorter(topo, backend=backend)
    for view in (dict(view_dir=(0.2, 0.1, 1.0)), dict(eye=(2.0, 1.8, 3.7))):
        grid = PixelGrid.covering(mesh, width=64, height=64, **view)
        res = renum.sort(mode="exact", grid=grid, **view)
        assert res.mode == "exact" and res.extra_edges > 0 and res.released == 0
        assert ray_order_violations(topo, res.order, grid)["violations"] == 0
        assert sorter.check_order(topo, res.order, **view) == 0
        assert res.extra_edges == plain.sort(mode="exact", grid=grid, **view).extra_edges


def test_cycles_are_released_the_same_way(backend):
    mesh = pinwheel()
    grid = PixelGrid.covering(mesh, view_dir=(0, 0, -1), width=64, height=64)
    a = sorter.Sorter(sorter.Topology(mesh), backend=backend).sort(
        view_dir=(0, 0, -1), mode="exact", grid=grid)
    b = sorter.Sorter(mesh, backend=backend, renumber=True).sort(view_dir=(0, 0, -1), mode="exact",
                                                               grid=grid)
    assert b.released == a.released > 0
    assert levels_of(a) == levels_of(b)


def test_flat_cells_and_debug_invariants(backend):
    mesh = sliver_mesh(2)
    topo = sorter.Topology(mesh)
    s = sorter.Sorter(mesh, backend=backend, debug=True, renumber=True)
    plain = sorter.Sorter(topo, backend=backend)
    for v in [(0.3, 0.5, -0.8), (0, 0, 1), (1, 0, 0)]:     # (1, 0, 0): a cycle
        res, ref = s.sort(view_dir=v, mode="mpvo"), plain.sort(view_dir=v, mode="mpvo")
        assert res.released == ref.released
        assert sorter.check_order(topo, res.order, view_dir=v) == 0 or res.released > 0
        assert levels_of(res) == levels_of(ref)


def test_renumbering_a_topology_and_refusing_an_engine():
    pts, tets = sorter.grid_tets(3)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    s = sorter.Sorter(topo, backend="numpy", renumber=True)
    assert s.topo is not topo and s.user_ids is not None
    assert sorter.check_order(topo, s.sort(view_dir=(1, 2, 3)).order, view_dir=(1, 2, 3)) == 0
    from tetsprite.sorter.twin import NumpyEngine
    with pytest.raises(ValueError, match="renumber"):
        sorter.Sorter(topo, engine=NumpyEngine(topo), renumber=True)
    # a second sorter on the first one's renumbered topology, in user ids
    other = sorter.Sorter(s.topo, backend="numpy", user_ids=s.user_ids)
    assert sorter.check_order(topo, other.sort(view_dir=(1, 2, 3)).order, view_dir=(1, 2, 3)) == 0
    with pytest.raises(ValueError, match="one id per cell"):
        sorter.Sorter(s.topo, backend="numpy", user_ids=s.user_ids[:-1])
