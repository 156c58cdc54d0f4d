import json
import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tetsprite.renderer.transfer import COLORMAPS, PreintegrationTable, TransferFunction


def riemann(tf, s_front, s_back, length, n=200_000):
    """Brute-force emission-absorption along one segment: midpoint rule with the
    transparency carried exactly between samples (an independent engine)."""
    u = (np.arange(n) + 0.5) / n
    c, tau = tf.evaluate(s_front + (s_back - s_front) * u)
    dt = length / n
    od = np.cumsum(tau * dt) - 0.5 * tau * dt
    colour = (c * (tau * np.exp(-od) * dt)[:, None]).sum(axis=0)
    return np.r_[colour, -math.expm1(-(tau * dt).sum())]


def three_point_tf(scale="linear"):
    s = [0.1, 0.5, 2.0] if scale == "log" else [0.0, 0.4, 1.0]
    return TransferFunction(s, [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 4.0, 1.0], scale=scale)


# ---------------------------------------------------------------- evaluation
def test_evaluate_interpolates_linearly_and_clamps():
    tf = three_point_tf()
    rgb, tau = tf.evaluate([0.0, 0.2, 0.4, 0.7, 1.0, -5.0, 9.0])
    assert rgb.shape == (7, 3) and tau.shape == (7,)
    assert rgb.dtype == tau.dtype == np.float64
    np.testing.assert_allclose(tau, [0, 2, 4, 2.5, 1, 0, 1])
    np.testing.assert_allclose(rgb[1], [0.5, 0.5, 0])
    np.testing.assert_allclose(rgb[3], [0, 0.5, 0.5])
    np.testing.assert_array_equal(rgb[5], [1, 0, 0])
    np.testing.assert_array_equal(rgb[6], [0, 0, 1])
    r2, t2 = tf.evaluate(np.full((2, 3), 0.2))
    assert r2.shape == (2, 3, 3) and t2.shape == (2, 3)


def test_log_scale_is_linear_in_log10():
    tf = three_point_tf("log")
    geo = math.sqrt(0.5 * 2.0)
    rgb, tau = tf.evaluate([geo, 0.1, 0.05, 0.0, -3.0, 100.0])
    assert tau[0] == pytest.approx(2.5)
    np.testing.assert_allclose(rgb[0], [0, 0.5, 0.5])
    np.testing.assert_array_equal(tau[1:5], 0.0)          # at / below s[0], and <= 0
    assert tau[5] == 1.0
    np.testing.assert_allclose(tf.coordinate([0.1, 10.0, -1.0]), [-1.0, 1.0, -1.0])
    np.testing.assert_array_equal(three_point_tf().coordinate([-2.0, 3.0]), [-2.0, 3.0])
    assert tf.coordinate_range == pytest.approx((-1.0, math.log10(2.0)))


@pytest.mark.parametrize("kwargs, message", [
    (dict(s=[0.0], rgb=[[0, 0, 0]], tau=[1]), "at least 2"),
    (dict(s=[0, 1], rgb=[[0, 0, 0]], tau=[1, 1]), r"rgb must have shape \(2, 3\)"),
    (dict(s=[0, 1], rgb=[[0, 0, 0]] * 2, tau=[1]), r"tau must have shape \(2,\)"),
    (dict(s=[0, 1, 1], rgb=[[0, 0, 0]] * 3, tau=[1] * 3), "strictly increasing"),
    (dict(s=[0, 1], rgb=[[0, 0, 1.5]] * 2, tau=[1] * 2), r"\[0, 1\]"),
    (dict(s=[0, 1], rgb=[[0, 0, 0]] * 2, tau=[1, -1]), ">= 0"),
    (dict(s=[0, np.nan], rgb=[[0, 0, 0]] * 2, tau=[1, 1]), "NaN"),
    (dict(s=[0, 1], rgb=[[0, 0, 0]] * 2, tau=[1, 1], scale="sqrt"), "scale"),
    (dict(s=[0, 1], rgb=[[0, 0, 0]] * 2, tau=[1, 1], scale="log"), "> 0"),
])
def test_bad_control_points_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TransferFunction(**kwargs)


