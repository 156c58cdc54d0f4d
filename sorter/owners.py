"""The owner-partitioned search on the device: host side of kernels/bfs_owners.cl.

Two workers share the level-synchronous search without atomics on the
in-degrees: each owns the counters of alternate blocks of ``2**own_shift``
consecutive cell ids and sends the decrements of the other's cells through an
outbox, applied by the owner at the next level (see the kernel's CONTROL FLOW).
Used by :class:`~tetsprite.sorter.opencl.BfsBuffers` as its ``"owners"``
strategy; the levels are the same as the other strategies' (a cell lies in
level k+1 exactly when its last predecessor lies in level k), and cycles are
released by the same rule (:func:`~tetsprite.sorter.twin.release_candidate`).
"""

from typing import Optional

import numpy as np

from .constants import (
    PO_CLAIM, PO_DONE, PO_OBTAIL, PO_POLLS, PO_QTAIL, PO_STOLEN, RELEASED_COUNT, ST_LEVEL_CAP,
    ST_NLEVELS, ST_PART, ST_PART_STRIDE, ST_STATUS, ST_TAIL, ST_WORKERS, STATUS_LEVELS_FULL, STATUS_OK,
    SUCC_SHIFT,
)

__all__ = ["OwnerSearch", "OWN_SHIFT", "default_own_shift", "owners_of", "cross_counts"]

# Blocks of 2**OWN_SHIFT consecutive cell ids alternate between the two
# partitions.  On the 100^3 grid blocks of 2^8, 2^10 and 2^12 ids all split
# the frontier evenly (level balance >= 0.99) and the larger blocks send
# fewer decrements across; bench/results/sort_throughput.md uses 2^10.
OWN_SHIFT = 10


def default_own_shift(m: int) -> int:
    """The block shift for ``m`` cells: OWN_SHIFT, smaller for small meshes so
    that they still have at least 16 blocks (both partitions busy)."""
    return int(max(0, min(OWN_SHIFT, int(m).bit_length() - 5)))


def owners_of(cells, own_shift: int = OWN_SHIFT) -> np.ndarray:
    """(k,) int8, the partition (0 or 1) owning each cell id of ``cells`` (k,) int."""
    return ((np.asarray(cells, dtype=np.int64) >> own_shift) & 1).astype(np.int8)


def cross_counts(src, dst, own_shift: int = OWN_SHIFT) -> np.ndarray:
    """(2,) int64: for each partition p, the pairs ``(src[i], dst[i])`` (k,) int
    with src owned by p and dst by the other partition (entries of dst < 0 skipped)."""
    src, dst = np.asarray(src).ravel(), np.asarray(dst).ravel()
    keep = dst >= 0
    po, qo = owners_of(src[keep], own_shift), owners_of(dst[keep], own_shift)
    cross = po != qo
    return np.bincount(po[cross], minlength=2).astype(np.int64)


def _face_cross(nbr, own_shift: int, block: int = 1 << 18):
    """((2,) int64, int): for each partition, the interior faces from its
    cells to the other partition's (``nbr`` (m, 4) int, -1 on the boundary),
    and the number of cells partition 0 owns; in blocks of cells, so the
    temporaries stay small whatever the mesh size."""
    counts = np.zeros(2, np.int64)
    owned0 = 0
    ids = np.arange(block, dtype=np.int64)
    for a in range(0, len(nbr), block):
        nb = nbr[a:a + block]
        own = owners_of(ids[:len(nb)] + a, own_shift)
        per = np.count_nonzero((nb >= 0) & (owners_of(nb, own_shift) != own[:, None]), axis=1)
        one = own == 1
        c1 = int(per[one].sum())
        counts += (int(per.sum()) - c1, c1)
        owned0 += len(nb) - int(np.count_nonzero(one))
    return counts, owned0


def _part(p, field):
    return ST_PART + p * ST_PART_STRIDE + field


