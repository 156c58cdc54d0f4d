"""The render thread: one Renderer on headless EGL, fed the newest request only.

:class:`RenderService` owns one :class:`~tetsprite.renderer.draw.Renderer`
(created, used and released in its own thread: an EGL context is current in
one thread) and one :class:`~tetsprite.renderer.scene.Scene`.  Requests go
through a :class:`~tetsprite.viewer.requests.NewestOnlyQueue`, so while a
frame is drawn only the latest request waits and the ones it replaced are
never drawn.

Progressive rendering: a preview request is drawn at the preview size
(:attr:`RenderRequest.size` times ``preview_scale``); when no newer request
came for ``settle`` seconds after a preview, the same request is drawn again
at full size.  Previews sort with plain MPVO (no boundary pass on
non-convex meshes).  A full request (the end of a gesture, a save) is drawn at full
size at once.  The mesh is uploaded once; a new field or time step of a
static mesh uploads its scalars only (:meth:`Scene.set_field`), a changed
transfer function its table (:meth:`Scene.set_tf`; the scalars too where it
moves between a linear and a log scale).

Each frame goes to ``on_frame(request, frame, full)`` in the render thread
(``full`` False for previews); errors go to ``on_error(request, exc)``.
"""

import logging
import threading
import time

from .requests import Closed, NewestOnlyQueue

__all__ = ["RenderService"]

log = logging.getLogger("tetsprite.viewer")


class RenderService:
    """A thread drawing :class:`RenderRequest` s with one renderer.

    Parameters
    ----------
    on_frame : callable (request, frame, full: bool) -> None
    on_error : callable (request, exc) -> None, optional (default: log)
    preview_scale : float in (0, 1], preview size relative to the full frame
    settle : float, seconds without a newer request before a preview is
        followed by the full frame
    sort_backend : passed to :meth:`Renderer.render`
    preview_sort : sort mode of previews: "mpvo" (default) skips the exact
        mode's boundary pass on non-convex meshes (bench/results/speed_vs_error:
        on the Combustion Chamber 24 ms instead of 118 ms, at the same RMSE);
        full frames always use "auto" (exact)
    renderer_options : dict, passed to :class:`Renderer`
    """

    def __init__(self, on_frame, on_error=None, preview_scale=0.5, settle=0.25,
                 sort_backend="auto", preview_sort="mpvo", renderer_options=None):
        if not 0 < float(preview_scale) <= 1:
            raise ValueError(f"preview_scale must be in (0, 1], got {preview_scale!r}")
        self.on_frame, self.on_error = on_frame, on_error
        self.preview_scale, self.settle = float(preview_scale), float(settle)
        self.sort_backend, self.preview_sort = sort_backend, preview_sort
        self.renderer_options = dict(renderer_options or {})
        self.queue = NewestOnlyQueue()
        self.frames_drawn = 0
        #: Meshes uploaded (a new scene) and scalar-only updates (Scene.set_field).
        self.mesh_uploads = self.field_updates = 0
        self.renderer_info = None
        self._ready = threading.Event()
        self._startup_error = None
        self._thread = None

    # ------------------------------------------------------------ control
    def start(self, timeout=120.0):
        """Start the thread and wait until its GL context exists (raises the
        context's error, e.g. no EGL)."""
        self._thread = threading.Thread(target=self._run, name="tetsprite-render", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise RuntimeError(f"the render thread did not start within {timeout:.0f} s")
        if self._startup_error is not None:
            raise self._startup_error
        return self

    def submit(self, request):
        """Queue ``request``, replacing any request still waiting."""
        self.queue.put(request)

    def stop(self, timeout=30.0):
        """Stop the thread after the frame in progress; the GL context is freed."""
        self.queue.close()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def running(self):
        return self._thread is not None and self._thread.is_alive()

    @property
    def dropped(self):
        """Requests replaced before they were drawn."""
        return self.queue.dropped

    # ------------------------------------------------------------ thread
    def _run(self):
        from ..renderer.draw import Renderer
        try:
            renderer = Renderer(64, 64, **self.renderer_options)
        except Exception as exc:        # reported by start()
            self._startup_error = exc
            self._ready.set()
            return
        self.renderer_info = dict(renderer.info)
        self._ready.set()
        self._scene = self._scene_key = None
        try:
            pending_full = None
            while True:
                try:
                    req = self.queue.take(timeout=self.settle if pending_full else None)
                except Closed:
                    break
                if req is None:                     # settled after a preview
                    req, pending_full = pending_full, None
                    self._draw(renderer, req, full=True)
                    continue
                full = not req.preview
                self._draw(renderer, req, full=full)
                pending_full = None if full else req
        finally:
            renderer.release()
            log.debug("render thread stopped, GL context released")

    def _draw(self, renderer, req, full):
        try:
            w, h = req.size
            if not full:
                w, h = (max(16, int(round(v * self.preview_scale))) for v in (w, h))
            renderer.resize(w, h)
            scene = self._scene_for(renderer, req)
            if scene.tf != req.tf:
                scene.set_tf(req.tf)
            frame = renderer.render(scene, req.camera, sort_backend=self.sort_backend,
                                    sort_mode="auto" if full else self.preview_sort)
            self.frames_drawn += 1
            self.on_frame(req, frame, full)
        except Exception as exc:
            if self.on_error is not None:
                self.on_error(req, exc)
            else:
                log.error("could not render frame %d: %s", req.serial, exc)

    def _scene_for(self, renderer, req):
        if self._scene is not None and self._scene_key == req.data_key:
            return self._scene
        t0 = time.perf_counter()
        mesh, values, static = req.data()
        if self._scene is not None and static:
            self._scene.set_field(values, _tf=req.tf)     # one upload if the scale changed too
            self.field_updates += 1
        else:
            if self._scene is not None:
                self._scene.release()
                self._scene = None
            self._scene = renderer.scene(mesh, values=values, tf=req.tf)
            self.mesh_uploads += 1
        self._scene_key = req.data_key
        log.debug("data %r ready in %.3f s", req.data_key, time.perf_counter() - t0)
        return self._scene
