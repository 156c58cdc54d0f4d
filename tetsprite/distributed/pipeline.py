"""Sort-last rendering of one mesh by P MPI ranks, exact at the piece boundaries.

Stages (``RankStats.timings`` keys, seconds)::

    read        rank 0: the mesh file (or the TetMesh given), field, transfer
                function and camera
    partition   rank 0: the k-d tree's planes (sorter.partition)
    clip        rank 0: cells cut by the planes, clipped exactly (sorter.clip)
    scatter     rank 0 sends piece i to rank i (pickled numpy arrays)
    setup       per rank: GL context, upload, pre-integration table; under
                integration "auto" each rank chooses on its own cells, then
                the ranks agree on one integration (one image, one
                integration: :func:`_agreed_integration`)
    topology    per rank: faces and neighbours of its piece
    sort        per rank: exact visibility order of its piece (MPVO on a
                convex piece, the exact mode on a non-convex one: "auto")
    render      per rank: its piece into a full-viewport premultiplied RGBA
                float image (tetsprite.renderer.draw.Renderer)
    composite   front-to-back "over" in the tree's visibility order (binary
                swap for a power-of-two P, direct send otherwise) and the
                gather of the strips on rank 0

Memory: rank 0 holds the whole mesh and all P pieces until the scatter
(about twice the mesh, plus the clipped cells); every other rank holds one
piece, about ``1/P`` of the mesh, and one viewport image (16 B per pixel)
plus the strips it receives while compositing.
"""

import contextlib
import resource
import time
from dataclasses import dataclass, field as dc_field
from typing import Dict, List, Optional

import numpy as np

from .composite import composite as composite_images
from .faults import agree, idle_barrier

__all__ = ["RankStats", "DistributedResult", "render"]


@dataclass
class RankStats:
    """What one rank did: ``rank``, ``size``, ``n_cells`` (its piece after
    clipping), ``timings`` (seconds per stage), ``bytes_sent`` (compositing and
    gather), ``peak_rss`` (bytes, the process's peak resident memory),
    ``integration`` ("table" or "pieces", the same on every rank with cells;
    "" without cells)."""

    rank: int
    size: int
    n_cells: int = 0
    timings: Dict[str, float] = dc_field(default_factory=dict)
    bytes_sent: int = 0
    peak_rss: int = 0
    integration: str = ""

    def line(self) -> str:
        """The one-line report: ``rank R/P: C cells, <stage> <ms> ms, ...``."""
        t = ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in self.timings.items())
        how = f", integration {self.integration}" if self.integration else ""
        return (f"rank {self.rank}/{self.size}: {self.n_cells:,} cells, {t}, "
                f"{self.bytes_sent / 1e6:.2f} MB sent, peak RSS {self.peak_rss / 2**20:.0f} MiB"
                f"{how}")


@dataclass
class DistributedResult:
    """``image``: (h, w, 4) float32 premultiplied RGBA on rank 0, None on the
    others; ``stats``: this rank's :class:`RankStats`; ``all_stats``: every
    rank's (rank 0 only); ``order``: the ranks front to back; ``method``:
    the compositing used; ``bytes_per_pixel``: bytes all ranks sent while
    compositing, per pixel of the viewport (rank 0 only); ``n_cut``: cells
    the planes split; ``n_cells_input``: cells of the input mesh."""

    image: Optional[np.ndarray]
    stats: RankStats
    all_stats: Optional[List[RankStats]]
    order: List[int]
    method: str
    bytes_per_pixel: Optional[float]
    n_cut: int
    n_cells_input: int


def _peak_rss() -> int:
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def _default_tf(values, mesh):
    from ..renderer.transfer import TransferFunction
    lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        hi = lo + 1.0
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
    return TransferFunction.from_colormap("viridis", field_range=(lo, hi), tau_max=10.0 / diag)


