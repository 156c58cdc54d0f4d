"""VTK's unstructured-grid volume mappers as peers of the speed-vs-error scenes, each
in a child process with a time cap (:mod:`tetsprite.bench.speed_vs_error`)."""

import json
import logging
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from ..renderer.image import image_error

log = logging.getLogger("tetsprite.bench.speed_vs_error")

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
    from .speed_vs_error import _repeats, build_scene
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


