"""Culling of the boundary faces that cannot take part in any edge of the
exact mode's boundary pass, before rasterisation (the numpy cull; the device
pass makes the same decisions in kernels/boundary.cl, band by band).

The boundary pass (:func:`tetsprite.sorter.nonconvex.boundary_edges`) adds an
edge for every pixel where an exit fragment is directly followed, in depth
order, by an entry fragment.  The image is cut into square tiles of
:data:`TILE` pixels.  Each projected face has a pixel box (the pixel centres
it may cover) and a depth range ``[lo, hi]``: the least and greatest depth of
its corners, widened by ``1e-9`` of the larger magnitude (far more than the
rounding of a fragment's interpolated depth, a convex combination of the
corners' depths, or in perspective of their reciprocals).  Per tile,
``exit_lo`` is the least ``lo`` of the exit faces whose box reaches the tile
and ``entry_hi`` the greatest ``hi`` of the entry faces.  A face *passes* in
a tile its box reaches when it could pair there: an exit with
``entry_hi >= lo`` (an entry may lie behind it), an entry with
``exit_lo <= hi`` (an exit may lie in front of it).  A face is rasterised,
in each tile row of its box, only in the columns from the first to the last
tile where it passes; a face that passes nowhere is culled.

Why the edges stay the same: along one pixel's ray, let the full list be
the fragments sorted by depth (exits before entries at equal depth).  (1) An
exit X directly followed by an entry E is kept: E covers the pixel, so its
tile has ``entry_hi >= hi_E >= depth_E >= depth_X >= lo_X``; E likewise.
(2) Let A (exit) and B (entry) be kept faces, consecutive in the reduced
list, and F a fragment between them in the full list.  If F is an exit, B
lies behind it, so ``entry_hi >= hi_B >= depth_B >= depth_F >= lo_F`` in
the pixel's tile: F passes there and is kept; if F is an entry, A lies in
front of it and F is kept the same way.  So nothing lies between A and B:
the consecutive (exit, entry) pairs of the reduced lists are exactly those
of the full lists.  The tile figures come from all faces, so keeping more
than the faces that pass (the columns between two passing tiles) changes
nothing.  Faces at equal depth, touching pieces, nested shells: the
argument uses only the depth order of each ray.
"""

from typing import NamedTuple

import numpy as np

__all__ = ["TILE", "CulledBoxes", "depth_bounds", "tile_figures", "cull_boxes"]

#: Tile side in pixels (measured at 512 x 512 on 2 PoCL threads against 4, 16 and 32).
TILE = 8
_MARGIN = 1e-9


class CulledBoxes(NamedTuple):
    """The pixel boxes left to rasterise: box ``b`` holds columns
    ``i0[b]..i1[b]`` and rows ``j0[b]..j1[b]`` of triangle ``tri[b]``, all
    (n,) int64, in triangle order (then row order); ``faces``: the triangles
    with a nonempty box, ``kept``: those left (int)."""
    tri: np.ndarray
    i0: np.ndarray
    i1: np.ndarray
    j0: np.ndarray
    j1: np.ndarray
    faces: int
    kept: int

    def pixels(self) -> int:
        """The pixel centres of the boxes (the candidates left to test)."""
        return int(((self.i1 - self.i0 + 1) * (self.j1 - self.j0 + 1)).sum())


def depth_bounds(z):
    """Corner depths z (k, 3) float64 -> lo, hi (k,) float64, widened by
    ``1e-9`` of the larger magnitude (the device evaluates the same)."""
    zl = np.minimum(np.minimum(z[:, 0], z[:, 1]), z[:, 2])
    zh = np.maximum(np.maximum(z[:, 0], z[:, 1]), z[:, 2])
    m = np.maximum(np.abs(zl), np.abs(zh)) * _MARGIN
    return zl - m, zh + m


def _tiles(a, b, c, d):
    """The tiles of tile boxes (columns a..b, rows c..d, (n,) each): per
    (box, tile), row by row, the box (p,), its tile column and row (p,)."""
    nw = b - a + 1
    cnt = nw * (d - c + 1)
    box = np.repeat(np.arange(len(a)), cnt)
    local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    return box, a[box] + local % nw[box], c[box] + local // nw[box]


def tile_figures(boxes, lo, hi, exits, width, height, tile=TILE):
    """Per tile, ``exit_lo`` and ``entry_hi`` ((rows, cols) float64; +inf and
    -inf where no face reaches it) of the faces with pixel boxes
    ``boxes`` = (i0, i1, j0, j1), depth bounds ``lo``, ``hi`` and ``exits``
    ((n,) bool, True for an exit face), all nonempty boxes."""
    i0, i1, j0, j1 = boxes
    nx, ny = -(-width // tile), -(-height // tile)
    box, tx, ty = _tiles(i0 // tile, i1 // tile, j0 // tile, j1 // tile)
    flat = ty * nx + tx
    exit_lo, entry_hi = np.full(nx * ny, np.inf), np.full(nx * ny, -np.inf)
    ex = exits[box]
    np.minimum.at(exit_lo, flat[ex], lo[box[ex]])
    np.maximum.at(entry_hi, flat[~ex], hi[box[~ex]])
    return exit_lo.reshape(ny, nx), entry_hi.reshape(ny, nx)


def cull_boxes(z, facing, boxes, width, height, tile=TILE) -> CulledBoxes:
    """The :class:`CulledBoxes` of projected triangles with corner depths z
    (k, 3) float64, facing (k,) int8 (+1 exit, -1 entry) and pixel boxes
    ``boxes`` = (i0, i1, j0, j1) ((k,) int64 each, as
    :func:`tetsprite.sorter.nonconvex.pixel_boxes` gives them) in an image
    of ``width`` x ``height`` pixels (module doc)."""
    i0, i1, j0, j1 = boxes
    live = np.flatnonzero((i1 >= i0) & (j1 >= j0))
    e = np.zeros(0, np.int64)
    if not len(live):
        return CulledBoxes(e, e, e, e, e, 0, 0)
    I0, I1, J0, J1 = i0[live], i1[live], j0[live], j1[live]
    lo, hi = depth_bounds(z[live])
    exits = facing[live] == 1
    exit_lo, entry_hi = tile_figures((I0, I1, J0, J1), lo, hi, exits, width, height, tile)
    a, b, c, d = I0 // tile, I1 // tile, J0 // tile, J1 // tile
    box, tx, ty = _tiles(a, b, c, d)
    ok = np.where(exits[box], entry_hi[ty, tx] >= lo[box], exit_lo[ty, tx] <= hi[box])
    # per (box, tile row), a run of its tiles: the first and last where it passes
    nw, nr = b - a + 1, d - c + 1
    gbox = np.repeat(np.arange(len(live)), nr)
    grow = np.arange(len(gbox)) - np.repeat(np.cumsum(nr) - nr, nr)
    gstart = np.repeat(np.cumsum(nw * nr) - nw * nr, nr) + grow * nw[gbox]
    first = np.minimum.reduceat(np.where(ok, tx, np.iinfo(np.int64).max), gstart)
    last = np.maximum.reduceat(np.where(ok, tx, -1), gstart)
    k = np.flatnonzero(last >= 0)
    g, row = gbox[k], c[gbox[k]] + grow[k]
    return CulledBoxes(live[g], np.maximum(I0[g], first[k] * tile),
                       np.minimum(I1[g], last[k] * tile + tile - 1),
                       np.maximum(J0[g], row * tile), np.minimum(J1[g], row * tile + tile - 1),
                       len(live), len(np.unique(g)))
