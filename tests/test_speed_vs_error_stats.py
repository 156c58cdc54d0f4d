"""The noise statistics of the speed-vs-error benchmark
(bench/speed_vs_error_stats.py): the bootstrap interval of a frame-time ratio,
its verdict, the pooling of sorts that run the same code, and which rows
dominate the default."""

import numpy as np
import pytest

from tetsprite.bench import speed_vs_error as sve
from tetsprite.bench import speed_vs_error_stats as st


def _rounds(rng, n, level, spread=0.2, load=None):
    """n timed runs around ``level`` seconds with +-``spread`` noise, times the
    per-round ``load`` factors (shared by everything timed in that round)."""
    noise = 1.0 + spread * (rng.random(n) - 0.5) * 2.0
    return level * noise * (1.0 if load is None else load)


def test_identical_work_gives_an_interval_around_one():
    rng = np.random.default_rng(1)
    misses = 0
    for trial in range(40):
        sd, rd = _rounds(rng, 30, 0.01), _rounds(rng, 30, 0.1)
        sx, rx = _rounds(rng, 30, 0.01), _rounds(rng, 30, 0.1)
        ratio, lo, hi = st.frame_ratio_ci(sx, rx, sd, rd, n_boot=500, seed=trial)
        assert lo <= ratio <= hi
        misses += not (lo <= 1.0 <= hi)
    # a 95 % interval misses the truth in about 2 of 40 trials; 8 would be a broken interval
    assert misses <= 8, misses


def test_a_real_difference_beyond_the_noise_is_faster_or_slower():
    rng = np.random.default_rng(2)
    rd = _rounds(rng, 40, 0.1)
    rx = _rounds(rng, 40, 0.08)                       # 20 % less render time
    ratio, lo, hi = st.frame_ratio_ci([], rx, [], rd, n_boot=1000)
    assert 0.7 < ratio < 0.9 and lo <= ratio <= hi < 1.0
    assert st.verdict(lo, hi) == "faster"
    ratio, lo, hi = st.frame_ratio_ci([], rd, [], rx, n_boot=1000)
    assert lo > 1.0 and st.verdict(lo, hi) == "slower"
    # 2 % with +-20 % noise and 5 rounds is not resolved
    few_d, few_x = _rounds(rng, 5, 0.1), _rounds(rng, 5, 0.098)
    assert st.verdict(*st.frame_ratio_ci([], few_x, [], few_d, n_boot=1000)[1:]) == "same"


def test_pairing_by_round_cancels_load_common_to_a_round():
    rng = np.random.default_rng(3)
    load = np.where(rng.random(20) < 0.5, 1.0, 1.6)   # half the rounds under heavy load
    rd = _rounds(rng, 20, 0.1, spread=0.02, load=load)
    rx = _rounds(rng, 20, 0.095, spread=0.02, load=load)
    ratio, lo, hi = st.frame_ratio_ci([], rx, [], rd, n_boot=2000)
    assert hi < 1.0, (ratio, lo, hi)                  # 5 % faster, resolved despite the load
    # unpaired (each side's rounds drawn independently) the same data is not resolved
    boot = np.random.default_rng(0)
    i, j = boot.integers(0, 20, (2000, 20)), boot.integers(0, 20, (2000, 20))
    unpaired = np.median(rx[i], axis=1) / np.median(rd[j], axis=1)
    assert np.percentile(unpaired, 97.5) > 1.0


