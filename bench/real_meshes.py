"""Every file of the real-mesh collection through the whole pipeline.

For each file in ../shared/data (or --data): what was read and repaired,
cells after tetrahedralization, convexity, sort time per mode (MPVO, exact
at the rendering resolution, the MPVONC-style heuristic), ray-order
violations per mode (pixel rays of a --check-size image), render time at
--size, and a thumbnail.  For non-convex meshes also the exact mode's
boundary pass alone, the numpy pass and the device pass side by side with
the MPVO sort it corrects (medians of --repeat runs after a warm-up,
interleaved in the same run), and whether the two passes gave the same edges.  Writes
bench/results/real_meshes.{json,md} and bench/results/real_meshes/<name>.png.
"""

import argparse
import logging
import pathlib
import sys
import time

import numpy as np

from .. import sorter
from ..sorter.check import ray_order_violations
from ..sorter.errors import MeshError
from ..sorter.io import read_mesh_report
from . import data_dir, report, results_dir

log = logging.getLogger(__name__)

MODES = ("mpvo", "exact", "mpvonc")
SKIP_SUFFIX = (".md", ".txt", ".readme", ".dat", ".kvsml")
REPAIRS = ("merged_points", "inverted_cells", "flipped_tets", "degenerate_dropped",
           "collapsed_cells", "steiner_points", "unused_points")


def files(data):
    for p in sorted(data.rglob("*")):
        if p.is_file() and "_licenses" not in p.parts and not p.name.startswith("LICENSE") \
                and not p.name.endswith(SKIP_SUFFIX) and not p.name.endswith("q.bin"):
            yield p


def repairs_of(rep):
    out = []
    for k in REPAIRS:
        v = rep.get(k)
        if isinstance(v, (int, np.integer)) and v:
            out.append(f"{k.replace('_', ' ')} {int(v):,}")
    if rep.get("linearised"):
        out.append("quadratic cells linearised")
    return ", ".join(out) or "—"


