"""The field offset (renderer.buffers.field_offset): the scalars reach the GPU
as float32 less the middle of the field's range, and every uniform in field
units (control points, table axis and knots, clip range) less the same, so a
field far from zero keeps the resolution of its own span.  A pressure field
of 101325 +- 10 Pa is the case: float32 steps of 0.0078 Pa there, 2560 over
the range, against about 25 in the 1 %-wide band of the narrow transfer
function and 2.5 in its colour step.

Tolerance: the accuracy goal for narrow features, RMSE <= 0.1/255 and max <=
2/255 against the exact reference (tests/test_narrow_features.py's).
"""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.bench.speed_vs_error_narrow import narrow_scene, narrow_tf
from tetsprite.renderer import cull, pieces, programs
from tetsprite.renderer.buffers import field_offset, format_range
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error, save_png
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.view import Camera

RMSE, MAX = 0.1, 2.0
ATMOSPHERE = 101325.0


def test_the_offset_is_the_middle_on_a_linear_scale_and_0_on_a_log_one():
    assert field_offset(101315.0, 101335.0) == ATMOSPHERE
    assert field_offset(-3.0, 1.0, "linear") == -1.0
    assert field_offset(1e-6, 1e6, "log") == 0.0
    assert field_offset(5.0, 5.0) == 5.0
    for bad in ((np.nan, 1.0), (0.0, np.inf), (2.0, 1.0)):
        with pytest.raises(ValueError, match="finite"):
            field_offset(*bad)


def test_messages_tell_the_ends_of_a_narrow_range_apart():
    # what a warning or an error names: [1.01e+05, 1.01e+05] told nothing
    assert format_range(101315.0, 101335.0) == "[101315, 101335]"
    lo, hi = format_range(ATMOSPHERE + 0.001, ATMOSPHERE + 0.002)[1:-1].split(", ")
    assert float(lo) != float(hi) and float(lo) == pytest.approx(ATMOSPHERE + 0.001, abs=1e-4)
    assert format_range(0.0652, 0.5708) == "[0.0652, 0.571]"
    assert format_range(1e-6, 1e6) == "[1e-06, 1e+06]"
    assert format_range(5.0, 5.0, 4) == "[5, 5]"


def test_the_pieces_arrays_less_the_offset():
    s = ATMOSPHERE + np.array([-10.0, -0.2, 0.3, 10.0])
    tf = TransferFunction(s, np.random.default_rng(1).random((4, 3)), [0.0, 2.0, 3.0, 0.0])
    cap = pieces.capacity(tf)
    ps, pv, pm = pieces.uniform_arrays(tf, cap, offset=ATMOSPHERE)
    ps0, pv0, pm0 = pieces.uniform_arrays(tf, cap)
    k = len(s)
    # the bounds and the coordinates: (s - offset) rounded once, the open
    # ends left at +-1e30; values and slopes as without the offset
    np.testing.assert_array_equal(ps[1:k + 1, 0], (s - ATMOSPHERE).astype(np.float32))
    np.testing.assert_array_equal(ps[:k, 1], (s - ATMOSPHERE).astype(np.float32))
    np.testing.assert_array_equal(ps[1:k, 2], (s[:-1] - ATMOSPHERE).astype(np.float32))
    assert ps[0, 2] == ps[1, 2] and (ps[k:, 2] == ps[k - 1, 1]).all()     # held past the ends
    big = np.float32(1e30)
    assert ps[0, 0] == -big and ps[k, 1] == big and (ps[k + 1:, :2] == big).all()
    np.testing.assert_array_equal(pv, pv0)
    np.testing.assert_array_equal(pm, pm0)
    np.testing.assert_array_equal(ps[:, 3], ps0[:, 3])
    # the same arrays without the offset cannot tell 0.2 Pa steps from the
    # nearest float32 (0.0078 Pa) apart; with it they are exact to 1e-6 Pa
    assert np.abs(ps0[:k, 1].astype(np.float64) - s).max() > 1e-3
    assert np.abs(ps[:k, 1].astype(np.float64) + ATMOSPHERE - s).max() < 1e-6
    log = TransferFunction([1.0, 10.0], np.zeros((2, 3)), [1.0, 1.0], scale="log")
    with pytest.raises(ValueError, match="log scale"):
        pieces.uniform_arrays(log, pieces.capacity(log), offset=1.0)
    # the frame's uniforms refuse it before writing any (no program needed)
    with pytest.raises(ValueError, match="log scale"):
        programs.uniforms(None, None, None, log, offset=1.0)


