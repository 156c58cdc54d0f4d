"""The table's automatic scalar axis (``table_axis="auto"``, the default):
an even axis over the support of up to twice the texels asked for where
that smears the transfer function by at most 2/255, knots on the control
points only where even that smears, and the log length axis'
shortest length from the largest optical depth; judged against the exact
segment integrator and the exact reference renderer."""

import math

import numpy as np
import pytest

from tetsprite import Camera
from tetsprite.renderer.exact import render_reference
from tetsprite.testing import band_grid, narrow_step_scene
from tetsprite.renderer.image import image_error
from tetsprite.renderer.preintegration import (AUTO_SMEAR, LINEAR_DEPTH, auto_axis,
                                               auto_min_length, auto_resolution, table_smearing)
from tetsprite.renderer.transfer import TransferFunction


def wide(tau=20.0):
    """viridis with a 6 %-wide opaque band: gentle bends only."""
    return TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=tau, opacity="band",
                                          band_center=0.4, band_width=0.06)


def narrow(tau=200.0):
    """A 1 %-wide band holding a 0.1 %-wide colour step."""
    c, w, h = 0.5, 0.01, 0.001
    x = np.array([0.0, c - w / 2, c - w / 4, c - h / 2, c + h / 2, c + w / 4, c + w / 2, 1.0])
    warm, cold = (1.0, 0.45, 0.05), (0.1, 0.45, 1.0)
    rgb = [(0.3, 0.0, 0.3), warm, warm, warm, cold, cold, cold, (1.0, 1.0, 0.0)]
    return TransferFunction(x, rgb, tau * np.array([0, 0, 1, 1, 1, 1, 0, 0.0]))


def test_auto_keeps_the_even_axis_for_gentle_bends_and_knots_for_a_sharp_step():
    assert auto_axis(wide(), (0.0, 1.0), 128) == "support"
    assert auto_axis(narrow(), (0.0, 1.0), 128) == "pieces"
    # what the rule reads: the even support axis' departure from the function
    sup = narrow().support()
    assert table_smearing(narrow(), sup, 128)[0] > AUTO_SMEAR
    assert table_smearing(wide(), wide().support(), 128)[0] <= AUTO_SMEAR
    # enough even texels resolve the step as well: no knots needed
    assert auto_axis(narrow(), (0.0, 1.0), 512) == "support"
    # no extinction anywhere: nothing to place knots on
    clear = TransferFunction([0, 1], [[1, 0, 0]] * 2, [0, 0])
    assert auto_axis(clear, (0.0, 1.0), 128) == "support"


def test_auto_resolution_takes_the_fewest_even_texels_that_resolve_the_function():
    tf = narrow()
    sup = tf.support()
    axis, n = auto_resolution(tf, (0.0, 1.0), 128)
    assert axis == "support" and 128 < n <= 256
    assert table_smearing(tf, sup, n)[0] <= AUTO_SMEAR
    for fewer in range(128, n, 32):              # every coarser candidate smears
        assert table_smearing(tf, sup, fewer)[0] > AUTO_SMEAR
    # gentle bends: the resolution asked for
    assert auto_resolution(wide(), (0.0, 1.0), 128) == ("support", 128)
    # even twice the texels smear the step: knots at the resolution asked for
    assert all(table_smearing(tf, sup, m)[0] > AUTO_SMEAR for m in range(48, 97, 12))
    assert auto_resolution(tf, (0.0, 1.0), 48) == ("pieces", 48)
    # the finer even axis must fit the limit it is given
    assert auto_resolution(tf, (0.0, 1.0), 128, max_res=n - 1) == ("pieces", 128)
    clear = TransferFunction([0, 1], [[1, 0, 0]] * 2, [0, 0])
    assert auto_resolution(clear, (0.0, 1.0), 128) == ("support", 128)


def test_auto_tables_report_the_axis_they_took():
    a = wide().preintegrate(res_s=128, res_l=8, max_length=0.1, axis="auto")
    b = narrow().preintegrate(res_s=128, res_l=8, max_length=0.1, axis="auto")
    assert (a.axis, a.warp_size) == ("support", 0) and a.clip is not None
    assert b.axis == "pieces" and b.warp_size > 0
    # fewer texels smear the gentle bends too: knots
    assert wide().preintegrate(res_s=48, res_l=8, max_length=0.1, axis="auto").axis == "pieces"


