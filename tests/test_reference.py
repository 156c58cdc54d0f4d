import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy.spatial import Delaunay

from tetsprite import Camera
from tetsprite.renderer.exact import camera_ray_cells, ray_cells, render_reference, tet_planes
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets

UNIT_TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
COLOUR = np.array([0.2, 0.5, 0.9])


def constant_tf(tau, colour=COLOUR):
    return TransferFunction([0, 1], [colour, colour], [tau, tau])


def cube_delaunay(n_inner, seed):
    """A Delaunay mesh of the unit cube: its 8 corners plus random inner points."""
    rng = np.random.default_rng(seed)
    corners = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], dtype=float)
    pts = np.vstack([corners, rng.uniform(0.05, 0.95, (n_inner, 3))])
    return pts, Delaunay(pts).simplices


def box_chord(o, d, lo=0.0, hi=1.0):
    """Entry and exit parameters of the line o + t d through the box [lo, hi]^3."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    t_in = np.nanmax(np.where(d != 0, np.minimum(t1, t2), -np.inf))
    t_out = np.nanmin(np.where(d != 0, np.maximum(t1, t2), np.inf))
    inside = np.all((d != 0) | ((o >= lo) & (o <= hi)))
    return (t_in, t_out) if inside and t_in < t_out else None


def brute_force_ray(mesh, values, tf, o, d, t0, t1, n=4000):
    """March the ray in small steps, locate each sample's tet by barycentric
    coordinates, and sum the emission-absorption integral (midpoint rule)."""
    p = mesh.points[mesh.tets]                                    # (m, 4, 3)
    inv = np.linalg.inv(np.transpose(p[:, 1:] - p[:, :1], (0, 2, 1)))
    h = (t1 - t0) / n
    t = t0 + (np.arange(n) + 0.5) * h
    s = np.full(n, np.nan)
    for c in range(0, n, 2000):
        x = o + t[c:c + 2000, None] * d
        lam = np.einsum("mij,kmj->kmi", inv, x[:, None, :] - p[None, :, 0])
        bary = np.concatenate([1 - lam.sum(-1, keepdims=True), lam], axis=-1)   # (k, m, 4)
        inside = (bary >= -1e-12).all(-1)
        has = inside.any(1)
        cell = inside.argmax(1)
        b = bary[np.arange(len(x)), cell]
        s[c:c + 2000] = np.where(has, (b * values[mesh.tets[cell]]).sum(-1), np.nan)
    ok = ~np.isnan(s)
    rgb, tau = tf.evaluate(np.where(ok, s, 0.0))
    tau = np.where(ok, tau, 0.0)
    od = np.cumsum(tau * h) - 0.5 * tau * h
    colour = (rgb * (tau * np.exp(-od) * h)[:, None]).sum(0)
    return np.r_[colour, -math.expm1(-(tau * h).sum())]


# ---------------------------------------------------------------- hand-computed
@pytest.mark.parametrize("view", [(0, 0, -1), (0, 0, 1)])
def test_single_tet_constant_field(view):
    mesh = TetMesh(UNIT_TET, [[0, 1, 2, 3]], fields={"f": np.full(4, 0.5)})
    cam = Camera.ortho(view, (0, 1, 0), (0.5, 0.5, 0.5), 0.5)
    img = render_reference(mesh, "f", constant_tf(2.0), cam, 16, 16)
    assert img.shape == (16, 16, 4) and img.dtype == np.float32
    o, _ = cam.rays(16, 16)
    x, y = o[..., 0], o[..., 1]
    L = np.clip(1 - x - y, 0, None)                 # chord of a vertical line through the tet
    alpha = 1 - np.exp(-2.0 * L)
    np.testing.assert_allclose(img[..., 3], alpha, atol=1e-6)
    np.testing.assert_allclose(img[..., :3], alpha[..., None] * COLOUR, atol=1e-6)


def test_single_tet_perspective_chord():
    mesh = TetMesh(UNIT_TET, [[0, 1, 2, 3]], fields={"f": np.zeros(4)})
    cam = Camera.perspective((0.2, 0.2, 3.0), (0.2, 0.2, 0.0), (0, 1, 0), 20)
    img = render_reference(mesh, "f", constant_tf(1.5), cam, 9, 9)
    o, d = cam.rays(9, 9)
    # The tet is x >= 0, y >= 0, z >= 0, x + y + z <= 1: clip each ray by hand.
    t_in = (1 - o.sum(-1)) / d.sum(-1)               # every ray descends through x + y + z = 1
    with np.errstate(divide="ignore"):
        exits = [np.where(d[..., k] < 0, -o[..., k] / d[..., k], np.inf) for k in range(3)]
        enters = [np.where(d[..., k] > 0, -o[..., k] / d[..., k], -np.inf) for k in range(3)]
    t_in = np.maximum(t_in, np.max(enters, axis=0))
    t_out = np.min(exits, axis=0)
    L = np.clip(t_out - t_in, 0, None)
    assert (L > 0).sum() > 10 and (L == 0).sum() > 10
    np.testing.assert_allclose(img[..., 3], 1 - np.exp(-1.5 * L), atol=1e-6)


@pytest.mark.parametrize("scheme", [5, 6])
def test_slab_with_rays_through_every_grid_line(scheme):
    # 8 x 8 x 4 grid of [0,1]^2 x [0,0.5]; pixel centres at x, y = (2i+1-8)/8 + 0.5 hit
    # grid lines, edges and vertices exactly, and vertical faces are edge-on.
    points, tets = grid_tets(8, 8, 4, scheme=scheme, bounds=((0, 0, 0), (1, 1, 0.5)))
    mesh = TetMesh(points, tets, fields={"f": np.zeros(len(points))})
    cam = Camera.ortho((0, 0, -1), (0, 1, 0), (0.5, 0.5, 0.25), 1.0)
    img = render_reference(mesh, "f", constant_tf(3.0), cam, 8, 8)
    alpha = 1 - math.exp(-1.5)
    inner = np.zeros((8, 8), bool)
    inner[2:6, 2:6] = True                            # centres 0.125 .. 0.875
    np.testing.assert_allclose(img[inner][:, 3], alpha, atol=1e-6)
    np.testing.assert_allclose(img[inner][:, :3], np.tile(alpha * COLOUR, (16, 1)), atol=1e-6)
    assert (img[~inner] == 0).all()
    starts, cells, t0, t1 = camera_ray_cells(mesh, cam, 8, 8)
    for r in np.flatnonzero(inner.ravel()):
        a, b = starts[r], starts[r + 1]
        np.testing.assert_array_equal(t1[a:b - 1], t0[a + 1:b])    # watertight, bit for bit
        assert t1[b - 1] - t0[a] == pytest.approx(0.5, abs=1e-12)
        assert len(np.unique(cells[a:b])) == b - a


def test_slab_from_every_side_and_oblique():
    points, tets = grid_tets(3, 3, 2, scheme=6, bounds=((-5, -5, 0), (5, 5, 0.4)))
    mesh = TetMesh(points, tets, fields={"f": np.zeros(len(points))})
    tf = constant_tf(2.0)
    for view in [(0, 0, -1), (0, 0, 1), (0.3, -0.2, -1), (-0.5, 0.5, 0.8)]:
        v = np.array(view) / np.linalg.norm(view)
        cam = Camera.ortho(view, (0, 1, 0), (0, 0, 0.2), 1.0)
        img = render_reference(mesh, "f", tf, cam, 6, 5)
        np.testing.assert_allclose(img[..., 3], 1 - math.exp(-2.0 * 0.4 / abs(v[2])), atol=1e-6)


def test_eye_inside_the_mesh_integrates_only_ahead():
    points, tets = grid_tets(6, 6, 4, scheme=5, bounds=((-3, -3, 0), (3, 3, 1)))
    mesh = TetMesh(points, tets, fields={"f": np.zeros(len(points))})
    cam = Camera.perspective((0.1, 0.2, 0.7), (0.1, 0.2, 0.0), (0, 1, 0), 60)
    img = render_reference(mesh, "f", constant_tf(1.0), cam, 7, 5)
    _, d = cam.rays(7, 5)
    L = 0.7 / -d[..., 2]                             # down to z = 0, never through the sides
    np.testing.assert_allclose(img[..., 3], 1 - np.exp(-L), atol=1e-6)
    np.testing.assert_allclose(img[..., :3], (1 - np.exp(-L))[..., None] * COLOUR, atol=1e-6)


def test_two_disjoint_blocks_composite_in_depth_order():
    # Block A in z [0, 0.3] with field 0 (red, tau 1), block B in z [0.6, 1] with
    # field 1 (blue, tau 3), one mesh, not convex, not connected.
    pa, ta = grid_tets(2, 2, 1, bounds=((0, 0, 0), (1, 1, 0.3)))
    pb, tb = grid_tets(2, 2, 2, bounds=((0, 0, 0.6), (1, 1, 1.0)))
    points = np.vstack([pa, pb])
    tets = np.vstack([ta, tb + len(pa)])
    f = np.r_[np.zeros(len(pa)), np.ones(len(pb))]
    mesh = TetMesh(points, tets, fields={"f": f})
    tf = TransferFunction([0, 1], [[1, 0, 0], [0, 0, 1]], [1.0, 3.0])
    a_red, a_blue = 1 - math.exp(-0.3), 1 - math.exp(-1.2)
    red, blue = a_red * np.array([1, 0, 0]), a_blue * np.array([0, 0, 1])
    for view, front, back, a_front, a_back in [((0, 0, -1), blue, red, a_blue, a_red),
                                               ((0, 0, 1), red, blue, a_red, a_blue)]:
        cam = Camera.ortho(view, (0, 1, 0), (0.5, 0.5, 0.5), 0.4)
        px = render_reference(mesh, "f", tf, cam, 4, 4)[1, 1].astype(np.float64)
        want = np.r_[front + (1 - a_front) * back, 1 - (1 - a_front) * (1 - a_back)]
        np.testing.assert_allclose(px, want, atol=1e-6)


def test_ray_leaving_and_reentering_a_u_shaped_mesh():
    # A 3 x 1 x 2 block of hexes with the top middle hex removed: a U. A ray along
    # +x at z = 0.75 crosses the two arms only.
    points, tets = grid_tets(3, 1, 2, scheme=6, bounds=((0, 0, 0), (3, 1, 2)))
    cells_per_hex = 6
    hexes = np.arange(len(tets)) // cells_per_hex            # hex id = (i * ny + j) * nz + k
    i, k = hexes // 2, hexes % 2
    keep = ~((i == 1) & (k == 1))
    mesh = TetMesh(points, tets[keep], fields={"f": np.zeros(len(points))})
    starts, cells, t0, t1 = ray_cells(mesh, [[-1.0, 0.5, 1.5]], [[1.0, 0, 0]])
    length = (t1 - t0).sum()
    assert length == pytest.approx(2.0, abs=1e-12)
    assert t0.min() == pytest.approx(1.0) and t1.max() == pytest.approx(4.0)
    gaps = t0[1:] - t1[:-1]
    assert gaps.max() == pytest.approx(1.0, abs=1e-12)
    cam = Camera.ortho((1, 0, 0), (0, 0, 1), (1.5, 0.5, 1.5), 0.25)
    px = render_reference(mesh, "f", constant_tf(0.7), cam, 2, 2)
    np.testing.assert_allclose(px[..., 3], 1 - math.exp(-1.4), atol=1e-6)


# ---------------------------------------------------------------- cross-checks
@pytest.fixture(scope="module")
def delaunay_mesh():
    pts, tets = cube_delaunay(60, seed=5)
    f = np.sin(3 * pts[:, 0]) * np.cos(2 * pts[:, 1]) + pts[:, 2]
    return TetMesh(pts, tets, fields={"f": f})


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-1, 2)] * 3), st.tuples(*[st.floats(-1, 1)] * 3))
def test_segments_tile_the_chord_of_a_convex_mesh(delaunay_mesh, origin, direction):
    o, d = np.array(origin), np.array(direction)
    if np.linalg.norm(d) < 0.1:
        return
    d = d / np.linalg.norm(d)
    # A line lying in the cube's surface may count as inside or outside, and one
    # grazing it at angle a moves its entry by rounding / a: keep away from both.
    assume(not any(abs(d[k]) < 1e-9 and min(abs(o[k]), abs(o[k] - 1)) < 1e-9 for k in range(3)))
    assume(all(d[k] == 0 or abs(d[k]) > 1e-6 for k in range(3)))
    starts, cells, t0, t1 = ray_cells(delaunay_mesh, o[None], d[None])
    chord = box_chord(o, d)
    if chord is None or chord[1] - chord[0] < 1e-9:
        assert (t1 - t0).sum() < 1e-9
        return
    assert starts.tolist() == [0, len(cells)]
    assert (t1 > t0).all() and (np.diff(t0) >= 0).all()
    assert t0[0] == pytest.approx(chord[0], abs=1e-9)
    assert t1[-1] == pytest.approx(chord[1], abs=1e-9)
    np.testing.assert_allclose(t1[:-1], t0[1:], atol=1e-9)
    assert len(np.unique(cells)) == len(cells)


def test_rays_from_an_eye_start_at_zero(delaunay_mesh):
    o = np.array([[0.5, 0.5, 0.5]] * 2)
    d = np.array([[0.0, 0, 1], [0.6, 0.0, 0.8]])
    starts, cells, t0, t1 = ray_cells(delaunay_mesh, o, d, tmin=0.0)
    assert (t0 >= 0).all()
    for r, want in enumerate([0.5, 0.5 / 0.8]):
        a, b = starts[r], starts[r + 1]
        assert t0[a] == 0 and t1[b - 1] == pytest.approx(want)
    whole = ray_cells(delaunay_mesh, o, d)
    assert whole[2].min() < 0


def test_general_rays_agree_with_one_ray_at_a_time(delaunay_mesh):
    rng = np.random.default_rng(2)
    o = rng.uniform(-0.5, 1.5, (12, 3))
    d = rng.normal(size=(12, 3))
    starts, cells, t0, t1 = ray_cells(delaunay_mesh, o, d)     # neither shared origin nor direction
    for r in range(12):
        s1, c1, a1, b1 = ray_cells(delaunay_mesh, o[r:r + 1], d[r:r + 1])
        sl = slice(starts[r], starts[r + 1])
        np.testing.assert_array_equal(cells[sl], c1)
        np.testing.assert_array_equal(t0[sl], a1)
        np.testing.assert_array_equal(t1[sl], b1)


def _check_against_brute_force(mesh, tf, cam, pixels, size=(10, 8), atol=1e-6):
    w, h = size
    img = render_reference(mesh, "f", tf, cam, w, h)
    o, d = cam.rays(w, h)
    hits = 0
    for j, i in pixels:
        chord = box_chord(o[j, i], d[j, i])
        if chord is None:
            assert (img[j, i] == 0).all()
            continue
        t0 = max(chord[0], 0.0) if cam.kind == "perspective" else chord[0]
        want = brute_force_ray(mesh, mesh.field("f"), tf, o[j, i], d[j, i], t0, chord[1])
        np.testing.assert_allclose(img[j, i], want, atol=atol)
        hits += want[3] > 0.01
    assert hits >= len(pixels) - 1


@pytest.mark.slow
def test_matches_brute_force_riemann_sum_along_rays(delaunay_mesh):
    # Brute force: 4000 midpoint samples over the exact chord of the cube (so no
    # jump at the ends); measured agreement ~2e-8 (the float32 image).
    tf = TransferFunction.from_colormap("viridis", (-1, 2), tau_max=4.0, n=8)
    pixels = [(3, 4), (4, 5), (2, 3), (5, 6), (4, 2)]
    _check_against_brute_force(delaunay_mesh, tf, Camera.orbit(delaunay_mesh, 35, 20), pixels)
    persp = Camera.perspective((1.8, 1.2, 2.5), (0.5, 0.5, 0.5), (0, 1, 0), 35)
    _check_against_brute_force(delaunay_mesh, tf, persp, pixels)


def test_log_scale_matches_brute_force():
    pts, tets = cube_delaunay(40, seed=11)
    f = 10.0 ** (6 * pts[:, 0] - 3 + 0.5 * pts[:, 1])           # 1e-3 .. 1e3.5
    mesh = TetMesh(pts, tets, fields={"f": f})
    tf = TransferFunction.from_colormap("viridis", (1e-3, 1e3), tau_max=5.0, scale="log", n=6)
    _check_against_brute_force(mesh, tf, Camera.orbit(mesh, -20, 15), [(3, 4), (4, 5), (5, 3), (2, 6)])


def test_distant_perspective_approaches_ortho(delaunay_mesh):
    tf = TransferFunction.from_colormap("viridis", (-1, 2), tau_max=3.0)
    ortho = Camera.orbit(delaunay_mesh, 25, 30)
    far = 1e4
    c, f = np.array(ortho.center), np.array(ortho.view_dir)
    fov = 2 * math.degrees(math.atan(ortho.half_height / far))
    persp = Camera.perspective(c - far * f, c, ortho.up, fov)
    a = render_reference(delaunay_mesh, "f", tf, ortho, 12, 12)
    b = render_reference(delaunay_mesh, "f", tf, persp, 12, 12)
    assert a[..., 3].max() > 0.5
    np.testing.assert_allclose(a, b, atol=2e-3)


def test_far_from_origin_mesh_renders_like_the_same_mesh_at_origin():
    pts, tets = cube_delaunay(30, seed=4)
    f = pts[:, 0] + pts[:, 1] ** 2
    scale, shift = 1e-3, np.array([1e6, -2e6, 3e5])
    near = TetMesh(pts * scale, tets, fields={"f": f})
    far = TetMesh(pts * scale + shift, tets, fields={"f": f})
    tf = TransferFunction.from_colormap("viridis", (0, 2), tau_max=2000.0)
    cam = Camera.orbit(near, 30, 40)
    a = render_reference(near, "f", tf, cam, 9, 9)
    b = render_reference(far, "f", tf, cam.translated(shift), 9, 9)
    assert a[..., 3].max() > 0.3
    np.testing.assert_allclose(a, b, atol=1e-5)


# ---------------------------------------------------------------- API details
def test_field_by_values_progress_and_errors(delaunay_mesh, capsys):
    tf = TransferFunction.from_colormap("viridis", (-1, 2), tau_max=2.0)
    cam = Camera.default(delaunay_mesh)
    a = render_reference(delaunay_mesh, "f", tf, cam, 5, 4)
    b = render_reference(delaunay_mesh, delaunay_mesh.field("f"), tf, cam, 5, 4, progress=True)
    np.testing.assert_array_equal(a, b)
    assert "reference" in capsys.readouterr().err
    with pytest.raises(ValueError, match="TransferFunction"):
        render_reference(delaunay_mesh, "f", "viridis", cam, 5, 4)
    with pytest.raises(ValueError, match="shape"):
        render_reference(delaunay_mesh, np.zeros(3), tf, cam, 5, 4)
    with pytest.raises(ValueError, match="no field"):
        render_reference(delaunay_mesh, "g", tf, cam, 5, 4)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        ray_cells(delaunay_mesh, np.zeros((2, 2)), np.ones((2, 2)))


def test_transparent_cells_are_skipped_without_changing_the_image(delaunay_mesh):
    band = TransferFunction.from_colormap("viridis", (-1, 2), tau_max=30.0, opacity="band",
                                          band_center=0.6, band_width=0.2)
    cam = Camera.orbit(delaunay_mesh, 10, 10)
    img = render_reference(delaunay_mesh, "f", band, cam, 10, 10)
    assert img[..., 3].max() > 0.05
    # the same TF with a negligible tau floor everywhere (so nothing is skipped)
    floor = TransferFunction(band.s, band.rgb, band.tau + 1e-12)
    np.testing.assert_allclose(render_reference(delaunay_mesh, "f", floor, cam, 10, 10), img, atol=1e-6)


def test_tet_planes_are_shared_bit_for_bit():
    points, tets = grid_tets(2, scheme=5)
    n, d, sign = tet_planes(points, tets)
    ids = np.sort(tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]], axis=-1).reshape(-1, 3)
    flat_n, flat_d, flat_s = n.reshape(-1, 3), d.ravel(), sign.ravel()
    _, inv, counts = np.unique(ids, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    for face in np.flatnonzero(counts == 2)[:50]:
        a, b = np.flatnonzero(inv == face)
        np.testing.assert_array_equal(flat_n[a], flat_n[b])
        assert flat_d[a] == flat_d[b] and flat_s[a] == -flat_s[b]
    # -sign * (n . x - d) at the opposite vertex is 6 V > 0
    opp = points[tets]
    w = -sign * (np.einsum("mfk,mfk->mf", n, opp) - d)
    assert (w > 0).all()


def test_linear_field_image_does_not_depend_on_the_tetrahedrization():
    # Any tetrahedrization represents a linear field exactly, so the 5-tet grid,
    # the 6-tet grid and a Delaunay mesh of the cube give one image -- also for
    # the axis-aligned default view, whose rays run along thousands of faces.
    tf = TransferFunction.from_colormap("viridis", (0, 6), tau_max=3.0, n=9)
    meshes = []
    for scheme in (5, 6):
        pts, tets = grid_tets(4, scheme=scheme)
        meshes.append(TetMesh(pts, tets, fields={"f": pts @ [1.0, 2.0, 3.0]}))
    pts, tets = cube_delaunay(50, seed=8)
    meshes.append(TetMesh(pts, tets, fields={"f": pts @ [1.0, 2.0, 3.0]}))
    # 9 x 9 pixels of half-height 9/8: pixel centres at multiples of 1/4 (to
    # rounding), on the grid lines and the boundary, along edges and faces.
    on_lines = Camera.ortho((0, 0, -1), (0, 1, 0), (0.5, 0.5, 0.5), 9 / 8)
    for cam, size in ((Camera.default(meshes[0]), 16), (on_lines, 9), (Camera.orbit(meshes[0], 90, 0), 16),
                      (Camera.orbit(meshes[0], 30, 45, perspective=True), 16)):
        imgs = [render_reference(m, "f", tf, cam, size, size) for m in meshes]
        assert imgs[0][..., 3].max() > 0.5
        for other in imgs[1:]:
            np.testing.assert_allclose(other, imgs[0], atol=2e-6)


def test_reference_is_finite_on_cells_flat_to_rounding():
    """The oracle of every image test never produces NaN: the sliver mesh has
    cells whose four vertices are coplanar to rounding (it did, before the
    face signs came from the exact orientation)."""
    from tetsprite.sorter.hard_cases import sliver_mesh
    mesh = sliver_mesh(2)
    mesh.add_field("f", np.sin(4 * mesh.points[:, 0]) + mesh.points[:, 2])
    tf = TransferFunction.from_colormap("viridis", field_range=(-1.0, 2.0), tau_max=6.0)
    for cam in (Camera.orbit(mesh, 25, 15), Camera.orbit(mesh, 60, -10, perspective=True)):
        img = render_reference(mesh, "f", tf, cam, 48, 48)
        assert np.isfinite(img).all() and img[..., 3].max() > 0.1
