"""The hull footprint (the silhouette of each projected cell) against the
point sprite (its bounding square): the same pixels, judged by the exact
reference and by the fragments that reach the framebuffer.

The fragment program clips every pixel's ray exactly, so a footprint may
only change which fragments are *shaded*: a pixel centre of the projection
that the hull missed would be a missing fragment (counted below), a pixel
covered twice a doubled one.  Tolerance as tests/test_gl_render.py (RMSE
<= 0.5/255, max <= 4/255) at 96 x 96.
"""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from tetsprite import Camera, sorter
from tetsprite.renderer.draw import Renderer
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.hard_cases import sliver_mesh
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field

pytestmark = pytest.mark.gl
W = H = 96
FOOTPRINTS = ("hull", "sprite")


def grid(n=8, scheme=5):
    pts, tets = grid_tets(n, scheme=scheme)
    return TetMesh(pts, tets, fields={"f": seismic_field(pts)})


def delaunay(n=300, seed=3):
    p = np.random.default_rng(seed).random((n, 3))
    return TetMesh(p, Delaunay(p).simplices, drop_degenerate=True,
                   fields={"f": np.sin(3 * p[:, 0]) + p[:, 2]})


def visible_tf(mesh, tau=6.0):
    """Extinction everywhere (no cell can be culled), varying colour."""
    v = mesh.field("f")
    return TransferFunction(s=np.linspace(v.min(), v.max(), 3),
                            rgb=[[0.1, 0.3, 1.0], [0.3, 0.9, 0.3], [1.0, 0.3, 0.1]],
                            tau=[tau, 0.5 * tau, tau])


def render_both(renderer, mesh, tf, cam, **kw):
    """{footprint: frame} rendered with fragment statistics: one scene (and
    one pre-integration table), the renderer's footprint switched between
    the two frames."""
    out = {}
    r = renderer(W, H, footprint=FOOTPRINTS[0], statistics=True)
    sc = r.scene(mesh, field="f", tf=tf)
    try:
        for fp in FOOTPRINTS:
            r.footprint = fp
            out[fp] = r.render(sc, cam, sort_backend="numpy", **kw)
    finally:
        r.footprint = FOOTPRINTS[0]
        sc.release()
    return out


def check_same_pixels(frames, mesh, tf, cam, rmse=0.5, mx=4.0, slack=0.0, min_alpha=0.05):
    """Both images against the exact reference; the fragments written equal,
    up to ``slack`` of them (cells flat to rounding: there the fragment stage
    decides rays just outside the projection by float noise)."""
    ref = render_reference(mesh, "f", tf, cam, W, H)
    assert ref[..., 3].max() > min_alpha, "the view must show something"
    for fp, fr in frames.items():
        err = image_error(fr.image, ref)
        assert err["rmse_255"] <= rmse and err["max_255"] <= mx, (fp, err)
    hull, sprite = frames["hull"].statistics, frames["sprite"].statistics
    # Every fragment inside a cell reaches the framebuffer once with either footprint.
    assert sprite["fragments_written"] > 0
    assert abs(hull["fragments_written"] - sprite["fragments_written"]) \
        <= slack * sprite["fragments_written"], (hull, sprite)
    for st in (hull, sprite):
        assert st["fragments_shaded"] is None or st["fragments_shaded"] >= st["fragments_written"]
    return hull, sprite


CAMERAS = {
    "ortho-orbit": lambda m: Camera.orbit(m, 25, 20),
    "ortho-axis": Camera.default,           # faces seen edge-on: rays inside faces
    "persp-orbit": lambda m: Camera.orbit(m, 35, 20, perspective=True),
    "persp-axis": lambda m: Camera.perspective(m.bounds[0] * 0.5 + m.bounds[1] * 0.5 + [0, 0, 1.2],
                                               m.bounds[0] * 0.5 + m.bounds[1] * 0.5, (0, 1, 0), 60),
    # eye near the surface: large cells next to small ones
    "persp-near": lambda m: Camera.perspective((0.45, 0.55, 1.06), (0.5, 0.45, 0.0), (0, 1, 0), 50),
    # eye inside: cells across the eye plane take the box quad
    "persp-inside": lambda m: Camera.perspective((0.41, 0.47, 0.53), (0.9, 0.2, 0.1), (0, 1, 0), 75),
}


@pytest.mark.parametrize("mesh_name, make", [("grid5", lambda: grid(8, 5)),
                                             ("grid6", lambda: grid(6, 6)),
                                             ("delaunay", delaunay)])
