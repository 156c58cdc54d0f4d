"""The viewer's trame app without a browser or GL: the page's state and what its
callbacks queue for the render thread (the render thread is not started)."""

import numpy as np
import pytest

from tetsprite.sorter import seismic_grid
from tetsprite.sorter.mesh import TetMesh

pytest.importorskip("trame", reason="the view extra is not installed: pip install 'tetsprite[view]'")
pytest.importorskip("trame_rca")
pytest.importorskip("trame_color_opacity_editor")

from tetsprite.viewer.app import ViewerApp, ViewerError, check_port  # noqa: E402


class FakeSeries:
    """The TimeSeries interface over one grid whose field grows with time."""

    def __init__(self, n_steps=3):
        self._base = seismic_grid(3)
        self.times = np.arange(n_steps, dtype=np.float64) * 0.5
        self.static_mesh = True
        self.field_names = ["seismic"]

    def __len__(self):
        return len(self.times)

    def values(self, name, step):
        return np.asarray(self._base.field(name), dtype=np.float64) * (1 + step)

    def mesh(self, step=0):
        return TetMesh(self._base.points, self._base.tets,
                       fields={"seismic": self.values("seismic", step)})


def _queued(app):
    return app.service.queue.take(timeout=0)


def test_page_state_and_callbacks(tmp_path):
    app = ViewerApp(FakeSeries(), out_dir=tmp_path)
    st = app.server.state
    assert st.field_names == ["seismic"] and st.n_steps == 3 and st.times == [0.0, 0.5, 1.0]
    assert st.scalar_range == list(app.model.field_range)
    assert len(st.histogram) > 1 and max(h[1] for h in st.histogram) == 1.0
    # nothing is rendered before the page reports the image area's size
    app.reset_camera()
    assert _queued(app) is None
    app.on_resize({"w": 320, "h": 200, "p": 1})
    req = _queued(app)
    assert req is not None and req.size == (320, 200) and not req.preview
    # a drag: previews while moving, the full frame on release
    app.on_mouse({"type": "LeftButtonPress", "x": 10, "y": 10, "w": 320, "h": 200})
    assert _queued(app) is None
    app.on_mouse({"type": "MouseMove", "x": 40, "y": 10, "w": 320, "h": 200})
    moved = _queued(app)
    assert moved.preview and moved.camera != req.camera
    app.on_mouse({"type": "LeftButtonRelease", "x": 40, "y": 10})
    assert not _queued(app).preview
    # a time step: the values of that step, the histogram follows
    hist0 = st.histogram
    app._on_step(2)
    req = _queued(app)
    assert req.data_key == ("seismic", 2)
    assert np.allclose(req.data()[1], FakeSeries().values("seismic", 2))
    assert st.histogram != hist0
    # transfer-function edits from the editor
    lo, hi = app.model.field_range
    app._on_nodes(color_nodes=st.color_nodes, opacity_nodes=[[lo, 1.0], [hi, 1.0]])
    edited = _queued(app)
    assert edited.preview and np.allclose(edited.tf.tau, edited.tf.tau_max)
    app._on_colormap("gray")
    assert np.allclose(_queued(app).tf.rgb[0], 0.0)
    # saving writes into the output folder, under a name the server chooses
    app.save_image()
    req = _queued(app)
    assert req.save_to.startswith(str(tmp_path)) and req.save_to.endswith(".png")
    # the page can only choose among the data set's own fields
    with pytest.raises(ValueError, match="no field named"):
        app._on_field("/etc/passwd")


def test_check_port():
    import socket
    assert check_port("127.0.0.1", 0) == 0
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match=f"port {port} on 127.0.0.1 is in use"):
            check_port("127.0.0.1", port)
    with pytest.raises(ViewerError, match="--port"):
        check_port("127.0.0.1", 70000)


def test_the_viewer_modules_import_no_gl():
    import subprocess
    import sys
    code = ("import sys, tetsprite.cli, tetsprite.viewer.app, tetsprite.viewer.state; "
            "bad = [m for m in ('moderngl', 'glcontext') if m in sys.modules]; "
            "assert not bad, bad")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_binding_every_interface_warns():
    import socket
    import subprocess
    import sys
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        s.listen(1)
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "tetsprite", "view", "seismic", "--host",
                            "0.0.0.0", "--port", str(port), "--no-browser"],
                           capture_output=True, text=True, timeout=60)
    assert "warning: --host 0.0.0.0 serves the viewer to every machine" in r.stderr
    assert r.returncode == 1 and f"port {port} on 0.0.0.0 is in use" in r.stderr
