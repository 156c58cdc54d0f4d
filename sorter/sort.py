"""Sorter, SortResult and visibility_order: the per-view driver."""

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import reference
from .errors import NoDeviceError
from .mesh import TetMesh
from .topology import Topology

__all__ = ["Sorter", "SortResult", "visibility_order"]

BACKENDS = ("auto", "opencl", "numpy")
MODES = ("auto", "mpvo", "exact", "mpvonc")


@dataclass
class SortResult:
    """The visibility order of one view.

    Attributes
    ----------
    order : (m,) int32, front-to-back (CONTRACT.md)
    level_starts : (levels + 1,) int64; level k is ``order[level_starts[k]:level_starts[k+1]]``
    released : int, cells released to break visibility cycles (0 when acyclic)
    timings : dict of seconds: orient, successors, bfs, total (and
        boundary: the extra edges of the exact non-convex mode)
    backend : str, "opencl" or "numpy"
    mode : str, "mpvo", "exact" or "mpvonc"
    extra_edges : int, boundary edges added (exact and mpvonc modes)
    """
    order: np.ndarray
    level_starts: np.ndarray
    released: int
    timings: dict = field(default_factory=dict)
    backend: str = ""
    mode: str = "mpvo"
    extra_edges: int = 0

    @property
    def n_levels(self):
        return len(self.level_starts) - 1

    def back_to_front(self):
        """(m,) int32, the reversed order."""
        return self.order[::-1].copy()


