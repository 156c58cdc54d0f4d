"""Hard cases of the whole pipeline against the exact reference: slivers, a
field over 12 decades, huge and sub-pixel cells in one view, cells behind the
eye, non-convex and disconnected meshes, a visibility cycle.

Tolerance as tests/test_gl_render.py (RMSE <= 0.5/255, max <= 4/255) unless
a test states and explains its own."""
import warnings

import numpy as np
import pytest
from scipy.spatial import Delaunay

from tetsprite import sorter
from tetsprite import Camera
from tetsprite.renderer.image import image_error
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.draw import Renderer
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.hard_cases import sliver_mesh
from tetsprite.sorter.hard_cases import pinwheel, ring, two_blocks

pytestmark = pytest.mark.gl
W = H = 96


@pytest.fixture
def r(renderer):
    return renderer(W, H)


def ramp(mesh, field, tau, scale="linear", lo=None, hi=None):
    v = mesh.field(field)
    lo = float(v.min()) if lo is None else lo
    hi = float(v.max()) if hi is None else hi
    return TransferFunction.from_colormap("viridis", field_range=(lo, hi), tau_max=tau, scale=scale)


def compare(r, mesh, field, tf, cam, rmse=0.5, mx=4.0, **kw):
    sc = r.scene(mesh, field=field, tf=tf)
    frame = r.render(sc, cam, **kw)
    ref = render_reference(mesh, field, tf, cam, W, H)
    err = image_error(frame.image, ref)
    sc.release()
    assert ref[..., 3].max() > 0.05, "the view must show something"
    assert err["rmse_255"] <= rmse and err["max_255"] <= mx, err
    return err, frame


def test_slivers_needles_and_caps(r):
    mesh = sliver_mesh(2)
    mesh.add_field("f", np.sin(4 * mesh.points[:, 0]) + mesh.points[:, 2])
    tf = ramp(mesh, "f", 6.0)
    compare(r, mesh, "f", tf, Camera.orbit(mesh, 25, 15))
    # From this eye the squashed cells form visibility cycles (7 cells released):
    # no order is right for every ray there. Measured: RMSE 0.23/255, max 17.7/255
    # on 15 pixels, all on rays through the released cells.
    sc = r.scene(mesh, field="f", tf=tf)
    cam = Camera.orbit(mesh, 60, -10, perspective=True)
    frame = r.render(sc, cam, sort_backend="numpy")
    assert sc.last_sort.released > 0
    err = image_error(frame.image, render_reference(mesh, "f", tf, cam, W, H))
    sc.release()
    assert err["rmse_255"] <= 0.5 and err["max_255"] <= 25, err


def test_field_over_twelve_decades_with_a_log_scale(r):
    pts, tets = sorter.grid_tets(10)
    f = 10.0 ** (12 * np.linalg.norm(pts - 0.2, axis=1) / np.sqrt(3 * 0.8 ** 2) - 6)
    mesh = sorter.TetMesh(pts, tets, fields={"f": f})
    assert f.max() / f.min() > 1e11
    tf = ramp(mesh, "f", 8.0, scale="log")
    compare(r, mesh, "f", tf, Camera.orbit(mesh, 30, 20))


@pytest.mark.slow
def test_huge_and_sub_pixel_cells_in_one_view(r):
    rng = np.random.default_rng(5)
    cluster = 0.5 + 2e-3 * (rng.random((150, 3)) - 0.5)
    box = np.array(np.meshgrid(*[[-40.0, 40.0]] * 3)).reshape(3, -1).T + 0.5
    pts = np.vstack([cluster, box])
    f = np.concatenate([np.ones(len(cluster)), np.zeros(len(box))])
    mesh = sorter.TetMesh(pts, Delaunay(pts).simplices, drop_degenerate=True, fields={"f": f})
    cam = Camera.ortho((0.3, -0.2, -1), (0, 1, 0), (0.5, 0.5, 0.5), 0.02)
    # cells from 1e-4 to 80 units: sub-pixel next to > 100x the 255-pixel sprite limit
    tf = TransferFunction(s=[0.0, 0.5, 1.0], rgb=[[0.1, 0.4, 1], [0.3, 0.9, 0.3], [1, 0.3, 0.1]],
                          tau=[0.004, 2.0, 60.0])
    err, frame = compare(r, mesh, "f", tf, cam)
    assert frame.n_quads > 0 and frame.n_sprites > 0


