"""The speed-vs-error report: Markdown tables, the Pareto plot and the README block
(:mod:`tetsprite.bench.speed_vs_error`)."""

import logging
import os

from .speed_vs_error_common import (
    ERROR_FLOOR,
    MAX_FRAMES,
    MIN_TIMED_S,
    PEERS,
    QUICK_TIMED_S,
    SORTS,
    TILE_ROWS,
    write_file,
)

from ..renderer.draw import HULL_MIN_SIZE
from ..renderer.integration_choice import FAST_CROSSINGS, TAIL_TOLERANCE

log = logging.getLogger("tetsprite.bench.speed_vs_error")

def _ms(x):
    return "—" if x is None else (f"{1e3 * x:.1f}" if x < 10 else f"{1e3 * x:.0f}")


def _count(n):
    """A cell count, or a dash where the results predate it."""
    return "—" if n is None else f"{int(n):,}"


def _fmt_err(x):
    return "—" if x is None else (f"{x:.3f}" if x < 10 else f"{x:.1f}")


def markdown(report):
    """The report as Markdown (str)."""
    m = report["machine"]
    L = ["# Speed against error", "",
         f"Measured on this machine: **{m['gl_renderer']}** ({m['gl_version']}), "
         f"{m['cpu_count']} CPU cores ({m['processor']}), LP_NUM_THREADS={m['lp_num_threads']}; "
         f"sort on {m['sort_device']}. Absolute times are this machine's only; read them as ratios.",
         "",
         "**Frame time** = sort + render (cull, upload, draw with GL finished, read-back), each the "
         f"median of at least {report['frames']} run(s) after one warm-up (short ones are repeated "
         f"up to {MAX_FRAMES} times or {QUICK_TIMED_S if report['quick'] else MIN_TIMED_S} s); "
         "the sort is timed per sort method, the "
         "render per configuration. All configurations of a scene are alive together and timed in "
         "interleaved rounds (each once per round, in an order shuffled anew each round, so that "
         "no configuration always follows the same one), so load from elsewhere on this "
         "shared machine falls alike on all; peers run afterwards in their own processes. One-off "
         "work (topology, pre-integration table, uploads) is not in the frame time. "
         "**Error** = `renderer.image_error` against the exact "
         "reference (`renderer.render_reference`: per-pixel float64 ray-cell clipping, Gauss-Legendre "
         "quadrature of the continuous transfer function, no table): RMSE and maximum over all pixels "
         "and the four premultiplied channels, in 1/255. Ours and the references are computed at the "
         "same size as the timed frame (orthographic references in bands of "
         f"{TILE_ROWS} rows with exactly the full image's rays). Every scene's transfer function is "
         "viridis with one narrow opaque band (`opacity=\"band\"`), the case where the table's "
         "resolution matters; the *narrow-* scenes (`bench/speed_vs_error_narrow.py`) have a "
         "1 %-wide opaque band holding a 0.1 %-wide colour step instead, of optical depth ~2 "
         "across, and the *deep-* scene the same band of optical depth ~50 across (cells of high "
         "optical depth: the table's weak case). Cells the band makes "
         "invisible are culled (`n drawn`).",
         "",
         "Default: planes fragment, RGBA32F, table 128x128x64 with the *auto* length axis "
         "(linear or log, whichever interpolates the opacity 1 - exp(-d L) more closely for "
         "extinctions d up to the transfer function's tau_max over the lengths up to the mesh's "
         "longest edge; linear on a tie; and the fewest of 64, 80, ..., 128 length layers, within "
         "GL_MAX_3D_TEXTURE_SIZE, whose opacity interpolation error between layers is at most "
         "0.03/255) and the *auto* scalar axis (segments clipped to the range where the transfer function has "
         "extinction; even texels over that range -- the *support* axis -- at the fewest of res_s, "
         "1.25 res_s, ..., 2 res_s (128 to 256 for the default; at most 256) that smear it by at "
         "most 2/255 of its largest extinction, texels on its control points -- the *pieces* axis, "
         "at res_s -- only where even 2 res_s smear it; an explicit axis keeps res_s, and a row's "
         "name gives the table asked for; on the log length axis the shortest length where the "
         "optical depth at tau_max is 0.02, within 1/1000..1/100 of the longest; the axis and "
         "resolution each scene's default took are named under its table; *uniform axis*: even texels over the field's whole range, the "
         "default before the support clipping), exact sort "
         "(`Sorter.sort(mode=\"exact\", grid=PixelGrid.from_camera(cam, w, h))`), point sprites. "
         "Each other row changes one axis (column *varies*) unless it is a *combo*. Sorts: *mpvo* = "
         "adjacency graph only; *centroid* = argsort of the cell centroids' depth along the view "
         "direction (VTK's vtkCellCenterDepthSort, also used in perspective); *none* = mesh order. "
         "*quads* = every cell through the geometry-shader quad path (`max_point_size = 0`). "
         "Footprints (the cells that fit a point sprite): *sprite footprint* = each drawn as its "
         "bounding square (the paper's); *hull footprint* = each drawn as the hull of its projection; "
         f"the default's *auto* takes the hull for cells whose sprite is at least {HULL_MIN_SIZE:.0f} "
         "pixels wide and, "
         "where those hold at least half of the sprite pixels, for every fitting cell; *no hull "
         "majority* = the size rule alone (`Renderer.hull_majority = False`); column *hull* = cells "
         "drawn with the hull. "
         "*no field offset* = the field uploaded to float32 as it is (`Renderer.field_offsets = "
         "False`), where the default subtracts the middle of its range first under a linear "
         "function (and shifts every value in field units the shader compares it with). "
         "*per-fragment pieces* = no table: the fragment stage integrates the transfer "
         "function's linear pieces each segment crosses (`Renderer(integration=\"pieces\")`, "
         "`renderer/pieces.py`); the default's *auto* integration takes the table or these pieces "
         "per scene from 4096 segments of the visible cells: the pieces for speed where the "
         "function needs no quadrature and the segments cross at most "
         f"{FAST_CROSSINGS:g} of its control points on average, else the table probed on them "
         "against the exact integral, the pieces where the largest 1 % of its errors average "
         f"more than {255 * TAIL_TOLERANCE:.3g}/255 "
         "(`renderer/integration_choice.py`); *table integration* = the table whatever its error, "
         "as every row that asks for another table (resolution, scalar or length axis) draws "
         "with the table it asks for. "
         "Peers: VTK's unstructured-grid volume mappers on the same scene, camera and size "
         f"(`bench/vtk_peer.py`), each in its own process, skipped above {report['peer_cap']:.0f} s "
         "per frame. ★ = on the Pareto front (frame time and RMSE, ours and peers together). "
         "*= default* in the front column marks the default's twins: configurations that build "
         "exactly the default's table (same resolution, scalar axis, length axis and lengths) with "
         "every other setting the same, or running the same code on the scene's mesh (on a convex "
         "mesh the exact sort is the MPVO sort: `Sorter.sort` adds no boundary edges there; a "
         "footprint request that drew the same cells with the same footprints in the same draw "
         "calls; the integration the default took, asked for), and so render the same image; "
         "they differ from the "
         "default in frame time by measurement noise only, so they are shown but are not counted "
         "as dominating the default, not placed on the front and not listed as the fastest within "
         "1.1x. "
         "*vs default* = the configuration's frame time over the default's, with a 95 % "
         "bootstrap interval (`bench/speed_vs_error_stats.py`): the timed runs of all "
         "configurations take turns in rounds, and each resample draws whole rounds, the same "
         "rounds for both, so load that falls on a round cancels; *faster* / *slower* when the "
         "whole interval is below / above 1, otherwise the difference is within the noise. "
         "On a convex mesh the exact and the MPVO sort run the same code and are timed as one "
         "(each round's two runs averaged). *Dominating the default* in the summary lists the "
         "configurations with frame time and RMSE no worse than the default's by the medians, "
         "one of them better, and says whether each is faster beyond the noise.",
         "", f"Run: {report['date']}, {report['wall_s']:.0f} s in all"
         + (" (quick mode: 128^2 images, smaller meshes, fewer tables)." if report["quick"] else ".")
         + "".join(f" {line}" for line in report.get("merged", [])),
         "", "![speed vs error](speed_vs_error.png)", ""]
    L += summary_lines(report)
    for sc in report["scenes"]:
        ref = sc["reference"]
        L += [f"## {sc['name']}: {sc['n_tets']:,} tets, {sc['width']}x{sc['height']}", "",
              f"{sc['description']}. Field `{sc['field']}`, convex: {sc['convex']}. Reference "
              f"{'from cache' if ref['cached'] else 'computed'} ({ref['seconds']:.1f} s to compute"
              f"{', in row bands' if ref['tiled'] else ''}); it covers {100 * ref['covered']:.0f} % "
              f"of the pixels, mean alpha {ref['mean_alpha']:.3f}. Topology {sc['topology_s']:.2f} s "
              "(once).", ""]
        si = dict(sorted(sc["sort_info"].items(), key=lambda kv: SORTS.index(kv[0])
                         if kv[0] in SORTS else len(SORTS)))
        sorts = ", ".join(f"{k} {_ms(v['seconds'])} ms" + (f" ({v['released']} released, "
                          f"{v['extra_edges']} extra edges)" if "released" in v else "")
                          for k, v in si.items())
        L += [f"Sort per view ({sc['sort_device']}): {sorts}.", ""]
        if sc.get("default_table"):
            L += [f"Default table: {sc['default_table']}.", ""]
        if sc.get("default_probe"):
            pr = sc["default_probe"]
            if pr.get("reason") == "speed":
                why = (f"for speed: a function without quadrature whose control points "
                       f"{pr['samples']:,} segments of visible cells cross {pr['crossings']:.2g} "
                       f"times on average, at most {FAST_CROSSINGS:g}; the table not probed")
            else:
                why = (f"the table probed on {pr['samples']:,} segments of visible cells: off by "
                       f"{pr.get('tail_255', float('nan')):.3g}/255 on the largest 1 %, the "
                       f"pieces above {255 * TAIL_TOLERANCE:.3g}/255; at most "
                       f"{pr['max_255']:.3g}/255")
            L += [f"Default integration: auto -> **{sc['default_integration']}** ({why}).", ""]
        L += ["| configuration | varies | frame ms | vs default (95 % interval) | sort ms | "
              "render ms | draw ms | RMSE/255 | max/255 | n drawn | quads | hull | table s | front |",
              "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|:-:|"]
        for r in sc["rows"]:
            L.append(f"| {r['name']} | {r['axis']} | {_ms(r['frame_s'])} | {_vs(r)} | "
                     f"{_ms(r['sort_s'])} | "
                     f"{_ms(r['render_s'])} | {_ms(r['draw_s'])} | {_fmt_err(r['rmse_255'])} | "
                     f"{_fmt_err(r['max_255'])} | {r['n_drawn']:,} | {r['n_quads']:,} | "
                     f"{_count(r.get('n_hull'))} | {r['table_s']:.2f} | "
                     f"{'= default' if r.get('twin') else '★' if r['pareto'] else ''} |")
        for p in sc["peers"]:
            if "skipped" in p:
                L.append(f"| {p['name']} | peer | skipped: {p['skipped']} | | | | | | | | | | | |")
            else:
                L.append(f"| {p['name']} | peer | {_ms(p['frame_s'])} | | | | | "
                         f"{_fmt_err(p['rmse_255'])} | {_fmt_err(p['max_255'])} | | | | | "
                         f"{'★' if p['pareto'] else ''} |")
        L.append("")
        L += _noise_lines(sc)
        d = next((r for r in sc["rows"] if r["axis"] == "default"), None)
        if d is not None:
            L += ["Against the default (frame-time ratio, RMSE ratio): " + "; ".join(
                f"{r['name']} {r['frame_s'] / d['frame_s']:.2f}x, "
                f"{(r['rmse_255'] / d['rmse_255']) if d['rmse_255'] > 0 else float('nan'):.2f}x"
                + (" (twin)" if r.get("twin") else "")
                for r in sc["rows"] if r is not d) + ".", ""]
        said = {}
        for r in sc["rows"]:
            for w in r.get("warnings", []):
                said.setdefault(w, []).append(r["name"])
        for w, names in said.items():
            who = ", ".join(names) if len(names) <= 4 else f"{len(names)} configurations"
            L += [f"Renderer warning ({who}): \"{w}\"", ""]
        if sc["skipped"]:
            L += ["Skipped: " + "; ".join(f"{s['what']}: {s['reason']}" for s in sc["skipped"]) + ".", ""]
    if report["skipped_scenes"]:
        L += ["## Skipped scenes", ""] + [f"- {s['scene']}: {s['reason']}"
                                          for s in report["skipped_scenes"]] + [""]
    if report.get("peer_note"):
        L += ["## Peers", "", report["peer_note"], ""]
    return "\n".join(L)


