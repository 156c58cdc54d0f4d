"""The render benchmark's runners: one of our configurations or VTK's projected
tetrahedra per object, called once per view, and the loop that interleaves
them (:mod:`tetsprite.bench.render_throughput`)."""

import statistics
import time

from .. import renderer
from . import vtk_peer

__all__ = ["SharedTableTF", "Ours", "Vtk", "interleaved", "log"]


def log(msg):
    print(msg, flush=True)


class SharedTableTF(renderer.TransferFunction):
    """A transfer function whose pre-integration tables are computed once per
    set of arguments and shared by every renderer of this run (each renderer
    would otherwise rebuild the same table, ~2 s each; frames are not affected)."""

    def preintegrate(self, *args, **kwargs):
        memo = self.__dict__.setdefault("_tables", {})
        key = repr((args, sorted(kwargs.items())))
        if key not in memo:
            memo[key] = super().preintegrate(*args, **kwargs)
        return memo[key]


class Ours:
    """One of our configurations: a renderer, its scene and the render call."""

    def __init__(self, mesh, tf, size, fragment="planes", vertex="full", layout="compact",
                 cull=True, orders=None, footprint=None):
        kw = {} if footprint is None else {"footprint": footprint}
        self.r = renderer.Renderer(size, size, fragment=fragment, vertex=vertex, layout=layout, **kw)
        self.scene = self.r.scene(mesh, field="seismic", tf=tf)
        self.cull, self.orders, self.m = cull, orders, mesh.n_cells
        self.kind = "ours"

    def __call__(self, k, cam):
        order = None if self.orders is None else self.orders[k]
        c0 = time.process_time()
        f = self.r.render(self.scene, cam, order=order, cull=self.cull)
        cpu = time.process_time() - c0          # all threads: llvmpipe's and PoCL's
        t = f.timings
        # Sorting disabled (an order passed in): t_frame is the rendering alone.
        t_sort = t["sort"] if order is None else 0.0
        t_render = t["total"] - t["sort"]
        return {"t_sorting": t_sort, "t_rendering": t_render, "t_frame": t_sort + t_render,
                "cpu_s": cpu, "draw": t["draw"], "cull": t["cull"], "readback": t["readback"],
                "n_drawn": int(f.n_drawn), "n_quads": int(f.n_quads or 0),
                "bytes_uploaded": int(f.bytes_uploaded), "image": f.image}

    def statistics(self, cam, order=None, early_termination=True):
        """One untimed frame with fragment statistics (``Frame.statistics``),
        with or without early termination; returns the frame."""
        r, saved = self.r, self.r.termination
        r.statistics = True
        if not early_termination:
            r.termination = None
        try:
            return r.render(self.scene, cam, order=order, cull=self.cull)
        finally:
            r.statistics, r.termination = False, saved

    def release(self):
        self.r.release()


class Vtk:
    def __init__(self, mesh, tf, size, cap_s):
        self.peer = vtk_peer.VtkPeer(mesh, "seismic", tf, size, size, mapper="projected", cap_s=cap_s)
        self.kind = "vtk"

    def __call__(self, k, cam):
        img, secs = self.peer.render(cam)
        return {"t_frame": secs, "t_rendering": secs, "cpu_s": self.peer.last.get("cpu", float("nan")),
                "image": img}

    def release(self):
        self.peer.release()


def interleaved(runners, cams, m):
    """Warm every runner up on the first view, then render every view with
    every runner (the runners' order alternates from view to view).
    Returns {name: {"frames": [...], "median": {...}}}; a runner that raises
    is dropped with its reason."""
    out, live = {}, dict(runners)
    for name, run in list(live.items()):
        try:
            run(0, cams[0])
        except Exception as exc:
            log(f"    {name}: skipped ({type(exc).__name__}: {exc})")
            out[name] = {"skipped": f"{type(exc).__name__}: {exc}"}
            del live[name]
    frames = {name: [] for name in live}
    for k, cam in enumerate(cams):
        names = list(live) if k % 2 == 0 else list(live)[::-1]
        for name in names:
            if name not in live:
                continue
            try:
                rec = live[name](k, cam)
            except Exception as exc:
                log(f"    {name}: dropped at view {k} ({type(exc).__name__}: {exc})")
                out[name] = {"skipped": f"{type(exc).__name__}: {exc}", "frames": frames.pop(name)}
                del live[name]
                continue
            rec.pop("image", None)
            frames[name].append(rec)
    for name, fr in frames.items():
        keys = [k for k, v in fr[0].items() if isinstance(v, (int, float))]
        med = {k: float(statistics.median(r[k] for r in fr)) for k in keys}
        med["tets_per_s"] = m / med["t_frame"]
        if "n_drawn" in med:
            med["drawn_tets_per_s"] = med["n_drawn"] / med["t_frame"]
        spread = [r["t_frame"] for r in fr]
        med["t_frame_min"], med["t_frame_max"] = min(spread), max(spread)
        out[name] = {"frames": fr, "median": med}
        log(f"    {name:<22} t_frame {med['t_frame']:7.3f} s  ({min(spread):.3f}-{max(spread):.3f})"
            f"  {med['tets_per_s'] / 1e6:6.2f} M tets/s"
            + (f"  drawn {med['n_drawn'] / 1e6:.2f} M" if "n_drawn" in med else ""))
    return out
