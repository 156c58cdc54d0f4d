"""Sort throughput: the paper's Table 1 on this machine, with peers side by side.

For tetrahedrized grids (5 tets per hex) of 40^3 .. 70^3 hexes (0.32M-1.72M
tets; add --large for 100^3 and 150^3, 5M and ~17M) and random Delaunay
meshes (--meshes delaunay:N), two alternating view directions, this measures

  t_topology (once: renumbering + topology), t_orient, t_successors, t_bfs,
  levels, per-view total, sorted Mtets/s and memory per tet

for the OpenCL backend in several variants on the same device (the input
numbering or cells renumbered along a space-filling curve, each with the
one-worker and the owner-partitioned search; --engines chooses), the numpy
twin, a compiled single-thread Kahn sort on the input numbering
(bench/kahn.c, the yardstick), its 2-thread OpenMP twin (bench/kahn_omp.c, a
diagnostic) and VTK's approximate vtkCellCenterDepthSort when the vtk wheel
is installed.  Each stage is also set against its memory roof: the bytes it
must move at ROOF_BPS.  Each figure is the median of --repeat runs after one
warm-up run per view, the engines interleaved run by run, each timed run
right after an untimed one of the same engine and view.  A long run can be
split into parts that add their rows to one results file (--append).

Writes bench/results/sort_throughput.{json,md,png} (schema: bench/report.py).
"""

import argparse
import ctypes
import os
import platform
import shutil
import statistics
import subprocess
import time

import numpy as np

from .. import sorter
from ..sorter.device import opencl_available
from ..sorter.samples import grid_tets, seismic_field
from . import HERE, cache_dir, report, results_dir
from .sort_throughput_report import (  # noqa: F401  (readme_block: tetsprite.bench.readme)
    DEFAULT_ENGINES, ROOF_BPS, markdown, plot, readme_block, row_label,
)

VIEWS = [(0.3, 0.5, -0.8), (-0.6, 0.2, -0.7)]


def build_kahn():
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        return None, "no C compiler"
    out = os.path.join(cache_dir(), "build", "libkahn.so")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    src = os.path.join(HERE, "kahn.c")
    if not os.path.exists(out) or os.path.getmtime(out) < os.path.getmtime(src):
        subprocess.run([cc, "-O3", "-march=native", "-shared", "-fPIC", "-o", out, src], check=True)
    return ctypes.CDLL(out), cc


def build_omp():
    """bench/kahn_omp.c as a shared library (the 2-thread diagnostic), or None
    where the compiler has no OpenMP."""
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        return None
    out = os.path.join(cache_dir(), "build", "libkahn_omp.so")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    src = os.path.join(HERE, "kahn_omp.c")
    if not os.path.exists(out) or os.path.getmtime(out) < os.path.getmtime(src):
        r = subprocess.run([cc, "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC", "-o", out,
                            src], capture_output=True, text=True)
        if r.returncode:
            print(f"no OpenMP diagnostic ({cc} -fopenmp failed): {r.stderr.strip()[:200]}")
            return None
    return ctypes.CDLL(out)


class KahnC:
    """ctypes front of bench/kahn.c over a Topology's arrays."""

    def __init__(self, lib, topo):
        self.lib, self.topo = lib, topo
        m, nf = topo.n_cells, topo.n_interior
        self.dec = np.empty(nf, np.int8)
        self.indeg = np.empty(m, np.int32)
        self.succ = np.empty(m, np.uint8)
        self.order = np.empty(m, np.int32)
        self.levels = np.empty(m + 1, np.int32)
        self.secs = np.zeros(3)

    def sort(self, v):
        P = lambda a: a.ctypes.data_as(ctypes.c_void_p)  # noqa: E731
        t, nl = self.topo, ctypes.c_int()
        t0 = time.perf_counter()
        placed = self.lib.kahn_sort(t.n_interior, P(t.plane32), t.n_cells, P(t.cface), P(t.nbr),
                                    *(ctypes.c_float(x) for x in v), P(self.dec), P(self.indeg),
                                    P(self.succ), P(self.order), P(self.levels), ctypes.byref(nl),
                                    P(self.secs))
        total = time.perf_counter() - t0
        assert placed == t.n_cells
        return {"orient": self.secs[0], "successors": self.secs[1], "bfs": self.secs[2],
                "total": total, "levels": nl.value}


