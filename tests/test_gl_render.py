"""Full-pipeline images against the exact reference (renderer.reference).

Tolerance (CONTRACT.md units, over the four channels): RMSE <= 0.5/255 and
max <= 4/255, on llvmpipe at 128 x 128. The references are recomputed in
memory for each test run (a few seconds); nothing is cached on disk. On a
failure the two images and their difference are written to pytest's tmp dir.
"""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from tetsprite import Camera
from tetsprite.renderer.image import image_error, save_png
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.draw import Renderer
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field

pytestmark = pytest.mark.gl

W = H = 128
RMSE, MAX = 0.5, 4.0


# ---------------------------------------------------------------- meshes
def delaunay_mesh():
    rng = np.random.default_rng(20060130)
    p = rng.random((500, 3))
    f = np.sin(3 * p[:, 0]) * np.cos(2 * p[:, 1]) + p[:, 2]
    return TetMesh(p, Delaunay(p).simplices, fields={"f": f}, drop_degenerate=True)


def seismic_mesh(n=16, scheme=5):
    pts, tets = grid_tets(n, scheme=scheme)
    s = seismic_field(pts)
    return TetMesh(pts, tets, fields={"seismic": s, "later": seismic_field(pts, source=(0.7, 0.2, 0.4))})


MESHES = {"delaunay": delaunay_mesh, "grid5": seismic_mesh, "grid6": lambda: seismic_mesh(10, 6)}
_cache = {}


def mesh_of(name):
    if name not in _cache:
        _cache[name] = MESHES[name]()
    return _cache[name]


def tf_of(mesh, field, tau=8.0, **kw):
    v = mesh.field(field)
    return TransferFunction.from_colormap("viridis", field_range=(float(v.min()), float(v.max())),
                                          tau_max=tau, **kw)


def reference(mesh_name, field, tf, cam):
    key = (mesh_name, field, tf.key(), repr(cam))
    if key not in _cache:
        _cache[key] = render_reference(mesh_of(mesh_name), field, tf, cam, W, H)
    return _cache[key]


def check(img, ref, tmp_path, name, rmse=RMSE, mx=MAX):
    err = image_error(img, ref)
    if err["rmse_255"] > rmse or err["max_255"] > mx:
        save_png(img, tmp_path / f"{name}-gl.png")
        save_png(ref, tmp_path / f"{name}-ref.png")
        save_png(np.clip(np.abs(img - ref) * 20, 0, 1), tmp_path / f"{name}-diff20x.png")
    assert err["rmse_255"] <= rmse and err["max_255"] <= mx, (name, err)
    return err


# ---------------------------------------------------------------- fixtures
@pytest.fixture
def gl(renderer):
    """Renderers of this module's size by fragment algorithm (conftest's GL fixture)."""
    def get(fragment="planes", **kw):
        return renderer(W, H, fragment=fragment, **kw)
    return get


CASES = {
    "delaunay-ortho": ("delaunay", "f", lambda m: Camera.orbit(m, 20, 30)),
    "delaunay-persp": ("delaunay", "f", lambda m: Camera.orbit(m, 20, 30, perspective=True)),
    "grid5-default": ("grid5", "seismic", Camera.default),
    "grid5-orbit-persp": ("grid5", "seismic", lambda m: Camera.orbit(m, 35, 20, perspective=True)),
    # Zoomed in: every cell is far over the 255-pixel sprite limit.
    "grid5-zoom": ("grid5", "seismic",
                   lambda m: Camera.ortho((0.2, -0.3, -1), (0, 1, 0), (0.4, 0.5, 0.5), 0.012)),
    # Eye close to the surface: sprites and quads interleaved in the order.
    "grid5-near": ("grid5", "seismic",
                   lambda m: Camera.perspective((0.45, 0.55, 1.06), (0.5, 0.45, 0.0), (0, 1, 0), 50)),
    # Eye inside the mesh: cells cross the eye plane, rays start at t = 0.
    "grid5-inside": ("grid5", "seismic",
                     lambda m: Camera.perspective((0.41, 0.47, 0.53), (0.9, 0.2, 0.1), (0, 1, 0), 75)),
}


