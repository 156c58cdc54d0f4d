"""Cameras: orthographic and perspective views, per-pixel rays, GL matrices.

The conventions are those of CONTRACT.md ("Image"): pixel ``(i, j)`` is
column ``i`` from the left and row ``j`` from the top; its ray passes through
the pixel centre.  With ``f`` the unit forward direction and ``up`` the
requested up vector::

    right = normalize(f x up),   up' = right x f

so ``(right, up', -f)`` is a right-handed frame, the eye space of OpenGL
(x right, y up, the camera looking down -z).

A :class:`Camera` is an immutable value: equal cameras compare equal and hash
alike, and every method returns new arrays.
"""

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = ["Camera"]

# |normalize(view) x normalize(up)| below this: up is parallel to the view.
_PARALLEL_TOL = 1e-9
# Relative padding of near/far planes derived from a bounding box.
_DEPTH_PAD = 1e-3

Vec3 = Tuple[float, float, float]


def _vec3(name, value):
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"{name} must be 3 numbers, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _unit(name, value):
    a = _vec3(name, value)
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ValueError(f"{name} has zero length: {a.tolist()}")
    return a / n


def _tuple(a):
    # "+ 0.0" turns -0.0 into 0.0 so that reprs and equality stay tidy.
    return tuple(float(x) + 0.0 for x in a)


def _bounds_of(mesh_or_bounds):
    """(lo, hi) (3,) float64 each, from a mesh (``.bounds``) or a (2, 3) array."""
    b = getattr(mesh_or_bounds, "bounds", mesh_or_bounds)
    b = np.asarray(b, dtype=np.float64)
    if b.shape != (2, 3) or not np.isfinite(b).all():
        raise ValueError(
            f"expected a mesh or finite (2, 3) bounds [min, max], got shape {b.shape}")
    if (b[1] < b[0]).any():
        raise ValueError(f"bounds minimum exceeds maximum: {b.tolist()}")
    return b[0], b[1]


def _image_size(width, height):
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or int(v) != v or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    return int(width), int(height)


def _fmt(v):
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
    return f"{v:.6g}"


