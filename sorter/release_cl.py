"""The cell released to break a visibility cycle, chosen with the help of the
device (kernels/release.cl).

A release happens when the search's frontier is empty and cells are left.
The rule is the numpy twin's (:func:`tetsprite.sorter.twin.release_candidate`):
among the unplaced cells those of the smallest remaining in-degree, of them
the one nearest the eye, then the smallest (user) id.  Reading every cell word
back for it costs a full transfer and a host scan of ``m`` cells per release
(about 6 ms at 10^6 cells here), so a mesh with thousands of releases spent
seconds in them.  :class:`ReleaseFinder` lets the device find the smallest
in-degree and list the cells that have it; the host reads back that short
list and applies the rest of the rule to it, so the cell chosen is the same.
When more cells share the smallest in-degree than the device lists (a search
that stalls with much of the mesh left at in-degree 1), it reads every cell
word as before.
"""

import numpy as np

from . import twin
from .constants import COUNT_MASK, RELEASED_COUNT, SUCC_SHIFT

__all__ = ["ReleaseFinder"]

_NONE = np.uint32(0xFFFFFFFF)
PER_ITEM = 256               # candidates listed per work-item
# Below this many cells one read of every word costs about as much as the
# kernel launch and its reads, or less (bench/results/release_cost.md, host
# read / device list per release on a 2-CU PoCL device: 1.02-1.10x at 30k
# cells, 0.84-0.92x at 60k, 1.05-1.22x at 90k, 1.19-1.35x at 125k, 1.5-5.4x
# at 10^6; the crossing moves by +-20 % between runs).
DEVICE_MIN_CELLS = 1 << 16


class ReleaseFinder:
    """Chooses the released cell of a search over the cell words ``cell``
    ((m,) uint32 device buffer: in-degree | successor mask << SUCC_SHIFT).

    env : the :class:`~tetsprite.sorter.device.ClEnv`; m : number of cells;
    per_item : the candidates each work-item lists before the host falls back
    to reading every cell word; items : work-items (default: 16 per compute
    unit on a CPU device, 1024 per unit on a GPU, at most one per 4096 cells);
    min_cells : below this many cells every release reads all words instead.
    """

    def __init__(self, env, m, per_item=PER_ITEM, items=None, min_cells=DEVICE_MIN_CELLS):
        self.env, self.m, self.per_item = env, int(m), int(per_item)
        if self.m > COUNT_MASK + 1:
            raise ValueError(f"{self.m} cells: the release lists hold ids below {COUNT_MASK + 1}")
        self.on_device = self.m >= int(min_cells)
        self.kernel = env.kernel("release", "release_candidates", {"K": self.per_item})
        # a few contiguous shares per compute unit on a CPU device (work-groups
        # of one item, so that PoCL spreads them over its threads); a wide
        # launch on a GPU.  Shares are whole vectors of 8 words.
        per_unit = 16 if env.is_cpu else 1024
        if items is None:
            items = min(-(-self.m // 4096), per_unit * max(1, env.compute_units))
        self.items = max(1, int(items))
        self.per = -(-max(self.m, 1) // (8 * self.items)) * 8
        self.local = (1,) if env.is_cpu else None
        self._bufs = None            # (out, list), made at the first release
        self.full_reads = 0          # releases that read every cell word

    def _buffers(self):
        if self._bufs is None:
            cl, ctx = self.env.cl, self.env.ctx
            rw = cl.mem_flags.READ_WRITE
            self._bufs = (cl.Buffer(ctx, rw, 8 * self.items),
                          cl.Buffer(ctx, rw, 4 * self.items * self.per_item))
        return self._bufs

    def choose(self, cell, depth_key):
        """The released cell and its successor mask: ``(c, succ_bits)``.

        cell : the device buffer of cell words; depth_key : callable(cells
        (k,) int) -> (k,) float64 with an optional ``user_ids`` attribute, as
        for :func:`~tetsprite.sorter.twin.release_candidate`.  Raises
        ValueError when no cell is left unplaced (there is nothing to release).
        """
        cl, q = self.env.cl, self.env.queue
        if not self.on_device:
            return self._read_all(cell, depth_key)
        best, count = self._scan(cell)
        low = best.min()
        if low == _NONE:
            raise ValueError("no unplaced cell to release: the search stopped with every cell placed")
        items = np.flatnonzero(best == low)
        if count[items].max() > self.per_item:
            return self._read_all(cell, depth_key)
        # the rows of the items that hold the smallest count, in one read
        g0, g1 = int(items[0]), int(items[-1]) + 1
        rows = np.empty((g1 - g0, self.per_item), dtype=np.uint32)
        cl.enqueue_copy(q, rows, self._buffers()[1], src_offset=4 * self.per_item * g0)
        packed = np.concatenate([rows[g - g0, :count[g]] for g in items])
        ids = (packed & COUNT_MASK).astype(np.int64)
        c = twin.release_among(ids, depth_key)
        return c, int(packed[np.flatnonzero(ids == c)[0]] >> SUCC_SHIFT)

    def _scan(self, cell):
        """Run kernels/release.cl over ``cell``: (best (items,) uint32, count
        (items,) int64) per share; the lists stay on the device."""
        out_buf, list_buf = self._buffers()
        self.kernel(self.env.queue, (self.items,), self.local, cell, np.int32(self.m),
                    np.int32(self.per), out_buf, list_buf)
        out = np.empty((self.items, 2), dtype=np.uint32)
        self.env.cl.enqueue_copy(self.env.queue, out, out_buf)
        return out[:, 0], out[:, 1].astype(np.int64)

    def read_shares(self, cell):
        """The kernel's whole output over ``cell``, as
        :func:`~tetsprite.sorter.twin.release_shares` gives it: (best (items,)
        uint32, count (items,) int64, ``items`` arrays of the listed cells)."""
        best, count = self._scan(cell)
        rows = np.empty((self.items, self.per_item), dtype=np.uint32)
        self.env.cl.enqueue_copy(self.env.queue, rows, self._buffers()[1])
        return best, count, [rows[g, :min(count[g], self.per_item)] for g in range(self.items)]

    def _read_all(self, cell, depth_key):
        self.full_reads += 1
        w = np.empty(self.m, dtype=np.uint32)
        self.env.cl.enqueue_copy(self.env.queue, w, cell)
        indeg = (w & COUNT_MASK).astype(np.int64)
        placed = (indeg == 0) | (indeg >= RELEASED_COUNT)
        if placed.all():
            raise ValueError("no unplaced cell to release: the search stopped with every cell placed")
        c = twin.release_candidate(indeg, placed, depth_key)
        return c, int(w[c] >> SUCC_SHIFT)
