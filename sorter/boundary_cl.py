"""The exact mode's boundary pass on the OpenCL device (kernels/boundary.cl, its
row work in kernels/boundary_row.h).

The same extra edges as the numpy pass
(:func:`tetsprite.sorter.nonconvex.boundary_edges`, the oracle): the
boundary is projected with the oracle's expressions
(:func:`~tetsprite.sorter.nonconvex.project_boundary`, written elementwise
in a fixed order so that the device evaluates them operation for
operation), the device bins the triangles by image row, lists each pixel's
fragments, sorts them by depth and emits the edges into a hash set.
Coverage and depths are the oracle's float64 expressions with contraction
off, so the fragments, their order and the edges are the same bit for bit.

Two paths give the same edges.  The *banded* path (taken when its buffers
fit ``budget_bytes``): kernel ``project`` projects every boundary triangle
of the mesh on the device from its geometry, uploaded once per mesh (a view
with a triangle at the near plane is projected, and clipped, by the host
instead, and its triangles uploaded), then one launch of ``bands``, in
which each work-item lists the triangles of its band of rows itself; one
read-back brings the state words and the first edges; each launch sets its
arguments in one typed call.  Memory 24 bytes per triangle per band
(16 bands per compute unit on a CPU device, one row each on a GPU), 8 *
(width + 1) and 12 per fragment-scratch entry per band (the scratch grows to
the largest row's candidates, a view whose row did not fit is run again).
The *binned* path (large boundaries, small budgets) counts rows on the host
and bins on the device (two launches).  ``path`` picks one ("auto": banded,
projected on the device, up to :data:`BANDED_DEVICE_MAX` boundary
triangles; above, banded up to :data:`BANDED_MAX_TRIANGLES` live triangles
of the host's projection; when it fits the budget).

The banded path culls (``cull``, the default) as
:mod:`tetsprite.sorter.boundary_cull` defines it, band by band: 16 more
bytes per triangle and per tile of a band; measured at 512 x 512 on 2 PoCL
threads, 1.1-12x fewer fragments on the real meshes (bench/results/).

Memory per view of the binned path: 12 bytes per candidate (triangle, pixel)
pair of the rows processed at once (the fragment scratch: a depth and a key for each column
of each triangle's box in each row it spans), 12 per (triangle, row) pair
(the row bins and spans), 8 * (width + 1) per work-item (pixel starts), 76
per triangle and 24 per row of input, and the edge set (16 bytes per edge it
can hold, at least 4,096 and the number of boundary triangles, grown when it
fills).  Rows are processed in slabs whose scratch fits ``budget_bytes``; a
single row that does not fit raises :class:`BoundaryBudgetError`.
"""

import logging
from typing import Tuple

import numpy as np

from ..errors import TetspriteError
from . import boundary_cull, nonconvex
from .constants import (
    BND_CELL_BITS, BND_GEN_SHIFT, BND_GENERATIONS, BND_OUT_HEAD, BND_ST_CLIP, BND_ST_EDGES,
    BND_ST_FRAGS, BND_ST_FULL, BND_ST_NEED, BND_ST_SIZE,
)
from .errors import NoDeviceError

log = logging.getLogger(__name__)

__all__ = ["BoundaryPass", "BoundaryBudgetError", "device_supports", "for_engine", "DEFAULT_BUDGET",
           "PATHS"]

