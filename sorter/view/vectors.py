"""Small vector and box helpers of the view model (float64, validated)."""

from typing import Tuple

import numpy as np

__all__ = ["Vec3", "unit_vector", "default_up", "dot3"]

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


def dot3(points, v):
    """``points @ v`` for points (..., 3) and a vector (3,), as three products
    and two sums per point, in float64 (..., ).  numpy hands a matrix-vector
    product over many points to the BLAS, whose worker thread then spins for a
    while and takes a core from the OpenCL and GL threads that follow; these
    elementwise operations never start it."""
    p = np.asarray(points, dtype=np.float64)
    w = np.asarray(v, dtype=np.float64)
    return p[..., 0] * w[0] + p[..., 1] * w[1] + p[..., 2] * w[2]
