"""Strategy "auto" (tetsprite.sorter.auto_strategy): the search driver follows
the measured costs, injected here through the chooser's ``cost`` seam (no
loaded machine, no time assertions): it falls back to "single" when the
owner search loses, returns to "owners" when a probe finds it faster again,
never overrides a strategy the user names, says what it chose, and every
view's result stays exact whichever driver ran it."""
import logging

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import twin as reference
from tetsprite.sorter.auto_strategy import StrategyChooser
from tetsprite.sorter.device import opencl_available

needs_cl = pytest.mark.skipif(not opencl_available(), reason="no OpenCL device")


def drive(chooser, costs, views, stats=None):
    """Run ``views`` searches through ``chooser``, each costing
    ``costs(view, strategy)``; the list of drivers run."""
    ran = []
    for i in range(views):
        s = chooser.choose()
        ran.append(s)
        chooser.record(s, costs(i, s), stats(i, s) if stats else None)
    return ran


def test_falls_back_to_single_when_owners_slows_down_and_returns():
    ch = StrategyChooser(("owners", "single"), probe_every=4, probe_max=8)
    loaded = range(10, 40)

    def cost(i, s):
        if s == "owners":
            return 0.40 if i in loaded else 0.10     # 4x slower while a core is taken
        return 0.15
    ran = drive(ch, cost, 60)
    # idle: owners, with a probe of single now and then that it loses
    assert ran[:10].count("owners") >= 8
    # two slow views in a row trigger a probe, which single wins
    assert ran[10:12] == ["owners", "owners"] and ran[12:14] == ["single", "single"]
    assert ch.switches >= 2
    assert ran[12:40].count("single") >= 24               # loaded: single, owners probed rarely
    back = ran.index("owners", 40) - 40                    # back once the machine frees up,
    assert back <= ch.probe_max + 1                        # at the next probe
    assert set(ran[40 + back:]) == {"owners"} or ran[40 + back:].count("single") <= 2
    assert ch.current == "owners"
    assert ch.info()["strategy"] == "owners"


def test_probe_interval_grows_while_the_current_driver_wins():
    ch = StrategyChooser(("owners", "single"), probe_every=2, probe_max=16)
    ran = drive(ch, lambda i, s: 0.1 if s == "owners" else 0.2, 80)
    probes = [i for i, s in enumerate(ran) if s == "single"]
    gaps = np.diff(probes)
    assert (gaps[1:] >= gaps[:-1]).all() and gaps[-1] == 17    # 16 views, then the probe
    assert ch.current == "owners" and ch.switches == 0


def test_stolen_level_tasks_trigger_a_probe():
    ch = StrategyChooser(("owners", "single"), probe_every=100)

    def stats(i, s):
        return {"levels": 100, "stolen": [40, 30]} if i >= 5 and s == "owners" else \
            {"levels": 100, "stolen": [0, 0]}
    # owners 1.2x its best from view 5 on (below `slower`), the other worker
    # running 35 % of its level tasks: probed after two such views, single wins
    ran = drive(ch, lambda i, s: (0.12 if i >= 5 else 0.10) if s == "owners" else 0.11, 9, stats)
    assert ran[:7] == ["owners"] * 7 and ran[7] == "single" and ch.current == "single"


def test_alternating_view_costs_do_not_trigger_probes():
    """Two view directions, one twice as costly as the other (as in the
    benchmarks): no probe but the periodic ones, no switch."""
    ch = StrategyChooser(("owners", "single"), probe_every=8, probe_max=16)
    ran = drive(ch, lambda i, s: (0.10 if i % 2 else 0.20) * (1.0 if s == "owners" else 1.3), 60)
    probes = [i for i, s in enumerate(ran) if s == "single"]
    assert len(probes) <= 4 and probes[0] == 8
    assert ch.current == "owners" and ch.switches == 0


def test_a_probe_must_win_by_the_margin():
    ch = StrategyChooser(("owners", "single"), probe_every=1, margin=0.05)
    drive(ch, lambda i, s: 0.100 if s == "owners" else 0.098, 20)
    assert ch.current == "owners" and ch.switches == 0


def test_switch_is_logged(caplog):
    ch = StrategyChooser(("owners", "single"), probe_every=1)
    with caplog.at_level(logging.INFO, logger="tetsprite.sorter.auto_strategy"):
        drive(ch, lambda i, s: 0.3 if s == "owners" else 0.1, 3)
    assert ch.current == "single"
    assert any("owners -> single" in r.getMessage() for r in caplog.records)


def test_needs_two_strategies():
    with pytest.raises(ValueError, match="two different"):
        StrategyChooser(("owners", "owners"))


def grid_topo():
    pts, tets = sorter.grid_tets(9)
    return sorter.Topology(sorter.TetMesh(pts, tets))


