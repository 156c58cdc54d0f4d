"""The viewer's state without a browser: camera gestures, transfer-function
edits, time steps of a (fake) time series, the newest-frame-only queue, and
the render thread drawing only the newest request."""

import math
import threading
import time

import numpy as np
import pytest

from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.transfer import COLORMAPS, TransferFunction
from tetsprite.sorter import seismic_grid
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.view import Camera
from tetsprite.viewer.camera import ZOOM_STEP, CameraRig, rotation
from tetsprite.viewer.data import Dataset, default_field
from tetsprite.viewer.requests import Closed, NewestOnlyQueue
from tetsprite.viewer.state import FULL, PREVIEW, ViewerState, drag_mode
from tetsprite.viewer.transfer import (clean_nodes, histogram_nodes, nodes_from_colormap,
                                       tf_from_nodes)

BOUNDS = np.array([[0.0, -1.0, 2.0], [4.0, 3.0, 4.0]])


class FakeSeries:
    """The TimeSeries interface over one grid whose field changes with time."""

    def __init__(self, n_steps=4, static=True, n=3):
        self._base = seismic_grid(n)
        self.times = np.linspace(0.0, 1.5, n_steps)
        self.static_mesh = static
        self.field_names = ["pressure", "seismic"]

    def __len__(self):
        return len(self.times)

    def values(self, name, step):
        v = np.asarray(self._base.field("seismic"), dtype=np.float64)
        return v * (1 + step) if name == "seismic" else v + 10.0 * step

    def mesh(self, step=0):
        m = self._base
        return TetMesh(m.points, m.tets, fields={k: self.values(k, step) for k in self.field_names})


def _close(a, b, tol=1e-9):
    return np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol)


# ------------------------------------------------------------------ camera
def test_reset_is_the_default_view():
    mesh = seismic_grid(3)
    rig = CameraRig(mesh.bounds)
    rig.rotate(40, -25, (300, 300))
    rig.pan(10, 5, (300, 300))
    rig.zoom_by(3)
    rig.reset()
    assert rig.camera(1.0) == Camera.default(mesh)


def test_rotation_keeps_an_orthonormal_frame_and_the_centre_distance():
    rig = CameraRig(BOUNDS)
    rig.pan(30, -20, (200, 100))
    before = np.linalg.norm(rig.focal - rig.centre)
    for dx, dy in [(13, 7), (-40, 2), (5, -60), (100, 100)]:
        rig.rotate(dx, dy, (200, 100))
    basis = np.stack([rig.right, rig.up, rig.back])
    assert _close(basis @ basis.T, np.eye(3))
    assert _close(np.cross(rig.right, rig.up), rig.back)
    # rotation is about the data centre: the panned focal point orbits it
    assert math.isclose(np.linalg.norm(rig.focal - rig.centre), before, rel_tol=1e-9)


def test_horizontal_drag_turns_about_up_vertical_about_right():
    rig = CameraRig(BOUNDS, degrees_per_pixel=1.0)
    deg = 90 * 512 / 512
    rig.rotate(deg, 0, (512, 512))       # 90 degrees: the eye goes from +z to -x
    assert _close(rig.back, [-1, 0, 0], 1e-12) and _close(rig.up, [0, 1, 0], 1e-12)
    rig.reset()
    rig.rotate(0, deg, (512, 512))       # dragging up: the eye goes below
    assert _close(rig.back, [0, -1, 0], 1e-12) and _close(rig.up, [0, 0, 1], 1e-12)
    assert _close(rotation([0, 0, 1], 90) @ [1, 0, 0], [0, 1, 0])


def test_zoom_and_projection():
    rig = CameraRig(BOUNDS)
    r = rig.radius
    assert math.isclose(rig.camera(1.0).half_height, r)
    rig.zoom_by(2)
    assert math.isclose(rig.camera(1.0).half_height, r / ZOOM_STEP ** 2)
    # a tall image fits the bounding sphere in its width
    assert math.isclose(rig.camera(0.5).half_height, 2 * r / ZOOM_STEP ** 2)
    rig.set_perspective(True)
    cam = rig.camera(1.0)
    assert cam.kind == "perspective"
    d = np.linalg.norm(np.subtract(cam.eye, cam.target))
    assert math.isclose(d, r / math.sin(math.radians(cam.fov_y) / 2) / ZOOM_STEP ** 2)
    near = d
    rig.zoom_by(1)
    cam = rig.camera(1.0)
    assert np.linalg.norm(np.subtract(cam.eye, cam.target)) < near
    rig.zoom_by(-1e6)                     # clamped, never negative or zero
    assert rig.zoom > 0


