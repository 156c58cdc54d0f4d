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

from .camera import Camera, OrthoCamera, PerspectiveCamera
from .grid import LocalFrame, PixelGrid
from .projection import Orthographic, Perspective, Projection, local_projection
from .vectors import Vec3, default_up, unit_vector

__all__ = [
    "Projection", "Orthographic", "Perspective", "Camera", "OrthoCamera", "PerspectiveCamera",
    "PixelGrid", "LocalFrame", "unit_vector", "default_up", "local_projection", "Vec3",
]