@pytest.mark.parametrize("fragment", ["planes", "paper"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_matches_the_exact_reference(gl, tmp_path, case, fragment):
    mesh_name, field, make_cam = CASES[case]
    mesh = mesh_of(mesh_name)
    cam = make_cam(mesh)
    tf = tf_of(mesh, field, tau=12.0 if mesh_name == "grid5" else 6.0)
    r = gl(fragment)
    sc = r.scene(mesh, field=field, tf=tf)
    frame = r.render(sc, cam, sort_backend="numpy")
    check(frame.image, reference(mesh_name, field, tf, cam), tmp_path, f"{case}-{fragment}")
    if case == "grid5-zoom":
        assert frame.n_sprites == 0 and frame.n_quads > 0
    if case == "grid5-near":
        assert frame.n_sprites > 0 and frame.n_quads > 0
    if case == "grid5-inside":
        assert frame.n_quads > 0
    sc.release()


def test_faces_seen_edge_on_are_counted_once(gl, tmp_path):
    """Axis-aligned view of a six-tet grid: the hexes' diagonal faces x = y hold
    whole rows of pixel rays (and the eye of the perspective view)."""
    mesh = mesh_of("grid6")
    tf = tf_of(mesh, "seismic", tau=12.0)
    r = gl("planes")
    sc = r.scene(mesh, field="seismic", tf=tf)
    lo, hi = mesh.bounds
    c = 0.5 * (lo + hi)
    for cam in (Camera.default(mesh),
                Camera.perspective(c + [0, 0, 1.2], c, (0, 1, 0), 60)):
        img = r.render(sc, cam, sort_backend="numpy").image
        check(img, reference("grid6", "seismic", tf, cam), tmp_path, f"grid6-{cam.kind}")
    sc.release()


def test_set_field_moves_only_the_scalars_and_matches_the_reference(gl, tmp_path):
    mesh = mesh_of("grid5")
    tf = tf_of(mesh, "seismic", tau=12.0)
    cam = Camera.orbit(mesh, -40, 25)
    r = gl("planes")
    sc = r.scene(mesh, field="seismic", tf=tf)
    first = r.render(sc, cam, sort_backend="numpy").image
    resident = sc.bytes_resident
    sc.set_field("later")
    assert sc.bytes_field == 4 * mesh.n_points
    assert sc.bytes_resident == resident and sc.field == "later"
    second = r.render(sc, cam, sort_backend="numpy").image
    assert image_error(first, second)["max_255"] > 20
    check(second, reference("grid5", "later", tf, cam), tmp_path, "set-field")
    # Values instead of a name; back to the first field.
    sc.set_field(np.array(mesh.field("seismic")))
    assert sc.field is None
    np.testing.assert_allclose(r.render(sc, cam, sort_backend="numpy").image, first, atol=1e-6)
    with pytest.raises(ValueError, match="one value per point"):
        sc.set_field(np.zeros(3))
    sc.release()


def test_set_tf_reuses_cached_tables(gl, tmp_path):
    mesh = mesh_of("delaunay")
    tf1, tf2 = tf_of(mesh, "f", tau=6.0), tf_of(mesh, "f", tau=3.0, opacity="flat")
    cam = Camera.orbit(mesh, 60, 10)
    r = gl("planes")
    sc = r.scene(mesh, field="f", tf=tf1)
    first = sc.table
    sc.set_tf(tf2)
    assert sc.table is not first and sc.tf is tf2
    check(r.render(sc, cam, sort_backend="numpy").image, reference("delaunay", "f", tf2, cam),
          tmp_path, "set-tf")
    sc.set_tf(TransferFunction(tf1.s, tf1.rgb, tf1.tau))     # equal function, same key
    assert sc.table is first
    sc.release()


def test_paper_layout_draws_the_same_image(gl):
    mesh = mesh_of("delaunay")
    tf = tf_of(mesh, "f", tau=6.0)
    cam = Camera.orbit(mesh, 10, -20, perspective=True)
    r = gl("planes")
    a = r.scene(mesh, field="f", tf=tf)
    b = r.scene(mesh, field="f", tf=tf, layout="paper")
    assert b.bytes_resident == 64 * mesh.n_cells
    ia = r.render(a, cam, sort_backend="numpy").image
    ib = r.render(b, cam, sort_backend="numpy").image
    np.testing.assert_array_equal(ia, ib)
    b.set_field(mesh.field("f") * 0.5)
    assert b.bytes_field == 16 * mesh.n_cells
    a.release()
    b.release()


def test_culling_leaves_the_image_unchanged(gl):
    mesh = mesh_of("grid5")
    # Extinction only on a band of values: most cells are invisible.
    tf = tf_of(mesh, "seismic", tau=30.0, opacity="band", band_center=0.45, band_width=0.3)
    r = gl("planes")
    sc = r.scene(mesh, field="seismic", tf=tf)
    assert 0 < sc.n_visible < mesh.n_cells
    zoom = Camera.ortho((0.2, -0.3, -1), (0, 1, 0), (0.3, 0.6, 0.5), 0.15)
    for cam in (Camera.orbit(mesh, 30, 20), Camera.orbit(mesh, 30, 20, perspective=True), zoom):
        order = sc.sort(cam, backend="numpy")
        culled = r.render(sc, cam, order=order)
        full = r.render(sc, cam, order=order, cull=False)
        assert culled.n_culled_tf == mesh.n_cells - sc.n_visible
        assert culled.n_drawn == mesh.n_cells - culled.n_culled_tf - culled.n_culled_view
        assert full.n_drawn == mesh.n_cells and full.n_culled_tf == 0
        assert culled.bytes_uploaded < full.bytes_uploaded
        # Not bit-identical: without culling, the table's linear filtering
        # leaks a little of a neighbouring texel's extinction into cells whose
        # values have none (most where cells are large on screen: the zoom).
        np.testing.assert_allclose(culled.image, full.image, atol=2e-3)
    assert culled.n_culled_view > 0
    sc.release()


@pytest.mark.parametrize("below", [0.0, 0.7])
def test_log_scale_transfer_function(gl, tmp_path, below):
    """Field spanning three decades (``below`` of them under the first control
    point, where the function is held constant)."""
    mesh = mesh_of("delaunay")
    x = mesh.local_points[:, 0]
    values = 10.0 ** (3 * (x - x.min()) / np.ptp(x) - below)
    tf = TransferFunction.from_colormap("viridis", field_range=(1.0, 1000.0), tau_max=6.0,
                                        scale="log")
    cam = Camera.orbit(mesh, 25, 15)
    r = gl("planes")
    sc = r.scene(mesh, values=values, tf=tf)
    img = r.render(sc, cam, sort_backend="numpy").image
    ref = render_reference(mesh, values, tf, cam, W, H)
    check(img, ref, tmp_path, f"log-scale-{below}")
    sc.release()


def test_far_from_origin_renders_like_near_the_origin(gl):
    base = mesh_of("delaunay")
    shift = np.array([3e6, -2e6, 1e6])
    far = TetMesh(base.points + shift, base.tets, fields={"f": base.field("f")})
    tf = tf_of(base, "f", tau=6.0)
    cam = Camera.orbit(base, 40, 10, perspective=True)
    r = gl("planes")
    a, b = r.scene(base, field="f", tf=tf), r.scene(far, field="f", tf=tf)
    ia = r.render(a, cam, sort_backend="numpy").image
    ib = r.render(b, cam.translated(shift), sort_backend="numpy").image
    assert image_error(ia, ib)["max_255"] < 0.5
    a.release()
    b.release()


def test_frame_reports_its_costs(gl):
    mesh = mesh_of("delaunay")
    tf = tf_of(mesh, "f")
    r = gl("planes")
    sc = r.scene(mesh, field="f", tf=tf)
    frame = r.render(sc, sort_backend="numpy")   # default camera
    assert {"sort", "cull", "upload", "draw", "readback", "total"} <= set(frame.timings)
    assert frame.timings["total"] >= frame.timings["draw"] > 0
    assert frame.n_drawn == mesh.n_cells == frame.n_sprites + frame.n_quads
    assert 4 * frame.n_drawn <= frame.bytes_uploaded < 4 * frame.n_drawn + 1024
    assert frame.image.shape == (H, W, 4) and frame.image.dtype == np.float32
    assert frame.image[..., 3].max() > 0.1 and frame.image.min() >= 0
    assert "sort" in repr(frame)
    with pytest.raises(ValueError, match="outside"):
        r.render(sc, order=[mesh.n_cells])
    empty = r.render(sc, order=np.zeros(0, np.int32))
    assert empty.n_drawn == 0 and not empty.image.any()
    sc.release()


def test_null_programs_cover_the_sprites(gl):
    mesh = mesh_of("delaunay")
    tf = tf_of(mesh, "f")
    for kw in ({"fragment": "null"}, {"fragment": "null", "vertex": "null"}):
        r = gl(**kw)
        sc = r.scene(mesh, field="f", tf=tf)
        img = r.render(sc, sort_backend="numpy").image
        assert img.max() == 1.0 and set(np.unique(img[..., 3])) <= {0.0, 1.0}
        sc.release()
    with pytest.raises(ValueError, match="fragment='null'"):
        Renderer(8, 8, vertex="null", fragment="planes")


def test_release_and_context_manager():
    mesh = mesh_of("delaunay")
    with Renderer(16, 16) as r:
        sc = r.scene(mesh, field="f", tf=tf_of(mesh, "f"))
        r.render(sc, sort_backend="numpy")
        assert r.error == "GL_NO_ERROR"
    with pytest.raises(RuntimeError, match="released"):
        r.render(sc)
    with pytest.raises(ValueError, match="framebuffer"):
        Renderer(8, 8, framebuffer="rgb9")
