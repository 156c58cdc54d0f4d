"""PixelGrid: the pixel rays of an image, as CONTRACT.md defines them.

The exact order of a non-convex mesh depends on which rays it must be right
for: those of the image being rendered.  A :class:`PixelGrid` names them
without any GL: orthographic (``view_dir``, ``up``, ``center``,
``half_height``) or perspective (``eye``, ``target``, ``up``, ``fov_y``), and a
size.  ``PixelGrid.from_camera`` takes any object with the attributes of
``renderer.Camera``.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["PixelGrid"]


def _unit(name, v):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if v.shape != (3,) or not np.isfinite(v).all() or n == 0:
        raise ValueError(f"{name} must be a finite non-zero 3-vector, got {v.tolist()}")
    return v / n


@dataclass(frozen=True)
class PixelGrid:
    """Pixel rays of a ``width`` x ``height`` image, user coordinates.

    Attributes: ``persp`` (bool); ``origin`` (3,) the image centre (ortho) or
    the eye; ``right``, ``up``, ``forward`` (3,) orthonormal; ``half_w``,
    ``half_h``: half extents of the image plane in mesh units (ortho) or
    the tangents of the half angles (perspective); ``width``, ``height``.
    """
    persp: bool
    origin: tuple
    right: tuple
    up: tuple
    forward: tuple
    half_w: float
    half_h: float
    width: int
    height: int

    @classmethod
    def _make(cls, persp, origin, forward, up, half_h, width, height):
        width, height = int(width), int(height)
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        f = _unit("view direction", forward)
        right = np.cross(f, _unit("up", up))
        if np.linalg.norm(right) < 1e-12:
            raise ValueError("up must not be parallel to the view direction")
        right /= np.linalg.norm(right)
        upp = np.cross(right, f)
        aspect = width / height
        t = lambda v: tuple(float(x) for x in v)  # noqa: E731
        return cls(persp, t(origin), t(right), t(upp), t(f), float(half_h * aspect),
                   float(half_h), width, height)

    @classmethod
    def ortho(cls, view_dir, up, center, half_height, width, height):
        if not half_height > 0:
            raise ValueError(f"half_height must be positive, got {half_height}")
        return cls._make(False, np.asarray(center, float), view_dir, up, half_height, width, height)

    @classmethod
    def perspective(cls, eye, target, up, fov_y, width, height):
        if not 0 < fov_y < 180:
            raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov_y}")
        eye = np.asarray(eye, float)
        return cls._make(True, eye, np.asarray(target, float) - eye, up,
                         np.tan(np.radians(fov_y) / 2), width, height)

    @classmethod
    def from_camera(cls, cam, width, height):
        """The grid of a ``renderer.Camera`` (duck-typed: ``kind``, ``view_dir``,
        ``up``, ``center``, ``half_height`` or ``eye``, ``target``, ``fov_y``)."""
        if cam.kind == "ortho":
            return cls.ortho(cam.view_dir, cam.up, cam.center, cam.half_height, width, height)
        return cls.perspective(cam.eye, cam.target, cam.up, cam.fov_y, width, height)

    @classmethod
    def covering(cls, mesh, view_dir=None, eye=None, width=512, height=512):
        """A grid that frames the whole mesh for an orthographic ``view_dir``
        or a perspective ``eye`` (looking at the bounding-box centre)."""
        lo, hi = mesh.bounds
        c = 0.5 * (lo + hi)
        r = 0.5 * float(np.linalg.norm(hi - lo)) or 1.0
        if eye is None:
            f = _unit("view_dir", view_dir)
            up = (0, 1, 0) if abs(f[1]) < 0.9 else (1, 0, 0)
            return cls.ortho(f, up, c, r * max(1.0, width / height) / (width / height), width, height)
        eye = np.asarray(eye, float)
        d = float(np.linalg.norm(c - eye))
        f = (c - eye) if d > 0 else np.array([0.0, 0.0, -1.0])
        up = (0, 1, 0) if abs(_unit("eye - centre", f)[1]) < 0.9 else (1, 0, 0)
        fov = 2 * np.degrees(np.arcsin(min(r / d, 1.0))) if d > r else 150.0
        return cls.perspective(eye, eye + f, up, min(max(fov, 1.0), 150.0), width, height)

    @property
    def view(self):
        """The sort's view: dict(view_dir=...) or dict(eye=...)."""
        return dict(eye=self.origin) if self.persp else dict(view_dir=self.forward)

    def rays(self):
        """Pixel-centre rays (CONTRACT.md), row-major from the top-left pixel:
        origins, directions (h*w, 3) float64 (unit), and tmin (0 or None)."""
        o, r, u, f = (np.asarray(a) for a in (self.origin, self.right, self.up, self.forward))
        x = ((np.arange(self.width) + 0.5) / self.width * 2 - 1) * self.half_w
        y = (1 - (np.arange(self.height) + 0.5) / self.height * 2) * self.half_h
        X, Y = np.meshgrid(x, y)
        off = X.reshape(-1, 1) * r + Y.reshape(-1, 1) * u
        if self.persp:
            d = f + off
            return np.broadcast_to(o, d.shape).copy(), d / np.linalg.norm(d, axis=1, keepdims=True), 0.0
        return o + off, np.broadcast_to(f, off.shape).copy(), None

    def project(self, p):
        """Points (k, 3) float64 (user coordinates) -> pixel coordinates x, y
        (k,) (pixel (i, j)'s centre is at (i + 0.5, j + 0.5), row 0 at the top)
        and depth (k,) along ``forward`` (from the eye in perspective; there
        1/depth is what varies linearly across the screen)."""
        q = np.asarray(p, dtype=np.float64) - np.asarray(self.origin)
        a, b = q @ np.asarray(self.right), q @ np.asarray(self.up)
        z = q @ np.asarray(self.forward)
        if self.persp:
            with np.errstate(divide="ignore", invalid="ignore"):
                a, b = a / z, b / z
        x = (a / self.half_w + 1) * 0.5 * self.width
        y = (1 - b / self.half_h) * 0.5 * self.height
        return x, y, z
