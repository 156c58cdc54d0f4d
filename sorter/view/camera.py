"""Cameras: :class:`OrthoCamera` and :class:`PerspectiveCamera` behind the
builders of :class:`Camera`, with ray, depth and OpenGL matrix helpers."""

import math
from dataclasses import asdict, dataclass

import numpy as np

from .projection import Orthographic, Perspective, Projection
from .vectors import (
    _DEPTH_PAD,
    _PARALLEL_TOL,
    Vec3,
    _bounds_of,
    _fmt,
    _image_size,
    _norm,
    _sphere,
    _tuple,
    _vec3,
    default_up,
    dot3,
    unit_vector,
)

__all__ = ["Camera", "OrthoCamera", "PerspectiveCamera"]


class Camera:
    """An orthographic or a perspective camera: build one with a class method.

    Common attributes: ``view_dir`` (unit, the direction rays travel) and
    ``up`` (unit, the requested up vector, not necessarily perpendicular to
    the view).  See :class:`OrthoCamera` and :class:`PerspectiveCamera`.
    """

    view_dir: Vec3
    up: Vec3

    def _check_frame(self):
        f = unit_vector("view_dir", self.view_dir)
        u = unit_vector("up", self.up)
        if np.linalg.norm(np.cross(f, u)) < _PARALLEL_TOL:
            raise ValueError(
                f"up {list(self.up)} is parallel to the view direction {list(self.view_dir)}; "
                "choose an up vector that is not")
        object.__setattr__(self, "view_dir", _tuple(f))
        object.__setattr__(self, "up", _tuple(u))

    # ------------------------------------------------------------ builders
    @staticmethod
    def ortho(view_dir, up, center, half_height):
        """Orthographic camera.

        view_dir : (3,) float, direction the rays travel (need not be unit)
        up : (3,) float, not parallel to ``view_dir``
        center : (3,) float, a point on the central ray
        half_height : float > 0, half the view height in mesh units
        """
        return OrthoCamera(_tuple(unit_vector("view_dir", view_dir)), _tuple(unit_vector("up", up)),
                           _tuple(_vec3("center", center)), float(half_height))

    @staticmethod
    def perspective(eye, target, up, fov_y):
        """Perspective camera at ``eye`` looking at ``target``.

        eye, target : (3,) float, distinct points
        up : (3,) float, not parallel to ``target - eye``
        fov_y : float, vertical field of view in degrees, in (0, 180)
        """
        e, t = _vec3("eye", eye), _vec3("target", target)
        if np.array_equal(e, t):
            raise ValueError(f"eye and target coincide at {e.tolist()}")
        return PerspectiveCamera(_tuple(e), _tuple(t), _tuple(unit_vector("up", up)), float(fov_y))

    @staticmethod
    def default(mesh):
        """CONTRACT.md's default view of ``mesh`` (a TetMesh or (2, 3) bounds):
        orthographic, centre of the bounding box, ``view_dir = (0, 0, -1)``,
        ``up = (0, 1, 0)``, ``half_height`` half the bounding-box diagonal."""
        c, r = _sphere(mesh)
        return Camera.ortho((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), c, r)

    @staticmethod
    def orbit(mesh, azimuth, elevation, perspective=False, fov_y=30.0):
        """The default view rotated about the bounding-box centre.

        The eye direction (from the centre towards the eye) starts at +z and is
        rotated by ``elevation`` degrees towards +y, then by ``azimuth``
        degrees about the +y axis (right-handed: azimuth 90 puts the eye on
        +x).  ``up`` turns with it, so it stays perpendicular to the view.
        ``orbit(mesh, 0, 0)`` equals ``default(mesh)``.

        perspective=True places the eye at distance ``r / sin(fov_y / 2)``
        from the centre (``r`` half the bounding-box diagonal), so the
        bounding sphere fits the view height (and its width when
        ``width >= height``).
        """
        c, r = _sphere(mesh)
        for name, v in (("azimuth", azimuth), ("elevation", elevation)):
            if not np.isfinite(float(v)):
                raise ValueError(f"{name} must be a finite number of degrees, got {v!r}")
        az, el = math.radians(float(azimuth)), math.radians(float(elevation))
        back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
        up = np.array([-math.sin(az) * math.sin(el), math.cos(el), -math.cos(az) * math.sin(el)])
        if perspective:
            fov = float(fov_y)
            if not 0 < fov < 180:
                raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov!r}")
            return Camera.perspective(c + r / math.sin(math.radians(fov) / 2) * back, c, up, fov)
        return Camera.ortho(-back, up, c, r)

    @staticmethod
    def framing(mesh, view_dir=None, eye=None, up=None, aspect=1.0, fov_y=None):
        """A camera that frames the whole mesh (a TetMesh or (2, 3) bounds).

        Orthographic along ``view_dir``: centred on the bounding box, the
        bounding sphere fitting both the height and ``aspect`` times it.
        Perspective from ``eye``: looking at the bounding-box centre with the
        smallest field of view (1 to 150 degrees) that holds the bounding
        sphere, or ``fov_y``.  ``up`` defaults to :func:`default_up`.
        """
        c, r = _sphere(mesh)
        if (view_dir is None) == (eye is None):
            raise ValueError("give exactly one of view_dir= (orthographic) or eye= (perspective)")
        if eye is None:
            f = unit_vector("view_dir", view_dir)
            return Camera.ortho(f, default_up(f) if up is None else up, c, r * max(1.0, 1.0 / aspect))
        e = _vec3("eye", eye)
        d = _norm(c - e)
        f = (c - e) if d > 0 else np.array([0.0, 0.0, -1.0])
        if fov_y is None:
            fov_y = 2 * math.degrees(math.asin(min(r / d, 1.0))) if d > r else 150.0
            fov_y = min(max(fov_y, 1.0), 150.0)
        return Camera.perspective(e, e + f, default_up(f) if up is None else up, fov_y)

    def to_dict(self):
        """A JSON-ready dict: ``{"kind": ..., <the fields>}`` (:meth:`from_dict` reads it)."""
        d = {"kind": self.kind, **asdict(self)}
        d.pop("view_dir", None) if self.kind == "perspective" else None
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @staticmethod
    def from_dict(d):
        """The camera of :meth:`to_dict`."""
        d = dict(d)
        kind = d.pop("kind", None)
        if kind == "ortho":
            return Camera.ortho(d["view_dir"], d["up"], d["center"], d["half_height"])
        if kind == "perspective":
            return Camera.perspective(d["eye"], d["target"], d["up"], d["fov_y"])
        raise ValueError(f"a camera dict needs kind 'ortho' or 'perspective', got {kind!r}")

    # ------------------------------------------------------------ frames
    @property
    def kind(self):
        """"ortho" or "perspective" (the type's name, for messages and files)."""
        raise NotImplementedError

    @property
    def projection(self) -> Projection:
        """The :class:`Projection` a visibility order for this camera needs."""
        raise NotImplementedError

    def basis(self):
        """``right, up', forward``: (3,) float64 each, orthonormal, per CONTRACT.md."""
        f = np.array(self.view_dir)
        right = np.cross(f, np.array(self.up))
        right /= np.linalg.norm(right)
        return right, np.cross(right, f), f

    def sort_args(self):
        """Keyword arguments of ``Sorter.sort``: ``{"view_dir": (3,) float64}``
        (orthographic) or ``{"eye": (3,) float64}`` (perspective)."""
        return self.projection.sort_args()

    def depth(self, points):
        """Signed distance along the view of ``points`` (..., 3) float: from the
        plane through ``center`` (ortho) or from ``eye`` (perspective); (...) float64."""
        return dot3(np.asarray(points, dtype=np.float64) - self._reference_point(), self.view_dir)

    def view_matrix(self):
        """(4, 4) float64, user coordinates -> eye space (x right, y up, looking down -z)."""
        right, upp, f = self.basis()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, upp, -f
        m[:3, 3] = -m[:3, :3] @ self._reference_point()
        return m

    def depth_range(self, bounds):
        """(near, far) that enclose the box ``bounds`` (a mesh or (2, 3)), padded by
        0.1 % of its depth extent.  Perspective: ``near`` is kept positive (at
        least ``1e-5 * far``), so parts of the box behind the eye are clipped."""
        lo, hi = _bounds_of(bounds)
        corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
        d = self.depth(corners)
        dmin, dmax = float(d.min()), float(d.max())
        pad = _DEPTH_PAD * max(dmax - dmin, float(np.linalg.norm(hi - lo)), 1e-300)
        return self._clip_depths(dmin - pad, dmax + pad)

    def _clip_depths(self, near, far):
        return near, far

    def view_projection(self, width, height, near=None, far=None, bounds=None):
        """(4, 4) float64 row-major matrix: user coordinates -> OpenGL clip space.

        After division by ``clip[3]`` a point on the ray of pixel ``(i, j)``
        lands at NDC ``x = (i + 0.5) / width * 2 - 1``, ``y = 1 - (j + 0.5) /
        height * 2`` and depth ``near -> -1``, ``far -> +1``.  ``near``/``far``
        are depths along the view (:meth:`depth`); missing ones come from
        :meth:`depth_range` of ``bounds`` when given (an orthographic camera
        needs one or the other; a perspective one defaults to 0.01 and 100
        times ``|target - eye|``).  Apply it to recentred coordinates with
        ``cam.to_local(mesh)``.
        """
        w, h = _image_size(width, height)
        if near is None or far is None:
            if bounds is not None:
                bn, bf = self.depth_range(bounds)
            else:
                bn, bf = self._default_depths()
            near = bn if near is None else near
            far = bf if far is None else far
        near, far = float(near), float(far)
        if not (np.isfinite(near) and np.isfinite(far)) or not near < far:
            raise ValueError(f"need finite near < far, got near={near!r}, far={far!r}")
        return self._projection_matrix(w / h, near, far) @ self.view_matrix()

    def to_local(self, mesh):
        """This camera in ``mesh``'s recentred coordinates (``points - mesh.offset``)."""
        return self.translated(-np.asarray(mesh.offset, dtype=np.float64))

    @property
    def is_ortho(self):
        return isinstance(self, OrthoCamera)


