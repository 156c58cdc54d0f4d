"""The per-cell work the vertex stage does for the fragment stage: the knots
of the table's scalar axis a cell's field values span (the fragment stage
then picks its piece with one comparison, or searches the axis for a cell
across several knots), judged by the exact reference.

Cells inside one piece of the axis or across one knot (fine grids), cells
spanning many knots (huge cells of a coarse grid), slivers, and cells
reaching behind the eye, orthographic and perspective, both fragment
algorithms.  Tolerance as tests/test_gl_render.py (RMSE <= 0.5/255, max <=
4/255) with a small table (48 x 48 x 32 texels, quick to build; measured
0.13-0.2/255 RMSE): a cell that searched the wrong knots would take texels of
another piece.
"""

import numpy as np
import pytest

from tetsprite import Camera
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.hard_cases import sliver_mesh
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field

pytestmark = pytest.mark.gl


def grid(n, scheme=5):
    pts, tets = grid_tets(n, scheme=scheme)
    return TetMesh(pts, tets, fields={"f": seismic_field(pts)})


def many_pieces_tf(mesh, field="f", pieces=12, tau=8.0, scale="linear"):
    """Extinction everywhere, colour and extinction bending at ``pieces - 1``
    inner control points, unevenly spaced (pieces from narrow to wide): a
    "pieces" table axis with ``pieces + 1`` knots, far from an even one."""
    v = mesh.field(field)
    x = np.linspace(0.0, 1.0, pieces + 1) ** 2
    if scale == "log":
        s = 10.0 ** (np.log10(v.min()) + x * (np.log10(v.max()) - np.log10(v.min())))
    else:
        s = v.min() + x * (v.max() - v.min())
    rgb = np.stack([0.5 + 0.5 * np.sin(7 * x), 0.5 + 0.5 * np.cos(5 * x), x], axis=1)
    t = tau * (0.3 + 0.7 * (np.arange(pieces + 1) % 3) / 2)
    return TransferFunction(s, rgb, t, scale=scale)


#: A small table (fast to build): the pieces axis still puts texels on every knot.
TABLE = (48, 32)


def check(renderer, mesh, tf, cam, size=40, rmse=0.5, mx=4.0, **opts):
    ref = render_reference(mesh, "f", tf, cam, size, size)
    assert ref[..., 3].max() > 0.2                        # something to judge
    r = renderer(size, size, table_res=TABLE, table_axis="pieces", integration="table", **opts)
    sc = r.scene(mesh, field="f", tf=tf)
    assert sc.table.axis == "pieces" and sc.table.warp_size == 16
    frame = r.render(sc, cam, sort_backend="numpy")
    sc.release()
    err = image_error(frame.image, ref)
    assert err["rmse_255"] <= rmse and err["max_255"] <= mx, err
    return frame


@pytest.mark.parametrize("perspective", [False, True])
@pytest.mark.parametrize("fragment", ["planes", "paper"])
def test_small_cells_in_one_piece_and_across_knots(renderer, perspective, fragment):
    # 10^3 hexes, 12 pieces over the field: most cells lie inside one piece,
    # the rest cross one or two knots.
    mesh = grid(10)
    cam = Camera.orbit(mesh, 35, 25, perspective=perspective)
    check(renderer, mesh, many_pieces_tf(mesh), cam, fragment=fragment)


@pytest.mark.parametrize("perspective", [False, True])
def test_huge_cells_spanning_many_knots(renderer, perspective):
    # 2^3 hexes: every cell spans several of the 12 pieces (the fragment stage
    # walks several knots), cells larger than a sprite go through the quad path.
    mesh = grid(2)
    cam = Camera.orbit(mesh, 20, 30, perspective=perspective)
    frame = check(renderer, mesh, many_pieces_tf(mesh, tau=3.0), cam)
    assert frame.n_drawn == mesh.n_cells


def test_quad_path_and_hull_footprint(renderer):
    # Cells over the sprite limit (quads) and hull-footprint cells carry the
    # same per-cell knot range through the geometry stage.
    pts, tets = grid_tets(4)
    pts = pts ** 2                                     # cells from small to large
    mesh = TetMesh(pts, tets, fields={"f": seismic_field(pts)})
    cam = Camera.orbit(mesh, 50, 15)
    r = renderer(64, 64, footprint="hull", table_res=TABLE, table_axis="pieces")
    tf = many_pieces_tf(mesh, tau=4.0)
    sc = r.scene(mesh, field="f", tf=tf)
    ref = render_reference(mesh, "f", tf, cam, 64, 64)
    saved = r.max_point_size, r.min_sprite_run
    try:
        r.max_point_size = 20.0                        # the larger cells take quads
        r.min_sprite_run = 1
        frame = r.render(sc, cam, sort_backend="numpy")
    finally:
        r.max_point_size, r.min_sprite_run = saved
        sc.release()
    assert frame.n_quads > 0 and frame.n_sprites > 0
    err = image_error(frame.image, ref)
    assert err["rmse_255"] <= 0.5 and err["max_255"] <= 4.0, err


def test_eye_inside_the_mesh(renderer):
    # Cells around and behind the eye (the NEAR/quad path, rays from t = 0).
    mesh = grid(6)
    cam = Camera.perspective(eye=(0.45, 0.52, 0.48), target=(1.0, 0.8, 0.9), up=(0, 0, 1),
                             fov_y=70.0)
    check(renderer, mesh, many_pieces_tf(mesh, tau=5.0), cam)


def test_log_scale_many_pieces(renderer):
    pts, tets = grid_tets(8)
    mesh = TetMesh(pts, tets, fields={"f": 10.0 ** (3 * seismic_field(pts) - 1)})
    tf = many_pieces_tf(mesh, scale="log")
    for perspective in (False, True):
        check(renderer, mesh, tf, Camera.orbit(mesh, 30, 20, perspective=perspective))


def test_slivers(renderer):
    mesh = sliver_mesh()
    m = TetMesh(mesh.points, mesh.tets, rel_volume_tol=1e-22,
                fields={"f": seismic_field(mesh.points)})
    tf = many_pieces_tf(m, tau=20.0)
    check(renderer, m, tf, Camera.orbit(m, 10, 10))
