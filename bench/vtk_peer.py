"""VTK's unstructured-grid volume mappers as peers, on our mesh, transfer function and camera.

    peer = VtkPeer(mesh, "seismic", tf, 512, 512, mapper="projected")
    image, seconds = peer.render(cam)      # CONTRACT.md image, wall time of one Render()
    peer.release()

Mappers: ``"projected"`` (``vtkProjectedTetrahedraMapper``: Shirley-Tuchman
projected tetrahedra after a centroid depth sort, what ParaView uses for
unstructured volumes), ``"raycast"`` (``vtkUnstructuredGridVolumeRayCastMapper``,
Bunyk's ray caster) and ``"zsweep"`` (``vtkUnstructuredGridVolumeZSweepMapper``).
Rendering is offscreen through ``vtkEGLRenderWindow`` (Mesa llvmpipe on a
machine without a GPU); :func:`vtk_available` says whether that works here
and, if it does not, why (OSMesa is tried second).  By default a peer runs
VTK in a child process (``isolate=True``): VTK's EGL window and moderngl's
EGL contexts do not survive each other in one process (see
:class:`VtkPeer`).  The child is also what makes the time cap (``cap_s``)
hard: a mapper that does not poll VTK's abort check is killed.

Transfer function (ours: control points ``s_i`` with colour ``c_i`` and
extinction ``tau_i`` per unit length, linear between them, held outside)
-> VTK:

* colour: a ``vtkColorTransferFunction`` in RGB space (no HSV blending) with
  one point ``(s_i, c_i)`` per control point, clamping on (VTK holds the end
  colours outside the range, as we do).
* extinction: VTK's unstructured-grid mappers read the scalar opacity value
  ``v`` as an *attenuation* coefficient per ``ScalarOpacityUnitDistance``
  ``d``: ``tau = v / d``.  The ray integrators divide by ``d`` and integrate
  ``exp(-int tau)`` (``vtkUnstructuredGridPartialPreIntegration``,
  ``vtkUnstructuredGridLinearRayIntegrator``), and the projected-tetrahedra
  fragment shader computes ``alpha = 1 - exp(-v * thickness / d)``.  So we set
  ``d = 1 / tau_max`` and ``v_i = tau_i * d = tau_i / tau_max`` in [0, 1]
  (``vtkPiecewiseFunction``, clamping on).  The form ``v = 1 - exp(-tau d)``
  ("opacity accumulated over the unit distance") is what VTK's image-data
  ray casters use; for these mappers it would under-state ``tau`` by
  ``-ln(1 - v) / v`` (1.58x at v = 0.63).  :func:`opacity_calibration`
  measures which reading VTK follows: for a slab of optical depth ~1 the
  exact alpha is 0.638; VTK gives 0.639 (projected), 0.635 (raycast), 0.659
  (zsweep) with ``v = tau d``, and 0.47-0.49 with ``v = 1 - exp(-tau d)``.
* log-scale transfer functions (linear in ``log10 s``) have no VTK
  equivalent for opacity: they are resampled at 256 points evenly spaced in
  ``log10 s`` and given to VTK as a linear function of ``s``.

What VTK still does differently (so its error against the exact image is
expected, and the benchmark measures it):

* projected: the transfer function is evaluated at the *vertices* only; colour
  and attenuation are then interpolated across the projected triangles, and
  the ray through the thick vertex gets the mean of its front and back values,
  so every ray segment is integrated with one constant colour and attenuation
  (no pre-integration: a transfer-function feature between the vertex values
  is missed); colours and opacities are quantized to 8 bits on the way
  (``floor(255.9999 v)``); the cells are ordered by a centroid depth sort
  (``vtkCellCenterDepthSort``), which is not exact; perspective thickness
  goes through a 2048-entry square-root table; a cell with a vertex in front
  of the near plane is dropped.
* raycast / zsweep: exact ray-cell geometry with
  ``vtkUnstructuredGridLinearRayIntegrator`` (each segment is cut at the
  control points and integrated with linear colour and attenuation, up to
  its psi table; ``vtkUnstructuredGridPartialPreIntegration`` crashes VTK
  9.7's multi-threaded ray caster); the image is assembled on the CPU and
  shown through an 8-bit texture.
* all: the framebuffer VTK reads back is 8 bits per channel (quantization
  <= 0.5/255).

Camera (CONTRACT.md) -> ``vtkCamera``, in the mesh's recentred coordinates
(``mesh.local_points``, the camera moved by ``-mesh.offset``): orthographic:
``ParallelProjectionOn``, focal point = ``center``, position = ``center -
view_dir * D`` (D beyond the mesh: it only sets the clipping range), view up
= ``up'``, ``ParallelScale = half_height``; perspective: position = ``eye``,
focal point = ``target``, view up = ``up'``, ``ViewAngle = fov_y`` (vertical).
VTK's aspect is the viewport's ``width / height`` and its pixel centres are
OpenGL's, as in CONTRACT.md (the ray caster's are half a pixel off: its
window centre is moved to compensate, see ``_HALF_PIXEL_SHIFT``); the
clipping range is reset to the mesh's bounds for each view.  The read-back
image is flipped so that row 0 is the top.  :func:`alignment_check` renders
an opaque, asymmetric test mesh with both VTK and the exact reference and
compares the silhouettes (at 64x48 a vertical flip makes ~570 pixels differ,
a one-pixel shift ~140).  Measured: projected 0 pixels differ (orthographic
and perspective), raycast 2-10, zsweep 43-68 (its own scan conversion: a
silhouette about a quarter pixel off and thinner, not corrected).

Run as a script (``python bench/vtk_peer.py``) to print the availability,
the alignment check and the opacity calibration.
"""