def test_inputs_are_copied_and_read_only():
    s = np.array([0.0, 1.0])
    tf = TransferFunction(s, [[0, 0, 0], [1, 1, 1]], [0, 1])
    s[1] = 5
    assert tf.s[1] == 1.0
    with pytest.raises(ValueError):
        tf.tau[0] = 3


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.5, 1.5), st.floats(0, 1.0))
def test_transparent_matches_dense_sampling(lo, width):
    tf = TransferFunction([0, 0.2, 0.3, 0.5, 0.6, 0.8, 1.0], [[0.5] * 3] * 7,
                          [0, 0, 2, 0, 0, 0, 3])
    hi = lo + width
    _, tau = tf.evaluate(np.linspace(lo, hi, 4001))
    assert bool(tf.transparent(lo, hi)) == bool((tau == 0).all())


def test_transparent_vectorised_and_all_zero():
    tf = TransferFunction([0, 1], [[1, 1, 1]] * 2, [0, 0])
    assert tf.transparent(np.array([-10.0, 0.0]), np.array([10.0, 0.5])).all()
    ramp = TransferFunction.from_colormap(tau_max=2)
    np.testing.assert_array_equal(ramp.transparent([-1.0, -1.0, 0.0], [0.0, 0.01, 0.0]),
                                  [True, False, True])


# ---------------------------------------------------------------- colormaps
def test_ramp_flat_and_array_opacity():
    ramp = TransferFunction.from_colormap("viridis", (2.0, 4.0), tau_max=8.0, n=5)
    np.testing.assert_allclose(ramp.s, [2, 2.5, 3, 3.5, 4])
    np.testing.assert_allclose(ramp.tau, [0, 2, 4, 6, 8])
    flat = TransferFunction.from_colormap("gray", (0, 1), tau_max=3.0, opacity="flat", n=3)
    np.testing.assert_allclose(flat.tau, 3.0)
    np.testing.assert_allclose(flat.rgb, [[0, 0, 0], [0.5, 0.5, 0.5], [1, 1, 1]])
    arr = TransferFunction.from_colormap("gray", (0, 1), tau_max=2.0, opacity=[0, 1, 0.5])
    np.testing.assert_allclose(arr.tau, [0, 2, 1])
    # a numpy array reads like the list (not compared elementwise with the names)
    same = TransferFunction.from_colormap("gray", (0, 1), tau_max=2.0,
                                          opacity=np.array([0, 1, 0.5]))
    assert same == arr
    assert TransferFunction.from_colormap(tau_max=None).tau_max == 1.0
    with pytest.raises(ValueError, match="n = 4"):
        TransferFunction.from_colormap("gray", opacity=[0, 1, 0.5], n=4)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        TransferFunction.from_colormap("gray", opacity=[0, 2])


def test_band_opacity_is_a_narrow_window():
    tf = TransferFunction.from_colormap("viridis", (0, 10), tau_max=50, opacity="band",
                                        band_center=0.3, band_width=0.1)
    _, tau = tf.evaluate([3.0, 2.8, 3.2, 2.5, 3.5, 0.0, 10.0, 2.0, 2.6])
    np.testing.assert_allclose(tau, [50, 50, 50, 0, 0, 0, 0, 0, 20], atol=1e-9)
    x = np.linspace(0, 10, 10001)
    _, t = tf.evaluate(x)
    assert (t > 0).mean() == pytest.approx(0.1, abs=0.002)


def test_log_colormap_spans_decades():
    tf = TransferFunction.from_colormap("viridis", (1e-3, 1e3), tau_max=1, scale="log", n=7)
    assert tf.scale == "log"
    np.testing.assert_allclose(tf.s, 10.0 ** np.arange(-3, 4), rtol=1e-12)
    assert tf.s[0] == 1e-3 and tf.s[-1] == 1e3
    with pytest.raises(ValueError, match="> 0"):
        TransferFunction.from_colormap("viridis", (0, 1), scale="log")


