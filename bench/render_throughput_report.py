"""The render-throughput report: the paper's Tables 2-4 and the three scenes as
Markdown, the plot, and the README blocks (:mod:`tetsprite.bench.render_throughput`;
the files are written through :mod:`tetsprite.bench.report`)."""

import logging
import os

from .render_throughput_scenes import scenes_intro, scenes_md
from .render_throughput_settings import ELEVATION, FOOTPRINT, PAPER, SIZES, TARGET_RATIO

_log = logging.getLogger("tetsprite.bench.render_throughput")

def _f(x, d=2):
    return "—" if x is None else f"{x:.{d}f}"


def markdown(report):
    """The report's Markdown body (str)."""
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
    if report.get("scenes"):
        lines += ["", "## Three scenes: every cell visible, a narrow band, nearly opaque", "",
                  scenes_intro(report), "", scenes_md(report["scenes"]).rstrip()]
        vis = t.get("scenes", {}).get("visible")
        if vis is not None:
            lines += ["", f"Target ≥ {TARGET_RATIO:g}× VTK's frame rate with every cell visible "
                          f"(footprint `{FOOTPRINT}`): {vis:.2f}× — "
                          f"{'met' if t.get('visible_met') else 'NOT met'}."]
    lines += ["", "![render throughput](render_throughput.png)", ""]
    return "\n".join(lines)


def plot(report, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        _log.warning("matplotlib not installed: no plot (pip install .[bench])")
        return
    T, m = report["tables"], report["mesh"]["tets"]
    scenes = report.get("scenes") or {}
    fig, axes = plt.subplots(1, 3 if scenes else 2, figsize=(18 if scenes else 12, 4.6))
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
    if scenes:
        _plot_scenes(axes[2], report)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)


def _plot_scenes(ax, report):
    """Frame time per scene: each footprint of ours and VTK's projected tetrahedra."""
    names = list(report["scenes"])
    kinds = [("ours_auto", "ours, auto (default)"), ("ours_hull", "ours, hull"),
             ("ours_sprite", "ours, sprite"), ("vtk_projected", "VTK projected tetrahedra")]
    width = 0.8 / len(kinds)
    for i, (key, label) in enumerate(kinds):
        ys = [report["scenes"][n]["runs"].get(key, {}).get("median", {}).get("t_frame", 0.0)
              for n in names]
        ax.bar([k + (i - 1.5) * width for k in range(len(names))], ys, width, label=label,
               color="C3" if key == "vtk_projected" else f"C{i}")
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names)
    ax.set_ylabel("frame time (s), median over the views")
    ax.set_title(f"three transfer functions, {report.get('scene_size', 512)}²", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7)


def readme_block(doc, key):
    """README blocks of a results document: ``table`` (the paper's Table 2 with
    VTK's projected tetrahedra beside it) and ``scenes`` (the three transfer
    functions: ratios to VTK, fragments per pixel, skipped shares)."""
    if key == "scenes":
        if not doc["results"].get("scenes"):
            raise KeyError("this render_throughput result has no scenes (rerun without --no-scenes)")
        return scenes_md(doc["results"]["scenes"])
    if key != "table":
        raise KeyError(f"render_throughput has README blocks 'table' and 'scenes', not {key!r}")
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


