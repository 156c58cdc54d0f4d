"""The web page of ``tetsprite view``: a trame app around the render thread.

Layout (trame, Vue 3, trame-vuetify): the image area fills the page -- a
``RemoteControlledArea`` of trame-rca, to which this module registers its own
area adapter, so the page's mouse events come to
:meth:`ViewerState.handle_event` and the render thread's frames go back as
JPEG images -- with the frame's timings and cells drawn in its corner; the
drawer holds the field selector, the colormap presets, the
colour-opacity editor (trame-color-opacity-editor) over the field's
histogram, an opacity scale, the projection toggle, reset camera, the time
slider with play/pause (time series only) and "save image" (the
full-resolution frame, written as a PNG into the output folder on the server
and offered as a download).

The page sees only the data set the app was started with: it can choose
among the data set's fields, colormap names and time steps, never a path.
Only a browser given the printed URL connects: it carries a secret trame
draws at random on every start (``--authKey auto``).
"""

import asyncio
import base64
import io
import logging
import os
import time
from pathlib import Path

from ..errors import TetspriteError
from ..renderer.image import save_png, to_rgb8
from ..renderer.transfer import COLORMAPS
from .render_service import RenderService
from .state import FULL, PREVIEW, ViewerState
from .transfer import histogram_nodes

__all__ = ["ViewerApp", "ViewerError", "BACKGROUND", "require_trame", "check_port", "encode_jpeg"]

log = logging.getLogger("tetsprite.viewer")

#: Colour the page's images are composited over (and saved images).
BACKGROUND = (0.11, 0.11, 0.13)
_AREA = "tetsprite_view"
_INSTALL = "pip install 'tetsprite[view]'"


class ViewerError(TetspriteError, RuntimeError):
    """The viewer cannot start (a missing package, a port in use, ...)."""


def require_trame():
    """Import the web packages, or raise :class:`ViewerError` with the install hint."""
    try:
        import trame  # noqa: F401
        import trame_color_opacity_editor  # noqa: F401
        import trame_rca  # noqa: F401
        import trame_vuetify  # noqa: F401
    except ImportError as exc:
        raise ViewerError(f"`tetsprite view` needs the web packages ({exc.name} is missing): "
                          f"{_INSTALL}") from None


def encode_jpeg(image, quality, background=BACKGROUND):
    """Premultiplied ``image`` (h, w, 4) float32 -> JPEG bytes over ``background``."""
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(to_rgb8(image, background)).save(buf, format="JPEG", quality=int(quality))
    return buf.getvalue()


def check_port(host, port):
    """``port`` if it is free on ``host`` (0: a free one is chosen by the
    system later), else :class:`ViewerError`."""
    import errno
    import socket
    port = int(port)
    if not 0 <= port <= 65535:
        raise ViewerError(f"--port must be in 0..65535, got {port}")
    if port == 0:
        return 0
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ViewerError(f"port {port} on {host} is in use; choose another with "
                                  "--port N (or --port 0 for any free one)") from None
            raise ViewerError(f"cannot listen on {host}:{port}: {exc.strerror}; check --host "
                              "and --port") from None
    return port


def _url_host(host):
    if host in ("0.0.0.0", "", "::"):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host


class _TrameArgv:
    """Hide our command line from trame, which parses ``sys.argv`` for its
    own options when it starts (ours are already applied), and ask it for a
    random secret (``--authKey auto``): only a browser given the printed URL,
    which carries it, can connect -- not another user of the machine who
    finds the port."""

    def __enter__(self):
        import sys
        self._saved, sys.argv = sys.argv, [sys.argv[0], "--authKey", "auto"]

    def __exit__(self, *exc):
        import sys
        sys.argv = self._saved


