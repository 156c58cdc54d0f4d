"""renderer.buffers: per-tet packing and culling (numpy only, no GL)."""

import numpy as np
import pytest

from tetsprite.renderer import buffers
from tetsprite import Camera
from tetsprite.renderer import cull
from tetsprite.renderer.cull import runs as _runs
from tetsprite.sorter.view import PixelGrid
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets


@pytest.fixture(scope="module")
def grid():
    pts, tets = grid_tets(3, scheme=5)
    return TetMesh(pts, tets, fields={"f": pts[:, 0] + 2 * pts[:, 1]})


def test_pack_tets_is_the_papers_16_float_record(grid):
    p32 = grid.local_points.astype(np.float32)
    s = grid.field("f")
    rec = buffers.pack_tets(p32, grid.tets, s)
    assert rec.shape == (grid.n_cells, 16) and rec.dtype == np.float32
    assert rec.nbytes == 64 * grid.n_cells
    c = 7
    for k in range(4):
        v = grid.tets[c, k]
        np.testing.assert_array_equal(rec[c, 4 * k:4 * k + 3], p32[v])
        assert rec[c, 4 * k + 3] == np.float32(s[v])
    pos = buffers.pack_positions(p32, grid.tets)
    sc = buffers.gather_scalars(grid.tets, s)
    np.testing.assert_array_equal(rec.reshape(-1, 4, 4)[:, :, :3].reshape(-1, 12), pos)
    np.testing.assert_array_equal(rec.reshape(-1, 4, 4)[:, :, 3], sc)


def test_texture_rows_places_vertex_i_at_texel_i_mod_width():
    v = np.arange(10, dtype=np.float64)
    rows = buffers.texture_rows(v, width=4)
    assert rows.shape == (3, 4, 1) and rows.dtype == np.float32
    assert rows[2, 1, 0] == 9 and rows[2, 2, 0] == 0
    rows3 = buffers.texture_rows(np.arange(15.0).reshape(5, 3), width=4)
    np.testing.assert_array_equal(rows3[1, 0], [12, 13, 14])


def test_bounding_spheres_hold_their_cells(grid):
    rng = np.random.default_rng(3)
    pts = grid.local_points * 1e-3 + rng.normal(size=grid.local_points.shape) * 1e-6
    c, r = buffers.bounding_spheres(pts, grid.tets)
    d = np.linalg.norm(pts[grid.tets] - c[:, None, :].astype(np.float64), axis=2)
    assert (d <= r[:, None]).all()
    # Five tets per hex: the longest edges are face diagonals.
    longest = buffers.longest_edge(grid.local_points, grid.tets)
    assert np.sqrt(2) / 3 <= longest <= np.sqrt(2) / 3 * (1 + 3e-6)


def test_visible_mask_sees_a_peak_between_the_vertex_values():
    # Extinction only on (0.4, 0.6): a cell with values 0.1..0.9 spans it even
    # though all four of its vertex values have zero extinction.
    tf = TransferFunction([0.0, 0.4, 0.5, 0.6, 1.0], np.full((5, 3), 0.5), [0, 0, 3, 0, 0])
    lo = np.array([0.1, 0.0, 0.61, 0.45, 0.5])
    hi = np.array([0.9, 0.4, 1.00, 0.45, 0.5])
    np.testing.assert_array_equal(cull.visible_mask(lo, hi, tf), [True, False, False, True, True])


def test_cell_ranges(grid):
    lo, hi = buffers.cell_ranges(grid.tets, grid.field("f"))
    s = grid.field("f")[grid.tets]
    np.testing.assert_array_equal(lo, s.min(1))
    np.testing.assert_array_equal(hi, s.max(1))


def _projected_boxes(mesh, frame):
    """Exact pixel bounding boxes of the cells in front of the eye, (m, 4), and
    whether every vertex is in front (perspective)."""
    basis = np.stack([frame.right, frame.up, frame.forward])
    q = (mesh.local_points - frame.origin) @ basis.T
    q = q[mesh.tets]                                             # (m, 4, 3)
    if frame.perspective:
        front = (q[..., 2] > 0).all(axis=1)
        xy = q[..., :2] / np.where(q[..., 2:] > 0, q[..., 2:], 1.0)
    else:
        front = np.ones(len(q), bool)
        xy = q[..., :2]
    s = np.array([frame.sx, frame.sy])
    px = (xy / s + 1) * 0.5 * np.array([frame.width, frame.height])
    return px.min(axis=1), px.max(axis=1), front


@pytest.mark.parametrize("cam_kind", ["ortho", "perspective", "inside"])
def test_classify_cells_is_conservative(cam_kind):
    pts, tets = grid_tets(6, scheme=6)
    mesh = TetMesh(pts, tets)
    if cam_kind == "ortho":
        cam = Camera.ortho((0.3, -0.4, -1), (0, 1, 0), (0.3, 0.6, 0.5), 0.12)
    elif cam_kind == "perspective":
        cam = Camera.perspective((0.5, 0.4, 1.3), (0.2, 0.6, 0.2), (0, 1, 0), 40)
    else:
        cam = Camera.perspective((0.55, 0.45, 0.5), (0.9, 0.3, 0.1), (0, 1, 0), 60)
    w, h = 64, 48
    frame = PixelGrid(cam, w, h).local_frame(mesh.offset)
    c, r = buffers.bounding_spheres(mesh.local_points, mesh.tets)
    limit = 20.0
    cls = cull.classify_cells(c, r, frame, limit, paper_near=True)
    lo, hi, front = _projected_boxes(mesh, frame)
    # Culled cells are off screen (or wholly behind the eye).
    off = (hi[:, 0] < 0) | (lo[:, 0] > w) | (hi[:, 1] < 0) | (lo[:, 1] > h)
    culled = cls == cull.CULLED
    assert (off[culled & front]).all()
    if cam_kind == "perspective":
        assert culled.any()
    # Sprites: every vertex in front and the clipped box fits the limit.
    sprite = cls == cull.SPRITE
    assert front[sprite].all()
    ext = np.minimum(hi, [w, h]) - np.maximum(lo, 0)
    assert (ext[sprite].max(axis=1) + 1 <= limit).all()
    # Cells reaching behind the eye are never sprites; NEAR with paper_near.
    assert set(np.unique(cls[~front & ~culled])) <= {cull.NEAR}
    assert (cls == cull.QUAD).any() or (cls == cull.NEAR).any()


def test_runs_keep_order_and_absorb_short_sprite_runs():
    S, Q, N = cull.SPRITE, cull.QUAD, cull.NEAR
    cls = np.array([Q] * 3 + [S] * 5 + [Q] * 2 + [S] * 1000 + [N] * 4, np.uint8)
    runs = _runs(cls)
    assert runs == [(Q, 0, 10), (S, 10, 1000), (N, 1010, 4)]
    assert sum(c for _, _, c in runs) == len(cls)
    assert _runs(np.array([], np.uint8)) == []
    assert _runs(np.full(7, S, np.uint8)) == [(S, 0, 7)]