def test_pan_moves_the_data_with_the_mouse():
    mesh = seismic_grid(3)
    rig = CameraRig(mesh.bounds)
    w, h = 200, 100
    centre_px = lambda cam: _pixel_of(cam, rig.centre, w, h)
    px0 = centre_px(rig.camera(w / h))
    rig.pan(20, 10, (w, h))               # 20 px right, 10 px up (y up)
    px1 = centre_px(rig.camera(w / h))
    assert _close(px1 - px0, [20, -10], 1e-6)        # image rows grow downwards
    rig.set_perspective(True)
    rig.reset()
    rig.set_perspective(True)
    px0 = centre_px(rig.camera(w / h))
    rig.pan(-15, 5, (w, h))
    px1 = centre_px(rig.camera(w / h))
    assert _close(px1 - px0, [-15, -5], 1e-6)


def _pixel_of(cam, p, w, h):
    """Column and row (pixel units, CONTRACT.md's ray model) of point p."""
    right, up, f = cam.basis()
    if cam.is_ortho:
        rel = np.asarray(p) - np.asarray(cam.center)
        x, y = rel @ right / (cam.half_height * w / h), rel @ up / cam.half_height
    else:
        rel = np.asarray(p) - np.asarray(cam.eye)
        t = math.tan(math.radians(cam.fov_y) / 2)
        z = rel @ f
        x, y = rel @ right / z / (t * w / h), rel @ up / z / t
    return np.array([(x + 1) / 2 * w, (1 - y) / 2 * h])


def test_drag_modes_and_events():
    assert drag_mode({"type": "LeftButtonPress"}) == "rotate"
    assert drag_mode({"type": "LeftButtonPress", "shiftKey": 1}) == "pan"
    assert drag_mode({"type": "LeftButtonPress", "ctrlKey": 1}) == "zoom"
    assert drag_mode({"type": "MiddleButtonPress"}) == "pan"
    assert drag_mode({"type": "RightButtonPress"}) == "zoom"
    assert drag_mode({"type": "MouseMove"}) is None
    s = ViewerState(seismic_grid(3), size=(300, 200))
    cam0 = s.camera()
    assert s.handle_event({"type": "MouseMove", "x": 5, "y": 5}) is None   # no drag yet
    assert s.handle_event({"type": "LeftButtonPress", "x": 100, "y": 100, "w": 300, "h": 200}) is None
    assert s.handle_event({"type": "MouseMove", "x": 130, "y": 90, "w": 300, "h": 200}) == PREVIEW
    assert s.camera() != cam0
    assert s.handle_event({"type": "LeftButtonRelease", "x": 130, "y": 90}) == FULL
    assert s.handle_event({"type": "LeftButtonRelease"}) is None            # no second release
    z = s.rig.zoom
    assert s.handle_event({"type": "MouseWheel", "spinY": -1}) == PREVIEW
    assert s.rig.zoom > z                                                   # wheel up zooms in
    assert s.handle_event({"type": "EndMouseWheel"}) == FULL
    s.reset_camera()
    assert s.camera() == Camera.framing(seismic_grid(3), view_dir=(0, 0, -1), up=(0, 1, 0),
                                        aspect=1.5)


# ------------------------------------------------------------------ transfer function
def test_nodes_make_the_transfer_function():
    color = [[0.0, [1, 0, 0]], [2.0, [0, 0, 1]]]
    opacity = [[1.0, 0.0], [3.0, 1.0]]
    tf = tf_from_nodes(color, opacity, tau_max=4.0, field_range=(0, 3))
    assert _close(tf.s, [0, 1, 2, 3])
    rgb, tau = tf.evaluate(np.array([0.0, 1.0, 2.0, 3.0, 5.0]))
    assert _close(rgb[1], [0.5, 0, 0.5]) and _close(rgb[3], [0, 0, 1])
    assert _close(tau, [0, 0, 2, 4, 4])


