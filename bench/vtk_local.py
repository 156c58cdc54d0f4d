"""VTK's unstructured-grid volume mappers inside this process: the window, the
grid, the volume property of a transfer function, and one mapper rendering
frames (used by the child process of :mod:`tetsprite.bench.vtk_peer`)."""

import os
import time

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np

__all__ = ["MAPPERS", "PeerTimeout", "volume_property", "tf_control_points"]

MAPPERS = {
    "projected": "vtkProjectedTetrahedraMapper",
    "raycast": "vtkUnstructuredGridVolumeRayCastMapper",
    "zsweep": "vtkUnstructuredGridVolumeZSweepMapper",
}
_LOG_SAMPLES = 256
# Bunyk's ray caster casts its rays through pixel corners, not centres: its
# camera is moved by half a pixel (in units of 1/width, 1/height of the NDC
# window centre) so that its image lines up with CONTRACT.md's pixel centres
# (measured by alignment_check: 87 -> 10 silhouette pixels differ at 64x48).
_HALF_PIXEL_SHIFT = {"raycast": (1.0, 1.0)}
_WINDOW_CLASSES = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
_probed = None       # _probe(), in this process


class PeerTimeout(RuntimeError):
    """A VTK frame ran past its time cap (the render was aborted, or finished late)."""


def _import_vtk():
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (registers the GL mappers)
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
    import vtk
    return vtk


def _make_window(vtk, cls_name=None):
    """An offscreen render window of class ``cls_name`` (default: the factory's)."""
    if cls_name is None:
        rw = vtk.vtkRenderWindow()
    else:
        cls = getattr(vtk, cls_name, None)
        if cls is None:
            raise RuntimeError(f"this VTK build has no {cls_name}")
        rw = cls()
    rw.SetOffScreenRendering(1)
    rw.SetAlphaBitPlanes(1)
    rw.SetMultiSamples(0)
    return rw


def _gl_strings(rw):
    """(GL_RENDERER, GL_VERSION) parsed from the window's capability report."""
    rep = rw.ReportCapabilities() or ""
    get = lambda key: next((ln.split(":", 1)[1].strip() for ln in rep.splitlines()  # noqa: E731
                            if ln.startswith(key)), "")
    return get("OpenGL renderer string"), get("OpenGL version string")


def _probe():
    """The in-process check behind :func:`vtk_available` (cached): creates
    and renders a tiny offscreen window."""
    global _probed
    if _probed is not None:
        return _probed
    try:
        vtk = _import_vtk()
    except ImportError as exc:
        _probed = (False, f"the vtk wheel is not installed ({exc}); pip install vtk")
        return _probed
    reasons = []
    for cls_name in _WINDOW_CLASSES:
        try:
            rw = _make_window(vtk, cls_name)
            rw.SetSize(8, 8)
            if not rw.SupportsOpenGL():
                reasons.append(f"{cls_name}: no OpenGL context (SupportsOpenGL() == 0)")
                continue
            ren = vtk.vtkRenderer()
            rw.AddRenderer(ren)
            rw.Render()
            gl_renderer, gl_version = _gl_strings(rw)
            rw.Finalize()
            if not gl_renderer:
                reasons.append(f"{cls_name}: rendered, but reported no GL_RENDERER")
                continue
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = cls_name
            _probed = (True, f"VTK {vtk.vtkVersion.GetVTKVersion()}, {cls_name}, "
                             f"{gl_renderer}, OpenGL {gl_version}")
            return _probed
        except Exception as exc:  # a missing libEGL / libOSMesa surfaces as a plain error
            reasons.append(f"{cls_name}: {type(exc).__name__}: {exc}")
    _probed = (False, "no offscreen VTK window works here: " + "; ".join(reasons))
    return _probed


def _vtk_grid(vtk, points, tets, values):
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    ug = vtk.vtkUnstructuredGrid()
    pts = vtk.vtkPoints()
    pts.SetData(numpy_to_vtk(np.ascontiguousarray(points, dtype=np.float64), deep=True))
    ug.SetPoints(pts)
    m = len(tets)
    conn = numpy_to_vtkIdTypeArray(np.ascontiguousarray(tets, dtype=np.int64).ravel(), deep=True)
    offs = numpy_to_vtkIdTypeArray(np.arange(0, 4 * m + 1, 4, dtype=np.int64), deep=True)
    cells = vtk.vtkCellArray()
    cells.SetData(offs, conn)
    ug.SetCells(vtk.VTK_TETRA, cells)
    arr = numpy_to_vtk(np.ascontiguousarray(values, dtype=np.float64), deep=True)
    arr.SetName("values")
    ug.GetPointData().SetScalars(arr)
    return ug


