"""The table's automatic number of length layers (``length_axis="auto"``, the
renderer's default): more than ``res_l`` layers, up to twice as many, where
the layers asked for interpolate the opacity along the length by more than
the tolerance, ``res_l`` where they do not, ``res_l`` for an explicit axis;
judged against the error estimate, the tables' own lookups and the exact
reference renderer."""

import logging

import numpy as np
import pytest

from tetsprite.testing import band_grid, narrow_step_grid, narrow_step_scene
from tetsprite.renderer.image import image_error
from tetsprite.renderer.length_axis import (LAYER_TOLERANCE, auto_layers, layer_candidates,
                                            length_axis_errors)
from tetsprite.renderer.preintegration import auto_min_length
from tetsprite.renderer.transfer import TransferFunction


def flat(tau):
    """One colour, constant extinction ``tau``: the table's length axis alone."""
    return TransferFunction([0.0, 1.0], [[0.9, 0.5, 0.2]] * 2, [tau, tau])


def _rule(depth, max_length=0.4, res_l=64, **kw):
    tf = flat(depth / max_length)
    lmin = auto_min_length(tf, max_length)
    return tf, lmin, auto_layers(tf.tau_max, max_length, res_l, lmin, **kw)


def test_candidates_run_from_res_l_to_twice_it_within_the_limit():
    assert layer_candidates(64) == [64, 80, 96, 112, 128]
    assert layer_candidates(64, max_layers=100) == [64, 80, 96]
    assert layer_candidates(64, max_layers=2048) == [64, 80, 96, 112, 128]
    assert layer_candidates(64, max_layers=32) == [64]       # never fewer than asked
    assert layer_candidates(3) == [3, 4, 5, 6]


@pytest.mark.parametrize("depth", [25.0, 80.0, 400.0])
def test_more_layers_where_the_layers_asked_for_are_not_enough(depth):
    # a large optical depth: a 1000:1 log axis, whose 64 layers interpolate
    # the opacity by about 0.12/255
    max_length = 0.4
    tf, lmin, (axis, n, err, between) = _rule(depth, max_length)
    assert axis == "log"
    assert length_axis_errors(tf.tau_max, max_length, 64, lmin, part="layers")["log"] \
        > LAYER_TOLERANCE
    assert n in layer_candidates(64) and n > 64
    assert between <= LAYER_TOLERANCE
    assert between == length_axis_errors(tf.tau_max, max_length, n, lmin, part="layers")["log"]
    assert err == length_axis_errors(tf.tau_max, max_length, n, lmin)
    for fewer in layer_candidates(64):              # the fewest that are enough
        if fewer < n:
            assert length_axis_errors(tf.tau_max, max_length, fewer, lmin,
                                      part="layers")["log"] > LAYER_TOLERANCE


@pytest.mark.parametrize("depth", [0.05, 0.45, 1.7])
def test_res_l_where_it_is_enough(depth):
    tf, lmin, (axis, n, err, between) = _rule(depth)
    assert (axis, n) == ("linear", 64)
    assert between <= LAYER_TOLERANCE


def test_no_extinction_keeps_res_l():
    assert auto_layers(0.0, 1.0, 64, 0.01)[:2] == ("linear", 64)


def test_the_most_layers_where_none_is_enough_and_the_limit_holds():
    tf, lmin, (axis, n, _, between) = _rule(80.0, tolerance=1e-9)
    assert (axis, n) == ("log", 128) and between > 1e-9
    tf, lmin, (axis, n, _, between) = _rule(80.0, max_layers=100)
    assert (axis, n) == ("log", 96)
    assert between > LAYER_TOLERANCE                 # 96 layers are not enough, 100 is the limit
    assert _rule(80.0, max_layers=50)[2][1] == 64