def _prepare(mesh_or_path, field, tf, camera):
    """Rank 0: (mesh, values, tf, camera) from what the caller gave."""
    from ..sorter import Camera, TetMesh, read_mesh
    mesh = mesh_or_path if isinstance(mesh_or_path, TetMesh) else \
        read_mesh(str(mesh_or_path), drop_degenerate=True)
    if field is None:
        if not mesh.fields:
            raise ValueError("the mesh has no point field; pass field= (a name or (n,) values)")
        field = sorted(mesh.fields)[0]
    values = mesh.field(field) if isinstance(field, str) else np.asarray(field, dtype=np.float64)
    if values.shape != (mesh.n_points,):
        raise ValueError(f"field values must have shape ({mesh.n_points},), got {values.shape}")
    tf = tf if tf is not None else _default_tf(values, mesh)
    camera = camera if camera is not None else Camera.default(mesh)
    return mesh, values, tf, camera


def _setup_piece(piece, tf, size, options, stats, stack):
    """This rank's renderer and scene of its piece, ``(Renderer, Scene)``
    (the renderer closed by ``stack``), or None for an empty piece; fills
    ``stats.n_cells`` and ``setup`` (the GL context, the upload, the table
    and, under ``integration="auto"``, its probe on this piece's cells)."""
    from ..renderer.draw import Renderer
    from ..sorter import TetMesh
    w, h = size
    points, tets, values = piece
    stats.n_cells = len(tets)
    if len(tets) == 0:
        stats.timings.update(setup=0.0)
        return None
    t0 = time.perf_counter()
    mesh = TetMesh(points, tets, {"f": values}, rel_volume_tol=1e-20)
    r = stack.enter_context(Renderer(w, h, **(options or {})))
    scene = r.scene(mesh, field="f", tf=tf)
    stats.timings["setup"] = time.perf_counter() - t0
    return r, scene


def _agreed_integration(comm, made):
    """The integration every rank draws with (collective; under "auto" each
    rank chooses on its own cells, and the image must not join parts
    integrated two ways): the pieces when any rank's scene needs them (its
    table off or too large, or the pieces asked for), or when every rank
    took them for speed; else the table (a rank that took the pieces only
    for speed draws with the table, as fast for it, rather than slow the
    others down).  Ranks without cells have no say.  None when no rank has
    cells."""
    def said(scene):
        why = (scene.integration_choice or {}).get("reason")
        return scene.integration, why
    choices = [c for c in comm.allgather(None if made is None else said(made[1])) if c is not None]
    if not choices:
        return None
    if any(how == "pieces" and why != "speed" for how, why in choices):
        return "pieces"
    return "pieces" if all(how == "pieces" for how, _ in choices) else "table"


def _draw_piece(made, tf, integration, camera, size, backend, mode, repeats, stats):
    """This rank's image of its piece ((h, w, 4) float32) with ``integration``
    (:func:`_agreed_integration`); fills ``stats``.

    ``topology``: the piece's faces and the sort engine (kernels built on
    first use); ``sort`` and ``render``: the view's sort and draw +
    read-back, the median over ``repeats - 1`` warm repeats when
    ``repeats > 1``.  A scene that must change its integration to the
    agreed one does so first (its time added to ``setup``)."""
    w, h = size
    if made is None:
        stats.timings.update(topology=0.0, sort=0.0, render=0.0)
        return np.zeros((h, w, 4), dtype=np.float32)
    r, scene = made
    if integration is not None and scene.integration != integration:
        t0 = time.perf_counter()
        scene.set_tf(tf, integration=integration)
        stats.timings["setup"] += time.perf_counter() - t0
    stats.integration = scene.integration
    sorts, draws = [], []
    for k in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        order = scene.sort(camera, backend=backend, mode=mode)
        sorts.append(time.perf_counter() - t0)
        if k == 0:
            topo = scene.timings.get("topology", 0.0)
            sorts[0] -= topo
        frame = r.render(scene, camera, order=order)
        draws.append(frame.timings["total"])
    warm = slice(1, None) if len(sorts) > 1 else slice(None)
    stats.timings["topology"] = topo
    stats.timings["sort"] = float(np.median(sorts[warm]))
    stats.timings["render"] = float(np.median(draws[warm]))
    return frame.image


