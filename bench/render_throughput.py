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

* Three scenes at 512^2 (:mod:`~tetsprite.bench.render_throughput_scenes`):
  transfer functions under which every cell is visible, only a narrow band
  is, and nearly everything is opaque; our frame with the hull and the sprite
  footprint against VTK's projected tetrahedra for each, fragments shaded per
  pixel and the shares skipped by culling and by early termination.

Every configuration renders one warm-up frame, then one frame per view; the
tables show medians over the views.  Writes ``render_throughput.{json,md}``
(schema: :mod:`tetsprite.bench.report`) and ``render_throughput.png`` to
``--out`` (default bench/results/).  ``--quick``: 3 views, 256^2 and 512^2,
128^2 error view, no z-sweep, 2 views per scene.
"""

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from .. import renderer, sorter
from . import results_dir, vtk_peer
from . import report as bench_report
from .render_throughput_report import markdown, plot, readme_block  # noqa: F401
from .render_throughput_runners import Ours, SharedTableTF, Vtk, interleaved, log
from .render_throughput_scenes import SCENE_SIZE, measure_scenes
from .render_throughput_settings import (  # noqa: F401
    ELEVATION,
    FOOTPRINT,
    PAPER,
    PAPER_BYTES_PER_TET,
    SIZES,
    TARGET_RATIO,
    VTK_SIZES,
)


# ---------------------------------------------------------------------- setup
def demo_tf(mesh):
    """The demo transfer function of ``tetsprite demo`` (renderer/render_cli.py)."""
    peak = float(mesh.field("seismic").max())
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    field_range = (0.08 * peak, 0.7 * peak)
    tau_max = 100.0 / diag
    tf = renderer.TransferFunction.from_colormap("viridis", field_range=field_range, tau_max=tau_max)
    tf = SharedTableTF(tf.s, tf.rgb, tf.tau, scale=tf.scale)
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
    # The same target on the scenes culling cannot help (every cell visible).
    scene_ratios = {name: rec["ratios"].get(FOOTPRINT) for name, rec in report.get("scenes", {}).items()}
    vis = scene_ratios.get("visible")
    report["target"]["scenes"] = {name: None if r is None else r["median_per_view"]
                                  for name, r in scene_ratios.items()}
    report["target"]["visible_met"] = None if vis is None else vis["median_per_view"] >= TARGET_RATIO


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
    p.add_argument("--scene-views", type=int, default=None,
                   help="views of the three transfer-function scenes (default 4; --quick: 2)")
    p.add_argument("--scene-size", type=int, default=SCENE_SIZE, help="resolution of those scenes")
    p.add_argument("--no-scenes", action="store_true", help="leave out the three scenes")
    p.add_argument("--scenes-only", action="store_true",
                   help="run only the three scenes and put them into the results already in "
                        "--out (the tables of an earlier run with --no-scenes): a long run in "
                        "two parts")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    if a.scenes_only:
        return scenes_only(a)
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
    if not a.no_scenes:
        load.append(("scenes", os.getloadavg()[0]))
        scene_cams = orbit(mesh, a.scene_views or (2 if a.quick else 4))
        report["scene_size"], report["scene_views"] = a.scene_size, len(scene_cams)
        report["scenes"] = measure_scenes(mesh, scene_cams, a.scene_size, vtk_ok, a.vtk_cap)
    load.append(("end", os.getloadavg()[0]))
    report["load"] = load
    report["elapsed_s"] = time.perf_counter() - t_start
    _write(a.out, report)
    return 0


def _write(out, report):
    summarize(report)
    env = bench_report.environment(gl=True)
    _, md_path = bench_report.write(out, "render_throughput", report, markdown(report), env)
    plot(report, os.path.join(out, "render_throughput.png"))
    log(md_path.read_text())


def scenes_only(a):
    """``--scenes-only``: the three scenes of this run merged into the results
    of ``a.out`` (whose tables an earlier ``--no-scenes`` run measured)."""
    path = os.path.join(a.out, "render_throughput.json")
    report = bench_report.load(path)["results"]
    if report["mesh"]["name"] != f"seismic_grid({a.grid})":
        raise SystemExit(f"{path} holds {report['mesh']['name']}, not seismic_grid({a.grid}); "
                         "rerun it with the same --grid")
    vtk_ok, vtk_why = (False, "disabled (--no-vtk)") if a.no_vtk else vtk_peer.vtk_available()
    mesh = sorter.seismic_grid(a.grid)
    t_start = time.perf_counter()
    scene_cams = orbit(mesh, a.scene_views or (2 if a.quick else 4))
    load = [(k, v) for k, v in report.get("load", []) if k not in ("scenes", "end")]
    load.append(("scenes", os.getloadavg()[0]))
    report["scene_size"], report["scene_views"] = a.scene_size, len(scene_cams)
    report["scenes"] = measure_scenes(mesh, scene_cams, a.scene_size, vtk_ok, a.vtk_cap)
    load.append(("end", os.getloadavg()[0]))
    report["load"] = load
    report["elapsed_s"] = report.get("elapsed_s", 0.0) + time.perf_counter() - t_start
    _write(a.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
