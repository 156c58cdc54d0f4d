"""Speed against error: frame time vs. image error against the exact reference.

For each scene (mesh, field, a transfer function with a narrow opaque band --
the case where the pre-integration table's resolution matters -- a camera and
an image size) this computes the exact image of CONTRACT.md once with
``renderer.render_reference`` (cached on disk under ``bench/cache/``, keyed
by a hash of the scene, the mesh's arrays, the camera, the size, ``tf.key()``
and the reference code), then renders the scene in a set of configurations
and measures, for each one,

* the frame time: sort + render (cull, upload, draw with GL finished,
  read-back), each the median of ``--frames`` runs (more when they are
  short) after one warm-up run; the sort is timed per sort method, the
  render per configuration, and the frame time is their sum.  All
  configurations of a scene stay alive together and are timed in
  interleaved rounds, so that load from elsewhere on a shared machine falls
  alike on all of them;
* the error of the image against the reference: ``renderer.image_error``,
  RMSE and maximum over all pixels and the four channels, in 1/255.

Configurations vary one axis at a time around the default (planes fragment,
RGBA32F, a 128 x 128 x 64 table with a log length axis, the exact sort,
point sprites), plus a few combinations: table resolution x length axis,
framebuffer format, fragment algorithm, sort (exact, plain MPVO, VTK's
centroid depth sort, none), point sprites vs. geometry-shader quads.  VTK's
unstructured-grid volume mappers run as peers on the same scene and camera
(``bench/vtk_peer.py``), each in a child process, skipped when a frame
exceeds ``--peer-cap`` seconds.

Writes bench/results/speed_vs_error.{json,md,png}.  Numbers are this
machine's (Mesa llvmpipe when there is no GPU); the report names the GL
renderer and the CPU count.
"""

import argparse
import hashlib
import json
import logging
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .. import sorter
from ..renderer.image import image_error
from ..renderer.transfer import TransferFunction
from ..sorter.view import Camera
from . import HERE, cache_dir, data_dir, results_dir

__all__ = ["SCENES", "Config", "BenchScene", "build_scene", "configurations", "reference_key",
           "cached_reference", "tiled_reference", "measure_sorts", "measure_configs",
           "pareto_front", "run", "main"]

log = logging.getLogger("tetsprite.bench.speed_vs_error")

DATA = str(data_dir())
RESULTS = str(results_dir())
CACHE = str(cache_dir())
SCENES = ("seismic", "comb", "delaunay", "spx")
PEERS = ("projected", "raycast", "zsweep")
SORTS = ("exact", "mpvo", "centroid", "none")
# Source files whose change invalidates cached references.
REFERENCE_SOURCES = ("renderer/exact.py", "renderer/segments.py", "renderer/transfer.py",
                     "sorter/rays.py")
# Rows per tile of an orthographic reference (bounds its memory: ~1 GB per 64k rays
# through a 1.25M-tet grid).
TILE_ROWS = 128
# Errors are plotted on a log axis; exact zeros are drawn at this floor.
ERROR_FLOOR = 1e-3


class SceneUnavailable(RuntimeError):
    """A scene's data is missing (the message says which file)."""


# ---------------------------------------------------------------------- scenes
@dataclass
class BenchScene:
    """One benchmark scene: what is rendered, from where, at which size."""
    name: str
    mesh: object
    field: str
    tf: TransferFunction
    cam: Camera
    width: int
    height: int
    description: str = ""
    notes: list = field(default_factory=list)


def band_tf(values, center, width, tau_max, name="viridis"):
    """viridis over the field's range with one narrow opaque band (fractions of the range)."""
    lo, hi = float(np.min(values)), float(np.max(values))
    return TransferFunction.from_colormap(name, field_range=(lo, hi), tau_max=tau_max,
                                          opacity="band", band_center=center, band_width=width)


def _delaunay_mesh(n_points, seed=7):
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    p = rng.random((n_points, 3))
    tets = Delaunay(p).simplices
    x, y, z = p.T
    f = (0.5 + 0.25 * np.sin(3 * np.pi * x) * np.sin(2 * np.pi * y)
         + 0.25 * np.cos(2.4 * np.pi * z + 1.0) * np.cos(np.pi * x))
    return sorter.TetMesh(p, tets, fields={"wave": f}, drop_degenerate=True)


def build_scene(name, quick=False, size=None):
    """The benchmark scene ``name`` (one of :data:`SCENES`).

    quick : smaller images (128^2) and a 31^3 seismic grid instead of 63^3.
    size : (width, height), overrides the scene's size.
    Raises :class:`SceneUnavailable` when its data file is absent.
    """
    side = 128 if quick else 512
    if name == "seismic":
        n = 31 if quick else 63
        mesh = sorter.seismic_grid(n)
        fld = "seismic"
        tf = band_tf(mesh.field(fld), center=0.14, width=0.06, tau_max=20.0)
        cam = Camera.orbit(mesh, 30, 20)
        desc = f"seismic grid {n}^3 hexes x 5 tets (generated), orthographic orbit (30, 20)"
    elif name == "comb":
        path = os.path.join(DATA, "comb", "comb_tets.vtu")
        if not os.path.exists(path):
            raise SceneUnavailable(f"data file {path} is absent (set TETSPRITE_DATA)")
        mesh = sorter.read_mesh(path)
        fld = "density"
        tf = band_tf(mesh.field(fld), center=0.4, width=0.08, tau_max=2.0)
        cam = Camera.orbit(mesh, 30, 20, perspective=True)
        desc = "Combustion Chamber (comb_tets.vtu; real, non-convex), perspective orbit (30, 20)"
    elif name == "delaunay":
        npts = 5000 if quick else 20000
        mesh = _delaunay_mesh(npts)
        fld = "wave"
        tf = band_tf(mesh.field(fld), center=0.55, width=0.06, tau_max=30.0)
        cam = Camera.orbit(mesh, 40, 25, perspective=True)
        desc = (f"Delaunay of {npts} random points in the unit cube (scipy, seed 7; convex), "
                "perspective orbit (40, 25)")
    elif name == "spx":
        path = os.path.join(DATA, "spx", "spx.inp")
        if not os.path.exists(path):
            raise SceneUnavailable(f"data file {path} is absent (set TETSPRITE_DATA)")
        mesh = sorter.read_mesh(path, drop_degenerate=True)
        fld = "density"
        tf = band_tf(mesh.field(fld), center=0.12, width=0.08, tau_max=4.0)
        cam = Camera.orbit(mesh, 20, 30)
        desc = "SPX (spx.inp, degenerate cells dropped; strongly non-convex), orthographic orbit (20, 30)"
    else:
        raise ValueError(f"unknown scene {name!r}; choose from {', '.join(SCENES)}")
    w, h = size if size is not None else (side, side)
    return BenchScene(name, mesh, fld, tf, cam, int(w), int(h), desc)


