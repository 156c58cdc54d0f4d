"""The cost of a cycle release: every cell word read back and scanned on the
host, against the candidates listed on the device (kernels/release.cl).

A synthetic successor table per size (--sizes cells): a chain-like DAG (each
cell precedes the cells 1, 37 and 1301 further) plus --back back edges 1 to
2000 cells long, each closing a cycle, so that the search releases about
one cell per back edge.  For the one-worker and the owner search, the two
release paths take turns run by run (each run the whole search, after one
warm-up run each); per path the median milliseconds per release, and
whether the two paths gave the same order.  Sizes below
``release_cl.DEVICE_MIN_CELLS`` use the host path by default.

Writes bench/results/release_cost.{json,md} (schema: bench/report.py).
"""

import argparse
import statistics
import time

import numpy as np

from ..sorter.device import get_env, opencl_available
from ..sorter.release_cl import DEVICE_MIN_CELLS, ReleaseFinder
from . import report, results_dir, round_order

DRIVERS = ("single", "owners")
PATHS = ("host", "device")


def back_edged_dag(m, n_back, seed=0, steps=(1, 37, 1301), back=(1, 2000)):
    """(nbr (m, 4) int32, succ (m,) uint8, indeg (m,) int32, depth (m,) float64):
    cell u precedes u + s for each of ``steps`` (slots 0-2); ``n_back`` cells
    beyond the longest back edge get a fourth successor ``back[0]`` to
    ``back[1]`` cells earlier (slot 3), closing cycles; ``depth`` is the depth
    key of the releases, increasing with the cell id (the DAG's own order)."""
    rng = np.random.default_rng(seed)
    nbr = np.full((m, 4), -1, np.int32)
    succ = np.zeros(m, np.uint8)
    indeg = np.zeros(m, np.int32)
    u = np.arange(m)
    for j, off in enumerate(steps):
        v = u + off
        ok = v < m
        nbr[ok, j] = v[ok]
        succ[ok] |= np.uint8(1 << j)
        np.add.at(indeg, v[ok], 1)
    src = rng.choice(np.arange(back[1], m), n_back, replace=False)
    nbr[src, 3] = src - rng.integers(back[0], back[1], n_back)
    succ[src] |= np.uint8(8)
    np.add.at(indeg, nbr[src, 3], 1)
    return nbr, succ, indeg, np.linspace(0.0, 1.0, m)


def measure(m, n_back, repeat):
    """One size: {driver: {path: {"ms_per_release", "runs"}, "released", "same_order"}}."""
    from ..sorter.opencl import BfsBuffers
    env = get_env()
    nbr, succ, indeg, depth = back_edged_dag(m, n_back)

    def key(cells):
        return depth[cells]

    row = {"cells": m, "back_edges": n_back, "default_path": "device" if m >= DEVICE_MIN_CELLS
           else "host", "drivers": {}}
    for driver in DRIVERS:
        runs = {}
        for path in PATHS:
            b = BfsBuffers(env, nbr, strategy=driver)
            b.releases = ReleaseFinder(env, m, min_cells=0 if path == "device" else m + 1)
            runs[path] = b
        times, orders, released = {p: [] for p in PATHS}, {}, {}
        for k in range(repeat + 1):
            for i in round_order(len(PATHS), k):
                path = PATHS[i]
                b = runs[path]
                b.upload(succ, indeg)
                t0 = time.perf_counter()
                order, starts, rel, _ = b.run(key)
                dt = time.perf_counter() - t0
                if k:
                    times[path].append(dt / max(rel, 1))
                orders[path], released[path] = (order, starts), rel
        same = (released["host"] == released["device"]
                and np.array_equal(orders["host"][1], orders["device"][1])
                and all(set(orders["host"][0][a:z].tolist()) == set(orders["device"][0][a:z].tolist())
                        for a, z in zip(orders["host"][1][:-1], orders["host"][1][1:])))
        row["drivers"][driver] = {
            "released": int(released["host"]), "same_order": bool(same),
            **{p: {"ms_per_release": 1e3 * statistics.median(times[p]), "runs": len(times[p])}
               for p in PATHS}}
    return row


def markdown(results):
    lines = ["# Cycle releases: host scan against the device's candidates", "",
             f"Synthetic successor tables (a DAG plus back edges closing cycles); each run is one "
             f"whole search; median ms per release of {results['repeat']} runs after a warm-up, "
             f"the two paths taking turns in an order shuffled each round. *default*: the path "
             f"`ReleaseFinder` takes at that size (the device from {DEVICE_MIN_CELLS:,} cells).",
             "", "| cells | search | releases | host read, ms/release | device list, ms/release "
             "| host / device | default | same order |", "|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        for driver, d in r["drivers"].items():
            h, v = d["host"]["ms_per_release"], d["device"]["ms_per_release"]
            lines.append(f"| {r['cells']:,} | {driver} | {d['released']:,} | {h:.2f} | {v:.2f} | "
                         f"{h / v:.2f}× | {r['default_path']} | {'yes' if d['same_order'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def readme_block(doc, key):
    """README Markdown from a results document: key "table"."""
    if key != "table":
        raise KeyError(f"release_cost has the README block 'table', not {key!r}")
    return "\n".join(markdown(doc["results"]).splitlines()[4:]) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+",
                   default=[30_000, 60_000, 90_000, 125_000, 250_000, 1_000_000])
    p.add_argument("--back", type=int, default=200, help="back edges per table")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    if not opencl_available():
        raise SystemExit("release_cost needs an OpenCL device")
    results = {"repeat": a.repeat, "rows": [measure(m, a.back, a.repeat) for m in a.sizes]}
    _, md = report.write(a.out, "release_cost", results, markdown(results),
                         report.environment(gl=None))
    print(open(md).read())


if __name__ == "__main__":
    main()
