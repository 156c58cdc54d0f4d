"""Per-tetrahedron vertex data: plain numpy, no GL.

Two resident layouts feed the renderer's one-point-per-tetrahedron draw:

``"compact"`` (the default)
    The cells as an ``(m, 4) int32`` vertex attribute (16 B/tet) and the
    points and scalars as two 2D float textures of ``TEXTURE_WIDTH`` texels per
    row, fetched by index in the vertex stage (12 B and 4 B per vertex). A new
    time step rewrites the scalar texture only: 4 B per vertex, as DESIGN.md's
    data flow asks. Least memory; on a CPU rasteriser as fast as the paper's
    record (the per-point cost dominates, not the fetch).
``"paper"``
    Carrard & Juliachs' record: the 4 vertices and 4 scalars of each cell, 16
    floats = 64 B per tetrahedron, as two vertex streams (positions ``(m, 12)``
    and scalars ``(m, 4)``) so that a time step moves the scalar stream only,
    16 B per tetrahedron. :func:`pack_tets` gives the same record interleaved.

Bounding spheres (:func:`bounding_spheres`, once per mesh) and per-cell
scalar ranges (:func:`cell_ranges`, once per field) feed the culling of
:mod:`tetsprite.renderer.cull`.

The scalars travel as float32 after the subtraction of an offset
(:func:`field_offset`, the middle of the field's range on a linear scale),
as the points travel recentred: a field of absolute pressures or kelvins
keeps the resolution of its own span, not that of its distance from zero
(at 101325 Pa a float32 step is 0.0078 Pa; around the middle of a 100 Pa
span it is at most 4e-6 Pa).  Every field value the shader compares the scalars
with (control points, table axis, clip range) is shifted by the same
offset in float64 before its own rounding.
"""

import numpy as np

__all__ = [
    "TEXTURE_WIDTH", "LAYOUTS", "pack_tets", "pack_positions", "gather_scalars",
    "texture_rows", "bounding_spheres", "longest_edge", "cell_ranges", "field_offset",
    "check_field_offset", "format_range",
]

#: Texels per row of the per-vertex textures of the compact layout.
TEXTURE_WIDTH = 4096
LAYOUTS = ("compact", "paper")

# Cells whose corners are gathered at once by the per-cell functions below:
# their temporaries stay ~100 MB whatever the mesh size.
_BLOCK = 1 << 20


def _tets(tets):
    t = np.asarray(tets)
    if t.ndim != 2 or t.shape[1] != 4:
        raise ValueError(f"tets must have shape (m, 4), got {t.shape}")
    return t


def pack_tets(points32, tets, scalars):
    """The paper's per-tetrahedron record, interleaved.

    Parameters
    ----------
    points32 : (n, 3) float
        Recentred vertex coordinates (stored as float32).
    tets : (m, 4) int
    scalars : (n,) float

    Returns
    -------
    (m, 16) float32: ``[x0 y0 z0 s0 x1 y1 z1 s1 x2 y2 z2 s2 x3 y3 z3 s3]``.
    """
    t = _tets(tets)
    p = np.asarray(points32, dtype=np.float32)
    s = np.asarray(scalars, dtype=np.float32)
    out = np.empty((len(t), 4, 4), dtype=np.float32)
    out[:, :, :3] = p[t]
    out[:, :, 3] = s[t]
    return out.reshape(len(t), 16)


def pack_positions(points32, tets):
    """(m, 12) float32: the four vertices of each cell, ``[x0 y0 z0 ... x3 y3 z3]``."""
    t = _tets(tets)
    return np.asarray(points32, dtype=np.float32)[t].reshape(len(t), 12)


def gather_scalars(tets, scalars):
    """(m, 4) float32: the four vertex scalars of each cell."""
    return np.asarray(scalars, dtype=np.float32)[_tets(tets)]