@pytest.mark.parametrize("view", sorted(CAMERAS))
def test_hull_draws_the_pixels_of_the_sprite(renderer, mesh_name, make, view):
    mesh = make()
    tf = visible_tf(mesh)
    cam = CAMERAS[view](mesh)
    frames = render_both(renderer, mesh, tf, cam)
    hull, sprite = check_same_pixels(frames, mesh, tf, cam)
    assert frames["hull"].n_culled_tf == 0
    if view == "persp-inside":
        assert frames["hull"].n_quads > 0


def test_slivers_and_flat_projections(renderer):
    """Measured: the sprite writes up to 0.34 % more fragments than the hull,
    every one at a pixel centre outside the cell's projection (up to 0.7 px
    out, alpha below 4e-7), where a sliver's nearly parallel planes leave a
    segment of rounding length: the hull is the more exact there."""
    mesh = sliver_mesh(2)
    mesh.add_field("f", np.sin(4 * mesh.points[:, 0]) + mesh.points[:, 2])
    tf = visible_tf(mesh)
    for cam in (Camera.orbit(mesh, 25, 15), Camera.default(mesh)):
        check_same_pixels(render_both(renderer, mesh, tf, cam), mesh, tf, cam, slack=5e-3)
    # Seen along x the squashed cells form visibility cycles (4 cells released):
    # measured RMSE 0.32/255, max 13.2/255 with either footprint, the order's error.
    cam = Camera.ortho((1, 0, 0), (0, 0, 1), mesh.bounds.mean(axis=0), 0.6 * np.ptp(mesh.bounds))
    frames = render_both(renderer, mesh, tf, cam)
    check_same_pixels(frames, mesh, tf, cam, rmse=0.5, mx=16.0, slack=5e-3)
    assert image_error(frames["hull"].image, frames["sprite"].image)["max_255"] < 0.01


def test_single_cells_cover_every_pixel_centre(renderer):
    """One cell at a time, random shapes from needles to caps, orthographic
    and perspective: the hull shades every fragment the sprite writes."""
    rng = np.random.default_rng(11)
    base = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    for k in range(12):
        pts = base @ np.diag(10.0 ** rng.uniform(-1.5, 0, 3)) + 0.05 * rng.standard_normal((4, 3))
        pts = pts @ np.linalg.qr(rng.standard_normal((3, 3)))[0]
        if k % 4 == 0:                      # nearly flat
            pts[3] = pts[:3].mean(axis=0) + 1e-3 * rng.standard_normal(3)
        try:
            mesh = TetMesh(pts, np.array([[0, 1, 2, 3]]), fields={"f": pts[:, 0]})
        except sorter.MeshError:
            continue
        tf = TransferFunction(s=[pts[:, 0].min() - 1, pts[:, 0].max() + 1],
                              rgb=[[1, 0.5, 0.2], [0.2, 0.5, 1]], tau=[200.0, 200.0])
        c = mesh.bounds.mean(axis=0)
        size = float(np.ptp(mesh.bounds))
        for cam in (Camera.orbit(mesh, 30 * k, 10 * k - 50),
                    Camera.perspective(c + [0.4 * size, 0.3 * size, 1.5 * size], c, (0, 1, 0), 50)):
            check_same_pixels(render_both(renderer, mesh, tf, cam), mesh, tf, cam, min_alpha=1e-3)


def test_statistics_count_fragments(renderer):
    mesh = grid(6)
    tf = visible_tf(mesh)
    r = renderer(W, H, footprint="hull", statistics=True)
    sc = r.scene(mesh, field="f", tf=tf)
    fr = r.render(sc, Camera.orbit(mesh, 25, 20), sort_backend="numpy")
    st = fr.statistics
    covered = int((fr.image[..., 3] > 0).sum())
    # a pixel inside the mesh is written by the cells its ray crosses: 2 or more
    assert st["fragments_written"] >= 2 * covered > 0
    if st["fragments_shaded"] is not None:
        assert st["fragments_shaded"] >= st["fragments_written"]
    r.statistics = False
    assert r.render(sc, Camera.orbit(mesh, 25, 20), sort_backend="numpy").statistics is None
    sc.release()


def test_unknown_footprint_is_refused():
    with pytest.raises(ValueError, match="footprint"):
        Renderer(8, 8, footprint="octagon")