@dataclass(frozen=True, repr=False)
class Camera:
    """An orthographic or a perspective camera (build it with a class method).

    Attributes
    ----------
    kind : {"ortho", "perspective"}
    view_dir : 3-tuple of float, unit
        Direction the rays travel (perspective: ``normalize(target - eye)``).
    up : 3-tuple of float, unit
        The requested up vector (not necessarily perpendicular to the view).
    center : 3-tuple of float or None
        Orthographic only: a point on the central ray.
    half_height : float or None
        Orthographic only: half the height of the view, in mesh units.
    eye, target : 3-tuple of float or None
        Perspective only.
    fov_y : float or None
        Perspective only: vertical field of view in degrees, in (0, 180).
    """

    kind: str
    view_dir: Vec3
    up: Vec3
    center: Optional[Vec3] = None
    half_height: Optional[float] = None
    eye: Optional[Vec3] = None
    target: Optional[Vec3] = None
    fov_y: Optional[float] = None

    def __post_init__(self):
        f = _unit("view_dir", self.view_dir)
        u = _unit("up", self.up)
        if np.linalg.norm(np.cross(f, u)) < _PARALLEL_TOL:
            raise ValueError(
                f"up {list(self.up)} is parallel to the view direction {list(self.view_dir)}; "
                "choose an up vector that is not")
        object.__setattr__(self, "view_dir", _tuple(f))
        object.__setattr__(self, "up", _tuple(u))
        if self.kind == "ortho":
            _vec3("center", self.center)
            hh = self.half_height
            if hh is None or not np.isfinite(hh) or hh <= 0:
                raise ValueError(f"half_height must be a positive finite number, got {hh!r}")
        elif self.kind == "perspective":
            _vec3("eye", self.eye)
            _vec3("target", self.target)
            fov = self.fov_y
            if fov is None or not np.isfinite(fov) or not 0 < fov < 180:
                raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov!r}")
        else:
            raise ValueError(f"kind must be 'ortho' or 'perspective', got {self.kind!r}")

    # ------------------------------------------------------------------ builders
    @classmethod
    def ortho(cls, view_dir, up, center, half_height):
        """Orthographic camera.

        view_dir : (3,) float, direction the rays travel (need not be unit)
        up : (3,) float, not parallel to ``view_dir``
        center : (3,) float, a point on the central ray
        half_height : float > 0, half the view height in mesh units
        """
        f = _unit("view_dir", view_dir)
        hh = float(half_height)
        return cls("ortho", _tuple(f), _tuple(_unit("up", up)),
                   center=_tuple(_vec3("center", center)), half_height=hh)

    @classmethod
    def perspective(cls, eye, target, up, fov_y):
        """Perspective camera at ``eye`` looking at ``target``.

        eye, target : (3,) float, distinct points
        up : (3,) float, not parallel to ``target - eye``
        fov_y : float, vertical field of view in degrees, in (0, 180)
        """
        e, t = _vec3("eye", eye), _vec3("target", target)
        if np.array_equal(e, t):
            raise ValueError(f"eye and target coincide at {e.tolist()}")
        f = _unit("target - eye", t - e)
        return cls("perspective", _tuple(f), _tuple(_unit("up", up)),
                   eye=_tuple(e), target=_tuple(t), fov_y=float(fov_y))

    @classmethod
    def default(cls, mesh):
        """CONTRACT.md's default view of ``mesh`` (a TetMesh or (2, 3) bounds):
        orthographic, centre of the bounding box, ``view_dir = (0, 0, -1)``,
        ``up = (0, 1, 0)``, ``half_height`` half the bounding-box diagonal."""
        lo, hi = _bounds_of(mesh)
        r = 0.5 * float(np.linalg.norm(hi - lo))
        if r == 0:
            raise ValueError("the mesh's bounding box is a single point; give a camera explicitly")
        return cls.ortho((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), 0.5 * (lo + hi), r)

    @classmethod
    def orbit(cls, mesh, azimuth, elevation, perspective=False, fov_y=30.0):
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
        lo, hi = _bounds_of(mesh)
        c = 0.5 * (lo + hi)
        r = 0.5 * float(np.linalg.norm(hi - lo))
        if r == 0:
            raise ValueError("the mesh's bounding box is a single point; give a camera explicitly")
        az, el = math.radians(float(azimuth)), math.radians(float(elevation))
        back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
        up = np.array([-math.sin(az) * math.sin(el), math.cos(el), -math.cos(az) * math.sin(el)])
        if perspective:
            fov = float(fov_y)
            if not 0 < fov < 180:
                raise ValueError(f"fov_y must be in (0, 180) degrees, got {fov!r}")
            dist = r / math.sin(math.radians(fov) / 2)
            return cls.perspective(c + dist * back, c, up, fov)
        return cls.ortho(-back, up, c, r)

    # ------------------------------------------------------------------ frames
    @property
    def is_ortho(self):
        return self.kind == "ortho"

    def basis(self):
        """``right, up', forward``: (3,) float64 each, orthonormal, per CONTRACT.md."""
        f = np.array(self.view_dir)
        right = np.cross(f, np.array(self.up))
        right /= np.linalg.norm(right)
        return right, np.cross(right, f), f

    def rays(self, width, height):
        """The ray of every pixel centre, row 0 at the top.

        Returns
        -------
        origins : (height, width, 3) float64
            Orthographic: on the plane through ``center`` perpendicular to the
            view (the rays cover the whole line, ``t`` in (-inf, inf)).
            Perspective: ``eye`` (rays for ``t >= 0``).
        directions : (height, width, 3) float64, unit
        """
        w, h = _image_size(width, height)
        right, upp, f = self.basis()
        aspect = w / h
        x = ((np.arange(w) + 0.5) / w * 2 - 1)[None, :, None]
        y = (1 - (np.arange(h) + 0.5) / h * 2)[:, None, None]
        if self.is_ortho:
            hh = self.half_height
            origins = (np.array(self.center) + x * hh * aspect * right + y * hh * upp)
            directions = np.broadcast_to(f, (h, w, 3)).copy()
        else:
            t = math.tan(math.radians(self.fov_y) / 2)
            d = f + x * t * aspect * right + y * t * upp
            directions = d / np.linalg.norm(d, axis=-1, keepdims=True)
            origins = np.broadcast_to(np.array(self.eye), (h, w, 3)).copy()
        return origins, directions

    def ray_tmin(self):
        """Smallest ray parameter of :meth:`rays`: None (whole line) or 0.0."""
        return None if self.is_ortho else 0.0

    def sort_args(self):
        """Keyword arguments of ``Sorter.sort``: ``{"view_dir": (3,) float64}``
        (orthographic) or ``{"eye": (3,) float64}`` (perspective), user coordinates."""
        if self.is_ortho:
            return {"view_dir": np.array(self.view_dir)}
        return {"eye": np.array(self.eye)}

    def translated(self, shift):
        """The same camera moved by ``shift`` (3,) float (directions unchanged)."""
        s = _vec3("shift", shift)
        if self.is_ortho:
            return Camera("ortho", self.view_dir, self.up,
                          center=_tuple(np.array(self.center) + s), half_height=self.half_height)
        return Camera("perspective", self.view_dir, self.up, eye=_tuple(np.array(self.eye) + s),
                      target=_tuple(np.array(self.target) + s), fov_y=self.fov_y)

    def to_local(self, mesh):
        """This camera in ``mesh``'s recentred coordinates (``points - mesh.offset``)."""
        return self.translated(-np.asarray(mesh.offset, dtype=np.float64))

    # ------------------------------------------------------------------ matrices
    def _reference_point(self):
        return np.array(self.center if self.is_ortho else self.eye)

    def depth(self, points):
        """Signed distance along the view of ``points`` (..., 3) float: from the
        plane through ``center`` (ortho) or from ``eye`` (perspective); (...) float64."""
        p = np.asarray(points, dtype=np.float64)
        return (p - self._reference_point()) @ np.array(self.view_dir)

    def view_matrix(self):
        """(4, 4) float64, user coordinates -> eye space (x right, y up, looking down -z)."""
        right, upp, f = self.basis()
        p = self._reference_point()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, upp, -f
        m[:3, 3] = -m[:3, :3] @ p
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
        near, far = dmin - pad, dmax + pad
        if not self.is_ortho:
            if far <= 0:
                raise ValueError("the bounds lie entirely behind the eye")
            near = max(near, 1e-5 * far)
        return near, far

    def view_projection(self, width, height, near=None, far=None, bounds=None):
        """(4, 4) float64 row-major matrix: user coordinates -> OpenGL clip space.

        ``clip = M @ [x, y, z, 1]``; after division by ``clip[3]`` a point on
        the ray of pixel ``(i, j)`` lands at NDC ``x = (i + 0.5) / width * 2 - 1``,
        ``y = 1 - (j + 0.5) / height * 2`` (x right, y up) and depth ``near ->
        -1``, ``far -> +1``.

        near, far : float, optional
            Depths along the view (see :meth:`depth`).  Orthographic: signed
            distances from the plane through ``center`` (may be negative).
            Perspective: distances from the eye, ``0 < near < far``.
        bounds : TetMesh or (2, 3) float, optional
            When given, missing ``near`` / ``far`` come from
            :meth:`depth_range` of this box.  Without ``bounds``, an
            orthographic camera needs both values; a perspective one defaults
            to ``near = 0.01 d``, ``far = 100 d`` with ``d = |target - eye|``.

        Apply it to recentred coordinates with ``cam.to_local(mesh)``.
        """
        w, h = _image_size(width, height)
        aspect = w / h
        if near is None or far is None:
            if bounds is not None:
                bn, bf = self.depth_range(bounds)
            elif self.is_ortho:
                raise ValueError("an orthographic view_projection needs near and far, "
                                 "or bounds to derive them from")
            else:
                dist = float(np.linalg.norm(np.subtract(self.target, self.eye)))
                bn, bf = 0.01 * dist, 100.0 * dist
            near = bn if near is None else near
            far = bf if far is None else far
        near, far = float(near), float(far)
        if not (np.isfinite(near) and np.isfinite(far)) or not near < far:
            raise ValueError(f"need finite near < far, got near={near!r}, far={far!r}")
        p = np.zeros((4, 4))
        if self.is_ortho:
            hh = self.half_height
            p[0, 0] = 1.0 / (hh * aspect)
            p[1, 1] = 1.0 / hh
            p[2, 2] = -2.0 / (far - near)
            p[2, 3] = -(far + near) / (far - near)
            p[3, 3] = 1.0
        else:
            if near <= 0:
                raise ValueError(f"a perspective near plane must be > 0, got {near!r}")
            c = 1.0 / math.tan(math.radians(self.fov_y) / 2)
            p[0, 0] = c / aspect
            p[1, 1] = c
            p[2, 2] = (far + near) / (near - far)
            p[2, 3] = 2.0 * far * near / (near - far)
            p[3, 2] = -1.0
        return p @ self.view_matrix()

    def __repr__(self):
        if self.is_ortho:
            return (f"Camera.ortho(view_dir={_fmt(self.view_dir)}, up={_fmt(self.up)}, "
                    f"center={_fmt(self.center)}, half_height={_fmt(self.half_height)})")
        return (f"Camera.perspective(eye={_fmt(self.eye)}, target={_fmt(self.target)}, "
                f"up={_fmt(self.up)}, fov_y={_fmt(self.fov_y)})")
