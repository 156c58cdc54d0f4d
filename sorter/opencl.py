"""The OpenCL engine of the sort: resident buffers and the three kernels.

Each method says what it reads and writes on the device.  The host-side
level loop (releases on cycles, growing the level buffer) lives here too.
:class:`OpenCLEngine` has the interface of the numpy twin's
:class:`~tetsprite.sorter.twin.NumpyEngine`; the driver
(:mod:`tetsprite.sorter.sort`) runs either through one path.  Constants
shared with the kernels come from :mod:`tetsprite.sorter.constants`.
"""

import numpy as np

from . import twin
from .constants import (
    COUNT_MASK, LEVEL_MARGIN, PO_CLAIM, PO_DONE, RELEASED_COUNT, ST_DONE, ST_HEAD, ST_LEVEL_CAP,
    ST_LEVEL_END, ST_NLEVELS, ST_PART, ST_PART_STRIDE, ST_SIZE, ST_STATUS, ST_TAIL,
    STATUS_LEVELS_FULL, SUCC_SHIFT,
)
from .device import get_env
from .release_cl import ReleaseFinder
from .result_arrays import result_array

__all__ = ["OpenCLEngine", "BfsBuffers", "pack_cells", "default_strategy"]

WG = 256                     # work-group size on GPU devices
BLOCK_CPU = 4096             # faces or cells per work-item of kernels 1 and 2 on CPU devices
STRATEGIES = ("single", "persistent", "levels", "owners", "auto")


def default_strategy(env):
    """The search driver for ``env``'s kind of device: "auto" on CPU devices
    (the owner-partitioned search, on the 2-CU PoCL device 1.1-1.6x the
    one-worker search at 0.3M-5M tets, while it keeps winning; the one-worker
    search while another process holds a core, see
    :mod:`tetsprite.sorter.auto_strategy`), "levels" on GPU devices."""
    return "auto" if env.is_cpu else "levels"