def test_features_narrower_than_the_table_warn(renderer):
    # An even axis over the whole field range smears the 0.02 %-wide band; the
    # default axis (texels on the control points, over the band) resolves it.
    pts, tets = sorter.grid_tets(3)
    mesh = sorter.TetMesh(pts, tets, fields={"f": pts[:, 0] * 100})
    tf = TransferFunction(s=[0.0, 0.01, 0.02, 100.0], rgb=[[1, 0, 0]] * 4, tau=[0, 50, 0, 0])
    even = renderer(W, H, table_axis="uniform", integration="table")
    with pytest.warns(RuntimeWarning, match="smeared"):
        even.render(even.scene(mesh, field="f", tf=tf), Camera.default(mesh))
    r = renderer(W, H)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.render(r.scene(mesh, field="f", tf=tf), Camera.default(mesh))


def test_cells_behind_the_eye_and_across_the_near_plane(r):
    pts, tets = sorter.grid_tets(8)
    mesh = sorter.TetMesh(pts, tets, fields={"f": sorter.samples.seismic_field(pts)})
    tf = ramp(mesh, "f", 10.0)
    # the eye inside the mesh looking sideways: half the cells are behind it
    compare(r, mesh, "f", tf, Camera.perspective((0.5, 0.5, 0.5), (0.9, 0.6, 0.4), (0, 1, 0), 70))


@pytest.mark.parametrize("name, make", [("ring", ring), ("two blocks", two_blocks)])
def test_non_convex_meshes_need_the_exact_order(r, name, make):
    mesh = make()
    mesh.add_field("f", mesh.points[:, 1] + 0.5 * mesh.points[:, 0])
    tf = ramp(mesh, "f", 12.0)
    cam = Camera.orbit(mesh, 20, 35, perspective=True)
    err_exact, _ = compare(r, mesh, "f", tf, cam, sort_mode="exact", sort_backend="numpy")
    sc = r.scene(mesh, field="f", tf=tf)
    mpvo = r.render(sc, cam, sort_mode="mpvo", sort_backend="numpy")
    err_mpvo = image_error(mpvo.image, render_reference(mesh, "f", tf, cam, W, H))
    sc.release()
    # measured: exact ~0.03 RMSE; MPVO alone composites pieces in the wrong order
    assert err_mpvo["max_255"] > 4 * max(err_exact["max_255"], 1.0), (err_exact, err_mpvo)


def test_pinwheel_cycle_image_error_is_bounded(r):
    """Three sticks overlapping cyclically: no order is right for every ray.
    The exact mode releases one stick; the image is wrong only where the
    released stick overlaps the one it should be behind.  Measured at 96^2
    with this transfer function: RMSE ~6/255, max ~60/255 (opaque sticks)."""
    mesh = pinwheel()
    mesh.add_field("f", mesh.points[:, 2])
    tf = TransferFunction(s=[0.0, 1.0], rgb=[[1, 0.2, 0.1], [0.1, 0.3, 1.0]], tau=[30.0, 30.0])
    cam = Camera.ortho((0, 0, -1), (0, 1, 0), (0, 0, 0.5), 1.2)
    sc = r.scene(mesh, field="f", tf=tf)
    frame = r.render(sc, cam, sort_mode="exact", sort_backend="numpy")
    assert sc.last_sort.released > 0
    err = image_error(frame.image, render_reference(mesh, "f", tf, cam, W, H))
    sc.release()
    assert err["rmse_255"] < 15 and err["max_255"] < 255, err
