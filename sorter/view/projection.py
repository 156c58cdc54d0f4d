"""Projection: what a visibility order depends on -- parallel rays along a
direction (:class:`Orthographic`) or rays from an eye (:class:`Perspective`)."""

from dataclasses import dataclass

import numpy as np

from .vectors import _FAR_EYE, Vec3, _bounds_of, _norm, _tuple, _vec3, dot3, unit_vector

__all__ = ["Projection", "Orthographic", "Perspective", "local_projection"]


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
        return dot3(points, self.direction)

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