#: Bytes of fragment scratch, row bins and pixel starts one view may use on the device.
DEFAULT_BUDGET = 512 << 20
BLOCK_CPU = 256          # triangles per work-item of bin_fill on CPU devices
WG = 64                  # work-group size on GPU devices
ROWS_ITEMS_PER_CU = 8    # work-items of rows per compute unit on CPU devices
_CAND_BYTES = 12         # depth (float64) + key (uint32) per candidate pixel
_MIN_EDGE_CAP = 1 << 12
_FIRST_READ = 1 << 12    # edges read back with the state words (more in a second read)
#: Paths of the pass (module doc) and the most live triangles "auto" sends banded
#: (measured side by side at 512 x 512 on 2 PoCL threads: the two paths cost the
#: same up to ~8k boundary triangles; above, the banded path's per-band scans of
#: every triangle cost up to 1.7x the binned path).
PATHS = ("auto", "banded", "binned")
BANDED_MAX_TRIANGLES = 1 << 13
#: The most boundary triangles "auto" sends banded with the device projection
#: (measured the same way: 0.6-0.7x the binned path's time at 13-16k boundary
#: triangles, the largest boundaries of the real-mesh collection).
BANDED_DEVICE_MAX = 1 << 14
BANDS_PER_CU = 16        # bands of rows per compute unit on CPU devices (banded path)
_MIN_SCRATCH = 1 << 12   # fragment scratch entries per band to start with (banded path)
_BAND_BYTES = 24         # per triangle and band: the band's list (index, rows), a row's list
_ACT_BYTES = 16          # per triangle and band with the cull: the tile row's list (index, columns)


class BoundaryBudgetError(TetspriteError, MemoryError):
    """The boundary pass of one image row needs more device memory than its budget."""


def device_supports(env) -> bool:
    """True when the device has what kernels/boundary.cl needs: float64 and
    64-bit global atomics."""
    return bool(env.has_fp64 and "cl_khr_int64_base_atomics" in env.device.extensions)


def for_engine(env, topo):
    """The boundary pass of an OpenCL engine: ``grid -> (src, dst, n_fragments)``,
    on the device where it has float64 and 64-bit atomics, else the numpy
    pass (logged once)."""
    if device_supports(env):
        return BoundaryPass(env, topo).edges
    log.info("%s lacks float64 or 64-bit atomics: the exact mode's boundary pass runs in numpy",
             env.name)
    geometry = nonconvex.boundary_geometry(topo)
    return lambda grid: nonconvex.boundary_edges(topo, grid, geometry)


class _LastView(dict):
    """``BoundaryPass.last`` of a banded view: its triangles (live ones),
    bins (triangle-row pairs) and candidates (pixels of their boxes) are
    counted from the host projection of the view when first asked for (the
    device projected it)."""

    def __init__(self, geometry, grid, **items):
        super().__init__(**items)
        self._view = (geometry, grid)

    def __missing__(self, key):
        if key not in ("triangles", "bins", "candidates", "culled", "kept_candidates"):
            raise KeyError(key)
        grid = self._view[1]
        pb = nonconvex.project_boundary(*self._view)
        boxes = nonconvex.pixel_boxes(pb.x, pb.y, grid.width, grid.height)
        i0, i1, j0, j1 = boxes
        rows, cols = np.maximum(j1 - j0 + 1, 0), np.maximum(i1 - i0 + 1, 0)
        self.update(triangles=len(pb.cells), bins=int((rows * (cols > 0)).sum()),
                    candidates=int((rows * cols).sum()))
        culled, kept = 0, self["candidates"]
        if self["cull"]:
            cb = boundary_cull.cull_boxes(pb.z, pb.facing, boxes, grid.width, grid.height,
                                          self["tile"])
            culled, kept = cb.faces - cb.kept, cb.pixels()
        self.update(culled=culled, kept_candidates=kept)
        return self[key]


def _elapsed(ev):
    return (ev.profile.end - ev.profile.start) * 1e-9


def _pow2(n):
    return 1 << max(0, int(n - 1).bit_length())


