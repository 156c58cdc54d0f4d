"""The pre-integration table's scalar axes: the transfer function's support,
knots on its control points, segment clipping, and the table's error against
the exact segment integrator (renderer.segments) on narrow features."""

import math

import numpy as np
import pytest

from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.preintegration import MAX_KNOTS, PER_PIECE, piece_knots
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field
from tetsprite import Camera


def band(lo=0.0, hi=1.0, c=0.5, w=0.01, step=0.001, tau=200.0, scale="linear"):
    """A 1 %-wide band with a colour step at its centre (fractions of [lo, hi];
    of log10 for a log scale)."""
    x = np.array([0.0, c - w / 2, c - w / 4, c - step / 2, c + step / 2, c + w / 4, c + w / 2, 1.0])
    warm, cold = (1.0, 0.45, 0.05), (0.1, 0.45, 1.0)
    rgb = [(0.3, 0.0, 0.3), warm, warm, warm, cold, cold, cold, (1.0, 1.0, 0.0)]
    t = tau * np.array([0, 0, 1, 1, 1, 1, 0, 0], dtype=np.float64)
    if scale == "log":
        s = 10.0 ** (math.log10(lo) + x * (math.log10(hi) - math.log10(lo)))
    else:
        s = lo + x * (hi - lo)
    return TransferFunction(s, rgb, t, scale=scale)


# ---------------------------------------------------------------- support
def test_support_of_band_ramp_flat_and_empty():
    tf = band()
    assert tf.support() == (tf.s[1], tf.s[6])
    ramp = TransferFunction.from_colormap("viridis", (0, 2), tau_max=3.0, opacity="ramp")
    assert ramp.support() == (0.0, math.inf)
    flat = TransferFunction.from_colormap("viridis", (0, 2), tau_max=3.0, opacity="flat")
    assert flat.support() == (-math.inf, math.inf)
    assert TransferFunction([0, 1], [[1, 0, 0]] * 2, [0, 0]).support() is None


# ---------------------------------------------------------------- knots
def test_every_control_point_is_on_a_texel():
    tf = band()
    u, idx = piece_knots(tf, (-0.25, 1.25), 128)
    assert u[0] == -0.25 and u[-1] == 1.25
    np.testing.assert_array_equal(u[1:-1], tf.s)
    assert idx[0] == 0 and idx[-1] == 127
    assert np.array_equal(idx, np.round(idx))
    assert (np.diff(idx) >= PER_PIECE).all()


def test_too_many_pieces_fall_back_to_an_even_axis():
    n = MAX_KNOTS + 10
    tf = TransferFunction(np.linspace(0, 1, n), np.full((n, 3), 0.5), np.linspace(1, 2, n))
    assert piece_knots(tf, (0.0, 1.0), 256) is None
    table = tf.preintegrate(res_s=32, res_l=8, max_length=1.0, axis="pieces")
    assert table.axis == "support" and table.warp_size == 0
    assert piece_knots(band(), (0.0, 1.0), 6) is None          # 7 pieces, 5 intervals


def test_pieces_table_narrows_to_the_support_and_keeps_its_knots():
    tf = band()
    table = tf.preintegrate(res_s=64, res_l=16, max_length=0.1, s_range=(0.0, 1.0), axis="pieces")
    assert table.axis == "pieces"
    assert table.s_range == (tf.s[1], tf.s[6]) and table.clip == (tf.s[1], tf.s[6])
    # every control point inside the support is a texel of the axis
    for s in tf.s[1:7]:
        assert np.min(np.abs(table.s_axis - s)) < 1e-15
    w = table.warp_uniform()
    assert w.shape == (table.warp_size, 4) and table.warp_size >= len(table.knots[0]) + 1
    assert (np.diff(w[:, 0]) > 0).all()                        # padding keeps the search inside
    np.testing.assert_allclose(w[:len(table.knots[0]), 1], (0.5 + table.knots[1]) / 64)
    assert (w[len(table.knots[0]) - 1:, 2] == 0).all()
    even = tf.preintegrate(res_s=64, res_l=16, max_length=0.1, s_range=(0.0, 1.0))
    assert even.axis == "uniform" and even.clip is None and even.warp_size == 0