# ---------------------------------------------------------------------- reference
def _sha(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def mesh_digest(mesh, field_name):
    """Hash of the mesh's identity: points, cells and the field's values."""
    return _sha(mesh.points, mesh.tets, mesh.field(field_name))


def _code_digest():
    h = hashlib.sha256()
    for rel in REFERENCE_SOURCES:
        p = os.path.join(HERE.parent, rel)
        h.update(rel.encode())
        if os.path.exists(p):
            with open(p, "rb") as f:
                h.update(f.read())
    return h.hexdigest()[:16]


def reference_key(scene, n_gauss=6):
    """The cache key of ``scene``'s reference image (24 hex digits)."""
    ident = {"scene": scene.name, "mesh": mesh_digest(scene.mesh, scene.field),
             "field": scene.field, "camera": scene.cam.to_dict(), "size": [scene.width, scene.height],
             "tf": scene.tf.key(), "n_gauss": int(n_gauss), "code": _code_digest()}
    text = json.dumps(ident, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def tiled_reference(mesh, field_name, tf, cam, width, height, tile_rows=TILE_ROWS, n_gauss=6):
    """``renderer.render_reference``, in bands of ``tile_rows`` rows for an
    orthographic camera (each band is an orthographic camera whose pixel rays
    are exactly the band's rays of the full image), whole for a perspective one."""
    from ..renderer import exact as refmod
    if cam.kind != "ortho" or height <= tile_rows:
        return refmod.render_reference(mesh, field_name, tf, cam, width, height, n_gauss=n_gauss)
    _, upp, _ = cam.basis()
    hh = float(cam.half_height)
    out = np.empty((height, width, 4), np.float32)
    for j0 in range(0, height, tile_rows):
        j1 = min(height, j0 + tile_rows)
        centre = np.asarray(cam.center) + hh * (1.0 - (j0 + j1) / height) * upp
        band = Camera.ortho(cam.view_dir, cam.up, centre, hh * (j1 - j0) / height)
        out[j0:j1] = refmod.render_reference(mesh, field_name, tf, band, width, j1 - j0,
                                             n_gauss=n_gauss)
    return out


def _atomic_write(path, write):
    folder = os.path.dirname(path) or "."
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp makes files private
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def cached_reference(scene, cache_dir=CACHE, n_gauss=6):
    """The exact image of ``scene``, from ``cache_dir`` or computed once and stored there.

    Returns (image (h, w, 4) float32, info dict: key, path, cached (bool), seconds
    (of the computation, then or now)).
    """
    key = reference_key(scene, n_gauss)
    path = os.path.join(cache_dir, f"ref-{scene.name}-{scene.width}x{scene.height}-{key}.npy")
    meta_path = path[:-4] + ".json"
    if os.path.exists(path):
        try:
            img = np.load(path)
            if img.shape == (scene.height, scene.width, 4):
                meta = {}
                if os.path.exists(meta_path):
                    with open(meta_path) as f:
                        meta = json.load(f)
                return img, {"key": key, "path": path, "cached": True,
                             "seconds": meta.get("seconds")}
        except (OSError, ValueError) as exc:
            log.warning("unreadable cached reference %s (%s); recomputing", path, exc)
    t0 = time.perf_counter()
    img = tiled_reference(scene.mesh, scene.field, scene.tf, scene.cam, scene.width, scene.height,
                          n_gauss=n_gauss)
    secs = time.perf_counter() - t0
    img = np.ascontiguousarray(img, dtype=np.float32)
    _atomic_write(path, lambda f: np.save(f, img))
    meta = {"scene": scene.name, "size": [scene.width, scene.height], "tf": scene.tf.key(),
            "camera": scene.cam.to_dict(), "seconds": secs, "n_gauss": n_gauss}
    _atomic_write(meta_path, lambda f: f.write(json.dumps(meta, indent=1, default=str).encode()))
    return img, {"key": key, "path": path, "cached": False, "seconds": secs}


# ---------------------------------------------------------------------- configurations
@dataclass(frozen=True)
class Config:
    """One renderer configuration (defaults: what ships)."""
    name: str = "default"
    axis: str = "default"
    framebuffer: str = "rgba32f"
    fragment: str = "planes"
    table_res: tuple = (128, 64)
    length_axis: str = "log"
    sort: str = "exact"
    primitive: str = "sprites"       # "sprites" or "quads" (every cell through the geometry shader)

    def renderer_kwargs(self):
        return {"framebuffer": self.framebuffer, "fragment": self.fragment,
                "table_res": tuple(self.table_res), "length_axis": self.length_axis}

    def options(self):
        d = asdict(self)
        d["table_res"] = list(self.table_res)
        return d


DEFAULT = Config()


def configurations(quick=False):
    """The configurations measured: the default, one axis at a time, a few combinations."""
    d = DEFAULT
    out = [d]
    for res in ((32, 128) if quick else (32, 64, 128, 256)):
        for axis in ("log", "linear"):
            if (res, res // 2) == d.table_res and axis == d.length_axis:
                continue
            out.append(replace(d, name=f"table {res}x{res}x{res // 2} {axis}", axis="table",
                               table_res=(res, res // 2), length_axis=axis))
    for fb in ("rgba16f", "rgba8"):
        out.append(replace(d, name=fb, axis="framebuffer", framebuffer=fb))
    out.append(replace(d, name="paper fragment", axis="fragment", fragment="paper"))
    for s in SORTS[1:]:
        out.append(replace(d, name=f"{s} sort", axis="sort", sort=s))
    out.append(replace(d, name="quads", axis="primitive", primitive="quads"))
    # Combinations along the front: the cheaper sort with a finer table, a
    # half-float framebuffer and the paper's fragment stage.
    out.append(replace(d, name="mpvo + rgba16f", axis="combo", sort="mpvo", framebuffer="rgba16f"))
    out.append(replace(d, name="mpvo + rgba16f + paper", axis="combo", sort="mpvo",
                       framebuffer="rgba16f", fragment="paper"))
    out.append(replace(d, name="lean: table 64 + mpvo + rgba16f", axis="combo", sort="mpvo",
                       framebuffer="rgba16f", table_res=(64, 32)))
    out.append(replace(d, name="fine: table 256 + mpvo", axis="combo", table_res=(256, 128),
                       sort="mpvo"))
    out.append(replace(d, name="fine + rgba16f + paper", axis="combo", table_res=(256, 128),
                       sort="mpvo", framebuffer="rgba16f", fragment="paper"))
    return out


# ---------------------------------------------------------------------- measuring
def centroid_order(centroids, view_dir):
    """VTK's cell-centre depth sort (vtkCellCenterDepthSort): front to back by the
    centroids' depth along the view direction (for perspective views too)."""
    depth = centroids @ np.asarray(view_dir, dtype=np.float64)
    return np.argsort(depth, kind="stable").astype(np.int32)


# Short measurements are repeated until they add up to this many seconds (at most
# MAX_FRAMES runs): a median of 3 runs of a 5 ms frame is mostly noise.
MIN_TIMED_S = 0.5
MAX_FRAMES = 25


def _repeats(frames, first_s):
    """Timed runs after a warm-up run that took ``first_s`` seconds."""
    want = max(1, int(frames))
    if first_s > 0:
        want = max(want, min(MAX_FRAMES, int(math.ceil(MIN_TIMED_S / first_s))))
    return want


def _rotation(n, k):
    """Indices 0..n-1 starting at k mod n (the order of round k)."""
    k %= max(n, 1)
    return list(range(k, n)) + list(range(k))


def measure_sorts(scene, frames, sorts=SORTS, backend="auto"):
    """Order and median seconds of each sort method for ``scene``'s view,
    timed in interleaved rounds after one warm-up call each:
    {method: {"order", "seconds", "min_s", "runs", ...}}, plus ``"_topology_s"``,
    ``"_device"`` and ``"_convex"``."""
    out, calls = {}, {}
    if any(s in ("exact", "mpvo") for s in sorts):
        t0 = time.perf_counter()
        topo = sorter.Topology(scene.mesh)
        srt = sorter.Sorter(topo, backend=backend)
        out["_topology_s"] = time.perf_counter() - t0
        out["_device"] = srt.device_name
        out["_convex"] = bool(topo.is_convex)
        grid = sorter.PixelGrid.from_camera(scene.cam, scene.width, scene.height)
    for s in sorts:
        if s in ("exact", "mpvo"):
            calls[s] = (lambda mode: lambda: srt.sort(**scene.cam.sort_args(), mode=mode,
                                                       grid=grid))(s)
        elif s == "centroid":
            mesh = scene.mesh
            cents = mesh.local_points[mesh.tets].mean(axis=1)   # once per mesh, as VTK caches them
            calls[s] = lambda: centroid_order(cents, scene.cam.view_dir)
        elif s == "none":
            out[s] = {"order": np.arange(scene.mesh.n_cells, dtype=np.int32), "seconds": 0.0,
                      "min_s": 0.0, "runs": 0}
        else:
            raise ValueError(f"unknown sort {s!r}")
    names = list(calls)
    last, first = {}, 0.0
    for n in names:
        t0 = time.perf_counter()
        last[n] = calls[n]()
        first += time.perf_counter() - t0
    samples = {n: [] for n in names}
    for k in range(_repeats(frames, first)):
        for i in _rotation(len(names), k):
            n = names[i]
            t0 = time.perf_counter()
            last[n] = calls[n]()
            samples[n].append(time.perf_counter() - t0)
    for n in names:
        res = last[n]
        row = {"seconds": statistics.median(samples[n]), "min_s": min(samples[n]),
               "runs": len(samples[n])}
        if isinstance(res, np.ndarray):
            row["order"] = res
        else:
            row.update(order=np.asarray(res.order, np.int32), released=int(res.released),
                       extra_edges=int(res.extra_edges))
        out[n] = row
    return out


def measure_configs(scene, configs, orders, frames, ref=None):
    """Render ``scene`` in every configuration: one renderer per configuration,
    all alive together, one warm-up frame each, then interleaved rounds (each
    configuration once per round, the order rotated) so that the machine's
    load falls alike on all of them.  ``orders`` maps a sort method to its order.

    Returns a list of (row dict, last image): median and min render seconds
    (Frame.timings["total"]: cull, upload, draw finished, read-back), draw
    seconds, one-off setup and table seconds, counts, the error against ``ref``.
    """
    from ..renderer.draw import Renderer
    live = []
    try:
        for cfg in configs:
            t0 = time.perf_counter()
            r = Renderer(scene.width, scene.height, **cfg.renderer_kwargs())
            live.append([cfg, r, None, None, [], []])
            if cfg.primitive == "quads":
                r.max_point_size = 0.0      # every cell through the geometry-shader quad path
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                live[-1][2] = r.scene(scene.mesh, field=scene.field, tf=scene.tf)
            live[-1].append(time.perf_counter() - t0)
            live[-1].append(sorted({str(w.message) for w in caught}))
        first = 0.0
        for item in live:
            cfg, r, sc = item[:3]
            item[3] = r.render(sc, scene.cam, order=orders[cfg.sort])
            first += item[3].timings["total"]
        rounds = _repeats(frames, first)
        log.info("%s: %d configurations, %d rounds after a warm-up round of %.1f s", scene.name,
                 len(live), rounds, first)
        for k in range(rounds):
            for i in _rotation(len(live), k):
                cfg, r, sc = live[i][:3]
                fr = r.render(sc, scene.cam, order=orders[cfg.sort])
                live[i][3] = fr
                live[i][4].append(fr.timings["total"])
                live[i][5].append(fr.timings["draw"])
        out = []
        for cfg, r, sc, fr, renders, draws, setup, said in live:
            row = {"render_s": statistics.median(renders), "render_min_s": min(renders),
                   "draw_s": statistics.median(draws), "frames": len(renders), "setup_s": setup,
                   "table_s": sc.timings.get("table"), "n_drawn": int(fr.n_drawn),
                   "n_sprites": int(fr.n_sprites), "n_quads": int(fr.n_quads),
                   "n_runs": int(fr.n_runs), "gl_renderer": r.info.get("renderer"),
                   "gl_version": r.info.get("version"), "warnings": said}
            if ref is not None:
                row.update(image_error(fr.image, ref))
            out.append((row, fr.image))
        return out
    finally:
        for item in live:
            item[1].release()


def pareto_front(times, errors):
    """Indices of the points not dominated in (time, error), both minimised, by
    increasing time (then error, then index).  A point is dominated when another
    is no worse in both and better in one; equal points do not dominate each
    other, so ties are all on the front.  Non-finite points are never on it."""
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"times and errors must be 1-D of one length, got {t.shape}, {e.shape}")
    ok = np.isfinite(t) & np.isfinite(e)
    front = []
    for i in np.flatnonzero(ok):
        others = ok.copy()
        others[i] = False
        dom = others & (t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i]))
        if not dom.any():
            front.append(int(i))
    return sorted(front, key=lambda i: (t[i], e[i], i))


# ---------------------------------------------------------------------- peers
def _peer_module():
    """(vtk_peer module or None, reason)."""
    import importlib
    try:
        vtk_peer = importlib.import_module(f"{__package__}.vtk_peer")
    except Exception as exc:    # missing, or failing at import
        return None, f"bench/vtk_peer.py unavailable ({type(exc).__name__}: {exc})"
    try:
        ok, reason = vtk_peer.vtk_available()
    except Exception as exc:
        return None, f"vtk_peer.vtk_available() failed ({type(exc).__name__}: {exc})"
    if not ok:
        return None, f"VTK unavailable: {reason}"
    return vtk_peer, ""


def _peer_worker(spec):
    """Child process: render one scene with one VTK mapper, reporting progress
    lines to spec["progress"] and the result to spec["result"] (.npz)."""
    def note(**kw):
        with open(spec["progress"], "a") as f:
            f.write(json.dumps(dict(kw, t=time.time())) + "\n")
    mod, reason = _peer_module()
    if mod is None:
        note(status="failed", reason=reason)
        return 0
    scene = build_scene(spec["scene"], quick=spec["quick"], size=tuple(spec["size"]))
    note(status="setup")
    cap = float(spec["cap"])
    t0 = time.perf_counter()
    args = (scene.mesh, scene.field, scene.tf, scene.width, scene.height)
    try:
        peer = mod.VtkPeer(*args, mapper=spec["mapper"], cap_s=cap)
    except TypeError:           # a VtkPeer without a time cap of its own
        peer = mod.VtkPeer(*args, mapper=spec["mapper"])
    setup = time.perf_counter() - t0
    timeout = getattr(mod, "PeerTimeout", None)
    times, first = [], None
    try:
        note(status="frame", k=0)
        try:
            img, secs = peer.render(scene.cam, warm_up=False)      # the warm-up frame
        except TypeError:
            img, secs = peer.render(scene.cam)
        first = float(secs)
        if first <= cap:
            n = _repeats(spec["frames"], first) if first * spec["frames"] <= cap else 1
            for k in range(n):
                note(status="frame", k=k + 1)
                img, secs = peer.render(scene.cam)
                times.append(float(secs))
                if secs > cap:
                    break
    except Exception as exc:
        if timeout is not None and isinstance(exc, timeout):
            note(status="failed", reason=f"over the {cap:.0f} s cap: {exc}")
            return 0
        raise
    info = getattr(peer, "info", {})
    release = getattr(peer, "release", None)
    if release is not None:
        release()
    np.savez(spec["result"], image=np.asarray(img, np.float32), times=np.array(times),
             first=first, setup=setup, info=json.dumps(info, default=str))
    note(status="done")
    return 0


def run_peer(scene, mapper, quick, frames, cap, ref, workdir):
    """Run one VTK mapper on ``scene`` in a child process; a dict row (with a
    ``skipped`` reason when it did not finish within the cap)."""
    progress = os.path.join(workdir, f"{scene.name}-{mapper}.log")
    result = os.path.join(workdir, f"{scene.name}-{mapper}.npz")
    spec = {"scene": scene.name, "quick": quick, "size": [scene.width, scene.height],
            "mapper": mapper, "frames": frames, "cap": cap, "progress": progress, "result": result}
    cmd = [sys.executable, "-m", "tetsprite.bench.speed_vs_error", "--peer-worker", json.dumps(spec)]
    env = dict(os.environ)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    row = {"name": f"VTK {mapper}", "peer": mapper}
    setup_allowance = 30.0 + cap
    started = time.time()
    reason = None
    while proc.poll() is None:
        time.sleep(0.2)
        lines = []
        if os.path.exists(progress):
            with open(progress) as f:
                lines = [json.loads(x) for x in f if x.strip()]
        last = lines[-1] if lines else {"status": "starting", "t": started}
        limit = cap + 10.0 if last["status"] == "frame" else setup_allowance
        if time.time() - last["t"] > limit:
            what = (f"frame {last.get('k', 0)} ran over {cap:.0f} s" if last["status"] == "frame"
                    else f"setup took over {setup_allowance:.0f} s")
            reason = f"stopped: {what}"
            proc.kill()
            proc.wait()
            break
    output = proc.stdout.read().decode(errors="replace") if proc.stdout else ""
    if reason is None and os.path.exists(progress):
        with open(progress) as f:
            lines = [json.loads(x) for x in f if x.strip()]
        if lines and lines[-1]["status"] == "failed":
            reason = lines[-1]["reason"]
    if reason is None and not os.path.exists(result):
        tail = output.strip().splitlines()[-1] if output.strip() else f"exit status {proc.returncode}"
        reason = f"the peer process failed: {tail}"
    if reason is not None:
        row["skipped"] = reason
        return row
    data = np.load(result)
    first, times = float(data["first"]), [float(x) for x in data["times"]]
    row.update(setup_s=float(data["setup"]), first_s=first, info=json.loads(str(data["info"])))
    row["_image"] = np.asarray(data["image"], np.float32)
    if first > cap or not times or max(times) > cap:
        row["skipped"] = f"a frame took {max([first] + times):.1f} s, over the {cap:.0f} s cap"
        return row
    row.update(frame_s=statistics.median(times), render_s=statistics.median(times),
               sort_s=None, frames=len(times))
    row.update(image_error(data["image"], ref))
    return row


# ---------------------------------------------------------------------- one scene
def run_scene(scene, configs, frames, peers, quick, peer_cap, cache_dir, workdir, images_dir=None):
    """Every measurement of one scene -> a dict (see the JSON report)."""
    mesh = scene.mesh
    log.info("%s: %d tets, %d points, %dx%d", scene.name, mesh.n_cells, mesh.n_points,
             scene.width, scene.height)
    ref, rinfo = cached_reference(scene, cache_dir)
    log.info("%s: reference %s (%.1f s)", scene.name, "from cache" if rinfo["cached"] else "computed",
             rinfo["seconds"] or float("nan"))
    if images_dir is not None:
        from ..renderer.image import save_png
        save_png(ref, os.path.join(images_dir, f"{scene.name}-reference.png"))
    sorts = measure_sorts(scene, frames, sorted({c.sort for c in configs}, key=SORTS.index))
    measured = measure_configs(scene, configs, {k: v["order"] for k, v in sorts.items()
                                                if not k.startswith("_")}, frames, ref)
    rows = []
    for cfg, (row, img) in zip(configs, measured):
        s = sorts[cfg.sort]
        row = {"name": cfg.name, "axis": cfg.axis, "options": cfg.options(), "sort_s": s["seconds"],
               **row}
        row["frame_s"] = row["sort_s"] + row["render_s"]
        rows.append(row)
        log.info("%s: %-28s frame %7.1f ms  rmse %7.3f  max %6.1f", scene.name, cfg.name,
                 1e3 * row["frame_s"], row["rmse_255"], row["max_255"])
        if images_dir is not None:
            from ..renderer.image import save_png
            save_png(img, os.path.join(images_dir, f"{scene.name}-{_slug(cfg.name)}.png"))
    peer_rows, skipped = [], []
    for mapper in peers:
        pr = run_peer(scene, mapper, quick, frames, peer_cap, ref, workdir)
        img = pr.pop("_image", None)
        if images_dir is not None and img is not None:
            from ..renderer.image import save_png
            save_png(img, os.path.join(images_dir, f"{scene.name}-vtk-{mapper}.png"))
        if "skipped" in pr:
            log.warning("%s: peer %s skipped: %s", scene.name, mapper, pr["skipped"])
            skipped.append({"what": pr["name"], "reason": pr["skipped"]})
        else:
            log.info("%s: %-28s frame %7.1f ms  rmse %7.3f  max %6.1f", scene.name, pr["name"],
                     1e3 * pr["frame_s"], pr["rmse_255"], pr["max_255"])
        peer_rows.append(pr)
    everything = rows + [p for p in peer_rows if "skipped" not in p]
    front = pareto_front([x["frame_s"] for x in everything], [x["rmse_255"] for x in everything])
    for i, x in enumerate(everything):
        x["pareto"] = i in front
    gl = rows[0]["gl_renderer"] if rows else None
    return {
        "name": scene.name, "description": scene.description, "n_tets": int(mesh.n_cells),
        "n_points": int(mesh.n_points), "field": scene.field, "width": scene.width,
        "height": scene.height, "camera": scene.cam.to_dict(), "tf": scene.tf.to_dict(),
        "tf_key": scene.tf.key(), "convex": sorts.get("_convex"),
        "topology_s": sorts.get("_topology_s"), "sort_device": sorts.get("_device"),
        "sort_info": {k: {kk: vv for kk, vv in v.items() if kk != "order"}
                      for k, v in sorts.items() if not k.startswith("_")},
        "reference": {"key": rinfo["key"], "cached": rinfo["cached"], "seconds": rinfo["seconds"],
                      "tiled": scene.cam.kind == "ortho" and scene.height > TILE_ROWS,
                      "mean_alpha": float(ref[..., 3].mean()),
                      "covered": float((ref[..., 3] > 1 / 255).mean())},
        "gl_renderer": gl, "rows": rows, "peers": peer_rows, "skipped": skipped,
        "front": [everything[i]["name"] for i in front],
    }


def _slug(text):
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")


# ---------------------------------------------------------------------- report
def _ms(x):
    return "—" if x is None else (f"{1e3 * x:.1f}" if x < 10 else f"{1e3 * x:.0f}")


def _fmt_err(x):
    return "—" if x is None else (f"{x:.3f}" if x < 10 else f"{x:.1f}")


def write_md(report, path):
    m = report["machine"]
    L = ["# Speed against error", "",
         f"Measured on this machine: **{m['gl_renderer']}** ({m['gl_version']}), "
         f"{m['cpu_count']} CPU cores ({m['processor']}), LP_NUM_THREADS={m['lp_num_threads']}; "
         f"sort on {m['sort_device']}. Absolute times are this machine's only; read them as ratios.",
         "",
         "**Frame time** = sort + render (cull, upload, draw with GL finished, read-back), each the "
         f"median of at least {report['frames']} run(s) after one warm-up (short ones are repeated "
         f"up to {MAX_FRAMES} times or {MIN_TIMED_S} s); the sort is timed per sort method, the "
         "render per configuration. All configurations of a scene are alive together and timed in "
         "interleaved rounds (each once per round, order rotated), so load from elsewhere on this "
         "shared machine falls alike on all; peers run afterwards in their own processes. One-off "
         "work (topology, pre-integration table, uploads) is not in the frame time. "
         "**Error** = `renderer.image_error` against the exact "
         "reference (`renderer.render_reference`: per-pixel float64 ray-cell clipping, Gauss-Legendre "
         "quadrature of the continuous transfer function, no table): RMSE and maximum over all pixels "
         "and the four premultiplied channels, in 1/255. Ours and the references are computed at the "
         "same size as the timed frame (orthographic references in bands of "
         f"{TILE_ROWS} rows with exactly the full image's rays). Every scene's transfer function is "
         "viridis with one narrow opaque band (`opacity=\"band\"`), the case where the table's "
         "resolution matters; cells the band makes invisible are culled (`n drawn`).",
         "",
         "Default: planes fragment, RGBA32F, table 128x128x64 with a log length axis, exact sort "
         "(`Sorter.sort(mode=\"exact\", grid=PixelGrid.from_camera(cam, w, h))`), point sprites. "
         "Each other row changes one axis (column *varies*) unless it is a *combo*. Sorts: *mpvo* = "
         "adjacency graph only; *centroid* = argsort of the cell centroids' depth along the view "
         "direction (VTK's vtkCellCenterDepthSort, also used in perspective); *none* = mesh order. "
         "*quads* = every cell through the geometry-shader quad path (`max_point_size = 0`). "
         "Peers: VTK's unstructured-grid volume mappers on the same scene, camera and size "
         f"(`bench/vtk_peer.py`), each in its own process, skipped above {report['peer_cap']:.0f} s "
         "per frame. ★ = on the Pareto front (frame time and RMSE, ours and peers together).",
         "", f"Run: {report['date']}, {report['wall_s']:.0f} s in all"
         + (" (quick mode: 128^2 images, smaller meshes, fewer tables)." if report["quick"] else "."),
         "", "![speed vs error](speed_vs_error.png)", ""]
    L += summary_lines(report)
    for sc in report["scenes"]:
        ref = sc["reference"]
        L += [f"## {sc['name']}: {sc['n_tets']:,} tets, {sc['width']}x{sc['height']}", "",
              f"{sc['description']}. Field `{sc['field']}`, convex: {sc['convex']}. Reference "
              f"{'from cache' if ref['cached'] else 'computed'} ({ref['seconds']:.1f} s to compute"
              f"{', in row bands' if ref['tiled'] else ''}); it covers {100 * ref['covered']:.0f} % "
              f"of the pixels, mean alpha {ref['mean_alpha']:.3f}. Topology {sc['topology_s']:.2f} s "
              "(once).", ""]
        si = dict(sorted(sc["sort_info"].items(), key=lambda kv: SORTS.index(kv[0])
                         if kv[0] in SORTS else len(SORTS)))
        sorts = ", ".join(f"{k} {_ms(v['seconds'])} ms" + (f" ({v['released']} released, "
                          f"{v['extra_edges']} extra edges)" if "released" in v else "")
                          for k, v in si.items())
        L += [f"Sort per view ({sc['sort_device']}): {sorts}.", ""]
        L += ["| configuration | varies | frame ms | sort ms | render ms | draw ms | RMSE/255 | "
              "max/255 | n drawn | quads | table s | front |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|:-:|"]
        for r in sc["rows"]:
            L.append(f"| {r['name']} | {r['axis']} | {_ms(r['frame_s'])} | {_ms(r['sort_s'])} | "
                     f"{_ms(r['render_s'])} | {_ms(r['draw_s'])} | {_fmt_err(r['rmse_255'])} | "
                     f"{_fmt_err(r['max_255'])} | {r['n_drawn']:,} | {r['n_quads']:,} | "
                     f"{r['table_s']:.2f} | {'★' if r['pareto'] else ''} |")
        for p in sc["peers"]:
            if "skipped" in p:
                L.append(f"| {p['name']} | peer | skipped: {p['skipped']} | | | | | | | | | |")
            else:
                L.append(f"| {p['name']} | peer | {_ms(p['frame_s'])} | | | | "
                         f"{_fmt_err(p['rmse_255'])} | {_fmt_err(p['max_255'])} | | | | "
                         f"{'★' if p['pareto'] else ''} |")
        L.append("")
        d = next((r for r in sc["rows"] if r["axis"] == "default"), None)
        if d is not None:
            L += ["Against the default (frame-time ratio, RMSE ratio): " + "; ".join(
                f"{r['name']} {r['frame_s'] / d['frame_s']:.2f}x, "
                f"{(r['rmse_255'] / d['rmse_255']) if d['rmse_255'] > 0 else float('nan'):.2f}x"
                for r in sc["rows"] if r is not d) + ".", ""]
        said = {}
        for r in sc["rows"]:
            for w in r.get("warnings", []):
                said.setdefault(w, []).append(r["name"])
        for w, names in said.items():
            who = ", ".join(names) if len(names) <= 4 else f"{len(names)} configurations"
            L += [f"Renderer warning ({who}): \"{w}\"", ""]
        if sc["skipped"]:
            L += ["Skipped: " + "; ".join(f"{s['what']}: {s['reason']}" for s in sc["skipped"]) + ".", ""]
    if report["skipped_scenes"]:
        L += ["## Skipped scenes", ""] + [f"- {s['scene']}: {s['reason']}"
                                          for s in report["skipped_scenes"]] + [""]
    if report.get("peer_note"):
        L += ["## Peers", "", report["peer_note"], ""]
    text = "\n".join(L)
    _atomic_write(path, lambda f: f.write(text.encode()))


def summary_lines(report):
    """The summary table of the report: per scene, the default, the fastest of
    ours within 10 % of the default's RMSE, the most accurate of ours, each peer."""
    if not report["scenes"]:
        return []
    peers = [m for m in PEERS if any(p.get("peer") == m for sc in report["scenes"]
                                     for p in sc["peers"])]
    head = ("| scene | default: frame ms, RMSE | fastest within 1.1x the default's RMSE | "
            "most accurate | " + " | ".join(f"VTK {m}" for m in peers) + " | Pareto front |")
    L = ["## Summary", "", "Frame time in ms, RMSE in 1/255; peers as frame-time and RMSE ratios "
         "to our default.", "", head, "|" + "---|" * (5 + len(peers))]
    for sc in report["scenes"]:
        d = next((r for r in sc["rows"] if r["axis"] == "default"), None)
        if d is None:
            continue
        ok = [r for r in sc["rows"] if r["rmse_255"] <= 1.1 * d["rmse_255"]]
        fast = min(ok, key=lambda r: r["frame_s"])
        best = min(sc["rows"], key=lambda r: (r["rmse_255"], r["frame_s"]))
        cells = [sc["name"], f"{_ms(d['frame_s'])}, {_fmt_err(d['rmse_255'])}",
                 f"{fast['name']}: {_ms(fast['frame_s'])}, {_fmt_err(fast['rmse_255'])}",
                 f"{best['name']}: {_ms(best['frame_s'])}, {_fmt_err(best['rmse_255'])}"]
        for m in peers:
            p = next((p for p in sc["peers"] if p.get("peer") == m), None)
            if p is None:
                cells.append("—")
            elif "skipped" in p:
                cells.append("skipped")
            else:
                cells.append(f"{p['frame_s'] / d['frame_s']:.1f}x, "
                             f"{p['rmse_255'] / max(d['rmse_255'], 1e-12):.0f}x "
                             f"({_fmt_err(p['rmse_255'])})")
        cells.append(", ".join(sc["front"]))
        L.append("| " + " | ".join(cells) + " |")
    return L + [""]


_MARKERS = {"default": "*", "table": "o", "framebuffer": "s", "fragment": "^", "sort": "v",
            "primitive": "D", "combo": "P"}


_PEER_MARKERS = {"projected": "X", "raycast": "h", "zsweep": "p"}


def plot(report, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.ticker
    import matplotlib.pyplot as plt
    scenes = report["scenes"]
    if not scenes:
        return False
    n = len(scenes)
    cols = 2 if n > 1 else 1
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(7.2 * cols, 5.6 * rows), squeeze=False)
    for ax, sc in zip(axes.ravel(), scenes):
        pts = []
        for r in sc["rows"]:
            pts.append((r, "ours"))
        for p in sc["peers"]:
            if "skipped" not in p:
                pts.append((p, "peer"))
        seen = set()
        for r, kind in pts:
            x, y = 1e3 * r["frame_s"], max(r["rmse_255"], ERROR_FLOOR)
            if kind == "ours":
                lab = r["axis"] if r["axis"] not in seen else None
                seen.add(r["axis"])
                default = r["axis"] == "default"
                ax.scatter([x], [y], marker=_MARKERS.get(r["axis"], "o"), s=170 if default else 42,
                           color="tab:blue", edgecolor="gold" if default else "k",
                           linewidth=1.2 if default else 0.4, zorder=5 if default else 3,
                           label=f"tetsprite: {lab}" if lab else None)
            else:
                ax.scatter([x], [y], marker=_PEER_MARKERS.get(r.get("peer"), "X"), s=80,
                           color="tab:orange", edgecolor="k", linewidth=0.4, zorder=3,
                           label=r["name"])
                ax.annotate(r["name"], (x, y), xytext=(5, -10), textcoords="offset points",
                            fontsize=7, color="tab:orange")
        front = [r for r, _ in pts if r.get("pareto")]
        front.sort(key=lambda r: r["frame_s"])
        if front:
            fx = [1e3 * r["frame_s"] for r in front]
            fy = [max(r["rmse_255"], ERROR_FLOOR) for r in front]
            ax.step(fx, fy, where="post", color="k", linestyle="--", linewidth=1, zorder=2,
                    label="Pareto front")
            ours = [(r, x, y) for r, x, y in zip(front, fx, fy) if "peer" not in r]
            for k, (r, x, y) in enumerate(ours):
                ax.annotate(r["name"], (x, y), xytext=(6, 4 if k % 2 == 0 else -11),
                            textcoords="offset points", fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("frame time (ms): sort + render")
        ax.set_ylabel("RMSE vs exact reference (1/255)")
        ax.set_title(f"{sc['name']}: {sc['n_tets']:,} tets, {sc['width']}x{sc['height']}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="best")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    m = report["machine"]
    fig.suptitle(f"Speed vs error on {m['gl_renderer']}, {m['cpu_count']} CPU cores", fontsize=11)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return True


def _machine(sort_device, gl_renderer, gl_version):
    return {"gl_renderer": gl_renderer, "gl_version": gl_version, "cpu_count": os.cpu_count(),
            "processor": platform.processor() or platform.machine(), "platform": platform.platform(),
            "python": platform.python_version(), "sort_device": sort_device,
            "lp_num_threads": os.environ.get("LP_NUM_THREADS", "unset")}


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run(scenes=SCENES, quick=False, frames=None, out=RESULTS, cache_dir=CACHE, peers=PEERS,
        peer_cap=60.0, save_images=False):
    """The whole benchmark; writes ``out``/speed_vs_error.{json,md,png}; returns the report."""
    t_start = time.perf_counter()
    frames = frames if frames is not None else (1 if quick else 3)
    configs = configurations(quick)
    os.makedirs(out, exist_ok=True)
    peer_list, peer_note = list(peers), ""
    if peer_list:
        mod, reason = _peer_module()
        if mod is None:
            peer_note = f"No peers in this run: {reason}."
            log.warning("%s", peer_note)
            peer_list = []
    else:
        peer_note = "Peers were not requested (--no-peers)."
    report = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": quick, "frames": frames,
              "peer_cap": peer_cap, "configs": [c.options() for c in configs], "scenes": [],
              "skipped_scenes": [], "peer_note": peer_note}
    images_dir = os.path.join(cache_dir, "images") if save_images else None
    if images_dir:
        os.makedirs(images_dir, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="speed-vs-error-") as work:
        for name in scenes:
            try:
                scene = build_scene(name, quick=quick)
            except SceneUnavailable as exc:
                log.warning("scene %s skipped: %s", name, exc)
                report["skipped_scenes"].append({"scene": name, "reason": str(exc)})
                continue
            report["scenes"].append(run_scene(scene, configs, frames, peer_list, quick, peer_cap,
                                              cache_dir, work, images_dir))
    sc0 = report["scenes"][0] if report["scenes"] else {}
    gl_version = sc0["rows"][0].get("gl_version") if sc0.get("rows") else None
    report["machine"] = _machine(sc0.get("sort_device"), sc0.get("gl_renderer"), gl_version)
    report["wall_s"] = time.perf_counter() - t_start
    text = json.dumps(report, indent=1, default=_json_default)
    _atomic_write(os.path.join(out, "speed_vs_error.json"), lambda f: f.write(text.encode()))
    write_md(report, os.path.join(out, "speed_vs_error.md"))
    try:
        plot(report, os.path.join(out, "speed_vs_error.png"))
    except ImportError as exc:
        log.warning("no plot: %s (pip install matplotlib)", exc)
    return report


def main(argv=None):
    """Command line: ``python bench/speed_vs_error.py [--quick] [--scenes ...] [--out DIR]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--peer-worker"]:
        return _peer_worker(json.loads(argv[1]))
    p = argparse.ArgumentParser(prog="speed_vs_error", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   help="128^2 images, smaller meshes, two table sizes, one timed frame")
    p.add_argument("--scenes", nargs="+", choices=SCENES, default=list(SCENES), metavar="SCENE",
                   help=f"scenes to run (default: all of {', '.join(SCENES)})")
    p.add_argument("--out", default=RESULTS, help="folder of speed_vs_error.{json,md,png}")
    p.add_argument("--cache", default=CACHE, help="folder of the cached reference images")
    p.add_argument("--frames", type=int, help="timed rounds per measurement (default 3; quick 1)")
    p.add_argument("--peers", nargs="*", choices=PEERS, default=list(PEERS), metavar="MAPPER",
                   help="VTK mappers to run as peers (default: all; none with --no-peers)")
    p.add_argument("--no-peers", action="store_true")
    p.add_argument("--peer-cap", type=float, default=60.0,
                   help="skip a peer whose frame takes longer than this (seconds)")
    p.add_argument("--save-images", action="store_true", help="PNGs of every image under the cache folder")
    a = p.parse_args(argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    report = run(a.scenes, quick=a.quick, frames=a.frames, out=a.out, cache_dir=a.cache,
                 peers=[] if a.no_peers else a.peers, peer_cap=a.peer_cap, save_images=a.save_images)
    print(open(os.path.join(a.out, "speed_vs_error.md")).read())
    return 0 if report["scenes"] else 1


if __name__ == "__main__":
    sys.exit(main())