def test_auto_takes_the_hull_for_large_cells_only():
    from tetsprite.renderer import buffers, cull
    from tetsprite.sorter.view import PixelGrid
    mesh = grid(6)
    cam = Camera.perspective((0.45, 0.55, 1.06), (0.5, 0.45, 0.0), (0, 1, 0), 50)
    frame = PixelGrid(cam, 64, 64).local_frame(mesh.offset)
    c, r = buffers.bounding_spheres(mesh.local_points, mesh.tets)
    sprites = cull.classify_cells(c, r, frame, 40.0)
    auto = cull.classify_cells(c, r, frame, 40.0, hull_min=12.0)
    # the same cells culled and quads; the large sprites become hulls
    assert ((sprites == cull.SPRITE) == ((auto == cull.SPRITE) | (auto == cull.HULL))).all()
    assert ((sprites != cull.SPRITE) == ((auto != cull.SPRITE) & (auto != cull.HULL))).all()
    n_hull = [int((cull.classify_cells(c, r, frame, 40.0, hull_min=t) == cull.HULL).sum())
              for t in (0.0, 12.0, 18.0, 24.0, 30.0, np.inf)]
    assert n_hull[0] == int((sprites == cull.SPRITE).sum()) and n_hull[-1] == 0
    assert n_hull == sorted(n_hull, reverse=True) and 0 < n_hull[4] < n_hull[0], n_hull


def test_short_hull_runs_take_the_sprite():
    from tetsprite.renderer import cull
    S, Hu, Q = cull.SPRITE, cull.HULL, cull.QUAD
    cls = np.array([S] * 300 + [Hu] * 5 + [S] * 300 + [Hu] * 400 + [Q] * 3, np.uint8)
    assert cull.runs(cls) == [(S, 0, 605), (Hu, 605, 400), (Q, 1005, 3)]
    assert cull.runs(cls, min_hull_run=0) == [(S, 0, 300), (Hu, 300, 5), (S, 305, 300),
                                              (Hu, 605, 400), (Q, 1005, 3)]


def test_auto_footprint_mixes_both_and_matches_the_reference():
    mesh = grid(8)
    tf = visible_tf(mesh)
    cam = CAMERAS["persp-near"](mesh)
    ref = render_reference(mesh, "f", tf, cam, W, H)
    with Renderer(W, H, footprint="auto", debug=True) as r:
        r.hull_min_size, r.min_sprite_run = 12.0, 1
        sc = r.scene(mesh, field="f", tf=tf)
        fr = r.render(sc, cam, sort_backend="numpy")
        err = image_error(fr.image, ref)
        assert err["rmse_255"] <= 0.5 and err["max_255"] <= 4.0, err
        assert fr.n_runs >= 3 and fr.n_sprites > 0, fr


def test_unknown_footprint_is_refused_before_any_context():
    with pytest.raises(ValueError, match=r"footprint must be one of \('auto', 'hull', 'sprite'\)"):
        Renderer(8, 8, footprint="silhouette")


def test_hull_majority_takes_the_hull_for_all_when_large_cells_hold_most_pixels():
    from tetsprite.renderer import cull
    S, Hu, Q, N = cull.SPRITE, cull.HULL, cull.QUAD, cull.NEAR
    cls = np.array([S, Hu, S, S, Q, Hu, S, N, S], np.uint8)
    # sprite sizes (px): quads and near cells are big but do not count
    size = np.array([10, 30, 10, 10, 900, 30, 10, 900, 10], float)
    # the two hull cells hold 1800 of the 2300 sprite pixels: all hull
    assert (cull.hull_majority(cls, size) == [Hu, Hu, Hu, Hu, Q, Hu, Hu, N, Hu]).all()
    # the large cells hold less than half of the pixels: unchanged
    many = np.array([S] * 40 + [Hu], np.uint8)
    sizes = np.array([10.0] * 40 + [30.0])          # 900 against 4000
    assert (cull.hull_majority(many, sizes) == many).all()
    # quads and near cells keep their path; nothing to decide without hull cells
    assert (cull.hull_majority(np.array([Q, N, S], np.uint8), [900, 900, 5]) == [Q, N, S]).all()
    assert cull.hull_majority(np.zeros(0, np.uint8), np.zeros(0)).shape == (0,)
    # runs of the majority's classes are long again
    mixed = np.array(([S] * 3 + [Hu] * 4) * 200, np.uint8)
    assert cull.runs(mixed) == [(S, 0, len(mixed))]
    assert cull.runs(cull.hull_majority(mixed, np.full(len(mixed), 20.0))) == [(Hu, 0, len(mixed))]