class Sorter:
    """View-dependent visibility sort of one :class:`Topology`.

    Parameters
    ----------
    topo : Topology (or a TetMesh, whose topology is then built)
    backend : "auto" | "opencl" | "numpy"
        "auto" uses OpenCL when a device exists and falls back to numpy with
        one warning; "opencl" raises :class:`NoDeviceError` without a device.
    strategy : None | "persistent" | "levels"
        OpenCL search driver: one launch with a worker per compute unit (the
        default on CPU devices) or one launch per level (GPU devices).
    debug : bool
        Check the invariants of every result (a permutation; level
        boundaries increasing; no adjacency constraint violated when no cell
        was released) and raise AssertionError naming the one that failed.
    """

    def __init__(self, topo, backend="auto", strategy=None, debug=False):
        if isinstance(topo, TetMesh):
            topo = Topology(topo)
        if not isinstance(topo, Topology):
            raise TypeError(f"Sorter needs a sorter.Topology, got {type(topo).__name__}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.topo = topo
        self.debug = debug
        self.engine = None
        if backend in ("auto", "opencl"):
            try:
                from .opencl import OpenCLEngine
                self.engine = OpenCLEngine(topo, strategy=strategy)
            except NoDeviceError as exc:
                if backend == "opencl":
                    raise
                warnings.warn(f"no OpenCL device, sorting with numpy (slower): {exc}",
                              RuntimeWarning, stacklevel=2)
        self.backend = "opencl" if self.engine is not None else "numpy"

    @property
    def device_name(self):
        return self.engine.env.name if self.engine else "numpy (host)"

    def _depth_key(self, persp, w):
        tets, pts = self.topo.mesh.tets, self.topo.mesh.local_points

        def key(cells):
            c = pts[tets[cells]].mean(axis=1)
            return np.linalg.norm(c - w, axis=1) if persp else c @ w
        return key

    def sort(self, view_dir=None, eye=None, mode="auto", grid=None):
        """Front-to-back order for an orthographic ``view_dir`` or a perspective ``eye``
        (user coordinates). Returns a :class:`SortResult`.

        mode : "auto" | "mpvo" | "exact" | "mpvonc"
            "mpvo": the adjacency graph alone (exact for convex, connected
            meshes); "exact": plus the boundary edges of
            :func:`sorter.nonconvex.boundary_edges` for the pixel rays of
            ``grid``, exact along every ray of that image; "mpvonc": plus
            the depth-ordered boundary chain (a heuristic); "auto": "exact"
            when the mesh is not convex or not connected, else "mpvo".
        grid : PixelGrid, the image the order must be right for (exact mode);
            default ``PixelGrid.covering(mesh, view, 512, 512)``.
        """
        return self._run(view_dir, eye, keep_stages=False, mode=mode, grid=grid)[0]

    def stages(self, view_dir=None, eye=None, mode="auto", grid=None):
        """The sort with every intermediate array, for stage-by-stage checks:
        a dict with dec (nf,) int8, indeg (m,) int32 (face edges only), succ
        (m,) uint8, and result (a :class:`SortResult`)."""
        res, st = self._run(view_dir, eye, keep_stages=True, mode=mode, grid=grid)
        st["result"] = res
        return st

    def _extra(self, mode, view_dir, eye, grid):
        """Resolve ``mode``; the extra edges as (xstart, xsucc, xindeg) or None."""
        from . import nonconvex
        from .pixels import PixelGrid
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if mode == "auto":
            mode = "mpvo" if self.topo.is_convex else "exact"
        if mode == "mpvo" or (mode == "exact" and self.topo.is_convex):
            return mode, None     # a convex piece: every ray enters once and leaves once
        if mode == "mpvonc":
            src, dst = nonconvex.depth_order_edges(self.topo, view_dir, eye)
        else:
            if grid is None:
                grid = PixelGrid.covering(self.topo.mesh, view_dir, eye)
            src, dst, _ = nonconvex.boundary_edges(self.topo, grid)
        return mode, nonconvex.extra_csr(self.topo.n_cells, src, dst)

    def _run(self, view_dir, eye, keep_stages, mode="auto", grid=None):
        persp, w = reference.view_vector(self.topo.mesh, view_dir, eye)
        key = self._depth_key(persp, w)
        if mode in ("auto", "exact"):
            self.topo.is_convex      # once per mesh (cached): not a per-view cost
        t0 = time.perf_counter()
        st = {}
        mode, extra = self._extra(mode, view_dir, eye, grid)
        times = {"boundary": time.perf_counter() - t0}
        if self.engine is None:
            t = time.perf_counter()
            dec = reference.orient(self.topo, persp, w)
            t1 = time.perf_counter()
            indeg, succ = reference.successors(self.topo.cface, dec)
            t2 = time.perf_counter()
            total_indeg = indeg if extra is None else indeg + extra[2]
            order, starts, released = reference.bfs(
                self.topo.nbr, succ, total_indeg, key, None if extra is None else extra[:2])
            t3 = time.perf_counter()
            times.update(orient=t1 - t, successors=t2 - t1, bfs=t3 - t2)
            if keep_stages:
                st.update(dec=dec, indeg=indeg, succ=succ)
        else:
            e = self.engine
            times["orient"] = e.orient(persp, w)
            if keep_stages:
                st["dec"] = e.read_dec()
            times["successors"] = e.successors(extra)
            if keep_stages:
                st["indeg"], st["succ"] = e.read_successors()
                if extra is not None:
                    st["indeg"] = st["indeg"] - extra[2]
            order, starts, released, times["bfs"] = e.bfs.run(key)
        times["total"] = time.perf_counter() - t0
        res = SortResult(order, starts, released, times, self.backend, mode,
                         0 if extra is None else len(extra[1]))
        if self.debug:
            self._check_invariants(res, view_dir, eye)
        return res, st

    def _check_invariants(self, res, view_dir, eye):
        from .check import check_order, order_positions
        m = self.topo.n_cells
        try:
            order_positions(res.order, m)
        except ValueError as exc:
            raise AssertionError(f"bfs ({self.backend}): {exc}") from None
        ls = res.level_starts
        assert ls[0] == 0 and ls[-1] == m and (np.diff(ls) > 0).all(), \
            f"bfs ({self.backend}): level boundaries {ls[:8].tolist()}... are not increasing to {m}"
        if res.released == 0:
            bad = check_order(self.topo, res.order, view_dir=view_dir, eye=eye)
            assert bad == 0, f"orient/successors ({self.backend}): {bad} constraints violated"


def visibility_order(points, tets, view_dir=None, eye=None, back_to_front=False,
                     backend="auto", mode="auto", grid=None):
    """Visibility order of the cells of a tetrahedral mesh in one call.

    Parameters
    ----------
    points : (n, 3) float; tets : (m, 4) int
    view_dir : (3,) float, orthographic direction the rays travel, or
    eye : (3,) float, perspective eye point (exactly one of the two)
    back_to_front : bool, reverse the order
    backend : "auto" | "opencl" | "numpy"
    mode, grid : see :meth:`Sorter.sort`

    Returns
    -------
    (m,) int32 permutation of the cell indices.
    """
    mesh = TetMesh(points, tets)
    res = Sorter(Topology(mesh), backend=backend).sort(view_dir=view_dir, eye=eye, mode=mode,
                                                       grid=grid)
    return res.back_to_front() if back_to_front else res.order
