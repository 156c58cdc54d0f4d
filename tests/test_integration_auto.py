"""Renderer(integration="auto"), the default: the per-fragment pieces where
they draw about as fast as the table (a function on a linear scale without
quadrature whose control points the scene's segments seldom cross), else
the table where its lookup, probed on segments of the scene's visible
cells, is close to the exact integral (the mean of the largest 1 % of its
errors within 0.125/255), the pieces where it is not.

Judged against the exact reference (renderer.render_reference): a Delaunay
ball under a narrow band of optical depth ~100 across whose colour ramps
with its extinction (the quadrature's case; the table is off by several
/255 there), the narrow-band scene of the speed-vs-error report (constant
colours on the ramps: the pieces for speed, the same frame as
``integration="pieces"``; with the colour ramped, the table is kept), a
function with too many control points for the pieces, and a change of
function on one scene.
"""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.bench.speed_vs_error_narrow import ball_mesh, narrow_tf, ramped_colour
from tetsprite.renderer import integration_choice as ic
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.pieces import MAX_POINTS, TooManyControlPointsError, needs_quadrature
from tetsprite.renderer.table_probe import TableTooLargeError
from tetsprite.renderer.preintegration import preintegrate
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.view import Camera

# the accuracy goal for narrow features (tests/test_narrow_features.py)
RMSE, MAX = 0.1, 2.0


def _grid(n=4):
    pts, tets = sorter.grid_tets(n)
    return sorter.TetMesh(pts, tets, fields={"f": sorter.samples.seismic_field(pts)})


def _resampled(tf, n):
    """``tf`` as ``n`` control points (the same piecewise-linear function where
    the points include the old ones' span: linear interpolation at n points)."""
    s = np.linspace(tf.s[0], tf.s[-1], n)
    s = np.union1d(s, tf.s)
    rgb = np.column_stack([np.interp(s, tf.s, tf.rgb[:, c]) for c in range(3)])
    return TransferFunction(s, rgb, np.interp(s, tf.s, tf.tau))


@pytest.fixture(scope="module")
def deep_ball():
    """(mesh, tf, cam, exact 96^2 image): a 20k-point ball, a 1 %-wide band of
    optical depth ~100 across at the median gradient, its colour ramped with
    its extinction (so the table is probed)."""
    mesh = ball_mesh()
    tf = ramped_colour(narrow_tf(mesh, depth=100.0))
    assert needs_quadrature(tf)
    cam = Camera.orbit(mesh, 30, 20)
    return mesh, tf, cam, render_reference(mesh, "f", tf, cam, 96, 96)


# ------------------------------------------------------------------ host side
def test_sampled_segments_run_through_their_cells():
    mesh = _grid(3)
    v = mesh.field("f")
    cells = np.array([5, 17, 40])
    s0, s1, L = ic.sample_segments(mesh.local_points, mesh.tets, v, cells, n=3000, seed=1)
    assert len(s0) == 3000
    lo = v[mesh.tets[cells]].min(axis=1).min() - 1e-12
    hi = v[mesh.tets[cells]].max(axis=1).max() + 1e-12
    assert (s0 >= lo).all() and (s0 <= hi).all() and (s1 >= lo).all() and (s1 <= hi).all()
    edge = np.linalg.norm(mesh.local_points[mesh.tets[cells]][:, :, None]
                          - mesh.local_points[mesh.tets[cells]][:, None], axis=-1).max()
    assert (L > 0).all() and L.max() <= edge + 1e-12
    # the same seed draws the same segments; another seed others
    again = ic.sample_segments(mesh.local_points, mesh.tets, v, cells, n=3000, seed=1)
    assert all(np.array_equal(a, b) for a, b in zip((s0, s1, L), again))
    other = ic.sample_segments(mesh.local_points, mesh.tets, v, cells, n=3000, seed=2)
    assert not np.array_equal(other[0], s0)


def test_sampling_leaves_out_missing_values_and_empty_pools():
    mesh = _grid(2)
    v = mesh.field("f").copy()
    v[mesh.tets[0]] = np.nan
    far = int(np.flatnonzero(~np.isnan(v[mesh.tets]).any(axis=1))[-1])
    s0, s1, L = ic.sample_segments(mesh.local_points, mesh.tets, v, np.array([0, far]), n=500)
    assert 0 < len(s0) < 500 and np.isfinite(s0).all() and np.isfinite(s1).all()
    none = ic.sample_segments(mesh.local_points, mesh.tets, v, np.array([], int), n=500)
    assert all(len(a) == 0 for a in none)
    err = ic.table_error(None, None, none)
    assert err == {"max_255": 0.0, "tail_255": 0.0, "rms_255": 0.0, "samples": 0}


