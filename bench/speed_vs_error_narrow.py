"""The narrow-feature scenes of the speed-vs-error report.

A transfer function with a 1 %-wide opaque band (of the field's range) that
holds a sharp colour step (0.1 % wide) at its centre, on a 20k-point Delaunay
ball and a 24^3 grid, orthographic and perspective, at 96 x 96: features far
narrower than one texel of an even 128-texel table over the field's range,
and (on the grid) far thinner than a cell.

The *deep* scene (:data:`DEEP_SCENES`) gives the ball's band an optical
depth of ~50 across instead of ~2: where a cell's optical depth is that
large the table's lookup is off by several /255 (its scalar axes cannot
follow the colour of the first 1/depth of a segment), the case the
renderer's ``integration="auto"`` hands to the per-fragment pieces.

The *pressure* scene (:data:`OFFSET_SCENES`) is the narrow ball scene on a
field far from zero: ``p = 101325 + 20 (f - 0.5)`` Pa, an absolute pressure
of +-10 Pa about one atmosphere.  In float32 as it is, a step there is
0.0078 Pa, 2560 steps over the range, about 25 across the band and 2.5
across its colour step; the renderer uploads the field less the middle of
its range (:func:`~tetsprite.renderer.buffers.field_offset`) to keep the
resolution of the span.
"""

import numpy as np

from .. import sorter
from ..renderer.colormaps import colormap_colors
from ..renderer.transfer import TransferFunction
from ..sorter.samples import grid_tets, seismic_field
from ..sorter.view import Camera

__all__ = ["NARROW_SCENES", "DEEP_SCENES", "OFFSET_SCENES", "ATMOSPHERE", "narrow_tf",
           "ramped_colour", "ball_mesh", "grid_mesh", "narrow_scene"]

#: Scene name -> (mesh, projection).
NARROW_SCENES = {"narrow-ball-ortho": ("ball", False), "narrow-ball-persp": ("ball", True),
                 "narrow-grid-ortho": ("grid", False), "narrow-grid-persp": ("grid", True)}
#: Scene name -> (mesh, projection, optical depth of the band): the band
#: much deeper than the narrow scenes' (the table's weak case).
DEEP_SCENES = {"deep-ball-ortho": ("ball", False, 50.0)}
#: Scene name -> (mesh, projection): the narrow band on the ball's field
#: moved to 101325 +- 10 (Pa).
OFFSET_SCENES = {"pressure-ball-ortho": ("ball", False)}
ATMOSPHERE = 101325.0
SIZE = 96
WARM, COLD = (1.0, 0.45, 0.05), (0.1, 0.45, 1.0)


def ball_mesh(n_points=20000, seed=7):
    """Delaunay of ``n_points`` uniform random points in the unit ball (scipy),
    with a smooth field ``f`` in about [0, 1]."""
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    p = rng.random((int(n_points * 2.2), 3)) * 2 - 1
    p = p[np.linalg.norm(p, axis=1) <= 1][:n_points]
    x, y, z = p.T
    f = (0.5 + 0.25 * np.sin(1.5 * np.pi * x) * np.sin(np.pi * y)
         + 0.25 * np.cos(1.2 * np.pi * z + 1.0) * np.cos(0.5 * np.pi * x))
    return sorter.TetMesh(p, Delaunay(p).simplices, fields={"f": f}, drop_degenerate=True)


def grid_mesh(n=24):
    """The unit cube as ``n^3`` hexahedra x 5 tets, field ``f`` = the seismic wave."""
    pts, tets = grid_tets(n)
    return sorter.TetMesh(pts, tets, fields={"f": seismic_field(pts)})


def _median_gradient(mesh, values):
    """Median |grad f| over the cells (f linear in each tet)."""
    p = mesh.points[mesh.tets]
    e = p[:, 1:] - p[:, :1]
    ds = values[mesh.tets[:, 1:]] - values[mesh.tets[:, :1]]
    g = np.linalg.solve(e, ds[..., None])[..., 0]
    return float(np.median(np.linalg.norm(g, axis=1)))


def narrow_tf(mesh, field="f", center=0.5, width=0.01, step=0.001, depth=2.0):
    """The narrow-band transfer function over the field's range [lo, hi]:
    extinction 0 outside ``center -+ width / 2`` (fractions of the range),
    rising linearly to ``tau`` at ``center -+ width / 4``; colour warm below
    ``center - step / 2`` and cold above ``center + step / 2``; ``tau`` gives
    the band an optical depth of about ``depth`` across, at the median field
    gradient."""
    v = mesh.field(field)
    lo, hi = float(v.min()), float(v.max())
    tau = depth * _median_gradient(mesh, v) / (width * (hi - lo))
    c, w, h = center, width, step
    x = np.array([0.0, c - w / 2, c - w / 4, c - h / 2, c + h / 2, c + w / 4, c + w / 2, 1.0])
    ends = colormap_colors("viridis", [0.0, 1.0])
    rgb = np.array([ends[0], WARM, WARM, WARM, COLD, COLD, COLD, ends[1]])
    t = tau * np.array([0, 0, 1, 1, 1, 1, 0, 0], dtype=np.float64)
    return TransferFunction(lo + x * (hi - lo), rgb, t)


def ramped_colour(tf):
    """``tf`` with its colour ramped linearly over its inner control points
    (from the second's colour to the last but one's), extinction unchanged:
    the colour then changes where the extinction ramps, so the per-fragment
    pieces need the quadrature (:func:`~tetsprite.renderer.pieces.needs_quadrature`)
    and ``integration="auto"`` probes the table."""
    s = np.asarray(tf.s)
    rgb = np.array(tf.rgb, np.float64)
    t = np.clip((s - s[1]) / (s[-2] - s[1]), 0.0, 1.0)[1:-1, None]
    rgb[1:-1] = (1 - t) * rgb[1] + t * rgb[-2]
    return TransferFunction(s, rgb, tf.tau, scale=tf.scale)


def narrow_scene(name):
    """(mesh, field, tf, cam, width, height, description) of a NARROW_SCENES,
    DEEP_SCENES or OFFSET_SCENES entry."""
    if name in DEEP_SCENES:
        kind, persp, depth = DEEP_SCENES[name]
    else:
        kind, persp = OFFSET_SCENES[name] if name in OFFSET_SCENES else NARROW_SCENES[name]
        depth = 2.0
    mesh = ball_mesh() if kind == "ball" else grid_mesh()
    cam = (Camera.orbit(mesh, 40, 25, perspective=True) if persp else Camera.orbit(mesh, 30, 20))
    field, what = "f", ("Delaunay of 20,000 random points in the unit ball (scipy, seed 7)"
                        if kind == "ball" else "24^3 grid x 5 tets, seismic field")
    if name in OFFSET_SCENES:
        field = "p"
        mesh.add_field(field, ATMOSPHERE + 20.0 * (mesh.field("f") - 0.5))
        what += ", field p = 101325 + 20 (f - 0.5) (Pa: +-10 about one atmosphere)"
    desc = (f"{what}, {'perspective orbit (40, 25)' if persp else 'orthographic orbit (30, 20)'}; "
            "1 %-wide opaque band with a 0.1 %-wide colour step"
            + (f", optical depth ~{depth:g} across it" if name in DEEP_SCENES else ""))
    return mesh, field, narrow_tf(mesh, field=field, depth=depth), cam, SIZE, SIZE, desc
