"""Compositing on tiny framebuffers against a numpy emulation of the blend.

Stacks of disjoint tetrahedra with one constant scalar each: a pixel's ray
crosses cell ``k`` over a length ``L_k`` (exact, from the reference's ray
tracer), the cell's premultiplied colour is the pre-integration table's fetch
(``table.lookup``, the numpy twin of the texture), and the blend
``(ONE_MINUS_DST_ALPHA, ONE)`` composites them in the order they are drawn.
"""

import numpy as np
import pytest

from tetsprite import Camera
from tetsprite.renderer.exact import camera_ray_cells
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter.mesh import TetMesh

pytestmark = pytest.mark.gl

_BASE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def stack(sizes, values):
    """Disjoint tets (cell k scaled by sizes[k]) stacked along z, constant values[k]."""
    pts, tets, field, z = [], [], [], 0.0
    for k, (size, v) in enumerate(zip(sizes, values)):
        pts.append(_BASE * size + [0.0, 0.0, z])
        tets.append(np.arange(4) + 4 * k)
        field += [v] * 4
        z += size + 0.1
    return TetMesh(np.concatenate(pts), np.array(tets), fields={"s": np.array(field)})


# Control points on the table's texel centres (res_s = 4 over [0, 1]).
TF = TransferFunction([0.0, 1 / 3, 2 / 3, 1.0],
                      [[0.9, 0.1, 0.1], [0.1, 0.8, 0.2], [0.2, 0.3, 0.9], [0.9, 0.9, 0.2]],
                      [1.5, 3.0, 0.8, 6.0])
VALUES = [0.0, 2 / 3, 1 / 3, 1.0, 2 / 3]


def emulate(scene, cam, w, h, order, quantize=None, texel_dtype=None):
    """Front-to-back blend of the table's colours (texels rounded to
    ``texel_dtype`` when given), in draw order: (h, w, 4)."""
    mesh, table = scene.mesh, scene.table
    starts, cells, t0, t1 = camera_ray_cells(mesh, cam, w, h)
    u = TF.coordinate(mesh.field("s")[mesh.tets[:, 0]])
    rank = np.empty(mesh.n_cells, int)
    rank[np.asarray(order)] = np.arange(len(order))
    out = np.zeros((w * h, 4))
    for p in range(w * h):
        seg = slice(starts[p], starts[p + 1])
        c, length = cells[seg], (t1 - t0)[seg]
        keep = np.isin(c, order)
        c, length = c[keep], length[keep]
        acc = np.zeros(4)
        for k in np.argsort(rank[c]):
            src = table.lookup(u[c[k]], u[c[k]], length[k], texel_dtype)
            acc = acc + (1 - acc[3]) * src
            if quantize:
                acc = np.round(acc * quantize) / quantize
        out[p] = acc
    return out.reshape(h, w, 4)


def get(renderer, w, h, framebuffer="rgba32f", fragment="planes", table_format="f4"):
    # the table itself (emulate() blends its lookups): never the pieces
    return renderer(w, h, framebuffer=framebuffer, fragment=fragment, table_res=(4, 16),
                    integration="table", table_format=table_format)


CAM = Camera.ortho((0.15, 0.1, -1.0), (0, 1, 0), (0.3, 0.3, 2.5), 0.55)


@pytest.mark.parametrize("fragment", ["planes", "paper"])
@pytest.mark.parametrize("size", [(4, 4), (8, 6)])
def test_blend_follows_the_draw_order(renderer, fragment, size):
    w, h = size
    r = get(renderer, w, h, fragment=fragment)
    mesh = stack([1.0] * 5, VALUES)
    sc = r.scene(mesh, field="s", tf=TF)
    for order in ([0, 1, 2, 3, 4], [4, 3, 2, 1, 0], [2, 0, 4], [3]):
        img = r.render(sc, CAM, order=order).image
        ref = emulate(sc, CAM, w, h, order)
        np.testing.assert_allclose(img, ref, rtol=2e-4, atol=2e-5, err_msg=f"order {order}")
        assert r.error == "GL_NO_ERROR"
    sc.release()


@pytest.mark.parametrize("framebuffer, quantize, atol", [("rgba16f", None, 2e-3),
                                                         ("rgba8", 255.0, 2.01 / 255)])
def test_low_precision_framebuffers(renderer, framebuffer, quantize, atol):
    r = get(renderer, 6, 6, framebuffer=framebuffer)
    mesh = stack([1.0] * 5, VALUES)
    sc = r.scene(mesh, field="s", tf=TF)
    order = [0, 1, 2, 3, 4]
    img = r.render(sc, CAM, order=order).image
    assert img.dtype == np.float32 and img.shape == (6, 6, 4)
    ref = emulate(sc, CAM, 6, 6, order, quantize=quantize)
    np.testing.assert_allclose(img, ref, rtol=2e-3, atol=atol)
    sc.release()


