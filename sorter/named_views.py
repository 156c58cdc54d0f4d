"""Cameras from what users of other tools write: named views, PyVista ``cpos``,
a VTK camera, zoom and roll (no GL).

Named views follow ParaView's "Set view direction to ..." buttons: ``"+x"``
looks *along* +x (the eye on the -x side), with +z up for the x and y views
and +y up for the z views; ``"iso"`` looks along (-1, -1, -1) with +z up (the
eye at the +x +y +z corner), ``"-iso"`` the other way.  Every named view
frames the whole mesh orthographically (its bounding sphere fits the image).
``"-z"`` is CONTRACT.md's default view.
"""

import math

import numpy as np

from .view import Camera, OrthoCamera, unit_vector

__all__ = ["NAMED_VIEWS", "named_view", "camera_from", "adjust"]

#: name -> (view direction, up)
NAMED_VIEWS = {
    "+x": ((1, 0, 0), (0, 0, 1)), "-x": ((-1, 0, 0), (0, 0, 1)),
    "+y": ((0, 1, 0), (0, 0, 1)), "-y": ((0, -1, 0), (0, 0, 1)),
    "+z": ((0, 0, 1), (0, 1, 0)), "-z": ((0, 0, -1), (0, 1, 0)),
    "iso": ((-1, -1, -1), (0, 0, 1)), "-iso": ((1, 1, 1), (0, 0, 1)),
}


def named_view(mesh, name, aspect=1.0):
    """The orthographic camera of view ``name`` (a key of :data:`NAMED_VIEWS`)
    framing ``mesh`` (a TetMesh or (2, 3) bounds)."""
    key = str(name).lower()
    if key not in NAMED_VIEWS:
        raise ValueError(f"unknown view {name!r}; named views are {', '.join(NAMED_VIEWS)}")
    d, up = NAMED_VIEWS[key]
    return Camera.framing(mesh, view_dir=d, up=up, aspect=aspect)


def adjust(cam, zoom=None, up=None, roll=None):
    """``cam`` zoomed (``zoom`` > 1 magnifies: the view height divided by it,
    or the perspective field of view narrowed to match), with a new ``up``
    (3,) and/or rolled by ``roll`` degrees about the view direction
    (counter-clockwise on screen)."""
    if up is not None:
        cam = _with_up(cam, unit_vector("up", up))
    if roll:
        right, upp, f = cam.basis()
        r = math.radians(float(roll))
        cam = _with_up(cam, math.cos(r) * upp - math.sin(r) * right)
    if zoom is not None and zoom != 1:
        z = float(zoom)
        if not (math.isfinite(z) and z > 0):
            raise ValueError(f"zoom must be a number > 0, got {zoom!r}")
        if isinstance(cam, OrthoCamera):
            cam = Camera.ortho(cam.view_dir, cam.up, cam.center, cam.half_height / z)
        else:
            fov = 2 * math.degrees(math.atan(math.tan(math.radians(cam.fov_y) / 2) / z))
            cam = Camera.perspective(cam.eye, cam.target, cam.up, fov)
    return cam


def _with_up(cam, up):
    if isinstance(cam, OrthoCamera):
        return Camera.ortho(cam.view_dir, up, cam.center, cam.half_height)
    return Camera.perspective(cam.eye, cam.target, up, cam.fov_y)


def camera_from(spec, mesh, aspect=1.0):
    """A tetsprite Camera from ``spec``:

    * None: CONTRACT.md's default view; a Camera: itself;
    * a named view (str, :data:`NAMED_VIEWS`);
    * a dict (:meth:`Camera.from_dict`);
    * a PyVista camera position ``[(eye), (focal point), (view up)]``
      (perspective, 30 degrees, PyVista's default view angle);
    * a VTK ``vtkCamera`` or PyVista ``Camera`` (position, focal point, view
      up, view angle; parallel projection with its parallel scale as the
      half height).
    """
    if spec is None:
        return Camera.default(mesh)
    if isinstance(spec, Camera):
        return spec
    if isinstance(spec, str):
        return named_view(mesh, spec, aspect)
    if isinstance(spec, dict):
        return Camera.from_dict(spec)
    if callable(getattr(spec, "GetPosition", None)) and callable(getattr(spec, "GetFocalPoint", None)):
        eye, target = np.array(spec.GetPosition()), np.array(spec.GetFocalPoint())
        up = np.array(spec.GetViewUp())
        if spec.GetParallelProjection():
            return Camera.ortho(target - eye, up, target, float(spec.GetParallelScale()))
        return Camera.perspective(eye, target, up, float(spec.GetViewAngle()))
    try:
        a = np.asarray(spec, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is not None and a.shape == (3, 3):
        return Camera.perspective(a[0], a[1], a[2], 30.0)
    raise TypeError(f"cannot use {type(spec).__name__} as a camera: pass a tetsprite Camera, a "
                    f"view name ({', '.join(NAMED_VIEWS)}), a PyVista cpos "
                    "[(eye), (focal point), (up)] or a vtkCamera")

