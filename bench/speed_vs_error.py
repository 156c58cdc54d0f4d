"""Speed against error: frame time vs. image error against the exact reference.

For each scene (mesh, field, a transfer function with a narrow opaque band --
the case where the pre-integration table's resolution matters -- a camera and
an image size) this computes the exact image of CONTRACT.md once with
``renderer.render_reference`` (cached on disk under ``bench/cache/``, keyed
by a hash of the scene, the mesh's arrays, the camera, the size, ``tf.key()``
and the reference code), then renders the scene in a set of configurations
and measures, for each one,

* the frame time: sort + render (cull, upload, draw with GL finished,
  read-back), each the median of ``--frames`` runs (more when they are
  short) after one warm-up run; the sort is timed per sort method, the
  render per configuration, and the frame time is their sum.  All
  configurations of a scene stay alive together and are timed in
  interleaved rounds, each in its own shuffled order, so that load from
  elsewhere on a shared machine, and what one configuration leaves behind
  for the next, fall alike on all of them;
* the error of the image against the reference: ``renderer.image_error``,
  RMSE and maximum over all pixels and the four channels, in 1/255.

Configurations vary one axis at a time around the default (planes fragment,
RGBA32F, a 128 x 128 x 64 table with the automatic length and scalar axes, the exact sort,
point sprites), plus a few combinations: table resolution x length axis,
framebuffer format, fragment algorithm, sort (exact, plain MPVO, VTK's
centroid depth sort, none), point sprites vs. geometry-shader quads.  VTK's
unstructured-grid volume mappers run as peers on the same scene and camera
(``bench/vtk_peer.py``), each in a child process, skipped when a frame
exceeds ``--peer-cap`` seconds.

Writes bench/results/speed_vs_error.{json,md,png}.  Numbers are this
machine's (Mesa llvmpipe when there is no GPU); the report names the GL
renderer and the CPU count.
"""

import argparse
import json
import logging
import math
import os
import platform
import statistics
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np

from .. import sorter
from ..renderer.image import image_error
from ..sorter.view.vectors import dot3
from . import report as bench_report
from . import round_order
from .speed_vs_error_common import (
    CACHE,
    MAX_FRAMES,
    MIN_TIMED_S,
    PEERS,
    QUICK_TIMED_S,
    RESULTS,
    SCENES,
    SORTS,
    TILE_ROWS,
)
from .speed_vs_error_front import default_twins, pareto_front
from .speed_vs_error_stats import compare_to_default, dominating, pool_same_code
from .speed_vs_error_peers import _peer_module, _peer_worker, run_peer
from .speed_vs_error_reference import (
    cached_reference,
    reference_key,
    tiled_reference,
)
from .speed_vs_error_report import markdown, merge_reports, plot, readme_block, write_md  # noqa: F401
from .speed_vs_error_scenes import BenchScene, SceneUnavailable, band_tf, build_scene  # noqa: F401

__all__ = ["SCENES", "Config", "BenchScene", "build_scene", "configurations", "reference_key",
           "cached_reference", "tiled_reference", "measure_sorts", "measure_configs",
           "pareto_front", "default_twins", "run", "main"]

log = logging.getLogger("tetsprite.bench.speed_vs_error")

# ---------------------------------------------------------------------- configurations
@dataclass(frozen=True)
class Config:
    """One renderer configuration (defaults: what ships)."""
    name: str = "default"
    axis: str = "default"
    framebuffer: str = "rgba32f"
    fragment: str = "planes"
    table_res: tuple = (128, 64)
    length_axis: str = "auto"
    table_axis: str = "auto"
    sort: str = "exact"
    primitive: str = "sprites"       # "sprites" or "quads" (every cell through the geometry shader)
    footprint: str = "auto"          # Renderer(footprint=...): "auto", "hull" or "sprite"
    hull_majority: bool = True       # Renderer.hull_majority (footprint "auto" only)
    integration: str = "auto"        # Renderer(integration=...): "auto", "table" or "pieces"
    field_offsets: bool = True       # Renderer.field_offsets (False: the field as it is in float32)

    def renderer_kwargs(self):
        return {"framebuffer": self.framebuffer, "fragment": self.fragment,
                "table_res": tuple(self.table_res), "length_axis": self.length_axis,
                "table_axis": self.table_axis, "footprint": self.footprint,
                "integration": self.integration}

    def options(self):
        d = asdict(self)
        d["table_res"] = list(self.table_res)
        return d


