"""The table's automatic length axis (``length_axis="auto"``, the renderer's
default): linear where the opacity along the length is nearly straight
(small ``tau_max * max_length``), log where it bends within the first linear
step; judged against the tables' own lookups, the exact segment integrator
and the exact reference renderer."""

import logging

import numpy as np
import pytest

from tetsprite import Camera
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.length_axis import auto_length_axis, length_axis_errors
from tetsprite.renderer.preintegration import auto_min_length
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field


def band(tau):
    """viridis with a 20 %-wide opaque band over [0, 1]."""
    return TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=tau, opacity="band",
                                          band_center=0.5, band_width=0.2)


def flat(tau):
    """One colour, constant extinction ``tau``: the table's length axis alone."""
    return TransferFunction([0.0, 1.0], [[0.9, 0.5, 0.2]] * 2, [tau, tau])


def _errors(tau, max_length=1.0, res_l=64):
    tf = flat(tau)
    return length_axis_errors(tf.tau_max, max_length, res_l, auto_min_length(tf, max_length))


@pytest.mark.parametrize("depth, want", [(0.05, "linear"), (0.45, "linear"), (1.0, "linear"),
                                         (6.0, "log"), (25.0, "log"), (80.0, "log")])
def test_auto_takes_the_axis_with_the_smaller_error(depth, want):
    # depth = tau_max * max_length: thin media are nearly linear in the length
    max_length = 0.03
    tf = flat(depth / max_length)
    lmin = auto_min_length(tf, max_length)
    err = length_axis_errors(tf.tau_max, max_length, 64, lmin)
    got = auto_length_axis(tf.tau_max, max_length, 64, lmin)
    assert got == want, (depth, err)
    other = "log" if got == "linear" else "linear"
    assert err[got] <= err[other]


def test_no_extinction_is_a_tie_and_takes_the_cheaper_linear_axis():
    assert length_axis_errors(0.0, 1.0, 64, 0.01) == {"linear": 0.0, "log": 0.0}
    assert auto_length_axis(0.0, 1.0, 64, 0.01) == "linear"


@pytest.mark.parametrize("tau", [0.45, 3.0, 30.0])
def test_the_estimate_is_what_the_tables_do_along_their_length(tau):
    # For a constant extinction the table's error along the length is the
    # estimate's curve at d = tau_max: the estimate bounds it and is not far
    # above it (it also probes smaller extinctions).
    tf, max_length = flat(tau), 1.0
    est = _errors(tau, max_length)
    L = np.linspace(0.0, max_length, 4001)
    for axis in ("linear", "log"):
        t = tf.preintegrate(res_s=8, res_l=64, max_length=max_length, length_axis=axis,
                            min_length=auto_min_length(tf, max_length) if axis == "log" else None)
        got = t.lookup(0.5, 0.5, L)[..., 3]
        actual = float(np.abs(got - (1 - np.exp(-tau * L))).max())
        assert actual <= est[axis] * 1.02 + 1e-6, (axis, actual, est)
        assert actual >= 0.5 * est[axis], (axis, actual, est)


def test_preintegrate_resolves_auto_and_keeps_an_explicit_axis():
    thin, thick = band(1.0), band(300.0)
    assert thin.preintegrate(res_s=16, res_l=16, max_length=0.1, length_axis="auto",
                             axis="auto").length_axis == "linear"
    t = thick.preintegrate(res_s=16, res_l=16, max_length=0.1, length_axis="auto", axis="auto")
    assert t.length_axis == "log" and t.min_length == pytest.approx(auto_min_length(thick, 0.1))
    assert "length_axis='log'" in repr(t)
    # an explicit axis is never overridden
    for tf in (thin, thick):
        for axis in ("log", "linear"):
            assert tf.preintegrate(res_s=16, res_l=16, max_length=0.1, length_axis=axis,
                                   axis="auto").length_axis == axis
    with pytest.raises(ValueError, match="length_axis"):
        thin.preintegrate(max_length=0.1, length_axis="sqrt")


def _segments(k, max_length, seed=5):
    rng = np.random.default_rng(seed)
    sf = rng.uniform(0.3, 0.7, k)
    sb = sf + rng.normal(0, 0.05, k)
    return sf, sb, max_length * rng.uniform(0, 1, k) ** 2


