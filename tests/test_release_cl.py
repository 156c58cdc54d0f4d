"""Cycle releases chosen with the device (kernels/release.cl, sorter/release_cl.py):
the same cell as the numpy twin's rule over random cell words, shares of every
size, ties on in-degree and depth, the fall-back read of every word, and whole
searches with many releases agreeing with the twin level by level."""
import numpy as np
import pytest

from tetsprite.sorter import twin
from tetsprite.sorter.constants import COUNT_MASK, RELEASED_COUNT, SUCC_SHIFT
from tetsprite.sorter.device import opencl_available

pytestmark = pytest.mark.skipif(not opencl_available(), reason="no OpenCL device")


def upload(words):
    from tetsprite.sorter.device import get_env
    env = get_env()
    cl = env.cl
    return env, cl.Buffer(env.ctx, cl.mem_flags.READ_WRITE | cl.mem_flags.COPY_HOST_PTR,
                          hostbuf=np.ascontiguousarray(words, dtype=np.uint32))


def host_choice(words, key):
    indeg = (words & COUNT_MASK).astype(np.int64)
    placed = (indeg == 0) | (indeg >= RELEASED_COUNT)
    c = twin.release_candidate(indeg, placed, key)
    return c, int(words[c] >> SUCC_SHIFT)


def random_words(rng, m, p_placed=0.7, p_released=0.02, max_count=4):
    counts = rng.integers(1, max_count + 1, m).astype(np.uint32)
    u = rng.random(m)
    counts[u < p_placed] = 0
    released = u > 1 - p_released
    # released cells, some since decremented by predecessors placed later
    counts[released] = RELEASED_COUNT - rng.integers(0, 3, released.sum()).astype(np.uint32)
    return counts | (rng.integers(0, 16, m).astype(np.uint32) << SUCC_SHIFT)


@pytest.mark.parametrize("m, items", [(1, None), (7, None), (8, 1), (1001, 3), (50_003, None),
                                      (50_003, 5), (200_000, 64)])