def median_ms(fn, repeat):
    """Median wall time of ``fn()`` over ``repeat`` runs after one warm-up, in ms."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)) * 1e3


def interleaved_ms(fns, repeat):
    """Median wall times (ms) of the callables ``fns`` (name -> fn), each run
    once as a warm-up, then ``repeat`` rounds of one run of each in turn (so
    that a slow spell of the machine hits all of them alike), the order
    rotated by one each round: a run is 5-26 % faster right after a run of
    itself than after other work (measured on the 2-core PoCL machine, for
    the MPVO sort and the boundary pass alike), so none always follows the
    same one."""
    for fn in fns.values():
        fn()
    times = {k: [] for k in fns}
    items = list(fns.items())
    for r in range(repeat):
        for k, fn in items[r % len(items):] + items[:r % len(items)]:
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: float(np.median(v)) * 1e3 for k, v in times.items()}


def boundary_times(topo, sorter_obj, grid, repeat):
    """The exact mode's boundary pass against the MPVO sort it corrects, for
    one view: a dict of medians (ms) of the numpy pass (culled, and plain:
    every face rasterised whole), then, interleaved (:func:`interleaved_ms`),
    of the MPVO sort, the sorter engine's pass (the device pass on an OpenCL
    engine), the device pass without the cull (``plain_ms``, the pass as it
    was before it) and the device pass along each of its paths with the
    device time of its kernels; the faces and candidate pixels the cull
    left; and whether every pass gave the plain numpy pass's edges (and the
    fragments of the numpy pass that culls as it did)."""
    from ..sorter import nonconvex
    geometry = nonconvex.boundary_geometry(topo)
    # the numpy passes on their own (their tens of MB would leave the caches
    # cold for whatever ran after them in a round)
    numpy_ms = median_ms(lambda: nonconvex.boundary_edges(topo, grid, geometry), repeat)
    numpy_plain_ms = median_ms(lambda: nonconvex.boundary_edges(topo, grid, geometry, cull=False),
                               repeat)
    fns = {"mpvo_ms": lambda: sorter_obj.sort(mode="mpvo", **grid.view),
           "device_ms": lambda: sorter_obj.engine.boundary_edges(grid)}
    passes, kern, info = {}, {}, {}
    env = getattr(sorter_obj.engine, "env", None)
    if env is not None:
        from ..sorter.boundary_cl import BoundaryPass, device_supports
        if device_supports(env):
            passes["plain"] = BoundaryPass(env, topo, cull=False)
            fns["plain_ms"] = lambda: passes["plain"].edges(grid)
            for path in ("banded", "binned"):
                passes[path], kern[path] = BoundaryPass(env, topo, path=path), []
                def run(bp=passes[path], k=kern[path]):
                    bp.edges(grid)
                    k.append(bp.last["rows_s"] + bp.last["fill_s"])
                fns[f"{path}_ms"] = run
            auto = BoundaryPass(env, topo)       # what the engine's pass does, described
            auto.edges(grid)
            info = {k: auto.last[k] for k in ("path", "cull", "triangles", "culled",
                                              "candidates", "kept_candidates")}
    out = interleaved_ms(fns, repeat)
    out.update(numpy_ms=numpy_ms, numpy_plain_ms=numpy_plain_ms, **info)
    for path, k in kern.items():     # the device time of its kernels (the rest: host, launches)
        out[f"{path}_kernel_ms"] = float(np.median(k[1:])) * 1e3
    plain = nonconvex.boundary_edges(topo, grid, geometry, cull=False)
    culled = nonconvex.boundary_edges(topo, grid, geometry)
    same = bool(np.array_equal(plain[0], culled[0]) and np.array_equal(plain[1], culled[1]))
    for bp in [None] + list(passes.values()):
        c = sorter_obj.engine.boundary_edges(grid) if bp is None else bp.edges(grid)
        cull = info.get("cull", True) if bp is None else bp.last["cull"]
        want = culled[2] if cull else plain[2]
        same &= bool(np.array_equal(plain[0], c[0]) and np.array_equal(plain[1], c[1])
                     and want == c[2])
    out.update(same_edges=same, edges=int(len(plain[0])), fragments=int(culled[2]),
               plain_fragments=int(plain[2]), engine=sorter_obj.backend)
    return out


def one(path, size, check_size, renderer_obj, out, repeat=5):
    row = {"file": str(path), "name": path.name}
    t = time.perf_counter()
    try:
        mesh, rep = read_mesh_report(path, drop_degenerate=True)
    except MeshError as exc:
        row["error"] = str(exc).splitlines()[0]
        return row
    row.update(read_s=time.perf_counter() - t, reader=str(rep.get("reader", "")),
               cells_in_file=str(rep.get("cells_in_file", "")), repairs=repairs_of(rep),
               tets=mesh.n_cells, fields=sorted(mesh.fields))
    topo = sorter.Topology(mesh)
    row["convex"] = bool(topo.is_convex)
    s = sorter.Sorter(topo)
    from ..sorter.view import Camera
    cam = Camera.orbit(mesh, 30, 20)
    grid = sorter.PixelGrid.from_camera(cam, *size)
    check = sorter.PixelGrid.from_camera(cam, *check_size)
    row["modes"] = {}
    for mode in MODES:
        s.sort(mode=mode, grid=grid, **grid.view)           # warm-up
        res = s.sort(mode=mode, grid=grid, **grid.view)
        res_c = s.sort(mode=mode, grid=check, **check.view) if mode == "exact" else res
        rv = ray_order_violations(topo, res_c.order, check)
        row["modes"][mode] = {"sort_ms": res.timings["total"] * 1e3, "released": res.released,
                              "extra_edges": res.extra_edges, "ray_violations": rv["violations"],
                              "ray_pairs": rv["pairs"], "overlaps": rv["overlaps"]}
    if not row["convex"]:
        row["boundary"] = boundary_times(topo, s, grid, repeat)
    field = next((f for f in ("density", "seismic", "scalars", "Pressure", "Temp", "value")
                  if f in mesh.fields), mesh.default_field())
    row["field"] = field
    if renderer_obj is not None and field is not None and \
            mesh.n_missing(field) < mesh.n_points:
        from ..renderer.image import save_png
        from ..renderer.transfer import TransferFunction
        lo, hi = mesh.field_range(field)     # NaN values (no value) left out
        if not hi - lo > 1e-9 * max(1.0, abs(lo)):    # constant to rounding
            hi = lo + 1
        diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0
        tf = TransferFunction.from_colormap("viridis", field_range=(lo, hi), tau_max=12 / diag)
        r_big, r_small = renderer_obj
        sc = r_big.scene(mesh, field=field, tf=tf)
        r_big.render(sc, cam)
        t = time.perf_counter()
        frame = r_big.render(sc, cam)
        row["render_ms"] = (time.perf_counter() - t) * 1e3
        row["field"] = field
        sc.release()
        sc = r_small.scene(mesh, field=field, tf=tf)
        thumb = out / "real_meshes" / (path.parent.name + "_" + path.stem + ".png")
        thumb.parent.mkdir(parents=True, exist_ok=True)
        save_png(r_small.render(sc, cam).image, thumb, background=(0.05, 0.05, 0.08))
        sc.release()
        row["thumbnail"] = str(thumb.relative_to(out))
        row["drawn"] = int(frame.n_drawn)
    return row


def merge_rows(rows, path, settings):
    """``rows`` (some files of this run) with the rows of the other files from
    the results file ``path``, in file order; the settings must match."""
    try:
        old = report.load(path)["results"]
    except ValueError as exc:
        log.warning("nothing to merge: %s", exc)
        return rows
    if old["settings"] != settings:
        raise SystemExit(f"real-meshes: --merge: {path} was measured with {old['settings']}, "
                         f"not {settings}; rerun every file instead")
    def rel(r):          # the file within the collection, wherever it was read from
        return pathlib.Path(r["file"]).parent.name + "/" + r["name"]
    new = {rel(r): r for r in rows}
    out = [new.pop(rel(r), r) for r in old["rows"]] + list(new.values())
    return sorted(out, key=rel)


def markdown(doc):
    """The results table of a results document (:mod:`tetsprite.bench.report`)."""
    r = doc["results"]
    st, rows = r["settings"], r["rows"]
    out = ["# Real meshes through the pipeline", "",
           f"Sort times per view at {st['size']} (exact mode: boundary edges for that image); "
           f"ray-order violations counted on the pixel rays of a {st['check']} image of the same "
           "camera (an orbit view, azimuth 30°, elevation 20°), pairs of overlapping cells (mesh "
           f"defects) left out; render time of one frame at {st['size']} after a warm-up. Files "
           "read with `drop_degenerate=True`. Boundary pass (non-convex meshes): the exact mode's "
           f"extra edges for the {st['size']} image alone, numpy pass and device pass, against the "
           f"MPVO sort of the same view; medians of {st.get('repeat', 1)} runs after a warm-up, "
           "side by side (interleaved, the order rotated each round; the numpy pass on its own) in "
           "one run; *plain → culled*: "
           "the device pass without the cull of the faces that cannot pair, then with it (the "
           "sorter's pass); *faces culled*: boundary faces the cull left out whole, of those "
           "with pixels; *same* says whether every pass gave the same edges."
           + _runs_note(rows), "",
           "| file | read by | file cells | repairs | tets | convex | sort ms mpvo / exact / mpvonc "
           "| ray-order violations mpvo / exact / mpvonc | released (exact) "
           "| boundary ms numpy / device | device / MPVO, plain → culled | faces culled | same "
           "| render ms | picture |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        name = pathlib.Path(row["file"]).parent.name + "/" + row["name"]
        if "error" in row:
            out.append(f"| {name} | — | — | {row['error']} | — | | | | | | | | | | |")
            continue
        m = row["modes"]
        sort = " / ".join(f"{m[k]['sort_ms']:.1f}" for k in MODES)
        viol = " / ".join(f"{m[k]['ray_violations']:,}" for k in MODES)
        pic = f"![]({row['thumbnail']})" if "thumbnail" in row else ""
        bnd, ratio, culled, same = "—", "—", "—", ""
        if "boundary" in row:
            b = row["boundary"]
            bnd = f"{b['numpy_ms']:.1f} / {b['device_ms']:.1f}"
            ratio = f"{b['device_ms'] / b['mpvo_ms']:.2f}×"
            if "plain_ms" in b:
                ratio = f"{b['plain_ms'] / b['mpvo_ms']:.2f}× → " + ratio
            culled = _culled(b)
            same = "yes" if b["same_edges"] else "**no**"
        out.append(f"| {name} | {row['reader']} | {row['cells_in_file']} | {row['repairs']} | "
                   f"{row['tets']:,} | {'yes' if row['convex'] else 'no'} | {sort} | {viol} | "
                   f"{m['exact']['released']} | {bnd} | {ratio} | {culled} | {same} | "
                   f"{_render_cell(row)} | {pic} |")
    return "\n".join(out) + "\n"


def _render_cell(row):
    """The render column: ms of one frame, or why the file was not rendered."""
    if "render_ms" in row:
        return f"{row['render_ms']:.0f}"
    return "— (no field)" if row.get("field") is None else "— (no values)"


def _culled(b):
    """'culled of faces (share)' of a boundary row (— where not measured)."""
    if "culled" not in b:
        return "—"
    if not b["cull"]:
        return f"none ({b['path']} path)"
    faces = b["triangles"]
    return f"{b['culled']:,} of {faces:,} ({b['culled'] / max(faces, 1):.0%})"


def _paths(b):
    """'banded / binned' ms of a boundary row (— where not measured)."""
    if "banded_ms" not in b:
        return "—"
    return f"{b['banded_ms']:.1f} / {b['binned_ms']:.1f}"


def _kernel(b):
    """The banded path's kernel ms (the rest of its time is the host's)."""
    return f"{b['banded_kernel_ms']:.2f}" if "banded_kernel_ms" in b else "—"


def _runs_note(rows):
    """A sentence on the runs the rows come from, when there were several."""
    dates = sorted({r["run_date"] for r in rows if r.get("run_date")})
    old = [pathlib.Path(r["file"]).parent.name + "/" + r["name"] for r in rows
           if not r.get("run_date")]
    note = f" Rows measured in {len(dates)} runs ({', '.join(dates)})." if len(dates) > 1 else ""
    if old and dates:
        note += f" Kept from an earlier run: {', '.join(old)}."
    return note


def boundary_block(doc):
    """The README block ``boundary``: per non-convex mesh the boundary pass,
    numpy and device, against the MPVO sort of the same view."""
    st = doc["results"]["settings"]
    out = ["| file | tets | boundary fragments, plain → culled | faces culled | MPVO sort ms "
           "| boundary pass ms, numpy | device, plain → culled | device / MPVO, plain → culled "
           "| numpy / device | banded / binned path ms | banded kernels ms | same edges |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in doc["results"]["rows"]:
        b = row.get("boundary")
        if b is None:
            continue
        frags, dev, ratio = f"{b['fragments']:,}", f"{b['device_ms']:.1f}", \
            f"{b['device_ms'] / b['mpvo_ms']:.2f}×"
        if "plain_ms" in b:
            frags = f"{b['plain_fragments']:,} → " + frags
            dev = f"{b['plain_ms']:.1f} → " + dev
            ratio = f"{b['plain_ms'] / b['mpvo_ms']:.2f}× → " + ratio
        out.append(f"| {pathlib.Path(row['file']).parent.name}/{row['name']} | {row['tets']:,} | "
                   f"{frags} | {_culled(b)} | {b['mpvo_ms']:.1f} | {b['numpy_ms']:.1f} | "
                   f"{dev} | {ratio} | {b['numpy_ms'] / b['device_ms']:.0f}× | {_paths(b)} | "
                   f"{_kernel(b)} | {'yes' if b['same_edges'] else '**no**'} |")
    out.append("")
    out.append(f"At {st['size']}, medians of {st.get('repeat', 1)} runs after a warm-up, side by "
               "side (interleaved, the order rotated each round; the numpy pass on its own) in one "
               "run; *device* is the "
               "sorter's pass, *plain* the device pass without the cull of the boundary faces "
               "that cannot pair (the pass before it), *banded / binned* the device pass forced "
               "along each of its two paths (the binned one is the two-launch pass with the rows "
               "counted on the host; it does not cull); *banded kernels* the device time of the "
               "banded path's kernels (event profiling), the rest of its time is the host's and "
               "the launches'; *faces culled*: the faces left out whole (the cull also trims the "
               "columns of the faces it keeps, tile row by tile row)."
               + _runs_note(doc["results"]["rows"]))
    return "\n".join(out) + "\n"


def readme_block(doc, key):
    """README blocks: ``summary`` (one line per file: tets, ray-order violations
    of MPVO alone and of the exact mode, cells released) and ``boundary``
    (:func:`boundary_block`)."""
    if key == "boundary":
        return boundary_block(doc)
    if key != "summary":
        raise KeyError(f"real_meshes has no README block {key!r}")
    out = ["| file | tets | convex | ray-order violations, MPVO alone | exact mode | released |",
           "|---|---|---|---|---|---|"]
    for row in doc["results"]["rows"]:
        if "error" in row:
            continue
        m = row["modes"]
        out.append(f"| {pathlib.Path(row['file']).parent.name}/{row['name']} | {row['tets']:,} | "
                   f"{'yes' if row['convex'] else 'no'} | {m['mpvo']['ray_violations']:,} | "
                   f"{m['exact']['ray_violations']:,} | {m['exact']['released']} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(prog="tetsprite bench real-meshes",
                                description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--data", default=str(data_dir()), help="the real-mesh collection")
    p.add_argument("--size", default="512x512", help="render and exact-mode resolution")
    p.add_argument("--check-size", default="128x128", help="resolution of the ray-order check")
    p.add_argument("--out", default=str(results_dir()), help="output folder")
    p.add_argument("--repeat", type=int, default=5,
                   help="runs (after a warm-up) per median of the boundary-pass timings")
    p.add_argument("--only", default="",
                   help="only files whose path contains one of these comma-separated texts")
    p.add_argument("--merge", action="store_true",
                   help="keep the rows of the other files from the results already in --out")
    a = p.parse_args(argv)
    data = pathlib.Path(a.data)
    if not data.is_dir():
        print(f"real-meshes: error: no data folder {data}; pass --data FOLDER (the real-mesh "
              "collection)", file=sys.stderr)
        return 1
    if not any(True for _ in files(data)):
        print(f"real-meshes: error: no mesh files in {data}", file=sys.stderr)
        return 1
    size = tuple(int(x) for x in a.size.split("x"))
    check = tuple(int(x) for x in a.check_size.split("x"))
    out = pathlib.Path(a.out)
    try:
        from ..renderer.draw import Renderer
        rs = (Renderer(*size), Renderer(160, 160))
    except Exception as exc:  # no GL: sort columns only
        log.warning("rendering skipped: %s", exc)
        rs = None
    rows = []
    only = [t for t in a.only.split(",") if t]
    for f in files(data):
        if only and not any(t in str(f) for t in only):
            continue
        t = time.perf_counter()
        rows.append(one(f, size, check, rs, out, repeat=a.repeat))
        log.info("%s: %.1f s %s", f.relative_to(data), time.perf_counter() - t,
                 rows[-1].get("error", ""))
    env = report.environment(gl=rs[0] if rs else None)
    settings = {"size": a.size, "check": a.check_size, "repeat": a.repeat}
    date = time.strftime("%Y-%m-%d %H:%M:%S")
    for row in rows:
        row["run_date"] = date
    if a.merge:
        rows = merge_rows(rows, out / "real_meshes.json", settings)
    results = {"settings": settings, "rows": rows}
    doc = {"environment": env, "results": results}
    _, md = report.write(out, "real_meshes", results, markdown(doc), env)
    print(md.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
