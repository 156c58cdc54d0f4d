import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from tetsprite import Camera
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets

BOX = np.array([[0.0, -1.0, 2.0], [2.0, 3.0, 3.0]])


def unit_vectors():
    return st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2)


def test_default_view_matches_contract():
    cam = Camera.default(BOX)
    assert cam.kind == "ortho"
    assert cam.view_dir == (0.0, 0.0, -1.0)
    assert cam.up == (0.0, 1.0, 0.0)
    assert cam.center == (1.0, 1.0, 2.5)
    assert cam.half_height == pytest.approx(0.5 * math.sqrt(4 + 16 + 1))


def test_default_accepts_a_mesh():
    points, tets = grid_tets(2, bounds=((0, 0, 0), (2, 4, 6)))
    cam = Camera.default(TetMesh(points, tets))
    assert cam.center == (1.0, 2.0, 3.0)
    assert cam.half_height == pytest.approx(0.5 * math.sqrt(56))


def test_ortho_rays_follow_contract_formula():
    cam = Camera.ortho((0, 0, -2), (0, 1, 0), (1, 2, 3), 0.5)
    o, d = cam.rays(4, 2)
    assert o.shape == d.shape == (2, 4, 3)
    assert o.dtype == d.dtype == np.float64
    right, upp = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    for j in range(2):
        for i in range(4):
            x = ((i + 0.5) / 4 * 2 - 1) * 0.5 * 2.0
            y = (1 - (j + 0.5) / 2 * 2) * 0.5
            np.testing.assert_allclose(o[j, i], np.array([1, 2, 3]) + x * right + y * upp)
    np.testing.assert_array_equal(d, np.broadcast_to([0.0, 0.0, -1.0], d.shape))
    # row 0 is the top of the image, column 0 the left
    assert o[0, 0, 1] > o[1, 0, 1] and o[0, 0, 0] < o[0, 3, 0]


def test_perspective_rays_follow_contract_formula():
    cam = Camera.perspective((0, 0, 5), (0, 0, 0), (0, 1, 0), 90)
    o, d = cam.rays(3, 3)
    np.testing.assert_array_equal(o, np.broadcast_to([0.0, 0.0, 5.0], o.shape))
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    np.testing.assert_allclose(d[1, 1], [0, 0, -1], atol=1e-15)
    # pixel (0, 0): x = -2/3, y = +2/3 times tan(45) = 1
    v = np.array([-2 / 3, 2 / 3, -1.0])
    np.testing.assert_allclose(d[0, 0], v / np.linalg.norm(v))


@settings(max_examples=40, deadline=None)
@given(unit_vectors(), unit_vectors())
def test_basis_is_orthonormal_and_right_handed(v, u):
    v, u = np.array(v), np.array(u)
    sine = np.linalg.norm(np.cross(v / np.linalg.norm(v), u / np.linalg.norm(u)))
    if sine < 1e-9:
        with pytest.raises(ValueError, match="parallel"):
            Camera.ortho(v, u, (0, 0, 0), 1)
        return
    assume(sine > 1e-6)
    cam = Camera.ortho(v, u, (0, 0, 0), 1)
    r, up, f = cam.basis()
    m = np.stack([r, up, f])
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.cross(r, up), -f, atol=1e-12)
    np.testing.assert_allclose(f, v / np.linalg.norm(v))
    assert np.dot(up, u) > 0