def test_malformed_nodes_are_skipped_and_values_clipped():
    s, v = clean_nodes([[1, [0, 0, 0]], ["x", [1, 1, 1]], [float("nan"), [1, 1, 1]],
                        [0, [1, 2, 3]], [0, [0, 0, 0]], [2]], 3)
    assert _close(s, [0, 1])
    tf = tf_from_nodes([[0, [2, -1, 0.5]]], [[0, 5.0]], tau_max=1.0, field_range=(0, 1))
    rgb, tau = tf.evaluate(np.array([0.5]))
    assert _close(rgb[0], [1, 0, 0.5]) and _close(tau, [1.0])
    empty = tf_from_nodes([], [], tau_max=1.0, field_range=(2, 3))
    assert empty.tau_max == 0 and _close(empty.s, [2, 3])


def test_colormap_nodes_and_histogram():
    for name in ("viridis", "gray"):
        color, opacity = nodes_from_colormap(name, (-1.0, 3.0), n=5)
        assert [c[0] for c in color] == [-1.0, 0.0, 1.0, 2.0, 3.0]
        ref = TransferFunction.from_colormap(name, field_range=(-1, 3), n=5)
        assert _close([c[1] for c in color], ref.rgb)
        assert opacity == [[-1.0, 0.0], [3.0, 1.0]]
    h = histogram_nodes(np.array([0.0, 0.0, 0.0, 1.0]), bins=2)
    assert h == [[0.25, 1.0], [0.75, 1 / 3]]
    assert histogram_nodes(np.full(5, 2.0)) == [[2.0, 1.0]]


def test_state_tf_edits():
    mesh = seismic_grid(3)
    s = ViewerState(mesh)
    lo, hi = s.field_range
    tf0 = s.tf
    assert math.isclose(tf0.s[0], lo) and math.isclose(tf0.s[-1], hi)
    s.set_opacity(2.0)
    assert math.isclose(s.tf.tau_max, 2 * tf0.tau_max)
    s.set_nodes(opacity_nodes=[[lo, 1.0], [hi, 1.0]])
    assert _close(s.tf.tau, s.tf.tau_max)
    s.set_colormap("gray")
    assert s.tf != tf0 and _close(s.tf.rgb[0], [0, 0, 0])
    assert s.opacity_nodes == [[lo, 1.0], [hi, 1.0]]            # recolouring keeps opacity
    with pytest.raises(ValueError, match="unknown colormap"):
        s.set_colormap("rainbow-unicorn")
    assert set(COLORMAPS) >= {"viridis", "gray"}
    with pytest.raises(ValueError, match="no field named"):
        s.set_field("../../etc/passwd")


# ------------------------------------------------------------------ data and time
def test_default_field_skips_constant_fields():
    m = seismic_grid(2)
    m.add_field("a_const", np.ones(m.n_points))
    assert default_field(m) == "seismic"
    m2 = TetMesh(m.points, m.tets, fields={"b": np.ones(m.n_points), "a": np.ones(m.n_points)})
    assert default_field(m2) == "a"


def test_time_steps_of_a_series():
    series = FakeSeries(n_steps=4)
    s = ViewerState(series, field="seismic")
    assert s.data.is_series and s.data.n_steps == 4 and s.field == "seismic"
    mesh0, v0, static = s.request().data()
    assert static and _close(v0, series.values("seismic", 0))
    s.set_step(2)
    req = s.request()
    assert req.data_key == ("seismic", 2)
    assert _close(req.data()[1], series.values("seismic", 2))
    assert s.next_step() == 3 and s.next_step() == 0          # wraps around
    with pytest.raises(ValueError, match="outside"):
        s.set_step(4)
    s.set_field("pressure")
    assert s.field_range == s.data.field_range("pressure", 0)
    single = ViewerState(seismic_grid(2))
    assert single.data.n_steps == 1 and single.next_step() == 0
    with pytest.raises(TypeError):
        Dataset(object())


