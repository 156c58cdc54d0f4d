"""Generated meshes for the numerical hard cases of the design: slivers,
non-convex and disconnected meshes, a cavity, a visibility cycle.

Each returns a :class:`~tetsprite.sorter.mesh.TetMesh`; the tests and the
benchmarks share them.
"""

import numpy as np

from .mesh import TetMesh, signed_volumes
from .samples import grid_tets

__all__ = ["sliver_mesh", "two_blocks", "ring", "spherical_hole", "pinwheel"]


def sliver_mesh(seed=0, squash=1e-9):
    """A jittered 5^3 grid (6 tets per hex) whose interior vertices are pushed
    almost onto the opposite face of one of their cells: slivers and caps of
    volume ~``squash`` of the median next to ordinary cells (every cell still
    positive)."""
    rng = np.random.default_rng(seed)
    pts, tets = grid_tets(5, scheme=6)
    inner = (np.abs(pts - 0.5) < 0.45).all(axis=1)
    pts = pts + 0.02 * rng.standard_normal(pts.shape) * inner[:, None]
    for v in rng.permutation(np.flatnonzero(inner)):
        for c in np.flatnonzero((tets == v).any(axis=1)):
            others = [u for u in tets[c] if u != v]
            a, b, d = pts[others]
            n = np.cross(b - a, d - a)
            n /= np.linalg.norm(n)
            h = (pts[v] - a) @ n
            trial = pts.copy()
            trial[v] = pts[v] - n * h * (1 - squash)
            if (signed_volumes(trial, tets) > 0).all():
                pts = trial
                break
    return TetMesh(pts, tets, rel_volume_tol=1e-22)


def two_blocks():
    """Two disjoint 3^3 grids (5 tets per hex), the second above and beside the first."""
    p1, t1 = grid_tets(3, bounds=((0, 0, 0), (1, 1, 1)))
    p2, t2 = grid_tets(3, bounds=((0.3, 0.2, 1.5), (1.3, 1.2, 2.5)))
    return TetMesh(np.vstack([p1, p2]), np.vstack([t1, t2 + len(p1)]))


def ring():
    """A box with a square hole through it (genus one)."""
    p, t = grid_tets(6, scheme=6)
    c = p[t].mean(axis=1)
    keep = ~((np.abs(c[:, 0] - 0.5) < 0.2) & (np.abs(c[:, 2] - 0.5) < 0.2))
    return TetMesh(p, t[keep])


def spherical_hole(seed=4):
    """A Delaunay box minus the cells whose centroid lies in a ball (a cavity)."""
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    pts = np.vstack([rng.random((500, 3)), np.array(np.meshgrid(*[[0, 1]] * 3)).reshape(3, -1).T])
    t = Delaunay(pts).simplices
    c = pts[t].mean(axis=1)
    return TetMesh(pts, t[np.linalg.norm(c - 0.5, axis=1) > 0.3], drop_degenerate=True)


def pinwheel():
    """Three long thin tets that overlap cyclically seen along z, sharing no face:
    no order is right for every ray."""
    pts, tets = [], []
    for i in range(3):
        a = 2 * np.pi * i / 3
        rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        local = np.array([[-1.0, 0.35, 0.0], [-1.0, 0.55, 0.05], [1.0, 0.42, 1.0], [1.0, 0.48, 0.9]])
        pts.append(local @ rot.T)
        tets.append(np.arange(4) + 4 * i)
    return TetMesh(np.vstack(pts), np.array(tets))