def test_the_probe_measures_the_lookup_against_the_exact_integral():
    tf = TransferFunction([0.0, 0.4, 0.6, 1.0], [[1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 0, 1]],
                          [0.0, 300.0, 300.0, 0.0])
    table = preintegrate(tf, res_s=32, res_l=16, max_length=0.5, length_axis="linear",
                         s_range=(0.0, 1.0))
    # at the texels the lookup is the table's entry: only its build's error
    f, b, ll = np.meshgrid(np.arange(0, 32, 3), np.arange(0, 32, 5), np.arange(1, 16, 4))
    at = (table.s_axis[f.ravel()], table.s_axis[b.ravel()], table.lengths[ll.ravel()])
    on_texels = ic.table_error(table, tf, at)["max_255"]
    assert on_texels < 1.0         # the build's own error, at optical depths to 150
    # between them, at optical depths in the hundreds, it is far off
    rng = np.random.default_rng(0)
    seg = (rng.random(2000), rng.random(2000), 0.5 * rng.random(2000))
    err = ic.table_error(table, tf, seg)
    assert err["samples"] == 2000
    assert err["max_255"] > 10 * on_texels
    assert 0 < err["rms_255"] < err["max_255"]
    assert ic.choose(err, fits_pieces=True) == "pieces"
    assert ic.choose(err, fits_pieces=False) == "table"
    assert err["max_255"] >= err["tail_255"] > 255 * ic.TAIL_TOLERANCE
    assert ic.choose({"tail_255": 0.1, "max_255": 5.0}, fits_pieces=True) == "table"


def test_crossings_count_the_control_points_inside_each_segment():
    tf = TransferFunction([0.0, 0.2, 0.5, 0.9], np.ones((4, 3)), [1.0, 1.0, 1.0, 1.0])
    s0 = np.array([0.1, 0.6, 0.0, 0.3, 0.95, 0.2])
    s1 = np.array([0.15, 0.1, 1.0, 0.3, 0.91, 0.5])     # 0, 2, 3, 0, 0, 0 (ends not inside)
    assert ic.crossings(tf, (s0, s1, np.ones(6))) == pytest.approx(5 / 6)
    assert ic.crossings(tf, (np.zeros(0), np.zeros(0), np.zeros(0))) == 0.0


def test_the_pieces_are_taken_for_speed_only_without_quadrature_and_few_crossings():
    flat = np.ones((4, 3))
    lean = TransferFunction([0.0, 0.4, 0.6, 1.0], flat, [0.0, 5.0, 5.0, 0.0])
    few = (np.array([0.1, 0.5]), np.array([0.3, 0.7]), np.ones(2))       # 0 and 1 crossed
    many = (np.array([0.0, 0.1]), np.array([1.0, 0.9]), np.ones(2))      # 2 and 2
    none = (np.zeros(0), np.zeros(0), np.zeros(0))
    assert ic.fast_pieces(lean, few, True, True) == (True, 0.5)
    assert ic.fast_pieces(lean, many, True, True) == (False, 2.0)
    assert ic.fast_pieces(lean, few, False, True) == (False, None)      # too many points
    # a table of the renderer's size is cheap to read: it stays
    assert ic.fast_pieces(lean, few, True, table_grew=False) == (False, None)
    # no visible cells: nothing to say for speed (the probe's empty error keeps the table)
    assert ic.fast_pieces(lean, none, True, True) == (False, None)
    # colour and extinction ramping together: the quadrature's program
    ramp = TransferFunction([0.0, 0.4, 0.6, 1.0], [[1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1]],
                            [0.0, 5.0, 5.0, 0.0])
    assert needs_quadrature(ramp) and ic.fast_pieces(ramp, few, True, True) == (False, None)
    # a log scale cuts pieces further: not counted, so not taken for speed
    log = TransferFunction([0.1, 0.4, 0.6, 1.0], flat, [0.0, 5.0, 5.0, 0.0], scale="log")
    assert ic.fast_pieces(log, few, True, True) == (False, None)


# ------------------------------------------------------------------ rendering
@pytest.mark.gl
def test_deep_band_takes_the_pieces_and_meets_the_goal(renderer, deep_ball, tmp_path):
    mesh, tf, cam, ref = deep_ball
    assert ref[..., 3].max() > 0.5
    auto = renderer(96, 96)
    sc = auto.scene(mesh, field="f", tf=tf)
    assert auto.integration == "auto" and sc.integration == "pieces"
    assert sc.table is None and sc.table_texture is None
    assert sc.integration_choice["choice"] == "pieces" and sc.integration_choice["samples"] == ic.SAMPLES
    assert sc.integration_choice["reason"] == "accuracy" and sc.integration_choice["crossings"] is None
    assert sc.integration_choice["tail_255"] > 255 * ic.TAIL_TOLERANCE
    assert sc.timings["integration_probe"] > 0
    err = image_error(auto.render(sc, cam).image, ref)
    assert err["rmse_255"] <= RMSE and err["max_255"] <= MAX, err
    sc.release()
    # the table alone, on the same scene, is what the probe caught
    table = renderer(96, 96, integration="table")
    st = table.scene(mesh, field="f", tf=tf)
    assert st.integration == "table" and st.integration_choice is None
    worse = image_error(table.render(st, cam).image, ref)
    assert worse["max_255"] > MAX and worse["max_255"] > 10 * err["max_255"], (worse, err)
    st.release()


