"""End to end at scale: a tetrahedrized grid generated, checked, its topology
built, sorted and rendered once, with the time and memory of every stage.

For each size (default 10^6, 10^7 and 10^8 tets: an n^3 hex grid, five tets
a hex) the stages run in one process, in order:

- ``generate``: points, cells and the "seismic" point field (numpy);
- ``mesh``: :class:`tetsprite.sorter.TetMesh` (validation, degenerate and
  orientation checks, recentring);
- ``topology``: :class:`tetsprite.sorter.Topology` (faces matched, planes);
  the mesh and the topology are built once with allocation tracing on (the
  memory), then timed with it off: builds repeated up to ``--repeat`` times,
  stopping after the first that takes 5 s or more, and their median (one
  build at 100M);
- ``sorter``: the OpenCL engine created and its arrays uploaded;
- ``sort``: one per-view sort, the first (kernels built) and the median of
  ``--repeat`` more;
- ``c_kahn``: bench/kahn.c, the single-thread C yardstick, on the same
  topology (median of ``--repeat``): the topology is reported as a multiple
  of one such sort;
- ``frame``: one ``--size``² frame with that order (upload included), then a
  second one when the first took under a minute.

Memory per stage: the peak of numpy's allocations during the stage
(``tracemalloc``, which sees every numpy array) in bytes per tet, and the
process's resident set after it (which also holds what the OpenCL and GL
drivers allocated, not seen by ``tracemalloc``).  A size whose estimated
footprint exceeds the available memory is skipped with the reason.

Writes bench/results/scale.{json,md} (schema: bench/report.py).
"""

import argparse
import gc
import pathlib
import statistics
import time
import tracemalloc

import numpy as np

from .. import renderer, sorter
from ..sorter.memory import available_bytes
from ..sorter.samples import grid_tets, seismic_field
from . import report, results_dir
from .sort_throughput import KahnC, build_kahn
from .termination import SCENES, scene_tf

# A second frame is drawn (and reported) only when the first took less.
_SECOND_FRAME_S = 60.0
#: The mesh and topology stages are run again (up to ``--repeat`` times) only
#: while a run takes less than this: the smaller sizes get a median.
_REPEAT_UNDER_S = 5.0

# Resident bytes per tet the whole run holds at its peak (measured at 10^7:
# mesh, topology, OpenCL buffers, GL buffers), for the skip decision.
_BYTES_PER_TET = 230


def _status(field):
    """A size field of /proc/self/status (``VmRSS``, ``VmHWM``) in bytes."""
    with open("/proc/self/status") as f:
        for ln in f:
            if ln.startswith(field + ":"):
                return int(ln.split()[1]) * 1024
    return 0


def _rss():
    return _status("VmRSS")


def _hwm():
    return _status("VmHWM")


class Stages:
    """Times and memory of named stages, run one after another."""

    def __init__(self, m):
        self.m, self.rows = m, {}

    def run(self, name, fn, untraced=0):
        """Run ``fn`` as stage ``name``: its numpy peak traced; with
        ``untraced`` (a count) the stage is run again with tracing off
        (tracing every allocation slows code of many small blocks) and timed:
        up to ``untraced`` runs, stopping after the first that takes
        :data:`_REPEAT_UNDER_S` or more, and their median (``s_runs`` holds
        them); the last run's result is returned."""
        gc.collect()
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        t0 = time.perf_counter()
        out = fn()
        secs = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1] - base
        row = {"s": secs, "numpy_peak_B_per_tet": peak / self.m}
        if untraced:
            tracemalloc.stop()
            runs = []
            while not runs or (len(runs) < untraced and runs[-1] < _REPEAT_UNDER_S):
                del out
                gc.collect()
                t0 = time.perf_counter()
                out = fn()
                runs.append(time.perf_counter() - t0)
            row.update(s=statistics.median(runs), s_traced=secs, s_runs=runs)
            tracemalloc.start()
        row["rss_GiB"] = _rss() / 2 ** 30
        self.rows[name] = row
        secs = row["s"]
        print(f"  {name}: {secs:.2f} s, numpy peak {peak / self.m:.0f} B/tet, "
              f"RSS {_rss() / 2 ** 30:.2f} GiB", flush=True)
        return out


