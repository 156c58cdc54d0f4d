"""The viewer's state, free of GL and of the web framework.

:class:`ViewerState` holds everything a frame depends on -- the camera
(:class:`~tetsprite.viewer.camera.CameraRig`), the field and time step, the
transfer function's editor nodes and opacity scale, the image size -- and
turns the page's events into changes of it.  :meth:`ViewerState.request`
describes the frame to draw (a
:class:`~tetsprite.viewer.requests.RenderRequest`), which the render thread
(:mod:`tetsprite.viewer.render_service`) draws.

Mouse events are those of the remote-controlled area of trame-rca (vtk.js
names: ``LeftButtonPress``, ``MouseMove``, ``LeftButtonRelease``,
``MouseWheel`` with ``spinY``, ...; ``x``, ``y`` in pixels of the area with
``y`` up; ``shiftKey``/``ctrlKey`` flags).  :meth:`ViewerState.handle_event`
returns what to render next: ``"preview"`` while the mouse moves, ``"full"``
when the gesture ends, or None.
"""

import itertools
import time

from ..renderer.transfer import COLORMAPS
from .camera import CameraRig
from .data import Dataset
from .requests import RenderRequest
from .transfer import default_tau_max, nodes_from_colormap, tf_from_nodes

__all__ = ["ViewerState", "drag_mode", "PREVIEW", "FULL"]

PREVIEW, FULL = "preview", "full"
_MAX_SIDE = 4096


def drag_mode(event):
    """The drag a button press starts (``"rotate"``, ``"pan"``, ``"zoom"``) or None:
    left rotates (shift + left pans, ctrl + left zooms), middle pans, right zooms."""
    kind = event.get("type", "")
    if kind == "LeftButtonPress":
        if event.get("shiftKey"):
            return "pan"
        return "zoom" if event.get("ctrlKey") else "rotate"
    if kind == "MiddleButtonPress":
        return "pan"
    if kind == "RightButtonPress":
        return "zoom"
    return None