def test_a_half_float_table_is_read_as_its_twin_reads_it(renderer):
    """table_format="f2": the GPU reads float16 texels.  ``lookup(...,
    texel_dtype=np.float16)`` (what the auto integration's probe reads for
    such a table) matches the frame; the float32 texels do not."""
    r = get(renderer, 8, 6, table_format="f2")
    mesh = stack([1.0] * 5, VALUES)
    sc = r.scene(mesh, field="s", tf=TF)
    order = [0, 1, 2, 3, 4]
    img = r.render(sc, CAM, order=order).image
    half = emulate(sc, CAM, 8, 6, order, texel_dtype=np.float16)
    single = emulate(sc, CAM, 8, 6, order)
    np.testing.assert_allclose(img, half, rtol=2e-4, atol=2e-5)
    assert np.abs(img - single).max() > 4 * np.abs(img - half).max()
    sc.release()


def test_order_is_kept_across_sprite_and_quad_runs(renderer):
    """Big and small cells alternate; with a tiny sprite limit the big ones take
    the geometry-shader path; the runs are drawn in order."""
    r = get(renderer, 8, 8)
    mesh = stack([1.0, 0.3, 1.0, 0.3, 0.3, 1.0], [0.0, 1.0, 1 / 3, 2 / 3, 1.0, 2 / 3])
    sc = r.scene(mesh, field="s", tf=TF)
    cam = Camera.ortho((0.05, 0.05, -1.0), (0, 1, 0), (0.2, 0.2, 2.5), 0.5)
    order = np.arange(6)
    ref = emulate(sc, cam, 8, 8, order)
    saved = r.max_point_size, r.min_sprite_run
    try:
        r.max_point_size, r.min_sprite_run = 8.0, 1
        frame = r.render(sc, cam, order=order)
        assert frame.n_sprites == 3 and frame.n_quads == 3 and frame.n_runs == 5
        np.testing.assert_allclose(frame.image, ref, rtol=2e-4, atol=2e-5)
        r.max_point_size = 1.0          # everything through the quad path
        quads = r.render(sc, cam, order=order)
        assert quads.n_quads == 6 and quads.n_runs == 1
        np.testing.assert_allclose(quads.image, ref, rtol=2e-4, atol=2e-5)
    finally:
        r.max_point_size, r.min_sprite_run = saved
    sprites = r.render(sc, cam, order=order)
    assert sprites.n_sprites == 6
    np.testing.assert_allclose(sprites.image, ref, rtol=2e-4, atol=2e-5)
    sc.release()


def test_rows_are_flipped_so_row_0_is_the_top(renderer):
    r = get(renderer, 4, 4)
    mesh = stack([1.0], [1.0])
    sc = r.scene(mesh, field="s", tf=TF)
    # Looking down -z at the tet's corner (0, 0): it fills the lower left.
    cam = Camera.ortho((0, 0, -1.0), (0, 1, 0), (0.5, 0.5, 0.5), 0.5)
    a = r.render(sc, cam, order=[0]).image[..., 3]
    assert a[3, 0] > 0 and a[1, 0] > 0 and a[0, 1] == 0 and a[0, 3] == 0
    np.testing.assert_allclose(a, emulate(sc, cam, 4, 4, [0])[..., 3], rtol=2e-4, atol=2e-5)
    sc.release()


def test_segments_below_the_log_axis_shortest_length(renderer):
    # Dense tiny cells in front of a big one: the table's log axis starts at
    # max_length / 1000 (the big cell's edge sets max_length), the tiny cells'
    # segments are all shorter, at optical depths up to ~2 there, so the
    # fragment stage carries the shortest entry down by the power law; it must
    # do what the numpy twin (table.lookup) does.
    tf = TransferFunction(TF.s, TF.rgb, TF.tau * 1000.0)
    mesh = stack([1.0, 0.001, 0.001, 0.001], [1.0, 0.0, 2 / 3, 1 / 3])
    r = renderer(8, 8, table_res=(4, 16), length_axis="log", integration="table")
    sc = r.scene(mesh, field="s", tf=tf)
    t = sc.table
    assert t.length_axis == "log" and t.min_length == pytest.approx(t.max_length / 1000)
    cam = Camera.ortho((0.0, 0.0, -1.0), (0, 1, 0), (0.0004, 0.0004, 2.0), 0.0005)
    starts, cells, t0, t1 = camera_ray_cells(mesh, cam, 8, 8)
    short = (cells > 0) & (t1 - t0 < t.min_length)
    assert short.sum() >= 32                                 # most pixels cross tiny cells
    a_min = t.lookup(tf.coordinate(0.0), tf.coordinate(0.0), t.min_length)[3]
    assert a_min > 0.3                                       # the power law, not its linear limit
    order = np.arange(4)[::-1]                               # the tiny cells lie in front
    img = r.render(sc, cam, order=order).image
    ref = emulate(sc, cam, 8, 8, order)
    assert ref[..., 3].max() > 0.5
    np.testing.assert_allclose(img, ref, rtol=2e-4, atol=2e-5)
    sc.release()
