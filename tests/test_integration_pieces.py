"""Renderer(integration="pieces"): the fragment stage integrates the transfer
function's linear pieces each segment crosses, without a table.  Judged
against the exact reference (renderer.render_reference) on the narrow-band
scenes of the speed-vs-error report (a 1 %-wide opaque band holding a
0.1 %-wide colour step), a log-scale function, the near and quad paths, flat
cells, both fragment algorithms and early termination.

Tolerance: the accuracy goal for narrow features, RMSE <= 0.1/255 and max <=
2/255 (tests/test_narrow_features.py's target for the table), everywhere
below unless a test states its own.
"""

import numpy as np
import pytest

from tetsprite import TetspriteError, sorter
from tetsprite.bench.speed_vs_error_narrow import NARROW_SCENES, narrow_scene, narrow_tf
from tetsprite.renderer.draw import Renderer
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error, save_png
from tetsprite.renderer.pieces import (MAX_POINTS, TooManyControlPointsError, capacity,
                                       needs_quadrature, uniform_arrays)
from tetsprite.renderer.termination import DEFAULT_OPAQUE
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.view import Camera

RMSE, MAX = 0.1, 2.0
PIECES = {"integration": "pieces"}


def _check(img, ref, tmp_path, rmse=RMSE, mx=MAX):
    assert ref[..., 3].max() > 0.3, "the view must show something"
    err = image_error(img, ref)
    if not (err["rmse_255"] <= rmse and err["max_255"] <= mx):
        save_png(img, tmp_path / "ours.png")
        save_png(ref, tmp_path / "reference.png")
        save_png(np.abs(img - ref) * 16, tmp_path / "diff16.png")
    assert err["rmse_255"] <= rmse, err
    assert err["max_255"] <= mx, err
    return err


def _render_checked(r, mesh, tf, cam, tmp_path, size=96):
    """Render ``mesh`` (field "f") with renderer ``r`` and check the frame
    against the exact reference at ``size``^2; returns the frame."""
    sc = r.scene(mesh, field="f", tf=tf)
    frame = r.render(sc, cam)
    _check(frame.image, render_reference(mesh, "f", tf, cam, size, size), tmp_path)
    sc.release()
    return frame


@pytest.fixture(scope="module")
def narrow():
    """name -> (mesh, field, tf, cam, w, h, exact image) of the narrow scenes."""
    out = {}
    for name in sorted(NARROW_SCENES):
        mesh, field, tf, cam, w, h, _ = narrow_scene(name)
        out[name] = (mesh, field, tf, cam, w, h, render_reference(mesh, field, tf, cam, w, h))
    return out


# ------------------------------------------------------------------ host side
def test_capacity_and_arrays_hold_the_function():
    tf = narrow_tf(sorter.TetMesh(*sorter.grid_tets(3), fields={"f": np.arange(64.0)}))
    cap = capacity(tf)
    assert cap == 8 and len(tf.s) == 8
    ps, pv, pm = uniform_arrays(tf, cap)
    assert ps.shape == pv.shape == pm.shape == (cap + 1, 4) and ps.dtype == np.float32
    # interval e spans [s[e-1], s[e]); its values, moved along its slopes, hit
    # the next control point's (the function is continuous)
    k = len(tf.s)
    np.testing.assert_allclose(ps[1:k, 1], tf.s[1:].astype(np.float32))
    w = tf.coordinate(tf.s)
    ends = pv[1:k] + (w[1:] - w[:-1])[:, None] * pm[1:k]
    v = np.concatenate([tf.rgb, tf.tau[:, None]], axis=1)
    np.testing.assert_allclose(ends, v[1:], rtol=1e-5, atol=1e-5 * tf.tau_max)
    assert (pm[0] == 0).all() and (pm[k] == 0).all()        # held constant outside