class OwnerSearch:
    """The resident buffers of the owner-partitioned search for one BfsBuffers.

    queue (m,) int32: partition 0's queue, then partition 1's at ``q1base``;
    outbox: partition 0's outbox, then partition 1's at ``ob1base``, each
    sized for every cross edge it could send (face table, plus extra edges);
    rec (4 * level capacity,) int32: per level the queue and outbox ends.
    """

    def __init__(self, bfs, own_shift: Optional[int] = None) -> None:
        env = self.env = bfs.env
        cl, mf = env.cl, env.cl.mem_flags
        self.bfs, self.m = bfs, bfs.m
        own_shift = self.own_shift = int(default_own_shift(bfs.m) if own_shift is None else own_shift)
        self.face_cross, owned0 = _face_cross(bfs.nbr_host, own_shift)
        # one spare entry at the end of each queue and outbox (the kernel
        # writes one entry past the last it keeps)
        self.q1base = owned0 + 1
        self.queue = cl.Buffer(env.ctx, mf.READ_WRITE, 4 * (self.m + 2))
        self.cap = int(bfs.level_cap)
        self.rec = cl.Buffer(env.ctx, mf.READ_WRITE | mf.COPY_HOST_PTR,
                             hostbuf=np.zeros(4 * self.cap, np.int32))   # rec[0:4] stays 0
        self.outbox, self.ob_cap = None, np.zeros(2, np.int64)
        self.kernel = env.kernel("bfs_owners", "bfs_owners", {"OWN_SHIFT": self.own_shift})
        self.last_cross = 0      # decrements sent across partitions in the last search
        # diagnostics of the last search: levels, launches, polls of each
        # worker that found no task, tasks of each partition the other ran
        self.last_stats = {}
        self._pending = []       # a release's copies (their events), kept until a wait

    def _ensure_outbox(self, extra):
        need = self.face_cross + 1
        if extra is not None:
            need += cross_counts(extra.src, extra.succ, self.own_shift)
        if self.outbox is None or (need > self.ob_cap).any():
            cap = np.maximum(need, self.ob_cap)
            self.outbox = self.env.cl.Buffer(self.env.ctx, self.env.cl.mem_flags.READ_WRITE,
                                             4 * int(max(cap.sum(), 1)))
            self.ob_cap = cap

    def grow_rec(self, cap=None):
        """Grow the level record to ``cap`` levels (default: twice its size)."""
        cl = self.env.cl
        cap = int(cap or 2 * self.cap)
        new = cl.Buffer(self.env.ctx, cl.mem_flags.READ_WRITE, 16 * cap)
        cl.enqueue_copy(self.env.queue, new, self.rec, byte_count=16 * self.cap)
        self.rec, self.cap = new, cap
        self.bfs.level_cap = cap        # what reset_state writes for the next search

    def run(self, depth_key, extra):
        """The search over the cell words and sources kernel 2 (or
        BfsBuffers.upload) left on the device; ``extra`` is the
        :class:`~tetsprite.sorter.nonconvex.ExtraEdges` of the search (its
        sparse form is on the device, BfsBuffers.set_extra) or None.  Returns ``(order (m,)
        int32, level_starts (k+1,) int64, released, seconds of device time)``."""
        cl, q, b = self.env.cl, self.env.queue, self.bfs
        if self.m == 0:
            return np.zeros(0, np.int32), np.zeros(1, np.int64), 0, 0.0
        self._ensure_outbox(extra)
        # the first launch runs on the state kernel 1 reset (from
        # BfsBuffers.state0; BfsBuffers.upload writes it from the host); later
        # ones on the state as the last launch left it, amended here
        released, seconds, st, launches = 0, 0.0, None, 0
        # the first launch reads its state, the order and the whole level
        # record back in one round trip, used when the search ends in it; taken
        # while the last search of this mesh needed no release
        prefetch, ready = b.speculate, None
        while True:
            launches += 1
            if st is not None:
                st[ST_WORKERS] = 0
                st[ST_LEVEL_CAP] = self.cap
                b.write_state(st)
            ev = self.kernel(q, (2,), (1,), b.nbr, b.xflag, b.xlist, b.nx, b.cell,
                             b.order, self.queue, self.outbox, self.rec, b.state,
                             np.int32(self.m), np.int32(self.q1base), np.int32(self.ob_cap[0]))
            if prefetch:
                st, ready = b.read_all(self.rec, 4 * self.cap)
                prefetch = False
            else:
                ev.wait()
                st = b.read_state()
                ready = None
            seconds += (ev.profile.end - ev.profile.start) * 1e-9
            if st[ST_STATUS] == STATUS_LEVELS_FULL:
                self.grow_rec()
                st[ST_STATUS] = STATUS_OK
                continue
            tails = [int(st[_part(p, PO_QTAIL)]) for p in (0, 1)]
            if sum(tails) >= self.m:
                break
            # the level is empty with cells left: release one, redo the level
            c, bits = b.releases.choose(b.cell, depth_key)
            released += 1
            p = int(owners_of([c], self.own_shift)[0])
            # queued without waiting (the state write and the launch follow
            # on the in-order queue); their events (which hold the host arrays,
            # and would wait when dropped) are kept until then
            self._pending = [
                cl.enqueue_copy(q, b.cell, np.array([RELEASED_COUNT | (bits << SUCC_SHIFT)],
                                                    np.uint32),
                                dst_offset=4 * c, is_blocking=False),
                cl.enqueue_copy(q, self.queue, np.array([c], np.int32), is_blocking=False,
                                dst_offset=4 * ((self.q1base if p else 0) + tails[p]))]
            st[_part(p, PO_QTAIL)] = tails[p] + 1
            k = int(st[ST_NLEVELS])
            for r in (0, 1):
                st[_part(r, PO_CLAIM)] = st[_part(r, PO_DONE)] = k - 1
            st[ST_TAIL] = 0                # the sources were taken at level 0
        self.last_cross = int(st[_part(0, PO_OBTAIL)]) + int(st[_part(1, PO_OBTAIL)])
        self.last_stats = {"levels": int(st[ST_NLEVELS]), "launches": launches,
                           "polls": [int(st[_part(p, PO_POLLS)]) for p in (0, 1)],
                           "stolen": [int(st[_part(p, PO_STOLEN)]) for p in (0, 1)]}
        k = int(st[ST_NLEVELS])
        b.speculate = released == 0
        if ready is not None:
            order, rec = ready[0], ready[1][:4 * (k + 1)]
        else:
            _, (order, rec) = b.read_all(self.rec, 4 * (k + 1))
        rec = rec.reshape(-1, 4)
        starts = (rec[:, 0].astype(np.int64) + rec[:, 1])
        return order, starts, released, seconds
