"""The Markdown tables, README blocks and plot of :mod:`tetsprite.bench.sort_throughput`."""

ROOF_BPS = 24e9     # memory bandwidth the roofs assume (bytes/s)

PAPER = {  # Table 1 of Carrard & Juliachs 2006 (sorted nodes/s)
    40: {"nodes": 0.32e6, "cpu_gpu": 2.6e6, "software": 5.1e6},
    50: {"nodes": 0.63e6, "cpu_gpu": 2.8e6, "software": 4.6e6},
    59: {"nodes": 1.03e6, "cpu_gpu": 3.4e6, "software": 4.1e6},
    70: {"nodes": 1.72e6, "cpu_gpu": 1.3e6, "software": 3.7e6},
}

NAMES = ("opencl_auto", "opencl_single", "opencl_owners", "opencl_persistent",
         "opencl_renum_single", "opencl_renum_owners", "c_kahn_1thread",
         "c_omp_2threads", "numpy", "vtk_cell_center_depth_sort")
OPENCL = [n for n in NAMES if n.startswith("opencl")]
DEFAULT_ENGINES = [n for n in OPENCL if n != "opencl_persistent"]


def _ratio(res, a, b="c_kahn_1thread"):
    return res[b]["total"] / res[a]["total"] if a in res and b in res else float("nan")


def _levels(res):
    for n in NAMES:
        if n in res and "levels" in res[n]:
            return int(res[n]["levels"])
    return 0


def table_md(results):
    """The per-view table: ms/view (M tets/s) per engine and the ratios to C."""
    rows = results["rows"]
    names = [k for k in NAMES if any(k in r["results"] for r in rows)]
    ratios = [n for n in OPENCL + ["c_omp_2threads"] if n in names]
    out = ["| mesh | tets | t_topology (s, once) | levels | " +
           " | ".join(f"{n} ms/view (M tets/s)" for n in names) + " | " +
           " | ".join(f"{n} / C Kahn" for n in ratios) + " |",
           "|---" * (4 + len(names) + len(ratios)) + "|"]
    for r in rows:
        res = r["results"]
        cells = [f"{res[n]['total'] * 1e3:.1f} ({res[n]['Mtets_per_s']:.1f})" if n in res else "—"
                 for n in names]
        out.append(f"| {row_label(r)} | {r['tets'] / 1e6:.2f}M | {r['t_topology']:.2f} | "
                   f"{_levels(res)} | " + " | ".join(cells) + " | " +
                   " | ".join(f"{_ratio(res, n):.2f}×" for n in ratios) + " |")
    return "\n".join(out) + "\n"


def row_label(r):
    return f"{r['grid']}³" if isinstance(r["grid"], int) else str(r["grid"])


def launch_md(rows):
    """One line: the launch overhead and the owner search's balance per grid."""
    parts = []
    for r in rows:
        o = r.get("owners")
        if o:
            vs = o["views"]
            parts.append(f"{row_label(r)}: blocks of 2^{o['own_shift']} ids, cells in partition 1 "
                         + "/".join(f"{v['share_p1']:.2f}" for v in vs) + ", level balance "
                         + "/".join(f"{v['balance']:.2f}" for v in vs) + ", decrements sent "
                         "across " + "/".join(f"{v['cross_per_cell']:.2f}" for v in vs) +
                         " per cell, level tasks run by the other worker " +
                         "/".join(f"{v.get('stolen_share', float('nan')):.2f}" for v in vs) +
                         ", polls per level " +
                         "/".join(f"{v.get('polls_per_level', float('nan')):.0f}" for v in vs))
    launch = [f"{row_label(r)} {r['launch_us']:.0f} µs" for r in rows if "launch_us" in r]
    out = ("Owner-partitioned search on the renumbered cells (two views): " + "; ".join(parts)
           + "." if parts else "")
    if launch:
        out += (" " if out else "") + ("Empty-kernel launch + wait on this device: "
                                        + ", ".join(launch) + ".")
    return out


