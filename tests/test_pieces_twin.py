"""The per-fragment integration's method, through its numpy twin
(renderer.pieces_twin: the shader's walk, closed forms, parts and cut in
float64), against the exact SegmentIntegrator: the error bound that
renderer/pieces.py states, random functions and segments, the cut at high
optical depth, and which functions the program is built without the
quadrature for.  The GL side is held to the exact reference image in
tests/test_integration_pieces.py.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tetsprite.bench.speed_vs_error_narrow import ball_mesh, narrow_tf
from tetsprite.renderer import pieces, pieces_twin
from tetsprite.renderer.buffers import field_offset
from tetsprite.renderer.transfer import TransferFunction

# The bound of renderer/pieces.py for a full colour swing, 8.9e-5, and what
# the worst case measured (1.9e-5 on a log scale) with room for rounding.
BOUND, MEASURED = 8.9e-5, 2.5e-5


def exact(tf, s_front, s_back, length):
    rgb, depth = tf.integrator.integrate(s_front, s_back, length, n=8, depth_step=0.25)
    return np.concatenate([rgb, -np.expm1(-depth)[:, None]], axis=1)


@pytest.mark.parametrize("scale", ["linear", "log"])
@pytest.mark.parametrize("tau_up", [True, False])
@pytest.mark.parametrize("colour_up", [True, False])
def test_a_full_colour_swing_within_the_bound(scale, tau_up, colour_up):
    # one piece, colour 0 -> 1 and tau 0 -> 1 (or back), crossed whole or in
    # part, both ways, over lengths from optically thin to far past the cut
    rgb = np.array([[0.0] * 3, [1.0] * 3])
    tf = TransferFunction([1.0, 2.0], rgb if colour_up else rgb[::-1],
                          [0.0, 1.0] if tau_up else [1.0, 0.0], scale=scale)
    assert pieces.needs_quadrature(tf)
    length = np.geomspace(0.01, 60.0, 300)
    worst = 0.0
    for s_front, s_back in ((1.0, 2.0), (2.0, 1.0), (1.0, 1.5), (1.5, 2.0)):
        sf, sb = np.full_like(length, s_front), np.full_like(length, s_back)
        twin, ref = pieces_twin.integrate(tf, sf, sb, length), exact(tf, sf, sb, length)
        worst = max(worst, np.abs(twin[:, :3] - ref[:, :3]).max())
        np.testing.assert_allclose(twin[:, 3], ref[:, 3], rtol=0, atol=2e-7)
    assert worst <= MEASURED <= BOUND


def _random_tf(k, seed, tau_scale, scale):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.random(k)) + np.arange(k) * 1e-3
    rgb = rng.random((k, 3))
    tau = tau_scale * rng.random(k) ** 2 * (rng.random(k) < 0.8)
    if scale == "log":
        s = 10.0 ** (6 * s - 3)
    return TransferFunction(s, rgb, tau, scale=scale), rng


def _check_random_segments(k, seed, tau_scale, scale):
    tf, rng = _random_tf(k, seed, tau_scale, scale)
    n = 64
    lo, hi = float(tf.s[0]), float(tf.s[-1])
    if scale == "log":
        sf, sb = (10.0 ** rng.uniform(np.log10(lo) - 0.5, np.log10(hi) + 0.5, n) for _ in "ab")
    else:
        span = hi - lo
        sf = rng.uniform(lo - 0.1 * span, hi + 0.1 * span, n)
        sb = sf + span * rng.normal(0.0, 0.3, n) * rng.choice([1e-3, 0.1, 1.0], n)
    length = rng.random(n) ** 2 * rng.choice([0.01, 1.0, 10.0], n)
    ref = exact(tf, sf, sb, length)
    # the method: the quadrature's bound per piece crossed, and what lies
    # behind the cut; the opacity exact but for that
    crossed = 1 + np.abs(np.searchsorted(tf.s, sf) - np.searchsorted(tf.s, sb))
    behind = np.exp(-pieces.DEPTH_CUT) + 1e-9
    err = np.abs(pieces_twin.integrate(tf, sf, sb, length, dtype=np.float64) - ref)
    assert (err[:, :3].max(axis=1) <= BOUND * crossed + behind).all(), err.max(axis=0)
    assert (err[:, 3] <= behind).all(), err[:, 3].max()
    # as the shader reads the function (values, slopes, bounds rounded once,
    # less the scene's field offset: the middle of the values' range); the
    # segments' ends shifted in float64, not rounded as the vertex scalars
    # are (tests/test_field_offset.py holds the whole shader to the reference)
    offset = field_offset(min(sf.min(), sb.min()), max(sf.max(), sb.max()), scale)
    err = np.abs(pieces_twin.integrate(tf, sf, sb, length, offset=offset) - ref)
    assert (err[:, :3].max(axis=1) <= BOUND * crossed + 2e-5).all(), err.max(axis=0)
    assert (err[:, 3] <= 2e-5).all(), err[:, 3].max()


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 12), st.integers(0, 2**31 - 1), st.sampled_from([0.5, 5.0, 50.0, 500.0]),
       st.sampled_from(["linear", "log"]))
def test_random_functions_and_segments(k, seed, tau_scale, scale):
    _check_random_segments(k, seed, tau_scale, scale)


def test_a_narrow_ramp_far_from_zero_within_the_float32_tolerance():
    # the case the property test above found once (hypothesis draw: 2 points,
    # seed 12064, tau scale 50, linear): a ramp of 1.7 extinction over 0.0019
    # of the field at s = 0.94, whose start float32 moved by half a step
    # (2.1e-5 in one opacity) before the field offset
    _check_random_segments(2, 12064, 50.0, "linear")


@pytest.mark.parametrize("k,seed", [(11, 1050146731), (9, 1209855210)])
def test_log_scale_cases_within_the_opacity_bound(k, seed):
    # two draws of 5000 (tau scale 500, log) whose opacity was 1.1e-7 and
    # 1.2e-7 off, over the 1.14e-7 bound, with five terms of h_log's series
    _check_random_segments(k, seed, 500.0, "log")


def test_the_log_depth_series_meets_its_closed_form():
    # where the shader switches from the series to the closed form (|x| =
    # 0.1) both agree to 1.6e-10; the closed form in float64 is exact enough
    # there to judge the series
    x = np.concatenate([np.linspace(-0.0999, 0.0999, 401), [1e-6, -1e-6]])
    closed = (1 + x) * np.log1p(x) / x - 1
    series = np.array([pieces_twin._h_log(v) for v in x])
    assert np.abs(series - closed).max() <= 1.6e-10


def test_the_cut_keeps_depth_and_colour():
    # the narrow band at optical depth ~50 across, segments deep past the cut:
    # the opacity is exact, the colour comes from the first 1/depth of them
    mesh = ball_mesh(2000)
    tf = narrow_tf(mesh, depth=50.0)
    rng = np.random.default_rng(5)
    lo, hi = float(tf.s[0]), float(tf.s[-1])
    sf = lo + (hi - lo) * rng.normal(0.5, 0.01, 2000)       # around the band
    sb = sf + (hi - lo) * rng.normal(0.0, 0.02, 2000)
    length = 0.3 * rng.random(2000)
    ref = exact(tf, sf, sb, length)
    deep = tf.integrator.integrate(sf, sb, length)[1] > pieces.DEPTH_CUT
    assert deep.sum() > 200, "segments past the cut"
    # the method itself (float64 arrays), then as the shader reads the
    # function: the steep ramps' slopes rounded to float32
    method = pieces_twin.integrate(tf, sf, sb, length, dtype=np.float64)
    assert np.abs(method - ref).max() <= 1e-6
    twin = pieces_twin.integrate(tf, sf, sb, length)
    assert np.abs(twin - ref).max() <= 1e-4
    assert (twin[deep, 3] >= 1 - 2 * np.exp(-pieces.DEPTH_CUT)).all()


def test_which_functions_need_the_quadrature():
    mesh = ball_mesh(2000)
    # constant colours in the ramps, the colour step where tau is constant
    assert not pieces.needs_quadrature(narrow_tf(mesh))
    assert not pieces.needs_quadrature(TransferFunction([0, 1], [[1, 0, 0], [0, 0, 1]], [2, 2]))
    assert not pieces.needs_quadrature(TransferFunction([0, 1], [[1, 0, 0], [1, 0, 0]], [0, 9]))
    # colour and tau ramps together; on a log scale any colour ramp with tau
    assert pieces.needs_quadrature(TransferFunction.from_colormap("viridis", (0, 1), 5.0))
    assert pieces.needs_quadrature(TransferFunction([1, 10], [[1, 0, 0], [0, 0, 1]], [2, 2],
                                                    scale="log"))
    # a colour ramp where tau is 0 is never integrated
    assert not pieces.needs_quadrature(TransferFunction([0, 1, 2], [[1, 0, 0], [0, 0, 1], [0, 0, 1]],
                                                        [0, 0, 3]))


def test_without_the_quadrature_the_same_integral():
    # a program built without it gives what the full one gives, where the
    # function needs none
    tf = narrow_tf(ball_mesh(2000), depth=20.0)
    rng = np.random.default_rng(2)
    lo, hi = float(tf.s[0]), float(tf.s[-1])
    sf = rng.uniform(lo, hi, 500)
    sb = sf + (hi - lo) * rng.normal(0.0, 0.02, 500)
    length = 0.3 * rng.random(500)
    np.testing.assert_array_equal(pieces_twin.integrate(tf, sf, sb, length, quadrature=False),
                                  pieces_twin.integrate(tf, sf, sb, length))


def test_the_closed_forms_in_float32():
    # the shader's 1 - exp(-x) and 1 - (1 - exp(-x)) / x, in float32 as it
    # computes them, against float64: without their series near 0 the
    # cancellation would cost up to ~1e-2 relative (checked below, so the
    # comparison can fail)
    x = np.geomspace(1e-7, 50.0, 2000)
    om64 = -np.expm1(-x)
    mean64 = 1.0 - om64 / x
    small = x < 1e-3
    mean64[small] = (x / 2 - x**2 / 6 + x**3 / 24)[small]
    om32 = np.array([pieces_twin.one_minus_exp(np.float32(v)) for v in x])
    mean32 = np.array([pieces_twin.mean_one_minus_exp(np.float32(v), np.float32(o))
                       for v, o in zip(x, om32)])
    assert om32.dtype == np.float32 and mean32.dtype == np.float32
    # relative where a thin segment's colour is proportional to it, else
    # float32's absolute rounding
    thin, series = x < 0.01, x < 0.1
    np.testing.assert_allclose(om32[thin], om64[thin], rtol=1e-6, atol=0)
    np.testing.assert_allclose(om32, om64, rtol=0, atol=2e-7)
    np.testing.assert_allclose(mean32[series], mean64[series], rtol=1e-6, atol=0)
    np.testing.assert_allclose(mean32, mean64, rtol=0, atol=1e-6)
    # the naive forms fail those bounds
    naive = 1.0 - np.exp(-x.astype(np.float32))
    assert np.abs(naive / om64 - 1.0)[thin].max() > 1e-2
    naive_mean = 1.0 - om32 / x.astype(np.float32)
    assert np.abs(naive_mean / mean64 - 1.0)[series].max() > 1e-5


@pytest.mark.parametrize("scale", ["linear", "log"])
def test_the_cut_inside_the_quadrature(scale):
    # colour and tau ramping together (a colormap band) at optical depths far
    # past the cut inside one segment: the quadrature stops where the depth
    # reaches the cut (a root on a linear scale, bisection on a log scale)
    # and adds the colour change beyond it
    lo, hi = (1.0, 1000.0) if scale == "log" else (0.0, 1.0)
    tf = TransferFunction.from_colormap("inferno", (lo, hi), tau_max=2000.0, scale=scale,
                                        opacity="band", band_center=0.5, band_width=0.2, n=6)
    assert pieces.needs_quadrature(tf)
    rng = np.random.default_rng(9)
    u = rng.uniform(0.3, 0.7, (2, 3000))
    sf, sb = (10.0 ** (3 * u) if scale == "log" else u)
    length = 0.2 * rng.random(3000) ** 2
    ref = exact(tf, sf, sb, length)
    deep = tf.integrator.integrate(sf, sb, length)[1] > pieces.DEPTH_CUT
    assert deep.sum() > 500, "segments past the cut"
    err = np.abs(pieces_twin.integrate(tf, sf, sb, length, dtype=np.float64) - ref)
    assert err.max() <= 3 * BOUND, err.max(axis=0)
    assert err[deep].max() <= BOUND


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from(["linear", "log"]))
def test_without_the_quadrature_wherever_none_is_needed(seed, scale):
    # functions built of constant colours, constant tau and tau-free ramps in
    # random mixes: where needs_quadrature says no, the program without it
    # integrates exactly what the full one does
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 10))
    s = np.sort(rng.random(k)) + np.arange(k) * 1e-3
    if scale == "log":
        s = 10.0 ** (4 * s - 2)
    rgb, tau = rng.random((k, 3)), 50.0 * rng.random(k)
    for j in range(k - 1):
        kind = rng.integers(3)
        if kind == 0:
            rgb[j + 1] = rgb[j]                       # constant colour
        elif kind == 1 and scale == "linear":
            tau[j + 1] = tau[j]                       # constant tau
        else:
            tau[j] = tau[j + 1] = 0.0                 # no extinction
    tf = TransferFunction(s, rgb, tau, scale=scale)
    if pieces.needs_quadrature(tf):
        return
    n = 200
    span = np.log10(s[-1] / s[0]) if scale == "log" else s[-1] - s[0]
    u = rng.uniform(-0.1, 1.1, (2, n)) * span
    sf, sb = (s[0] * 10.0 ** u if scale == "log" else s[0] + u)
    length = rng.random(n) ** 2
    np.testing.assert_array_equal(pieces_twin.integrate(tf, sf, sb, length, quadrature=False),
                                  pieces_twin.integrate(tf, sf, sb, length))
