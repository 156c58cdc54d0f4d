"""Per-fragment pieces against the pre-integration table: frame time, side by side.

What ``Renderer(integration="auto")`` weighs for speed
(:func:`tetsprite.renderer.integration_choice.fast_pieces`): for each scene
the same view is drawn with ``integration="table"`` and ``"pieces"`` in
alternating order (one visibility order, computed once: the sort is not
timed), the median of the timed rounds after warm-up, and beside it what
"auto" decides on the scene: whether the function needs the quadrature,
whether its table grew past ``table_res`` (the scalar texels and length
layers planned), the control points the probed segments cross, and the
choice with its reason.

Scenes: the narrow and deep bands of the speed-vs-error report on the
20k-point ball and the 24^3 grid (96^2); functions of ``k`` constant-colour
bands (constant extinction, short colour ramps between bands: no
quadrature) on the ball and on coarse grids, where the crossings grow
(256^2); and the 63^3 seismic grid (1.25M tets, 512^2) under the render and
termination benchmarks' functions (every cell visible: the frames a user
waits longest for).  ``--quick``: smaller meshes and images, one round.

Writes bench/results/integration_speed.{json,md,png} (schema: bench/report.py;
the plot: the ratio against the crossings, by what "auto" took).
"""

import argparse
import os
import statistics
import time

import numpy as np

from .. import renderer, sorter
from ..renderer import integration_choice, pieces
from . import report, results_dir, round_order
from .speed_vs_error_narrow import _median_gradient, ball_mesh, grid_mesh, narrow_tf

__all__ = ["stair_tf", "scenes", "measure", "markdown", "plot", "main"]


def stair_tf(mesh, k, depth=2.0, field="f", seed=None):
    """``k`` bands of constant random colour over the field's range, each
    ramping into the next over 4 % of a band; constant extinction giving a
    quarter of ``depth`` optical depths across one band at the median
    gradient.  Its pieces need no quadrature (the colour changes only where
    the extinction is constant)."""
    v = mesh.field(field)
    lo, hi = float(v.min()), float(v.max())
    tau = depth * _median_gradient(mesh, v) / ((hi - lo) / k) / 4
    cols = np.random.default_rng(k if seed is None else seed).random((k, 3))
    x, rgb = [0.0], [cols[0]]
    for i in range(k):
        x += [(i + 0.02) / k, (i + 0.98) / k]
        rgb += [cols[i], cols[i]]
    x.append(1.0)
    rgb.append(cols[-1])
    x = np.array(x)
    return renderer.TransferFunction(lo + x * (hi - lo), np.array(rgb), np.full(len(x), tau))


def _seismic_tfs(mesh):
    from .render_throughput_scenes import scene_tf as render_tf
    from .termination import scene_tf as termination_tf
    out = []
    for name in ("visible", "opaque"):
        tf, _ = render_tf(mesh, name)
        out.append((f"render {name}", renderer.TransferFunction(tf.s, tf.rgb, tf.tau)))
    for name, depth in (("visible", 2.0), ("opaque", 60.0)):
        out.append((f"termination {name}", termination_tf(mesh, depth)))
    return out


def scenes(quick=False):
    """[(name, mesh, field, tf, size)] of the benchmark (module doc)."""
    ball = ball_mesh(5000 if quick else 20000)
    grid24 = grid_mesh(12 if quick else 24)
    small = 48 if quick else 96
    big = 96 if quick else 256
    out = [("ball, narrow band", ball, "f", narrow_tf(ball), small),
           ("ball, deep band", ball, "f", narrow_tf(ball, depth=50.0), small),
           ("24^3 grid, narrow band", grid24, "f", narrow_tf(grid24), small)]
    for k in (2, 8, 16, 31):
        out.append((f"ball, {k} bands", ball, "f", stair_tf(ball, k), big))
    for n, k in ((24, 16), (6, 16), (4, 16), (8, 31), (4, 31), (2, 31)):
        if quick and n > 8:
            continue
        g = grid24 if n == 24 else grid_mesh(n)
        out.append((f"{n}^3 grid, {k} bands", g, "f", stair_tf(g, k), big))
    seis = sorter.seismic_grid(15 if quick else 63)
    for name, tf in _seismic_tfs(seis):
        out.append((f"{seis.n_cells // 1000}k seismic, {name}", seis, "seismic", tf,
                    128 if quick else 512))
    return out