DEFAULT = Config()


def configurations(quick=False):
    """The configurations measured: the default, one axis at a time, a few combinations.
    Rows that ask for another table (its resolution, scalar or length axis)
    draw with that table (``integration="table"``): they measure the table,
    which the default's "auto" integration could otherwise replace."""
    d = DEFAULT
    t = replace(d, integration="table")
    out = [d]
    for res in ((32, 128) if quick else (32, 64, 128, 256)):
        for axis in ("log", "linear"):
            if (res, res // 2) == d.table_res and axis == d.length_axis:
                continue
            out.append(replace(t, name=f"table {res}x{res}x{res // 2} {axis}", axis="table",
                               table_res=(res, res // 2), length_axis=axis))
    # The table's scalar axis: knots on the control points, even over the
    # support, even over the field's range, also at 256 texels.
    out.append(replace(t, name="pieces axis", axis="table axis", table_axis="pieces"))
    out.append(replace(t, name="support axis", axis="table axis", table_axis="support"))
    out.append(replace(t, name="uniform axis (previous default)", axis="table axis",
                       table_axis="uniform"))
    out.append(replace(t, name="uniform axis 256x256x128", axis="table axis",
                       table_axis="uniform", table_res=(256, 128)))
    for fb in ("rgba16f", "rgba8"):
        out.append(replace(d, name=fb, axis="framebuffer", framebuffer=fb))
    out.append(replace(d, name="paper fragment", axis="fragment", fragment="paper"))
    for s in SORTS[1:]:
        out.append(replace(d, name=f"{s} sort", axis="sort", sort=s))
    out.append(replace(d, name="quads", axis="primitive", primitive="quads"))
    # What a cell that fits a sprite rasterises: the bounding square (the
    # paper's), the projection's hull, or the default's choice by size without
    # the rule that gives every cell the hull when large cells dominate.
    out.append(replace(d, name="sprite footprint", axis="footprint", footprint="sprite"))
    out.append(replace(d, name="hull footprint", axis="footprint", footprint="hull"))
    out.append(replace(d, name="auto footprint, no hull majority", axis="footprint",
                       hull_majority=False))
    # No table: the fragment stage integrates the linear pieces of the
    # transfer function that each segment crosses; or the table whatever
    # its error (the default's "auto" takes one of the two per scene).
    out.append(replace(d, name="per-fragment pieces", axis="integration", integration="pieces"))
    out.append(replace(d, name="table integration", axis="integration", integration="table"))
    # The field in float32 as it is, without the offset (the behaviour before).
    out.append(replace(d, name="no field offset (previous behaviour)", axis="field offset",
                       field_offsets=False))
    # Combinations along the front: the cheaper sort with a finer table, a
    # half-float framebuffer and the paper's fragment stage.
    out.append(replace(d, name="mpvo + rgba16f", axis="combo", sort="mpvo", framebuffer="rgba16f"))
    out.append(replace(d, name="mpvo + rgba16f + paper", axis="combo", sort="mpvo",
                       framebuffer="rgba16f", fragment="paper"))
    out.append(replace(t, name="lean: table 64 + mpvo + rgba16f", axis="combo", sort="mpvo",
                       framebuffer="rgba16f", table_res=(64, 32)))
    out.append(replace(t, name="fine: table 256 + mpvo", axis="combo", table_res=(256, 128),
                       sort="mpvo"))
    out.append(replace(t, name="fine + rgba16f + paper", axis="combo", table_res=(256, 128),
                       sort="mpvo", framebuffer="rgba16f", fragment="paper"))
    return out


# ---------------------------------------------------------------------- measuring
def centroid_order(centroids, view_dir):
    """VTK's cell-centre depth sort (vtkCellCenterDepthSort): front to back by the
    centroids' depth along the view direction (for perspective views too)."""
    # elementwise, not a BLAS product: the BLAS thread would spin on through
    # the sorts and frames timed next
    depth = dot3(centroids, view_dir)
    return np.argsort(depth, kind="stable").astype(np.int32)


# Short measurements are repeated until they add up to MIN_TIMED_S seconds (at
# most MAX_FRAMES runs): a median of 3 runs of a 5 ms frame is mostly noise.


def _repeats(frames, first_s, min_s=MIN_TIMED_S):
    """Timed runs after a warm-up run that took ``first_s`` seconds: at least
    ``frames``, more (at most MAX_FRAMES) until they add up to ``min_s``."""
    want = max(1, int(frames))
    if first_s > 0 and min_s > 0:
        want = max(want, min(MAX_FRAMES, int(math.ceil(min_s / first_s))))
    return want


def measure_sorts(scene, frames, sorts=SORTS, backend="auto", min_s=MIN_TIMED_S):
    """Order and median seconds of each sort method for ``scene``'s view,
    timed in interleaved rounds after one warm-up call each:
    {method: {"order", "seconds", "min_s", "runs", "samples", ...}} (``samples``:
    every timed run, run ``k`` of each method in round ``k``), plus
    ``"_topology_s"``, ``"_device"``, ``"_convex"`` and ``"_pooled"`` (the
    methods timed as one: on a convex mesh the exact and the MPVO sort, which
    run the same code, get each round's mean of their two runs)."""
    out, calls = {}, {}
    out["_pooled"] = []
    if any(s in ("exact", "mpvo") for s in sorts):
        t0 = time.perf_counter()
        topo = sorter.Topology(scene.mesh)
        srt = sorter.Sorter(topo, backend=backend)
        out["_topology_s"] = time.perf_counter() - t0
        out["_device"] = srt.device_name
        out["_convex"] = bool(topo.is_convex)
        grid = sorter.PixelGrid.from_camera(scene.cam, scene.width, scene.height)
    for s in sorts:
        if s in ("exact", "mpvo"):
            calls[s] = (lambda mode: lambda: srt.sort(**scene.cam.sort_args(), mode=mode,
                                                       grid=grid))(s)
        elif s == "centroid":
            mesh = scene.mesh
            cents = mesh.local_points[mesh.tets].mean(axis=1)   # once per mesh, as VTK caches them
            calls[s] = lambda: centroid_order(cents, scene.cam.view_dir)
        elif s == "none":
            out[s] = {"order": np.arange(scene.mesh.n_cells, dtype=np.int32), "seconds": 0.0,
                      "min_s": 0.0, "runs": 0}
        else:
            raise ValueError(f"unknown sort {s!r}")
    names = list(calls)
    last, first = {}, []
    for n in names:
        t0 = time.perf_counter()
        last[n] = calls[n]()
        first.append(time.perf_counter() - t0)
    samples = {n: [] for n in names}
    for k in range(_repeats(frames, statistics.median(first) if first else 0.0, min_s)):
        for i in round_order(len(names), k):
            n = names[i]
            t0 = time.perf_counter()
            last[n] = calls[n]()
            samples[n].append(time.perf_counter() - t0)
    if out.get("_convex"):
        # On a convex mesh the exact sort runs the MPVO sort's code and nothing
        # else: one quantity measured twice, so both get the rounds' means.
        pooled = pool_same_code(samples, {n: _levels_of(last[n]) for n in names},
                                ("exact", "mpvo"))
        if pooled is not None:
            for n in ("exact", "mpvo"):
                samples[n] = list(pooled)
            out["_pooled"] = ["exact", "mpvo"]
    for n in names:
        res = last[n]
        row = {"seconds": statistics.median(samples[n]), "min_s": min(samples[n]),
               "runs": len(samples[n]), "samples": [round(t, 7) for t in samples[n]]}
        row["order"] = _order_of(res)
        if not isinstance(res, np.ndarray):
            row.update(released=int(res.released), extra_edges=int(res.extra_edges))
        out[n] = row
    return out


def _order_of(result):
    """The order (int32 array) of a sort call's result."""
    return result if isinstance(result, np.ndarray) else np.asarray(result.order, np.int32)


def _levels_of(result):
    """What a sort call's result guarantees, as one int64 array: its level
    starts, then its cells sorted within each level (the search drivers of
    ``Sorter`` may order the cells of a level differently; a plain order is
    taken as is)."""
    if isinstance(result, np.ndarray):
        return result.astype(np.int64)
    order = np.asarray(result.order, np.int64)
    starts = np.asarray(result.level_starts, np.int64)
    level = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    return np.concatenate([starts, order[np.lexsort((order, level))]])


def measure_configs(scene, configs, orders, frames, ref=None, min_s=MIN_TIMED_S):
    """Render ``scene`` in every configuration: one renderer per configuration,
    all alive together, one warm-up frame each, then interleaved rounds (each
    configuration once per round, the order rotated) so that the machine's
    load falls alike on all of them.  ``orders`` maps a sort method to its order.

    Returns a list of (row dict, last image): median and min render seconds
    (Frame.timings["total"]: cull, upload, draw finished, read-back), draw
    seconds, one-off setup and table seconds, counts, the error against ``ref``.
    """
    from ..renderer.draw import Renderer
    live = []
    try:
        for cfg in configs:
            t0 = time.perf_counter()
            r = Renderer(scene.width, scene.height, **cfg.renderer_kwargs())
            live.append([cfg, r, None, None, [], []])
            if cfg.primitive == "quads":
                r.max_point_size = 0.0      # every cell through the geometry-shader quad path
            r.hull_majority = cfg.hull_majority
            r.field_offsets = cfg.field_offsets
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                live[-1][2] = r.scene(scene.mesh, field=scene.field, tf=scene.tf)
            live[-1].append(time.perf_counter() - t0)
            live[-1].append(sorted({str(w.message) for w in caught}))
        first = []
        for item in live:
            cfg, r, sc = item[:3]
            item[3] = r.render(sc, scene.cam, order=orders[cfg.sort])
            first.append(item[3].timings["total"])
        # as many rounds as the median configuration's frame needs
        rounds = _repeats(frames, statistics.median(first), min_s)
        log.info("%s: %d configurations, %d rounds after a warm-up round of %.1f s", scene.name,
                 len(live), rounds, sum(first))
        for k in range(rounds):
            for i in round_order(len(live), k):
                cfg, r, sc = live[i][:3]
                fr = r.render(sc, scene.cam, order=orders[cfg.sort])
                live[i][3] = fr
                live[i][4].append(fr.timings["total"])
                live[i][5].append(fr.timings["draw"])
        out = []
        for cfg, r, sc, fr, renders, draws, setup, said in live:
            t = sc.table
            probe = sc.integration_choice
            row = {"table": "none (per-fragment pieces)" if t is None else
                            f"{t.res_s}x{t.res_s}x{t.res_l} {t.axis} "
                            f"axis, {t.length_axis} lengths {t.min_length:.3g}..{t.max_length:.3g}",
                   "integration": sc.integration,
                   "table_probe": None if probe is None else
                   {k: probe.get(k) for k in ("max_255", "tail_255", "rms_255", "samples", "choice",
                                               "reason", "crossings")},
                   "render_s": statistics.median(renders), "render_min_s": min(renders),
                   "render_runs": [round(t, 7) for t in renders],
                   "draw_s": statistics.median(draws), "frames": len(renders), "setup_s": setup,
                   "table_s": sc.timings.get("table"),
                   "probe_s": sc.timings.get("integration_probe"), "n_drawn": int(fr.n_drawn),
                   "n_sprites": int(fr.n_sprites), "n_quads": int(fr.n_quads),
                   "n_hull": int(fr.n_hull), "n_runs": int(fr.n_runs),
                   "gl_renderer": r.info.get("renderer"),
                   "gl_version": r.info.get("version"), "warnings": said}
            if ref is not None:
                row.update(image_error(fr.image, ref))
            out.append((row, fr.image))
        return out
    finally:
        for item in live:
            item[1].release()


# ---------------------------------------------------------------------- one scene
def run_scene(scene, configs, frames, peers, quick, peer_cap, cache_dir, workdir, images_dir=None):
    """Every measurement of one scene -> a dict (see the JSON report)."""
    mesh = scene.mesh
    log.info("%s: %d tets, %d points, %dx%d", scene.name, mesh.n_cells, mesh.n_points,
             scene.width, scene.height)
    ref, rinfo = cached_reference(scene, cache_dir)
    log.info("%s: reference %s (%.1f s)", scene.name, "from cache" if rinfo["cached"] else "computed",
             rinfo["seconds"] or float("nan"))
    if images_dir is not None:
        from ..renderer.image import save_png
        save_png(ref, os.path.join(images_dir, f"{scene.name}-reference.png"))
    min_s = QUICK_TIMED_S if quick else MIN_TIMED_S
    sorts = measure_sorts(scene, frames, sorted({c.sort for c in configs}, key=SORTS.index),
                          min_s=min_s)
    measured = measure_configs(scene, configs, {k: v["order"] for k, v in sorts.items()
                                                if not k.startswith("_")}, frames, ref, min_s)
    rows = []
    for cfg, (row, img) in zip(configs, measured):
        s = sorts[cfg.sort]
        row = {"name": cfg.name, "axis": cfg.axis, "options": cfg.options(), "sort_s": s["seconds"],
               **row}
        row["frame_s"] = row["sort_s"] + row["render_s"]
        rows.append(row)
        log.info("%s: %-28s frame %7.1f ms  rmse %7.3f  max %6.1f", scene.name, cfg.name,
                 1e3 * row["frame_s"], row["rmse_255"], row["max_255"])
        if images_dir is not None:
            from ..renderer.image import save_png
            save_png(img, os.path.join(images_dir, f"{scene.name}-{_slug(cfg.name)}.png"))
    peer_rows, skipped = [], []
    for mapper in peers:
        pr = run_peer(scene, mapper, quick, frames, peer_cap, ref, workdir)
        img = pr.pop("_image", None)
        if images_dir is not None and img is not None:
            from ..renderer.image import save_png
            save_png(img, os.path.join(images_dir, f"{scene.name}-vtk-{mapper}.png"))
        if "skipped" in pr:
            log.warning("%s: peer %s skipped: %s", scene.name, mapper, pr["skipped"])
            skipped.append({"what": pr["name"], "reason": pr["skipped"]})
        else:
            log.info("%s: %-28s frame %7.1f ms  rmse %7.3f  max %6.1f", scene.name, pr["name"],
                     1e3 * pr["frame_s"], pr["rmse_255"], pr["max_255"])
        peer_rows.append(pr)
    default = next((r for r in rows if r["axis"] == "default"), None)
    twins = default_twins(rows, convex=bool(sorts.get("_convex")))
    for r in rows:
        r["twin"] = r["name"] in twins
    everything = [r for r in rows if not r["twin"]] + [p for p in peer_rows if "skipped" not in p]
    front = pareto_front([x["frame_s"] for x in everything], [x["rmse_255"] for x in everything])
    for i, x in enumerate(everything):
        x["pareto"] = i in front
    for r in rows:
        if r["twin"]:
            r["pareto"] = False
    compare_to_default(rows, {k: v.get("samples", []) for k, v in sorts.items()
                              if not k.startswith("_")})
    gl = rows[0]["gl_renderer"] if rows else None
    return {
        "name": scene.name, "description": scene.description, "n_tets": int(mesh.n_cells),
        "n_points": int(mesh.n_points), "field": scene.field, "width": scene.width,
        "height": scene.height, "camera": scene.cam.to_dict(), "tf": scene.tf.to_dict(),
        "tf_key": scene.tf.key(), "convex": sorts.get("_convex"),
        "topology_s": sorts.get("_topology_s"), "sort_device": sorts.get("_device"),
        "sort_info": {k: {kk: vv for kk, vv in v.items() if kk != "order"}
                      for k, v in sorts.items() if not k.startswith("_")},
        "reference": {"key": rinfo["key"], "cached": rinfo["cached"], "seconds": rinfo["seconds"],
                      "tiled": scene.cam.kind == "ortho" and scene.height > TILE_ROWS,
                      "mean_alpha": float(ref[..., 3].mean()),
                      "covered": float((ref[..., 3] > 1 / 255).mean())},
        "gl_renderer": gl, "rows": rows, "peers": peer_rows, "skipped": skipped,
        "run_date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "default_table": default.get("table") if default else None,
        "default_integration": default.get("integration") if default else None,
        "default_probe": default.get("table_probe") if default else None,
        "front": [everything[i]["name"] for i in front],
        "twins": sorted(twins), "pooled_sorts": sorts.get("_pooled", []),
        "dominating": dominating(rows, peer_rows),
    }


def _slug(text):
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")


def _machine(sort_device, gl_renderer, gl_version):
    return {"gl_renderer": gl_renderer, "gl_version": gl_version, "cpu_count": os.cpu_count(),
            "processor": platform.processor() or platform.machine(), "platform": platform.platform(),
            "python": platform.python_version(), "sort_device": sort_device,
            "lp_num_threads": os.environ.get("LP_NUM_THREADS", "unset")}


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run(scenes=SCENES, quick=False, frames=None, out=RESULTS, cache_dir=CACHE, peers=PEERS,
        peer_cap=60.0, save_images=False, merge=False):
    """The whole benchmark; writes ``out``/speed_vs_error.{json,md,png}; returns the report.
    ``merge``: keep the scenes of the results in ``out`` that this run does not measure."""
    t_start = time.perf_counter()
    frames = frames if frames is not None else (1 if quick else 5)
    configs = configurations(quick)
    os.makedirs(out, exist_ok=True)
    peer_list, peer_note = list(peers), ""
    if peer_list:
        mod, reason = _peer_module()
        if mod is None:
            peer_note = f"No peers in this run: {reason}."
            log.warning("%s", peer_note)
            peer_list = []
    else:
        peer_note = "Peers were not requested (--no-peers)."
    report = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": quick, "frames": frames,
              "peer_cap": peer_cap, "configs": [c.options() for c in configs], "scenes": [],
              "skipped_scenes": [], "peer_note": peer_note}
    images_dir = os.path.join(cache_dir, "images") if save_images else None
    if images_dir:
        os.makedirs(images_dir, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="speed-vs-error-") as work:
        for name in scenes:
            try:
                scene = build_scene(name, quick=quick)
            except SceneUnavailable as exc:
                log.warning("scene %s skipped: %s", name, exc)
                report["skipped_scenes"].append({"scene": name, "reason": str(exc)})
                continue
            report["scenes"].append(run_scene(scene, configs, frames, peer_list, quick, peer_cap,
                                              cache_dir, work, images_dir))
    sc0 = report["scenes"][0] if report["scenes"] else {}
    gl_version = sc0["rows"][0].get("gl_version") if sc0.get("rows") else None
    report["machine"] = _machine(sc0.get("sort_device"), sc0.get("gl_renderer"), gl_version)
    report["wall_s"] = time.perf_counter() - t_start
    if merge:
        report = merge_reports(report, os.path.join(out, "speed_vs_error.json"))
    env = bench_report.environment(gl=True)
    results = json.loads(json.dumps(report, default=_json_default))
    bench_report.write(out, "speed_vs_error", results, markdown(results), env)
    try:
        plot(report, os.path.join(out, "speed_vs_error.png"))
    except ImportError as exc:
        log.warning("no plot: %s (pip install matplotlib)", exc)
    return report


def main(argv=None):
    """Command line: ``python bench/speed_vs_error.py [--quick] [--scenes ...] [--out DIR]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--peer-worker"]:
        return _peer_worker(json.loads(argv[1]))
    p = argparse.ArgumentParser(prog="speed_vs_error", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   help="128^2 images, smaller meshes, two table sizes, one timed frame")
    p.add_argument("--scenes", nargs="+", choices=SCENES, default=list(SCENES), metavar="SCENE",
                   help=f"scenes to run (default: all of {', '.join(SCENES)})")
    p.add_argument("--out", default=RESULTS, help="folder of speed_vs_error.{json,md,png}")
    p.add_argument("--cache", default=CACHE, help="folder of the cached reference images")
    p.add_argument("--frames", type=int, help="timed rounds per measurement (default 5; quick 1)")
    p.add_argument("--peers", nargs="*", choices=PEERS, default=list(PEERS), metavar="MAPPER",
                   help="VTK mappers to run as peers (default: all; none with --no-peers)")
    p.add_argument("--no-peers", action="store_true")
    p.add_argument("--peer-cap", type=float, default=60.0,
                   help="skip a peer whose frame takes longer than this (seconds)")
    p.add_argument("--save-images", action="store_true", help="PNGs of every image under the cache folder")
    p.add_argument("--merge", action="store_true",
                   help="keep the other scenes of the results already in --out (rerun a few)")
    a = p.parse_args(argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    report = run(a.scenes, quick=a.quick, frames=a.frames, out=a.out, cache_dir=a.cache,
                 peers=[] if a.no_peers else a.peers, peer_cap=a.peer_cap, save_images=a.save_images,
                 merge=a.merge)
    print(open(os.path.join(a.out, "speed_vs_error.md")).read())
    return 0 if report["scenes"] else 1


if __name__ == "__main__":
    sys.exit(main())
