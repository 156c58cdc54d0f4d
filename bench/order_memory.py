"""Where a sort's order lands: numpy's allocation against a mapping of its own.

Each view of the OpenCL sort returns a new (m,) int32 order, read from the
device into host memory (``BfsBuffers.allocate``).  From 32 MiB it is an
anonymous memory mapping of its own (:mod:`tetsprite.sorter.result_arrays`)
rather than ``np.empty``, which numpy advises the kernel to back with
transparent huge pages; a fault there can stall while the kernel assembles a
2 MiB page (where huge pages are on "madvise" with direct compaction).

For each grid (--grids, n^3 hexes, five tets a hex; default 130^3 and 150^3,
11M and 17M tets, whose orders are 42 and 64 MiB) the default ``Sorter``
sorts --views views of two alternating directions with each allocator, the
two taking turns view by view (which goes first swapped every two views),
after a warm-up of both; per allocator the median, 90th percentile and
largest wall time of a view, and the views over 1.5x the median.  The
machine's transparent huge page settings are recorded beside.

Writes bench/results/order_memory.{json,md} (schema: bench/report.py).
"""

import argparse
import statistics
import time

import numpy as np

from .. import sorter
from ..sorter.device import opencl_available
from ..sorter.result_arrays import MAPPED_MIN_BYTES, result_array
from ..sorter.samples import seismic_grid
from . import report, results_dir
from .sort_throughput import VIEWS
ALLOCATORS = {"numpy": lambda n, dtype: np.empty(n, dtype=dtype), "mapped": result_array}
_THP = "/sys/kernel/mm/transparent_hugepage/"


def thp_settings():
    """{"enabled", "defrag"}: the kernel's transparent huge page settings (the
    bracketed choice), or "unknown" where they cannot be read."""
    out = {}
    for key in ("enabled", "defrag"):
        try:
            with open(_THP + key) as f:
                text = f.read()
            out[key] = text[text.index("[") + 1:text.index("]")]
        except (OSError, ValueError):
            out[key] = "unknown"
    return out


def _summary(ms):
    med = statistics.median(ms)
    return {"median_ms": med, "p90_ms": float(np.percentile(ms, 90)), "max_ms": max(ms),
            "over_1_5x": sum(1 for t in ms if t > 1.5 * med), "views": len(ms)}


def measure(n, views):
    """One grid: {"n", "tets", "order_MiB", "allocators": {name: summary}}."""
    mesh = seismic_grid(n)
    s = sorter.Sorter(mesh, backend="opencl")
    bfs = s.engine.bfs
    for alloc in ALLOCATORS.values():           # warm-up, both directions
        bfs.allocate = alloc
        for v in VIEWS:
            s.sort(view_dir=v, mode="mpvo")
    runs = {name: [] for name in ALLOCATORS}
    names = list(ALLOCATORS)
    for i in range(views):
        for name in (names if i % 4 < 2 else names[::-1]):
            bfs.allocate = ALLOCATORS[name]
            t0 = time.perf_counter()
            res = s.sort(view_dir=VIEWS[i % 2], mode="mpvo")
            runs[name].append(1e3 * (time.perf_counter() - t0))
            del res
    bfs.allocate = result_array
    m = mesh.n_cells
    return {"n": n, "tets": m, "order_MiB": 4 * m / 2 ** 20,
            "allocators": {k: dict(_summary(v), runs_ms=v) for k, v in runs.items()}}


def markdown(results):
    thp = results["thp"]
    lines = ["# Where the order lands: numpy's allocation or a mapping of its own", "",
             f"The default `Sorter`'s per-view wall time, {results['views']} views per allocator "
             f"of two alternating directions, the two allocators taking turns view by view. "
             f"*numpy*: `np.empty` (numpy advises huge pages from 4 MiB); *mapped*: "
             f"`sorter.result_arrays.result_array`, a private anonymous mapping from "
             f"{MAPPED_MIN_BYTES // 2 ** 20} MiB (the default). Transparent huge pages: "
             f"enabled [{thp['enabled']}], defrag [{thp['defrag']}].", "",
             "| grid | tets | order MiB | allocator | median ms | p90 ms | max ms | "
             "views over 1.5× the median |", "|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        for name, a in r["allocators"].items():
            lines.append(f"| {r['n']}³ | {r['tets'] / 1e6:.1f}M | {r['order_MiB']:.0f} | {name} | "
                         f"{a['median_ms']:.0f} | {a['p90_ms']:.0f} | {a['max_ms']:.0f} | "
                         f"{a['over_1_5x']} of {a['views']} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grids", type=int, nargs="+", default=[130, 150])
    p.add_argument("--views", type=int, default=24, help="views per allocator and grid")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    if not opencl_available():
        raise SystemExit("order_memory needs an OpenCL device")
    if a.views < 1:
        raise SystemExit("--views must be at least 1")
    results = {"views": a.views, "thp": thp_settings(), "rows": []}
    for n in a.grids:
        print(f"{5 * n ** 3:,} tets ({n}^3 hexes)", flush=True)
        results["rows"].append(measure(n, a.views))
    _, md = report.write(a.out, "order_memory", results, markdown(results),
                         report.environment(gl=None))
    print(open(md).read())


if __name__ == "__main__":
    main()
