"""PixelGrid (a camera and an image size: the pixel-centre rays) and
LocalFrame (the camera in a mesh's recentred coordinates, as the shaders use it)."""

from dataclasses import dataclass

import numpy as np

from .camera import Camera, PerspectiveCamera
from .vectors import _image_size, dot3

__all__ = ["PixelGrid", "LocalFrame"]


@dataclass(frozen=True, eq=False)
class LocalFrame:
    """A camera and image size in a mesh's recentred coordinates, as the
    shaders and the culling use them.

    origin : (3,) float64, a point on the central ray (ortho) or the eye
    right, up, forward : (3,) float64, the camera basis
    sx, sy : half extents of the image plane (ortho: mesh units;
        perspective: at unit distance, ``tan(fov_y / 2) * aspect`` and
        ``tan(fov_y / 2)``)
    width, height : int pixels
    camera : the (recentred) Camera
    """
    origin: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    sx: float
    sy: float
    width: int
    height: int
    camera: Camera

    @property
    def perspective(self):
        return isinstance(self.camera, PerspectiveCamera)


@dataclass(frozen=True)
class PixelGrid:
    """The pixel rays of a ``width`` x ``height`` image seen by ``camera``
    (user coordinates), as CONTRACT.md defines them."""
    camera: Camera
    width: int
    height: int

    def __post_init__(self):
        if not isinstance(self.camera, Camera):
            raise TypeError(f"PixelGrid needs a Camera, got {type(self.camera).__name__}")
        w, h = _image_size(self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)

    @classmethod
    def ortho(cls, view_dir, up, center, half_height, width, height):
        return cls(Camera.ortho(view_dir, up, center, half_height), width, height)

    @classmethod
    def perspective(cls, eye, target, up, fov_y, width, height):
        return cls(Camera.perspective(eye, target, up, fov_y), width, height)

    @classmethod
    def from_camera(cls, cam, width, height):
        return cls(cam, width, height)

    @classmethod
    def covering(cls, mesh, view_dir=None, eye=None, width=512, height=512):
        """A grid that frames the whole mesh (:meth:`Camera.framing`)."""
        w, h = _image_size(width, height)
        return cls(Camera.framing(mesh, view_dir=view_dir, eye=eye, aspect=w / h), w, h)

    # ------------------------------------------------------------ geometry
    @property
    def persp(self):
        return isinstance(self.camera, PerspectiveCamera)

    @property
    def origin(self):
        """(3,) the image centre (ortho) or the eye."""
        return self.camera._reference_point()

    @property
    def forward(self):
        return np.array(self.camera.view_dir)

    @property
    def half_extent(self):
        """(sx, sy): see :class:`LocalFrame`."""
        return self.camera.half_extent(self.width / self.height)

    @property
    def view(self):
        """The sort's view: dict(view_dir=...) or dict(eye=...)."""
        return self.camera.sort_args()

    @property
    def projection(self):
        return self.camera.projection

    def rays(self):
        """Pixel-centre rays, row-major from the top-left pixel: origins and unit
        directions (h*w, 3) float64, and the smallest ray parameter (0 or None)."""
        o, d = self.camera.rays(self.width, self.height)
        return o.reshape(-1, 3), d.reshape(-1, 3), self.camera.ray_tmin()

    def project(self, p):
        """Points (k, 3) float64 (user coordinates) -> pixel coordinates x, y
        (k,) (pixel (i, j)'s centre is at (i + 0.5, j + 0.5), row 0 at the top)
        and depth (k,) along ``forward`` (from the eye in perspective; there
        1/depth is what varies linearly across the screen)."""
        right, upp, f = self.camera.basis()
        q = np.asarray(p, dtype=np.float64) - self.origin
        a, b, z = dot3(q, right), dot3(q, upp), dot3(q, f)
        if self.persp:
            with np.errstate(divide="ignore", invalid="ignore"):
                a, b = a / z, b / z
        sx, sy = self.half_extent
        return (a / sx + 1) * 0.5 * self.width, (1 - b / sy) * 0.5 * self.height, z

    def local_frame(self, offset):
        """:class:`LocalFrame` of this grid in coordinates recentred by ``offset``."""
        cam = self.camera.translated(-np.asarray(offset, dtype=np.float64))
        right, upp, f = cam.basis()
        sx, sy = self.half_extent
        return LocalFrame(cam._reference_point(), right, upp, f, float(sx), float(sy),
                          self.width, self.height, cam)