@pytest.mark.gl
def test_a_function_with_too_many_control_points_is_refused(renderer):
    pts, tets = sorter.grid_tets(3)
    mesh = sorter.TetMesh(pts, tets, fields={"f": pts[:, 0]})
    big = TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=5.0, n=MAX_POINTS + 1)
    r = renderer(16, 16, **PIECES)
    with pytest.raises(TooManyControlPointsError, match=f"{MAX_POINTS + 1} control points") as e:
        r.scene(mesh, field="f", tf=big)
    assert isinstance(e.value, TetspriteError) and "integration='table'" in str(e.value)
    ok = TransferFunction.from_colormap("viridis", (0.0, 1.0), tau_max=5.0, n=MAX_POINTS)
    sc = r.scene(mesh, field="f", tf=ok)
    assert sc.table is None and sc.table_texture is None     # no table is built
    with pytest.raises(TooManyControlPointsError):
        sc.set_tf(big)
    sc.release()
    with pytest.raises(ValueError, match="integration"):
        Renderer(8, 8, integration="exact")


# ------------------------------------------------------------------ accuracy
@pytest.mark.gl
@pytest.mark.parametrize("n", [12, MAX_POINTS])
def test_many_control_points(renderer, n, tmp_path):
    # arrays of 16 (counted) and 64 (binary search) control points
    pts, tets = sorter.grid_tets(8)
    mesh = sorter.TetMesh(pts, tets, fields={"f": sorter.samples.seismic_field(pts)})
    v = mesh.field("f")
    rng = np.random.default_rng(n)
    tf = TransferFunction(np.linspace(v.min(), v.max(), n), rng.random((n, 3)),
                          30.0 * rng.random(n) ** 2)
    assert capacity(tf) == (16 if n == 12 else 64)
    cam = Camera.orbit(mesh, 30, 20, perspective=True)
    _render_checked(renderer(96, 96, **PIECES), mesh, tf, cam, tmp_path)


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(NARROW_SCENES))
def test_narrow_band_scenes(renderer, narrow, name, tmp_path):
    mesh, field, tf, cam, w, h, ref = narrow[name]
    r = renderer(w, h, **PIECES)
    sc = r.scene(mesh, field=field, tf=tf)
    _check(r.render(sc, cam).image, ref, tmp_path)
    sc.release()


@pytest.mark.gl
@pytest.mark.parametrize("options", [
    {"fragment": "paper"},
    {"footprint": "hull"},
    {"footprint": "sprite"},
    {"early_termination": False},
])
def test_every_fragment_path(renderer, narrow, options, tmp_path):
    mesh, field, tf, cam, w, h, ref = narrow["narrow-ball-persp"]
    r = renderer(w, h, **PIECES, **options)
    sc = r.scene(mesh, field=field, tf=tf)
    frame = r.render(sc, cam)
    if "footprint" in options:
        assert (frame.n_hull > 0) == (options["footprint"] == "hull")
    _check(frame.image, ref, tmp_path)
    sc.release()


@pytest.mark.gl
@pytest.mark.parametrize("fragment", ["planes", "paper"])
def test_quad_path(narrow, fragment, tmp_path):
    mesh, field, tf, cam, w, h, ref = narrow["narrow-grid-ortho"]
    with Renderer(w, h, debug=True, fragment=fragment, **PIECES) as r:
        r.max_point_size = 0.0              # every cell through the geometry stage
        frame = r.render(r.scene(mesh, field=field, tf=tf), cam)
        assert frame.n_quads == frame.n_drawn > 0
        _check(frame.image, ref, tmp_path)