@dataclass(frozen=True, repr=False)
class OrthoCamera(Camera):
    """Parallel rays along ``view_dir`` through the plane at ``center``, a view
    ``2 * half_height`` mesh units high (its width follows the image's aspect)."""
    view_dir: Vec3
    up: Vec3
    center: Vec3
    half_height: float

    def __post_init__(self):
        self._check_frame()
        object.__setattr__(self, "center", _tuple(_vec3("center", self.center)))
        hh = self.half_height
        if hh is None or not np.isfinite(hh) or hh <= 0:
            raise ValueError(f"half_height must be a positive finite number, got {hh!r}")
        object.__setattr__(self, "half_height", float(hh))

    kind = "ortho"

    @property
    def projection(self):
        return Orthographic(self.view_dir)

    def _reference_point(self):
        return np.array(self.center)

    def rays(self, width, height):
        """The ray of every pixel centre, row 0 at the top: origins on the plane
        through ``center`` perpendicular to the view (the rays cover the whole
        line) and unit directions, (height, width, 3) float64 each."""
        w, h = _image_size(width, height)
        right, upp, f = self.basis()
        x = ((np.arange(w) + 0.5) / w * 2 - 1)[None, :, None]
        y = (1 - (np.arange(h) + 0.5) / h * 2)[:, None, None]
        hh = self.half_height
        origins = np.array(self.center) + x * hh * (w / h) * right + y * hh * upp
        return origins, np.broadcast_to(f, (h, w, 3)).copy()

    def ray_tmin(self):
        """Smallest ray parameter of :meth:`rays`: None (the whole line)."""
        return None

    def half_extent(self, aspect):
        """Half extents ``(sx, sy)`` of the image plane in mesh units."""
        return self.half_height * aspect, self.half_height

    def translated(self, shift):
        """The same camera moved by ``shift`` (3,) float."""
        return OrthoCamera(self.view_dir, self.up, _tuple(np.array(self.center) + _vec3("shift", shift)),
                           self.half_height)

    def _default_depths(self):
        raise ValueError("an orthographic view_projection needs near and far, "
                         "or bounds to derive them from")

    def _projection_matrix(self, aspect, near, far):
        p = np.zeros((4, 4))
        p[0, 0] = 1.0 / (self.half_height * aspect)
        p[1, 1] = 1.0 / self.half_height
        p[2, 2] = -2.0 / (far - near)
        p[2, 3] = -(far + near) / (far - near)
        p[3, 3] = 1.0
        return p

    def __repr__(self):
        return (f"Camera.ortho(view_dir={_fmt(self.view_dir)}, up={_fmt(self.up)}, "
                f"center={_fmt(self.center)}, half_height={_fmt(self.half_height)})")