def _choice(mesh, field, tf, size):
    """What "auto" decides on the scene, and the planned table's axes."""
    with renderer.Renderer(size, size) as r:
        sc = r.scene(mesh, field=field, tf=tf)
        plan = r.tables._plan(tf, sc._s_range(tf), sc.max_length)
        err = dict(sc.integration_choice or {})
        base = (r.tables.res_s, r.tables.res_l)
        sc.release()
    return {"choice": err.get("choice"), "reason": err.get("reason"),
            "crossings": err.get("crossings"), "tail_255": err.get("tail_255"),
            "quadrature": pieces.needs_quadrature(tf), "points": len(tf.s),
            "table_res": [plan.res_s, plan.res_l], "base_res": list(base),
            "grew": bool(plan.res_s > base[0] or plan.res_l > base[1])}


def _crossings(mesh, field, tf):
    """The crossings over segments of all cells (the decision's own figure
    is over the visible cells only and is absent when it did not count)."""
    seg = integration_choice.sample_segments(mesh.local_points, mesh.tets, mesh.field(field))
    return integration_choice.crossings(tf, seg)


#: Most timed rounds per scene (a 3.5 ms frame needs ~860 for 3 s of frames).
MAX_ROUNDS = 2000


def measure(mesh, field, tf, size, min_s=3.0, rounds=None):
    """Median frame seconds of "table" and "pieces" on one view, in
    alternating rounds after two warm-up frames each: ``rounds``, or enough
    for ``min_s`` seconds of frames per integration (5 to :data:`MAX_ROUNDS`);
    returns a dict."""
    cam = renderer.Camera.orbit(mesh, 30.0, 20.0)
    order = sorter.Sorter(mesh).sort(**cam.sort_args()).order
    live = {}
    try:
        for how in ("table", "pieces"):
            r = renderer.Renderer(size, size, integration=how)
            live[how] = (r, r.scene(mesh, field=field, tf=tf))
        t0 = time.perf_counter()
        for r, sc in live.values():
            for _ in range(2):
                r.render(sc, cam, order=order)
        per_round = (time.perf_counter() - t0) / 2
        n = rounds or int(np.clip(np.ceil(2 * min_s / max(per_round, 1e-6)), 5, MAX_ROUNDS))
        runs = {how: [] for how in live}
        names = list(live)
        for k in range(n):
            for i in round_order(len(names), k):
                r, sc = live[names[i]]
                t = time.perf_counter()
                r.render(sc, cam, order=order)
                runs[names[i]].append(time.perf_counter() - t)
        table_s = live["table"][1].timings.get("table")
    finally:
        for r, sc in live.values():
            sc.release()
            r.release()
    t, p = statistics.median(runs["table"]), statistics.median(runs["pieces"])
    return {"table_s": t, "pieces_s": p, "ratio": p / t, "rounds": n, "table_build_s": table_s,
            "runs": {k: [round(x, 6) for x in v] for k, v in runs.items()}}


