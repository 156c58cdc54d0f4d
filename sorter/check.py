"""Checks of a visibility order against CONTRACT.md."""

from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from .twin import DEC_AB, DEC_BA, decide64
from .view import local_projection

__all__ = ["check_order", "order_positions", "ray_order_violations"]


def order_positions(order: ArrayLike, m: int) -> np.ndarray:
    """Position of each cell in ``order``; a ValueError unless ``order`` is a
    permutation of ``range(m)``.  Returns (m,) int64."""
    order = np.asarray(order)
    if order.shape != (m,):
        raise ValueError(f"order must have shape ({m},), got {order.shape}")
    if not np.issubdtype(order.dtype, np.integer):
        raise ValueError(f"order must be an integer array, got {order.dtype}")
    if m and (order.min() < 0 or order.max() >= m):
        raise ValueError(f"order has cell indices outside 0..{m - 1}")
    pos = np.full(m, -1, dtype=np.int64)
    pos[order] = np.arange(m)
    if (pos < 0).any():
        missing = np.flatnonzero(pos < 0)
        raise ValueError(f"order is not a permutation: {len(missing)} cells missing "
                         f"(first: {int(missing[0])}), others repeated")
    return pos


def check_order(topo, order: ArrayLike, view_dir: Optional[ArrayLike] = None,
                eye: Optional[ArrayLike] = None, back_to_front: bool = False) -> int:
    """Number of adjacency constraints that ``order`` violates.

    For every interior face the cell on the eye's side of its plane must come
    first (front-to-back; reversed with ``back_to_front``).  The decision is
    made afresh in float64 from the vertices, independently of the sort's
    float32 fast path; faces within the float64 rounding bound (edge-on, or
    containing the eye) impose nothing.

    Parameters
    ----------
    topo : Topology
    order : (m,) int, a permutation of the cells
    view_dir, eye : (3,) float, exactly one (user coordinates)

    Returns
    -------
    int, the number of violated face constraints (0 for a valid order).
    """
    view = local_projection(topo.mesh, view_dir, eye)
    pos = order_positions(order, topo.n_cells)
    if back_to_front:
        pos = topo.n_cells - 1 - pos
    d = decide64(topo, np.arange(topo.n_interior), view)
    pa, pb = pos[topo.a], pos[topo.b]
    bad = ((d == DEC_AB) & (pa > pb)) | ((d == DEC_BA) & (pb > pa))
    return int(bad.sum())


def ray_order_violations(topo, order: ArrayLike, grid, back_to_front: bool = False) -> dict:
    """Image-space check of an order: cast the pixel rays of ``grid`` (a
    :class:`PixelGrid`), list the cells each crosses sorted by depth, and
    count consecutive pairs that ``order`` puts the wrong way round.  This
    sees what the adjacency check cannot: cells across concavities, gaps
    between pieces, cyclic overlaps.

    Consecutive cells whose intervals along the ray overlap (folded or
    overlapping cells, a defect of the mesh: no order can be right for them)
    are counted apart as ``overlaps`` and not as violations.

    Returns a dict: ``violations`` (pairs out of order), ``pairs`` (pairs
    checked), ``overlaps``, ``rays`` (rays with at least one violation),
    ``n_rays``.
    """
    from .rays import ray_cells
    pos = order_positions(order, topo.n_cells)
    if back_to_front:
        pos = topo.n_cells - 1 - pos
    o, d, tmin = grid.rays()
    starts, cells, t0, t1 = ray_cells(topo.mesh, o, d, tmin)
    ray = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    same_ray = ray[1:] == ray[:-1]
    scale = float(np.abs(np.concatenate([t0, t1])).max()) if len(t0) else 1.0
    overlap = same_ray & (t0[1:] < t1[:-1] - 1e-9 * scale)
    p = pos[cells]
    bad = same_ray & ~overlap & (p[1:] < p[:-1])
    return {"violations": int(bad.sum()), "pairs": int(same_ray.sum()),
            "overlaps": int(overlap.sum()), "rays": int(len(np.unique(ray[1:][bad]))),
            "n_rays": int(len(starts) - 1)}
