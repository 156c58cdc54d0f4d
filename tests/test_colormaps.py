"""Colormaps by any matplotlib name, ParaView presets read and written."""

import json
import sys

import numpy as np
import pytest

from tetsprite.renderer.colormaps import builtin_colormaps, colormap_colors
from tetsprite.renderer.opacity import extinction
from tetsprite.renderer.paraview import piecewise_value
from tetsprite.renderer.transfer import TransferFunction

PRESET = [{
    "Name": "Test Cool to Warm", "ColorSpace": "Diverging", "NanColor": [1, 1, 0],
    "RGBPoints": [-1.0, 0.23, 0.299, 0.754, 0.0, 0.865, 0.865, 0.865, 1.0, 0.706, 0.016, 0.15],
    "Points": [-1.0, 0.0, 0.5, 0.0, 0.5, 0.3, 0.5, 0.0, 1.0, 0.9, 0.5, 0.0],
}]


@pytest.mark.parametrize("name", ["turbo", "coolwarm", "RdBu_r", "inferno_r", "twilight"])
def test_any_matplotlib_colormap_by_name(name):
    mpl = pytest.importorskip("matplotlib")
    x = np.linspace(0, 1, 7)
    np.testing.assert_allclose(colormap_colors(name, x), mpl.colormaps[name](x)[:, :3])
    tf = TransferFunction.from_colormap(name, (0, 1), n=7)
    np.testing.assert_allclose(tf.rgb, mpl.colormaps[name](x)[:, :3])


def test_builtin_reversed_without_matplotlib(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    x = np.linspace(0, 1, 5)
    np.testing.assert_allclose(colormap_colors("viridis_r", x), colormap_colors("viridis", 1 - x))
    np.testing.assert_allclose(colormap_colors("gray_r", x)[:, 0], 1 - x)
    assert "viridis_r" in builtin_colormaps()
    with pytest.raises(ImportError, match="pip install matplotlib"):
        colormap_colors("turbo", x)


def test_unknown_name_suggests_close_ones():
    pytest.importorskip("matplotlib")
    with pytest.raises(ValueError, match="did you mean.*viridis"):
        colormap_colors("viridiss", [0.5])


def test_paraview_preset_opacity_is_per_unit_distance(tmp_path):
    path = tmp_path / "cool.json"
    path.write_text(json.dumps(PRESET))
    d = 0.5
    tf = TransferFunction.from_paraview(path, unit_distance=d)
    assert tf.s[0] == -1 and tf.s[-1] == 1
    # at the preset's own points: colours as given, extinction -ln(1 - a) / d
    rgb, tau = tf.evaluate([-1.0, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(rgb[1], [0.865] * 3, atol=1e-12)
    a = np.interp([-1, 0, 0.5, 1], [-1, 0.5, 1], [0, 0.3, 0.9])    # linear: sharpness 0
    np.testing.assert_allclose(tau, extinction(a, d), rtol=1e-9)
    # rescaled onto the data's range as ParaView applies a preset
    tf2 = TransferFunction.from_paraview(json.dumps(PRESET), unit_distance=d, field_range=(10, 30))
    assert (tf2.s[0], tf2.s[-1]) == (10, 30)
    np.testing.assert_allclose(tf2.evaluate(20.0)[0], [0.865] * 3, atol=1e-12)


def test_paraview_round_trip(tmp_path):
    tf = TransferFunction.from_colormap("viridis", (2.0, 7.0), tau_max=3.0, n=9)
    path = tmp_path / "out.json"
    tf.to_paraview(path, unit_distance=0.25)
    d = json.loads(path.read_text())
    assert isinstance(d, list) and {"RGBPoints", "Points", "Name"} <= set(d[0])
    back = TransferFunction.from_paraview(path, unit_distance=0.25)
    # exact at the control points; in between ParaView interpolates opacity, not extinction
    for a, b in zip(tf.evaluate(tf.s), back.evaluate(tf.s)):
        np.testing.assert_allclose(a, b, atol=1e-9)
    x = np.linspace(1, 8, 50)
    assert np.abs(tf.evaluate(x)[1] - back.evaluate(x)[1]).max() < 0.02 * tf.tau_max


def test_midpoint_and_sharpness_follow_vtk():
    vtk = pytest.importorskip("vtkmodules.vtkCommonDataModel")
    xs, ys, mids, sharps = [0, 1, 3, 4], [0.1, 0.9, 0.2, 0.6], [0.3, 0.7, 0.5, 0.5], [0.4, 0, 0.995, 0]
    f = vtk.vtkPiecewiseFunction()
    for p in zip(xs, ys, mids, sharps):
        f.AddPoint(*p)
    x = np.linspace(-0.5, 4.5, 201)
    want = [f.GetValue(v) for v in x]
    np.testing.assert_allclose(piecewise_value(x, xs, ys, mids, sharps), want, atol=1e-9)


def test_bad_presets_say_what_is_wrong(tmp_path):
    with pytest.raises(ValueError, match="RGBPoints"):
        TransferFunction.from_paraview('[{"Name": "x"}]')
    with pytest.raises(ValueError, match="quadruples"):
        TransferFunction.from_paraview('[{"RGBPoints": [0, 1, 1]}]')
    with pytest.raises(ValueError, match="not valid JSON"):
        TransferFunction.from_paraview("[{")
    with pytest.raises(ValueError, match="cannot read"):
        TransferFunction.from_paraview(tmp_path / "missing.json")


def test_attenuation_reading_is_what_paraview_draws_for_unstructured_grids():
    from tetsprite.renderer.opacity import opacity
    a, d = np.array([0.1, 0.5, 0.9]), 0.2
    np.testing.assert_allclose(extinction(a, d, "attenuation"), a / d)
    np.testing.assert_allclose(opacity(a / d, d, "attenuation"), a)
    tf = TransferFunction.from_paraview(json.dumps(PRESET), unit_distance=d, reading="attenuation")
    np.testing.assert_allclose(tf.evaluate(1.0)[1], 0.9 / d)
    assert TransferFunction.from_paraview(json.dumps(PRESET), unit_distance=d).evaluate(1.0)[1] \
        == pytest.approx(-np.log(0.1) / d)
    with pytest.raises(ValueError, match="reading"):
        extinction(a, d, "density")
