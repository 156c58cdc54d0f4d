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


@dataclass
class SortResult:
    """The visibility order of one view.

    Attributes
    ----------
    order : (m,) int32, front-to-back (CONTRACT.md)
    level_starts : (levels + 1,) int64; level k is ``order[level_starts[k]:level_starts[k+1]]``
    released : int, cells released to break visibility cycles (0 when acyclic)
    timings : dict of seconds: orient, successors, bfs, total
    backend : str, "opencl" or "numpy"
    """
    order: np.ndarray
    level_starts: np.ndarray
    released: int
    timings: dict = field(default_factory=dict)
    backend: str = ""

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

    def sort(self, view_dir=None, eye=None):
        """Front-to-back order for an orthographic ``view_dir`` or a perspective ``eye``
        (user coordinates). Returns a :class:`SortResult`."""
        return self._run(view_dir, eye, keep_stages=False)[0]

    def stages(self, view_dir=None, eye=None):
        """The sort with every intermediate array, for stage-by-stage checks:
        a dict with dec (nf,) int8, indeg (m,) int32, succ (m,) uint8, and
        result (a :class:`SortResult`)."""
        res, st = self._run(view_dir, eye, keep_stages=True)
        st["result"] = res
        return st

    def _run(self, view_dir, eye, keep_stages):
        persp, w = reference.view_vector(self.topo.mesh, view_dir, eye)
        key = self._depth_key(persp, w)
        t0 = time.perf_counter()
        st = {}
        if self.engine is None:
            t = time.perf_counter()
            dec = reference.orient(self.topo, persp, w)
            t1 = time.perf_counter()
            indeg, succ = reference.successors(self.topo.cface, dec)
            t2 = time.perf_counter()
            order, starts, released = reference.bfs(self.topo.nbr, succ, indeg, key)
            t3 = time.perf_counter()
            times = {"orient": t1 - t, "successors": t2 - t1, "bfs": t3 - t2}
            if keep_stages:
                st.update(dec=dec, indeg=indeg, succ=succ)
        else:
            e = self.engine
            times = {"orient": e.orient(persp, w)}
            if keep_stages:
                st["dec"] = e.read_dec()
            times["successors"] = e.successors()
            if keep_stages:
                st["indeg"], st["succ"] = e.read_successors()
            order, starts, released, times["bfs"] = e.bfs.run(key)
        times["total"] = time.perf_counter() - t0
        res = SortResult(order, starts, released, times, self.backend)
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
                     backend="auto"):
    """Visibility order of the cells of a tetrahedral mesh in one call.

    Parameters
    ----------
    points : (n, 3) float; tets : (m, 4) int
    view_dir : (3,) float, orthographic direction the rays travel, or
    eye : (3,) float, perspective eye point (exactly one of the two)
    back_to_front : bool, reverse the order
    backend : "auto" | "opencl" | "numpy"

    Returns
    -------
    (m,) int32 permutation of the cell indices.
    """
    mesh = TetMesh(points, tets)
    res = Sorter(Topology(mesh), backend=backend).sort(view_dir=view_dir, eye=eye)
    return res.back_to_front() if back_to_front else res.order