def stages_md(results):
    """Per-stage times against their memory roofs (bytes moved / ROOF_BPS)."""
    out = ["| mesh | engine | orient | successors | BFS | total | roof orient | "
           "roof successors | roof BFS |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        roof = r["roof_s"]
        for name in OPENCL + ["c_kahn_1thread", "c_omp_2threads"]:
            o = r["results"].get(name)
            if not o:
                continue
            out.append(f"| {row_label(r)} | {name} | {o['orient'] * 1e3:.2f} | "
                       f"{o['successors'] * 1e3:.2f} | {o['bfs'] * 1e3:.2f} | "
                       f"{o['total'] * 1e3:.2f} | {roof['orient'] * 1e3:.2f} | "
                       f"{roof['successors'] * 1e3:.2f} | {roof['bfs'] * 1e3:.2f} |")
    return "\n".join(out) + "\n"


def _auto_counts(rows):
    parts = []
    for r in rows:
        c = r.get("auto_strategies")
        if c:
            parts.append(f"{row_label(r)} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    return "; ".join(parts) or "not recorded"


def markdown(results):
    rows = results["rows"]
    r0 = rows[0]
    out = ["# Sort throughput", "",
           f"C baseline: {results['cc']} -O3, one thread, on the input numbering (the "
           "yardstick). c_omp_2threads: a diagnostic, not a yardstick: the same algorithm as a "
           "2-thread OpenMP loop (orient and successors as parallel loops; each level split in "
           "two static halves, relaxed atomic decrements, a private append buffer per thread, "
           "concatenated at the level barrier), also on the input numbering: what these two cores "
           f"do with plain compiled code. Median of {results['repeat']} runs after warm-up, two "
           "alternating view directions, the engines taking turns run by run, each run's turn "
           "starting one engine later, each timed run right after an untimed run of the same "
           "engine and view (so that no engine is timed after another's work). Per-view time = "
           "orient + successors + search + mapping the order to the user's ids + read-back. "
           "OpenCL columns, on the same device: opencl_auto: the default construction "
           "`Sorter(mesh)`, here the input numbering and search strategy "
           f"{r0.get('strategy', '?')!r} (renumbered: {r0.get('renumbered')}): the owner "
           "search or the one-worker search, whichever the last views measured faster, the "
           "other probed now and then (views run by each: " + _auto_counts(rows) + "); "
           "opencl_single / opencl_owners / "
           "opencl_persistent: the input numbering, kernels 1 and 2 apart, one worker with plain "
           "loads and stores / two workers each owning the in-degrees of alternate blocks of cell "
           "ids, no atomics / workers claiming chunks with atomics (the state before "
           "renumbering); opencl_renum_*: cells renumbered once along a Morton curve of their "
           "centroids (`Sorter(mesh, renumber=True)`), results in the user's ids. t_topology: "
           "`Sorter(mesh, renumber=True)` construction (renumbering + topology of the renumbered "
           "mesh); t_topology_input in the JSON: the topology of the input numbering alone "
           "(what `Sorter(mesh)` builds).",
           "", launch_md(rows), "",
           table_md(results), "",
           f"Stages (ms, median) against their memory roofs (bytes moved at "
           f"{ROOF_BPS / 1e9:.0f} GB/s):", "",
           stages_md(results), "",
           "| mesh | topology B/tet | per-view B/tet | process peak RSS |", "|---|---|---|---|"]
    for r in rows:
        out.append(f"| {row_label(r)} | {r['topology_B_per_tet']:.1f} | "
                   f"{r['per_view_B_per_tet']:.1f} | {r['peak_rss_B'] / 2**30:.2f} GiB |")
    viol = [r for r in rows if "vtk_violations" in r]
    if viol:
        out += ["", "VTK's centroid depth sort is approximate: interior-face constraints it "
                "violates on these grids (first view): " +
                ", ".join(f"{row_label(r)}: {r['vtk_violations']} of {r['interior_faces']}" for r in viol)
                + ". Ours: 0 (checked by `check_order`)."]
    out += ["", "The paper (Xeon 3 GHz + GeForce 6800 GT, 2006), sorted nodes/s: software BFS "
            "3.7–5.1 M, CPU-GPU 1.3–3.4 M (Table 1)."]
    return "\n".join(out) + "\n"


def readme_block(doc, key):
    """README Markdown from a results document: key "table" (per view) or
    "stages" (per stage, with the roofs)."""
    results = doc["results"]
    if key == "table":
        return table_md(results)
    if key == "stages":
        return stages_md(results)
    raise KeyError(f"sort_throughput has README blocks 'table' and 'stages', not {key!r}")


def plot(results, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot (pip install .[bench])")
        return
    rows = [r for r in results["rows"] if row_label(r).endswith("³")]      # the grids
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, style in [("opencl_auto", "*-"), ("opencl_renum_single", "o-"),
                        ("opencl_renum_owners", "o:"),
                        ("opencl_single", "o--"), ("opencl_owners", "d:"),
                        ("opencl_persistent", "d--"), ("c_kahn_1thread", "s-"),
                        ("c_omp_2threads", "s:"), ("numpy", "^-"),
                        ("vtk_cell_center_depth_sort", "x--")]:
        xs = [r["tets"] / 1e6 for r in rows if name in r["results"]]
        ys = [r["results"][name]["Mtets_per_s"] for r in rows if name in r["results"]]
        if xs:
            ax.plot(xs, ys, style, label=name)
    ax.plot([PAPER[k]["nodes"] / 1e6 for k in PAPER], [PAPER[k]["software"] / 1e6 for k in PAPER],
            "k:", label="paper, software BFS (2006)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("tetrahedra (millions)")
    ax.set_ylabel("sorted M tets/s per view")
    ax.set_title("Visibility sort throughput, " + results["machine"])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