def test_builtin_viridis_close_to_matplotlib():
    mpl = pytest.importorskip("matplotlib")
    tf = TransferFunction.from_colormap("viridis", (0, 1), n=64)
    want = mpl.colormaps["viridis"](np.linspace(0, 1, 64))[:, :3]
    assert np.abs(tf.rgb - want).max() < 3 / 255


@pytest.mark.parametrize("name", [c for c in COLORMAPS if c not in ("viridis", "gray")])
def test_other_colormaps_come_from_matplotlib(name):
    mpl = pytest.importorskip("matplotlib")
    tf = TransferFunction.from_colormap(name, (0, 1), n=9)
    np.testing.assert_allclose(tf.rgb, mpl.colormaps[name](np.linspace(0, 1, 9))[:, :3])


def test_without_matplotlib_builtins_work_and_others_explain(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    TransferFunction.from_colormap("viridis")
    TransferFunction.from_colormap("gray")
    with pytest.raises(ImportError, match="pip install matplotlib"):
        TransferFunction.from_colormap("inferno")


def test_unknown_colormap_and_bad_arguments():
    with pytest.raises(ValueError, match="unknown colormap"):
        TransferFunction.from_colormap("rainbow-ish")
    with pytest.raises(ValueError, match="lo < hi"):
        TransferFunction.from_colormap(field_range=(1, 1))
    with pytest.raises(ValueError, match="tau_max"):
        TransferFunction.from_colormap(tau_max=-1)
    with pytest.raises(ValueError, match="opacity"):
        TransferFunction.from_colormap(opacity="cloudy")


# ---------------------------------------------------------------- JSON, key
def test_json_round_trip_text_and_file(tmp_path):
    tf = TransferFunction.from_colormap("viridis", (1e-2, 1e4), tau_max=7.25, scale="log", n=5)
    back = TransferFunction.from_json(tf.to_json())
    assert back == tf and back.key() == tf.key() and back.scale == "log"
    path = tmp_path / "tf.json"
    tf.to_json(path)
    assert TransferFunction.from_json(path) == tf
    assert TransferFunction.from_json(str(path)) == tf
    assert [p.name for p in tmp_path.iterdir()] == ["tf.json"]


def test_json_colormap_spec_and_errors(tmp_path):
    spec = json.dumps({"colormap": "gray", "field_range": [0, 2], "tau_max": 3, "opacity": "flat", "n": 3})
    assert TransferFunction.from_json(spec) == TransferFunction.from_colormap(
        "gray", (0, 2), tau_max=3, opacity="flat", n=3)
    with pytest.raises(ValueError, match="not valid JSON"):
        TransferFunction.from_json("{not json")
    with pytest.raises(ValueError, match="lacks tau"):
        TransferFunction.from_json('{"s": [0, 1], "rgb": [[0,0,0],[1,1,1]]}')
    with pytest.raises(ValueError, match="colour"):
        TransferFunction.from_json('{"colormap": "gray", "colour": 3}')
    with pytest.raises(FileNotFoundError):
        TransferFunction.from_json(tmp_path / "missing.json")


def test_key_is_stable_and_discriminating():
    a = TransferFunction([0, 1], [[0, 0, 0], [1, 1, 1]], [0, 2])
    assert a.key() == TransferFunction([0.0, 1.0], [[0, 0, 0], [1, 1, 1]], [0.0, 2.0]).key()
    assert len(a.key()) == 16 and int(a.key(), 16) >= 0
    assert a.key() == "cb99541e5fcf82e9"          # fixed across runs and machines
    assert a.key() != TransferFunction([0, 1], [[0, 0, 0], [1, 1, 1]], [0, 2.000001]).key()
    assert a.key() != TransferFunction([1, 2], [[0, 0, 0], [1, 1, 1]], [0, 2], scale="log").key()
    assert "2 control points" in repr(a)


# ---------------------------------------------------------------- segments
def test_segment_constant_closed_form():
    tf = TransferFunction([0, 1], [[0.2, 0.4, 0.8]] * 2, [3.0, 3.0])
    L = np.array([0.0, 0.1, 1.0, 10.0])
    out = tf.segment(np.full(4, 0.3), np.full(4, 0.9), L)
    a = 1 - np.exp(-3.0 * L)
    np.testing.assert_allclose(out[:, 3], a, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out[:, :3], a[:, None] * [0.2, 0.4, 0.8], rtol=1e-10, atol=1e-15)


def test_segment_linear_extinction_closed_form():
    tf = TransferFunction([0, 1], [[1, 1, 1]] * 2, [0.0, 10.0])
    s0, s1, L = np.array([0.0, 0.2, 1.0]), np.array([1.0, 0.6, 0.0]), np.array([0.5, 2.0, 0.3])
    out = tf.segment(s0, s1, L)
    a = 1 - np.exp(-L * 10 * (s0 + s1) / 2)
    np.testing.assert_allclose(out[:, 3], a, rtol=1e-12)
    np.testing.assert_allclose(out[:, :3], np.repeat(a[:, None], 3, axis=1), rtol=1e-10)


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.3, 1.3), st.floats(-0.3, 1.3), st.floats(0.0, 3.0))
def test_segment_matches_brute_force_linear(s0, s1, length):
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=6.0, opacity="band",
                                        band_center=0.4, band_width=0.5, n=6)
    got = tf.segment([s0], [s1], [length])[0]
    np.testing.assert_allclose(got, riemann(tf, s0, s1, length), atol=2e-8)