def test_auto_footprint_draws_a_view_of_large_cells_on_the_hull():
    from tetsprite.renderer import buffers, cull
    from tetsprite.sorter.view import PixelGrid
    mesh = delaunay(300)
    tf = visible_tf(mesh)
    cam = Camera.orbit(mesh, 30, 20, perspective=True)
    frame = PixelGrid(cam, W, H).local_frame(mesh.offset)
    c, r = buffers.bounding_spheres(mesh.local_points, mesh.tets)
    # a threshold for this view at which the large cells hold most sprite
    # pixels, but are not all the cells
    share = {}
    for t in (4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0, 24.0):
        cls, size = cull.classify_cells(c, r, frame, 1e9, hull_min=t, return_size=True)
        fit = (cls == cull.SPRITE) | (cls == cull.HULL)
        hull = cls == cull.HULL
        share[t] = (float((size[hull] ** 2).sum() / (size[fit] ** 2).sum()), float(hull[fit].mean()))
    t_min = next((t for t, (px, n) in share.items() if px >= 0.5 and n < 0.9), None)
    assert t_min is not None, share
    ref = render_reference(mesh, "f", tf, cam, W, H)
    images = {}
    for fp, majority in (("auto", True), ("sprite", True), ("hull", True), ("auto", False)):
        with Renderer(W, H, footprint=fp, statistics=True) as rd:
            rd.hull_min_size = t_min
            rd.hull_majority = majority
            sc = rd.scene(mesh, field="f", tf=tf)
            fr = rd.render(sc, cam, sort_backend="numpy")
            images[fp if majority else "by size"] = fr
            err = image_error(fr.image, ref)
            assert err["rmse_255"] <= 0.5 and err["max_255"] <= 4.0, (fp, err)
    # every fitting cell on the hull, small ones too: the hull's fragments exactly
    auto, sprite, hull = images["auto"], images["sprite"], images["hull"]
    assert auto.n_sprites == sprite.n_sprites == hull.n_sprites > 0
    assert auto.n_hull == hull.n_hull == hull.n_sprites and sprite.n_hull == 0
    # without the majority rule only the large cells (in runs long enough) take it
    by_size = images.pop("by size")
    assert 0 <= by_size.n_hull < auto.n_hull, (by_size.n_hull, auto.n_hull)
    written = {k: fr.statistics["fragments_written"] for k, fr in images.items()}
    assert len(set(written.values())) == 1, written
    shaded = {k: fr.statistics["fragments_shaded"] for k, fr in images.items()}
    if None not in shaded.values():     # drivers that count shader invocations
        assert shaded["auto"] == shaded["hull"] < shaded["sprite"], shaded


def test_auto_keeps_short_hull_runs_between_quads_where_every_fitting_cell_has_the_hull():
    """Where hull_majority gives every fitting cell the hull, a run of them
    too short for a draw call of its own stays on the hull (as footprint
    "hull" draws it) instead of going to the sprite and, between quads, to
    the quad path; with sprites left it does."""
    from types import SimpleNamespace
    from tetsprite.renderer import cull
    S, Hu, Q = cull.SPRITE, cull.HULL, cull.QUAD
    auto = SimpleNamespace(footprint="auto", min_sprite_run=256)
    between = np.array([Q] * 3 + [Hu] * 5 + [Q] * 3 + [Hu] * 300, np.uint8)
    assert Renderer._min_hull_run(auto, between) == 0
    assert cull.runs(between, 256, Renderer._min_hull_run(auto, between)) == [
        (Q, 0, 3), (Hu, 3, 5), (Q, 8, 3), (Hu, 11, 300)]
    mixed = np.array([S] * 300 + [Hu] * 5 + [Q] * 3, np.uint8)
    assert Renderer._min_hull_run(auto, mixed) == 256
    assert cull.runs(mixed, 256, Renderer._min_hull_run(auto, mixed))[0] == (S, 0, 305)
    for fp, want in (("hull", 0), ("sprite", 256)):
        assert Renderer._min_hull_run(SimpleNamespace(footprint=fp, min_sprite_run=256),
                                      between) == want
    # drawn: with cells too large for a sprite among them, auto (its majority
    # on) draws what the hull footprint draws
    mesh = delaunay(300)
    tf = visible_tf(mesh)
    cam = Camera.orbit(mesh, 30, 20, perspective=True)
    frames = {}
    for fp in ("auto", "hull"):
        with Renderer(W, H, footprint=fp) as rd:
            rd.hull_min_size, rd.max_point_size = 4.0, 24
            sc = rd.scene(mesh, field="f", tf=tf)
            frames[fp] = rd.render(sc, cam, sort_backend="numpy")
    a, h = frames["auto"], frames["hull"]
    assert a.n_quads == h.n_quads > 0 and a.n_hull == h.n_hull == a.n_sprites > 0
    assert a.n_runs == h.n_runs > 2
    np.testing.assert_array_equal(a.image, h.image)