@pytest.mark.gl
def test_log_scale(renderer, tmp_path):
    # a field over 12 decades, a narrow band of the log axis with a colour ramp
    pts, tets = sorter.grid_tets(10)
    f = 10.0 ** (12 * np.linalg.norm(pts - 0.2, axis=1) / np.sqrt(3 * 0.8 ** 2) - 6)
    mesh = sorter.TetMesh(pts, tets, fields={"f": f})
    cam = Camera.orbit(mesh, 30, 20)
    r = renderer(96, 96, **PIECES)
    for tf in (TransferFunction.from_colormap("viridis", (1e-6, 1e6), tau_max=8.0, scale="log"),
               TransferFunction.from_colormap("inferno", (1e-3, 1e3), tau_max=40.0, scale="log",
                                              opacity="band", band_center=0.55, band_width=0.04)):
        _render_checked(r, mesh, tf, cam, tmp_path)


@pytest.mark.gl
def test_eye_inside_the_mesh(renderer, tmp_path):
    # cells behind the eye and across the near plane take the near path
    pts, tets = sorter.grid_tets(8)
    mesh = sorter.TetMesh(pts, tets, fields={"f": sorter.samples.seismic_field(pts)})
    tf = narrow_tf(mesh, center=0.2, width=0.05, depth=3.0)
    cam = Camera.perspective((0.5, 0.5, 0.5), (0.9, 0.6, 0.4), (0, 1, 0), 70)
    for fragment in ("planes", "paper"):
        r = renderer(96, 96, fragment=fragment, **PIECES)
        assert _render_checked(r, mesh, tf, cam, tmp_path).n_quads > 0


@pytest.mark.gl
def test_flat_cells(renderer, tmp_path):
    from tetsprite.sorter.hard_cases import sliver_mesh
    mesh = sliver_mesh(2)
    mesh.add_field("f", np.sin(4 * mesh.points[:, 0]) + mesh.points[:, 2])
    v = mesh.field("f")
    tf = TransferFunction.from_colormap("viridis", (float(v.min()), float(v.max())), tau_max=6.0,
                                        opacity="band", band_width=0.1)
    cam = Camera.orbit(mesh, 25, 15)
    _render_checked(renderer(96, 96, **PIECES), mesh, tf, cam, tmp_path)


@pytest.mark.gl
def test_opaque_segments_and_early_termination(renderer, tmp_path):
    # optical depth far past the cut inside single cells: the dropped rest
    # and the saturated pixels each hide at most 1 - opaque of full intensity
    pts, tets = sorter.grid_tets(6)
    mesh = sorter.TetMesh(pts, tets, fields={"f": sorter.samples.seismic_field(pts)})
    v = mesh.field("f")
    tf = TransferFunction(np.linspace(v.min(), v.max(), 5), np.random.default_rng(3).random((5, 3)),
                          [400.0, 0.0, 900.0, 50.0, 400.0])
    cam = Camera.orbit(mesh, 30, 20)
    r = renderer(64, 64, **PIECES)
    r.termination_chunk = 200
    full = renderer(64, 64, early_termination=False, **PIECES)
    a = r.render(r.scene(mesh, field="f", tf=tf), cam)
    b = full.render(full.scene(mesh, field="f", tf=tf), cam)
    assert r.termination.saturated > 0
    assert np.abs(a.image - b.image).max() <= (1.0 - DEFAULT_OPAQUE) + 1e-5
    _check(a.image, render_reference(mesh, "f", tf, cam, 64, 64), tmp_path)


def _twin_image(mesh, field, tf, cam, w, h):
    """The numpy twin's image: each pixel ray's segments (the exact ray
    tracer's, front to back) integrated by renderer.pieces_twin and blended
    as the framebuffer does."""
    from tetsprite.renderer import pieces_twin
    from tetsprite.sorter.rays import trace
    o, v = cam.to_local(mesh).rays(w, h)
    ray, _, t0, t1, s0, s1 = trace(mesh, o.reshape(-1, 3), v.reshape(-1, 3), cam.ray_tmin(),
                                   values=mesh.field(field))
    seg = pieces_twin.integrate(tf, s0, s1, t1 - t0)
    img = np.zeros((w * h, 4))
    for k, p in enumerate(ray):             # by ray, front to back along each
        img[p] += (1.0 - img[p, 3]) * seg[k]
    return img.reshape(h, w, 4)