class BoundaryPass:
    """The device boundary pass of one :class:`Topology`, reused across views.

    ``edges(grid)`` -> ``(src (k,) int32, dst (k,) int32, n_fragments)``,
    sorted by (src, dst), exactly as
    :func:`~tetsprite.sorter.nonconvex.boundary_edges` with ``cull`` as
    ``last["cull"]`` says.  ``cull``: the banded path rasterises only the
    parts of the faces that can pair (:mod:`tetsprite.sorter.boundary_cull`;
    the binned path never culls).  ``last`` describes the last view: path
    ("banded" or "binned"), cull, triangles, candidates, slabs, bins
    (triangle-row pairs), the device seconds of the kernels (fill_s, rows_s;
    on the banded path the device projection in fill_s, 0 where the host
    projected, and its one launch of bands in rows_s) and, counted on the host when
    asked for, culled (faces culled whole) and kept_candidates (the pixels
    of the boxes left).
    """

    def __init__(self, env, topo, budget_bytes: int = DEFAULT_BUDGET, path: str = "auto",
                 cull: bool = True) -> None:
        if path not in PATHS:
            raise ValueError(f"path must be one of {PATHS}, got {path!r}")
        self.path, self.cull = path, bool(cull)
        self.tile = boundary_cull.TILE       # the kernel's tile side, fixed at its build
        if not device_supports(env):
            raise NoDeviceError(f"{env.name} lacks float64 or 64-bit atomics (cl_khr_fp64, "
                                "cl_khr_int64_base_atomics) for the boundary pass: use "
                                "boundary_cl.for_engine, which falls back to the numpy pass")
        self.env, self.topo = env, topo
        cl = env.cl
        self.budget = int(min(budget_bytes, env.device.max_mem_alloc_size))
        self.geometry = nonconvex.boundary_geometry(topo)
        self.block = BLOCK_CPU if env.is_cpu else 1
        mf = cl.mem_flags
        self._host = mf.USE_HOST_PTR if env.is_cpu else mf.COPY_HOST_PTR
        self._nbr_host = np.ascontiguousarray(topo.nbr, dtype=np.int32)
        self.nbr = cl.Buffer(env.ctx, mf.READ_ONLY | self._host, hostbuf=self._nbr_host)
        defines = [{"BLOCK": self.block, "PERSP": p} for p in (0, 1)]
        self.k_fill = env.kernel("boundary", "bin_fill", defines[0])
        self.k_rows = [env.kernel("boundary", "rows", d) for d in defines]
        self.k_bands = [env.kernel("boundary", "bands", dict(d, CULL=int(self.cull),
                                                             TILE=self.tile))
                        for d in defines]
        self.k_project = [env.kernel("boundary", "project", d) for d in defines]
        self._static = None      # the boundary's geometry on the device (device projection)
        self._stamp = 0          # views run (the device projection's stamp)
        self._zero_head = np.zeros(BND_OUT_HEAD, np.int64)
        self._out_cleared = None     # the out[] buffer whose head was zeroed once
        # the banded path: bands of rows, a few per compute unit on a CPU
        # device (one row each on a GPU), and each band's fragment scratch
        # (entries, grown to the largest row seen)
        self.n_bands = BANDS_PER_CU * env.compute_units if env.is_cpu else None
        self.scratch = _MIN_SCRATCH
        self._upload = None      # this view's host arrays, alive until its read-back
        self._bufs = {}
        # work-items of rows: on a CPU device a few per compute unit, each
        # taking every G-th row (work-groups of one cost a scheduling step each)
        self.row_items = ROWS_ITEMS_PER_CU * env.compute_units if env.is_cpu else 1 << 30
        self.edge_cap = _pow2(max(_MIN_EDGE_CAP, len(self.geometry.cells)))
        self._table = None       # the edge set: 2 * edge_cap uint64 slots
        self._gen = 0            # the generation of the last view in the set
        self.last = {}

    # ------------------------------------------------------------ buffers
    def _buf(self, name, nbytes):
        """A device buffer of at least ``nbytes`` kept between views (grown by doubling)."""
        buf = self._bufs.get(name)
        if buf is None or buf.size < nbytes:
            old = 0 if buf is None else buf.size
            buf = self.env.cl.Buffer(self.env.ctx, self.env.cl.mem_flags.READ_WRITE,
                                     max(64, nbytes, 2 * old if old else 0))
            self._bufs[name] = buf
        return buf

    def _launch_1d(self, n):
        """(global, local) sizes of a launch over ``n`` items (one work-item
        each on a CPU device in work-groups of one; WG-wide groups on a GPU)."""
        if self.env.is_cpu:
            return (max(1, n),), (1,)
        return (max(WG, (n + WG - 1) // WG * WG),), (WG,)

    def _next_generation(self):
        """The edge set and this view's generation in it: a new set (zeroed)
        when the capacity grew or the generations ran out."""
        cl = self.env.cl
        if self._table is None or self._table.size < 16 * self.edge_cap \
                or self._gen >= BND_GENERATIONS:
            self._table = cl.Buffer(self.env.ctx, cl.mem_flags.READ_WRITE, 16 * self.edge_cap)
            cl.enqueue_fill_buffer(self.env.queue, self._table, np.zeros(1, np.uint64), 0,
                                   16 * self.edge_cap)
            self._gen = 0
        self._gen += 1
        return self._gen

    # ------------------------------------------------------------ one view
    def edges(self, grid) -> Tuple[np.ndarray, np.ndarray, int]:
        """The boundary edges for the pixel rays of ``grid`` (a :class:`PixelGrid`)."""
        nb = len(self.geometry.cells)
        if nb and (self.path == "banded" or (self.path == "auto" and nb <= BANDED_DEVICE_MAX)) \
                and self._banded_fits(nb, grid.width, grid.height):
            out = self._banded(None, None, None, grid)
            if out is not None:
                return out
            # a triangle reaches the near plane: clipped on the host
        pb = nonconvex.project_boundary(self.geometry, grid)
        k = len(pb.cells)
        empty = np.zeros(0, np.int32)
        if k == 0:
            return empty, empty, 0
        cl, q = self.env.cl, self.env.queue
        W, H = grid.width, grid.height
        # the pixel boxes and the per-row counts on the host, from the oracle's boxes
        i0, i1, j0, j1 = nonconvex.pixel_boxes(pb.x, pb.y, W, H)
        nw = np.maximum(i1 - i0 + 1, 0)
        live = np.flatnonzero((nw > 0) & (j1 >= j0))
        if not len(live):
            return empty, empty, 0
        if self.path == "banded" or (self.path == "auto" and len(live) <= BANDED_MAX_TRIANGLES
                                     and self._banded_fits(len(live), W, H)):
            return self._banded(pb, live, (i0, i1, j0, j1), grid)
        j0, j1, nw = j0[live], j1[live], nw[live]
        # rowstart, candstart, cursor, state: differences along the rows (+1
        # where a box starts, -1 after it ends), summed twice
        info = np.zeros(3 * H + 2 + BND_ST_SIZE, np.int64)
        rowstart, candstart = info[:H + 1], info[H + 1:2 * H + 2]
        np.cumsum(np.cumsum(np.bincount(j0, minlength=H + 1)[:H]
                            - np.bincount(j1 + 1, minlength=H + 1)[:H]), out=rowstart[1:])
        dcand = np.bincount(j0, weights=nw, minlength=H + 1) - np.bincount(j1 + 1, weights=nw,
                                                                        minlength=H + 1)
        np.cumsum(np.rint(np.cumsum(dcand[:H])).astype(np.int64), out=candstart[1:])
        nbins = int(rowstart[-1])
        items = min(H, self.row_items)
        slabs = self._slabs(candstart, int(np.diff(candstart).max()), W, H, nbins, items)
        tri = np.concatenate([pb.x, pb.y, pb.z], axis=1)
        cellf = pb.cells.astype(np.uint32) | np.where(pb.facing == 1, 0, 1 << 31).astype(np.uint32)
        mf = cl.mem_flags
        dev = {"tri": cl.Buffer(self.env.ctx, mf.READ_ONLY | self._host, hostbuf=tri),
               "cellf": cl.Buffer(self.env.ctx, mf.READ_ONLY | self._host, hostbuf=cellf),
               "info": cl.Buffer(self.env.ctx, mf.READ_WRITE | self._host, hostbuf=info)}
        bins, span = self._buf("bins", 4 * nbins), self._buf("span", 8 * nbins)
        gs, ls = self._launch_1d((k + self.block - 1) // self.block)
        # 1. reads tri, rowstart; writes bins and span (counting in cursor)
        ev_fill = self._call(self.k_fill, gs, ls, dev["tri"], np.int32(k), np.int32(W),
                             np.int32(H), dev["info"], bins, span)
        gs2, ls2 = self._launch_1d(min(max(b - a for a, b in slabs), items))
        hist = self._buf("hist", 8 * gs2[0] * (W + 1))
        ncand = max(1, max(int(candstart[b] - candstart[a]) for a, b in slabs))
        depth, key = self._buf("depth", 8 * ncand), self._buf("key", 4 * ncand)
        krows = self.k_rows[int(grid.persp)]
        state = np.empty(BND_ST_SIZE, np.int64)
        first = np.empty(min(self.edge_cap, _FIRST_READ), np.uint64)
        while True:
            cap = self.edge_cap
            gen = self._next_generation()
            edges = self._buf("edges", 8 * cap)
            ev_rows = []
            for a, b in slabs:
                # 2. reads tri, cellf, nbr, bins, span, rowstart, candstart; writes
                # the edge set, edges[] and the state words
                ev_rows.append(self._call(
                    krows, gs2, ls2, dev["tri"], dev["cellf"], self.nbr, dev["info"], bins, span,
                    np.int32(W), np.int32(H), np.int32(a), np.int32(b - a),
                    np.int64(candstart[a]), hist, depth, key, self._table,
                    np.uint32(2 * cap - 1), np.uint64(gen), edges, np.int64(cap)))
            # the state words and the first edges in one round trip
            cl.enqueue_copy(q, first, edges, is_blocking=False)
            cl.enqueue_copy(q, state, dev["info"], src_offset=8 * (3 * H + 2))
            if not state[BND_ST_FULL]:
                break
            # the set was full: a larger one, and this view again (the
            # cursors of the per-row words are spent, the starts still hold)
            self.edge_cap = 4 * cap
            first = np.empty(min(self.edge_cap, _FIRST_READ), np.uint64)
            log.debug("boundary pass: edge set of %d full, growing to %d", cap, self.edge_cap)
            cl.enqueue_copy(q, dev["info"], np.zeros(BND_ST_SIZE, np.int64),
                            dst_offset=8 * (3 * H + 2))
        self.last = {"triangles": k, "path": "binned", "cull": False, "culled": 0,
                     "candidates": int(candstart[-1]), "kept_candidates": int(candstart[-1]),
                     "slabs": len(slabs), "bins": nbins, "fill_s": _elapsed(ev_fill),
                     "rows_s": sum(_elapsed(e) for e in ev_rows)}
        return self._read_edges(first, edges, state)

    # ------------------------------------------------------------ banded path
    def _band_rows(self, H):
        """Rows per band and the number of bands of an image H rows high
        (culling: whole tile rows, whose figures a band takes for itself;
        measured at 32 x 32, one row per band cost 4x the plain pass)."""
        n = min(H, self.n_bands or H)
        band = -(-H // n)
        if self.cull:
            band = -(-band // self.tile) * self.tile
        return band, -(-H // band)

    def _tile_words(self, W, H):
        """Doubles of tile figures per band (the cull): 2 per tile of its tile rows."""
        band, _ = self._band_rows(H)
        T = self.tile
        return 2 * -(-W // T) * (-(-band // T) + 1) if self.cull else 1

    def _banded_bytes(self, k, W, H, scratch):
        band, n = self._band_rows(H)
        per_tri = _BAND_BYTES + (_ACT_BYTES if self.cull else 0)
        return n * (per_tri * k + 8 * (W + 1) + _CAND_BYTES * scratch
                    + 8 * self._tile_words(W, H))

    def _banded_fits(self, k, W, H):
        """True when the banded path's buffers for ``k`` triangles fit the budget."""
        return self._banded_bytes(k, W, H, self.scratch) <= self.budget

    def _call(self, kernel, gs, ls, *args):
        """Enqueues ``kernel`` (a :class:`~.device.TypedKernel`, which sets all
        its arguments in one call; all 28 of ``project`` take ~6 us) on the
        pass's queue."""
        return kernel(self.env.queue, gs, ls, *args)

    def _static_buffers(self):
        """The boundary's view-independent arrays on the device (once per mesh)."""
        if self._static is None:
            g, cl = self.geometry, self.env.cl
            mf = cl.mem_flags
            arrays = (np.ascontiguousarray(g.points, np.float64),
                      np.ascontiguousarray(g.corner, np.int32),
                      np.ascontiguousarray(g.normal, np.float64),
                      np.ascontiguousarray(g.bound, np.float64),
                      np.ascontiguousarray(g.cells, np.int32))
            self._static = tuple(cl.Buffer(self.env.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                           hostbuf=a) for a in arrays)
        return self._static

    def _project(self, grid, k, d_tri, d_box, d_cellf, d_out):
        """Enqueues the device projection of the view (kernel ``project``);
        returns its stamp and event."""
        vc = nonconvex.view_constants(grid)
        self._stamp += 1
        gs, ls = self._launch_1d((k + self.block - 1) // self.block)
        f64 = np.float64
        ev = self._call(self.k_project[int(vc.persp)], gs, ls, *self._static_buffers(), np.int32(k),
                   np.int32(vc.width), np.int32(vc.height),
                   *(f64(c) for v in (vc.origin, vc.right, vc.up, vc.forward) for c in v),
                   f64(vc.sx), f64(vc.sy), f64(1e-9 * self.geometry.size), np.int64(self._stamp),
                   d_tri, d_box, d_cellf, d_out)
        return self._stamp, ev

    def _banded(self, pb, live, boxes, grid):
        """The view in one launch of ``bands`` (see kernels/boundary.cl), its
        triangles projected on the device (``pb`` None: kernel ``project``
        first; None returned when a triangle reaches the near plane) or by
        the host (``pb``, ``live``, ``boxes``: the live triangles and the
        oracle's pixel boxes)."""
        cl, q = self.env.cl, self.env.queue
        W, H = grid.width, grid.height
        device = pb is None
        if device:
            k = len(self.geometry.cells)
            d_tri, d_cellf, d_box = (self._buf(n, b * k) for n, b in
                                     (("b_tri", 72), ("b_cellf", 4), ("b_box", 16)))
        else:
            k = len(live)
            i0, i1, j0, j1 = boxes
            box = np.empty((k, 4), np.int32)
            for c, v in enumerate((i0, i1, j0, j1)):
                box[:, c] = v[live]
            tri = np.concatenate([pb.x[live], pb.y[live], pb.z[live]], axis=1)
            cellf = (pb.cells[live].astype(np.uint32)
                     | np.where(pb.facing[live] == 1, 0, 1 << 31).astype(np.uint32))
            self._upload = (tri, cellf, box)          # alive until the blocking read below
            d_tri, d_cellf, d_box = (self._buf(n, a.nbytes) for n, a in
                                     (("b_tri", tri), ("b_cellf", cellf), ("b_box", box)))
            for dst, a in ((d_tri, tri), (d_cellf, cellf), (d_box, box)):
                cl.enqueue_copy(q, dst, a, is_blocking=False)
        band, n_bands = self._band_rows(H)
        gs, ls = self._launch_1d(n_bands)
        tlist, rt, rsp = (self._buf(n, b * gs[0] * k) for n, b in
                          (("b_tlist", 12), ("b_rt", 4), ("b_rsp", 8)))
        hist = self._buf("hist", 8 * gs[0] * (W + 1))
        act = self._buf("b_act", (_ACT_BYTES * k if self.cull else 1) * gs[0])
        tstat = self._buf("b_tstat", 8 * self._tile_words(W, H) * gs[0])
        kbands = self.k_bands[int(grid.persp)]
        while True:
            if self._banded_bytes(k, W, H, self.scratch) > self.budget:
                raise BoundaryBudgetError(
                    f"the exact mode's boundary pass at {W}x{H} needs "
                    f"{self._banded_bytes(k, W, H, self.scratch) / 2 ** 20:.1f} MiB of device "
                    f"memory for rows of {self.scratch:,} candidate pixels, over its budget of "
                    f"{self.budget / 2 ** 20:.1f} MiB: sort for a smaller image, or pass a "
                    "larger budget_bytes to BoundaryPass")
            cap, scratch = self.edge_cap, self.scratch
            gen = self._next_generation()
            out = self._buf("b_out", 8 * (BND_OUT_HEAD + cap))
            if out is not self._out_cleared:      # a new buffer: no stale stamp in its head
                cl.enqueue_copy(q, out, self._zero_head, is_blocking=False)
                self._out_cleared = out
            depth = self._buf("depth", 8 * gs[0] * scratch)
            key = self._buf("key", 4 * gs[0] * scratch)
            if device:
                stamp, ev_project = self._project(grid, k, d_tri, d_box, d_cellf, out)
            else:
                cl.enqueue_copy(q, out, self._zero_head, is_blocking=False)
            # reads tri, cellf, nbr, box; writes the edge set, and the state
            # words and the edges in out[]
            ev = self._call(kbands, gs, ls, d_tri, d_cellf, self.nbr, d_box, np.int32(k),
                            np.int32(W), np.int32(H), np.int32(band), tlist, rt, rsp, hist,
                            depth, key, np.int64(scratch), self._table, np.uint32(2 * cap - 1),
                            np.uint64(gen), out, np.int64(cap), act, tstat)
            # the state words and the first edges in one read
            head = np.empty(BND_OUT_HEAD + min(cap, _FIRST_READ), np.int64)
            cl.enqueue_copy(q, head, out)
            if device and head[BND_ST_CLIP] == stamp:
                return None
            if head[BND_ST_NEED] > scratch:
                self.scratch = _pow2(int(head[BND_ST_NEED]))
                log.debug("boundary pass: band scratch of %d short, growing to %d", scratch,
                          self.scratch)
                continue
            if not head[BND_ST_FULL]:
                break
            self.edge_cap = 4 * cap
            log.debug("boundary pass: edge set of %d full, growing to %d", cap, self.edge_cap)
        self._upload = None
        self.last = _LastView(self.geometry, grid, path="banded", cull=self.cull, tile=self.tile,
                              slabs=1,
                              fill_s=_elapsed(ev_project) if device else 0.0,
                              projected="device" if device else "host", rows_s=_elapsed(ev))
        return self._read_edges(head[BND_OUT_HEAD:].view(np.uint64), out, head, 8 * BND_OUT_HEAD)

    def _read_edges(self, first, edges, state, offset=0):
        """(src, dst, fragments) from the edge set: ``first`` holds its first
        edges (read with the state words), the rest is read here if any
        (from byte ``offset`` of the buffer ``edges``)."""
        n = int(state[BND_ST_EDGES])
        if n <= len(first):
            keys = first[:n].copy()
        else:
            keys = np.empty(n, np.uint64)
            self.env.cl.enqueue_copy(self.env.queue, keys, edges, src_offset=offset)
        keys &= np.uint64((1 << BND_GEN_SHIFT) - 1)
        keys.sort()
        cell_mask = np.uint64((1 << BND_CELL_BITS) - 1)
        return ((keys >> np.uint64(BND_CELL_BITS)).astype(np.int32),
                (keys & cell_mask).astype(np.int32), int(state[BND_ST_FRAGS]))

    # ------------------------------------------------------------ binned path
    def _slabs(self, candstart, row_max, W, H, nbins, items):
        """Row ranges [a, b) whose fragment scratch fits the budget next to
        the row bins and the work-items' pixel starts."""
        per_item = 8 * (W + 1)
        cand_cap = (self.budget - 12 * nbins - items * per_item) // _CAND_BYTES
        if nbins >= 2 ** 31 or row_max > cand_cap:
            need = 12 * nbins + _CAND_BYTES * row_max + items * per_item
            raise BoundaryBudgetError(
                f"the exact mode's boundary pass at {W}x{H} needs {need / 2 ** 20:.1f} MiB of "
                f"device memory for one image row ({row_max:,} candidate pixels), over its "
                f"budget of {self.budget / 2 ** 20:.1f} MiB: sort for a smaller image, or pass "
                "a larger budget_bytes to BoundaryPass")
        slabs, a = [], 0
        while a < H:        # one slab per budget's worth of rows (one on ordinary views)
            b = int(np.searchsorted(candstart, candstart[a] + cand_cap, side="right")) - 1
            b = max(a + 1, min(H, b))
            slabs.append((a, b))
            a = b
        return slabs
