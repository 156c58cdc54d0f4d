"""tetsprite.plot / tetsprite.read / as_mesh: other libraries' objects in, a correct picture out.

Pictures are judged against the exact reference renderer (CONTRACT.md) with
the tolerance of tests/test_gl_render.py (RMSE <= 0.5/255, max <= 4/255).
"""

import math

import numpy as np
import pytest

import tetsprite
from tetsprite.interop import as_mesh, kind_of
from tetsprite.plotting import look
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.opacity import DEFAULT_PEAK, extinction, opacity, transfer_function
from tetsprite.sorter.errors import MeshFileError
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets

W = H = 64
RMSE, MAX = 0.5, 4.0


def radial_grid(n=6):
    pts, tets = grid_tets(n)
    r = np.linalg.norm(pts - 0.5, axis=1)
    return TetMesh(pts, tets, fields={"a_const": np.ones(len(pts)), "r": r})


def hex_meshio(n=3):
    meshio = pytest.importorskip("meshio")
    g = np.stack(np.meshgrid(*[np.arange(n + 1.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 3).reshape((n + 1,) * 3)
    hexes = [[idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k],
              idx[i, j, k + 1], idx[i + 1, j, k + 1], idx[i + 1, j + 1, k + 1], idx[i, j + 1, k + 1]]
             for i in range(n) for j in range(n) for k in range(n)]
    return meshio.Mesh(g, [("hexahedron", np.array(hexes))], point_data={"x": g[:, 0] + g[:, 2]})


def check_against_reference(pic):
    ref = render_reference(_with(pic.mesh, pic), "_v", pic.tf, pic.camera, W, H)
    err = image_error(pic.image, ref)
    assert err["rmse_255"] <= RMSE and err["max_255"] <= MAX, err
    assert pic.image[..., 3].max() > 0.1          # something is visible


def _with(mesh, pic):
    m = TetMesh(mesh.points, mesh.tets, fields={"_v": mesh.field(pic.field)})
    return m


# ---------------------------------------------------------------- defaults
def test_default_field_skips_constant_fields():
    mesh = radial_grid(2)
    assert mesh.default_field() == "r"
    flat = TetMesh(mesh.points, mesh.tets, fields={"b": np.zeros(mesh.n_points),
                                                   "a": np.ones(mesh.n_points)})
    assert flat.default_field() == "a"
    assert TetMesh(mesh.points, mesh.tets).default_field() is None


def test_unit_distance_is_paraviews_opacity_per_distance():
    # a slab of thickness d with constant value and flat opacity a lets 1 - a through
    d, a = 0.25, 0.6
    pts, tets = grid_tets(2, 2, 1, bounds=((0, 0, 0), (1, 1, d)))
    mesh = TetMesh(pts, tets, fields={"v": np.full(len(pts), 3.0)})
    tf = transfer_function((0.0, 5.0), opacity=a, unit_distance=d)
    np.testing.assert_allclose(tf.tau, -math.log(1 - a) / d, rtol=1e-12)
    cam = tetsprite.Camera.ortho((0, 0, -1), (0, 1, 0), (0.5, 0.5, 0.5), 0.2)
    ref = render_reference(mesh, "v", tf, cam, 4, 4)
    np.testing.assert_allclose(ref[..., 3], a, atol=1e-9)
    np.testing.assert_allclose(opacity(extinction([0.1, 0.5, 0.9], 2.0), 2.0), [0.1, 0.5, 0.9])


def test_default_opacity_peak_across_a_quarter_diagonal():
    mesh = radial_grid(3)
    pic_tf, _, unit = look(mesh, (0.0, 1.0))
    assert unit == pytest.approx(math.sqrt(3.0) / 4)
    assert opacity(pic_tf.tau_max, unit) == pytest.approx(DEFAULT_PEAK)
    assert pic_tf.tau[0] == 0


# ---------------------------------------------------------------- inputs
@pytest.mark.gl
def test_plot_tetmesh_matches_reference_and_shows_in_jupyter(tmp_path):
    mesh = radial_grid(5)
    shot = tmp_path / "shot.png"
    pic = tetsprite.plot(mesh, size=(W, H), screenshot=shot, camera="iso")
    assert pic.field == "r"                         # the first non-constant field
    assert pic.clim == pytest.approx((mesh.field("r").min(), mesh.field("r").max()))
    check_against_reference(pic)
    png = pic._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and shot.read_bytes()[:8] == png[:8]


@pytest.mark.gl
def test_plot_meshio_hexes_split_conformingly():
    pic = tetsprite.plot(hex_meshio(3), size=(W, H), cmap="gray_r", opacity="flat",
                         clim=(0, 6), camera="+x")
    assert pic.mesh.n_cells == 27 * 5 or pic.mesh.n_cells == 27 * 6
    assert pic.clim == (0.0, 6.0)
    check_against_reference(pic)


@pytest.mark.gl
def test_plot_pyvista_image_data_and_vtk_object():
    pv = pytest.importorskip("pyvista")
    g = pv.ImageData(dimensions=(5, 5, 5), spacing=(0.5, 0.5, 0.5))
    g.point_data["r"] = np.linalg.norm(g.points - 1.0, axis=1)
    assert kind_of(g) == "pyvista"
    pic = tetsprite.plot(g, size=(W, H), cmap="turbo", camera="-y")
    assert pic.mesh.n_points == 125
    check_against_reference(pic)
    # the same data as a bare VTK object
    from vtkmodules.vtkCommonDataModel import vtkImageData
    raw = vtkImageData()
    raw.DeepCopy(g)
    assert kind_of(raw) == "vtk"
    m = as_mesh(raw)
    assert m.n_cells == pic.mesh.n_cells
    np.testing.assert_allclose(np.sort(m.field("r")), np.sort(pic.mesh.field("r")))


def test_pyvista_cpos_and_vtk_camera():
    from tetsprite.sorter.named_views import adjust, camera_from
    mesh = radial_grid(2)
    cam = camera_from([(3, 3, 3), (0.5, 0.5, 0.5), (0, 0, 1)], mesh)
    assert cam.kind == "perspective" and cam.fov_y == 30.0
    vtk_cam = pytest.importorskip("vtkmodules.vtkRenderingCore").vtkCamera()
    vtk_cam.SetPosition(0, 0, 5)
    vtk_cam.SetFocalPoint(0, 0, 0)
    c = camera_from(vtk_cam, mesh)
    assert c.kind == "perspective" and np.allclose(c.eye, (0, 0, 5))
    z = adjust(camera_from("-z", mesh), zoom=2.0, roll=90)
    assert z.half_height == pytest.approx(camera_from("-z", mesh).half_height / 2)
    np.testing.assert_allclose(z.up, (-1, 0, 0), atol=1e-12)
    with pytest.raises(ValueError, match="named views"):
        camera_from("sideways", mesh)


def test_recognised_without_importing_and_extra_named(monkeypatch):
    class FakeGrid:                      # looks like a PyVista object
        def IsA(self, name):
            return name == "vtkDataSet"
    FakeGrid.__module__ = "pyvista.core.pointset"
    assert kind_of(FakeGrid()) == "pyvista"
    import tetsprite.sorter.readers.vtk_reader as vr
    monkeypatch.setattr(vr, "_import", lambda: None)
    with pytest.raises(MeshFileError, match=r"tetsprite\[io\]"):
        as_mesh(FakeGrid())
    with pytest.raises(TypeError, match="meshio.Mesh, a PyVista data set"):
        as_mesh(object())


def test_read_returns_mesh_or_series(tmp_path):
    meshio = pytest.importorskip("meshio")
    m = hex_meshio(2)
    for k in range(3):
        mk = meshio.Mesh(m.points, m.cells, point_data={"x": m.point_data["x"] * (k + 1)})
        mk.write(tmp_path / f"step_{k:04d}.vtu")
    one = tetsprite.read(tmp_path / "step_0000.vtu")
    assert isinstance(one, TetMesh)
    ts = tetsprite.read(str(tmp_path / "step_*.vtu"))
    assert isinstance(ts, tetsprite.TimeSeries) and len(ts) == 3 and ts.static_mesh
    np.testing.assert_allclose(ts.values("x", 2), 3 * one.field("x"))