def measure(n, size, repeat, lib):
    m = 5 * n ** 3
    st = Stages(m)
    pts, tets = st.run("generate", lambda: grid_tets(n))
    field = st.run("field", lambda: seismic_field(pts))
    mesh = st.run("mesh", lambda: sorter.TetMesh(pts, tets, fields={"seismic": field}),
                  untraced=repeat)
    del pts, tets, field
    topo = st.run("topology", lambda: sorter.Topology(mesh, progress=False), untraced=repeat)
    s = st.run("sorter", lambda: sorter.Sorter(topo, backend="opencl"))
    cam = renderer.Camera.orbit(mesh, 30.0, 20.0)
    args = cam.sort_args()
    res = st.run("sort_first", lambda: s.sort(mode="mpvo", **args))
    secs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = s.sort(mode="mpvo", **args)
        secs.append(time.perf_counter() - t0)
    st.rows["sort"] = {"s": statistics.median(secs)}
    kahn = None
    if lib is not None:
        k = KahnC(lib, topo)
        view = np.asarray(args["view_dir"], dtype=np.float64)
        view = view / np.linalg.norm(view)
        k.sort(view)
        kahn = statistics.median(k.sort(view)["total"] for _ in range(repeat))
        st.rows["c_kahn"] = {"s": kahn}
        del k
    order = res.order
    # the frame needs the mesh only: what the sort held is given back first
    out_topology_bytes = topo.nbytes
    del s, topo
    gc.collect()
    r = renderer.Renderer(size, size)
    tf = scene_tf(mesh, SCENES["visible"])      # every cell semi-transparent
    scene = st.run("scene", lambda: r.scene(mesh, field="seismic", tf=tf))
    frame = st.run("frame_first", lambda: r.render(scene, cam, order=order))
    st.rows["frame_first"].update(drawn=int(frame.n_drawn),
                                  covered_pixels=float((frame.image[..., 3] > 0).mean()))
    if st.rows["frame_first"]["s"] < _SECOND_FRAME_S:
        t0 = time.perf_counter()
        frame = r.render(scene, cam, order=order)
        st.rows["frame"] = {"s": time.perf_counter() - t0}
    r.release()
    out = {"n": n, "tets": m, "points": mesh.n_points, "levels": int(res.n_levels),
           "stages": st.rows, "peak_rss_GiB": _hwm() / 2 ** 30,
           "topology_over_c_sort": (st.rows["topology"]["s"] / kahn) if kahn else None,
           "mesh_topology_over_c_sort": ((st.rows["mesh"]["s"] + st.rows["topology"]["s"]) / kahn
                                         if kahn else None),
           "topology_B_per_tet": out_topology_bytes / m}
    return out


def _ratio(r, *stages):
    s = r["stages"]
    if "c_kahn" not in s or any(k not in s for k in stages):
        return "—"
    return f"{sum(s[k]['s'] for k in stages) / s['c_kahn']['s']:.1f}×"


def _label(r):
    return f"{r['tets'] / 1e6:.0f}M" + (" †" if "run" in r else "")