def _vs(row):
    """A row's frame-time ratio to the default with its interval and verdict."""
    v = row.get("vs_default")
    if row.get("axis") == "default":
        return "1"
    if not v:
        return "—"
    word = {"faster": "faster", "slower": "slower", "same": "within noise"}[v["verdict"]]
    return f"{v['ratio']:.2f}x [{v['lo']:.2f}–{v['hi']:.2f}] {word}"


def _noise_lines(sc):
    """What the intervals say of the default's twins (the same work: a check
    of the statistic) and of the rows dominating the default."""
    L = []
    twins = [r for r in sc["rows"] if r.get("twin") and r.get("vs_default")]
    if twins:
        inside = sum(r["vs_default"]["lo"] <= 1.0 <= r["vs_default"]["hi"] for r in twins)
        ratios = [r["vs_default"]["ratio"] for r in twins]
        L.append(f"Noise check: the default's {len(twins)} twin(s) (the same work) measured "
                 f"{min(ratios):.2f}-{max(ratios):.2f}x the default's frame time; {inside} of "
                 f"{len(twins)} intervals contain 1.")
    runs = {len(r.get("render_runs", [])) for r in sc["rows"]}
    if runs - {0}:
        L.append(f"Timed rounds per configuration: {', '.join(str(n) for n in sorted(runs))}"
                 + (f"; sorts timed as one: {' and '.join(sc['pooled_sorts'])}."
                    if sc.get("pooled_sorts") else "."))
    dom = sc.get("dominating")
    if dom is not None:
        L.append("Dominating the default by the medians: " + (_dominating(dom) or "none") + ".")
    return L + [""] if L else []


