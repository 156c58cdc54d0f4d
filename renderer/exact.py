"""The exact CPU reference integrator (the oracle of every image test).

Per pixel ray, every tetrahedron the ray crosses is clipped against its four
face planes in float64 (entry = the largest bound from the faces the ray
enters through, exit = the smallest from the faces it leaves through), the
segments are sorted by the ray parameter -- so no visibility sort is needed
and non-convex, disconnected and cyclic meshes come out right -- and each
segment is integrated with the continuous transfer function by
:meth:`TransferFunction.segment`'s engine, then composited front to back.

The ray-cell geometry (watertight face planes, a fixed tie rule for rays
lying in a face plane, footprint binning) lives in :mod:`tetsprite.sorter.rays`.
"""

from typing import Union

import numpy as np
from numpy.typing import ArrayLike

from ..sorter.memory import check_memory
from ..sorter.rays import ray_cells, tet_planes
from ..sorter.rays import trace as _trace
from ..sorter.view import Camera
from .transfer import TransferFunction

#: Bytes per pixel the reference holds besides the crossings (rays, bins, image).
REFERENCE_BYTES_PER_PIXEL = 200

__all__ = ["render_reference", "ray_cells", "camera_ray_cells", "tet_planes"]


def camera_ray_cells(mesh, cam, width, height):
    """:func:`ray_cells` for the pixel rays of ``cam`` (rays in row-major pixel order)."""
    o, v = cam.to_local(mesh).rays(width, height)
    ray, cell, t0, t1, _, _ = _trace(mesh, o.reshape(-1, 3), v.reshape(-1, 3), cam.ray_tmin())
    return np.searchsorted(ray, np.arange(width * height + 1)), cell, t0, t1


def render_reference(mesh, field: Union[str, ArrayLike], tf: TransferFunction, cam: Camera,
                     width: int, height: int, progress: bool = False,
                     n_gauss: int = 6) -> np.ndarray:
    """The exact image of CONTRACT.md.

    Parameters
    ----------
    mesh : TetMesh
    field : str or (n,) float, the point field (name or values); NaN marks a
        point without a value, and every cell touching one is transparent
    tf : TransferFunction
    cam : Camera
    width, height : int
    progress : bool, show a tqdm progress bar
    n_gauss : int, Gauss-Legendre points per integration piece

    Returns
    -------
    (height, width, 4) float32 premultiplied RGBA, row 0 at the top.
    """
    if not isinstance(tf, TransferFunction):
        raise ValueError(f"tf must be a TransferFunction, got {type(tf).__name__}")
    if not isinstance(cam, Camera):
        raise ValueError(f"cam must be a tetsprite Camera, got {type(cam).__name__}")
    values = mesh.field(field) if isinstance(field, str) else np.asarray(field, dtype=np.float64)
    if values.shape != (mesh.n_points,):
        raise ValueError(f"field values must have shape ({mesh.n_points},), got {values.shape}")
    check_memory(REFERENCE_BYTES_PER_PIXEL * width * height,
                 f"the exact reference of a {width}x{height} image",
                 "compute it at a smaller size")
    missing = np.isnan(values)
    if missing.all():
        raise ValueError("the field is NaN at every point: there is nothing to render")
    if missing.any():     # NaN: no value, every cell touching the point is transparent
        values = np.where(missing, np.nanmin(values), values)
    o, v = cam.to_local(mesh).rays(width, height)
    ray, cell, t0, t1, s0, s1 = _trace(mesh, o.reshape(-1, 3), v.reshape(-1, 3), cam.ray_tmin(),
                                       values=values, progress=progress)
    visible = ~tf.transparent(np.minimum(s0, s1), np.maximum(s0, s1))
    if missing.any():
        visible &= ~missing[mesh.tets[cell]].any(axis=1)
    ray, t0, t1, s0, s1 = ray[visible], t0[visible], t1[visible], s0[visible], s1[visible]
    rgb, depth = tf.integrate(s0, s1, t1 - t0, n=n_gauss)
    # Front to back: each segment is dimmed by the transparency of those before it.
    cum = np.cumsum(depth) - depth
    first = np.searchsorted(ray, ray, side="left")
    trans = np.exp(-(cum - cum[first]))
    k = width * height
    img = np.empty((k, 4))
    for c in range(3):
        img[:, c] = np.bincount(ray, rgb[:, c] * trans, minlength=k)
    img[:, 3] = -np.expm1(-np.bincount(ray, depth, minlength=k))
    return img.reshape(height, width, 4).astype(np.float32)