class VtkDepthSort:
    """VTK's vtkCellCenterDepthSort (what its projected tetrahedra mapper uses)."""

    def __init__(self, mesh):
        import vtk
        from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
        self.vtk = vtk
        ug = vtk.vtkUnstructuredGrid()
        pts = vtk.vtkPoints()
        pts.SetData(numpy_to_vtk(np.ascontiguousarray(mesh.local_points), deep=True))
        ug.SetPoints(pts)
        m = mesh.n_cells
        conn = numpy_to_vtkIdTypeArray(np.ascontiguousarray(mesh.tets.ravel().astype(np.int64)), deep=True)
        offs = numpy_to_vtkIdTypeArray(np.arange(0, 4 * m + 1, 4, dtype=np.int64), deep=True)
        ca = vtk.vtkCellArray()
        ca.SetData(offs, conn)
        ug.SetCells(vtk.VTK_TETRA, ca)
        self.sorter = vtk.vtkCellCenterDepthSort()
        self.sorter.SetInputData(ug) if hasattr(self.sorter, "SetInputData") else self.sorter.SetInput(ug)
        self.sorter.SetDirectionToFrontToBack()
        self.sorter.SetMaxCellsReturned(m)
        self.cam = vtk.vtkCamera()
        self.cam.ParallelProjectionOn()
        self.sorter.SetCamera(self.cam)
        self.radius = float(np.linalg.norm(np.ptp(mesh.local_points, axis=0)))
        self.m = m

    def sort(self, v):
        from vtk.util.numpy_support import vtk_to_numpy
        v = np.asarray(v, float) / np.linalg.norm(v)
        self.cam.SetFocalPoint(0, 0, 0)
        self.cam.SetPosition(*(-3 * self.radius * v))
        up = (0, 1, 0) if abs(v[1]) < 0.9 else (1, 0, 0)
        self.cam.SetViewUp(*up)
        self.cam.Modified()
        t0 = time.perf_counter()
        self.sorter.InitTraversal()
        parts = []
        while True:
            ids = self.sorter.GetNextCells()
            if ids is None or ids.GetNumberOfTuples() == 0:
                break
            parts.append(vtk_to_numpy(ids).copy())
        total = time.perf_counter() - t0
        self.last = np.concatenate(parts).astype(np.int32)
        assert len(self.last) == self.m
        return {"total": total}


def interleaved_medians(engines, repeat):
    """{name: {key: median}} over ``repeat`` runs, the engines taking turns
    (the turn starting one engine later each run); each timed run right
    after an untimed run of the same engine and view, so that no engine is
    timed after another's work.  Timed right after the engine before it in
    the turn, an engine paid for that engine's work, and rotating the turn
    keeps its cyclic order: the default Sorter, first in the list, always
    ran right after VTK's sort, the last, and measured 1.12x slower at 5M
    tets than the owner search it was running (a fixed turn), then
    0.92-0.95x the C loop at 17M tets where the owner search alone measured
    1.22-1.28x (200 ms a view over its stages' device time)."""
    for _, fn in engines:
        for v in VIEWS:      # warm-up, both views
            fn(v)
    runs = {name: [] for name, _ in engines}
    for i in range(repeat):
        k = i % len(engines)
        for name, fn in engines[k:] + engines[:k]:
            fn(VIEWS[i % 2])                     # untimed: the engine's own run before
            runs[name].append(fn(VIEWS[i % 2]))
    out = {}
    for name, rs in runs.items():
        keys = [k for k in rs[0] if isinstance(rs[0][k], (int, float))]
        out[name] = {k: float(statistics.median(r[k] for r in rs)) for k in keys}
    return out


def roofs(m, nf):
    """Seconds each stage needs at ROOF_BPS: the bytes it must read and write.

    orient: plane 16 B + dec 1 B per face; successors: cface 16 B + cell 4 B
    per cell + two dec reads per face; bfs: per cell order 8 B, cell 4 B,
    nbr 16 B, and per edge (one per face) a cell read and write."""
    b = {"orient": 17 * nf, "successors": 20 * m + 2 * nf, "bfs": 28 * m + 8 * nf}
    return {k: v / ROOF_BPS for k, v in b.items()}


def sorter_fn(s):
    def run(v):
        r = s.sort(view_dir=v, mode="mpvo")
        out = dict(r.timings)
        out["levels"] = r.n_levels
        run.ran.append(r.strategy)
        return out
    run.sorter = s
    run.ran = []          # the search driver of every view (what strategy auto chose)
    return run