def tf_control_points(tf):
    """The transfer function as VTK gets it: ``(s, rgb, tau)`` control points
    on a linear axis (log-scale functions resampled, see the module doc)."""
    if tf.scale == "log":
        w = np.linspace(*tf.coordinate_range, _LOG_SAMPLES)
        s = 10.0 ** w
        rgb, tau = tf.evaluate(s)
        s[0], s[-1] = tf.s[0], tf.s[-1]
        return s, np.asarray(rgb), np.asarray(tau)
    return np.asarray(tf.s), np.asarray(tf.rgb), np.asarray(tf.tau)


def volume_property(vtk, tf, opacity_mode="attenuation"):
    """A ``vtkVolumeProperty`` for ``tf`` (see the module doc).

    opacity_mode : "attenuation" (``v = tau d``, what VTK's unstructured
    mappers read) or "opacity" (``v = 1 - exp(-tau d)``, for the calibration).
    Returns (property, unit distance d)."""
    s, rgb, tau = tf_control_points(tf)
    tau_max = float(tau.max())
    d = 1.0 / tau_max if tau_max > 0 else 1.0
    ctf = vtk.vtkColorTransferFunction()
    ctf.SetColorSpaceToRGB()
    ctf.ClampingOn()
    otf = vtk.vtkPiecewiseFunction()
    otf.ClampingOn()
    for si, ci, ti in zip(s, rgb, tau):
        ctf.AddRGBPoint(float(si), float(ci[0]), float(ci[1]), float(ci[2]))
        v = ti * d if opacity_mode == "attenuation" else -np.expm1(-ti * d)
        otf.AddPoint(float(si), float(v))
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(d)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()
    prop.IndependentComponentsOn()
    return prop, d