def test_clip_segment():
    table = band().preintegrate(res_s=32, res_l=8, max_length=1.0, axis="support")
    lo, hi = table.clip
    sf, sb, L = table.clip_segment([0.0, 1.0, 0.2, 0.5, 0.9, 0.5],
                                   [1.0, 0.0, 0.3, 0.5, 0.9, 0.502], [2.0, 2.0, 1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(sf[:2], [lo, hi])
    np.testing.assert_allclose(sb[:2], [hi, lo])
    np.testing.assert_allclose(L[:2], 2.0 * (hi - lo))
    assert L[2] == 0 and L[4] == 0                           # outside: nothing left
    assert (sf[3], sb[3], L[3]) == (0.5, 0.5, 1.0)           # constant, inside: all of it
    assert (sf[5], sb[5], L[5]) == (0.5, 0.502, 1.0)


# ---------------------------------------------------------------- accuracy
def _segments(rng, k, lo, hi, spread, max_length):
    sf = rng.uniform(lo, hi, k)
    sb = np.clip(sf + rng.normal(0, spread, k), 0.0, 1.0)
    L = max_length * np.exp(rng.uniform(math.log(1e-3), 0, k))
    return sf, sb, L


@pytest.mark.parametrize("axis", ["pieces", "support"])
def test_narrow_band_lookups_against_the_exact_integrator(axis):
    # Optical depths up to tau * max_length = 20 across the band; a colour step inside.
    tf = band(tau=200.0)
    table = tf.preintegrate(max_length=0.1, s_range=(0.0, 1.0), axis=axis)
    even = tf.preintegrate(max_length=0.1, s_range=(0.0, 1.0))
    rng = np.random.default_rng(11)
    for spread in (0.003, 0.03, 0.3):
        sf, sb, L = _segments(rng, 4000, 0.45, 0.55, spread, 0.1)
        want = tf.segment(sf, sb, L)
        d = (table.segment(sf, sb, L, tf) - want) * 255
        assert np.sqrt((d ** 2).mean()) < 0.1 and np.abs(d).max() < 2.0, spread
        bad = (even.segment(sf, sb, L, tf) - want) * 255
        assert np.sqrt((bad ** 2).mean()) > 1.0           # what the support axis removes


def test_log_scale_band_on_the_pieces_axis():
    tf = band(1e-2, 1e2, tau=100.0, scale="log")
    table = tf.preintegrate(max_length=0.1, s_range=(-2.0, 2.0), axis="pieces")
    assert table.axis == "pieces"
    for s in tf.s[1:7]:
        assert np.min(np.abs(table.s_axis - math.log10(s))) < 1e-12
    rng = np.random.default_rng(5)
    u = rng.uniform(-0.1, 0.1, 4000)
    sf, sb = 10.0 ** u, 10.0 ** (u + rng.normal(0, 0.05, 4000))
    L = 0.1 * np.exp(rng.uniform(math.log(1e-3), 0, 4000))
    d = (table.segment(sf, sb, L, tf) - tf.segment(sf, sb, L)) * 255
    assert np.sqrt((d ** 2).mean()) < 0.1 and np.abs(d).max() < 2.0


# ---------------------------------------------------------------- GL
def _log_grid(n=8):
    pts, tets = grid_tets(n)
    return TetMesh(pts, tets, fields={"f": 10.0 ** (4 * seismic_field(pts) - 2)})


@pytest.mark.gl
@pytest.mark.parametrize("perspective", [False, True])
def test_log_scale_band_renders_exactly(renderer, perspective):
    mesh = _log_grid()
    tf = band(1e-2, 10 ** 1.25, c=0.55, w=0.02, step=0.002, tau=60.0, scale="log")
    cam = Camera.orbit(mesh, 30, 20, perspective=perspective)
    ref = render_reference(mesh, "f", tf, cam, 48, 48)
    assert ref[..., 3].max() > 0.3
    r = renderer(48, 48, table_axis="pieces", integration="table")
    sc = r.scene(mesh, field="f", tf=tf)
    assert sc.table.axis == "pieces" and sc.table.clip is not None
    err = image_error(r.render(sc, cam).image, ref)
    assert err["rmse_255"] <= 0.1 and err["max_255"] <= 2.0, err


@pytest.mark.gl
def test_nan_points_stay_transparent_with_a_clipped_table(renderer):
    mesh = _log_grid()
    v = mesh.field("f").copy()
    v[::7] = np.nan
    tf = band(1e-2, 10 ** 1.25, c=0.55, w=0.02, step=0.002, tau=60.0, scale="log")
    cam = Camera.orbit(mesh, 30, 20)
    ref = render_reference(mesh, v, tf, cam, 32, 32)
    r = renderer(32, 32)
    err = image_error(r.render(r.scene(mesh, values=v, tf=tf), cam).image, ref)
    assert err["rmse_255"] <= 0.1 and err["max_255"] <= 2.0, err


def test_bad_table_axis_is_refused_before_any_context():
    from tetsprite.renderer.draw import Renderer
    with pytest.raises(ValueError, match="table_axis"):
        Renderer(8, 8, table_axis="warped")