def test_sort_runs_count_in_the_frame():
    # same render, the sort of X twice the default's: ratio (2 + 10) / (1 + 10)
    r = np.full(9, 0.010)
    ratio, lo, hi = st.frame_ratio_ci(np.full(9, 0.002), r, np.full(9, 0.001), r, n_boot=200)
    assert ratio == pytest.approx(12 / 11) and lo == pytest.approx(12 / 11)
    assert hi == pytest.approx(12 / 11)
    # a sort that costs nothing (the mesh order) has no runs
    ratio, _, _ = st.frame_ratio_ci([], r, np.full(9, 0.001), r, n_boot=200)
    assert ratio == pytest.approx(10 / 11)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="paired"):
        st.frame_ratio_ci([], [1.0, 2.0], [], [1.0])
    with pytest.raises(ValueError, match="paired"):
        st.frame_ratio_ci([1.0], [1.0], [1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="level"):
        st.frame_ratio_ci([], [1.0], [], [1.0], level=1.5)


def test_same_code_sorts_are_pooled_only_with_the_same_order():
    runs = {"exact": [1.0, 3.0, 2.0], "mpvo": [3.0, 1.0, 2.0], "centroid": [9.0, 9.0, 9.0]}
    same = {"exact": np.arange(5), "mpvo": np.arange(5), "centroid": np.arange(5)[::-1]}
    assert st.pool_same_code(runs, same, ("exact", "mpvo")) == [2.0, 2.0, 2.0]
    other = dict(same, mpvo=np.arange(5)[::-1])
    assert st.pool_same_code(runs, other, ("exact", "mpvo")) is None
    assert st.pool_same_code(runs, same, ("exact",)) is None


def _row(name, axis, frame_s, rmse, runs, **changes):
    cfg = sve.Config(name=name, axis=axis, **changes)
    return {"name": name, "axis": axis, "options": cfg.options(), "frame_s": frame_s,
            "rmse_255": rmse, "render_runs": list(runs)}


def test_rows_dominating_the_default_say_whether_beyond_the_noise():
    rng = np.random.default_rng(4)
    d_runs = _rounds(rng, 30, 0.1)
    rows = [_row("default", "default", float(np.median(d_runs)), 0.01, d_runs),
            # clearly faster, same error: dominates measurably
            _row("fast", "framebuffer", 0.0, 0.01, _rounds(rng, 30, 0.07), framebuffer="rgba8"),
            # a hair faster and a hair more accurate: dominates within the noise
            _row("hair", "table", 0.0, 0.009, _rounds(rng, 30, 0.0995), table_res=(256, 128)),
            # faster but less accurate: not dominating
            _row("coarse", "table", 0.0, 0.05, _rounds(rng, 30, 0.05), table_res=(32, 16))]
    for r in rows[1:]:
        r["frame_s"] = float(np.median(r["render_runs"]))
    st.compare_to_default(rows, {})
    assert "vs_default" not in rows[0]
    assert rows[1]["vs_default"]["verdict"] == "faster"
    assert rows[2]["vs_default"]["verdict"] == "same"
    dom = {x["name"]: x for x in st.dominating(rows)}
    assert set(dom) == {"fast", "hair"}
    assert dom["fast"]["measurably"] and not dom["hair"]["measurably"]
    # a twin never dominates; a peer dominates by its median, never measurably
    rows[1]["twin"] = True
    peer = {"name": "VTK x", "peer": "x", "frame_s": 0.01, "rmse_255": 0.001}
    dom = {x["name"]: x for x in st.dominating(rows, [peer, {"name": "VTK y", "skipped": "-"}])}
    assert set(dom) == {"hair", "VTK x"} and not dom["VTK x"]["measurably"]


def test_sorts_are_compared_by_their_levels_not_the_order_within_a_level():
    from types import SimpleNamespace
    a = SimpleNamespace(order=np.array([2, 0, 1, 4, 3]), level_starts=np.array([0, 3, 5]))
    b = SimpleNamespace(order=np.array([0, 1, 2, 3, 4]), level_starts=np.array([0, 3, 5]))
    c = SimpleNamespace(order=np.array([0, 1, 3, 2, 4]), level_starts=np.array([0, 2, 5]))
    key = sve._levels_of
    assert np.array_equal(key(a), key(b)) and not np.array_equal(key(a), key(c))
    runs = {"exact": [1.0, 2.0], "mpvo": [3.0, 2.0]}
    assert st.pool_same_code(runs, {"exact": key(a), "mpvo": key(b)}, ("exact", "mpvo")) == [2.0, 2.0]
    assert st.pool_same_code(runs, {"exact": key(a), "mpvo": key(c)}, ("exact", "mpvo")) is None
