"""Kernel 3 on successor tables with visibility cycles: every cell comes back
exactly once, cycles are broken by releases, both backends agree."""
import numpy as np
import pytest

from tetsprite.sorter import twin as reference


def table(m, edges):
    """nbr (m, 4) and succ masks for directed edges (u, v), at most 4 out of u."""
    nbr = np.full((m, 4), -1, dtype=np.int32)
    succ = np.zeros(m, dtype=np.uint8)
    indeg = np.zeros(m, dtype=np.int32)
    fill = np.zeros(m, dtype=int)
    for u, v in edges:
        j = fill[u]
        nbr[u, j] = v
        succ[u] |= 1 << j
        fill[u] += 1
        indeg[v] += 1
    return nbr, succ, indeg


def random_cyclic(m, seed):
    rng = np.random.default_rng(seed)
    edges = set()
    for u in range(m):
        for v in rng.choice(m, size=rng.integers(0, 4), replace=False):
            if v != u:
                edges.add((u, int(v)))
    return table(m, sorted(edges))


def key_of(m):
    depth = np.linspace(0, 1, m)          # cell 0 nearest the eye
    return lambda cells: depth[cells]


def run_both(nbr, succ, indeg, key, extra=None):
    """extra: None or an ExtraEdges (its CSR for the twin, its sparse form on the device)."""
    csr = None if extra is None else (extra.start, extra.succ)
    out = {"numpy": reference.bfs(nbr, succ, indeg, key, csr)}
    from tetsprite.sorter.device import opencl_available
    if opencl_available():
        from tetsprite.sorter.device import get_env
        from tetsprite.sorter.opencl import BfsBuffers
        for strategy in ("single", "persistent", "levels", "owners"):
            b = BfsBuffers(get_env(), nbr, strategy=strategy, level_capacity=8)
            b.set_extra(extra)
            b.upload(succ, indeg)
            order, starts, released, _ = b.run(key)
            out[strategy] = (order, starts, released)
    return out


def test_three_cycle_with_tail():
    # 0 -> 1 -> 2 -> 0, 2 -> 3, 4 -> 0
    nbr, succ, indeg = table(5, [(0, 1), (1, 2), (2, 0), (2, 3), (4, 0)])
    for name, (order, starts, released) in run_both(nbr, succ, indeg, key_of(5)).items():
        assert sorted(order.tolist()) == list(range(5)), name
        assert released == 1, name
        # 4 is the only source; then every remaining cell has in-degree 1 and
        # the tie goes to the nearest, cell 0, which unlocks the rest
        assert order.tolist() == [4, 0, 1, 2, 3], name
        assert starts[-1] == 5 and (np.diff(starts) > 0).all(), name


def test_no_sources_at_all():
    nbr, succ, indeg = table(4, [(0, 1), (1, 2), (2, 3), (3, 0)])
    for name, (order, _, released) in run_both(nbr, succ, indeg, key_of(4)).items():
        assert sorted(order.tolist()) == [0, 1, 2, 3] and released == 1, name
        assert order.tolist() == [0, 1, 2, 3], name      # key: cell 0 nearest


@pytest.mark.parametrize("seed", range(6))
def test_random_cyclic_tables(seed):
    m = 3000
    nbr, succ, indeg = random_cyclic(m, seed)
    results = run_both(nbr, succ, indeg, key_of(m))
    ref_order, ref_starts, ref_released = results["numpy"]
    assert ref_released > 0
    for name, (order, starts, released) in results.items():
        assert np.array_equal(np.sort(order), np.arange(m)), name
        assert released == ref_released, name
        assert np.array_equal(starts, ref_starts), name
        for k in range(len(starts) - 1):
            a, b = starts[k], starts[k + 1]
            assert set(order[a:b].tolist()) == set(ref_order[a:b].tolist()), (name, k)


def test_long_chain_grows_level_buffer():
    m = 5000       # 5000 levels, far above the initial capacity of 8
    nbr, succ, indeg = table(m, [(i, i + 1) for i in range(m - 1)])
    for name, (order, starts, released) in run_both(nbr, succ, indeg, key_of(m)).items():
        assert order.tolist() == list(range(m)), name
        assert len(starts) == m + 1 and released == 0, name


@pytest.mark.parametrize("seed", range(3))
def test_extra_successors_both_backends(seed):
    """The boundary edges of the exact mode reach kernel 3 as extra successors
    on top of the face table (a CSR for the twin, sorted lists and cell flags
    on the device): every driver agrees with the twin."""
    from tetsprite.sorter.nonconvex import extra_edges
    m = 2000
    nbr, succ, indeg = random_cyclic(m, seed)
    rng = np.random.default_rng(100 + seed)
    src = rng.integers(0, m, 1500).astype(np.int32)
    dst = rng.integers(0, m, 1500).astype(np.int32)
    keep = src != dst
    key = np.unique(src[keep].astype(np.int64) * m + dst[keep])
    extra = extra_edges(m, (key // m).astype(np.int32), (key % m).astype(np.int32))
    results = run_both(nbr, succ, indeg + extra.indeg, key_of(m), extra)
    ref_order, ref_starts, ref_released = results["numpy"]
    assert ref_released > 0
    for name, (order, starts, released) in results.items():
        assert np.array_equal(np.sort(order), np.arange(m)), name
        assert released == ref_released and np.array_equal(starts, ref_starts), name
        for k in range(len(starts) - 1):
            a, b = starts[k], starts[k + 1]
            assert set(order[a:b].tolist()) == set(ref_order[a:b].tolist()), (name, k)


def test_bad_search_inputs():
    from tetsprite.sorter.opencl import RELEASED_COUNT, pack_cells
    with pytest.raises(ValueError, match="in-degrees"):
        pack_cells(np.array([0, -1]), np.zeros(2, np.uint8))
    with pytest.raises(ValueError, match="in-degrees"):
        pack_cells(np.array([RELEASED_COUNT]), np.zeros(1, np.uint8))
    from tetsprite.sorter.device import get_env, opencl_available
    if opencl_available():
        from tetsprite.sorter.opencl import BfsBuffers
        with pytest.raises(ValueError, match="strategy"):
            BfsBuffers(get_env(), np.full((3, 4), -1, np.int32), strategy="fast")