@pytest.mark.gl
@pytest.mark.parametrize("scale", ["linear", "log"])
@pytest.mark.parametrize("tau", [8.0, 300.0])
def test_the_shader_does_what_its_twin_does(renderer, scale, tau):
    # pixel by pixel at float32 precision: full colour swings within one
    # piece with tau ramping (the quadrature), a colour step at constant tau
    # (the closed form), and at tau 300 segments far past the cut; a mistake
    # in shader-only code shows here far below the image tests' tolerance
    pts, tets = sorter.grid_tets(4)
    f = sorter.samples.seismic_field(pts)
    f = (f - f.min()) / (f.max() - f.min())
    if scale == "log":
        f = 10.0 ** (3 * f - 1)
    mesh = sorter.TetMesh(pts, tets, fields={"f": f})
    s = np.quantile(f, [0.0, 0.3, 0.5, 0.52, 1.0])
    tf = TransferFunction(s, [[0.0, 0.1, 1.0], [1.0, 0.9, 0.0], [1.0, 0.9, 0.0], [0.1, 1.0, 0.2],
                              [0.9, 0.0, 0.6]], tau * np.array([0.0, 1.0, 0.6, 0.6, 0.2]),
                          scale=scale)
    assert needs_quadrature(tf)
    cam = Camera.orbit(mesh, 30, 20)
    r = renderer(32, 32, early_termination=False, **PIECES)
    sc = r.scene(mesh, field="f", tf=tf)
    img = r.render(sc, cam).image
    sc.release()
    twin = _twin_image(mesh, "f", tf, cam, 32, 32)
    assert twin[..., 3].max() > (0.999 if tau > 100 else 0.5)
    # float32 rounding; at tau 300 (optical depth ~100 across a cell) a
    # pixel near an edge also feels the float32 ray-cell geometry
    np.testing.assert_allclose(img, twin, rtol=0, atol=2e-5 if tau < 100 else 1e-4)


@pytest.mark.gl
def test_a_program_without_the_quadrature_draws_the_same(narrow, monkeypatch, tmp_path):
    # the narrow band needs no quadrature (constant colours in the ramps, the
    # colour step where tau is constant): the program built without it must
    # draw what the full program draws
    import tetsprite.renderer.draw as draw
    mesh, field, tf, cam, w, h, ref = narrow["narrow-ball-persp"]
    images, keys = {}, {}
    for full in (False, True):
        if full:
            monkeypatch.setattr(draw, "needs_quadrature", lambda tf: True)
        with Renderer(w, h, debug=True, **PIECES) as r:
            images[full] = r.render(r.scene(mesh, field=field, tf=tf), cam).image
            keys[full] = {dict(k)["quadrature"] for k in r.programs._programs}
    assert keys == {False: {False}, True: {True}}
    np.testing.assert_allclose(images[False], images[True], rtol=0, atol=2e-6)
    _check(images[False], ref, tmp_path)


# ------------------------------------------------------------------ command line
@pytest.mark.gl
def test_render_command_takes_the_option(tmp_path, capsys):
    from tetsprite.cli import main
    from tetsprite.testing import grid_file
    path = grid_file(tmp_path)
    images = {}
    for integ in ("table", "pieces"):
        out = tmp_path / f"{integ}.npy"
        assert main(["render", str(path), "--size", "48x40", "--view", "1,1,-1",
                     "--integration", integ, "-o", str(out)]) == 0
        images[integ] = np.load(out)
    assert images["pieces"].shape == (40, 48, 4) and images["pieces"][..., 3].max() > 0.1
    # two integrations of one image: within the table's error of each other
    assert np.abs(images["pieces"] - images["table"]).max() <= 2.0 / 255
    with pytest.raises(SystemExit):
        main(["render", str(path), "--integration", "exact", "-o", str(tmp_path / "x.png")])
    assert "invalid choice" in capsys.readouterr().err