import json
import os
import sys
import time

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np

from .vtk_local import (  # noqa: F401  (re-exported)
    MAPPERS, PeerTimeout, _LocalPeer, _probe, tf_control_points, volume_property,
)


__all__ = ["VtkPeer", "vtk_available", "PeerTimeout", "MAPPERS", "alignment_check",
           "opacity_calibration", "volume_property", "tf_control_points"]

_available = None    # vtk_available(), from a child process


def vtk_available():
    """``(True, description)`` when VTK can render offscreen here, else
    ``(False, reason)``.  Tries ``vtkEGLRenderWindow``, then OSMesa's
    ``vtkOSOpenGLRenderWindow``, in a child process (a VTK window in this
    process would upset moderngl's contexts, see :class:`VtkPeer`); the
    answer is cached for the process."""
    global _available
    if _available is not None:
        return _available
    import subprocess
    try:
        proc = subprocess.run([sys.executable, "-m", "tetsprite.bench.vtk_peer", "--probe"],
                              capture_output=True, text=True, timeout=300, env=_child_env())
        last = (proc.stdout.strip().splitlines() or [""])[-1]
        if proc.returncode == 0 and last.startswith("["):
            ok, why = json.loads(last)
            _available = (bool(ok), why)
        else:
            _available = (False, f"the VTK probe process failed (exit {proc.returncode}): "
                                 f"{(proc.stderr.strip() or proc.stdout.strip())[-500:]}")
    except subprocess.TimeoutExpired:
        _available = (False, "the VTK probe process did not finish within 300 s")
    return _available


def _child_env():
    return dict(os.environ)


# ---------------------------------------------------------------------- isolation
def _cam_dict(cam):
    return cam.to_dict()


def _cam_from(d):
    from ..sorter.view import Camera
    return Camera.from_dict(d)