@settings(max_examples=15, deadline=None)
@given(st.floats(-4, 4), st.floats(-4, 4), st.floats(0.0, 2.0))
def test_segment_matches_brute_force_log(e0, e1, length):
    tf = TransferFunction.from_colormap("viridis", (1e-3, 1e3), tau_max=5.0, scale="log", n=5)
    s0, s1 = 10.0 ** e0, 10.0 ** e1
    got = tf.segment([s0], [s1], [length])[0]
    want = riemann(tf, s0, s1, length, n=300_000)
    np.testing.assert_allclose(got, want, atol=2e-6)


def test_segment_field_below_zero_on_log_scale():
    tf = TransferFunction([1.0, 10.0], [[1, 0, 0], [0, 0, 1]], [2.0, 0.5], scale="log")
    got = tf.segment([-5.0], [20.0], [1.0])[0]
    np.testing.assert_allclose(got, riemann(tf, -5.0, 20.0, 1.0, n=1_000_000), atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.floats(0.01, 2.0), st.floats(0.05, 0.95))
def test_split_segment_composites_to_the_whole(s0, s1, length, cut):
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=8.0, n=7)
    sm = s0 + (s1 - s0) * cut
    front, back = tf.segment([s0, sm], [sm, s1], [length * cut, length * (1 - cut)])
    whole = tf.segment([s0], [s1], [length])[0]
    np.testing.assert_allclose(front + (1 - front[3]) * back, whole, atol=1e-12)
    rev = tf.segment([s1], [s0], [length])[0]
    assert rev[3] == pytest.approx(whole[3], abs=1e-13)


def test_segment_huge_optical_depth_saturates():
    tf = TransferFunction([0, 1], [[0, 1, 0]] * 2, [1e4, 1e4])
    out = tf.segment([0.0], [1.0], [1.0])[0]
    np.testing.assert_allclose(out, [0, 1, 0, 1], atol=1e-9)


