"""Render throughput: the paper's Tables 2-4 on this machine, VTK's projected tetrahedra beside.

On the embedded 1.25M-tet seismic grid (``sorter.seismic_grid()``) with the
demo transfer function (viridis, extinction ramp over 8 %-70 % of the field's
peak, tau_max = 100 / bounding-box diagonal), over an orbit of ``--views``
orthographic views (azimuths evenly spaced, elevation 20 degrees; the paper
rotated through 100 views), at 256^2, 512^2, 768^2 and 1024^2:

* Table 2: t_sorting, t_rendering, t_frame and tets/s (mesh cells / t_frame)
  of the full pipeline (exact OpenCL sort, cull, point sprites, the
  ``planes`` fragment algorithm, read-back).
* Table 3: the null fragment program (``fragment="null"``), sorting disabled
  (each view's order is computed beforehand and passed in), and the ratio of
  Table 2's t_rendering to it.
* Table 4: the null vertex program (``vertex="null", fragment="null"``),
  sorting disabled; bandwidth as the paper defines it (64 B/tet x mesh cells /
  t_rendering) and as measured (``frame.bytes_uploaded`` / t_rendering: the
  geometry is resident, only the 4 B/cell index buffer travels), for the
  compact and the paper's 64 B/tet resident layouts.
* At 512^2: both fragment algorithms (``planes``, ``paper``) and the full
  pipeline without culling (``cull=False``): what leaving out cells that the
  transfer function makes invisible saves.
* VTK's ``vtkProjectedTetrahedraMapper`` on the same mesh, transfer function
  and views at 256^2 and 512^2 (bench/vtk_peer.py; VTK runs in a child
  process, see ``VtkPeer``), frames interleaved with ours view by view (the
  machine is shared and noisy: compare the ratios), in wall time and in CPU
  seconds per frame.
* Error against the exact CPU reference (``renderer.render_reference``) on
  one view of the orbit at a reduced size (``--error-size``, 256^2 by
  default): ours (both fragment algorithms), VTK's projected tetrahedra, and
  VTK's ray caster (Bunyk) and z-sweep mapper, each frame under a time cap
  (``--vtk-cap``).

Every configuration renders one warm-up frame, then one frame per view; the
tables show medians over the views.  Writes ``render_throughput.{json,md,png}``
to ``--out`` (default bench/results/).  ``--quick``: 3 views, 256^2 and 512^2,
128^2 error view, no z-sweep.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

from .. import renderer, sorter
from . import results_dir

from . import vtk_peer

SIZES = (256, 512, 768, 1024)
VTK_SIZES = (256, 512)
ELEVATION = 20.0
PAPER_BYTES_PER_TET = 64
PAPER = {  # Carrard & Juliachs 2006, Xeon 3 GHz + GeForce 6800 GT (AGP 8x), 1.25M tets
    "device": "Intel Xeon 3.0 GHz + NVIDIA GeForce 6800 GT (NV40, AGP 8x), 2006",
    "table2": {256: {"t_sorting": 0.33, "t_rendering": 0.36, "t_frame": 0.70, "tets_per_s": 1.78e6},
               512: {"t_sorting": 0.33, "t_rendering": 0.86, "t_frame": 1.21, "tets_per_s": 1.03e6},
               768: {"t_sorting": 0.33, "t_rendering": 1.74, "t_frame": 2.09, "tets_per_s": 0.60e6},
               1024: {"t_sorting": 0.33, "t_rendering": 2.92, "t_frame": 3.29, "tets_per_s": 0.38e6}},
    "table3": {256: {"t_rendering": 0.20, "tets_per_s": 6.27e6, "ratio": 1.8},
               512: {"t_rendering": 0.20, "tets_per_s": 6.31e6, "ratio": 4.3},
               768: {"t_rendering": 0.20, "tets_per_s": 6.14e6, "ratio": 8.7},
               1024: {"t_rendering": 0.27, "tets_per_s": 4.64e6, "ratio": 10.8}},
    "table4": {256: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 405},
               512: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 398},
               768: {"t_rendering": 0.19, "t_frame": 0.20, "MB_per_s": 408},
               1024: {"t_rendering": 0.20, "t_frame": 0.20, "MB_per_s": 399}},
}
TARGET_RATIO = 3.0


def log(msg):
    print(msg, flush=True)


# ---------------------------------------------------------------------- setup
class _SharedTableTF(renderer.TransferFunction):
    """A transfer function whose pre-integration tables are computed once per
    set of arguments and shared by every renderer of this run (each renderer
    would otherwise rebuild the same table, ~2 s each; frames are not affected)."""

    def preintegrate(self, *args, **kwargs):
        memo = self.__dict__.setdefault("_tables", {})
        key = repr((args, sorted(kwargs.items())))
        if key not in memo:
            memo[key] = super().preintegrate(*args, **kwargs)
        return memo[key]


def demo_tf(mesh):
    """The demo transfer function of ``tetsprite demo`` (renderer/render_cli.py)."""
    peak = float(mesh.field("seismic").max())
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    field_range = (0.08 * peak, 0.7 * peak)
    tau_max = 100.0 / diag
    tf = renderer.TransferFunction.from_colormap("viridis", field_range=field_range, tau_max=tau_max)
    tf = _SharedTableTF(tf.s, tf.rgb, tf.tau, scale=tf.scale)
    return tf, {"colormap": "viridis", "opacity": "ramp", "field_range": list(field_range),
                "tau_max": tau_max, "bbox_diagonal": diag}


def orbit(mesh, n_views):
    return [renderer.Camera.orbit(mesh, 360.0 * k / n_views, ELEVATION) for k in range(n_views)]


def machine_info(gl_info, vtk_info, sort_device):
    return {"cpu": platform.processor() or platform.machine(), "cpu_count": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version(),
            "gl_renderer": gl_info.get("renderer"), "gl_version": gl_info.get("version"),
            "max_point_size": gl_info.get("max_point_size"),
            "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS", "unset (llvmpipe: one per core)"),
            "sort_device": sort_device, "vtk": vtk_info}


# ---------------------------------------------------------------------- runners
class Ours:
    """One of our configurations: a renderer, its scene and the render call."""

    def __init__(self, mesh, tf, size, fragment="planes", vertex="full", layout="compact",
                 cull=True, orders=None):
        self.r = renderer.Renderer(size, size, fragment=fragment, vertex=vertex, layout=layout)
        self.scene = self.r.scene(mesh, field="seismic", tf=tf)
        self.cull, self.orders, self.m = cull, orders, mesh.n_cells
        self.kind = "ours"

    def __call__(self, k, cam):
        order = None if self.orders is None else self.orders[k]
        c0 = time.process_time()
        f = self.r.render(self.scene, cam, order=order, cull=self.cull)
        cpu = time.process_time() - c0          # all threads: llvmpipe's and PoCL's
        t = f.timings
        # Sorting disabled (an order passed in): t_frame is the rendering alone.
        t_sort = t["sort"] if order is None else 0.0
        t_render = t["total"] - t["sort"]
        return {"t_sorting": t_sort, "t_rendering": t_render, "t_frame": t_sort + t_render,
                "cpu_s": cpu, "draw": t["draw"], "cull": t["cull"], "readback": t["readback"],
                "n_drawn": int(f.n_drawn), "n_quads": int(f.n_quads or 0),
                "bytes_uploaded": int(f.bytes_uploaded), "image": f.image}

    def release(self):
        self.r.release()


class Vtk:
    def __init__(self, mesh, tf, size, cap_s):
        self.peer = vtk_peer.VtkPeer(mesh, "seismic", tf, size, size, mapper="projected", cap_s=cap_s)
        self.kind = "vtk"

    def __call__(self, k, cam):
        img, secs = self.peer.render(cam)
        return {"t_frame": secs, "t_rendering": secs, "cpu_s": self.peer.last.get("cpu", float("nan")),
                "image": img}

    def release(self):
        self.peer.release()


def interleaved(runners, cams, m):
    """Warm every runner up on the first view, then render every view with
    every runner (the runners' order alternates from view to view).
    Returns {name: {"frames": [...], "median": {...}}}; a runner that raises
    is dropped with its reason."""
    out, live = {}, dict(runners)
    for name, run in list(live.items()):
        try:
            run(0, cams[0])
        except Exception as exc:
            log(f"    {name}: skipped ({type(exc).__name__}: {exc})")
            out[name] = {"skipped": f"{type(exc).__name__}: {exc}"}
            del live[name]
    frames = {name: [] for name in live}
    for k, cam in enumerate(cams):
        names = list(live) if k % 2 == 0 else list(live)[::-1]
        for name in names:
            if name not in live:
                continue
            try:
                rec = live[name](k, cam)
            except Exception as exc:
                log(f"    {name}: dropped at view {k} ({type(exc).__name__}: {exc})")
                out[name] = {"skipped": f"{type(exc).__name__}: {exc}", "frames": frames.pop(name)}
                del live[name]
                continue
            rec.pop("image", None)
            frames[name].append(rec)
    for name, fr in frames.items():
        keys = [k for k, v in fr[0].items() if isinstance(v, (int, float))]
        med = {k: float(statistics.median(r[k] for r in fr)) for k in keys}
        med["tets_per_s"] = m / med["t_frame"]
        if "n_drawn" in med:
            med["drawn_tets_per_s"] = med["n_drawn"] / med["t_frame"]
        spread = [r["t_frame"] for r in fr]
        med["t_frame_min"], med["t_frame_max"] = min(spread), max(spread)
        out[name] = {"frames": fr, "median": med}
        log(f"    {name:<22} t_frame {med['t_frame']:7.3f} s  ({min(spread):.3f}-{max(spread):.3f})"
            f"  {med['tets_per_s'] / 1e6:6.2f} M tets/s"
            + (f"  drawn {med['n_drawn'] / 1e6:.2f} M" if "n_drawn" in med else ""))
    return out


def measure_size(mesh, tf, size, cams, orders, vtk_ok, cap_s, with_variants, with_vtk):
    runners = {}
    try:
        runners["planes"] = Ours(mesh, tf, size)
        if with_variants:
            runners["paper"] = Ours(mesh, tf, size, fragment="paper")
            runners["planes_nocull"] = Ours(mesh, tf, size, cull=False)
        runners["null_fragment"] = Ours(mesh, tf, size, fragment="null", orders=orders)
        runners["null_vertex"] = Ours(mesh, tf, size, vertex="null", fragment="null", orders=orders)
        runners["null_vertex_paper_layout"] = Ours(mesh, tf, size, vertex="null", fragment="null",
                                                   layout="paper", orders=orders)
        if vtk_ok and with_vtk:
            try:
                runners["vtk_projected"] = Vtk(mesh, tf, size, cap_s)
            except Exception as exc:
                log(f"    vtk_projected: not created ({type(exc).__name__}: {exc})")
        res = interleaved(runners, cams, mesh.n_cells)
        info = runners["planes"].r.info
        sc = runners["planes"].scene
        res["_scene"] = {"bytes_resident_compact": int(sc.bytes_resident),
                         "bytes_resident_paper": int(runners["null_vertex_paper_layout"].scene.bytes_resident),
                         "n_visible_tf": int(sc.n_visible)}
        return res, info
    finally:
        for run in runners.values():
            run.release()


# ---------------------------------------------------------------------- errors
def measure_errors(mesh, tf, cam, size, vtk_ok, zsweep, cap_s):
    log(f"  error view at {size}x{size}: exact reference ...")
    t0 = time.perf_counter()
    ref = renderer.render_reference(mesh, "seismic", tf, cam, size, size)
    out = {"size": size, "camera": repr(cam), "t_reference": time.perf_counter() - t0, "methods": {}}
    log(f"    reference {out['t_reference']:.1f} s")
    imgs = {"reference": ref}
    for frag in ("planes", "paper"):
        run = Ours(mesh, tf, size, fragment=frag)
        try:
            run(0, cam)
            rec = run(0, cam)
        finally:
            run.release()
        imgs[f"ours_{frag}"] = rec["image"]
        out["methods"][f"ours_{frag}"] = {**renderer.image_error(rec["image"], ref),
                                          "t_frame": rec["t_frame"]}
    if vtk_ok:
        try:
            run = Vtk(mesh, tf, size, cap_s)
            try:
                rec = run(0, cam)
            finally:
                run.release()
            imgs["vtk_projected"] = rec["image"]
            out["methods"]["vtk_projected"] = {**renderer.image_error(rec["image"], ref),
                                               "t_frame": rec["t_frame"]}
        except Exception as exc:
            out["methods"]["vtk_projected"] = {"skipped": f"{type(exc).__name__}: {exc}"}
        for mapper in ("raycast",) + (("zsweep",) if zsweep else ()):
            name = f"vtk_{mapper}"
            try:
                with vtk_peer.VtkPeer(mesh, "seismic", tf, size, size, mapper=mapper, cap_s=cap_s) as peer:
                    img, secs = peer.render(cam)
                imgs[name] = img
                out["methods"][name] = {**renderer.image_error(img, ref), "t_frame": secs}
            except Exception as exc:
                log(f"    {name}: skipped ({type(exc).__name__}: {exc})")
                out["methods"][name] = {"skipped": f"{type(exc).__name__}: {exc}"}
    for name, rec in out["methods"].items():
        if "rmse_255" in rec:
            log(f"    {name:<16} RMSE {rec['rmse_255']:6.2f}/255  max {rec['max_255']:6.1f}/255"
                f"  frame {rec['t_frame']:.2f} s")
    return out, imgs


# ---------------------------------------------------------------------- report
def summarize(report):
    res, m = report["results"], report["mesh"]["tets"]
    t2, t3, t4 = [], [], []
    for size in report["sizes"]:
        r = res[str(size)]
        p = r["planes"]["median"]
        t2.append({"size": size, "t_sorting": p["t_sorting"], "t_rendering": p["t_rendering"],
                   "t_frame": p["t_frame"], "tets_per_s": p["tets_per_s"], "n_drawn": p["n_drawn"]})
        if "median" in r.get("null_fragment", {}):
            n = r["null_fragment"]["median"]
            t3.append({"size": size, "t_rendering": n["t_rendering"], "tets_per_s": m / n["t_rendering"],
                       "ratio": p["t_rendering"] / n["t_rendering"]})
        row = {"size": size}
        for key, tag in (("null_vertex", "compact"), ("null_vertex_paper_layout", "paper")):
            if "median" in r.get(key, {}):
                n = r[key]["median"]
                row[tag] = {"t_rendering": n["t_rendering"], "t_frame": n["t_frame"],
                            "tets_per_s": m / n["t_rendering"],
                            "MB_per_s_64B": PAPER_BYTES_PER_TET * m / n["t_rendering"] / 1e6,
                            "bytes_uploaded": n["bytes_uploaded"],
                            "MB_per_s_uploaded": n["bytes_uploaded"] / n["t_rendering"] / 1e6}
        t4.append(row)
    vtk = []
    for size in report["sizes"]:
        r = res[str(size)]
        if "median" in r.get("vtk_projected", {}):
            ours, v = r["planes"]["median"], r["vtk_projected"]["median"]
            pairs = list(zip(r["planes"]["frames"], r["vtk_projected"]["frames"]))
            ratios = [v_["t_frame"] / o_["t_frame"] for o_, v_ in pairs]
            cpu = [v_["cpu_s"] / o_["cpu_s"] for o_, v_ in pairs]
            vtk.append({"size": size, "ours_tets_per_s": ours["tets_per_s"], "vtk_tets_per_s": v["tets_per_s"],
                        "ratio_of_medians": ours["tets_per_s"] / v["tets_per_s"],
                        "median_per_view_ratio": float(statistics.median(ratios)),
                        "per_view_ratio_min": min(ratios), "per_view_ratio_max": max(ratios),
                        "ours_cpu_s": ours["cpu_s"], "vtk_cpu_s": v["cpu_s"],
                        "cpu_ratio": float(statistics.median(cpu))})
        elif "skipped" in r.get("vtk_projected", {}):
            vtk.append({"size": size, "skipped": r["vtk_projected"]["skipped"]})
    variants = {}
    for size in report["sizes"]:
        r = res[str(size)]
        if "paper" in r:
            variants[size] = {k: r[k]["median"] for k in ("planes", "paper", "planes_nocull")
                              if "median" in r.get(k, {})}
    report["tables"] = {"table2": t2, "table3": t3, "table4": t4, "vtk": vtk, "variants": variants}
    # The target: >= 3x VTK's tets/s at 512^2 with lower error.
    row512 = next((v for v in vtk if v.get("size") == 512 and "ratio_of_medians" in v), None)
    err = report.get("errors", {}).get("methods", {})
    ours_err = err.get("ours_planes", {}).get("rmse_255")
    vtk_err = err.get("vtk_projected", {}).get("rmse_255")
    report["target"] = {
        "speed_ratio_512": None if row512 is None else row512["median_per_view_ratio"],
        "cpu_ratio_512": None if row512 is None else row512["cpu_ratio"],
        "speed_met": None if row512 is None else row512["median_per_view_ratio"] >= TARGET_RATIO,
        "rmse_ours": ours_err, "rmse_vtk": vtk_err,
        "error_met": None if ours_err is None or vtk_err is None else ours_err < vtk_err}


def _f(x, d=2):
    return "—" if x is None else f"{x:.{d}f}"


def write_md(report, path):
    T, P, mach = report["tables"], PAPER, report["machine"]
    m = report["mesh"]["tets"]
    lines = [
        "# Render throughput (the paper's Tables 2–4)", "",
        f"Machine: {mach['cpu']}, {mach['cpu_count']} cores; GL: {mach['gl_renderer']} "
        f"({mach['gl_version']}), llvmpipe threads: {mach['LP_NUM_THREADS']}; sort device: "
        f"{mach['sort_device']}; VTK: {mach['vtk'] or 'unavailable'}.",
        f"Mesh: `sorter.{report['mesh']['name']}`, {m:,} tets, {report['mesh']['points']:,} points; transfer "
        f"function: viridis, extinction ramp over [{report['tf']['field_range'][0]:.4f}, "
        f"{report['tf']['field_range'][1]:.4f}], tau_max = 100 / diagonal = {report['tf']['tau_max']:.2f}; "
        f"{report['tables']['table2'][0]['n_drawn'] / m:.0%} of the cells are visible under it.",
        f"Views: {report['n_views']} orthographic orbit views (azimuth every {360 / report['n_views']:g}°, "
        f"elevation {ELEVATION:g}°; the paper used 100). Every configuration renders one warm-up frame, "
        "then one frame per view, configurations interleaved view by view; figures are medians over "
        "the views. tets/s = mesh cells / t_frame, as in the paper (cells left out by culling count as "
        f"handled). Total run time {report['elapsed_s'] / 60:.1f} min; 1-minute load average "
        f"(2 cores) {', '.join(f'{k}: {v:.1f}' for k, v in report['load'])}. "
        "The paper's figures (right) are from " + P["device"] + ".", "",
        "## Table 2 — full pipeline (exact sort + `planes` fragment algorithm)", "",
        "| resolution | t_sorting (s) | t_rendering (s) | t_frame (s) | M tets/s | cells drawn "
        "| paper t_sort / t_render / t_frame (s) | paper M tets/s |",
        "|---|---|---|---|---|---|---|---|"]
    for r in T["table2"]:
        p = P["table2"].get(r["size"], {})
        lines.append(f"| {r['size']}² | {r['t_sorting']:.3f} | {r['t_rendering']:.3f} | {r['t_frame']:.3f} | "
                     f"**{r['tets_per_s'] / 1e6:.2f}** | {r['n_drawn'] / 1e6:.2f} M | "
                     f"{p.get('t_sorting', 0):.2f} / {p.get('t_rendering', 0):.2f} / {p.get('t_frame', 0):.2f} | "
                     f"{p.get('tets_per_s', 0) / 1e6:.2f} |")
    lines += ["", "## Table 3 — null fragment program (sorting disabled: each view's order passed in)", "",
              "| resolution | t_rendering (s) | M tets/s | ratio Table 2 / Table 3 | paper t_rendering | "
              "paper M tets/s | paper ratio |", "|---|---|---|---|---|---|---|"]
    for r in T["table3"]:
        p = P["table3"].get(r["size"], {})
        lines.append(f"| {r['size']}² | {r['t_rendering']:.3f} | {r['tets_per_s'] / 1e6:.2f} | "
                     f"{r['ratio']:.2f} | {p.get('t_rendering', 0):.2f} | {p.get('tets_per_s', 0) / 1e6:.2f} | "
                     f"{p.get('ratio', 0):.1f} |")
    lines += ["", "## Table 4 — null vertex + null fragment programs (sorting disabled)", "",
              "Bandwidth as the paper defines it: 64 B/tet × mesh cells / t_rendering. What actually "
              "travels per frame here is the index buffer (4 B per drawn cell + uniforms): the geometry "
              "is resident on the device (compact layout: 16 B/tet + 16 B/vertex; paper layout: "
              "64 B/tet), so the measured upload rate is far below the 64 B/tet figure.", "",
              "| resolution | layout | t_rendering (s) | M tets/s | MB/s at 64 B/tet | bytes uploaded / frame "
              "| measured MB/s uploaded | paper t_rendering | paper MB/s |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in T["table4"]:
        p = P["table4"].get(r["size"], {})
        for tag in ("compact", "paper"):
            if tag in r:
                x = r[tag]
                lines.append(f"| {r['size']}² | {tag} | {x['t_rendering']:.3f} | {x['tets_per_s'] / 1e6:.2f} | "
                             f"{x['MB_per_s_64B']:.0f} | {x['bytes_uploaded'] / 1e6:.2f} MB | "
                             f"{x['MB_per_s_uploaded']:.0f} | {p.get('t_rendering', 0):.2f} | "
                             f"{p.get('MB_per_s', 0)} |")
    sc = report["results"][str(report["sizes"][0])]["_scene"]
    lines += ["", f"Resident bytes: compact {sc['bytes_resident_compact'] / 1e6:.1f} MB "
                  f"({sc['bytes_resident_compact'] / m:.1f} B/tet), paper layout "
                  f"{sc['bytes_resident_paper'] / 1e6:.1f} MB ({sc['bytes_resident_paper'] / m:.0f} B/tet)."]
    for size, v in T["variants"].items():
        lines += ["", f"## Fragment algorithms and culling at {size}²", "",
                  "| configuration | t_frame (s) | t_draw (s) | cells drawn | M tets/s |", "|---|---|---|---|---|"]
        for k, label in (("planes", "`planes`, culling on"), ("paper", "`paper`, culling on"),
                         ("planes_nocull", "`planes`, `cull=False`")):
            if k in v:
                x = v[k]
                lines.append(f"| {label} | {x['t_frame']:.3f} | {x['draw']:.3f} | {x['n_drawn'] / 1e6:.2f} M | "
                             f"{x['tets_per_s'] / 1e6:.2f} |")
        if "planes" in v and "planes_nocull" in v:
            lines.append("")
            lines.append(f"Culling the cells the transfer function makes invisible (and any outside the "
                         f"view) saves {1 - v['planes']['t_frame'] / v['planes_nocull']['t_frame']:.0%} of "
                         f"the frame ({v['planes_nocull']['t_frame'] / v['planes']['t_frame']:.2f}× faster).")
    lines += ["", "## Against VTK's vtkProjectedTetrahedraMapper (same mesh, transfer function, views)", "",
              "Wall time is what the target is about; CPU seconds per frame (all threads of each "
              "process: llvmpipe's, PoCL's, VTK's) are shown beside it because the machine is shared: "
              "other jobs inflate the wall time of our rendering, which keeps both cores busy, more than "
              "that of VTK's, whose projection loop runs on one thread (llvmpipe's rasterization of its "
              "triangles overlaps it).", "",
              "| resolution | ours M tets/s | VTK M tets/s | ratio of medians | per-view ratio: median (min–max) "
              "| CPU s/frame ours / VTK | CPU ratio (median per view) |",
              "|---|---|---|---|---|---|---|"]
    for r in T["vtk"]:
        if "skipped" in r:
            lines.append(f"| {r['size']}² | — | skipped: {r['skipped']} | | |")
        else:
            lines.append(f"| {r['size']}² | {r['ours_tets_per_s'] / 1e6:.2f} | {r['vtk_tets_per_s'] / 1e6:.2f} | "
                         f"{r['ratio_of_medians']:.2f}× | {r['median_per_view_ratio']:.2f}× "
                         f"({r['per_view_ratio_min']:.2f}–{r['per_view_ratio_max']:.2f}) | "
                         f"{r['ours_cpu_s']:.2f} / {r['vtk_cpu_s']:.2f} | {r['cpu_ratio']:.2f}× |")
    lines += ["", f"The paper: 1.03 M tets/s at 512² (GeForce 6800 GT); ours at 512² on this machine: "
                  f"{_f(next((r['tets_per_s'] / 1e6 for r in T['table2'] if r['size'] == 512), None))} M tets/s."]
    e = report.get("errors")
    if e:
        lines += ["", f"## Error against the exact reference ({e['size']}×{e['size']}, {e['camera']})", "",
                  f"Reference: `renderer.render_reference` (CPU, float64 ray–cell geometry, the "
                  f"transfer function integrated piecewise by Gauss–Legendre quadrature, no table), "
                  f"{e['t_reference']:.1f} s. Errors over the four premultiplied channels in units of "
                  "1/255 (CONTRACT.md). Frame times: one frame at this size after one warm-up frame "
                  "(a single sample, so noisier than the medians above).", "",
                  "| method | RMSE (/255) | max (/255) | frame (s) | M tets/s |", "|---|---|---|---|---|"]
        for name, r in e["methods"].items():
            if "skipped" in r:
                lines.append(f"| {name} | skipped: {r['skipped']} | | | |")
            else:
                lines.append(f"| {name} | {r['rmse_255']:.2f} | {r['max_255']:.1f} | {r['t_frame']:.2f} | "
                             f"{m / r['t_frame'] / 1e6:.2f} |")
    t = report["target"]
    lines += ["", "## Target: ≥ 3× VTK's tets/s at 512² with lower error", ""]
    if t["speed_ratio_512"] is None or not e:
        lines.append("Not measured (VTK unavailable or skipped at 512²).")
    else:
        lines.append(f"Speed: {t['speed_ratio_512']:.2f}× VTK's projected tetrahedra at 512² (median of "
                     f"per-view wall-time ratios; {t['cpu_ratio_512']:.2f}× in CPU seconds) — "
                     f"{'met' if t['speed_met'] else 'NOT met'}. Error at "
                     f"{e['size']}²: ours RMSE {_f(t['rmse_ours'])}/255 vs VTK {_f(t['rmse_vtk'])}/255 — "
                     f"{'met' if t['error_met'] else 'NOT met'}.")
    lines += ["", "![render throughput](render_throughput.png)", ""]
    _atomic_write(path, "\n".join(lines))


def plot(report, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        log("matplotlib not installed: no plot (pip install .[bench])")
        return
    T, m = report["tables"], report["mesh"]["tets"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    ax = axes[0]
    sz = [r["size"] for r in T["table2"]]
    ax.plot(sz, [r["tets_per_s"] / 1e6 for r in T["table2"]], "o-", label="ours, full pipeline (Table 2)")
    if T["table3"]:
        ax.plot([r["size"] for r in T["table3"]], [r["tets_per_s"] / 1e6 for r in T["table3"]], "s--",
                label="ours, null fragment (Table 3)")
    t4 = [(r["size"], r["compact"]["tets_per_s"]) for r in T["table4"] if "compact" in r]
    if t4:
        ax.plot([a for a, _ in t4], [b / 1e6 for _, b in t4], "^:", label="ours, null vertex+fragment (Table 4)")
    v = [r for r in T["vtk"] if "vtk_tets_per_s" in r]
    if v:
        ax.plot([r["size"] for r in v], [r["vtk_tets_per_s"] / 1e6 for r in v], "x-", color="C3", ms=9,
                label="VTK vtkProjectedTetrahedraMapper")
    ps = sorted(PAPER["table2"])
    ax.plot(ps, [PAPER["table2"][s]["tets_per_s"] / 1e6 for s in ps], "k-.", label="paper, Table 2 (GeForce 6800 GT)")
    ax.plot(ps, [PAPER["table3"][s]["tets_per_s"] / 1e6 for s in ps], "k:", label="paper, Table 3")
    ax.set_xscale("log", base=2)
    ax.set_xticks(list(SIZES))
    ax.set_xticklabels([f"{s}²" for s in SIZES])
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.tick_params(axis="y", which="minor", labelsize=7)
    ax.set_xlabel("resolution")
    ax.set_ylabel("M tets/s (mesh cells / frame time)")
    ax.set_title(f"{m / 1e6:.2f}M-tet grid, {report['machine']['gl_renderer']}, {report['machine']['cpu_count']} cores",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax = axes[1]
    e = report.get("errors", {}).get("methods", {})
    for i, (name, r) in enumerate(e.items()):
        if "rmse_255" in r:
            ax.scatter(r["t_frame"], r["rmse_255"], s=50, color=f"C{i}", label=name)
            ax.annotate(name, (r["t_frame"], r["rmse_255"]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        axis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.tick_params(which="minor", labelsize=7)
    ax.set_xlabel("frame time (s)")
    ax.set_ylabel("RMSE vs exact reference (1/255)")
    if "size" in report.get("errors", {}):
        ax.set_title(f"speed vs error, {report['errors']['size']}², one view", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)


def readme_block(doc, key):
    """README blocks of a results document: ``table`` (the paper's Table 2 with
    VTK's projected tetrahedra beside it)."""
    if key != "table":
        raise KeyError(f"render_throughput has no README block {key!r}")
    T = doc["results"]["tables"]
    vtk = {r["size"]: r for r in T.get("vtk", [])}
    out = ["| resolution | t_sort (s) | t_render (s) | t_frame (s) | ours M tets/s | VTK M tets/s | "
           "ours / VTK | paper (GeForce 6800 GT, 2006) M tets/s |", "|---|---|---|---|---|---|---|---|"]
    paper = doc["results"].get("paper", {}).get("table2", {})
    for r in T["table2"]:
        v = vtk.get(r["size"])
        p = paper.get(str(r["size"]), paper.get(r["size"], {}))
        vt = f"{v['vtk_tets_per_s'] / 1e6:.2f}" if v else "—"
        ratio = f"{v['ratio_of_medians']:.2f}×" if v else "—"
        out.append(f"| {r['size']}² | {r['t_sorting']:.2f} | {r['t_rendering']:.2f} | "
                   f"{r['t_frame']:.2f} | {r['tets_per_s'] / 1e6:.2f} | {vt} | {ratio} | "
                   f"{p.get('tets_per_s', 0) / 1e6:.2f} |")
    return "\n".join(out) + "\n"


def _atomic_write(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="3 views, 256^2 and 512^2, 128^2 error view, no z-sweep")
    p.add_argument("--views", type=int, default=None, help="views per orbit (default 8; --quick: 3)")
    p.add_argument("--sizes", type=int, nargs="+", default=None, help="square resolutions")
    p.add_argument("--grid", type=int, default=63, help="hexes per axis of the seismic grid (63: 1.25M tets)")
    p.add_argument("--error-size", type=int, default=None, help="size of the error view (default 256; --quick: 128)")
    p.add_argument("--vtk-cap", type=float, default=120.0, help="seconds: a VTK frame longer than this is skipped")
    p.add_argument("--vtk-sizes", type=int, nargs="+", default=list(VTK_SIZES),
                   help="resolutions at which VTK's projected tetrahedra run beside ours")
    p.add_argument("--no-vtk", action="store_true")
    p.add_argument("--no-zsweep", action="store_true")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    n_views = a.views or (3 if a.quick else 8)
    sizes = a.sizes or ([256, 512] if a.quick else list(SIZES))
    err_size = a.error_size or (128 if a.quick else 256)
    zsweep = not (a.quick or a.no_zsweep)
    t_start = time.perf_counter()

    vtk_ok, vtk_why = (False, "disabled (--no-vtk)") if a.no_vtk else vtk_peer.vtk_available()
    log(("VTK: " if vtk_ok else "VTK unavailable: ") + vtk_why)
    t0 = time.perf_counter()
    mesh = sorter.seismic_grid(a.grid)
    tf, tf_spec = demo_tf(mesh)
    cams = orbit(mesh, n_views)
    log(f"mesh: {mesh.n_cells:,} tets ({time.perf_counter() - t0:.1f} s); {n_views} views; sizes {sizes}")
    t0 = time.perf_counter()
    s = sorter.Sorter(sorter.Topology(mesh))
    orders = [np.asarray(s.sort(**cam.sort_args()).order, dtype=np.int32) for cam in cams]
    sort_device = getattr(s, "device_name", "?")
    log(f"orders for the sort-disabled tables: {time.perf_counter() - t0:.1f} s on {sort_device}")

    report = {"mesh": {"name": f"seismic_grid({a.grid})", "tets": mesh.n_cells, "points": mesh.n_points},
              "tf": tf_spec, "n_views": n_views, "elevation": ELEVATION, "views": [repr(c) for c in cams],
              "sizes": sizes, "vtk_sizes": [x for x in sizes if x in a.vtk_sizes], "quick": a.quick,
              "paper": PAPER, "results": {}}
    gl_info = {}
    load = [("start", os.getloadavg()[0])]
    for size in sizes:
        log(f"  {size}x{size}: (load average {os.getloadavg()[0]:.1f})")
        load.append((f"{size}²", os.getloadavg()[0]))
        res, gl_info = measure_size(mesh, tf, size, cams, orders, vtk_ok, a.vtk_cap,
                                    with_variants=(size == 512 or (512 not in sizes and size == sizes[0])),
                                    with_vtk=size in a.vtk_sizes)
        report["results"][str(size)] = res
    vtk_desc = vtk_why if vtk_ok else None
    report["machine"] = machine_info(gl_info, vtk_desc, sort_device)
    err_cam = cams[1 % n_views]
    report["errors"], _ = measure_errors(mesh, tf, err_cam, err_size, vtk_ok, zsweep, a.vtk_cap)
    load.append(("end", os.getloadavg()[0]))
    report["load"] = load
    report["elapsed_s"] = time.perf_counter() - t_start
    summarize(report)
    os.makedirs(a.out, exist_ok=True)
    _atomic_write(os.path.join(a.out, "render_throughput.json"), json.dumps(report, indent=1, default=float))
    write_md(report, os.path.join(a.out, "render_throughput.md"))
    plot(report, os.path.join(a.out, "render_throughput.png"))
    log(open(os.path.join(a.out, "render_throughput.md")).read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