@pytest.mark.parametrize("tau, max_length", [(15.0, 0.03), (400.0, 0.06)])
def test_auto_lookups_are_no_worse_than_the_other_axis(tau, max_length):
    tf = band(tau)
    sf, sb, L = _segments(20000, max_length)
    exact = tf.segment(sf, sb, L)
    err = {}
    for axis in ("auto", "log", "linear"):
        t = tf.preintegrate(max_length=max_length, length_axis=axis, axis="auto")
        d = (t.segment(sf, sb, L, tf) - exact) * 255
        err[axis] = (t.length_axis, float(np.sqrt((d ** 2).mean())), float(np.abs(d).max()))
    took = err["auto"][0]
    assert err["auto"][1:] == err[took][1:]
    other = "log" if took == "linear" else "linear"
    # RMSE no worse; the worst segment (set by the scalar axes, which both
    # share) within 1/100 of 1/255 of the other's
    assert err["auto"][1] <= err[other][1] and err["auto"][2] <= err[other][2] + 0.01, err
    assert err["auto"][1] < 0.1, err


def _grid_scene(tau, perspective=False):
    pts, tets = grid_tets(8)
    mesh = TetMesh(pts, tets, fields={"f": seismic_field(pts)})
    v = mesh.field("f")
    tf = TransferFunction.from_colormap("viridis", (float(v.min()), float(v.max())),
                                        tau_max=tau, opacity="band", band_center=0.5,
                                        band_width=0.2)
    return mesh, tf, Camera.orbit(mesh, 30, 20, perspective=perspective)


@pytest.mark.gl
@pytest.mark.parametrize("tau, want", [(3.0, "linear"), (400.0, "log")])
def test_default_renderer_picks_from_the_scene_and_matches_the_reference(renderer, caplog, tau,
                                                                         want):
    mesh, tf, cam = _grid_scene(tau)
    ref = render_reference(mesh, "f", tf, cam, 40, 40)
    assert ref[..., 3].max() > 0.05
    errs = {}
    for axis in ("auto", "log", "linear"):
        r = renderer(40, 40, length_axis=axis, integration="table")   # the table's axes
        with caplog.at_level(logging.INFO, logger="tetsprite.renderer.tables"):
            sc = r.scene(mesh, field="f", tf=tf)
        if axis == "auto":
            assert r.length_axis == "auto"
            assert sc.table.length_axis == want
            assert f"length axis auto -> {want}" in caplog.text
        else:
            assert sc.table.length_axis == axis       # never overridden
        errs[axis] = image_error(r.render(sc, cam).image, ref)
    auto, other = errs["auto"], errs["log" if want == "linear" else "linear"]
    assert auto["rmse_255"] <= 0.1 and auto["max_255"] <= 2.0, errs
    assert auto["rmse_255"] <= other["rmse_255"] * 1.05 + 1e-4, errs


def test_unknown_length_axis_is_refused_before_any_context():
    from tetsprite.renderer.draw import Renderer
    with pytest.raises(ValueError, match=r"length_axis must be one of \('auto', 'log', 'linear'\)"):
        Renderer(8, 8, length_axis="sqrt")


def test_below_the_shortest_length_the_opacity_is_exact():
    # the shortest entry carried down with its mean extinction: for a flat
    # function the lookup is exact whatever the optical depth there, where
    # the linear scaling it replaced was off by up to 0.07 at depth 2
    from tetsprite.renderer.length_axis import POWER_ALPHA, shorter_than_shortest
    for tau in (0.5, 200.0, 2000.0):
        tf = flat(tau)
        t = tf.preintegrate(res_s=8, res_l=16, max_length=1.0, length_axis="log", min_length=1e-3)
        L = np.geomspace(1e-7, 1e-3, 60)
        got = t.lookup(0.5, 0.5, L)
        want = tf.segment(np.full(60, 0.5), np.full(60, 0.5), L)
        np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-7)
    # the factor: 0 at no length, 1 at the shortest; the linear limit for a
    # faint entry; an opaque entry stays opaque down to any length above 0
    np.testing.assert_allclose(shorter_than_shortest([0.5, 0.5, 1e-4], [0.0, 1.0, 0.3]),
                               [0.0, 1.0, 0.3])
    # a stored 1 is at least optical depth 16.6 (float32's step below 1)
    assert shorter_than_shortest(1.0, 0.1) == pytest.approx(1 - 2.0 ** (-2.4))
    a, f = 0.8, 0.25
    assert shorter_than_shortest(a, f) * a == pytest.approx(1 - (1 - a) ** f)
    assert shorter_than_shortest(POWER_ALPHA / 2, f) == f