@dataclass(frozen=True, repr=False)
class PerspectiveCamera(Camera):
    """Rays from ``eye`` through the pixels of a view looking at ``target``
    with a vertical field of view of ``fov_y`` degrees."""
    eye: Vec3
    target: Vec3
    up: Vec3
    fov_y: float
    view_dir: Vec3 = None

    def __post_init__(self):
        e, t = _vec3("eye", self.eye), _vec3("target", self.target)
        object.__setattr__(self, "eye", _tuple(e))
        object.__setattr__(self, "target", _tuple(t))
        object.__setattr__(self, "view_dir", _tuple(unit_vector("target - eye", t - e)))
        self._check_frame()
        fov = self.fov_y
        if fov is None or not np.isfinite(fov) or not 0 < fov < 180:
            raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov!r}")
        object.__setattr__(self, "fov_y", float(fov))

    kind = "perspective"

    @property
    def projection(self):
        return Perspective(self.eye)

    def _reference_point(self):
        return np.array(self.eye)

    def rays(self, width, height):
        """The ray of every pixel centre, row 0 at the top: origins at ``eye``
        (rays for ``t >= 0``) and unit directions, (height, width, 3) float64 each."""
        w, h = _image_size(width, height)
        right, upp, f = self.basis()
        x = ((np.arange(w) + 0.5) / w * 2 - 1)[None, :, None]
        y = (1 - (np.arange(h) + 0.5) / h * 2)[:, None, None]
        t = math.tan(math.radians(self.fov_y) / 2)
        d = f + x * t * (w / h) * right + y * t * upp
        return (np.broadcast_to(np.array(self.eye), (h, w, 3)).copy(),
                d / np.linalg.norm(d, axis=-1, keepdims=True))

    def ray_tmin(self):
        """Smallest ray parameter of :meth:`rays`: 0.0 (rays start at the eye)."""
        return 0.0

    def half_extent(self, aspect):
        """Half extents ``(sx, sy)`` of the image plane at unit distance."""
        t = math.tan(math.radians(self.fov_y) / 2)
        return t * aspect, t

    def translated(self, shift):
        """The same camera moved by ``shift`` (3,) float."""
        s = _vec3("shift", shift)
        return PerspectiveCamera(_tuple(np.array(self.eye) + s), _tuple(np.array(self.target) + s),
                                 self.up, self.fov_y)

    def _clip_depths(self, near, far):
        if far <= 0:
            raise ValueError("the bounds lie entirely behind the eye")
        return max(near, 1e-5 * far), far

    def _default_depths(self):
        dist = float(np.linalg.norm(np.subtract(self.target, self.eye)))
        return 0.01 * dist, 100.0 * dist

    def _projection_matrix(self, aspect, near, far):
        if near <= 0:
            raise ValueError(f"a perspective near plane must be > 0, got {near!r}")
        c = 1.0 / math.tan(math.radians(self.fov_y) / 2)
        p = np.zeros((4, 4))
        p[0, 0] = c / aspect
        p[1, 1] = c
        p[2, 2] = (far + near) / (near - far)
        p[2, 3] = 2.0 * far * near / (near - far)
        p[3, 2] = -1.0
        return p

    def __repr__(self):
        return (f"Camera.perspective(eye={_fmt(self.eye)}, target={_fmt(self.target)}, "
                f"up={_fmt(self.up)}, fov_y={_fmt(self.fov_y)})")