VIEWS = [(0.3, 0.5, -0.8), (-0.6, 0.2, -0.7), (0.2, -0.9, 0.4)]


@needs_cl
def test_auto_is_the_cpu_default_and_every_view_is_exact():
    from tetsprite.sorter.opencl import OpenCLEngine
    topo = grid_topo()
    s = sorter.Sorter(topo, backend="opencl")
    if not s.engine.env.is_cpu:
        pytest.skip("strategy auto is the default on CPU devices")
    assert s.engine.bfs.strategy == "auto"
    # an injected load: owners costs 5x single on views 4..11
    view = {"i": 0}
    s.engine.bfs.chooser = StrategyChooser(("owners", "single"), probe_every=2, cost=(
        lambda st, sec, stats: (0.5 if 4 <= view["i"] < 12 else 0.05) if st == "owners" else 0.1))
    ran = []
    for i in range(20):
        view["i"] = i
        v = VIEWS[i % len(VIEWS)]
        res = s.sort(view_dir=v)
        ran.append(res.strategy)
        want = sorter.Sorter(topo, engine=reference.NumpyEngine(topo)).sort(view_dir=v)
        assert sorter.check_order(topo, res.order, view_dir=v) == 0, (i, res.strategy)
        assert np.array_equal(res.level_starts, want.level_starts), (i, res.strategy)
        for a, b in zip(want.level_starts[:-1], want.level_starts[1:]):
            assert np.array_equal(np.sort(res.order[a:b]), np.sort(want.order[a:b]))
    assert "single" in ran[5:12] and ran[4] == "owners"
    assert ran[-1] == "owners" and s.engine.chooser.switches >= 2
    # the explicitly named strategy has no chooser and always runs
    fixed = sorter.Sorter(topo, engine=OpenCLEngine(topo, strategy="owners"))
    assert fixed.engine.chooser is None
    assert {fixed.sort(view_dir=v).strategy for v in VIEWS} == {"owners"}


@needs_cl
@pytest.mark.parametrize("named", ["owners", "single"])
def test_a_named_strategy_is_never_overridden(named):
    topo = grid_topo()
    s = sorter.Sorter(topo, backend="opencl", strategy=named)
    assert s.engine.chooser is None
    assert [s.sort(view_dir=VIEWS[i % 3]).strategy for i in range(12)] == [named] * 12


def table(m, edges):
    """nbr (m, 4), succ masks and in-degrees of directed edges (u, v), at most 4 out of u."""
    nbr = np.full((m, 4), -1, dtype=np.int32)
    succ = np.zeros(m, dtype=np.uint8)
    indeg = np.zeros(m, dtype=np.int32)
    for u, v in edges:
        j = int(np.count_nonzero(nbr[u] >= 0))
        nbr[u, j] = v
        succ[u] |= 1 << j
        indeg[v] += 1
    return nbr, succ, indeg


def random_edges(m, seed):
    """Random edges with cycles, at most 3 out of each cell."""
    rng = np.random.default_rng(seed)
    return sorted({(u, int(v)) for u in range(m)
                   for v in rng.choice(m, size=rng.integers(0, 4), replace=False) if v != u})


def key_of(m):
    depth = np.linspace(0, 1, m)          # cell 0 nearest the eye
    return lambda cells: depth[cells]


@needs_cl
def test_auto_alternating_drivers_on_cycles_and_growing_level_buffers():
    """Successor tables with cycles and a level buffer of 8 entries that
    both drivers have to grow: the releases and levels are the numpy twin's
    on every search, whichever driver runs it (they alternate here)."""
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers
    chain = [(i, i + 1) for i in range(299)]                   # 300 levels
    for m, edges in [(300, chain), (200, random_edges(200, 3)), (500, random_edges(500, 8))]:
        nbr, succ, indeg = table(m, edges)
        want = reference.bfs(nbr, succ, indeg, key_of(m))
        b = BfsBuffers(get_env(), nbr, strategy="auto", level_capacity=8)
        b.chooser = StrategyChooser(("owners", "single"), probe_every=1, probe_max=1)
        ran = set()
        for _ in range(5):
            b.upload(succ, indeg)
            order, starts, released, _ = b.run(key_of(m))
            ran.add(b.last_strategy)
            assert released == want[2], b.last_strategy
            assert np.array_equal(starts, want[1]), b.last_strategy
            for a, e in zip(starts[:-1], starts[1:]):
                assert np.array_equal(np.sort(order[a:e]), np.sort(want[0][a:e]))
        assert ran == {"owners", "single"}
        assert b.level_cap == b.owners.cap


