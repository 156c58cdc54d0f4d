"""Sorter, SortResult and visibility_order: the per-view driver.

CONTROL FLOW of one view (:meth:`Sorter.sort`), the same for both engines
(the OpenCL kernels or their numpy twin, :mod:`tetsprite.sorter.twin`):

1. the view is validated and recentred (:func:`~tetsprite.sorter.view.local_projection`);
2. non-convex meshes get the extra boundary edges of the exact mode
   (:mod:`tetsprite.sorter.nonconvex`), as an ``ExtraEdges``;
3. ``engine.orient(view)``: one decision per interior face;
4. ``engine.successors(extra)``: in-degree and successor mask per cell;
5. ``engine.search(depth_key)``: Kahn's search, level by level, releasing
   the cell nearest the eye whenever a cycle stops it; it returns the
   seconds of steps 3-5 (the OpenCL engine queues 3 and 4 without waiting,
   and its first read-back of the search is the view's first round trip);
6. with locality renumbering (:mod:`tetsprite.sorter.renumber`), the
   engine's read-back maps the order from the internal cell ids to the
   user's (``engine.set_user_ids``), and the stages are mapped here.
"""

import logging
import time
from dataclasses import dataclass, field
from typing import Optional, Union

import numpy as np
from numpy.typing import ArrayLike

from .errors import NoDeviceError
from .mesh import TetMesh
from .topology import Topology
from .twin import NumpyEngine
from .view import PixelGrid, local_projection

