"""The table the auto integration probes before deciding (renderer.lazy_table):
its texels are the full table's, bit for bit; the table built after it
integrates no pair twice; a table the pieces replace is never built."""
import numpy as np
import pytest

from tetsprite.renderer import lazy_table, preintegration
from tetsprite.renderer.lazy_table import LazyTable
from tetsprite.renderer.preintegration import build_table, plan_table, preintegrate
from tetsprite.renderer.transfer import TransferFunction

DEEP = TransferFunction([0.0, 0.4, 0.6, 1.0], [[1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 0, 1]],
                        [0.0, 300.0, 300.0, 0.0])
BAND = TransferFunction([0.0, 0.45, 0.5, 0.55, 1.0], [[0, 0, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0],
                                                      [1, 1, 1]], [0.0, 0.0, 40.0, 0.0, 0.0])
LOG = TransferFunction.from_colormap("viridis", (0.1, 10.0), tau_max=3.0, scale="log")
PLANS = [(DEEP, dict(res_s=32, res_l=16, max_length=0.5, length_axis="linear")),
         (BAND, dict(res_s=48, res_l=20, max_length=1.0, length_axis="auto", axis="auto")),
         (LOG, dict(res_s=40, res_l=12, max_length=2.0, length_axis="log", axis="support"))]


def _segments(tf, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = tf.s[0], tf.s[-1]
    return lo + (hi - lo) * rng.random(n), lo + (hi - lo) * rng.random(n), 2.0 * rng.random(n) ** 2


@pytest.mark.parametrize("k", range(len(PLANS)))
def test_lazy_texels_are_the_full_tables(k):
    tf, kw = PLANS[k]
    plan = plan_table(tf, **kw)
    full = build_table(tf, plan)
    assert np.array_equal(full.rgba, preintegrate(tf, **kw).rgba)
    lazy = LazyTable(tf, plan)
    assert lazy.shape == full.shape and lazy.axis == full.axis and lazy.clip == full.clip
    np.testing.assert_array_equal(lazy.s_axis, full.s_axis)
    np.testing.assert_array_equal(lazy.lengths, full.lengths)
    for seed in range(3):
        seg = _segments(tf, 700, seed)
        np.testing.assert_array_equal(lazy.segment(*seg, tf), full.segment(*seg, tf))
        np.testing.assert_array_equal(lazy.segment(*seg, tf, np.float16),
                                      full.segment(*seg, tf, np.float16))
    # every texel, asked for directly
    iz, iy, ix = np.meshgrid(*(np.arange(n) for n in full.shape[:3]), indexing="ij")
    np.testing.assert_array_equal(lazy._texels(iz, iy, ix), full.rgba)
    assert lazy.pairs_integrated == plan.res_s ** 2


def test_the_build_after_a_probe_integrates_no_pair_twice(monkeypatch):
    tf, kw = PLANS[1]
    plan = plan_table(tf, **kw)
    want = build_table(tf, plan).rgba
    counted = []

    def counting(tf_, plan_, i_back, i_front):
        counted.extend((np.asarray(i_back) * plan_.res_s + np.asarray(i_front)).tolist())
        return real(tf_, plan_, i_back, i_front)
    real = preintegration.pair_substeps
    monkeypatch.setattr(preintegration, "pair_substeps", counting)
    monkeypatch.setattr(lazy_table, "pair_substeps", counting)
    lazy = LazyTable(tf, plan)
    seg = _segments(tf, 300, 5)
    lazy.segment(*seg, tf)
    lazy.segment(*seg, tf)                       # read again: nothing new
    probed = lazy.pairs_integrated
    assert 0 < probed < plan.res_s ** 2 and len(counted) == probed
    table = lazy.build()
    assert np.array_equal(table.rgba, want)
    assert sorted(counted) == list(range(plan.res_s ** 2))      # each pair once


def test_a_lazy_table_has_no_texel_array():
    lazy = LazyTable(DEEP, plan_table(DEEP, res_s=8, res_l=4, max_length=1.0))
    with pytest.raises(AttributeError, match="build"):
        lazy.rgba
    assert "LazyTable(8x8x4" in repr(lazy)


@pytest.mark.gl
def test_auto_builds_only_the_table_it_keeps(renderer):
    from tetsprite.bench.speed_vs_error_narrow import ball_mesh, narrow_tf
    mesh = ball_mesh(3000)
    deep = narrow_tf(mesh, depth=50.0)
    r = renderer(32, 32)
    sc = r.scene(mesh, field="f", tf=deep)
    key = r.tables.key(deep, sc._s_range(deep), sc.max_length)
    assert sc.integration == "pieces"
    assert key not in r.tables and sc.timings["table"] == 0.0    # nothing built or uploaded
    assert sc.timings["integration_probe"] > 0
    # the probe's pairs are not kept once the pieces replace the table
    assert r.tables.lazy(deep, sc._s_range(deep), sc.max_length).pairs_integrated == 0
    gentle = TransferFunction.from_colormap("viridis", mesh.field_range("f"), tau_max=1.0)
    sc.set_tf(gentle)
    assert sc.integration == "table" and sc.timings["table"] > 0
    assert r.tables.key(gentle, sc._s_range(gentle), sc.max_length) in r.tables
    # the table built is the one the renderer's settings give without a probe
    plain = renderer(32, 32, integration="table").scene(mesh, field="f", tf=gentle)
    assert np.array_equal(sc.table.rgba, plain.table.rgba)
    sc.release()
    plain.release()


@pytest.mark.gl
def test_a_table_too_large_for_the_driver_is_refused_before_it_is_built(renderer, monkeypatch):
    from tetsprite.renderer import tables
    from tetsprite.renderer.table_probe import TableTooLargeError
    from tetsprite.sorter import TetMesh, grid_tets
    pts, tets = grid_tets(3)
    mesh = TetMesh(pts, tets, {"f": pts[:, 0]})
    tf = TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=1.0)
    r = renderer(16, 16, integration="table")
    checked, built = [], []

    def refuse(shape, nbytes, info):
        checked.append((shape, nbytes))
        raise TableTooLargeError(f"a table of {shape} texels is too large here")
    monkeypatch.setattr(tables, "check_table_size", refuse)
    monkeypatch.setattr(tables, "build_table", lambda *a, **k: built.append(a))
    monkeypatch.setattr(lazy_table, "build_table", lambda *a, **k: built.append(a))
    with pytest.raises(TableTooLargeError, match="too large here"):
        r.scene(mesh, field="f", tf=tf)
    (shape, nbytes), = checked
    assert built == [] and nbytes == 16 * shape[0] * shape[1] * shape[2]