def test_below_the_log_axis_the_estimate_adds_nothing_to_between_layers():
    # below min_length the first layer is carried down with its mean
    # extinction, exact for the estimate's constant extinctions: the whole
    # axis' error is the error between its layers, and more layers lower it
    max_length = 0.4
    tf = flat(80.0 / max_length)
    lmin = auto_min_length(tf, max_length)
    every = [length_axis_errors(tf.tau_max, max_length, n, lmin)["log"] for n in (64, 128)]
    between = [length_axis_errors(tf.tau_max, max_length, n, lmin, part="layers")["log"]
               for n in (64, 128)]
    assert every == pytest.approx(between, rel=1e-6)
    assert between[1] < 0.5 * between[0]
    with pytest.raises(ValueError, match="part must be"):
        length_axis_errors(1.0, 1.0, 8, 0.01, part="below")


@pytest.mark.parametrize("n", [64, 128])
def test_the_layers_estimate_bounds_what_a_table_does_between_its_layers(n):
    tau, max_length = 200.0, 0.4
    tf = flat(tau)
    lmin = auto_min_length(tf, max_length)
    est = length_axis_errors(tau, max_length, n, lmin, part="layers")["log"]
    t = tf.preintegrate(res_s=8, res_l=n, max_length=max_length, length_axis="log",
                        min_length=lmin)
    L = np.geomspace(lmin, max_length, 8001)
    actual = float(np.abs(t.lookup(0.5, 0.5, L)[..., 3] - (1 - np.exp(-tau * L))).max())
    assert 0.5 * est <= actual <= est * 1.02 + 1e-6, (actual, est)


@pytest.mark.gl
@pytest.mark.parametrize("perspective", [False, True])
def test_default_renderer_takes_more_layers_and_matches_the_reference(renderer, perspective):
    mesh, tf, cam, ref = narrow_step_scene(perspective, 48)
    assert ref[..., 3].max() > 0.3
    r = renderer(48, 48, integration="table")     # the table's layers, not the pieces
    assert r.length_axis == "auto" and r.table_res[1] == 64
    sc = r.scene(mesh, field="f", tf=tf)
    t = sc.table
    n = t.rgba.shape[0]
    assert t.length_axis == "log" and 64 < n <= 128
    res_s = t.rgba.shape[1]
    assert f"{res_s}x{res_s}x{n}" in repr(t)
    lmin = auto_min_length(tf, sc.max_length)
    assert length_axis_errors(tf.tau_max, sc.max_length, n, lmin,
                              part="layers")["log"] <= LAYER_TOLERANCE
    err = image_error(r.render(sc, cam).image, ref)
    assert err["rmse_255"] <= 0.1 and err["max_255"] <= 2.0, err
    # an explicit axis keeps the layers asked for, and is no more accurate
    fixed = renderer(48, 48, length_axis="log", integration="table")
    sf = fixed.scene(mesh, field="f", tf=tf)
    assert sf.table.rgba.shape[0] == 64 and sf.table.length_axis == "log"
    err64 = image_error(fixed.render(sf, cam).image, ref)
    assert err["rmse_255"] <= err64["rmse_255"], (err, err64)
    linear = renderer(48, 48, length_axis="linear", integration="table")
    assert linear.scene(mesh, field="f", tf=tf).table.rgba.shape[0] == 64


@pytest.mark.gl
def test_the_layers_taken_are_logged(renderer, caplog):
    mesh, tf = narrow_step_grid()
    r = renderer(17, 17, integration="table")    # its own renderer (a table not cached); the
    # table asked for: under "auto" this narrow function takes the pieces
    with caplog.at_level(logging.INFO, logger="tetsprite.renderer.tables"):
        sc = r.scene(mesh, field="f", tf=tf)
    n = sc.table.rgba.shape[0]
    assert n > 64
    assert f"length axis auto -> log, {n} layers (64 asked for" in caplog.text


@pytest.mark.gl
def test_default_renderer_keeps_res_l_for_a_thin_medium(renderer):
    mesh, tf = band_grid(3.0)
    sc = renderer(40, 40).scene(mesh, field="f", tf=tf)
    assert sc.table.length_axis == "linear" and sc.table.rgba.shape[0] == 64
