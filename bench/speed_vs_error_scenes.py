"""The scenes of the speed-vs-error benchmark (:mod:`tetsprite.bench.speed_vs_error`):
the generated seismic grid and Delaunay mesh, two real meshes, and the narrow
scenes of :mod:`tetsprite.bench.speed_vs_error_narrow`."""

import os
from dataclasses import dataclass, field

import numpy as np

from .. import sorter
from ..renderer.transfer import TransferFunction
from ..sorter.view import Camera
from .speed_vs_error_common import DATA, SCENES
from .speed_vs_error_narrow import DEEP_SCENES, NARROW_SCENES, OFFSET_SCENES, narrow_scene

__all__ = ["SceneUnavailable", "BenchScene", "band_tf", "build_scene"]


class SceneUnavailable(RuntimeError):
    """A scene's data is missing (the message says which file)."""


@dataclass
class BenchScene:
    """One benchmark scene: what is rendered, from where, at which size."""
    name: str
    mesh: object
    field: str
    tf: TransferFunction
    cam: Camera
    width: int
    height: int
    description: str = ""
    notes: list = field(default_factory=list)


def band_tf(values, center, width, tau_max, name="viridis"):
    """viridis over the field's range with one narrow opaque band (fractions of the range)."""
    lo, hi = float(np.min(values)), float(np.max(values))
    return TransferFunction.from_colormap(name, field_range=(lo, hi), tau_max=tau_max,
                                          opacity="band", band_center=center, band_width=width)


def _delaunay_mesh(n_points, seed=7):
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    p = rng.random((n_points, 3))
    tets = Delaunay(p).simplices
    x, y, z = p.T
    f = (0.5 + 0.25 * np.sin(3 * np.pi * x) * np.sin(2 * np.pi * y)
         + 0.25 * np.cos(2.4 * np.pi * z + 1.0) * np.cos(np.pi * x))
    return sorter.TetMesh(p, tets, fields={"wave": f}, drop_degenerate=True)


def build_scene(name, quick=False, size=None):
    """The benchmark scene ``name`` (one of :data:`SCENES`).

    quick : smaller images (128^2) and a 31^3 seismic grid instead of 63^3.
    size : (width, height), overrides the scene's size.
    Raises :class:`SceneUnavailable` when its data file is absent.
    """
    side = 128 if quick else 512
    if name == "seismic":
        n = 31 if quick else 63
        mesh = sorter.seismic_grid(n)
        fld = "seismic"
        tf = band_tf(mesh.field(fld), center=0.14, width=0.06, tau_max=20.0)
        cam = Camera.orbit(mesh, 30, 20)
        desc = f"seismic grid {n}^3 hexes x 5 tets (generated), orthographic orbit (30, 20)"
    elif name == "comb":
        path = os.path.join(DATA, "comb", "comb_tets.vtu")
        if not os.path.exists(path):
            raise SceneUnavailable(f"data file {path} is absent (set TETSPRITE_DATA)")
        mesh = sorter.read_mesh(path)
        fld = "density"
        tf = band_tf(mesh.field(fld), center=0.4, width=0.08, tau_max=2.0)
        cam = Camera.orbit(mesh, 30, 20, perspective=True)
        desc = "Combustion Chamber (comb_tets.vtu; real, non-convex), perspective orbit (30, 20)"
    elif name == "delaunay":
        npts = 5000 if quick else 20000
        mesh = _delaunay_mesh(npts)
        fld = "wave"
        tf = band_tf(mesh.field(fld), center=0.55, width=0.06, tau_max=30.0)
        cam = Camera.orbit(mesh, 40, 25, perspective=True)
        desc = (f"Delaunay of {npts} random points in the unit cube (scipy, seed 7; convex), "
                "perspective orbit (40, 25)")
    elif name == "spx":
        path = os.path.join(DATA, "spx", "spx.inp")
        if not os.path.exists(path):
            raise SceneUnavailable(f"data file {path} is absent (set TETSPRITE_DATA)")
        mesh = sorter.read_mesh(path, drop_degenerate=True)
        fld = "density"
        tf = band_tf(mesh.field(fld), center=0.12, width=0.08, tau_max=4.0)
        cam = Camera.orbit(mesh, 20, 30)
        desc = "SPX (spx.inp, degenerate cells dropped; strongly non-convex), orthographic orbit (20, 30)"
    elif name in NARROW_SCENES or name in DEEP_SCENES or name in OFFSET_SCENES:
        mesh, fld, tf, cam, w, h, desc = narrow_scene(name)
        side = w
    else:
        raise ValueError(f"unknown scene {name!r}; choose from {', '.join(SCENES)}")
    w, h = size if size is not None else (side, side)
    return BenchScene(name, mesh, fld, tf, cam, int(w), int(h), desc)
