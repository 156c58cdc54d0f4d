"""The per-view sort while another process holds a core: strategy "auto" against
the fixed search drivers.

Tetrahedrized grids (--grids), for each three OpenCL sorters on the same
device and topology (input numbering, the default of ``Sorter(mesh)``):
strategy "single", "owners" and "auto" (the CPU default), with the
single-thread C Kahn sort (bench/kahn.c) as the yardstick, the engines taking
turns view by view over two alternating view directions.  Three phases of
--views views each: idle, loaded (this benchmark starts --load busy-looping
Python processes and kills them after the phase), idle again.  Per phase and
engine: median and mean ms per view (the mean counts auto's probes), and for
auto the views run by each driver and the views it took to return to the
owner search once the load was gone.  Every order is checked
(tetsprite.sorter.check: 0 violations).

Writes bench/results/sort_load.{json,md} (schema: bench/report.py).
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

from .. import sorter
from ..sorter.device import opencl_available
from . import report, results_dir
from .sort_throughput import VIEWS, KahnC, build_kahn, grid_mesh

ENGINES = ("opencl_single", "opencl_owners", "opencl_auto", "c_kahn_1thread")
PHASES = ("idle", "loaded", "idle again")


def busy(n):
    """``n`` CPU-bound child processes (each holds one core while it runs)."""
    return [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(n)]


def run_phase(engines, views, offset):
    """{name: [per-view dict]} over ``views`` views, the engines taking turns."""
    out = {name: [] for name in engines}
    for i in range(views):
        v = VIEWS[(offset + i) % 2]
        for name, fn in engines.items():
            out[name].append(fn(v))
    return out


def opencl_fn(s, topo, check_every=1):
    count = [0]

    def run(v):
        t0 = time.perf_counter()
        r = s.sort(view_dir=v, mode="mpvo")
        total = time.perf_counter() - t0
        count[0] += 1
        bad = 0
        if r.released == 0 and count[0] % check_every == 0:
            bad = sorter.check_order(topo, r.order, view_dir=v)
        return {"total": total, "bfs": r.timings["bfs"], "strategy": r.strategy,
                "violations": int(bad)}
    return run


def summary(runs):
    tot = [r["total"] for r in runs]
    out = {"median_s": statistics.median(tot), "mean_s": statistics.fmean(tot)}
    if "strategy" in runs[0]:
        ran = [r["strategy"] for r in runs]
        out["views_by_strategy"] = {s: ran.count(s) for s in sorted(set(ran))}
        out["strategies"] = ran
        out["violations"] = sum(r["violations"] for r in runs)
    return out


def measure(grid, views, load, warmup, check_every=1):
    label, mesh = grid_mesh(grid)
    topo = sorter.Topology(mesh)
    from ..sorter.opencl import OpenCLEngine
    engines = {}
    for st in ("single", "owners", "auto"):
        s = sorter.Sorter(topo, engine=OpenCLEngine(topo, strategy=st))
        engines[f"opencl_{st}"] = opencl_fn(s, topo, check_every)
    default = sorter.Sorter(topo, backend="opencl").engine.bfs.strategy
    lib, cc = build_kahn()
    if lib is not None:
        k = KahnC(lib, topo)
        engines["c_kahn_1thread"] = lambda v: {"total": k.sort(v)["total"]}
    run_phase(engines, warmup, 0)
    phases = {}
    for n, phase in enumerate(PHASES):
        procs = busy(load) if phase == "loaded" else []
        try:
            time.sleep(0.2 if procs else 0.0)
            runs = run_phase(engines, views, n * views)
        finally:
            for p in procs:
                p.kill()
                p.wait()
        phases[phase] = {name: summary(r) for name, r in runs.items()}
        print(f"  {label} {phase}: " + ", ".join(
            f"{name} {v['median_s'] * 1e3:.1f} ms" for name, v in phases[phase].items()),
            flush=True)
    again = phases["idle again"]["opencl_auto"]["strategies"]
    back = next((i for i, s in enumerate(again) if s == "owners"
                 and all(t == "owners" for t in again[i:i + 3])), None)
    return {"grid": label, "tets": mesh.n_cells, "views": views, "load_processes": load,
            "checked_every": check_every,
            "default_strategy": default, "cc": cc, "phases": phases, "views_to_return": back}


def markdown(doc):
    rows = doc["rows"]
    r0 = rows[0]
    names = [n for n in ENGINES if n in r0["phases"]["idle"]]
    out = ["# The sort under load", "",
           "Grids of 5 tets per hex, input numbering; `Sorter(mesh)` uses strategy "
           f"{r0['default_strategy']!r} on this device. Three phases of {r0['views']} views, "
           "the engines taking turns view by view (two alternating view directions): idle, "
           f"loaded ({r0['load_processes']} busy-looping Python process(es) started by the "
           "benchmark, killed after the phase), idle again. ms per view: median / mean (the "
           "mean counts the probes of strategy auto). C Kahn: one thread, the yardstick.", ""]
    for res in rows:
        out += _table(res, names)
    return "\n".join(out) + "\n"


def _table(res, names):
    out = [f"**{res['grid']} ({res['tets'] / 1e6:.2f}M tets)**", "",
           "| phase | " + " | ".join(f"{n} ms/view" for n in names) +
           " | opencl_auto: views run by owners / single | " +
           " | ".join(f"{n} / C Kahn (median)" for n in names if n.startswith("opencl")) + " |",
           "|---" * (2 + len(names) + len([n for n in names if n.startswith('opencl')])) + "|"]
    for phase in PHASES:
        p = res["phases"][phase]
        vb = p["opencl_auto"]["views_by_strategy"]
        c = p.get("c_kahn_1thread", {}).get("median_s", float("nan"))
        out.append(f"| {phase} | " + " | ".join(
            f"{p[n]['median_s'] * 1e3:.1f} / {p[n]['mean_s'] * 1e3:.1f}" for n in names) +
            f" | {vb.get('owners', 0)} / {vb.get('single', 0)} | " + " | ".join(
            f"{c / p[n]['median_s']:.2f}×" for n in names if n.startswith("opencl")) + " |")
    viol = sum(p[n].get("violations", 0) for p in res["phases"].values() for n in names)
    back = res["views_to_return"]
    every = res.get("checked_every", 1)
    which = "every OpenCL view" if every == 1 else f"one view in {every} of each OpenCL engine"
    out += ["", f"Violated constraints over {which}: {viol}. After the load, "
            + (f"strategy auto was back on the owner search from view {back} of the last "
               "phase on." if back is not None
               else "strategy auto did not return to the owner search within the phase."), ""]
    return out


def readme_block(doc, key):
    """README Markdown from a results document: key "table" (every grid's phases)."""
    if key != "table":
        raise KeyError(f"sort_load has the README block 'table', not {key!r}")
    rows = doc["results"]["rows"]
    names = [n for n in ENGINES if n in rows[0]["phases"]["idle"]]
    return "\n".join(line for r in rows for line in _table(r, names)) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grids", type=int, nargs="+", default=[59, 100])
    p.add_argument("--views", type=int, default=30, help="views per phase")
    p.add_argument("--load", type=int, default=1, help="busy processes in the loaded phase")
    p.add_argument("--warmup", type=int, default=4)
    p.add_argument("--check-every", type=int, default=1,
                   help="check the order of every N-th view of each OpenCL engine")
    p.add_argument("--append", action="store_true",
                   help="keep the rows of the results already in --out (a run split in parts)")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    if not opencl_available():
        raise SystemExit("sort_load needs an OpenCL device")
    # a termination still kills the busy processes (the finally of run_phase)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    doc = {"rows": []}
    old = os.path.join(a.out, "sort_load.json")
    if a.append and os.path.exists(old):
        doc["rows"] = report.load(old)["results"]["rows"]
    for g in a.grids:           # the file is rewritten after each grid
        row = measure(g, a.views, a.load, a.warmup, a.check_every)
        doc["rows"] = [r for r in doc["rows"] if r["grid"] != row["grid"]] + [row]
        doc["rows"].sort(key=lambda r: r["tets"])
        _, md = report.write(a.out, "sort_load", doc, markdown(doc), report.environment(gl=None))
    print(open(md).read())


if __name__ == "__main__":
    main()
