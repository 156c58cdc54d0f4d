"""The owner-partitioned search (strategy "owners", kernels/bfs_owners.cl):
zero violated constraints on random Delaunay meshes and random views, both
partitions busy, the same levels as the numpy twin, cycles released, the
extra edges of the exact mode honoured."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.spatial import Delaunay

from tetsprite import sorter
from tetsprite.sorter import twin as reference
from tetsprite.sorter.check import ray_order_violations
from tetsprite.sorter.device import opencl_available
from tetsprite.sorter.hard_cases import pinwheel, ring, two_blocks
from tetsprite.sorter.owners import cross_counts, default_own_shift, owners_of

pytestmark = pytest.mark.skipif(not opencl_available(), reason="no OpenCL device")

SHIFTS = (0, 2, 5)            # blocks of 1, 4 and 32 cells
_CACHE = {}


def owner_sorter(topo, shift):
    from tetsprite.sorter.opencl import OpenCLEngine
    return sorter.Sorter(topo, engine=OpenCLEngine(topo, strategy="owners", own_shift=shift))


def delaunay(seed, n=200):
    if seed not in _CACHE:
        pts = np.random.default_rng(seed).random((n, 3))
        mesh = sorter.TetMesh(pts, Delaunay(pts).simplices, drop_degenerate=True)
        topo = sorter.Topology(mesh)
        _CACHE[seed] = (topo, {s: owner_sorter(topo, s) for s in SHIFTS})
    return _CACHE[seed]


def both_sides_used(topo, shift):
    own = owners_of(np.arange(topo.n_cells), shift)
    rows = np.repeat(np.arange(topo.n_cells), 4)
    return own.min() == 0 and own.max() == 1 and cross_counts(rows, topo.nbr.ravel(), shift).min() > 0


unit = st.floats(-1, 1, allow_nan=False)
vec = st.tuples(unit, unit, unit).filter(lambda v: sum(x * x for x in v) > 1e-6)
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(seed=st.integers(0, 3), v=vec)
def test_random_delaunay_orthographic(seed, v):
    topo, sorters = delaunay(seed)
    want = reference.NumpyEngine(topo)
    ref = sorter.Sorter(topo, engine=want).sort(view_dir=v)
    for shift, s in sorters.items():
        assert both_sides_used(topo, shift)
        res = s.sort(view_dir=v)
        assert res.released == 0
        assert np.array_equal(np.sort(res.order), np.arange(topo.n_cells))
        assert sorter.check_order(topo, res.order, view_dir=v) == 0, shift
        assert np.array_equal(res.level_starts, ref.level_starts), shift


@SETTINGS
@given(seed=st.integers(0, 3), e=st.tuples(st.floats(-2, 3), st.floats(-2, 3), st.floats(-2, 3)))
def test_random_delaunay_perspective(seed, e):
    topo, sorters = delaunay(seed)
    for s in sorters.values():
        res = s.sort(eye=e)
        assert sorter.check_order(topo, res.order, eye=e) == 0


@pytest.mark.parametrize("shift", SHIFTS)
@pytest.mark.parametrize("seed", range(3))
def test_cyclic_tables_release_like_the_twin(shift, seed):
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers
    m = 2500
    rng = np.random.default_rng(seed)
    nbr = np.full((m, 4), -1, np.int32)
    succ = np.zeros(m, np.uint8)
    indeg = np.zeros(m, np.int32)
    for u in range(m):
        vs = [int(v) for v in rng.choice(m, size=rng.integers(0, 4), replace=False) if v != u]
        for j, v in enumerate(vs):
            nbr[u, j], succ[u] = v, succ[u] | (1 << j)
            indeg[v] += 1
    depth = np.linspace(0, 1, m)
    key = lambda cells: depth[cells]  # noqa: E731
    want_order, want_starts, want_released = reference.bfs(nbr, succ, indeg, key)
    b = BfsBuffers(get_env(), nbr, strategy="owners", level_capacity=8, own_shift=shift)
    b.upload(succ, indeg)
    order, starts, released, _ = b.run(key)
    assert want_released > 0 and released == want_released
    assert np.array_equal(starts, want_starts)
    for k in range(len(starts) - 1):
        a, z = starts[k], starts[k + 1]
        assert set(order[a:z].tolist()) == set(want_order[a:z].tolist()), k


@pytest.mark.parametrize("shift", (0, 1))
@pytest.mark.parametrize("make", [two_blocks, ring])
def test_exact_mode_extra_edges(make, shift):
    mesh = make()
    topo = sorter.Topology(mesh)
    s = owner_sorter(topo, shift)
    extra = 0
    for view in (dict(view_dir=(0.2, 0.1, 1.0)), dict(view_dir=(1, 0.3, 0.2)),
                 dict(eye=(2.0, 1.8, 3.7))):
        grid = sorter.PixelGrid.covering(mesh, width=64, height=64, **view)
        res = s.sort(mode="exact", grid=grid, **view)
        assert res.released == 0
        assert ray_order_violations(topo, res.order, grid)["violations"] == 0, view
        assert sorter.check_order(topo, res.order, **view) == 0
        extra += res.extra_edges
    assert extra > 0              # the extra edges reached the search


def test_pinwheel_cycle_released():
    mesh = pinwheel()
    topo = sorter.Topology(mesh)
    grid = sorter.PixelGrid.covering(mesh, view_dir=(0, 0, -1), width=64, height=64)
    for shift in (0, 1):
        res = owner_sorter(topo, shift).sort(view_dir=(0, 0, -1), mode="exact", grid=grid)
        assert res.released > 0 and sorted(res.order.tolist()) == [0, 1, 2]


def test_grid_axis_views_and_default_shift():
    pts, tets = sorter.grid_tets(12, scheme=5)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    assert 0 < default_own_shift(topo.n_cells) <= 10
    s = owner_sorter(topo, None)
    assert both_sides_used(topo, s.engine.bfs.owners.own_shift)
    for v in [(0, 0, -1), (1, 0, 0), (0, 1, 0), (0.3, 0.5, -0.8)]:
        res = s.sort(view_dir=v)
        assert res.released == 0 and sorter.check_order(topo, res.order, view_dir=v) == 0


@pytest.mark.parametrize("block", [1, 7, 64, 1 << 18])
def test_cross_faces_counted_in_blocks_match_the_pairs(block):
    """The outbox sizes come from per-block counts: the same as counting every
    (cell, neighbour) pair at once, whatever the block."""
    from tetsprite.sorter.owners import _face_cross, cross_counts
    rng = np.random.default_rng(5)
    m, shift = 1000, 3
    nbr = rng.integers(-1, m, size=(m, 4)).astype(np.int32)
    counts, owned0 = _face_cross(nbr, shift, block)
    src = np.repeat(np.arange(m), 4)
    assert np.array_equal(counts, cross_counts(src, nbr.ravel(), shift))
    assert owned0 == int(np.count_nonzero(((np.arange(m) >> shift) & 1) == 0))
    assert counts.min() > 0