# The OpenCL columns: (locality renumbering, search strategy); opencl_auto is
# the default construction Sorter(mesh) (input numbering, strategy "auto" on
# CPU devices).
VARIANTS = {
    "opencl_auto": (False, None),
    "opencl_single": (False, "single"),
    "opencl_owners": (False, "owners"),
    "opencl_persistent": (False, "persistent"),
    "opencl_renum_single": (True, "single"),
    "opencl_renum_owners": (True, "owners"),
}


def opencl_sorters(mesh, topo, names):
    """{name: Sorter} for the VARIANTS ``names``, sharing one plain and one
    renumbered topology; the default ``Sorter(topo)`` on the OpenCL device
    (what opencl_auto measures); the seconds ``Sorter(mesh, renumber=True)``
    took (renumbering and topology of the renumbered mesh)."""
    from ..sorter.opencl import OpenCLEngine
    t0 = time.perf_counter()
    renumbered = sorter.Sorter(mesh, backend="opencl", renumber=True)
    t_renum = time.perf_counter() - t0
    default = sorter.Sorter(topo, backend="opencl")
    out = {}
    for name in names:
        renum, strategy = VARIANTS[name]
        if strategy is None:
            out[name] = default
            continue
        base = renumbered.topo if renum else topo
        # renumbered: answers in the user's ids
        out[name] = sorter.Sorter(base, engine=OpenCLEngine(base, strategy=strategy),
                                  user_ids=renumbered.user_ids if renum else None)
    return out, default, t_renum