def test_same_cell_as_the_twin_rule(m, items):
    from tetsprite.sorter.release_cl import ReleaseFinder
    rng = np.random.default_rng(m)
    for trial in range(4):
        words = random_words(rng, m, p_placed=(0.0, 0.5, 0.9, 0.999)[trial])
        if not ((words & COUNT_MASK) != 0).any():
            words[m // 2] |= 1
        if (((words & COUNT_MASK) == 0) | ((words & COUNT_MASK) >= RELEASED_COUNT)).all():
            words[m // 3] = (words[m // 3] & ~np.uint32(COUNT_MASK)) | 2
        depth = rng.integers(0, 5, m).astype(np.float64)      # many depth ties
        key = lambda cells: depth[cells]  # noqa: E731
        env, buf = upload(words)
        f = ReleaseFinder(env, m, items=items, min_cells=0)
        assert f.choose(buf, key) == host_choice(words, key), (m, items, trial)


@pytest.mark.parametrize("m, items, per_item", [(5, 1, 256), (1003, 4, 256), (50_003, 7, 256),
                                                (50_003, 7, 3), (40_000, 64, 16)])
def test_kernel_output_matches_its_numpy_twin(m, items, per_item):
    """Every share's smallest count, its number of cells and the listed cells
    (first per_item in increasing id, with their successor masks), as the twin."""
    from tetsprite.sorter.release_cl import ReleaseFinder
    rng = np.random.default_rng(m + per_item)
    for p_placed in (0.0, 0.6, 0.995, 1.0):
        words = random_words(rng, m, p_placed=p_placed, p_released=0.0 if p_placed == 1.0 else 0.02)
        env, buf = upload(words)
        f = ReleaseFinder(env, m, per_item=per_item, items=items, min_cells=0)
        best, count, lists = f.read_shares(buf)
        want_best, want_count, want_lists = twin.release_shares(words, f.per, f.items, per_item)
        assert np.array_equal(best, want_best), p_placed
        assert np.array_equal(count, want_count), p_placed
        for g in range(f.items):
            assert np.array_equal(lists[g], want_lists[g]), (p_placed, g)


def test_more_cells_than_the_lists_can_name_is_refused():
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.release_cl import ReleaseFinder
    with pytest.raises(ValueError, match="ids below"):
        ReleaseFinder(get_env(), COUNT_MASK + 2)


def test_ties_go_to_the_smallest_user_id():
    from tetsprite.sorter.release_cl import ReleaseFinder
    m = 30_000
    words = np.zeros(m, np.uint32)
    ties = np.array([25_000, 3, 17_777, 9_000])
    words[ties] = 1 | (np.uint32(5) << SUCC_SHIFT)
    words[100:200] = 2
    depth = np.zeros(m)
    key = lambda cells: depth[cells]  # noqa: E731
    key.user_ids = np.arange(m)[::-1].copy()      # the largest cell id is the smallest user id
    env, buf = upload(words)
    assert ReleaseFinder(env, m, items=7, min_cells=0).choose(buf, key) == (25_000, 5)
    del key.user_ids
    assert ReleaseFinder(env, m, items=7, min_cells=0).choose(buf, key) == (3, 5)


def test_too_many_candidates_fall_back_to_every_word():
    from tetsprite.sorter.release_cl import ReleaseFinder
    rng = np.random.default_rng(3)
    m = 40_000
    words = random_words(rng, m, p_placed=0.2, max_count=1)   # ~30k cells at count 1
    depth = rng.random(m)
    key = lambda cells: depth[cells]  # noqa: E731
    env, buf = upload(words)
    f = ReleaseFinder(env, m, per_item=16, items=4, min_cells=0)
    assert f.choose(buf, key) == host_choice(words, key)
    assert f.full_reads == 1
    g = ReleaseFinder(env, m, items=4, min_cells=0)
    words[:] = 0
    words[[5, 39_999]] = 1
    env, buf = upload(words)
    assert g.choose(buf, key) == host_choice(words, key) and g.full_reads == 0


def test_nothing_to_release_is_an_error():
    from tetsprite.sorter.release_cl import ReleaseFinder
    words = np.array([0, RELEASED_COUNT, 0, RELEASED_COUNT + 3], np.uint32)
    env, buf = upload(words)
    for min_cells in (0, 10):                    # on the device and from every word
        with pytest.raises(ValueError, match="no unplaced cell"):
            ReleaseFinder(env, len(words), min_cells=min_cells).choose(buf, lambda c: c.astype(float))


def test_small_meshes_read_every_word_and_choose_the_same():
    from tetsprite.sorter.release_cl import ReleaseFinder
    rng = np.random.default_rng(5)
    m = 5000
    words = random_words(rng, m, p_placed=0.6)
    depth = rng.random(m)
    key = lambda cells: depth[cells]  # noqa: E731
    env, buf = upload(words)
    small = ReleaseFinder(env, m)
    assert not small.on_device
    assert small.choose(buf, key) == host_choice(words, key) and small.full_reads == 1


_CYCLIC = {}


def back_edged_dag():
    """A DAG of m cells (edges to the cells 200, 201 and 203 further) plus 60
    back edges 1000-3000 cells long, each closing cycles (about 2000 releases
    in all); and the twin's search of it (computed once)."""
    if not _CYCLIC:
        m = 30_000
        rng = np.random.default_rng(11)
        nbr = np.full((m, 4), -1, np.int32)
        succ = np.zeros(m, np.uint8)
        indeg = np.zeros(m, np.int32)
        u = np.arange(m)
        for j, off in enumerate((200, 201, 203)):
            v = u + off
            ok = v < m
            nbr[ok, j] = v[ok]
            succ[ok] |= np.uint8(1 << j)
            np.add.at(indeg, v[ok], 1)
        back = rng.choice(np.arange(10_000, m), 60, replace=False)
        nbr[back, 3] = back - rng.integers(1000, 3000, len(back))
        succ[back] |= 8
        np.add.at(indeg, nbr[back, 3], 1)
        depth = rng.random(m)
        key = lambda cells: depth[cells]  # noqa: E731
        _CYCLIC.update(nbr=nbr, succ=succ, indeg=indeg, key=key,
                       want=twin.bfs(nbr, succ, indeg, key))
    return _CYCLIC


@pytest.mark.parametrize("strategy", ["single", "persistent", "owners"])
def test_searches_with_hundreds_of_releases_match_the_twin(strategy):
    """Every release of a search with hundreds of them lands on the twin's
    cell: the same levels, each with the same cells."""
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers
    t = back_edged_dag()
    want_order, want_starts, want_released = t["want"]
    b = BfsBuffers(get_env(), t["nbr"], strategy=strategy)
    from tetsprite.sorter.release_cl import ReleaseFinder
    b.releases = ReleaseFinder(b.env, b.m, min_cells=0)    # the device lists at this size too
    assert b.releases.items > 1
    b.upload(t["succ"], t["indeg"])
    order, starts, released, _ = b.run(t["key"])
    assert want_released >= 100 and released == want_released
    assert np.array_equal(starts, want_starts)
    for k in range(len(starts) - 1):
        a, z = starts[k], starts[k + 1]
        assert set(order[a:z].tolist()) == set(want_order[a:z].tolist()), k