def test_auto_min_length_follows_the_optical_depth():
    # small optical depth: the shortest tenth of a percent is not needed
    assert auto_min_length(wide(tau=1.0), 0.5) == pytest.approx(0.5 / 100)
    # large: as short as the default axis
    assert auto_min_length(wide(tau=1e4), 0.5) == pytest.approx(0.5 / 1000)
    # between: where tau_max * L = LINEAR_DEPTH
    assert auto_min_length(wide(tau=10.0), 0.5) == pytest.approx(LINEAR_DEPTH / 10.0)
    assert auto_min_length(TransferFunction([0, 1], [[1, 0, 0]] * 2, [0, 0]), 0.5) \
        == pytest.approx(0.5 / 100)
    t = wide(tau=10.0).preintegrate(res_s=32, res_l=16, max_length=0.5, axis="auto")
    assert t.min_length == pytest.approx(LINEAR_DEPTH / 10.0)
    # an explicit min_length or a linear length axis is left alone
    t = wide(tau=10.0).preintegrate(res_s=32, res_l=16, max_length=0.5, axis="auto",
                                    min_length=1e-4)
    assert t.min_length == 1e-4


def _segments(tf, table, k, max_length, seed=3):
    rng = np.random.default_rng(seed)
    lo, hi = table.s_range
    sf = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), k)
    sb = sf + rng.normal(0, (hi - lo) * rng.choice([0.01, 0.1, 1.0], k), k)
    L = max_length * np.exp(rng.uniform(math.log(1e-4), 0, k))
    return sf, sb, L


def _error(tf, table, max_length):
    sf, sb, L = _segments(tf, table, 20000, max_length)
    d = (table.segment(sf, sb, L, tf) - tf.segment(sf, sb, L)) * 255
    return float(np.sqrt((d ** 2).mean())), float(np.abs(d).max())


@pytest.mark.parametrize("tf, max_length", [(wide(tau=20.0), 0.03), (wide(tau=20.0), 0.5),
                                            (narrow(), 0.06)])
def test_auto_lookups_are_as_accurate_as_the_knot_axis(tf, max_length):
    auto = tf.preintegrate(max_length=max_length, axis="auto")
    knots = tf.preintegrate(max_length=max_length, axis="pieces")
    ea, ek = _error(tf, auto, max_length), _error(tf, knots, max_length)
    # RMSE no worse than the knots', the worst segment within 1/4 of 1/255 of theirs
    assert ea[0] <= 1.1 * ek[0] + 1e-3 and ea[1] <= ek[1] + 0.25, (ea, ek)
    assert ea[0] < 0.1, ea


def test_a_shorter_log_range_is_more_accurate_at_small_optical_depth():
    tf, L = wide(tau=20.0), 0.03                     # tau_max * max_length = 0.6
    auto = tf.preintegrate(max_length=L, axis="auto")
    even = tf.preintegrate(max_length=L, axis="support")   # min_length = max_length / 1000
    assert auto.axis == "support" and auto.min_length > even.min_length
    assert _error(tf, auto, L)[0] < 0.75 * _error(tf, even, L)[0]


@pytest.mark.gl
@pytest.mark.parametrize("perspective", [False, True])
def test_default_renderer_takes_auto_and_renders_a_wide_band_exactly(renderer, perspective):
    mesh, tf = band_grid(12.0)
    cam = Camera.orbit(mesh, 30, 20, perspective=perspective)
    ref = render_reference(mesh, "f", tf, cam, 40, 40)
    assert ref[..., 3].max() > 0.2
    r = renderer(40, 40, integration="table")        # the table's own axis
    assert r.tables.table_axis == "auto"
    sc = r.scene(mesh, field="f", tf=tf)
    assert sc.table.axis == "support" and sc.table.warp_size == 0
    err = image_error(r.render(sc, cam).image, ref)
    assert err["rmse_255"] <= 0.1 and err["max_255"] <= 2.0, err


@pytest.mark.gl
@pytest.mark.parametrize("perspective", [False, True])
def test_default_renderer_takes_a_finer_even_axis_for_a_sharp_step(renderer, perspective):
    mesh, tf, cam, ref = narrow_step_scene(perspective, 48)
    assert ref[..., 3].max() > 0.3
    # the length axis "auto" takes here (log), given explicitly so that it
    # keeps the 64 layers asked for (auto would take more: test_table_layers.py)
    r = renderer(48, 48, length_axis="log", integration="table")
    assert r.tables.table_axis == "auto"
    sc = r.scene(mesh, field="f", tf=tf)
    n = sc.table.rgba.shape[1]
    assert sc.table.axis == "support" and sc.table.warp_size == 0 and 128 < n <= 256
    assert sc.table.rgba.shape[0] == 64                   # the length axis as asked
    assert table_smearing(tf, sc.table.s_range, n)[0] <= AUTO_SMEAR
    err = image_error(r.render(sc, cam).image, ref)
    assert err["rmse_255"] <= 0.1 and err["max_255"] <= 2.0, err
    # an explicit axis keeps the resolution asked for
    even = renderer(48, 48, table_axis="support", length_axis="log", integration="table")
    assert even.scene(mesh, field="f", tf=tf).table.rgba.shape[1] == 128