class _Area:
    """trame-rca's area adapter: size and mouse events in, images out."""

    def __init__(self, app):
        self.app = app
        self.area_name = _AREA
        self.streamer = None

    def set_streamer(self, streamer):
        self.streamer = streamer

    def update_size(self, _origin, size):
        self.app.on_resize(size)

    def on_interaction(self, _origin, event):
        self.app.on_mouse(event)

    def push(self, content, meta):
        if self.streamer is not None and content:
            self.streamer.push_content(self.area_name, meta, content)

    def reset(self):
        self.app.repush()

    def video_codecs(self):
        return []

    def negotiate_video(self, _codecs):
        return {"error": "not-a-video-stream"}


class ViewerApp:
    """A trame server showing one data set.

    Parameters
    ----------
    data : TetMesh, time series or :class:`~tetsprite.viewer.data.Dataset`
    field : str, optional, the field to start with
    title : str, shown in the toolbar
    out_dir : folder where "save image" writes its PNGs
    preview_scale, settle : see :class:`RenderService`
    sort_backend : "auto", "opencl" or "numpy"
    play_interval : seconds between time steps while playing
    """

    def __init__(self, data, field=None, title="tetsprite view", out_dir=".", preview_scale=0.5,
                 settle=0.25, sort_backend="auto", play_interval=0.5, renderer_options=None):
        require_trame()
        from trame.app import get_server
        self.model = ViewerState(data, field=field, preview_scale=preview_scale)
        self.title = title
        self.out_dir = Path(out_dir)
        self.play_interval = float(play_interval)
        self.server = get_server(f"tetsprite-view-{id(self)}", client_type="vue3")
        self.service = RenderService(self._on_frame, self._on_error, preview_scale=preview_scale,
                                     settle=settle, sort_backend=sort_backend,
                                     renderer_options=renderer_options)
        self.area = _Area(self)
        self.loop = None
        self.url = None
        self._last = None            # (meta, content) of the newest full frame pushed
        self._shown = 0              # serial of the newest frame pushed
        self._saves = 0
        self._size_known = False
        self._init_state()
        self._build_ui()
        self.server.controller.on_server_ready.add(self._on_ready)

    # ------------------------------------------------------------ state <-> page
    def _init_state(self):
        st, m = self.server.state, self.model
        st.field_names = m.data.field_names
        st.colormaps = list(COLORMAPS)
        st.field = m.field
        st.colormap = m.colormap
        st.opacity = m.opacity
        st.perspective = False
        st.n_steps = m.data.n_steps
        st.step = 0
        st.times = [float(t) for t in m.data.times]
        st.playing = False
        st.stats = "starting..."
        st.download_url = None
        st.download_name = None
        st.saved = ""
        self._publish_tf()
        st.change("field")(self._on_field)
        st.change("colormap")(self._on_colormap)
        st.change("opacity")(self._on_opacity)
        st.change("perspective")(self._on_perspective)
        st.change("step")(self._on_step)
        st.change("color_nodes", "opacity_nodes")(self._on_nodes)
        ctrl = self.server.controller
        ctrl.reset_camera = self.reset_camera
        ctrl.save_image = self.save_image
        ctrl.toggle_play = self.toggle_play

    def _publish_tf(self):
        st, m = self.server.state, self.model
        st.color_nodes = m.color_nodes
        st.opacity_nodes = m.opacity_nodes
        st.scalar_range = list(m.field_range)
        st.histogram = histogram_nodes(m.data.values(m.field, m.step))

    def _on_field(self, field, **_):
        if field == self.model.field:
            return
        self.model.set_field(field)          # a name from the list, or ValueError
        self._publish_tf()
        self.render(FULL)

    def _on_colormap(self, colormap, **_):
        if colormap == self.model.colormap:
            return
        self.model.set_colormap(colormap)
        self.server.state.color_nodes = self.model.color_nodes
        self.render(FULL)

    def _on_opacity(self, opacity, **_):
        self.model.set_opacity(float(opacity))
        self.render(PREVIEW)

    def _on_perspective(self, perspective, **_):
        self.model.set_perspective(bool(perspective))
        self.render(FULL)

    def _on_step(self, step, **_):
        if int(step) == self.model.step:
            return
        self.model.set_step(int(step))
        self.server.state.histogram = histogram_nodes(self.model.data.values(self.model.field,
                                                                             self.model.step))
        self.render(PREVIEW if self.model.playing else FULL)

    def _on_nodes(self, color_nodes, opacity_nodes, **_):
        if color_nodes == self.model.color_nodes and opacity_nodes == self.model.opacity_nodes:
            return
        self.model.set_nodes(color_nodes, opacity_nodes)
        self.render(PREVIEW)

    # ------------------------------------------------------------ actions
    def reset_camera(self):
        self.model.reset_camera()
        self.render(FULL)

    def save_image(self):
        """Render the full frame and write it as a PNG into ``out_dir``."""
        self._saves += 1
        name = f"tetsprite-view-{os.getpid()}-{self._saves:03d}.png"
        self.render(FULL, save_to=str(self.out_dir / name))

    def toggle_play(self):
        if self.model.data.n_steps < 2:
            return
        self.model.playing = not self.model.playing
        self.server.state.playing = self.model.playing
        if self.model.playing:
            asyncio.ensure_future(self._play())

    async def _play(self):
        while self.model.playing:
            await asyncio.sleep(self.play_interval)
            if not self.model.playing:
                break
            with self.server.state:
                self.server.state.step = (self.model.step + 1) % self.model.data.n_steps

    def render(self, quality=FULL, save_to=None, made_at=None):
        """Queue a frame of the current state (``"preview"`` or ``"full"``)."""
        if not self._size_known and save_to is None:
            return None
        req = self.model.request(preview=quality == PREVIEW, save_to=save_to, made_at=made_at)
        self.service.submit(req)
        return req

    # ------------------------------------------------------------ rca adapter
    def on_resize(self, size):
        w, h = float(size.get("w", 0) or 0), float(size.get("h", 0) or 0)
        if w < 16 or h < 16:
            return
        self.model.set_size(w, h)
        self._size_known = True
        self.render(FULL)

    def on_mouse(self, event):
        made_at = time.perf_counter()
        what = self.model.handle_event(event)
        if what is not None:
            self.render(what, made_at=made_at)

    def repush(self):
        if self._last is not None:
            self.area.push(self._last[1], self._last[0])

    # ------------------------------------------------------------ render thread side
    def _on_frame(self, req, frame, full):
        """In the render thread: encode, save, then hand to the event loop."""
        content = encode_jpeg(frame.image, 92 if full else 70)
        h, w = frame.image.shape[:2]
        meta = {"type": "image/jpeg", "codec": "", "w": w, "h": h,
                "st": int(time.time() * 1000), "key": "key", "quality": 92 if full else 70}
        saved = None
        if full and req.save_to:
            saved = save_png(frame.image, req.save_to, background=BACKGROUND)
        t = frame.timings
        stats = (f"{'full' if full else 'preview'} {w}x{h} | sort {t['sort'] * 1e3:.0f} ms, "
                 f"draw {t['draw'] * 1e3:.0f} ms | {frame.n_drawn:,} of "
                 f"{self.model.data.n_cells:,} cells drawn")
        if self.loop is not None:
            self.loop.call_soon_threadsafe(self._show, req, full, meta, content, stats, saved)

    def _on_error(self, req, exc):
        log.error("frame %d failed: %s", req.serial, exc)
        if self.loop is not None:
            self.loop.call_soon_threadsafe(self._set_stats, f"error: {exc}")

    def _show(self, req, full, meta, content, stats, saved):
        with self.server.state as st:
            if saved is not None:
                data = base64.b64encode(Path(saved).read_bytes()).decode("ascii")
                st.download_url = f"data:image/png;base64,{data}"
                st.download_name = Path(saved).name
                st.saved = f"saved {saved}"
            if req.serial < self._shown:
                return               # an older frame than one already shown
            self._shown = req.serial
            self.area.push(content, meta)
            if full:
                self._last = (meta, content)
            st.stats = stats

    def _set_stats(self, text):
        with self.server.state as st:
            st.stats = text

    def _on_ready(self, **_):
        self.loop = asyncio.get_event_loop()
        self.server.controller.rc_area_register(self.area)

    # ------------------------------------------------------------ serving
    def serve(self, host="127.0.0.1", port=0, open_browser=False, on_url=None):
        """Render thread and web server until the server stops (Ctrl-C); the
        GL context is freed on the way out.  ``on_url(url)`` is called once
        the page can be opened."""
        port = check_port(host, port)
        self.service.start()

        def ready(**_):
            from urllib.parse import urlencode
            query = urlencode(self.server.url_query_params)
            self.url = f"http://{_url_host(host)}:{self.server.port}/" + (f"?{query}" if query else "")
            if on_url is not None:
                on_url(self.url)
            if open_browser:
                import webbrowser
                webbrowser.open(self.url)

        self.server.controller.on_server_ready.add(ready)
        try:
            with _TrameArgv():
                self.server.start(port=port, host=host, open_browser=False,
                                  show_connection_info=False, disable_logging=True, timeout=0)
        finally:
            self.model.playing = False
            self.service.stop()

    # ------------------------------------------------------------ page
    def _build_ui(self):
        from trame.ui.vuetify3 import SinglePageWithDrawerLayout
        from trame.widgets import color_opacity_editor as coe, html, rca, vuetify3 as v3

        n_steps = self.model.data.n_steps
        with SinglePageWithDrawerLayout(self.server, full_height=True) as layout:
            layout.title.set_text(self.title)
            with layout.toolbar:
                v3.VSpacer()
                v3.VBtn("Reset camera", click=self.reset_camera, variant="text", id="reset-camera")
                v3.VSwitch(v_model=("perspective",), label="Perspective", hide_details=True,
                           density="compact", classes="mx-2", id="perspective")
                v3.VBtn("Save image", click=self.save_image, variant="tonal", id="save-image")
                html.A("Download", href=("download_url",), download=("download_name",),
                       v_show="download_url", classes="mx-3", id="download")
            with layout.drawer as drawer:
                drawer.width = 360
                with html.Div(classes="pa-3"):
                    v3.VSelect(label="Field", v_model=("field",), items=("field_names",),
                               density="compact", hide_details=True, classes="mb-3", id="field")
                    v3.VSelect(label="Colormap", v_model=("colormap",), items=("colormaps",),
                               density="compact", hide_details=True, classes="mb-3", id="colormap")
                    coe.ColorOpacityEditor(
                        v_model_colorNodes=("color_nodes",),
                        v_model_opacityNodes=("opacity_nodes",),
                        scalar_range=("scalar_range",),
                        histograms=("histogram",),
                        histograms_range=([0, 1],),
                        show_histograms=True,
                        style="height: 260px; width: 100%;",
                        id="tf-editor",
                    )
                    v3.VSlider(label="Opacity", v_model=("opacity",), min=0, max=5, step=0.05,
                               thumb_label=True, hide_details=True, density="compact",
                               classes="mt-3", id="opacity")
                    if n_steps > 1:
                        with html.Div(classes="mt-3", id="time"):
                            html.Div("Time {{ times[step].toPrecision(4) }} "
                                     "(step {{ step + 1 }} of {{ n_steps }})",
                                     classes="text-caption")
                            with html.Div(classes="d-flex align-center"):
                                v3.VBtn("{{ playing ? 'Pause' : 'Play' }}",
                                        click=self.toggle_play, size="small", id="play")
                                v3.VSlider(v_model=("step",), min=0, max=n_steps - 1,
                                           step=1, hide_details=True, density="compact",
                                           classes="ml-3", id="step")
                    html.Div("{{ saved }}", classes="text-caption mt-3", id="saved")
            with layout.content:
                with html.Div(style="position: relative; width: 100%; height: 100%;"):
                    rca.RemoteControlledArea(name=_AREA, display="image", id="view",
                                             style="width: 100%; height: 100%;")
                    html.Div("{{ stats }}", id="stats",
                             style="position: absolute; left: 8px; bottom: 8px; "
                                   "padding: 2px 6px; font: 12px monospace; color: #ddd; "
                                   "background: rgba(0,0,0,0.5); pointer-events: none;")
