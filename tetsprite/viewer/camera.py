"""Camera interaction for the viewer: rotate, zoom, pan and reset (no GL, no trame).

:class:`CameraRig` keeps the view as an orientation (the camera's ``right``,
``up`` and ``back`` axes in world coordinates), a focal point and a zoom
factor, and turns mouse drags into changes of them as ParaView does:

* **rotate** (left drag): a trackball about the *data centre* (the bounding
  box centre), not about the focal point, so a panned view still turns
  around the data.  A horizontal drag turns about the camera's up axis, a
  vertical drag about its right axis; ``degrees_per_pixel`` of the smaller
  image side.
* **zoom** (wheel, right drag): ``zoom *= ZOOM_STEP ** spin``; orthographic
  views shrink ``half_height``, perspective views move the eye towards the
  focal point.
* **pan** (shift + left drag, middle drag): the focal point follows the
  mouse in the image plane (one pixel moves it by one pixel's width at the
  focal distance).

:meth:`CameraRig.camera` gives the :class:`~tetsprite.sorter.view.Camera`
to render.  After :meth:`CameraRig.reset` the orthographic camera is
CONTRACT.md's default view of the mesh (:meth:`Camera.default`, with the
bounding sphere fitting the width of a tall image too); the perspective one
looks from ``+z`` with the bounding sphere fitting the view.
"""

import math

import numpy as np

from ..sorter.view import Camera

__all__ = ["CameraRig", "rotation", "ZOOM_STEP", "MODES"]

#: Zoom factor per wheel step (and per 20 pixels of right drag).
ZOOM_STEP = 1.1
#: Drag modes: what a button (with modifiers) does.
MODES = ("rotate", "pan", "zoom")
_MIN_ZOOM, _MAX_ZOOM = 1e-3, 1e4


def rotation(axis, degrees):
    """The (3, 3) float64 matrix rotating by ``degrees`` about unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = math.radians(float(degrees))
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * (k @ k)


def _orthonormal(right, up):
    r = right / np.linalg.norm(right)
    u = up - np.dot(up, r) * r
    u = u / np.linalg.norm(u)
    return r, u, np.cross(r, u)


class CameraRig:
    """Interactive camera of one data set.

    Parameters
    ----------
    bounds : (2, 3) float, the data's bounding box (minimum, maximum)
    perspective : bool, start with a perspective camera
    fov_y : float, the perspective field of view in degrees
    degrees_per_pixel : float, trackball speed

    Attributes
    ----------
    centre : (3,) float64, the rotation centre (bounding-box centre)
    radius : float, half the bounding-box diagonal
    right, up, back : (3,) float64, the camera axes (orthonormal, right-handed)
    focal : (3,) float64, the point at the centre of the image
    zoom : float > 0
    perspective : bool
    """

    def __init__(self, bounds, perspective=False, fov_y=30.0, degrees_per_pixel=0.4):
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (2, 3) or not np.isfinite(b).all():
            raise ValueError(f"bounds must be a finite (2, 3) array, got shape {b.shape}")
        self.centre = b.mean(axis=0)
        self.radius = float(np.linalg.norm(b[1] - b[0])) / 2 or 1.0
        self.fov_y = float(fov_y)
        self.degrees_per_pixel = float(degrees_per_pixel)
        self.perspective = bool(perspective)
        self._drag = None
        self.reset()

    # ------------------------------------------------------------ state
    def reset(self):
        """The default view: looking down -z, +y up, the whole data set in view."""
        self.right = np.array([1.0, 0.0, 0.0])
        self.up = np.array([0.0, 1.0, 0.0])
        self.back = np.array([0.0, 0.0, 1.0])
        self.focal = self.centre.copy()
        self.zoom = 1.0
        self._drag = None

    def set_perspective(self, on):
        self.perspective = bool(on)

    def camera(self, aspect=1.0):
        """The :class:`~tetsprite.sorter.view.Camera` of the current state for
        an image of ``aspect`` = width / height."""
        fit = max(1.0, 1.0 / float(aspect))
        if not self.perspective:
            return Camera.ortho(-self.back, self.up, self.focal, self.radius * fit / self.zoom)
        half = math.radians(self.fov_y) / 2
        # the bounding sphere fits the view's height (and its width when aspect < 1)
        fov = 2 * math.degrees(math.atan(math.tan(half) * fit)) if fit > 1 else self.fov_y
        fov = min(fov, 170.0)
        distance = self.radius / math.sin(math.radians(fov) / 2) / self.zoom
        eye = self.focal + distance * self.back
        return Camera.perspective(eye, self.focal, self.up, fov)

    def to_dict(self):
        """The state as plain lists and numbers (for the page and tests)."""
        return {"right": self.right.tolist(), "up": self.up.tolist(), "back": self.back.tolist(),
                "focal": self.focal.tolist(), "zoom": self.zoom, "perspective": self.perspective}

    # ------------------------------------------------------------ gestures
    def rotate(self, dx, dy, image_size):
        """Trackball rotation about :attr:`centre` for a drag of ``(dx, dy)``
        pixels (x to the right, y *up*) in an image of ``image_size`` (w, h)."""
        scale = self.degrees_per_pixel * 512.0 / max(1.0, float(min(image_size)))
        q = rotation(self.up, -dx * scale) @ rotation(self.right, dy * scale)
        self.focal = self.centre + q @ (self.focal - self.centre)
        self.right, self.up, self.back = _orthonormal(q @ self.right, q @ self.up)

    def pan(self, dx, dy, image_size):
        """Move the focal point so that the data follows a drag of ``(dx, dy)``
        pixels (y up) in an image of ``image_size`` (w, h)."""
        w, h = (float(v) for v in image_size)
        cam = self.camera(w / h)
        if cam.is_ortho:
            pixel = 2.0 * cam.half_height / h
        else:
            distance = float(np.linalg.norm(np.subtract(cam.target, cam.eye)))
            pixel = 2.0 * distance * math.tan(math.radians(cam.fov_y) / 2) / h
        self.focal = self.focal - pixel * (dx * self.right + dy * self.up)

    def zoom_by(self, steps):
        """Zoom in by ``ZOOM_STEP ** steps`` (negative steps zoom out)."""
        z = self.zoom * ZOOM_STEP ** float(steps)
        self.zoom = min(max(z, _MIN_ZOOM), _MAX_ZOOM)

    # ------------------------------------------------------------ drags
    def begin_drag(self, x, y, mode):
        """Start a drag in ``mode`` (one of :data:`MODES`) at pixel (x, y), y up."""
        if mode not in MODES:
            raise ValueError(f"drag mode must be one of {MODES}, got {mode!r}")
        self._drag = (mode, float(x), float(y))

    def drag_to(self, x, y, image_size):
        """Continue the drag to (x, y); False (and no change) when no drag is going on."""
        if self._drag is None:
            return False
        mode, x0, y0 = self._drag
        dx, dy = float(x) - x0, float(y) - y0
        if mode == "rotate":
            self.rotate(dx, dy, image_size)
        elif mode == "pan":
            self.pan(dx, dy, image_size)
        else:
            self.zoom_by(dy / 20.0)
        self._drag = (mode, float(x), float(y))
        return True

    def end_drag(self):
        """End the drag; True when one was going on."""
        was, self._drag = self._drag is not None, None
        return was

    @property
    def dragging(self):
        return self._drag is not None