class VtkPeer:
    """One VTK unstructured-grid volume mapper on one mesh, field and transfer function.

    Parameters
    ----------
    mesh : sorter.TetMesh
    field : str or (n,) float, the point field (name or values)
    tf : renderer.TransferFunction
    width, height : int
    mapper : "projected" | "raycast" | "zsweep"
    cap_s : float, optional
        A frame longer than this raises :class:`PeerTimeout`: VTK's abort
        check stops the render where the mapper polls it (the projected
        tetrahedra mapper does every 1000 cells), and an isolated peer's
        child process is killed ``cap_s + 30`` seconds into a frame that
        does not stop (the peer is then closed).
    isolate : bool, default True
        Run VTK in a child process.  VTK's EGL window and moderngl's EGL
        contexts (the renderer's) break each other in one process: with VTK's
        window created first, moderngl's second context cannot build a
        program and its first one draws nothing; with moderngl first, its
        next draw after a VTK frame crashes the process.  A child keeps the
        two apart; frames still alternate with the caller's, never overlap,
        and ``seconds`` is measured in the child around ``Render()`` alone.
        ``isolate=False`` is for processes that never create a moderngl context.
    threads, opacity_mode : see :class:`_LocalPeer`.

    Attributes: ``info`` (VTK version, window class, GL renderer, mapper
    class, unit distance, integrator), ``last`` (the last frame's ``render``
    and ``readback`` wall seconds and ``cpu``: CPU seconds of VTK's process
    during ``Render()``, all its threads).
    """

    def __init__(self, mesh, field, tf, width, height, mapper="projected", cap_s=None,
                 isolate=True, threads=None, opacity_mode="attenuation", init_timeout_s=600.0):
        if mapper not in MAPPERS:
            raise ValueError(f"mapper must be one of {', '.join(MAPPERS)}, got {mapper!r}")
        self.mesh, self.width, self.height, self.mapper_name = mesh, int(width), int(height), mapper
        self.cap_s = cap_s
        self._local = self._proc = None
        if not isolate:
            self._local = _LocalPeer(mesh, field, tf, width, height, mapper, cap_s, threads, opacity_mode)
            self.info, self.last = self._local.info, self._local.last
            return
        import subprocess
        import tempfile
        values = mesh.field(field) if isinstance(field, str) else np.asarray(field, dtype=np.float64)
        if values.shape != (mesh.n_points,):
            raise ValueError(f"field values must have shape ({mesh.n_points},), got {values.shape}")
        self._tmp = tempfile.TemporaryDirectory(prefix="vtk_peer_")
        data = os.path.join(self._tmp.name, "mesh.npz")
        np.savez(data, points=mesh.points, tets=mesh.tets, values=values)
        self._err = open(os.path.join(self._tmp.name, "stderr.txt"), "w+")
        self._proc = subprocess.Popen([sys.executable, "-m", "tetsprite.bench.vtk_peer", "--serve"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err,
                                      env=_child_env(), text=True, bufsize=1)
        self.last = {}
        self.info = self._call({"cmd": "init", "mesh": data, "tf": tf.to_json(), "width": self.width,
                                "height": self.height, "mapper": mapper, "cap_s": cap_s,
                                "threads": threads, "opacity_mode": opacity_mode},
                               timeout=init_timeout_s)["info"]

    def _call(self, msg, timeout):
        import select
        if self._proc is None:
            raise RuntimeError("this VtkPeer was released (or its process was stopped)")
        try:
            self._proc.stdin.write(json.dumps(msg) + "\n")
            self._proc.stdin.flush()
        except BrokenPipeError:
            pass
        ready, _, _ = select.select([self._proc.stdout], [], [], timeout)
        line = self._proc.stdout.readline() if ready else ""
        if not ready or not line:
            what = "did not answer" if not ready else "exited"
            self._kill()
            if not ready:
                raise PeerTimeout(f"{MAPPERS[self.mapper_name]} at {self.width}x{self.height}: {msg['cmd']} "
                                  f"took over {timeout:.0f} s; its process was stopped")
            raise RuntimeError(f"the VTK process {what} ({msg['cmd']}): {self._stderr_tail()}")
        reply = json.loads(line)
        if "error" in reply:
            if reply.get("timeout"):
                raise PeerTimeout(reply["error"])
            raise RuntimeError(f"VTK process: {reply['error']}")
        return reply

    def _stderr_tail(self):
        try:
            self._err.flush()
            self._err.seek(0)
            return self._err.read()[-800:].strip() or "(no output)"
        except (OSError, ValueError):
            return "(no output)"

    def set_camera(self, cam):
        if self._local is not None:
            self._local.set_camera(cam)
        # (an isolated peer sets the camera with each render)

    def render(self, cam, warm_up=None):
        """``(image, seconds)``: the (h, w, 4) float32 premultiplied RGBA image
        (row 0 at the top, over transparent black) and the wall time of one
        ``Render()`` finished with ``WaitForCompletion()`` (read-back not
        included: ``last["readback"]``).  The first call renders once more
        before timing (colour mapping, shader build, the mappers' own
        set-up) unless ``warm_up=False`` (that frame then counts as the
        warm-up); ``warm_up=True`` forces an extra frame for this call too."""
        if self._local is not None:
            return self._local.render(cam, warm_up)
        cap = self.cap_s if self.cap_s is not None else 3600.0
        reply = self._call({"cmd": "render", "cam": _cam_dict(cam), "warm_up": warm_up},
                           timeout=(2 if warm_up is not False else 1) * cap + 30.0)
        img = np.load(reply["image"])
        os.unlink(reply["image"])
        self.last.clear()
        self.last.update(reply["last"])
        return img, float(reply["seconds"])

    def _kill(self):
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None

    def release(self):
        if self._local is not None:
            self._local.release()
            self._local = None
        if self._proc is not None:
            try:
                self._proc.stdin.write(json.dumps({"cmd": "quit"}) + "\n")
                self._proc.stdin.flush()
                self._proc.wait(timeout=10)
            except Exception:
                pass
            self._kill()
        if getattr(self, "_err", None) is not None:
            self._err.close()
            self._err = None
            self._tmp.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __del__(self):
        try:
            self.release()
        except Exception:
            pass


def _serve():
    """The child side of an isolated :class:`VtkPeer`: JSON lines on stdin,
    answers on the original stdout (library output goes to stderr)."""
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    peer = None
    tmp = None
    for line in sys.stdin:
        msg = json.loads(line)
        try:
            if msg["cmd"] == "init":
                from .. import sorter
                from ..renderer import TransferFunction
                z = np.load(msg["mesh"])
                tmp = os.path.dirname(msg["mesh"])
                mesh = sorter.TetMesh(z["points"], z["tets"], fields={"values": z["values"]})
                tf = TransferFunction.from_json(msg["tf"])
                peer = _LocalPeer(mesh, "values", tf, msg["width"], msg["height"], msg["mapper"],
                                  msg["cap_s"], msg["threads"], msg["opacity_mode"])
                reply = {"info": peer.info}
            elif msg["cmd"] == "render":
                img, secs = peer.render(_cam_from(msg["cam"]), msg["warm_up"])
                path = os.path.join(tmp, f"frame_{time.monotonic_ns()}.npy")
                np.save(path, img)
                reply = {"seconds": secs, "image": path, "last": dict(peer.last)}
            elif msg["cmd"] == "quit":
                break
            else:
                reply = {"error": f"unknown command {msg['cmd']!r}"}
        except PeerTimeout as exc:
            reply = {"error": str(exc), "timeout": True}
        except Exception as exc:
            reply = {"error": f"{type(exc).__name__}: {exc}"}
        proto.write(json.dumps(reply) + "\n")
    proto.flush()
    sys.stderr.flush()
    # Tearing down the z-sweep mapper's structures for a million cells takes
    # about a minute; the child has nothing left to do.
    os._exit(0)


# ---------------------------------------------------------------------- checks
def _test_mesh():
    """An asymmetric, off-centre mesh: an L-shaped block of a tetrahedrized
    grid (one corner column cut away), with a linear field."""
    from .. import sorter
    pts, tets = sorter.grid_tets(6, 6, 3, bounds=((0.2, -0.1, 0.0), (1.4, 1.1, 0.6)))
    c = pts[tets].mean(axis=1)
    keep = ~((c[:, 0] > 0.8) & (c[:, 1] > 0.5))
    used = np.unique(tets[keep])
    remap = -np.ones(len(pts), np.int64)
    remap[used] = np.arange(len(used))
    p = pts[used]
    return sorter.TetMesh(p, remap[tets[keep]], fields={"f": p[:, 0] + 0.5 * p[:, 1]})


def alignment_check(mapper="projected", size=(64, 48), perspective=False, isolate=True,
                    return_images=False):
    """Silhouette of an opaque L-shaped block, VTK vs the exact reference.

    Returns a dict: ``mismatch`` (pixels whose coverage, alpha > 0.5,
    differs), ``mismatch_flipped`` (the same with VTK's image flipped
    vertically), ``boundary`` (silhouette-edge pixels of the reference, for
    scale), ``shift_px`` (VTK's coverage centroid minus the reference's,
    (dx, dy) in pixels, +y down) and ``rmse_255``.  A flip shows as
    mismatch ~ mismatch_flipped >> boundary, a shift as |shift_px| ~ 1.
    ``return_images=True``: ``(dict, vtk_image, reference_image)``.
    """
    from ..renderer import Camera, TransferFunction, image_error, render_reference
    mesh = _test_mesh()
    tf = TransferFunction.from_colormap("viridis", field_range=(0.2, 2.0), tau_max=400.0,
                                        opacity="flat")
    cam = Camera.orbit(mesh, 25.0, 20.0, perspective=perspective)
    w, h = size
    ref = render_reference(mesh, "f", tf, cam, w, h)
    with VtkPeer(mesh, "f", tf, w, h, mapper=mapper, isolate=isolate) as peer:
        img, _ = peer.render(cam)
    a, b = img[..., 3] > 0.5, ref[..., 3] > 0.5

    def centroid(m):
        y, x = np.nonzero(m)
        return np.array([x.mean(), y.mean()]) if len(x) else np.array([np.nan, np.nan])

    edge = (b ^ np.roll(b, 1, 0)) | (b ^ np.roll(b, 1, 1))
    out = {"mapper": mapper, "perspective": perspective, "size": [w, h],
            "mismatch": int((a ^ b).sum()), "mismatch_flipped": int((a[::-1] ^ b).sum()),
            "boundary": int(edge.sum()), "covered_ref": int(b.sum()), "covered_vtk": int(a.sum()),
            "shift_px": [round(float(x), 3) for x in centroid(a) - centroid(b)],
            "rmse_255": round(image_error(img, ref)["rmse_255"], 3)}
    return (out, img, ref) if return_images else out


def opacity_calibration(mapper="projected", tau_d=1.0, isolate=True,
                        modes=("attenuation", "opacity")):
    """Which extinction VTK integrates: a slab of constant field (thickness
    0.25, extinction ``tau_d / 0.25``) seen slightly off its normal, so
    that no face of the cells is edge-on.  Returns the median alpha over the
    central 8x8 pixels from VTK under both readings of the opacity value (see
    :func:`volume_property`) and from the exact reference."""
    from .. import sorter
    from ..renderer import Camera, TransferFunction, render_reference
    pts, tets = sorter.grid_tets(3, 3, 3, bounds=((0, 0, 0), (1, 1, 0.25)))
    mesh = sorter.TetMesh(pts, tets, fields={"f": np.full(len(pts), 0.5)})
    tf = TransferFunction([0.0, 1.0], [[1, 1, 1], [1, 1, 1]], [tau_d / 0.25] * 2)
    cam = Camera.ortho((0.15, 0.1, -1.0), (0, 1, 0), (0.5, 0.5, 0.125), 0.7)
    centre = (slice(12, 20), slice(12, 20), 3)
    ref = render_reference(mesh, "f", tf, cam, 32, 32)
    out = {"mapper": mapper, "optical_depth_normal": tau_d,
           "exact_alpha": round(float(np.median(ref[centre])), 4)}
    for mode in modes:
        with VtkPeer(mesh, "f", tf, 32, 32, mapper=mapper, opacity_mode=mode, isolate=isolate) as peer:
            img, _ = peer.render(cam)
        out[f"alpha_{mode}_reading"] = round(float(np.median(img[centre])), 4)
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--serve"]:
        _serve()
        return 0
    if argv[:1] == ["--probe"]:
        sys.stdout.flush()
        out = os.fdopen(os.dup(1), "w")
        os.dup2(2, 1)            # library chatter to stderr; the answer alone on stdout
        out.write(json.dumps(list(_probe())) + "\n")
        out.flush()
        os._exit(0)
    ok, why = vtk_available()
    print(("available: " if ok else "unavailable: ") + why)
    if not ok:
        return 1
    for mapper in MAPPERS:
        for persp in (False, True):
            print(json.dumps(alignment_check(mapper, perspective=persp)))
        print(json.dumps(opacity_calibration(mapper)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
