"""Views, as CONTRACT.md defines them: cameras, pixel-centre rays, the sort's
projection and the recentred frame the shaders use.  No GL.

One model serves the sorter, the renderer, the exact reference and the
command line:

* :class:`Projection` -- what a visibility order depends on: the direction
  of parallel rays (:class:`Orthographic`) or the eye they leave from
  (:class:`Perspective`).  The choice is the type; :meth:`Projection.of`
  validates user input in float64 (huge vectors are scaled before they are
  normalised; an eye so far away that its rays are parallel to working
  precision becomes the orthographic view it is).
* :class:`Camera` -- a projection plus what an image needs:
  :class:`OrthoCamera` (``view_dir``, ``up``, ``center``, ``half_height``) or
  :class:`PerspectiveCamera` (``eye``, ``target``, ``up``, ``fov_y``), with
  ray, depth and OpenGL matrix helpers.  Build them with ``Camera.ortho``,
  ``Camera.perspective``, ``Camera.default``, ``Camera.orbit`` or
  ``Camera.framing``.
* :class:`PixelGrid` -- a camera and an image size: the rays of every pixel
  centre, the projection of points to pixels, and :class:`LocalFrame`, the
  camera in a mesh's recentred coordinates.

With ``f`` the unit forward direction and ``up`` the requested up vector::

    right = normalize(f x up),   up' = right x f

so ``(right, up', -f)`` is a right-handed frame, OpenGL's eye space.
Pixel ``(i, j)`` is column ``i`` from the left and row ``j`` from the top.
Cameras are immutable values: equal cameras compare equal and hash alike.
"""

import math
from dataclasses import asdict, dataclass
from typing import Tuple

import numpy as np

__all__ = [
    "Projection", "Orthographic", "Perspective", "Camera", "OrthoCamera", "PerspectiveCamera",
    "PixelGrid", "LocalFrame", "unit_vector", "default_up", "local_projection",
]

Vec3 = Tuple[float, float, float]

# |normalize(view) x normalize(up)| below this: up is parallel to the view.
_PARALLEL_TOL = 1e-9
# Relative padding of near/far planes derived from a bounding box.
_DEPTH_PAD = 1e-3
# An eye farther than this many times the mesh's radius sees it along
# parallel rays to float64 precision: the sort treats it as orthographic.
_FAR_EYE = 2.0 ** 50
# The up vector of views that do not give one: +y, unless the view is within
# about 25 degrees of the y axis, then +z.
_UP_SWITCH = 0.9


def _vec3(name, value):
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"{name} must be 3 numbers, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def unit_vector(name, value):
    """``value`` (3,) as a unit float64 vector; a ValueError naming ``name``
    when it is not 3 finite numbers or has zero length.  Scaled by its largest
    component first, so 1e308 or 1e-320 components normalise exactly."""
    a = _vec3(name, value)
    big = float(np.abs(a).max())
    if big == 0.0:
        raise ValueError(f"{name} has zero length: {a.tolist()}")
    a = a / big
    return a / float(np.linalg.norm(a))


def _norm(a):
    """Overflow-free Euclidean norm of a (3,) float64 vector."""
    big = float(np.abs(a).max())
    return 0.0 if big == 0.0 else big * float(np.linalg.norm(a / big))


def default_up(forward):
    """The up vector of a view that does not give one: (0, 1, 0), or (0, 0, 1)
    when ``forward`` is within about 25 degrees of the y axis."""
    f = unit_vector("view direction", forward)
    return (0.0, 1.0, 0.0) if abs(f[1]) < _UP_SWITCH else (0.0, 0.0, 1.0)


def _tuple(a):
    # "+ 0.0" turns -0.0 into 0.0 so that reprs and equality stay tidy.
    return tuple(float(x) + 0.0 for x in a)


def _bounds_of(mesh_or_bounds):
    """(lo, hi) (3,) float64 each, from a mesh (``.bounds``) or a (2, 3) array."""
    b = np.asarray(getattr(mesh_or_bounds, "bounds", mesh_or_bounds), dtype=np.float64)
    if b.shape != (2, 3) or not np.isfinite(b).all():
        raise ValueError(f"expected a mesh or finite (2, 3) bounds [min, max], got shape {b.shape}")
    if (b[1] < b[0]).any():
        raise ValueError(f"bounds minimum exceeds maximum: {b.tolist()}")
    return b[0], b[1]


def _sphere(mesh_or_bounds):
    lo, hi = _bounds_of(mesh_or_bounds)
    r = 0.5 * _norm(hi - lo)
    if r == 0:
        raise ValueError("the mesh's bounding box is a single point; give a camera explicitly")
    return 0.5 * (lo + hi), r