@pytest.mark.gl
def test_a_half_float_table_is_probed_as_the_gpu_reads_it(renderer):
    """table_format="f2" uploads float16 texels; the probe reads those, not
    the float32 table they were rounded from."""
    mesh = _grid(6)
    f = mesh.field("f")
    tf = TransferFunction.from_colormap("viridis", field_range=(float(f.min()), float(f.max())),
                                        tau_max=40.0, opacity="ramp")
    assert needs_quadrature(tf)                  # else the pieces are taken for speed
    segments = ic.sample_segments(mesh.local_points, mesh.tets, f)
    got = {}
    for fmt, texel in (("f4", None), ("f2", np.float16)):
        sc = renderer(32, 32, table_format=fmt).scene(mesh, field="f", tf=tf)
        want = ic.table_error(sc.table, tf, segments, texel)
        assert {k: sc.integration_choice[k] for k in want} == want, fmt
        got[fmt] = sc.integration_choice["max_255"]
        sc.release()
    assert got["f2"] != got["f4"]


@pytest.mark.gl
def test_a_scene_can_be_told_how_to_integrate(renderer, deep_ball):
    """``set_tf(tf, integration=...)`` overrides the renderer's choice for
    that scene (a distributed render passes the one all ranks agreed on)."""
    mesh, tf, cam, ref = deep_ball
    r = renderer(96, 96)
    sc = r.scene(mesh, field="f", tf=tf)
    assert sc.integration == "pieces"
    sc.set_tf(tf, integration="table")
    assert sc.integration == "table" and sc.table is not None and sc.integration_choice is None
    sc.set_field(mesh.field("f"))          # a time step keeps what was asked for
    assert sc.integration == "table"
    with pytest.raises(ValueError, match="integration must be one of"):
        sc.set_tf(tf, integration="exact")
    assert sc.integration == "table" and sc.table is not None
    sc.set_tf(tf)                          # the renderer's "auto" again
    assert sc.integration == "pieces"
    sc.release()


@pytest.mark.gl
def test_narrow_band_takes_the_pieces_for_speed(renderer):
    from tetsprite.bench.speed_vs_error_narrow import narrow_scene
    mesh, field, tf, cam, w, h, _ = narrow_scene("narrow-ball-ortho")
    assert not needs_quadrature(tf)
    # a renderer of its own ("auto" asked for by name), so that no other test built the table
    auto, exact = renderer(w, h, integration="auto"), renderer(w, h, integration="pieces")
    sa, sp = auto.scene(mesh, field=field, tf=tf), exact.scene(mesh, field=field, tf=tf)
    e = sa.integration_choice
    assert sa.integration == "pieces" and sa.table is None and e["reason"] == "speed"
    assert 0 < e["crossings"] <= ic.FAST_CROSSINGS and e["samples"] == ic.SAMPLES
    assert e["tail_255"] is None and e["max_255"] is None       # the table was not looked at
    key = auto.tables.key(tf, sa._s_range(tf), sa.max_length)
    lazy = auto.tables._lazy
    assert key not in auto.tables and (lazy is None or lazy[0] != key)    # nor built, nor probed
    np.testing.assert_array_equal(auto.render(sa, cam).image, exact.render(sp, cam).image)
    sa.release()
    sp.release()


@pytest.mark.gl
def test_narrow_band_with_ramped_colour_keeps_the_table(renderer):
    """The same band with its colour ramping where its extinction does: the
    pieces need the quadrature, the table is probed, found accurate and kept
    (the same table as ``integration="table"``, so the same frame)."""
    from tetsprite.bench.speed_vs_error_narrow import narrow_scene
    mesh, field, tf, cam, w, h, _ = narrow_scene("narrow-ball-ortho")
    tf = ramped_colour(tf)
    auto, table = renderer(w, h), renderer(w, h, integration="table")
    sa, st = auto.scene(mesh, field=field, tf=tf), table.scene(mesh, field=field, tf=tf)
    assert sa.integration == "table" and sa.table is not None
    assert sa.integration_choice["reason"] == "accuracy"
    assert sa.integration_choice["tail_255"] <= 255 * ic.TAIL_TOLERANCE
    assert sa.table.rgba.shape == st.table.rgba.shape
    np.testing.assert_array_equal(auto.render(sa, cam).image, table.render(st, cam).image)
    sa.release()
    st.release()