class ViewerState:
    """Everything one frame depends on.

    Parameters
    ----------
    data : Dataset, TetMesh or time series
    field : str, optional; default: the data set's default field
    size : (width, height) of the full frame in pixels
    preview_scale : float in (0, 1], preview resolution relative to the full frame
    colormap : one of :data:`~tetsprite.renderer.transfer.COLORMAPS`
    """

    def __init__(self, data, field=None, size=(768, 768), preview_scale=0.5, colormap="viridis"):
        self.data = data if isinstance(data, Dataset) else Dataset(data)
        names = self.data.field_names
        if not names:
            raise ValueError("the data set has no point field to render")
        self.rig = CameraRig(self.data.bounds)
        if not 0 < float(preview_scale) <= 1:
            raise ValueError(f"preview_scale must be in (0, 1], got {preview_scale!r}")
        self.preview_scale = float(preview_scale)
        self.size = (768, 768)
        self.set_size(*size)
        self.step = 0
        self.playing = False
        self.opacity = 1.0
        self.tau_unit = default_tau_max(self.data.bounds)
        self.colormap = colormap
        self.field = None
        self._serial = itertools.count(1)
        self.set_field(field or self.data.default_field())

    # ------------------------------------------------------------ data
    def set_field(self, name):
        """Show field ``name``; the transfer function restarts from the colormap
        over the field's range."""
        if name not in self.data.field_names:
            have = ", ".join(self.data.field_names)
            raise ValueError(f"no field named {name!r} (fields: {have})")
        self.field = name
        self.reset_tf()

    def set_step(self, step):
        """Show time step ``step`` (0 ... n_steps - 1)."""
        step = int(step)
        if not 0 <= step < self.data.n_steps:
            raise ValueError(f"step {step} is outside 0..{self.data.n_steps - 1}")
        self.step = step

    def next_step(self):
        """The next time step, wrapping to 0 after the last; returns it."""
        self.set_step((self.step + 1) % self.data.n_steps)
        return self.step

    @property
    def field_range(self):
        return self.data.field_range(self.field, self.step)

    # ------------------------------------------------------------ transfer function
    def reset_tf(self):
        """Colour nodes of the colormap and an opacity ramp over the field's range."""
        self.color_nodes, self.opacity_nodes = nodes_from_colormap(self.colormap, self.field_range)

    def set_colormap(self, name):
        """Recolour with preset ``name`` over the colour nodes' span; opacity kept."""
        if name not in COLORMAPS:
            raise ValueError(f"unknown colormap {name!r}; choose one of {', '.join(COLORMAPS)}")
        self.colormap = name
        s = [float(n[0]) for n in self.color_nodes] or list(self.field_range)
        lo, hi = min(s), max(s)
        self.color_nodes = nodes_from_colormap(name, (lo, hi) if hi > lo else self.field_range)[0]

    def set_nodes(self, color_nodes=None, opacity_nodes=None):
        """Replace the editor's colour and/or opacity nodes (lists, see
        :mod:`tetsprite.viewer.transfer`)."""
        if color_nodes is not None:
            self.color_nodes = [list(n) for n in color_nodes]
        if opacity_nodes is not None:
            self.opacity_nodes = [list(n) for n in opacity_nodes]

    def set_opacity(self, scale):
        """Scale the extinction: opacity 1 in the editor is ``scale`` times
        10 / (bounding-box diagonal) per unit length."""
        scale = float(scale)
        if not scale >= 0:
            raise ValueError(f"opacity must be >= 0, got {scale!r}")
        self.opacity = scale

    @property
    def tf(self):
        """The :class:`TransferFunction` of the current nodes and opacity."""
        return tf_from_nodes(self.color_nodes, self.opacity_nodes, self.tau_unit * self.opacity,
                             self.field_range)

    # ------------------------------------------------------------ view
    def set_size(self, width, height):
        w, h = int(round(float(width))), int(round(float(height)))
        self.size = (min(max(w, 16), _MAX_SIDE), min(max(h, 16), _MAX_SIDE))

    @property
    def preview_size(self):
        w, h = self.size
        s = self.preview_scale
        return max(16, int(round(w * s))), max(16, int(round(h * s)))

    @property
    def aspect(self):
        return self.size[0] / self.size[1]

    def camera(self):
        return self.rig.camera(self.aspect)

    def reset_camera(self):
        self.rig.reset()

    def set_perspective(self, on):
        self.rig.set_perspective(on)

    def handle_event(self, event):
        """Apply one mouse event of the page; returns ``"preview"``, ``"full"`` or None."""
        kind = event.get("type", "")
        area = (float(event.get("w") or self.size[0]), float(event.get("h") or self.size[1]))
        mode = drag_mode(event)
        if mode is not None:
            self.rig.begin_drag(event.get("x", 0), event.get("y", 0), mode)
            return None
        if kind == "MouseMove":
            return PREVIEW if self.rig.drag_to(event.get("x", 0), event.get("y", 0), area) else None
        if kind.endswith("ButtonRelease"):
            return FULL if self.rig.end_drag() else None
        if kind == "MouseWheel":
            spin = float(event.get("spinY", 0) or 0)
            if spin:
                self.rig.zoom_by(-spin)
                return PREVIEW
            return None
        if kind == "EndMouseWheel":
            return FULL
        return None

    # ------------------------------------------------------------ frames
    def data_key(self):
        """Names the mesh and values of the current frame."""
        return (self.field, self.step)

    def request(self, preview=False, save_to=None, made_at=None):
        """The :class:`RenderRequest` of the current state."""
        field, step = self.field, self.step

        def data(field=field, step=step):
            mesh = self.data.mesh(step)
            return mesh, self.data.values(field, step), self.data.static_mesh

        return RenderRequest(serial=next(self._serial), camera=self.camera(), tf=self.tf,
                             data_key=(field, step), data=data, size=self.size,
                             preview=bool(preview), save_to=save_to,
                             made_at=time.perf_counter() if made_at is None else made_at)