def test_orbit_zero_is_default_and_rotations_are_right_handed():
    assert Camera.orbit(BOX, 0, 0) == Camera.default(BOX)
    c90 = Camera.orbit(BOX, 90, 0)
    np.testing.assert_allclose(c90.view_dir, [-1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(c90.up, [0, 1, 0], atol=1e-15)
    top = Camera.orbit(BOX, 0, 90)
    np.testing.assert_allclose(top.view_dir, [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(top.up, [0, 0, -1], atol=1e-15)
    for az, el in [(10, 20), (200, -45), (-30, 89)]:
        cam = Camera.orbit(BOX, az, el)
        assert abs(np.dot(cam.view_dir, cam.up)) < 1e-12
        assert cam.center == Camera.default(BOX).center


def test_perspective_orbit_frames_the_box():
    for az, el in [(0, 0), (35, 20), (120, -60)]:
        cam = Camera.orbit(BOX, az, el, perspective=True)
        assert cam.kind == "perspective" and cam.fov_y == 30
        np.testing.assert_allclose(cam.target, Camera.default(BOX).center)
        m = cam.view_projection(64, 64, bounds=BOX)
        corners = np.array([[BOX[(k >> a) & 1, a] for a in range(3)] for k in range(8)])
        clip = np.c_[corners, np.ones(8)] @ m.T
        ndc = clip[:, :3] / clip[:, 3:]
        assert (clip[:, 3] > 0).all()
        assert (np.abs(ndc) <= 1).all()


def test_ortho_view_projection_maps_rays_to_pixel_centres():
    cam = Camera.orbit(BOX, 40, 25)
    w, h = 6, 4
    m = cam.view_projection(w, h, bounds=BOX)
    o, d = cam.rays(w, h)
    for t in (-1.0, 0.0, 0.7):
        p = o + t * d
        clip = np.c_[p.reshape(-1, 3), np.ones(w * h)] @ m.T
        ndc = (clip[:, :3] / clip[:, 3:]).reshape(h, w, 3)
        np.testing.assert_allclose(ndc[..., 0], np.broadcast_to((np.arange(w) + 0.5) / w * 2 - 1, (h, w)),
                                   atol=1e-12)
        np.testing.assert_allclose(ndc[..., 1], np.broadcast_to((1 - (np.arange(h) + 0.5) / h * 2)[:, None],
                                                                (h, w)), atol=1e-12)
    near, far = cam.depth_range(BOX)
    corners = np.array([[BOX[(k >> a) & 1, a] for a in range(3)] for k in range(8)])
    z = (np.c_[corners, np.ones(8)] @ m.T)[:, 2]
    assert (np.abs(z) < 1).all() and z.min() < -0.99 and z.max() > 0.99
    mm = cam.view_projection(w, h, near=-2.0, far=3.0)
    c = np.array(cam.center)
    f = np.array(cam.view_dir)
    for depth, want in ((-2.0, -1.0), (3.0, 1.0), (0.5, 0.0)):
        assert (mm @ np.r_[c + depth * f, 1])[2] == pytest.approx(want)


def test_perspective_view_projection_maps_rays_to_pixel_centres():
    cam = Camera.perspective((3, 2, 7), (1, 1, 2.5), (0.2, 1, 0), 50)
    w, h = 5, 7
    m = cam.view_projection(w, h, near=0.5, far=20.0)
    o, d = cam.rays(w, h)
    prev = None
    for t in (0.6, 2.0, 10.0):
        p = o + t * d
        clip = np.c_[p.reshape(-1, 3), np.ones(w * h)] @ m.T
        ndc = (clip[:, :3] / clip[:, 3:]).reshape(h, w, 3)
        np.testing.assert_allclose(ndc[..., 0], np.broadcast_to((np.arange(w) + 0.5) / w * 2 - 1, (h, w)),
                                   atol=1e-12)
        np.testing.assert_allclose(ndc[..., 1], np.broadcast_to((1 - (np.arange(h) + 0.5) / h * 2)[:, None],
                                                                (h, w)), atol=1e-12)
        if prev is not None:
            assert (ndc[..., 2] > prev).all()
        prev = ndc[..., 2]
    f = np.array(cam.view_dir)
    e = np.array(cam.eye)
    for depth, want in ((0.5, -1.0), (20.0, 1.0)):
        clip = m @ np.r_[e + depth * f, 1]
        assert clip[2] / clip[3] == pytest.approx(want)


def test_sort_args_and_local_translation():
    ortho = Camera.orbit(BOX, 30, 10)
    persp = Camera.orbit(BOX, 30, 10, perspective=True)
    assert set(ortho.sort_args()) == {"view_dir"}
    np.testing.assert_allclose(ortho.sort_args()["view_dir"], ortho.view_dir)
    assert set(persp.sort_args()) == {"eye"}
    np.testing.assert_allclose(persp.sort_args()["eye"], persp.eye)
    points, tets = grid_tets(2, bounds=((1e6, 1e6, 0), (1e6 + 1, 1e6 + 1, 1)))
    mesh = TetMesh(points, tets)
    cam = Camera.default(mesh)
    local = cam.to_local(mesh)
    np.testing.assert_allclose(local.center, [0, 0, 0], atol=1e-9)
    o, d = cam.rays(3, 2)
    lo, ld = local.rays(3, 2)
    np.testing.assert_allclose(lo + mesh.offset, o)
    np.testing.assert_array_equal(ld, d)
    p = Camera.perspective((1, 2, 3), (0, 0, 0), (0, 1, 0), 40).translated((1, 1, 1))
    assert p.eye == (2.0, 3.0, 4.0) and p.target == (1.0, 1.0, 1.0)


@pytest.mark.parametrize("make, message", [
    (lambda: Camera.ortho((0, 0, 0), (0, 1, 0), (0, 0, 0), 1), "zero length"),
    (lambda: Camera.ortho((0, 0, -1), (0, 0, 3), (0, 0, 0), 1), "parallel"),
    (lambda: Camera.ortho((0, 0, -1), (0, 1, 0), (0, 0, 0), 0), "half_height"),
    (lambda: Camera.ortho((0, 0, -1), (0, 1, 0), (0, 0, 0), -2), "half_height"),
    (lambda: Camera.ortho((0, 0, -1), (0, 1, 0), (0, np.nan, 0), 1), "finite"),
    (lambda: Camera.ortho((0, -1), (0, 1, 0), (0, 0, 0), 1), "3 numbers"),
    (lambda: Camera.perspective((0, 0, 1), (0, 0, 0), (0, 1, 0), 0), "fov_y"),
    (lambda: Camera.perspective((0, 0, 1), (0, 0, 0), (0, 1, 0), 180), "fov_y"),
    (lambda: Camera.perspective((0, 0, 1), (0, 0, 1), (0, 1, 0), 40), "coincide"),
    (lambda: Camera.perspective((0, 5, 0), (0, 0, 0), (0, 1, 0), 40), "parallel"),
    (lambda: Camera.default(np.zeros((2, 3))), "single point"),
    (lambda: Camera.default(np.zeros((3, 3))), "bounds"),
    (lambda: Camera.default(BOX).rays(0, 4), "width"),
    (lambda: Camera.default(BOX).view_projection(4, 4), "near and far"),
    (lambda: Camera.default(BOX).view_projection(4, 4, near=1, far=1), "near < far"),
    (lambda: Camera.orbit(BOX, 0, 0, perspective=True).view_projection(4, 4, near=0, far=1), "> 0"),
])
def test_bad_input_raises_clear_errors(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_immutable_hashable_and_readable():
    cam = Camera.default(BOX)
    with pytest.raises(AttributeError):
        cam.half_height = 3
    assert cam == Camera.default(BOX) and hash(cam) == hash(Camera.default(BOX))
    assert cam != Camera.orbit(BOX, 1, 0)
    assert repr(cam) == ("Camera.ortho(view_dir=(0, 0, -1), up=(0, 1, 0), center=(1, 1, 2.5), "
                         "half_height=2.29129)")
    assert repr(Camera.perspective((0, 0, 5), (0, 0, 0), (0, 1, 0), 45)) == \
        "Camera.perspective(eye=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), fov_y=45)"


# ---------------------------------------------------------------- the one view model
def test_projection_types_and_validation():
    from tetsprite.sorter.view import Orthographic, Perspective, Projection
    o = Projection.of(view_dir=(0, 0, -2))
    assert isinstance(o, Orthographic) and o.direction == (0.0, 0.0, -1.0) and o.kernel_kind == 0
    p = Projection.of(eye=(1, 2, 3))
    assert isinstance(p, Perspective) and p.kernel_kind == 1
    assert p.local((1, 1, 1)).eye == (0.0, 1.0, 2.0) and o.local((5, 5, 5)) is o
    huge = Projection.of(view_dir=(1e308, 1e308, 0))       # no overflow in the norm
    np.testing.assert_allclose(huge.direction, [2 ** -0.5, 2 ** -0.5, 0], rtol=1e-15)
    tiny = Projection.of(view_dir=(0, 5e-324, 0))
    assert tiny.direction == (0.0, 1.0, 0.0)
    far = Projection.of(eye=(1e308,) * 3, center=(0.5, 0.5, 0.5), radius=0.9)
    assert isinstance(far, Orthographic)                     # parallel rays to float64 precision
    np.testing.assert_allclose(far.direction, [-(3 ** -0.5)] * 3, rtol=1e-15)
    near = Projection.of(eye=(1e6, 0, 0), center=(0, 0, 0), radius=1.0)
    assert isinstance(near, Perspective)
    for bad, msg in [(dict(), "exactly one"), (dict(view_dir=(0, 0, 0)), "zero vector"),
                     (dict(view_dir=(np.inf, 0, 0)), "finite"), (dict(eye=(np.nan, 0, 0)), "finite"),
                     (dict(view_dir=(1, 2)), "3 numbers")]:
        with pytest.raises(ValueError, match=msg):
            Projection.of(**bad)


def test_camera_types_dicts_and_framing():
    from tetsprite.sorter.view import Camera, OrthoCamera, PerspectiveCamera, default_up
    o = Camera.default(BOX)
    p = Camera.orbit(BOX, 30, 20, perspective=True)
    assert isinstance(o, OrthoCamera) and isinstance(p, PerspectiveCamera)
    assert o.kind == "ortho" and p.kind == "perspective"
    for cam in (o, p):
        assert Camera.from_dict(cam.to_dict()) == cam
    assert default_up((0, 0, -1)) == (0.0, 1.0, 0.0) and default_up((0, -1, 0.1)) == (0.0, 0.0, 1.0)
    f = Camera.framing(BOX, view_dir=(0, -1, 0))              # looking down y: z is up
    assert f.up == (0.0, 0.0, 1.0) and f.half_height == pytest.approx(o.half_height)
    wide = Camera.framing(BOX, view_dir=(1, 0, 0), aspect=0.5)
    assert wide.half_height == pytest.approx(2 * o.half_height)
    e = Camera.framing(BOX, eye=(10, 10, 10))
    r = 0.5 * np.linalg.norm(BOX[1] - BOX[0])
    d = np.linalg.norm(np.array([10, 10, 10]) - BOX.mean(axis=0))
    assert e.fov_y == pytest.approx(2 * np.degrees(np.arcsin(r / d)))


@pytest.mark.parametrize("perspective", [False, True])
def test_pixel_grid_and_local_frame_agree_with_the_camera(perspective):
    from tetsprite.sorter.view import PixelGrid
    cam = Camera.orbit(BOX, 40, -25, perspective=perspective)
    grid = PixelGrid(cam, 5, 3)
    o, d, tmin = grid.rays()
    co, cd = cam.rays(5, 3)
    np.testing.assert_array_equal(o, co.reshape(-1, 3))
    np.testing.assert_array_equal(d, cd.reshape(-1, 3))
    assert tmin == cam.ray_tmin()
    # every ray's points project back to its own pixel centre
    x, y, z = grid.project(o + 2.0 * d)
    np.testing.assert_allclose(x, np.tile(np.arange(5) + 0.5, 3), atol=1e-9)
    np.testing.assert_allclose(y, np.repeat(np.arange(3) + 0.5, 5), atol=1e-9)
    offset = np.array([1.0, -2.0, 0.5])
    lf = grid.local_frame(offset)
    assert lf.perspective == perspective and (lf.width, lf.height) == (5, 3)
    np.testing.assert_allclose(lf.origin, grid.origin - offset)
    np.testing.assert_allclose(np.stack([lf.right, lf.up, lf.forward]), np.stack(cam.basis()))
    assert (lf.sx, lf.sy) == pytest.approx(grid.half_extent)
    (k, v), = grid.view.items()
    assert k == ("eye" if perspective else "view_dir")
    np.testing.assert_array_equal(v, cam.eye if perspective else cam.view_dir)


def test_dot3_is_the_matrix_vector_product_without_the_blas():
    from tetsprite.sorter.view.vectors import dot3
    rng = np.random.default_rng(5)
    p = rng.normal(size=(1000, 3)) * 1e3
    v = np.array([0.3, -0.5, 0.8])
    assert np.allclose(dot3(p, v), p @ v, rtol=1e-13, atol=1e-9)
    assert dot3(p[0], v).shape == () and dot3(p.reshape(10, 100, 3), v).shape == (10, 100)
    assert dot3(p.astype(np.float32), v).dtype == np.float64