def test_requests_are_complete_and_increasing():
    s = ViewerState(seismic_grid(3), size=(320, 240), preview_scale=0.25)
    a, b = s.request(preview=True), s.request()
    assert b.serial > a.serial and a.preview and not b.preview
    assert a.size == (320, 240) and s.preview_size == (80, 60)
    assert a.camera == s.camera() and a.tf == s.tf


# ------------------------------------------------------------------ queue
def test_newest_only_queue_drops_intermediate_states():
    q = NewestOnlyQueue()
    assert q.take(timeout=0.01) is None
    for k in range(5):
        q.put(k)
    assert q.take() == 4 and q.dropped == 4
    assert q.take(timeout=0.01) is None
    got = []
    t = threading.Thread(target=lambda: got.append(q.take(timeout=5)))
    t.start()
    q.put("late")
    t.join(5)
    assert got == ["late"]
    q.close()
    with pytest.raises(Closed):
        q.take()
    with pytest.raises(Closed):
        q.put(1)


# ------------------------------------------------------------------ render thread
@pytest.mark.gl
def test_render_thread_draws_the_newest_request_then_the_full_frame(renderer):
    from tetsprite.viewer.render_service import RenderService
    renderer(8, 8)                          # skips where there is no EGL
    mesh = seismic_grid(4)
    s = ViewerState(mesh, size=(48, 40), preview_scale=0.5)
    frames, done = [], threading.Event()
    gate = threading.Event()

    def on_frame(req, frame, full):
        gate.wait(10)                        # hold the thread on its first frame
        frames.append((req.serial, full, frame.image.shape, frame))
        if full and req.serial == last.serial:
            done.set()

    svc = RenderService(on_frame, preview_scale=0.5, settle=0.05, sort_backend="numpy").start()
    try:
        first = s.request(preview=True)
        svc.submit(first)
        time.sleep(0.3)                      # the thread is inside the first frame now
        for dx in range(1, 6):
            s.rig.rotate(10 * dx, 0, s.size)
            last = s.request(preview=True)
            svc.submit(last)
        gate.set()
        assert done.wait(60), "no full frame after the previews"
    finally:
        svc.stop()
    assert not svc.running
    serials = [f[0] for f in frames]
    # only the first and the newest requests were drawn; the newest as a
    # preview at half size, then (settled) at full size
    assert serials == [first.serial, last.serial, last.serial]
    assert svc.dropped == 4
    assert [f[1] for f in frames] == [False, False, True]
    assert frames[1][2] == (20, 24, 4) and frames[2][2] == (40, 48, 4)
    ref = render_reference(mesh, s.field, last.tf, last.camera, 48, 40)
    assert image_error(frames[2][3].image, ref)["rmse_255"] < 2.0


@pytest.mark.gl
@pytest.mark.parametrize("static", [True, False])
def test_time_steps_upload_scalars_only_for_a_static_mesh(renderer, static):
    from tetsprite.viewer.render_service import RenderService
    renderer(8, 8)                          # skips where there is no EGL
    series = FakeSeries(n_steps=3, static=static)
    s = ViewerState(series, field="seismic", size=(32, 32))
    frames = []
    done = threading.Event()

    def on_frame(req, frame, full):
        frames.append((req.data_key, frame))
        if len(frames) == 3:
            done.set()

    svc = RenderService(on_frame, sort_backend="numpy").start()
    try:
        for step in range(3):
            s.set_step(step)
            svc.submit(s.request())
            deadline = time.monotonic() + 30
            while len(frames) <= step and time.monotonic() < deadline:
                time.sleep(0.01)
        assert done.wait(30)
    finally:
        svc.stop()
    assert [k for k, _ in frames] == [("seismic", 0), ("seismic", 1), ("seismic", 2)]
    assert (svc.mesh_uploads, svc.field_updates) == ((1, 2) if static else (3, 0))
    mesh = series.mesh(2)
    ref = render_reference(mesh, "seismic", s.tf, s.camera(), 32, 32)
    assert image_error(frames[2][1].image, ref)["rmse_255"] < 2.0