# ---------------------------------------------------------------- pre-integration
def _table_errors(tf, table, rng, k=3000):
    """(max error at texel nodes, rms / max error of random lookups), 1/255 units."""
    res_l, res_s = table.rgba.shape[:2]
    to_field = (lambda u: 10.0 ** u) if tf.scale == "log" else (lambda u: u)
    li, bi, fi = rng.integers(0, res_l, k), rng.integers(0, res_s, k), rng.integers(0, res_s, k)
    exact = tf.segment(to_field(table.s_axis[fi]), to_field(table.s_axis[bi]), table.lengths[li])
    node = np.abs(table.rgba[li, bi, fi] - exact).max() * 255
    uf, ub = rng.uniform(*table.s_range, (2, k))
    L = table.max_length * np.exp(rng.uniform(math.log(1e-3), 0, k))
    d = (table.lookup(uf, ub, L) - tf.segment(to_field(uf), to_field(ub), L)) * 255
    return node, float(np.sqrt((d ** 2).mean())), float(np.abs(d).max())


def test_table_layout_and_attributes():
    tf = TransferFunction.from_colormap("viridis", (0, 2), tau_max=10)
    table = tf.preintegrate(res_s=16, res_l=8, max_length=0.5)
    assert isinstance(table, PreintegrationTable)
    assert table.rgba.shape == (8, 16, 16, 4) and table.rgba.dtype == np.float32
    assert table.s_range == (0.0, 2.0) and table.length_axis == "log"
    assert table.max_length == 0.5 and table.min_length == pytest.approx(5e-4)
    np.testing.assert_allclose(table.lengths[[0, -1]], [5e-4, 0.5])
    # index order [length, s_back, s_front]
    want = tf.segment([table.s_axis[3]], [table.s_axis[11]], [table.lengths[5]])[0]
    np.testing.assert_allclose(table.rgba[5, 11, 3], want, atol=2e-3)
    assert not np.allclose(table.rgba[5, 3, 11], want, atol=2e-3)
    assert (table.rgba[..., :3] <= table.rgba[..., 3:] + 1e-6).all()     # premultiplied



@pytest.mark.parametrize("threads", [1, 2, 3])
def test_table_is_the_same_whatever_the_threads(monkeypatch, threads):
    """The length layers are shared out over threads: the same bits."""
    tf = TransferFunction(s=[0, 0.4, 0.41, 1], rgb=[[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]],
                          tau=[0.5, 40.0, 3.0, 0.0])
    monkeypatch.setenv("TETSPRITE_THREADS", "1")
    want = tf.preintegrate(res_s=48, res_l=9, max_length=0.7).rgba
    monkeypatch.setenv("TETSPRITE_THREADS", str(threads))
    got = tf.preintegrate(res_s=48, res_l=9, max_length=0.7).rgba
    assert np.array_equal(got, want)
    assert got[..., 3].max() > 0.5 and (got[..., :3] <= got[..., 3:] + 1e-6).all()

@pytest.mark.parametrize("tf, max_length", [
    (TransferFunction.from_colormap("viridis", (0, 1), tau_max=10.0), 0.5),
    (TransferFunction.from_colormap("viridis", (0, 1), tau_max=50.0), 1.0),
    (TransferFunction.from_colormap("viridis", (1e-3, 1e3), tau_max=20.0, scale="log"), 0.5),
])
def test_default_table_error_against_direct_quadrature(tf, max_length):
    # Measured at 128 x 128 x 64: node error <= 0.31/255, random lookups rms
    # <= 0.03/255 and max <= 0.4/255 for these smooth transfer functions.
    table = tf.preintegrate(max_length=max_length)
    node, rms, worst = _table_errors(tf, table, np.random.default_rng(7))
    assert node < 0.5
    assert rms < 0.06
    assert worst < 1.0


def test_narrow_band_table_is_exact_at_nodes():
    # A narrow band is under-sampled by 128 texels between nodes (interpolation
    # error of several /255), but the nodes themselves stay accurate.
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=200.0, opacity="band")
    table = tf.preintegrate(max_length=0.2)
    node, _, _ = _table_errors(tf, table, np.random.default_rng(3), k=2000)
    assert node < 0.3