def _dominating(dom):
    """The rows dominating the default, each with its ratio and whether it is
    faster beyond the noise (str, empty when none)."""
    out = []
    for x in dom:
        if x.get("lo") is None:
            out.append(f"{x['name']} ({x['ratio']:.2f}x)")
        else:
            out.append(f"{x['name']} ({x['ratio']:.2f}x [{x['lo']:.2f}–{x['hi']:.2f}], "
                       f"{'measurably faster' if x['measurably'] else 'within noise'})")
    return ", ".join(out)


def write_md(report, path):
    """Write :func:`markdown` of ``report`` to ``path`` atomically."""
    text = markdown(report)
    write_file(path, lambda f: f.write(text.encode()))


def readme_block(doc, key):
    """README blocks of a results document: ``table`` (the summary table)."""
    if key != "table":
        raise KeyError(f"speed_vs_error has no README block {key!r}")
    lines = summary_lines(doc["results"])
    return "\n".join(ln for ln in lines if not ln.startswith("## ")).strip() + "\n"


def summary_lines(report):
    """The summary table of the report: per scene, the default, the fastest of
    ours within 10 % of the default's RMSE, the most accurate of ours (the
    default's twins left out of both), each peer."""
    if not report["scenes"]:
        return []
    peers = [m for m in PEERS if any(p.get("peer") == m for sc in report["scenes"]
                                     for p in sc["peers"])]
    head = ("| scene | default: frame ms, RMSE | fastest within 1.1x the default's RMSE | "
            "most accurate | " + " | ".join(f"VTK {m}" for m in peers) + " | Pareto front | "
            "dominating the default |")
    L = ["## Summary", "", "Frame time in ms, RMSE in 1/255; peers as frame-time and RMSE ratios "
         "to our default; last column: the configurations with frame time and RMSE no worse than "
         "the default's by the medians, with the frame-time ratio's 95 % bootstrap interval.",
         "", head, "|" + "---|" * (6 + len(peers))]
    for sc in report["scenes"]:
        d = next((r for r in sc["rows"] if r["axis"] == "default"), None)
        if d is None:
            continue
        own = [r for r in sc["rows"] if not r.get("twin")]      # the default's twins left out
        ok = [r for r in own if r["rmse_255"] <= 1.1 * d["rmse_255"]]
        fast = min(ok, key=lambda r: r["frame_s"])
        best = min(own, key=lambda r: (r["rmse_255"], r["frame_s"]))
        cells = [sc["name"], f"{_ms(d['frame_s'])}, {_fmt_err(d['rmse_255'])}",
                 f"{fast['name']}: {_ms(fast['frame_s'])}, {_fmt_err(fast['rmse_255'])}",
                 f"{best['name']}: {_ms(best['frame_s'])}, {_fmt_err(best['rmse_255'])}"]
        for m in peers:
            p = next((p for p in sc["peers"] if p.get("peer") == m), None)
            if p is None:
                cells.append("—")
            elif "skipped" in p:
                cells.append("skipped")
            else:
                cells.append(f"{p['frame_s'] / d['frame_s']:.1f}x, "
                             f"{p['rmse_255'] / max(d['rmse_255'], 1e-12):.0f}x "
                             f"({_fmt_err(p['rmse_255'])})")
        cells.append(", ".join(sc["front"]))
        dom = sc.get("dominating")
        cells.append("—" if dom is None else (_dominating(dom) or "none: the default is on the front"))
        L.append("| " + " | ".join(cells) + " |")
    return L + [""]