def table_md(results):
    rows = ["| tets | generate | mesh | topology | sorter upload | sort (first) | sort | "
            "C Kahn sort | frame (first) | frame | topology / C sort | "
            "mesh + topology / C sort | peak RSS |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results["sizes"]:
        if "skipped" in r:
            rows.append(f"| {r['tets'] / 1e6:.0f}M | skipped: {r['skipped']} |" + " |" * 11)
            continue
        s = r["stages"]
        g = lambda k: f"{s[k]['s']:.2f} s" if k in s else "—"  # noqa: E731
        rows.append(f"| {_label(r)} | {g('generate')} | {g('mesh')} | {g('topology')} | "
                    f"{g('sorter')} | {g('sort_first')} | {g('sort')} | {g('c_kahn')} | "
                    f"{g('frame_first')} | {g('frame')} | {_ratio(r, 'topology')} | "
                    f"{_ratio(r, 'mesh', 'topology')} | {r['peak_rss_GiB']:.1f} GiB |")
    earlier = {}
    for r in results["sizes"]:
        if "run" in r:
            traced = "s_traced" not in r.get("stages", {}).get("topology", {"s_traced": 0})
            key = (r["run"]["commit"], r["run"]["date"])
            earlier[key] = earlier.get(key, False) or traced
    for (commit, date), traced in sorted(earlier.items()):
        how = ("with allocation tracing on" if traced else
               "in a second run of the stage with allocation tracing off")
        rows.append(f"\n† measured in an earlier run (commit {commit}, {date}), with the code "
                    f"of that commit; its mesh and topology were timed {how}.")
    return "\n".join(rows) + "\n"


def memory_md(results):
    names = ("generate", "mesh", "topology", "sorter", "sort_first", "scene", "frame_first")
    rows = ["| tets | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for r in results["sizes"]:
        if "skipped" in r:
            continue
        s = r["stages"]
        rows.append(f"| {_label(r)} | " + " | ".join(
            f"{s[k]['numpy_peak_B_per_tet']:.0f} B ({s[k]['rss_GiB']:.1f} GiB)" if k in s else "—"
            for k in names) + " |")
    return "\n".join(rows) + "\n"


def markdown(results):
    return "\n".join([
        "# End to end at scale", "",
        f"n³ hex grids, five tets a hex, field \"seismic\"; one orbit view, orthographic, MPVO "
        f"order on the OpenCL device; one {results['size']}² frame. Sort and C Kahn: median of "
        f"{results['repeat']} after the first. Mesh and topology: timed with allocation tracing "
        f"off after a first, traced run (which gives the memory): the median of up to "
        f"{results['repeat']} runs, stopping after the first that takes {_REPEAT_UNDER_S:.0f} s "
        "or more. "
        "Topology / C sort: the topology build as a multiple of one single-thread C sort of "
        "the same mesh; mesh + topology / C sort also counts the TetMesh checks before it.",
        "",
        table_md(results), "",
        "Memory per stage: the peak of numpy's allocations during the stage, bytes per tet "
        "(resident set after the stage, which also counts the drivers' buffers):", "",
        memory_md(results)])


def readme_block(doc, key):
    """README Markdown: key "table" (times) or "memory" (bytes per tet per stage)."""
    if key == "table":
        return table_md(doc["results"])
    if key == "memory":
        return memory_md(doc["results"])
    raise KeyError(f"scale has README blocks 'table' and 'memory', not {key!r}")


def _keep_earlier(results, out):
    """Add the sizes of ``out``/scale.json that this run did not measure,
    each marked with the commit and date of the run that did."""
    path = pathlib.Path(out) / "scale.json"
    if not path.exists():
        return
    doc = report.load(path)
    env = doc["environment"]
    have = {r["tets"] for r in results["sizes"]}
    for r in doc["results"]["sizes"]:
        if r["tets"] not in have and "skipped" not in r:
            r.setdefault("run", {"commit": (env.get("commit") or "?")[:10],
                                 "date": (env.get("date") or "?")[:10]})
            results["sizes"].append(r)
    results["sizes"].sort(key=lambda r: r["tets"])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tets", default="1e6,1e7,1e8",
                   help="comma-separated target sizes (rounded to 5 n^3)")
    p.add_argument("--size", type=int, default=1024)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default=str(results_dir()))
    p.add_argument("--keep", action="store_true",
                   help="keep the rows of the sizes not measured now from the results file "
                        "already in --out, marked with the run that measured them")
    a = p.parse_args(argv)
    lib, cc = build_kahn()
    if lib is None:
        print(f"C baseline unavailable ({cc}): the topology / C sort column stays empty")
    tracemalloc.start()
    results = {"size": a.size, "repeat": a.repeat, "c_compiler": cc if lib else None,
               "sizes": []}
    for target in (float(x) for x in a.tets.split(",")):
        n = max(2, round((target / 5) ** (1 / 3)))
        m = 5 * n ** 3
        need, have = _BYTES_PER_TET * m, available_bytes()
        print(f"{m:,} tets ({n}^3 hexes)", flush=True)
        if have is not None and need > have:
            results["sizes"].append({"n": n, "tets": m, "skipped": (
                f"needs ~{need / 2 ** 30:.0f} GiB, {have / 2 ** 30:.0f} GiB available")})
            continue
        results["sizes"].append(measure(n, a.size, a.repeat, lib))
        gc.collect()
    if a.keep:
        _keep_earlier(results, a.out)
    env = report.environment(gl=True)
    _, md = report.write(a.out, "scale", results, markdown(results), env)
    print(open(md).read())


if __name__ == "__main__":
    main()