def _image_size(width, height):
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    return int(width), int(height)


def _fmt(v):
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
    return f"{v:.6g}"


# ---------------------------------------------------------------- projections
class Projection:
    """What a visibility order depends on (base class; see the subclasses)."""

    #: 0 orthographic, 1 perspective: the ``PERSP`` define of the kernels.
    kernel_kind = -1

    @staticmethod
    def of(view_dir=None, eye=None, center=None, radius=None):
        """The projection of a user's ``view_dir=`` (orthographic) or ``eye=``
        (perspective), exactly one of them, validated in float64.

        center, radius : the mesh's bounding sphere (user coordinates), if
            known: an eye farther than ``2**50`` radii from it becomes the
            :class:`Orthographic` view along ``center - eye`` (its rays are
            parallel to float64 precision).

        Raises ValueError for missing, non-finite or zero vectors, and for
        eyes whose distance to the mesh cannot be represented.
        """
        if (view_dir is None) == (eye is None):
            raise ValueError("give exactly one of view_dir= (orthographic) or eye= (perspective)")
        if eye is None:
            v = _vec3("view_dir", view_dir)
            if not np.any(v):
                raise ValueError("view_dir must not be the zero vector")
            return Orthographic(_tuple(unit_vector("view_dir", v)))
        e = _vec3("eye", eye)
        if center is not None and radius:
            c = _vec3("center", center)
            big = max(float(np.abs(e).max()), float(np.abs(c).max()), 1e-300)
            d = (c / big - e / big)
            dist = big * float(np.linalg.norm(d))
            if not np.isfinite(dist):
                raise ValueError(f"eye {e.tolist()} is too far from the mesh to represent its distance")
            if dist > _FAR_EYE * float(radius):
                return Orthographic(_tuple(unit_vector("center - eye", d)))
        return Perspective(_tuple(e))

    def local(self, offset):
        """This projection in coordinates recentred by ``offset`` (3,)."""
        raise NotImplementedError

    def depth(self, points):
        """A depth key of ``points`` (k, 3) float64 (same frame): distance along
        the rays from the front, (k,) float64."""
        raise NotImplementedError

    @property
    def vector(self):
        """(3,) float64: the direction (orthographic) or the eye (perspective)."""
        raise NotImplementedError

    def sort_args(self):
        """``{"view_dir": ...}`` or ``{"eye": ...}`` for :meth:`Sorter.sort`."""
        raise NotImplementedError


@dataclass(frozen=True)
class Orthographic(Projection):
    """Parallel rays travelling along ``direction`` (unit, 3 floats)."""
    direction: Vec3
    kernel_kind = 0

    def local(self, offset):
        return self

    def depth(self, points):
        return np.asarray(points, dtype=np.float64) @ np.asarray(self.direction)

    @property
    def vector(self):
        return np.array(self.direction)

    def sort_args(self):
        return {"view_dir": np.array(self.direction)}


@dataclass(frozen=True)
class Perspective(Projection):
    """Rays leaving the point ``eye`` (3 floats)."""
    eye: Vec3
    kernel_kind = 1

    def local(self, offset):
        e = np.asarray(self.eye) - np.asarray(offset, dtype=np.float64)
        if not np.isfinite(e).all():
            raise ValueError(f"eye {list(self.eye)} cannot be represented relative to the mesh")
        return Perspective(_tuple(e))

    def depth(self, points):
        return np.linalg.norm(np.asarray(points, dtype=np.float64) - np.asarray(self.eye), axis=1)

    @property
    def vector(self):
        return np.array(self.eye)

    def sort_args(self):
        return {"eye": np.array(self.eye)}


def local_projection(mesh, view_dir=None, eye=None):
    """The :class:`Projection` of a user's ``view_dir=`` or ``eye=`` for ``mesh``
    (a TetMesh), in its recentred frame (``points - mesh.offset``), with far
    eyes made orthographic (:meth:`Projection.of`)."""
    lo, hi = _bounds_of(mesh)
    return Projection.of(view_dir, eye, center=0.5 * (lo + hi),
                         radius=0.5 * _norm(hi - lo)).local(mesh.offset)


# ---------------------------------------------------------------- cameras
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
        return (np.asarray(points, dtype=np.float64) - self._reference_point()) @ np.array(self.view_dir)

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


# ---------------------------------------------------------------- images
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
        a, b, z = q @ right, q @ upp, q @ f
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