_MARKERS = {"default": "*", "table": "o", "table axis": "<", "framebuffer": "s", "fragment": "^",
            "sort": "v", "primitive": "D", "footprint": ">", "integration": "d", "combo": "P"}


_PEER_MARKERS = {"projected": "X", "raycast": "h", "zsweep": "p"}


def plot(report, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    scenes = report["scenes"]
    if not scenes:
        return False
    n = len(scenes)
    cols = 2 if n > 1 else 1
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(7.2 * cols, 5.6 * rows), squeeze=False)
    for ax, sc in zip(axes.ravel(), scenes):
        pts = []
        for r in sc["rows"]:
            pts.append((r, "ours"))
        for p in sc["peers"]:
            if "skipped" not in p:
                pts.append((p, "peer"))
        seen = set()
        d_ms = next((1e3 * r["frame_s"] for r in sc["rows"] if r["axis"] == "default"), None)
        for r, kind in pts:
            x, y = 1e3 * r["frame_s"], max(r["rmse_255"], ERROR_FLOOR)
            v = r.get("vs_default")
            if v and d_ms:      # the frame time's 95 % interval against the default
                ax.plot([v["lo"] * d_ms, v["hi"] * d_ms], [y, y], color="tab:blue", alpha=0.35,
                        linewidth=1.0, zorder=1)
            if kind == "ours":
                lab = r["axis"] if r["axis"] not in seen else None
                seen.add(r["axis"])
                default = r["axis"] == "default"
                ax.scatter([x], [y], marker=_MARKERS.get(r["axis"], "o"), s=170 if default else 42,
                           color="tab:blue", edgecolor="gold" if default else "k",
                           linewidth=1.2 if default else 0.4, zorder=5 if default else 3,
                           label=f"tetsprite: {lab}" if lab else None)
            else:
                ax.scatter([x], [y], marker=_PEER_MARKERS.get(r.get("peer"), "X"), s=80,
                           color="tab:orange", edgecolor="k", linewidth=0.4, zorder=3,
                           label=r["name"])
                ax.annotate(r["name"], (x, y), xytext=(5, -10), textcoords="offset points",
                            fontsize=7, color="tab:orange")
        front = [r for r, _ in pts if r.get("pareto")]
        front.sort(key=lambda r: r["frame_s"])
        if front:
            fx = [1e3 * r["frame_s"] for r in front]
            fy = [max(r["rmse_255"], ERROR_FLOOR) for r in front]
            ax.step(fx, fy, where="post", color="k", linestyle="--", linewidth=1, zorder=2,
                    label="Pareto front")
            ours = [(r, x, y) for r, x, y in zip(front, fx, fy) if "peer" not in r]
            for k, (r, x, y) in enumerate(ours):
                ax.annotate(r["name"], (x, y), xytext=(6, 4 if k % 2 == 0 else -11),
                            textcoords="offset points", fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("frame time (ms): sort + render")
        ax.set_ylabel("RMSE vs exact reference (1/255)")
        ax.set_title(f"{sc['name']}: {sc['n_tets']:,} tets, {sc['width']}x{sc['height']}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="best")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    m = report["machine"]
    fig.suptitle(f"Speed vs error on {m['gl_renderer']}, {m['cpu_count']} CPU cores", fontsize=11)
    # half an inch at the top for the figure's title, above the panels' own
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.5 / fig.get_figheight()))
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return True




def merge_reports(report, path):
    """``report`` (a run of some scenes) with the other scenes of the results
    file ``path`` kept in their order, as measured then; ``report["merged"]``
    says which scenes were measured when.  A missing file merges nothing."""
    from . import report as bench_report
    try:
        old = bench_report.load(path)["results"]
    except ValueError as exc:
        log.warning("nothing to merge: %s", exc)
        return report
    if old.get("quick") != report["quick"]:
        raise SystemExit(f"speed_vs_error: --merge: {path} holds a "
                         f"{'quick' if old.get('quick') else 'full'} run; rerun every scene instead")
    new = {sc["name"]: sc for sc in report["scenes"]}
    for sc in old["scenes"]:
        sc.setdefault("run_date", old.get("date"))
    scenes = [new.pop(sc["name"], sc) for sc in old["scenes"]] + list(new.values())
    runs = {}
    for sc in scenes:
        runs.setdefault(sc.get("run_date") or report["date"], []).append(sc["name"])
    merged = dict(report, scenes=scenes)
    merged["merged"] = [] if len(runs) < 2 else [
        "Scenes measured in separate runs (each with the configurations of its time): "
        + "; ".join(f"{', '.join(names)} on {date}" for date, names in sorted(runs.items())) + "."]
    return merged