def texture_rows(values, width=TEXTURE_WIDTH):
    """Per-vertex values laid out as the rows of a 2D texture.

    values : (n,) or (n, c) float -> (rows, width, c) float32, zero padded,
    ``rows = ceil(n / width)``; vertex ``i`` is texel ``(i % width, i // width)``.
    """
    v = np.asarray(values, dtype=np.float32)
    if v.ndim == 1:
        v = v[:, None]
    n, c = v.shape
    rows = max(1, -(-n // width))
    out = np.zeros((rows * width, c), dtype=np.float32)
    out[:n] = v
    return out.reshape(rows, width, c)


def _corners(points, tets):
    """The four vertices of every cell: 4 arrays (m, 3) float32."""
    p = np.asarray(points, dtype=np.float32)
    return [p[np.ascontiguousarray(tets[:, k])] for k in range(4)]


def bounding_spheres(points, tets):
    """A bounding sphere of every cell: centroid and the farthest vertex.

    points : (n, 3) float (recentred), tets : (m, 4) int.

    Returns
    -------
    centres : (m, 3) float32
    radii : (m,) float32, padded for float32 rounding (relative 1e-6 of the
        coordinates' size), so that every vertex lies inside.
    """
    t = _tets(tets)
    p = np.asarray(points, dtype=np.float32)
    centres = np.empty((len(t), 3), dtype=np.float32)
    radii = np.empty(len(t), dtype=np.float32)
    for s in range(0, len(t), _BLOCK):
        v = _corners(p, t[s:s + _BLOCK])
        c = (v[0] + v[1] + v[2] + v[3]) * np.float32(0.25)
        r2 = np.zeros(len(c), dtype=np.float32)
        for vk in v:
            d = vk - c
            np.maximum(r2, np.einsum("ij,ij->i", d, d), out=r2)
        r = np.sqrt(r2)
        size = np.abs(c).max(axis=1) + r
        centres[s:s + len(c)] = c
        radii[s:s + len(c)] = r * np.float32(1 + 1e-5) + np.float32(1e-6) * size + np.float32(1e-30)
    return centres, radii


def longest_edge(points, tets):
    """Length of the longest cell edge (float, rounded up by 1e-6 relative):
    the longest chord of any cell."""
    t = _tets(tets)
    p = np.asarray(points, dtype=np.float32)
    best = 0.0
    for s in range(0, len(t), _BLOCK):
        v = _corners(p, t[s:s + _BLOCK])
        for a, b in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)):
            d = v[a] - v[b]
            best = max(best, float(np.einsum("ij,ij->i", d, d).max()))
    return float(np.sqrt(best)) * (1 + 1e-6)


def field_offset(lo, hi, scale="linear"):
    """The float64 value subtracted from a field before it is rounded to
    float32 for the GPU: the middle of its range ``[lo, hi]`` (finite
    floats) on a linear scale, 0 on a log scale (whose shader takes the
    logarithm of the value itself; float32 is relative there already).
    Returns a Python float."""
    if scale == "log":
        return 0.0
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        raise ValueError(f"the field's range must be finite with lo <= hi, got ({lo}, {hi})")
    return 0.5 * lo + 0.5 * hi


def check_field_offset(scale, offset):
    """Refuse an ``offset`` a transfer function on ``scale`` cannot read: a
    log scale's shader takes the logarithm of the field itself, so its
    offset must be 0 (ValueError otherwise)."""
    if offset and scale == "log":
        raise ValueError(f"a log scale reads the field without an offset, got {offset}")


def format_range(lo, hi, digits=3):
    """``"[lo, hi]"`` with ``digits`` significant digits, more where the ends
    would not differ otherwise (a field of 101315 .. 101335 reads as
    ``[101315, 101335]``, not ``[1.01e+05, 1.01e+05]``)."""
    lo, hi = float(lo), float(hi)
    scale = max(abs(lo), abs(hi))
    if hi > lo and np.isfinite(scale) and scale > 0:
        digits += max(0, int(np.floor(np.log10(scale / (hi - lo)))))
    digits = min(digits, 17)
    return f"[{lo:.{digits}g}, {hi:.{digits}g}]"


def cell_ranges(tets, scalars):
    """(lo, hi): (m,) each, the smallest and largest vertex scalar of every
    cell (the dtype of ``scalars``), the range a linear field takes inside it."""
    t = _tets(tets)
    s = np.asarray(scalars)
    lo = np.empty(len(t), dtype=s.dtype)
    hi = np.empty(len(t), dtype=s.dtype)
    for b in range(0, len(t), _BLOCK):
        cols = [s[np.ascontiguousarray(t[b:b + _BLOCK, k])] for k in range(4)]
        np.minimum(np.minimum(cols[0], cols[1]), np.minimum(cols[2], cols[3]), out=lo[b:b + _BLOCK])
        np.maximum(np.maximum(cols[0], cols[1]), np.maximum(cols[2], cols[3]), out=hi[b:b + _BLOCK])
    return lo, hi