@pytest.mark.gl
def test_a_new_function_is_probed_again(renderer, deep_ball):
    mesh, deep, cam, _ = deep_ball
    gentle = TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=2.0)
    sc = renderer(32, 32).scene(mesh, field="f", tf=gentle)
    assert sc.integration == "table" and sc.integration_choice["tail_255"] < 0.05
    sc.set_tf(deep)
    assert sc.integration == "pieces" and sc.table is None
    sc.set_tf(gentle)
    assert sc.integration == "table" and sc.table is not None
    sc.release()


@pytest.mark.gl
def test_too_many_control_points_keep_the_table_and_warn(renderer, deep_ball):
    mesh, deep, cam, _ = deep_ball
    big = _resampled(deep, MAX_POINTS + 10)
    assert len(big.s) > MAX_POINTS
    with pytest.warns(RuntimeWarning, match=f"{len(big.s)} control points"):
        sc = renderer(32, 32).scene(mesh, field="f", tf=big)
    assert sc.integration == "table" and sc.table is not None
    assert sc.integration_choice["choice"] == "table"
    assert sc.integration_choice["tail_255"] > 255 * ic.TAIL_TOLERANCE
    sc.release()


@pytest.mark.gl
def test_render_command_defaults_to_auto(tmp_path):
    from tetsprite.cli import main
    from tetsprite.cli.render import renderer_options
    from argparse import Namespace
    assert renderer_options(Namespace(fragment=None, integration="auto")) == {}
    assert renderer_options(Namespace(fragment=None, integration="table")) == {"integration": "table"}
    from tetsprite.testing import grid_file
    path = grid_file(tmp_path)
    outs = {}
    for extra in ([], ["--integration", "table"]):
        out = tmp_path / f"{len(extra)}.npy"
        assert main(["render", str(path), "--size", "40x32", "--view", "1,1,-1",
                     *extra, "-o", str(out)]) == 0
        outs[len(extra)] = np.load(out)
    # the demo-style function is gentle: auto keeps the table, the same image
    np.testing.assert_array_equal(outs[0], outs[2])


@pytest.mark.gl
def test_a_time_step_keeps_the_choice_and_a_failed_change_keeps_the_scene(renderer, deep_ball):
    mesh, deep, cam, _ = deep_ball
    r = renderer(32, 32)
    sc = r.scene(mesh, field="f", tf=deep)
    probed = sc.integration_choice
    sc.set_field(mesh.field("f") * (1 + 1e-9))      # the same table: not probed again
    assert sc.integration_choice is probed and sc.integration == "pieces"
    assert sc.table_error is sc.integration_choice      # the former name reads the same dict
    big = _resampled(deep, MAX_POINTS + 10)
    pieces_only = renderer(32, 32, integration="pieces")
    sp = pieces_only.scene(mesh, field="f", tf=deep)
    with pytest.raises(TooManyControlPointsError):
        sp.set_tf(big)
    assert sp.tf is deep and sp.integration == "pieces"
    assert pieces_only.render(sp, cam).image[..., 3].max() > 0.1
    sc.release()
    sp.release()


@pytest.mark.gl
def test_a_table_the_driver_cannot_hold_falls_back_to_the_pieces(renderer, deep_ball, monkeypatch,
                                                                caplog):
    mesh, deep, cam, _ = deep_ball
    r = renderer(32, 32)

    asked = []

    def refuse(*args, **kwargs):
        asked.append(args)
        raise TableTooLargeError("a table of 256x256x128 texels is too large here")
    monkeypatch.setattr(r, "table_for", refuse)
    with caplog.at_level("WARNING", logger="tetsprite.renderer"):
        sc = r.scene(mesh, field="f", tf=TransferFunction.from_colormap("viridis", (0.0, 1.0)))
    assert sc.integration == "pieces" and sc.integration_choice["choice"] == "pieces"
    assert sc.integration_choice["reason"] == "table too large"
    assert "too large" in caplog.text and len(asked) == 1
    sc.set_field(mesh.field("f"))            # a time step: the refusal is remembered
    assert sc.integration == "pieces" and len(asked) == 1
    # with an explicit table the refusal stands
    t = renderer(32, 32, integration="table")
    monkeypatch.setattr(t, "table_for", refuse)
    with pytest.raises(TableTooLargeError):
        t.scene(mesh, field="f", tf=deep)
    sc.release()