def markdown(results):
    L = ["# Per-fragment pieces against the table", "",
         f"Frame time of `integration=\"pieces\"` against `\"table\"` on one view, the two "
         "drawn in alternating rounds (median; the order computed once, not timed), with what "
         "`integration=\"auto\"` decides on the scene: *quadrature* = a piece needs it; "
         "*table* = the planned table (scalar texels x length layers; *grew* when above the "
         f"renderer's {results['base_res'][0]}x{results['base_res'][1]}); *crossed* = control "
         "points inside the probed segments' field intervals, on average (visible cells; in "
         "brackets over all cells); *auto* = the choice and its reason. The rule for speed: "
         f"linear scale, no quadrature, the table grew and at most {results['fast_crossings']:g} "
         "crossed.", "",
         f"Run: {results['date']}, {results['wall_s']:.0f} s in all.", "",
         "| scene | tets | image | points | quadrature | table | crossed | auto | table ms "
         "| pieces ms | pieces / table | rounds |",
         "|---|---:|---:|---:|:-:|---|---:|---|---:|---:|---:|---:|"]
    for row in results["scenes"]:
        c = row["auto"]
        crossed = ("–" if c["crossings"] is None else f"{c['crossings']:.2f}") \
            + f" ({row['crossings_all']:.2f})"
        table = f"{c['table_res'][0]}x{c['table_res'][1]}" + (" grew" if c["grew"] else "")
        L.append(f"| {row['name']} | {row['tets']:,} | {row['size']}² | {c['points']} | "
                 f"{'yes' if c['quadrature'] else 'no'} | {table} | {crossed} | "
                 f"{c['choice']} ({c['reason']}) | {1e3 * row['table_s']:.1f} | "
                 f"{1e3 * row['pieces_s']:.1f} | {row['ratio']:.2f}x | {row['rounds']} |")
    fast = [r["ratio"] for r in results["scenes"] if r["auto"]["reason"] == "speed"]
    kept = [r["ratio"] for r in results["scenes"]
            if not r["auto"]["quadrature"] and not r["auto"]["grew"]]
    L += [""]
    if fast:
        L.append(f"Taken for speed: {len(fast)} scenes, the pieces at {min(fast):.2f}–"
                 f"{max(fast):.2f}x the table's frame time.")
    if kept:
        L.append(f"No quadrature but a table of the renderer's size (the table kept): "
                 f"{len(kept)} scenes, {min(kept):.2f}–{max(kept):.2f}x.")
    return "\n".join(L) + "\n"


def plot(results, path):
    """The pieces' frame time over the table's against the control points
    crossed (over all cells), one marker per scene by what "auto" took, into
    the PNG ``path`` (written atomically; nothing without matplotlib)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot (pip install .[bench])")
        return None
    from .speed_vs_error_common import write_file
    fig, ax = plt.subplots(figsize=(7, 4.2))
    groups = {("pieces", "speed"): ("o", "pieces for speed"),
              ("pieces", "accuracy"): ("s", "pieces for accuracy (the table off)"),
              ("table", "accuracy"): ("^", "table")}
    for (how, why), (marker, label) in groups.items():
        rows = [r for r in results["scenes"]
                if (r["auto"]["choice"], r["auto"]["reason"]) == (how, why)]
        if rows:
            ax.scatter([r["crossings_all"] for r in rows], [r["ratio"] for r in rows],
                       marker=marker, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(1.1, color="k", lw=0.8, ls=":")
    ax.axvline(results["fast_crossings"], color="grey", lw=0.8, ls="--",
               label=f"at most {results['fast_crossings']:g} crossed (visible cells) for speed")
    ax.set_xscale("symlog", linthresh=0.1)
    ax.set_xlim(left=0.0)
    ax.set_xlabel("control points crossed per probed segment (all cells)")
    ax.set_ylabel("pieces / table frame time")
    ax.set_title("Per-fragment pieces against the table (no quadrature)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    write_file(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small meshes and images, one round")
    p.add_argument("--min-s", type=float, default=3.0,
                   help="seconds of timed frames per integration and scene (at least 5 rounds)")
    p.add_argument("--out", default=str(results_dir()))
    a = p.parse_args(argv)
    t_start = time.perf_counter()
    rows = []
    base = None
    for name, mesh, field, tf, size in scenes(a.quick):
        auto = _choice(mesh, field, tf, size)
        base = auto["base_res"]
        m = measure(mesh, field, tf, size, a.min_s, rounds=1 if a.quick else None)
        row = {"name": name, "tets": int(mesh.n_cells), "size": size, "auto": auto,
               "crossings_all": _crossings(mesh, field, tf), **m}
        rows.append(row)
        print(f"{name}: pieces/table {m['ratio']:.3f} ({1e3 * m['pieces_s']:.1f} / "
              f"{1e3 * m['table_s']:.1f} ms), auto {auto['choice']} ({auto['reason']})",
              flush=True)
    results = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": a.quick,
               "fast_crossings": integration_choice.FAST_CROSSINGS, "base_res": base,
               "scenes": rows, "wall_s": time.perf_counter() - t_start}
    env = report.environment(gl=True)
    _, md = report.write(a.out, "integration_speed", results, markdown(results), env)
    plot(results, os.path.join(a.out, "integration_speed.png"))
    print(open(md).read())


if __name__ == "__main__":
    main()