def launch_overhead_us(env, repeat=200):
    """Median microseconds of one launch of an empty kernel, enqueue to wait."""
    k = env.cl.Program(env.ctx, "__kernel void nop(void) {}").build().nop
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        k(env.queue, (1,), (1,)).wait()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times[repeat // 10:])


def owner_stats(s):
    """Balance and cross traffic of the owner-partitioned search, per view:
    share of cells in partition 1, the level-by-level balance (ideal / actual
    time of two workers, 1 = even) and the decrements sent across per cell."""
    from ..sorter.owners import owners_of
    topo = s.topo
    out = {"own_shift": s.engine.bfs.owners.own_shift, "views": []}
    own = owners_of(np.arange(topo.n_cells), out["own_shift"])
    for v in VIEWS:
        r = s.sort(view_dir=v, mode="mpvo")
        internal = r.order if s.user_ids is None else _internal(s, r.order)
        sizes1 = np.add.reduceat(own[internal].astype(np.int64), r.level_starts[:-1])
        sizes = np.diff(r.level_starts)
        sizes0 = sizes - sizes1
        diag = s.engine.bfs.owners.last_stats
        out["views"].append({
            "share_p1": float(sizes1.sum() / sizes.sum()),
            "balance": float(sizes.sum() / 2 / np.maximum(sizes0, sizes1).sum()),
            "cross_per_cell": float(s.engine.bfs.owners.last_cross / topo.n_cells),
            # level tasks run by the worker of the other partition (each one
            # serialises its level), and polls that found no task, per level
            "stolen_share": float(sum(diag["stolen"]) / (2 * max(diag["levels"], 1))),
            "polls_per_level": float(sum(diag["polls"]) / max(diag["levels"], 1)),
        })
    return out


def _internal(s, order):
    inv = np.empty_like(s.user_ids)
    inv[s.user_ids] = np.arange(len(inv), dtype=inv.dtype)
    return inv[order]


def grid_mesh(n):
    pts, tets = grid_tets(n, scheme=5)
    return f"{n}³", sorter.TetMesh(pts, tets, fields={"seismic": seismic_field(pts)})


def named_mesh(name):
    """(label, TetMesh) of "delaunay:N": N random points in a cube, the cells
    in the order scipy's Delaunay gives them (acyclic from every view, so
    the C baselines, which release nothing, sort them whole)."""
    from scipy.spatial import Delaunay
    kind, _, n = name.partition(":")
    if kind != "delaunay" or not n.isdigit():
        raise SystemExit(f"--meshes takes delaunay:N (N points), not {name!r}")
    pts = np.random.default_rng(0).random((int(n), 3))
    return (f"Delaunay {int(n) // 1000}k points",
            sorter.TetMesh(pts, Delaunay(pts).simplices, drop_degenerate=True))


def measure(label, mesh, repeat, numpy_max, lib, names, omp=None):
    t0 = time.perf_counter()
    topo = sorter.Topology(mesh)
    t_topo = time.perf_counter() - t0
    m = mesh.n_cells
    per_view_bytes = topo.n_interior + 4 * m + m + 4 * m   # dec, indeg, succ, order
    import resource
    row = {"grid": label, "tets": m, "t_topology_input": t_topo,
           "topology_B_per_tet": topo.nbytes / m, "per_view_B_per_tet": per_view_bytes / m,
           "convex": bool(topo.is_convex), "results": {}}
    engines = []
    if opencl_available():
        sorters, default, row["t_topology"] = opencl_sorters(mesh, topo, names)
        row["device"] = default.device_name
        row["strategy"] = default.engine.bfs.strategy      # Sorter(mesh) on this device
        row["renumbered"] = default.user_ids is not None
        for name, s in sorters.items():
            engines.append((name, sorter_fn(s)))
        ran = {name: fn.ran for name, fn in engines}
        if "opencl_renum_owners" in sorters:
            row["owners"] = owner_stats(sorters["opencl_renum_owners"])
    if m <= numpy_max:
        engines.append(("numpy", sorter_fn(sorter.Sorter(topo, backend="numpy"))))
    if lib is not None:
        engines.append(("c_kahn_1thread", KahnC(lib, topo).sort))
    if omp is not None:
        engines.append(("c_omp_2threads", KahnC(omp, topo).sort))
    try:
        vs = VtkDepthSort(mesh)
        engines.append(("vtk_cell_center_depth_sort", vs.sort))
    except ImportError:
        vs = None
    row["roof_s"] = roofs(m, topo.n_interior)
    if opencl_available():
        row["launch_us"] = launch_overhead_us(default.engine.env)
        for name, s in sorters.items():       # every variant's order is exact
            r = s.sort(view_dir=VIEWS[0], mode="mpvo")
            row.setdefault("violations", {})[name] = (
                sorter.check_order(topo, r.order, view_dir=VIEWS[0]) if r.released == 0 else None)
    medians = interleaved_medians(engines, repeat)
    if opencl_available() and "opencl_auto" in ran:    # the driver auto chose, per view
        row["auto_strategies"] = {k: ran["opencl_auto"].count(k) for k in set(ran["opencl_auto"])}
    for name, r in medians.items():
        r["Mtets_per_s"] = m / r["total"] / 1e6
        row["results"][name] = r
        print(f"  {label} {name:<28} total {r['total'] * 1e3:8.2f} ms  {r['Mtets_per_s']:6.1f} M tets/s",
              flush=True)
    if vs is not None:   # how approximate the centroid sort is
        vs.sort(VIEWS[0])
        row["vtk_violations"] = sorter.check_order(topo, vs.last, view_dir=VIEWS[0])
        row["interior_faces"] = topo.n_interior
    row["peak_rss_B"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grids", type=int, nargs="*", default=[40, 50, 59, 70])
    p.add_argument("--large", action="store_true", help="add 100^3 and 150^3")
    p.add_argument("--meshes", nargs="*", default=[],
                   help="also: delaunay:N (N random points)")
    p.add_argument("--engines", nargs="+", default=DEFAULT_ENGINES, choices=list(VARIANTS),
                   help="the OpenCL variants to measure")
    p.add_argument("--append", action="store_true",
                   help="keep the rows of the results already in --out (a run split in parts)")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--numpy-max", type=int, default=2_000_000, help="largest mesh for the numpy twin")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    grids = a.grids + ([100, 150] if a.large else [])
    lib, cc = build_kahn()
    omp = build_omp()
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    results = {"machine": machine, "cc": cc, "repeat": a.repeat, "views": VIEWS,
               "roof_Bps": ROOF_BPS, "rows": []}
    old = os.path.join(a.out, "sort_throughput.json")
    if a.append and os.path.exists(old):
        results["rows"] = report.load(old)["results"]["rows"]
    meshes = [lambda n=n: grid_mesh(n) for n in grids] + [lambda x=x: named_mesh(x) for x in a.meshes]
    for make in meshes:
        t0 = time.perf_counter()
        label, mesh = make()
        row = measure(label, mesh, a.repeat, a.numpy_max, lib, a.engines, omp)
        row["t_mesh"] = time.perf_counter() - t0
        results["rows"] = [r for r in results["rows"] if row_label(r) != label] + [row]
    results["rows"].sort(key=lambda r: (not str(row_label(r))[0].isdigit(), r["tets"]))
    env = report.environment(gl=None)
    _, md = report.write(a.out, "sort_throughput", results, markdown(results), env)
    plot(results, os.path.join(a.out, "sort_throughput.png"))
    print(open(md).read())


if __name__ == "__main__":
    main()