class _LocalPeer:
    """One VTK unstructured-grid volume mapper on one mesh, field and
    transfer function, in this process (see :class:`VtkPeer` for why it is
    not the default).

    Parameters
    ----------
    mesh : sorter.TetMesh
    field : str or (n,) float, the point field (name or values)
    tf : renderer.TransferFunction
    width, height : int
    mapper : "projected" | "raycast" | "zsweep"
    cap_s : float, optional
        A frame longer than this raises :class:`PeerTimeout` (the render is
        aborted through VTK's abort check where the mapper polls it, which
        the projected-tetrahedra mapper does every 1000 cells).
    threads : int, optional
        Threads of the ray caster (default: all cores).
    opacity_mode : see :func:`volume_property`.

    Attributes: ``info`` (dict: VTK version, window class, GL renderer and
    version, mapper class, unit distance), ``last`` (dict of the last frame's
    ``render`` and ``readback`` wall seconds and ``cpu``, the process's CPU
    seconds during ``Render()``, all threads).
    """

    def __init__(self, mesh, field, tf, width, height, mapper="projected", cap_s=None,
                 threads=None, opacity_mode="attenuation"):
        ok, why = _probe()
        if not ok:
            raise RuntimeError(why)
        if mapper not in MAPPERS:
            raise ValueError(f"mapper must be one of {', '.join(MAPPERS)}, got {mapper!r}")
        vtk = _import_vtk()
        self._vtk = vtk
        self.mesh, self.width, self.height, self.mapper_name = mesh, int(width), int(height), mapper
        self.cap_s = cap_s
        values = mesh.field(field) if isinstance(field, str) else np.asarray(field, dtype=np.float64)
        if values.shape != (mesh.n_points,):
            raise ValueError(f"field values must have shape ({mesh.n_points},), got {values.shape}")
        self._grid = _vtk_grid(vtk, mesh.local_points, mesh.tets, values)
        self._prop, unit = volume_property(vtk, tf, opacity_mode)
        m = getattr(vtk, MAPPERS[mapper])()
        m.SetInputData(self._grid)
        if mapper in ("raycast", "zsweep"):
            # (PartialPreIntegration crashes the multi-threaded ray caster of VTK 9.7.)
            m.SetRayIntegrator(vtk.vtkUnstructuredGridLinearRayIntegrator())
            m.SetImageSampleDistance(1.0)
            m.AutoAdjustSampleDistancesOff()
        if mapper == "raycast":
            m.SetNumberOfThreads(int(threads or os.cpu_count() or 1))
        self._mapper = m
        self._volume = vtk.vtkVolume()
        self._volume.SetMapper(m)
        self._volume.SetProperty(self._prop)
        self._ren = vtk.vtkRenderer()
        self._ren.SetBackground(0.0, 0.0, 0.0)
        self._ren.SetBackgroundAlpha(0.0)
        self._ren.AddVolume(self._volume)
        self._rw = _make_window(vtk)
        self._rw.SetSize(self.width, self.height)
        self._rw.AddRenderer(self._ren)
        self._pixels = vtk.vtkFloatArray()
        self._deadline = None
        self._aborted = False
        self._rw.AddObserver("AbortCheckEvent", self._abort_check)
        self._rw.Render()                      # creates the context (nothing to draw yet)
        gl_renderer, gl_version = _gl_strings(self._rw)
        self.info = {"vtk": vtk.vtkVersion.GetVTKVersion(), "window": self._rw.GetClassName(),
                     "gl_renderer": gl_renderer, "gl_version": gl_version,
                     "mapper": m.GetClassName(), "unit_distance": unit,
                     "integrator": ("vtkUnstructuredGridLinearRayIntegrator"
                                    if mapper != "projected" else None)}
        self.last = {}
        self._warm = False

    # ------------------------------------------------------------------ camera
    def set_camera(self, cam):
        """Point VTK's camera as ``cam`` (a renderer.Camera, user coordinates)."""
        local = cam.to_local(self.mesh)
        right, upp, fwd = local.basis()
        vc = self._ren.GetActiveCamera()
        radius = float(np.linalg.norm(self.mesh.local_points, axis=1).max())
        if local.is_ortho:
            c = np.asarray(local.center)
            dist = float(np.linalg.norm(c)) + 2.0 * radius + 1.0
            vc.ParallelProjectionOn()
            vc.SetFocalPoint(*c)
            vc.SetPosition(*(c - fwd * dist))
            vc.SetParallelScale(float(local.half_height))
        else:
            vc.ParallelProjectionOff()
            vc.SetPosition(*local.eye)
            vc.SetFocalPoint(*local.target)
            vc.SetViewAngle(float(local.fov_y))
            vc.UseHorizontalViewAngleOff()
        vc.SetViewUp(*upp)
        sx, sy = _HALF_PIXEL_SHIFT.get(self.mapper_name, (0.0, 0.0))
        vc.SetWindowCenter(sx / self.width, sy / self.height)
        self._ren.ResetCameraClippingRange(*self._grid.GetBounds())

    # ------------------------------------------------------------------ frames
    def _abort_check(self, obj, event):
        if self._deadline is not None and time.perf_counter() > self._deadline:
            self._aborted = True
            obj.SetAbortRender(1)

    def _render_once(self):
        self._aborted = False
        self._deadline = None if self.cap_s is None else time.perf_counter() + self.cap_s
        t0, c0 = time.perf_counter(), time.process_time()
        self._rw.Render()
        wait = getattr(self._rw, "WaitForCompletion", None)
        if wait is not None:
            wait()
        secs = time.perf_counter() - t0
        self.last["cpu"] = time.process_time() - c0      # all threads, llvmpipe's included
        self._deadline = None
        if self._aborted or (self.cap_s is not None and secs > self.cap_s):
            raise PeerTimeout(f"{self.info['mapper']} frame at {self.width}x{self.height} "
                              f"{'aborted after' if self._aborted else 'took'} {secs:.1f} s "
                              f"(cap {self.cap_s:.1f} s)")
        return secs

    def _read(self):
        t0 = time.perf_counter()
        w, h = self.width, self.height
        self._rw.GetRGBAPixelData(0, 0, w - 1, h - 1, 0, self._pixels)
        from vtkmodules.util.numpy_support import vtk_to_numpy
        img = vtk_to_numpy(self._pixels).reshape(h, w, 4)[::-1]
        self.last["readback"] = time.perf_counter() - t0
        return np.ascontiguousarray(img, dtype=np.float32)

    def render(self, cam, warm_up=None):
        """``(image, seconds)``: the (h, w, 4) float32 premultiplied RGBA image
        (row 0 at the top, over transparent black) and the wall time of one
        ``Render()`` finished with ``WaitForCompletion()`` (read-back not
        included; it is in ``last["readback"]``).  The first call renders once
        more before timing (colour mapping, shader build) unless
        ``warm_up=False``; ``warm_up=True`` forces an extra frame."""
        self.set_camera(cam)
        if warm_up or (warm_up is None and not self._warm):
            self._render_once()
        secs = self._render_once()
        self._warm = True
        self.last["render"] = secs
        return self._read(), secs

    def release(self):
        if self._rw is not None:
            self._rw.Finalize()
            self._rw = None
            self._ren = self._volume = self._mapper = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