def test_the_table_lookup_less_the_offset_reads_the_same_texels():
    # u_smap, u_clip and the knots: a value less the offset maps where the
    # value itself mapped (in float64; in float32 only the shifted one keeps it)
    s = ATMOSPHERE + np.array([-10.0, -0.05, -0.02, 0.01, 0.03, 10.0])
    tf = TransferFunction(s, np.random.default_rng(2).random((6, 3)), [0.0, 0.0, 4.0, 9.0, 0.0, 0.0])
    table = tf.preintegrate(res_s=64, res_l=16, max_length=0.1, s_range=(s[0], s[-1]),
                            axis="pieces")
    assert table.clip is not None and table.warp_size > 0
    x = np.linspace(s[1], s[4], 101)
    plain, moved = programs._table_values(table, tf), programs._table_values(table, tf, ATMOSPHERE)
    a0, y0 = plain["u_smap"]
    a1, y1 = moved["u_smap"]
    assert a1 == a0
    np.testing.assert_allclose((x - ATMOSPHERE) * a1 + y1, x * a0 + y0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved["u_clip"], np.array(table.clip) - ATMOSPHERE, rtol=0, atol=1e-9)
    assert programs._clip(None, ATMOSPHERE) == (-1e30, 1e30)
    assert programs._clip((-np.inf, 5.0), ATMOSPHERE) == (-1e30, 5.0 - ATMOSPHERE)
    w0, w1 = table.warp_uniform(), table.warp_uniform(ATMOSPHERE)
    k = len(table.knots[0])
    np.testing.assert_array_equal(w1[:, 1:], w0[:, 1:])
    np.testing.assert_array_equal(w1[:k, 0], (table.knots[0] - ATMOSPHERE).astype(np.float32))
    assert (np.diff(w1[:, 0]) > 0).all()                       # the padding still increases
    # rounded as the shader reads them: the plain knots 0.0078 Pa apart at
    # best, the shifted ones within 1e-6 Pa of the control points
    assert np.abs(w0[:k, 0].astype(np.float64) - table.knots[0]).max() > 1e-3
    assert np.abs(w1[:k, 0].astype(np.float64) + ATMOSPHERE - table.knots[0]).max() < 1e-6


def test_the_culling_mask_adds_the_offset_back_in_float64():
    # cells inside a band 0.004 Pa wide at 101325.002 Pa: unshifted float32
    # rounds them all to 101325.0, outside the band; shifted, they keep it
    tf = TransferFunction(ATMOSPHERE + np.array([-10.0, 0.0, 0.001, 0.003, 0.004, 10.0]),
                          np.ones((6, 3)), [0.0, 0.0, 5.0, 5.0, 0.0, 0.0])
    v = ATMOSPHERE + np.array([0.0015, 0.002, 0.0025, 5.0])
    offset = field_offset(v.min(), v.max())
    v32 = (v - offset).astype(np.float32)
    np.testing.assert_array_equal(cull.visible_mask(v32, v32, tf, offset), [True, True, True, False])
    plain = v.astype(np.float32)
    assert not cull.visible_mask(plain, plain, tf)[:3].any()


def _pressure_mesh():
    pts, tets = sorter.grid_tets(12)
    f = sorter.samples.seismic_field(pts)
    lo, hi = float(f.min()), float(f.max())
    p = ATMOSPHERE + 20.0 * ((f - lo) / (hi - lo) - 0.5)        # 101315 .. 101335 Pa
    u = (f - lo) / (hi - lo)
    return sorter.TetMesh(pts, tets, fields={"p": p, "f": u, "q": 10.0 ** (4 * u)})


def _band_on(q):
    """A linear function with a band at a tenth of the field q's range (1 .. 10^4)."""
    return TransferFunction.from_colormap("inferno", (float(q.min()), float(q.max())),
                                          tau_max=40.0, opacity="band", band_center=0.1,
                                          band_width=0.05)


def _check(img, ref, tmp_path, tag):
    assert ref[..., 3].max() > 0.3, "the view must show something"
    err = image_error(img, ref)
    if not (err["rmse_255"] <= RMSE and err["max_255"] <= MAX):
        save_png(img, tmp_path / f"{tag}_ours.png")
        save_png(ref, tmp_path / f"{tag}_reference.png")
    assert err["rmse_255"] <= RMSE, (tag, err)
    assert err["max_255"] <= MAX, (tag, err)
    return err


@pytest.mark.gl
@pytest.mark.parametrize("integration", ["table", "pieces"])
@pytest.mark.parametrize("perspective", [False, True])
def test_a_narrow_band_of_a_pressure_field(renderer, integration, perspective, tmp_path):
    # the narrow-band function of the speed-vs-error report on 101325 +- 10
    # Pa: within the accuracy goal, as the same scene on the field in [0, 1]
    mesh = _pressure_mesh()
    cam = Camera.orbit(mesh, 30, 20, perspective=perspective)
    r = renderer(96, 96, integration=integration)
    for field in ("p", "f"):
        tf = narrow_tf(mesh, field=field)
        ref = render_reference(mesh, field, tf, cam, 96, 96)
        lo, hi = (float(g(mesh.field(field))) for g in (np.min, np.max))
        # the per-cell record of the paper's layout carries the same values
        for layout in ("compact", "paper") if field == "p" else ("compact",):
            sc = r.scene(mesh, field=field, tf=tf, layout=layout)
            assert sc.field_offset == pytest.approx(0.5 * (lo + hi), rel=1e-15)
            img = r.render(sc, cam).image
            sc.release()
            _check(img, ref, tmp_path, f"{field}_{layout}")


