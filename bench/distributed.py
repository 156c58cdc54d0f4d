"""Distributed sort-last rendering: time per stage, memory and bytes for P ranks.

For P = 1, 2, 3, 4 (and P = 4 once more with direct send instead of binary
swap) the benchmark starts ``mpiexec -n P`` on two generated meshes (the
seismic grid, 5 tets per hex, whose k-d planes run through vertex layers and
cut nothing; a Delaunay ball of random points, where every plane cuts cells)
and one orbit view, every rank rendering its
k-d tree piece; it records per rank the cells after clipping, the time of
every stage (rank 0: read, partition, clip, scatter; every rank: setup,
topology, sort, render, composite; sort, render and composite are medians of
warm repeats), the peak resident memory, the bytes it sent while
compositing, and the error of the composited image against P = 1's.

On a machine with fewer cores than ranks the ranks share the cores
(oversubscribed): the times then show the work per rank and its balance, not
a speed-up.  Results: ``bench/results/distributed.{json,md}``.

    python -m tetsprite.bench.distributed [--n 40] [--size 512x512] [--ranks 1,2,3,4]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from . import report, results_dir

__all__ = ["main", "readme_block", "markdown"]

NAME = "distributed"
MESHES = {"grid": "seismic grid", "ball": "Delaunay ball"}


def delaunay_ball(n):
    """A Delaunay mesh of about ``5 n^3`` tets: random points in the unit ball
    (and on its sphere), with the seismic field; every k-d plane cuts cells."""
    from scipy.spatial import Delaunay
    from ..sorter import TetMesh
    from ..sorter.samples import seismic_field
    rng = np.random.default_rng(7)
    k = max(int(5 * n ** 3 / 6.5), 20)
    d = rng.standard_normal((k, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    pts = np.vstack([d * rng.random((k, 1)) ** (1 / 3), d[: max(k // 20, 8)]])
    pts = 0.5 + 0.5 * pts
    return TetMesh(pts, Delaunay(pts).simplices, {"seismic": seismic_field(pts)},
                   drop_degenerate=True)


def _worker(a):
    """Runs on every rank (``--worker``)."""
    from ..distributed import mpi_comm_world, render
    from ..sorter import Camera, seismic_grid
    comm = mpi_comm_world()
    w, h = (int(x) for x in a.size.split("x"))
    mesh, cam = None, None
    t0 = time.perf_counter()
    if comm.rank == 0:
        mesh = seismic_grid(a.n) if a.mesh == "grid" else delaunay_ball(a.n)
        cam = Camera.orbit(mesh, 30.0, 20.0)
    t_make = time.perf_counter() - t0
    res = render(comm, mesh, "seismic", None, cam, (w, h), method=a.method, repeats=a.repeats)
    sys.stderr.write(res.stats.line() + "\n")
    sys.stderr.flush()
    if comm.rank == 0:
        np.save(a.worker + ".npy", res.image)
        doc = {"mesh": a.mesh, "P": comm.size, "method": res.method, "bytes_per_pixel": res.bytes_per_pixel,
               "n_cut": res.n_cut, "n_cells": res.n_cells_input, "make_mesh_s": t_make,
               "ranks": [{"rank": s.rank, "n_cells": s.n_cells, "timings": s.timings,
                          "bytes_sent": s.bytes_sent, "peak_rss": s.peak_rss}
                         for s in res.all_stats]}
        with open(a.worker + ".json", "w") as f:
            json.dump(doc, f)
    return 0


def _mpiexec():
    return shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")


def _run(p, method, a, folder):
    base = os.path.join(folder, f"{a.mesh}-p{p}-{method}")
    cmd = [_mpiexec(), "-n", str(p), sys.executable, "-m", "tetsprite.bench.distributed",
           "--worker", base, "--mesh", a.mesh, "--n", str(a.n), "--size", a.size, "--method", method,
           "--repeats", str(a.repeats)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
    if r.returncode != 0:
        raise RuntimeError(f"mpiexec -n {p} failed: {r.stderr.strip()[-2000:]}")
    with open(base + ".json") as f:
        doc = json.load(f)
    doc["wall_s"] = time.perf_counter() - t0
    doc["image"] = np.load(base + ".npy")
    sys.stderr.write(r.stderr)
    return doc


def _summary(doc, ref):
    ranks = doc["ranks"]

    def mx(key):
        return max(r["timings"].get(key, 0.0) for r in ranks)

    t0 = ranks[0]["timings"]
    cells = [r["n_cells"] for r in ranks]
    from ..renderer.image import image_error
    err = image_error(doc["image"], ref) if ref is not None else {"rmse_255": 0.0, "max_255": 0.0}
    return {
        "mesh": doc["mesh"], "P": doc["P"], "method": doc["method"], "n_cells": doc["n_cells"], "n_cut": doc["n_cut"],
        "cells_min": min(cells), "cells_max": max(cells),
        "partition_s": t0.get("partition", 0.0), "clip_s": t0.get("clip", 0.0),
        "scatter_s": mx("scatter"), "setup_s": mx("setup"), "topology_s": mx("topology"),
        "sort_s": mx("sort"), "render_s": mx("render"), "composite_s": mx("composite"),
        "frame_s": max(r["timings"]["sort"] + r["timings"]["render"] for r in ranks) + mx("composite"),
        "bytes_per_pixel": doc["bytes_per_pixel"],
        "rss_rank0_MiB": ranks[0]["peak_rss"] / 2**20,
        "rss_other_MiB": max((r["peak_rss"] for r in ranks[1:]), default=0) / 2**20,
        "rmse_255": err["rmse_255"], "max_255": err["max_255"], "ranks": ranks,
    }


def markdown(results):
    """The results as a Markdown table (also the README block)."""
    rows = results["rows"]
    tiny_cells = 5 * 4 ** 3
    sizes = ", ".join(f"{MESHES[m]} {r['n_cells']:,} tets" for m, r in
                      {r["mesh"]: r for r in rows}.items())
    out = [f"{sizes}; {results['size']}, one orbit view; {results['cores']} cores (P > "
           f"{results['cores']} is oversubscribed); sort, render and composite: median of "
           f"{results['repeats'] - 1} warm repeats; times in ms, the slowest rank; topology "
           f"includes building the sort engine; a rank holding a {tiny_cells}-tet mesh peaks at "
           f"{results['rss_baseline_MiB']:.0f} MiB (interpreter, libraries, GL and OpenCL).", "",
           "| mesh | P | composite | cells per rank | cut | partition + clip | topology | sort | render "
           "| composite | frame | B/pixel | RSS rank 0 / others (MiB) | error vs P=1 (RMSE / max, 1/255) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ms = {k: r[k] * 1e3 for k in ("partition_s", "clip_s", "topology_s", "sort_s", "render_s",
                                       "composite_s", "frame_s")}
        others = f"{r['rss_other_MiB']:.0f}" if r["P"] > 1 else "—"
        out.append(f"| {r['mesh']} | {r['P']} | {r['method']} | {r['cells_min']:,}–{r['cells_max']:,} | "
                   f"{r['n_cut']:,} | {ms['partition_s'] + ms['clip_s']:.0f} | "
                   f"{ms['topology_s']:.0f} | {ms['sort_s']:.0f} | {ms['render_s']:.0f} | "
                   f"{ms['composite_s']:.1f} | {ms['frame_s']:.0f} | {r['bytes_per_pixel']:.1f} | "
                   f"{r['rss_rank0_MiB']:.0f} / {others} | "
                   f"{r['rmse_255']:.3f} / {r['max_255']:.3f} |")
    return "\n".join(out) + "\n"


def readme_block(doc, key):
    """README block ``key`` ("table") from the results document."""
    if key != "table":
        raise KeyError(f"no README block {key!r} in {NAME}")
    return markdown(doc["results"])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=40, help="size: about 5 n^3 tets")
    p.add_argument("--meshes", default="grid,ball", help="of: grid, ball")
    p.add_argument("--mesh", default="grid", help=argparse.SUPPRESS)
    p.add_argument("--size", default="512x512")
    p.add_argument("--ranks", default="1,2,3,4")
    p.add_argument("--repeats", type=int, default=4, help="views per run (the first is warm-up)")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per mpiexec run")
    p.add_argument("--out", default=str(results_dir()))
    p.add_argument("--method", default="auto", help=argparse.SUPPRESS)
    p.add_argument("--worker", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        return _worker(a)
    if _mpiexec() is None:
        print("mpiexec not found: pip install 'tetsprite[mpi]'")
        return 1
    runs = [(int(x), "auto") for x in a.ranks.split(",")]
    if 4 in dict(runs):
        runs.append((4, "direct-send"))
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        # the memory of a rank with (almost) no mesh: interpreter, libraries, GL, OpenCL
        n, a.n, a.mesh = a.n, 4, "grid"
        tiny = _run(1, "auto", a, folder)
        a.n = n
        baseline = tiny["ranks"][0]["peak_rss"] / 2**20
        for mesh in a.meshes.split(","):
            a.mesh, ref = mesh, None
            for n_ranks, method in runs:
                doc = _run(n_ranks, method, a, folder)
                if ref is None and n_ranks == 1:
                    ref = doc["image"]
                rows.append(_summary(doc, ref))
                print(f"{mesh} P={n_ranks} {rows[-1]['method']}: frame "
                      f"{rows[-1]['frame_s'] * 1e3:.0f} ms, wall {doc['wall_s']:.1f} s", flush=True)
    results = {"size": a.size, "n": a.n, "repeats": a.repeats, "cores": os.cpu_count(),
               "rss_baseline_MiB": baseline, "baseline": _summary(tiny, None), "rows": rows}
    env = report.environment(gl=True)
    report.write(a.out, NAME, results, markdown(results), env)
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