log = logging.getLogger(__name__)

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
    strategy : str, the OpenCL search driver that ran ("owners", "single",
        "persistent" or "levels"; with strategy "auto", the one it chose for
        this view), "" for the numpy engine
    """
    order: np.ndarray
    level_starts: np.ndarray
    released: int
    timings: dict = field(default_factory=dict)
    backend: str = ""
    mode: str = "mpvo"
    extra_edges: int = 0
    strategy: str = ""

    @property
    def n_levels(self) -> int:
        return len(self.level_starts) - 1

    def back_to_front(self) -> np.ndarray:
        """(m,) int32, the reversed order."""
        return self.order[::-1].copy()


class Sorter:
    """View-dependent visibility sort of one :class:`Topology`.

    Parameters
    ----------
    topo : Topology (or a TetMesh, whose topology is then built)
    backend : "auto" | "opencl" | "numpy"
        "auto" uses OpenCL when a device exists and falls back to numpy with
        one logged warning; "opencl" raises :class:`NoDeviceError` without a device.
    strategy : None | "auto" | "owners" | "single" | "persistent" | "levels"
        OpenCL search driver: two workers each owning the in-degrees of
        alternate blocks of cell ids, no atomics (measured fastest on idle
        CPU devices); one work-item running the whole search with plain
        loads and stores; one launch with a worker per compute unit claiming
        chunks with atomics; one launch per level (the default on GPU
        devices); or "auto" (the default on CPU devices): "owners" or
        "single", whichever the last views measured faster, probing the
        other now and then (:mod:`tetsprite.sorter.auto_strategy`; the
        owner search slows down 3-5x while another process holds a core).
        A strategy named here is always the one that runs.  All give the
        same levels; ``SortResult.strategy`` names the driver of each view.
    engine : optional, an engine object to use instead of ``backend``
        (:class:`~tetsprite.sorter.twin.NumpyEngine` or
        :class:`~tetsprite.sorter.opencl.OpenCLEngine` of the same topology).
    debug : bool
        Check the invariants of every result (a permutation; level
        boundaries increasing; no adjacency constraint violated when no cell
        was released) and raise AssertionError naming the one that failed.
    renumber : bool
        Sort on cells renumbered once along a space-filling curve of their
        centroids (:mod:`tetsprite.sorter.renumber`), which puts neighbours
        near each other in memory; orders and stages are still given in the
        user's cell ids.  The topology is built on the renumbered mesh
        (rebuilt when ``topo`` is a Topology).  Off by default: on the 2-CU
        PoCL device it sped the one-worker search up (1.25x at 5M tets) but
        not the owner-partitioned one (what "auto" runs on an idle CPU), and
        it slowed the float64 face decisions (bench/results/sort_throughput.md).
    user_ids : None, or (m,) int, the user's id of each cell of a Topology
        ``topo`` already built on renumbered cells (another Sorter's ``topo``
        and ``user_ids``): sorts on it and answers in those ids.

    Attributes
    ----------
    topo : the Topology the engine sorts (renumbered cells when ``user_ids``
        is set: check orders against a Topology of the user's mesh)
    user_ids : None, or (m,) int32, the user's id of each internal cell
    """

    def __init__(self, topo: Union[Topology, TetMesh], backend: str = "auto",
                 strategy: Optional[str] = None, debug: bool = False, engine=None,
                 renumber: bool = False, user_ids: Optional[ArrayLike] = None) -> None:
        if not isinstance(topo, (Topology, TetMesh)):
            raise TypeError(f"Sorter needs a tetsprite.sorter.Topology, got {type(topo).__name__}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if renumber and (engine is not None or user_ids is not None):
            raise ValueError("Sorter: an engine (or user_ids) comes with its topology's "
                             "numbering; pass renumber=False with engine= or user_ids=")
        self.user_ids = None if user_ids is None else np.asarray(user_ids, dtype=np.int32)
        if self.user_ids is not None and (not isinstance(topo, Topology)
                                          or self.user_ids.shape != (topo.n_cells,)):
            raise ValueError("Sorter: user_ids needs a Topology and one id per cell, "
                             f"got {self.user_ids.shape} for {topo!r}")
        if renumber:
            from .renumber import renumbered_mesh
            mesh, self.user_ids = renumbered_mesh(topo.mesh if isinstance(topo, Topology) else topo)
            topo = Topology(mesh)
        elif isinstance(topo, TetMesh):
            topo = Topology(topo)
        self.topo = topo
        self.debug = debug
        if engine is None:
            engine = self._make_engine(topo, backend, strategy)
        self.engine = engine
        self.backend = "numpy" if isinstance(engine, NumpyEngine) else "opencl"
        if self.user_ids is not None:
            engine.set_user_ids(self.user_ids)    # orders mapped by the search's read-back

    @staticmethod
    def _make_engine(topo, backend, strategy):
        if backend in ("auto", "opencl"):
            try:
                from .opencl import OpenCLEngine
                return OpenCLEngine(topo, strategy=strategy)
            except NoDeviceError as exc:
                if backend == "opencl":
                    raise
                log.warning("no OpenCL device, sorting with numpy (slower): %s", exc)
        return NumpyEngine(topo)

    @property
    def device_name(self):
        return self.engine.name

    def _depth_key(self, view):
        tets, pts = self.topo.mesh.tets, self.topo.mesh.local_points

        def key(cells):
            # the centroids, summed corner by corner: the values of
            # mean(axis=1) (a sum in that order, then a division by 4, exact
            # as a product by 0.25) in under half its time
            p = np.take(pts, tets[cells], axis=0)
            return view.depth((p[:, 0] + p[:, 1] + p[:, 2] + p[:, 3]) * 0.25)
        key.user_ids = self.user_ids     # ties of a release: the smallest user id
        return key

    def sort(self, view_dir: Optional[ArrayLike] = None, eye: Optional[ArrayLike] = None,
             mode: str = "auto", grid: Optional[PixelGrid] = None) -> "SortResult":
        """Front-to-back order for an orthographic ``view_dir`` or a perspective ``eye``
        (user coordinates). Returns a :class:`SortResult`.

        mode : "auto" | "mpvo" | "exact" | "mpvonc"
            "mpvo": the adjacency graph alone (exact for convex, connected
            meshes); "exact": plus the boundary edges of
            :func:`tetsprite.sorter.nonconvex.boundary_edges` for the pixel
            rays of ``grid``, exact along every ray of that image; "mpvonc":
            plus the depth-ordered boundary chain (a heuristic); "auto":
            "exact" when the mesh is not convex or not connected, else "mpvo".
        grid : PixelGrid, the image the order must be right for (exact mode);
            default ``PixelGrid.covering(mesh, view, 512, 512)``.
        """
        return self._run(view_dir, eye, keep_stages=False, mode=mode, grid=grid)[0]

    def stages(self, view_dir: Optional[ArrayLike] = None, eye: Optional[ArrayLike] = None,
               mode: str = "auto", grid: Optional[PixelGrid] = None) -> dict:
        """The sort with every intermediate array, for stage-by-stage checks:
        a dict with dec (nf,) int8 (over the faces of ``self.topo``), indeg
        (m,) int32 (face edges only) and succ (m,) uint8 (in the user's cell
        ids), and result (a :class:`SortResult`)."""
        res, st = self._run(view_dir, eye, keep_stages=True, mode=mode, grid=grid)
        st["result"] = res
        return st

    def _extra(self, mode, view_dir, eye, grid):
        """Resolve ``mode``; the extra edges (an ExtraEdges) or None."""
        from . import nonconvex
        from .view import PixelGrid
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
            src, dst, _ = self.engine.boundary_edges(grid)
        return mode, nonconvex.extra_edges(self.topo.n_cells, src, dst)

    def _run(self, view_dir, eye, keep_stages, mode="auto", grid=None):
        view = local_projection(self.topo.mesh, view_dir, eye)
        if mode in ("auto", "exact"):
            self.topo.is_convex      # once per mesh (cached): not a per-view cost
        e = self.engine
        t0 = time.perf_counter()
        st = {}
        mode, extra = self._extra(mode, view_dir, eye, grid)
        times = {"boundary": time.perf_counter() - t0}
        e.orient(view)
        if keep_stages:
            st["dec"] = e.read_decisions()
        e.successors(extra)
        if keep_stages:
            st["indeg"], st["succ"] = e.read_cells()
            if extra is not None:
                st["indeg"] = st["indeg"] - extra.indeg
        order, starts, released, stage_s = e.search(self._depth_key(view))
        times.update(stage_s)
        res = SortResult(order, starts, released, times, self.backend, mode,
                         0 if extra is None else len(extra.succ),
                         getattr(e, "last_strategy", None) or "")
        if self.debug:
            self._check_invariants(res, view_dir, eye)
        if self.user_ids is not None:
            for k in ("indeg", "succ"):
                if k in st:
                    st[k] = _to_user(st[k], self.user_ids)
        times["total"] = time.perf_counter() - t0
        return res, st

    def _check_invariants(self, res, view_dir, eye):
        from .check import check_order, order_positions
        m = self.topo.n_cells
        order = res.order
        try:
            order_positions(order, m)
            if self.user_ids is not None:       # back to the cells of self.topo
                inv = np.empty(m, dtype=np.int64)
                inv[self.user_ids] = np.arange(m)
                order = inv[order]
        except ValueError as exc:
            raise AssertionError(f"bfs ({self.backend}): {exc}") from None
        ls = res.level_starts
        assert ls[0] == 0 and ls[-1] == m and (np.diff(ls) > 0).all(), \
            f"bfs ({self.backend}): level boundaries {ls[:8].tolist()}... are not increasing to {m}"
        if res.released == 0:
            bad = check_order(self.topo, order, view_dir=view_dir, eye=eye)
            assert bad == 0, f"orient/successors ({self.backend}): {bad} constraints violated"


def _to_user(values, user_ids):
    """Per-cell ``values`` (m,) in the internal numbering -> the user's."""
    out = np.empty_like(values)
    out[user_ids] = values
    return out


def visibility_order(points: ArrayLike, tets: ArrayLike, view_dir: Optional[ArrayLike] = None,
                     eye: Optional[ArrayLike] = None, back_to_front: bool = False,
                     backend: str = "auto", mode: str = "auto",
                     grid: Optional[PixelGrid] = None) -> np.ndarray:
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
    res = Sorter(mesh, backend=backend).sort(view_dir=view_dir, eye=eye, mode=mode,
                                                       grid=grid)
    return res.back_to_front() if back_to_front else res.order