def _roundup(n, k=WG):
    return max(k, (n + k - 1) // k * k)


def _elapsed(ev):
    return (ev.profile.end - ev.profile.start) * 1e-9


def pack_cells(indeg, succ):
    """(m,) uint32 cell words: in-degree | successor mask << SUCC_SHIFT."""
    indeg = np.asarray(indeg, dtype=np.int64)
    if len(indeg) and (indeg.min() < 0 or indeg.max() >= RELEASED_COUNT):
        raise ValueError(f"in-degrees must lie in 0..{RELEASED_COUNT - 1}")
    return (indeg.astype(np.uint32) | (np.asarray(succ, dtype=np.uint32) << SUCC_SHIFT)).astype(np.uint32)


class BfsBuffers:
    """Device arrays of kernel 3 and the host loop around it.

    Usable on its own (tests feed synthetic successor tables with cycles):
    ``b = BfsBuffers(env, nbr); b.upload(succ, indeg); b.run(depth_key)``.
    """

    def __init__(self, env, nbr, strategy=None, level_capacity=None, own_shift=None):
        cl = env.cl
        self.env, self.m = env, len(nbr)
        self.strategy = strategy or default_strategy(env)
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        mf = cl.mem_flags
        self._nbr_host = np.ascontiguousarray(nbr, dtype=np.int32)
        host = mf.USE_HOST_PTR if env.is_cpu else mf.COPY_HOST_PTR
        self.nbr = cl.Buffer(env.ctx, mf.READ_ONLY | host, hostbuf=self._nbr_host)
        m = max(self.m, 1)
        self.cell = cl.Buffer(env.ctx, mf.READ_WRITE, 4 * m)
        self.order = cl.Buffer(env.ctx, mf.READ_WRITE, 4 * m)
        self.state = cl.Buffer(env.ctx, mf.READ_WRITE, 4 * ST_SIZE)
        self.state0, self._state0_cap = cl.Buffer(env.ctx, mf.READ_ONLY, 4 * ST_SIZE), None
        # level_cap: what reset_state writes as the search's level capacity;
        # _levels_cap: the entries of levels (the two differ only while the
        # owner search alone has grown its own level record)
        self.level_cap = int(level_capacity or min(self.m + 2, 4096) + LEVEL_MARGIN)
        self._levels_cap = self.level_cap
        self.levels = cl.Buffer(env.ctx, mf.READ_WRITE, 4 * self.level_cap)
        self.xflag = self.xlist = None
        self._x_cap, self._has_flags = 0, False
        self.set_extra(None)
        self.k_persistent = env.kernel("bfs", "bfs_persistent", {"WG": WG})
        self.k_single = env.kernel("bfs", "bfs_single", {"WG": WG})
        self.k_level = env.kernel("bfs", "bfs_level", {"WG": WG})
        self.workers = max(1, env.compute_units)
        self.releases = ReleaseFinder(env, self.m)     # cycle releases (kernels/release.cl)
        self.ids = None           # user ids of the cells (a renumbered sort), see set_user_ids
        self.owners = None
        if self.strategy in ("owners", "auto"):
            from .owners import OwnerSearch
            self.owners = OwnerSearch(self, own_shift)
        # strategy "auto": the driver of each search chosen from measurement
        self.chooser = None
        if self.strategy == "auto":
            from .auto_strategy import StrategyChooser
            self.chooser = StrategyChooser(("owners", "single"))
        self.last_strategy = None     # the driver of the last search
        self.speculate = True         # the next search reads its results with its first launch
        # (n, dtype) -> the host array each order is read into (a new one per view)
        self.allocate = result_array
        self._pending = []            # a release's copies (their events), kept until a wait

    @property
    def nbr_host(self):
        """(m, 4) int32, the neighbour table on the host."""
        return self._nbr_host

    def set_extra(self, extra):
        """The extra successors of the next searches: an
        :class:`~tetsprite.sorter.nonconvex.ExtraEdges` or None.

        Writes its sparse form (kernels/extra.h) in one copy, into a buffer
        kept and grown between views: nothing of size m is written or
        allocated here.  Kernel 2 then adds the extra in-degrees and writes
        the cell flags; :meth:`upload` (a search without kernel 2) writes the
        flags itself, and its in-degrees must include the extra ones.
        """
        cl, mf = self.env.cl, self.env.cl.mem_flags
        self._extra = extra if extra is not None and len(extra) else None
        self.nx = np.int32(0 if self._extra is None else len(self._extra))
        k = int(self.nx)
        if self.xlist is None or 3 * k > self._x_cap:
            self._x_cap = max(3 * k, 2 * self._x_cap, 3)
            self.xlist = cl.Buffer(self.env.ctx, mf.READ_ONLY, 4 * self._x_cap)
        if k and not self._has_flags:      # the m flags, made at the first extra edge
            self.xflag = cl.Buffer(self.env.ctx, mf.READ_WRITE, max(self.m, 1))
            self._has_flags = True
        elif not self._has_flags:          # a placeholder: not read while nx == 0
            self.xflag = self.xlist
        if k:
            # queued without waiting (the launches that read it follow on the
            # in-order queue); its event, which holds the host array and waits
            # for the copy when dropped, is kept until the next view
            host = np.concatenate([extra.src, extra.succ, extra.dst]).astype(np.int32)
            self._x_copy = cl.enqueue_copy(self.env.queue, self.xlist, host, is_blocking=False)

    def set_user_ids(self, ids):
        """Map every order this search returns through ``ids`` (m,) int (the
        user's id of each cell), on the device; None: return cell ids."""
        if ids is None:
            self.ids = None
            return
        cl, mf = self.env.cl, self.env.cl.mem_flags
        self._ids_host = np.ascontiguousarray(ids, dtype=np.int32)
        host = mf.USE_HOST_PTR if self.env.is_cpu else mf.COPY_HOST_PTR
        self.ids = cl.Buffer(self.env.ctx, mf.READ_ONLY | host, hostbuf=self._ids_host)
        self.mapped = cl.Buffer(self.env.ctx, mf.READ_WRITE, 4 * max(self.m, 1))
        block = BLOCK_CPU if self.env.is_cpu else 1
        self.k_map = self.env.kernel("bfs", "map_ids", {"WG": WG, "BLOCK": block})
        items = max(1, (self.m + block - 1) // block)
        self._map_geometry = ((items,), (1,)) if block > 1 else ((_roundup(items),), (WG,))

    def read_order(self, order_buf, events):
        """(m,) int32 on the host: ``order_buf`` (the order in cell ids),
        mapped through the user ids when set (:meth:`set_user_ids`).  The
        copy is queued and its event appended to ``events``: keep the list
        until a wait on the queue (pyopencl waits for a copy to host memory
        when its event is dropped)."""
        order = self.allocate(self.m, np.int32)
        if self.ids is not None and self.m:
            gs, ls = self._map_geometry
            self.k_map(self.env.queue, gs, ls, self.ids, order_buf, self.mapped, np.int32(self.m))
            order_buf = self.mapped
        events.append(self.env.cl.enqueue_copy(self.env.queue, order, order_buf,
                                               is_blocking=False))
        return order

    # -------------------------------------------------------------- state
    def reset_state(self):
        """Writes state from the host: HEAD = TAIL = DONE = 0, LEVEL_END = -1
        (before kernel 2); for the owner-partitioned search CLAIM = DONE = -1
        per partition.  (A view of the engine has kernel 1 copy
        :meth:`initial_state` instead.)"""
        self.env.cl.enqueue_copy(self.env.queue, self.state, self._state_words())

    def initial_state(self):
        """The device buffer of the initial state words (as :meth:`reset_state`
        writes them), rewritten (a blocking copy) when the level capacity
        changed."""
        if self._state0_cap != self.level_cap:
            self.env.cl.enqueue_copy(self.env.queue, self.state0, self._state_words())
            self._state0_cap = self.level_cap
        return self.state0

    def _state_words(self):
        st = np.zeros(ST_SIZE, dtype=np.int32)
        st[ST_LEVEL_END] = -1
        st[ST_LEVEL_CAP] = self.level_cap
        for p in (0, 1):
            st[ST_PART + p * ST_PART_STRIDE + PO_CLAIM] = -1
            st[ST_PART + p * ST_PART_STRIDE + PO_DONE] = -1
        return st

    def read_state(self):
        """(ST_SIZE,) int32, the search state block (tetsprite.sorter.constants)."""
        st = np.empty(ST_SIZE, dtype=np.int32)
        self.env.cl.enqueue_copy(self.env.queue, st, self.state)
        return st

    def read_all(self, record, entries):
        """After a launch of the search, in one round trip: ``(state (ST_SIZE,)
        int32, (order (m,) int32, levels (entries,) int32))``, the state
        words, the order (in user ids when set) and the first ``entries``
        words of the level record ``record`` (a device buffer).  Both search
        drivers read their results with it: speculatively after the first
        launch, or once the search has ended."""
        cl, q = self.env.cl, self.env.queue
        st = np.empty(ST_SIZE, dtype=np.int32)
        events = [cl.enqueue_copy(q, st, self.state, is_blocking=False)]
        ready = (self.read_order(self.order, events), np.empty(entries, np.int32))
        events.append(cl.enqueue_copy(q, ready[1], record, is_blocking=False))
        q.finish()
        return st, ready

    def write_state(self, st):
        """Writes the search state block from ``st`` (ST_SIZE,) int32."""
        self.env.cl.enqueue_copy(self.env.queue, self.state, st)


    def _write_int(self, buf, index, value):
        self.env.cl.enqueue_copy(self.env.queue, buf, np.array([value], dtype=np.int32),
                                 dst_offset=4 * index)

    def upload(self, succ, indeg):
        """Writes the cell words from host successor masks (m,) uint8 and
        in-degrees (m,) int, and order[:sources]; for running kernel 3 alone
        on a given successor table."""
        cl, q = self.env.cl, self.env.queue
        indeg = np.asarray(indeg)
        cl.enqueue_copy(q, self.cell, pack_cells(indeg, succ))
        src = np.flatnonzero(indeg == 0).astype(np.int32)
        if len(src):
            cl.enqueue_copy(q, self.order, src)
        if self._extra is not None:             # what kernel 2 would have written
            flags = np.zeros(max(self.m, 1), np.uint8)
            flags[self._extra.src] = 1
            cl.enqueue_copy(q, self.xflag, flags)
        self.reset_state()
        st = self.read_state()
        st[ST_TAIL] = len(src)
        self.write_state(st)

    # -------------------------------------------------------------- search
    def read_cells(self):
        """(indeg (m,) int32, succ (m,) uint8) unpacked from the cell words."""
        w = np.empty(self.m, dtype=np.uint32)
        self.env.cl.enqueue_copy(self.env.queue, w, self.cell)
        return (w & COUNT_MASK).astype(np.int32), (w >> SUCC_SHIFT).astype(np.uint8)

    def run(self, depth_key):
        """Kernel 3 and its host loop. Reads nbr and the cell words (consuming
        their counts); writes order.  Returns ``(order (m,) int32, level_starts (k+1,) int64,
        released, seconds of device time)``.  Strategy "auto" runs the driver
        its chooser names and gives it the search's seconds."""
        if self.chooser is None:
            strategy = self.strategy
        else:
            strategy = self.chooser.choose()
        self.last_strategy = strategy
        if strategy == "owners":
            out = self.owners.run(depth_key, self._extra)
        else:
            out = self._run(strategy, depth_key)
        if self.chooser is not None:
            self.chooser.record(strategy, out[3],
                                self.owners.last_stats if strategy == "owners" else None)
            self._match_level_caps()
        return out

    def _match_level_caps(self):
        """Strategy "auto": grow the levels buffer and the owner search's level
        record to one capacity, the one reset_state writes for both."""
        cap = max(self._levels_cap, self.owners.cap)
        if self._levels_cap < cap:
            self._ensure_levels(cap - LEVEL_MARGIN, cap)
        if self.owners.cap < cap:
            self.owners.grow_rec(cap)
        self.level_cap = cap

    def _run(self, strategy, depth_key):
        cl, q = self.env.cl, self.env.queue
        if strategy != "single":    # bfs_single sets level 0 up itself
            st = self.read_state()
            lend = st[ST_TAIL]
            st[ST_LEVEL_END] = lend
            st[ST_NLEVELS] = 1 if lend > 0 else 0
            self.write_state(st)
            self._write_int(self.levels, 0, 0)
            if lend > 0:
                self._write_int(self.levels, 1, lend)
        released, seconds = 0, 0.0
        # the first launch reads its state, the order and the levels back in
        # one round trip, used when the search ends in it (no cycle, levels
        # enough); taken while the last search of this mesh needed no release
        prefetch = self.speculate and strategy != "levels"
        while True:
            if strategy != "levels":
                st, dt, ready = self._run_persistent(strategy, prefetch)
                prefetch = False
            else:
                (st, dt), ready = self._run_levels(), None
            seconds += dt
            tail = int(st[ST_TAIL])
            if tail >= self.m:
                break
            # frontier empty with cells left: release one (deterministic rule)
            c, bits = self.releases.choose(self.cell, depth_key)
            released += 1
            k = int(st[ST_NLEVELS])
            self._ensure_levels(k + 2)
            st[ST_TAIL] = st[ST_LEVEL_END] = tail + 1
            st[ST_NLEVELS] = k + 1
            # queued without waiting: the next launch and its blocking state
            # read follow them on the in-order queue; their events (which hold
            # the host arrays, and would wait when dropped) are kept until then
            writes = ((self.order, np.array([c], np.int32), tail),
                      (self.cell, np.array([RELEASED_COUNT | (bits << SUCC_SHIFT)], np.uint32), c),
                      (self.levels, np.array([tail + 1], np.int32), k + 1),
                      (self.state, st.copy(), 0))
            self._pending = [cl.enqueue_copy(q, buf, host, dst_offset=4 * at, is_blocking=False)
                             for buf, host, at in writes]
        self.speculate = released == 0
        n = int(st[ST_NLEVELS])
        if ready is not None:
            order, lv = ready[0], ready[1][:n + 1].copy()
        else:
            _, (order, lv) = self.read_all(self.levels, n + 1)
        lv[1:].sort()
        return order, lv.astype(np.int64), released, seconds

    def _run_persistent(self, strategy, prefetch=False):
        """Kernel 3 as one persistent launch (again while its level record
        fills): ``(state, seconds, ready)``.  ``prefetch``: the first launch's
        state, order and whole level record are read in one round trip, and
        ``ready`` is ``(order, levels)`` when that launch ended the search
        (else None; the order is then read by the caller)."""
        q = self.env.queue
        seconds = 0.0
        while True:
            k, n = ((self.k_single, 1) if strategy == "single"
                    else (self.k_persistent, self.workers))
            ev = k(q, (n,), (1,), self.nbr, self.xflag, self.xlist, self.nx,
                   self.cell, self.order, self.levels, self.state)
            ready = None
            if prefetch:
                st, ready = self.read_all(self.levels, self._levels_cap)
                prefetch = False
            else:
                ev.wait()
                st = self.read_state()
            seconds += _elapsed(ev)
            if st[ST_STATUS] != STATUS_LEVELS_FULL:
                return st, seconds, (ready if int(st[ST_TAIL]) >= self.m else None)
            self._ensure_levels(2 * self.level_cap)
            st[ST_STATUS] = 0
            st[ST_LEVEL_CAP] = self.level_cap
            self.write_state(st)

    def _run_levels(self):
        cl, q = self.env.cl, self.env.queue
        st = self.read_state()
        start, end = int(st[ST_HEAD]), int(st[ST_LEVEL_END])
        k = int(st[ST_NLEVELS])
        seconds = 0.0
        tail_host = np.empty(1, dtype=np.int32)
        while end > start:
            ev = self.k_level(q, (_roundup(end - start),), (WG,), self.nbr, self.xflag,
                              self.xlist, self.nx, self.cell, self.order, self.state,
                              np.int32(start), np.int32(end))
            cl.enqueue_copy(q, tail_host, self.state, src_offset=4 * ST_TAIL)
            seconds += _elapsed(ev)
            tail = int(tail_host[0])
            if tail > end:
                k += 1
                self._ensure_levels(k + 2)
                self._write_int(self.levels, k, tail)
            start, end = end, tail
        st[ST_HEAD] = st[ST_DONE] = st[ST_LEVEL_END] = st[ST_TAIL] = end
        st[ST_NLEVELS] = k
        self.write_state(st)
        return st, seconds

    def _ensure_levels(self, need, cap=None):
        if need + LEVEL_MARGIN <= self._levels_cap:
            return
        cl = self.env.cl
        cap = cap or max(2 * self._levels_cap, need + 128)
        new = cl.Buffer(self.env.ctx, cl.mem_flags.READ_WRITE, 4 * cap)
        cl.enqueue_copy(self.env.queue, new, self.levels, byte_count=4 * self._levels_cap)
        self.levels, self.level_cap = new, cap
        self._levels_cap = cap


class OpenCLEngine:
    """Resident topology buffers and the three kernels for one :class:`Topology`.

    The engine interface (as :class:`~tetsprite.sorter.twin.NumpyEngine`):
    ``orient(view)``, ``successors(extra)``, ``search(depth_key)`` ->
    (order, level_starts, released, seconds), ``read_decisions()``,
    ``read_cells()``.  ``seconds`` is a dict of the view's stages (orient,
    successors, bfs), in device time.  Kernels 1 and 2 are queued without a
    wait: the search's first read-back is the view's first round trip.
    """

    def __init__(self, topo, strategy=None, own_shift=None):
        env = self.env = get_env()
        cl = env.cl
        mf = cl.mem_flags
        host = mf.USE_HOST_PTR if env.is_cpu else mf.COPY_HOST_PTR
        self.topo = topo
        self.name = env.name
        self.m, self.nf = topo.n_cells, topo.n_interior
        real = np.float64 if env.has_fp64 else np.float32
        self._keep = {
            "plane": np.ascontiguousarray(topo.plane32 if self.nf else np.zeros((1, 4), np.float32)),
            "owner": np.ascontiguousarray(topo.owner if self.nf else np.zeros(1, np.int32)),
            "tets": np.ascontiguousarray(topo.mesh.tets),
            "pts": np.ascontiguousarray(topo.mesh.local_points, dtype=real),
            "cface": np.ascontiguousarray(topo.cface),
        }
        self.buf = {k: cl.Buffer(env.ctx, mf.READ_ONLY | host, hostbuf=v)
                    for k, v in self._keep.items()}
        self.dec = cl.Buffer(env.ctx, mf.READ_WRITE, max(self.nf, 1))
        self.bfs = BfsBuffers(env, topo.nbr, strategy=strategy, own_shift=own_shift)
        # CPU devices: each work-item loops over BLOCK consecutive faces or
        # cells (one work-group each); GPU devices: one work-item per element.
        self.block = BLOCK_CPU if env.is_cpu else 1
        self.k_orient = [env.kernel("orient", "orient", {"PERSP": k, "BLOCK": self.block})
                         for k in (0, 1)]
        self.k_succ = env.kernel("successors", "successors", {"BLOCK": self.block})
        self.real = real
        self._boundary = None
        self._events = {}        # this view's launches of kernels 1 and 2, timed after the search

    def boundary_edges(self, grid):
        """The exact mode's boundary edges for ``grid`` on the device
        (:mod:`tetsprite.sorter.boundary_cl`): ``(src, dst, n_fragments)``."""
        if self._boundary is None:
            from .boundary_cl import for_engine
            self._boundary = for_engine(self.env, self.topo)
        return self._boundary(grid)

    def _geometry(self, n):
        """(global size, local size) of a launch over ``n`` faces or cells."""
        items = max(1, (n + self.block - 1) // self.block)
        return ((items,), (1,)) if self.env.is_cpu and self.block > 1 else ((_roundup(items),), (WG,))

    def orient(self, view):
        """Kernel 1 for ``view`` (a Projection in the recentred frame), queued.
        Reads plane (and owner, tets, pts for the faces inside the float32
        rounding bound), state0; writes dec, and state (the search's initial
        words, for kernel 2)."""
        twin._check_view(view)
        self._events = {}
        # kernel 1 also resets the search state (from BfsBuffers.state0): no
        # host write per view (on a CPU device the host thread gets a core
        # back only when a kernel ends, so a write queued between kernels 1
        # and 2 held kernel 2 back)
        if self.nf == 0:
            self.bfs.reset_state()
            return
        w = view.vector
        v = w.astype(np.float32)
        gs, ls = self._geometry(self.nf)
        b = self.buf
        ev = self.k_orient[view.kernel_kind](
            self.env.queue, gs, ls, b["plane"], b["owner"], b["tets"], b["pts"], self.dec,
            np.int32(self.nf), v[0], v[1], v[2], *(self.real(x) for x in w), self.bfs.state,
            self.bfs.initial_state())
        self._events["orient"] = ev
        if not self.env.has_fp64:
            self._resolve_on_host(view)

    def _resolve_on_host(self, view):
        """Faces the device marked undecided (no fp64): decided here in float64."""
        dec = self.read_decisions()
        unsure = np.flatnonzero(dec == 2)
        if len(unsure):
            dec[unsure] = twin.decide64(self.topo, unsure, view)
            self.env.cl.enqueue_copy(self.env.queue, self.dec, dec)

    def successors(self, extra=None):
        """Kernel 2, after :meth:`orient` (which queued the search state's
        reset). Reads cface, dec (and the extra successors' sorted targets);
        writes the cell words, the sources at the head of order and
        state[TAIL], queued.  ``extra`` is None or the
        :class:`~tetsprite.sorter.nonconvex.ExtraEdges` of the boundary."""
        b = self.bfs
        b.set_extra(extra)
        gs, ls = self._geometry(self.m)
        self._events["successors"] = self.k_succ(
            self.env.queue, gs, ls, self.buf["cface"], self.dec, b.xlist, b.nx, b.xflag, b.cell,
            b.order, b.state, np.int32(self.m))

    def search(self, depth_key):
        """Kernel 3 and its host loop (releases on cycles): ``(order (m,) int32,
        level_starts (k+1,) int64, released, seconds)``, ``seconds`` the
        device time of each stage of the view (orient, successors, bfs); the
        order in user ids after :meth:`set_user_ids`."""
        order, starts, released, bfs_s = self.bfs.run(depth_key)
        seconds = {k: (_elapsed(self._events[k]) if k in self._events else 0.0)
                   for k in ("orient", "successors")}
        seconds["bfs"] = bfs_s
        return order, starts, released, seconds

    def set_user_ids(self, ids):
        """Orders from :meth:`search` in the user's ids: ``ids`` (m,) int,
        the user id of each cell (a renumbered sort), mapped on the device."""
        self.bfs.set_user_ids(ids)

    @property
    def last_strategy(self):
        """The search driver of the last :meth:`search` (what strategy "auto" chose)."""
        return self.bfs.last_strategy

    @property
    def chooser(self):
        """Strategy "auto": its :class:`~tetsprite.sorter.auto_strategy.StrategyChooser`, else None."""
        return self.bfs.chooser

    # ------------------------------------------------ reads (tests, debugging)
    def read_decisions(self):
        """(nf,) int8, the face decisions on the device."""
        dec = np.empty(max(self.nf, 1), dtype=np.int8)
        self.env.cl.enqueue_copy(self.env.queue, dec, self.dec)
        return dec[:self.nf]

    def read_cells(self):
        """(indeg (m,) int32, extra edges included; succ (m,) uint8) on the device."""
        return self.bfs.read_cells()