@pytest.mark.gl
@pytest.mark.parametrize("integration", ["table", "pieces"])
def test_without_the_offset_the_pressure_field_is_far_off(renderer, integration):
    # the control: the same scene with the field uploaded as it is (the
    # behaviour before) misses the goal by far, float32's 0.0078 Pa steps
    mesh = _pressure_mesh()
    cam = Camera.orbit(mesh, 30, 20)
    tf = narrow_tf(mesh, field="p")
    r = renderer(96, 96, integration=integration)
    r.field_offsets = False
    try:
        sc = r.scene(mesh, field="p", tf=tf)
        assert sc.field_offset == 0.0
        img = r.render(sc, cam).image
        sc.release()
    finally:
        r.field_offsets = True
    err = image_error(img, render_reference(mesh, "p", tf, cam, 96, 96))
    assert err["max_255"] > 8 * MAX and err["rmse_255"] > 3 * RMSE, err


@pytest.mark.gl
def test_a_field_with_missing_values_takes_the_middle_of_the_rest(renderer):
    mesh = _pressure_mesh()
    p = mesh.field("p").copy()
    p[np.argmax(p)] = np.nan                    # the largest value missing
    r = renderer(48, 48)
    sc = r.scene(mesh, values=p, tf=narrow_tf(mesh, field="p"))
    assert sc.field_offset == pytest.approx(0.5 * (np.nanmin(p) + np.nanmax(p)), rel=1e-15)
    sc.release()


@pytest.mark.gl
@pytest.mark.parametrize("integration,layout", [("pieces", "compact"), ("table", "compact"),
                                                ("table", "paper")])
def test_a_log_scale_takes_the_field_as_it_is(renderer, integration, layout, tmp_path):
    # a scene moved from a linear function to a log one uploads the field
    # (1 .. 10^4) again without the offset, and back; each image as a fresh
    # scene's, within the goal
    mesh = _pressure_mesh()
    cam = Camera.orbit(mesh, 30, 20)
    q = mesh.field("q")
    lin = _band_on(q)
    log = TransferFunction.from_colormap("viridis", (float(q.min()), float(q.max())),
                                         tau_max=4.0, scale="log", opacity="band",
                                         band_center=0.5, band_width=0.1)
    r = renderer(96, 96, integration=integration)
    sc = r.scene(mesh, field="q", tf=lin, layout=layout)
    middle = sc.field_offset
    assert middle == pytest.approx(0.5 * (q.min() + q.max()), rel=1e-15) and middle > 4000
    for tf, offset in ((log, 0.0), (lin, middle)):
        sc.set_tf(tf)
        assert sc.field_offset == offset
        img = r.render(sc, cam).image
        fresh = r.scene(mesh, field="q", tf=tf, layout=layout)
        np.testing.assert_array_equal(img, r.render(fresh, cam).image)
        fresh.release()
        _check(img, render_reference(mesh, "q", tf, cam, 96, 96), tmp_path, tf.scale)
    sc.release()


@pytest.mark.gl
def test_a_refused_function_leaves_the_field_as_it_was(renderer):
    # set_tf with a log function that does not fit the pieces: refused,
    # and the scalars, their offset and the image stay the linear scene's
    mesh = _pressure_mesh()
    cam = Camera.orbit(mesh, 30, 20)
    q = mesh.field("q")
    lin = _band_on(q)
    n = pieces.MAX_POINTS + 1
    big = TransferFunction(np.geomspace(q.min(), q.max(), n), np.full((n, 3), 0.5),
                           np.ones(n), scale="log")
    r = renderer(48, 48, integration="pieces")
    sc = r.scene(mesh, field="q", tf=lin)
    before, offset = r.render(sc, cam).image, sc.field_offset
    with pytest.raises(pieces.TooManyControlPointsError):
        sc.set_tf(big)
    assert sc.field_offset == offset and sc.tf is lin
    np.testing.assert_array_equal(r.render(sc, cam).image, before)
    sc.release()


def test_the_benchmark_scene_is_a_pressure_field():
    mesh, field, tf, cam, w, h, desc = narrow_scene("pressure-ball-ortho")
    p = mesh.field(field)
    assert field == "p" and 101314 < p.min() < p.max() < 101336 and "101325" in desc
    assert p.min() <= tf.s[0] and tf.s[-1] <= p.max() and (w, h) == (96, 96)