@pytest.mark.parametrize("strategy", ["single", "owners", "persistent"])
@needs_cl
def test_results_read_with_the_first_launch_or_after_it(strategy):
    """A search reads its order and levels with its first launch while the
    last one needed no release (``speculate``), else after its last launch.
    On one neighbour table, searches without cycles (300 levels, grown from
    a level buffer of 8 entries during that first launch) and with cycles,
    in turn, give the numpy twin's levels and releases either way."""
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers
    m = 300
    edges = sorted({(i, i + 1) for i in range(m - 1)} | set(random_edges(m, 5)))
    nbr, succ_all, _ = table(m, edges)
    # without cycles: only the slots towards a higher cell
    bits = (nbr > np.arange(m)[:, None]) << np.arange(4)
    succ_dag = np.bitwise_or.reduce(bits, axis=1).astype(np.uint8) & succ_all

    def indeg(succ):
        on = (succ[:, None] >> np.arange(4)) & 1
        return np.bincount(nbr[on.astype(bool)], minlength=m).astype(np.int32)

    b = BfsBuffers(get_env(), nbr, strategy=strategy, level_capacity=8)
    assert b.speculate
    for succ in (succ_dag, succ_all, succ_dag, succ_dag, succ_all):
        want = reference.bfs(nbr, succ, indeg(succ), key_of(m))
        was = b.speculate
        b.upload(succ, indeg(succ))
        order, starts, released, _ = b.run(key_of(m))
        assert released == want[2] and np.array_equal(starts, want[1]), was
        for a, e in zip(starts[:-1], starts[1:]):
            assert np.array_equal(np.sort(order[a:e]), np.sort(want[0][a:e])), was
        assert b.speculate == (released == 0)
    assert want[2] > 0 and len(reference.bfs(nbr, succ_dag, indeg(succ_dag), key_of(m))[1]) > 300


@pytest.mark.parametrize("strategy", ["single", "owners"])
@needs_cl
def test_views_reset_the_search_from_the_device_copy_as_the_level_record_grows(strategy):
    """Kernel 1 resets the search state of each view from BfsBuffers.state0:
    with a level record of 8 entries that the first view grows, the later
    views start from the grown capacity (the copy rewritten), and every
    view's levels are the numpy twin's."""
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers, OpenCLEngine
    pts, tets = sorter.grid_tets(8)
    topo = sorter.Topology(sorter.TetMesh(pts, tets))
    e = OpenCLEngine(topo, strategy=strategy)
    e.bfs = BfsBuffers(get_env(), topo.nbr, strategy=strategy, level_capacity=8)
    s, want = sorter.Sorter(topo, engine=e), sorter.Sorter(topo, engine=reference.NumpyEngine(topo))
    caps = []
    for v in [(0.3, -0.5, 0.8), (-0.2, 0.9, 0.1), (0.7, 0.1, -0.6), (0.3, -0.5, 0.8)]:
        got, ref = s.sort(view_dir=v), want.sort(view_dir=v)
        assert np.array_equal(got.level_starts, ref.level_starts), v
        assert sorter.check_order(topo, got.order, view_dir=v) == 0
        caps.append(e.bfs._state0_cap)
    assert e.bfs.level_cap > 8 + 64 and caps[-1] == e.bfs.level_cap, caps


@needs_cl
def test_an_order_read_before_the_search_ends_maps_only_cell_ids():
    """The speculative read-back maps the order buffer to user ids before
    the search has filled it: entries that are no cell id (stale, or never
    written) map to -1 instead of being used as indices."""
    from tetsprite.sorter.device import get_env
    from tetsprite.sorter.opencl import BfsBuffers
    env = get_env()
    m = 5
    b = BfsBuffers(env, np.full((m, 4), -1, np.int32), strategy="single")
    ids = np.array([40, 41, 42, 43, 44], np.int32)
    b.set_user_ids(ids)
    raw = np.array([3, 1 << 30, 0, -7, m], np.int32)
    env.cl.enqueue_copy(env.queue, b.order, raw)
    events = []
    order = b.read_order(b.order, events)
    env.queue.finish()
    assert order.tolist() == [43, -1, 40, -1, -1]


@needs_cl
def test_load_benchmark_results_and_readme_block(tmp_path):
    from tetsprite.bench import report, sort_load
    sort_load.main(["--grids", "3", "--views", "2", "--warmup", "1", "--out", str(tmp_path)])
    doc = report.load(tmp_path / "sort_load.json")
    row = doc["results"]["rows"][0]
    assert set(row["phases"]) == set(sort_load.PHASES)
    for phase in row["phases"].values():
        assert phase["opencl_auto"]["violations"] == 0
        assert sum(phase["opencl_auto"]["views_by_strategy"].values()) == 2
    assert "| loaded |" in sort_load.readme_block(doc, "table")
    with pytest.raises(KeyError, match="table"):
        sort_load.readme_block(doc, "nope")


def test_a_chooser_needs_two_different_strategies():
    for bad in (("owners",), ("owners", "owners"), ("owners", "single", "persistent")):
        with pytest.raises(ValueError, match="two different strategies"):
            StrategyChooser(bad)