def test_lookup_emulates_texel_centred_trilinear_filtering():
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=10.0)
    table = tf.preintegrate(res_s=9, res_l=5, max_length=1.0, length_axis="linear")
    s, L, t = table.s_axis, table.lengths, table.rgba.astype(np.float64)
    np.testing.assert_allclose(table.lookup(s[2], s[7], L[3]), t[3, 7, 2], rtol=1e-12)
    mid = table.lookup(0.5 * (s[2] + s[3]), 0.5 * (s[7] + s[8]), 0.5 * (L[3] + L[4]))
    np.testing.assert_allclose(mid, t[3:5, 7:9, 2:4].mean(axis=(0, 1, 2)), rtol=1e-12)
    # clamped outside the axes, and 0 at length 0 (the linear axis starts at 0)
    np.testing.assert_allclose(table.lookup(-3.0, 5.0, 7.0), t[-1, -1, 0], rtol=1e-12)
    np.testing.assert_array_equal(table.lookup(0.3, 0.6, 0.0), 0.0)
    tc = table.texcoords(s[0], s[-1], L[-1])
    np.testing.assert_allclose(tc, [0.5 / 9, 8.5 / 9, 4.5 / 5])


def test_log_length_axis_small_lengths():
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=10.0)
    table = tf.preintegrate(res_s=32, res_l=32, max_length=1.0, min_length=1e-3)
    np.testing.assert_array_equal(table.lookup([0.2, 0.9], [0.8, 0.1], [0.0, 0.0]), 0.0)
    for L in (1e-5, 3e-4, 1e-3, 2e-3, 0.05):
        got = table.lookup(0.4, 0.6, L)
        want = tf.segment([0.4], [0.6], [L])[0]
        # below min_length the first layer is carried down with its mean
        # extinction: the opacity exact, the colour within about tau * min_length / 2
        np.testing.assert_allclose(got, want, atol=2e-5 + 1e-2 * want.max())
    assert table.texcoords(0.5, 0.5, 1e-6)[2] == pytest.approx(0.5 / 32)
    assert table.texcoords(0.5, 0.5, 10.0)[2] == pytest.approx(31.5 / 32)


def test_table_over_a_wider_scalar_range():
    tf = TransferFunction.from_colormap("viridis", (0, 1), tau_max=5.0)
    table = tf.preintegrate(res_s=33, res_l=8, max_length=1.0, s_range=(-1, 2))
    assert table.s_range == (-1.0, 2.0)
    i, j, l = 2, 30, 6                 # field from -0.8125 to 1.8125 through the whole TF
    want = tf.segment([table.s_axis[i]], [table.s_axis[j]], [table.lengths[l]])[0]
    np.testing.assert_allclose(table.rgba[l, j, i], want, atol=1e-3)


@pytest.mark.parametrize("kwargs, message", [
    (dict(), "max_length"),
    (dict(max_length=-1), "positive"),
    (dict(max_length=1, res_s=1), "res_s"),
    (dict(max_length=1, res_l=2.5), "res_l"),
    (dict(max_length=1, length_axis="sqrt"), "length_axis"),
    (dict(max_length=1, min_length=2), "min_length"),
    (dict(max_length=1, s_range=(1, 0)), "s_range"),
])
def test_preintegrate_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TransferFunction.from_colormap().preintegrate(**kwargs)


def test_segment_bad_input():
    tf = TransferFunction.from_colormap()
    with pytest.raises(ValueError, match=">= 0"):
        tf.segment([0.1], [0.2], [-1.0])
    with pytest.raises(ValueError, match="finite"):
        tf.segment([np.nan], [0.2], [1.0])
    rgb, depth = tf.integrate([0.2, 0.9], [0.9, 0.2], [0.5, 0.5])
    assert rgb.shape == (2, 3) and depth.shape == (2,)
    np.testing.assert_allclose(depth, 0.5 * 0.55, rtol=1e-12)      # mean tau of the ramp is 0.55
