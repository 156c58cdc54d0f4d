"""Generated meshes: tetrahedrized regular grids and the embedded demo field."""

import numpy as np

from .mesh import TetMesh, signed_volumes

__all__ = ["grid_tets", "seismic_field", "seismic_grid"]

# Hex corner b = dx + 2*dy + 4*dz.  Five tets: four corner tets at the odd
# corners {1, 2, 4, 7} and the central tet on the even corners {0, 3, 5, 6}.
_FIVE = np.array([[1, 0, 3, 5], [2, 0, 3, 6], [4, 0, 5, 6], [7, 3, 5, 6], [0, 3, 5, 6]])
# Six Kuhn tets around the diagonal 0 -> 7, one per axis permutation.
_SIX = np.array([[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7],
                 [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]])


def grid_tets(nx, ny=None, nz=None, scheme=5, bounds=((0, 0, 0), (1, 1, 1))):
    """Tetrahedrize a regular grid of ``nx * ny * nz`` hexahedra.

    Parameters
    ----------
    nx, ny, nz : int
        Hexahedra along each axis (``ny``, ``nz`` default to ``nx``).
    scheme : {5, 6}
        5: five tets per hex, the split mirrored on alternate hexes so that
        neighbouring hexes split their shared face along the same diagonal
        (a conforming mesh). 6: the six Kuhn tets around each hex's main
        diagonal (conforming without mirroring).
    bounds : ((3,), (3,)) float
        Box corners.

    Returns
    -------
    points : ((nx+1)(ny+1)(nz+1), 3) float64
    tets : (scheme * nx * ny * nz, 4) int32, positively oriented
    """
    ny = nx if ny is None else ny
    nz = nx if nz is None else nz
    lo, hi = np.asarray(bounds, dtype=np.float64)
    axes = [np.linspace(lo[k], hi[k], n + 1) for k, n in enumerate((nx, ny, nz))]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)

    if scheme not in (5, 6):
        raise ValueError(f"scheme must be 5 or 6, got {scheme!r}")
    sy, sx = nz + 1, (ny + 1) * (nz + 1)
    bits = np.arange(8)
    offset = (bits & 1) * sx + ((bits >> 1) & 1) * sy + ((bits >> 2) & 1)
    tets = np.empty((nx * ny * nz, scheme, 4), dtype=np.int32)
    # slabs of constant i, a few at a time: temporaries stay ~100 MB
    step = max(1, (1 << 20) // (ny * nz))
    for i0 in range(0, nx, step):
        i, j, k = np.meshgrid(np.arange(i0, min(nx, i0 + step)), np.arange(ny), np.arange(nz),
                              indexing="ij")
        i, j, k = i.ravel(), j.ravel(), k.ravel()
        corner = (i * sx + j * sy + k)[:, None] + offset
        corner = corner.astype(np.int32)
        block = tets[i0 * ny * nz:i0 * ny * nz + len(i)]
        if scheme == 5:
            odd = ((i + j + k) & 1).astype(bool)
            block[~odd] = corner[~odd][:, _oriented(_FIVE)]
            block[odd] = corner[odd][:, _oriented(_FIVE ^ 1)]
        else:
            block[:] = corner[:, _oriented(_SIX)]
    return points, tets.reshape(-1, 4)


def _oriented(template):
    """Reorder each template tet (corner ids) so that it is positively oriented."""
    bits = np.arange(8)
    unit = np.stack([bits & 1, (bits >> 1) & 1, (bits >> 2) & 1], axis=1).astype(float)
    t = template.copy()
    neg = signed_volumes(unit, t) < 0
    t[neg] = t[neg][:, [1, 0, 2, 3]]
    return t


def seismic_field(points, source=(0.3, 0.35, 0.8), wavelength=0.16, decay=1.6):
    """Magnitude of a damped spherical wave, ``|sin(2 pi r / wavelength)| exp(-decay r) / (1 + 4 r)``.

    points : (n, 3) float64 -> (n,) float64 in [0, 1).
    """
    r = np.linalg.norm(np.asarray(points, dtype=np.float64) - np.asarray(source), axis=1)
    return np.abs(np.sin(2 * np.pi * r / wavelength)) * np.exp(-decay * r) / (1 + 4 * r)


def seismic_grid(n=63, scheme=5):
    """The embedded default mesh: an ``n``^3 hex grid tetrahedrized into ``5 n^3`` tets
    (63^3 -> 1,250,235 tets, the size of the paper's test case) with field ``"seismic"``."""
    points, tets = grid_tets(n, scheme=scheme)
    return TetMesh(points, tets, fields={"seismic": seismic_field(points)})