def render(comm, mesh_or_path=None, field=None, tf=None, camera=None, size=(512, 512),
           backend: str = "auto", mode: str = "auto", method: str = "auto",
           renderer_options: Optional[dict] = None, repeats: int = 1) -> DistributedResult:
    """Render a mesh with all ranks of ``comm`` (collective: every rank calls it).

    Parameters (read on rank 0 only; other ranks may pass None)
    ----------
    mesh_or_path : TetMesh or path of a mesh file
    field : point field name, or (n,) float values; default: the first field
    tf : TransferFunction; default: viridis over the field's range
    camera : tetsprite Camera (user coordinates); default: CONTRACT.md's view
    size : (width, height), the same on every rank
    backend, mode : the per-piece sort (``Scene.sort``); method : compositing
        ("auto", "binary-swap", "direct-send"); renderer_options : keyword
        arguments of every rank's :class:`~tetsprite.renderer.draw.Renderer`
    repeats : sort, render and composite the view this many times and report
        the median of the warm repeats (benchmarks); the image is the last

    Returns a :class:`DistributedResult` on every rank (the image on rank 0).
    A failure on any rank raises :class:`~tetsprite.distributed.faults.RankFailedError`
    on every rank.
    """
    from ..renderer.transfer import TransferFunction
    from ..sorter.partition import kd_partition
    if method not in ("auto", "binary-swap", "direct-send"):
        raise ValueError(f"method must be 'auto', 'binary-swap' or 'direct-send', got {method!r}")
    rank, p = comm.rank, comm.size
    w, h = int(size[0]), int(size[1])
    stats = RankStats(rank, p)
    t = stats.timings

    # rank 0: read and partition
    t0 = time.perf_counter()
    prep = agree(comm, "read", lambda: _prepare(mesh_or_path, field, tf, camera) if rank == 0 else None)
    t_read = time.perf_counter() - t0
    part = agree(comm, "partition", lambda: kd_partition(prep[0].points, prep[0].tets, p,
                                                         {"f": prep[1]}) if rank == 0 else None)
    if rank != 0:
        t["wait"] = time.perf_counter() - t0       # for rank 0's read, partition and clip
        head, pieces = None, None
    else:
        t["read"] = t_read
        t["partition"] = part.timings["partition"]
        t["clip"] = part.timings["clip"]
        head = (prep[2].to_json(), prep[3], part.nodes, part.n_cut, prep[0].n_cells)
        pieces = [(lf.points, lf.tets, lf.fields["f"]) for lf in part.leaves]
        del part
    t0 = time.perf_counter()
    tf_json, cam, nodes, n_cut, n_input = comm.bcast(head, root=0)
    piece = comm.scatter(pieces, root=0)
    del pieces
    t["scatter"] = time.perf_counter() - t0
    from ..sorter.partition import Partition
    order = Partition(nodes=nodes, leaves=[None] * p).order_for(cam)

    tf = TransferFunction.from_json(tf_json)
    with contextlib.ExitStack() as stack:
        made = agree(comm, "render", _setup_piece, piece, tf, (w, h), renderer_options, stats,
                     stack)
        del piece
        integration = _agreed_integration(comm, made)
        image = agree(comm, "render", _draw_piece, made, tf, integration, cam, (w, h), backend,
                      mode, repeats, stats)
        del made

    times = []
    for _ in range(max(1, int(repeats))):
        idle_barrier(comm)
        t0 = time.perf_counter()
        final, sent, used = composite_images(comm, image, order, method)
        times.append(time.perf_counter() - t0)
    t["composite"] = float(np.median(times[1:] if len(times) > 1 else times))
    stats.bytes_sent = sent
    stats.peak_rss = _peak_rss()
    all_stats = comm.gather(stats, root=0)
    bpp = sum(s.bytes_sent for s in all_stats) / (w * h) if rank == 0 else None
    return DistributedResult(final, stats, all_stats, order, used, bpp, n_cut, n_input)
