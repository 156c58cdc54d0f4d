"""Renderer, Scene, Frame: the only module that draws.

One tetrahedron is one ``GL_POINTS`` vertex (Carrard & Juliachs 2006, section 3).
A :class:`Scene` holds what is resident on the GPU for one mesh, field and
transfer function; per view only the visibility order travels, as the element
buffer (4 B per drawn tetrahedron)::

    r = Renderer(512, 512)                    # one headless EGL context
    scene = r.scene(mesh, field="seismic", tf=tf)
    frame = r.render(scene, cam)              # frame.image: (h, w, 4) float32
    scene.set_field(values)                   # a new time step: the scalars only
    r.release()

Per frame: sort (``sorter.Sorter``, or an explicit ``order``), cull (cells the
transfer function makes invisible, cells outside the view; the order of the
rest is kept), upload the order, draw it as runs of consecutive cells, read
back (rows flipped: row 0 is the top, CONTRACT.md).

Decisions worth knowing:

* **Rays.** The fragment stage rebuilds CONTRACT.md's pixel-centre ray from
  ``gl_FragCoord`` in camera coordinates of the recentred mesh (float32 is
  then enough far from the origin). ``planes`` clips it by the four face
  planes (perspective: ``t >= 0``, so cells around the eye are exact);
  ``paper`` interpolates on the projected faces, with ``1/Z`` and ``s/Z`` in
  perspective (cells reaching behind the eye go through ``planes``). Faces
  that contain rays (seen edge-on: axis-aligned views of grids) get canonical
  planes and a tie rule in ``planes``, so such a ray counts once; ``paper``
  may count it twice (a limitation of edge-based coverage).
* **Sprite limit.** Per view, each cell's bounding sphere decides (numpy,
  conservative) whether its projection fits a point sprite of at most
  :attr:`Renderer.max_point_size` pixels; cells that do not, and cells
  reaching behind the eye, are drawn by a geometry shader that expands the
  same point into a screen quad (clipped to the part of the cone in front of
  the eye). Runs of consecutive cells share a program, so the order holds
  across the switch; short sprite runs between quads are drawn as quads.
* **Scalars and the table.** The raw field values are interpolated linearly
  in the cell (as the field is); the TF coordinate (``log10`` for a log
  scale, clamped at the first control point as ``tf.coordinate``) is taken
  at entry and exit in the shader, and the pre-integration table integrates
  the transfer function with the *field* linear between the two (see
  :class:`~renderer.transfer.PreintegrationTable`), so log scales are exact up
  to the table's resolution. Uploading ``tf.coordinate(values)`` instead
  would make ``log10 s`` linear in space: a different field. The table's
  scalar axes cover the field's range and the control points together, so
  segments that leave the control points are integrated right too.
* **Bytes.** Resident: compact layout 16 B/tet + 16 B/vertex, paper layout
  64 B/tet. Per view: the element buffer, 4 B per drawn cell, plus ~150 B of
  uniforms. Per time step (:meth:`Scene.set_field`): 4 B/vertex (compact) or
  16 B/tet (paper).

Compositing is front to back with premultiplied colour, blend
``(ONE_MINUS_DST_ALPHA, ONE)`` for colour and alpha, into RGBA32F (default),
RGBA16F or RGBA8, over transparent black.
"""

import functools
import time

import numpy as np

from . import buffers
from .context import context_info, create_context
from .shaders import program_sources

__all__ = ["Renderer", "Scene", "Frame", "GLError", "FRAGMENTS", "VERTICES", "FRAMEBUFFERS"]

FRAGMENTS = ("planes", "paper", "null")
VERTICES = ("full", "null")
FRAMEBUFFERS = {"rgba32f": "f4", "rgba16f": "f2", "rgba8": "f1"}

_SHADER = "tet.glsl"
_TEXTURE_SHIFT = int(np.log2(buffers.TEXTURE_WIDTH))
# Sprite runs shorter than this between quad runs are drawn as quads too
# (one draw call fewer; the quad path draws every cell correctly).
_MIN_SPRITE_RUN = 256
# Pre-integration tables kept per renderer (least recently used released first).
_MAX_TABLES = 8


def _current(method):
    """Run ``method`` with its object's GL context current (several renderers,
    each with its own context, may live in one process)."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        renderer = self._renderer if isinstance(self, Scene) else self
        renderer._check_alive()
        self._check_alive()
        with renderer.ctx:
            return method(self, *args, **kwargs)
    return wrapper


class GLError(RuntimeError):
    """OpenGL reported an error (checked after each draw with ``debug=True``)."""


class Frame:
    """One rendered image and what it cost.

    Attributes
    ----------
    image : (height, width, 4) float32
        Premultiplied RGBA, row 0 at the top, over transparent black.
    timings : dict of str -> float
        Seconds: ``sort``, ``cull``, ``upload``, ``draw`` (GL finished),
        ``readback``, ``total``.
    bytes_uploaded : int
        Bytes sent to the GPU for this frame: the element buffer (4 B per drawn
        cell) and the uniforms.
    n_drawn : int
        Cells in the element buffer after culling.
    n_sprites, n_quads : int
        Cells drawn as point sprites and through the geometry-shader quad path.
    n_runs : int
        Draw calls (runs of consecutive cells sharing a program).
    n_culled_tf, n_culled_view : int
        Cells left out: invisible under the transfer function; outside the view.
    """

    __slots__ = ("image", "timings", "bytes_uploaded", "n_drawn", "n_sprites", "n_quads",
                 "n_runs", "n_culled_tf", "n_culled_view", "camera")

    def __init__(self, **kw):
        for k in self.__slots__:
            setattr(self, k, kw.get(k))

    @property
    def bytes_per_tet(self):
        """Bytes uploaded per drawn cell for this frame."""
        return self.bytes_uploaded / max(self.n_drawn, 1)

    def __repr__(self):
        h, w = self.image.shape[:2]
        t = ", ".join(f"{k}={v * 1e3:.1f}ms" for k, v in self.timings.items())
        return f"Frame({w}x{h}, {self.n_drawn} cells in {self.n_runs} runs, {t})"


def _camera_frame(cam, mesh, width, height):
    """The camera in the mesh's recentred coordinates, as the shaders use it."""
    right, up, fwd = cam.basis()
    aspect = width / height
    if cam.kind == "ortho":
        origin = np.asarray(cam.center, dtype=np.float64) - mesh.offset
        sy = float(cam.half_height)
        persp = False
    else:
        origin = np.asarray(cam.eye, dtype=np.float64) - mesh.offset
        sy = float(np.tan(np.radians(cam.fov_y) / 2))
        persp = True
    return {"origin": origin, "right": right, "up": up, "forward": fwd, "sx": sy * aspect,
            "sy": sy, "width": width, "height": height, "perspective": persp}


class Scene:
    """A mesh, one scalar field and a transfer function, resident on the GPU.

    Made by :meth:`Renderer.scene`. Resident buffers (see :mod:`renderer.buffers`
    for the layouts) are uploaded once; :meth:`set_field` refreshes the scalars
    only and :meth:`set_tf` the pre-integration table.

    Attributes
    ----------
    mesh : TetMesh
    field : str or None, the name of the current field (None for an array)
    tf : TransferFunction
    layout : "compact" or "paper"
    bytes_resident : int, bytes of geometry and scalars on the GPU
    bytes_field : int, bytes the last :meth:`set_field` uploaded
    timings : dict, seconds of the scene's one-off work (``upload``,
        ``spheres``, ``field``, ``table``, ``topology``)
    """

    def __init__(self, renderer, mesh, field=None, tf=None, layout="compact", values=None):
        if layout not in buffers.LAYOUTS:
            raise ValueError(f"layout must be one of {buffers.LAYOUTS}, got {layout!r}")
        self._renderer = renderer
        self.mesh = mesh
        self.layout = layout
        self.timings = {}
        self._sorter = None
        self._vaos = {}
        self._released = False
        ctx = renderer.ctx
        m, n = mesh.n_cells, mesh.n_points
        t0 = time.perf_counter()
        self._centres, self._radii = buffers.bounding_spheres(mesh.local_points, mesh.tets)
        self._mesh_radius = float(np.linalg.norm(mesh.local_points, axis=1).max())
        self.max_length = buffers.longest_edge(mesh.local_points, mesh.tets) * (1 + 1e-6)
        self.timings["spheres"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        points32 = mesh.local_points.astype(np.float32)
        self._gl = []
        if layout == "compact":
            rows = -(-n // buffers.TEXTURE_WIDTH)
            if rows > renderer.info["max_texture_size"]:
                raise ValueError(f"{n} points exceed the per-vertex texture capacity "
                                 f"({buffers.TEXTURE_WIDTH} x {renderer.info['max_texture_size']}); "
                                 "use layout='paper'")
            self._tet_buf = self._keep(ctx.buffer(np.ascontiguousarray(mesh.tets, dtype=np.int32)))
            self._points_tex = self._keep(self._texture(buffers.texture_rows(points32), 3))
            self._scalar_tex = self._keep(self._texture(buffers.texture_rows(np.zeros(n)), 1))
            self.bytes_resident = 16 * m + 16 * rows * buffers.TEXTURE_WIDTH
        else:
            self._pos_buf = self._keep(ctx.buffer(buffers.pack_positions(points32, mesh.tets)))
            self._scal_buf = self._keep(ctx.buffer(reserve=16 * m, dynamic=True))
            self.bytes_resident = 64 * m
        self._index = self._keep(ctx.buffer(reserve=4 * m, dynamic=True))
        self.timings["upload"] = time.perf_counter() - t0

        self.tf = None
        self._table = None
        self._table_tex = None
        self._visible = None
        self._values = None
        self.field = None
        if values is None:
            if field is None:
                if not mesh.fields:
                    raise ValueError("the mesh has no fields; pass field= or values=")
                field = sorted(mesh.fields)[0]
            values = field
        self.set_field(values, _tf=tf)

    # ------------------------------------------------------------------ resident data
    def _keep(self, obj):
        self._gl.append(obj)
        return obj

    def _texture(self, rows, components):
        tex = self._renderer.ctx.texture(
            (rows.shape[1], rows.shape[0]), components, np.ascontiguousarray(rows), dtype="f4")
        tex.filter = (self._renderer._moderngl.NEAREST, self._renderer._moderngl.NEAREST)
        return tex

    @_current
    def set_field(self, values, _tf=None):
        """A new time step: upload the scalars, nothing else.

        values : (n,) float, or the name of a field of the mesh.

        Compact layout: 4 B per vertex travel (``bytes_field``); paper layout:
        the per-tet scalar stream, 16 B per tetrahedron. The transfer-function
        culling mask is recomputed on the CPU, and so is the pre-integration
        table if the new values leave the range it covers.
        """
        self._check_alive()
        mesh = self.mesh
        if isinstance(values, str):
            name, v = values, mesh.field(values)
        else:
            name, v = None, np.asarray(values, dtype=np.float64)
            if v.shape != (mesh.n_points,):
                raise ValueError(f"values must have one value per point, shape "
                                 f"({mesh.n_points},); got {v.shape}")
            if not np.isfinite(v).all():
                i = int(np.flatnonzero(~np.isfinite(v))[0])
                raise ValueError(f"values has NaN or infinite entries (first at point {i})")
        t0 = time.perf_counter()
        v32 = v.astype(np.float32)
        if self.layout == "compact":
            rows = buffers.texture_rows(v32)
            self._scalar_tex.write(np.ascontiguousarray(rows))
            self.bytes_field = 4 * mesh.n_points
        else:
            per_tet = buffers.gather_scalars(mesh.tets, v32)
            self._scal_buf.write(per_tet)
            self.bytes_field = per_tet.nbytes
        self.timings["field_upload"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self._values = v
        self.field = name
        self._lo, self._hi = buffers.cell_ranges(mesh.tets, v32)
        self._field_range = (float(v32.min()), float(v32.max()))
        self.timings["field"] = time.perf_counter() - t0
        tf = _tf if _tf is not None else self.tf
        if tf is not None:
            self.set_tf(tf)

    @_current
    def set_tf(self, tf):
        """Use transfer function ``tf``: its pre-integration table (cached by
        ``tf.key()`` and the range it covers) and the culling mask."""
        self._check_alive()
        t0 = time.perf_counter()
        self.tf = tf
        self._table, self._table_tex = self._renderer._table_for(tf, self._s_range(tf), self.max_length)
        self.timings["table"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self._visible = buffers.visible_mask(self._lo, self._hi, tf)
        if self._visible.all():
            self._visible = None
        self.timings["tf_cull"] = time.perf_counter() - t0

    def _s_range(self, tf):
        """The TF-coordinate range the table must cover: the transfer
        function's control points and the field's values together, so that the
        table integrates segments that leave the control points exactly."""
        lo, hi = tf.coordinate_range
        fmin, fmax = self._field_range
        if tf.scale == "log":
            # Below s[0] the function is constant; two decades of it are
            # tabulated (a segment from further down differs only in the part
            # spent there), values <= 0 take the axis' lowest value.
            tiny = 10.0 ** (lo - 2)
            flo, fhi = np.log10(max(fmin, tiny)), np.log10(max(fmax, tiny))
        else:
            flo, fhi = fmin, fmax
        lo, hi = min(lo, float(flo)), max(hi, float(fhi))
        # Round outwards so that small changes of the field reuse the table.
        span = hi - lo
        step = 2.0 ** np.floor(np.log2(span)) / 8
        return float(np.floor(lo / step) * step), float(np.ceil(hi / step) * step)

    @property
    def table(self):
        """The :class:`~renderer.transfer.PreintegrationTable` in use."""
        return self._table

    @property
    def values(self):
        """(n,) float64, the current scalars."""
        return self._values

    @property
    def n_visible(self):
        """Cells the current transfer function leaves visible."""
        return self.mesh.n_cells if self._visible is None else int(self._visible.sum())

    # ------------------------------------------------------------------ order
    def sort(self, cam, backend="auto", mode="auto"):
        """Front-to-back visibility order for ``cam`` from ``sorter.Sorter``:
        (m,) int32, exact for the renderer's pixel rays (``mode="auto"`` adds
        the boundary edges of non-convex and disconnected meshes).  The
        topology is built on first use (``timings["topology"]``); the last
        :class:`sorter.SortResult` is kept as ``last_sort``."""
        import sorter
        if self._sorter is None:
            t0 = time.perf_counter()
            topo = sorter.Topology(self.mesh)
            self._sorter = sorter.Sorter(topo, backend=backend)
            self.timings["topology"] = time.perf_counter() - t0
        r = self._renderer
        grid = sorter.PixelGrid.from_camera(cam, r.width, r.height)
        self.last_sort = self._sorter.sort(mode=mode, grid=grid, **cam.sort_args())
        return np.asarray(self.last_sort.order, dtype=np.int32)

    # ------------------------------------------------------------------ GL plumbing
    def _vao(self, key, program):
        vao = self._vaos.get(key)
        if vao is None:
            ctx = self._renderer.ctx
            if self.layout == "compact":
                content = [(self._tet_buf, "4i", "a_tet")]
            else:
                content = [(self._pos_buf, "3f 3f 3f 3f", "a_p0", "a_p1", "a_p2", "a_p3"),
                           (self._scal_buf, "4f", "a_s")]
            vao = ctx.vertex_array(program, content, index_buffer=self._index,
                                   index_element_size=4, skip_errors=True)
            self._vaos[key] = vao
        return vao

    def _check_alive(self):
        if self._released:
            raise RuntimeError("this scene was released")

    def release(self):
        """Free the scene's GL objects (also done by :meth:`Renderer.release`)."""
        if self._released:
            return
        with self._renderer.ctx:
            self._release()

    def _release(self):
        for vao in self._vaos.values():
            vao.release()
        for obj in self._gl:
            obj.release()
        self._vaos.clear()
        self._gl.clear()
        self._released = True

    def __repr__(self):
        return (f"Scene({self.mesh!r}, field={self.field!r}, layout={self.layout!r}, "
                f"{self.n_visible} visible cells)")


class Renderer:
    """Draws scenes into an offscreen framebuffer of one headless EGL context.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    framebuffer : {"rgba32f", "rgba16f", "rgba8"}
        Accumulation format (8-bit bands visibly; 32-bit float is the default).
    fragment : {"planes", "paper", "null"}
        planes: the tet as four half-spaces cut by the pixel's ray (exact for
        orthographic and perspective rays); paper: section 3's normalized
        barycentric coordinates from the 6 projected edges and 12 reciprocals
        (perspective-correct via 1/Z; cells reaching behind the eye are drawn
        with planes); null: constant colour (benchmarks, the paper's Table 3).
    vertex : {"full", "null"}
        null: projection and sprite size only (the paper's Table 4); it
        computes no per-tet constants, so it needs ``fragment="null"``.
    table_res : (res_s, res_l)
        Pre-integration texels per scalar axis and along the length axis.
    length_axis : {"log", "linear"}
        The table's length axis (logarithmic by default, Kraus et al. 2004).
    layout : {"compact", "paper"}
        Default resident layout of scenes (see :mod:`renderer.buffers`).
    table_format : {"f4", "f2"}
        Texel type of the 3D table texture.
    debug : bool
        Check the GL error state after every draw (raises :class:`GLError`).
    """

    def __init__(self, width, height, framebuffer="rgba32f", fragment=None, vertex="full",
                 table_res=(128, 64), length_axis="log", layout="compact", table_format="f4",
                 debug=False):
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if framebuffer not in FRAMEBUFFERS:
            raise ValueError(f"framebuffer must be one of {sorted(FRAMEBUFFERS)}, got {framebuffer!r}")
        if vertex not in VERTICES:
            raise ValueError(f"vertex must be one of {VERTICES}, got {vertex!r}")
        if fragment is None:
            fragment = "null" if vertex == "null" else "planes"
        if fragment not in FRAGMENTS:
            raise ValueError(f"fragment must be one of {FRAGMENTS}, got {fragment!r}")
        if vertex == "null" and fragment != "null":
            raise ValueError("vertex='null' computes no per-tet constants for the fragment "
                             f"stage; use fragment='null' with it, not {fragment!r}")
        if layout not in buffers.LAYOUTS:
            raise ValueError(f"layout must be one of {buffers.LAYOUTS}, got {layout!r}")
        if length_axis not in ("log", "linear"):
            raise ValueError(f"length_axis must be 'log' or 'linear', got {length_axis!r}")
        if table_format not in ("f4", "f2"):
            raise ValueError(f"table_format must be 'f4' or 'f2', got {table_format!r}")
        self.width, self.height = int(width), int(height)
        self.framebuffer, self.fragment, self.vertex = framebuffer, fragment, vertex
        self.table_res = (int(table_res[0]), int(table_res[1]))
        self.length_axis, self.layout, self.table_format = length_axis, layout, table_format
        self.debug = bool(debug)
        self.ctx = create_context()   # GLUnavailableError, with an install hint
        import moderngl
        self._moderngl = moderngl
        self.info = context_info(self.ctx)
        #: Largest point sprite (pixels) before a cell takes the quad path
        #: (the driver's limit; lower it to send more cells through quads).
        self.max_point_size = self.info["max_point_size"]
        #: Sprite runs shorter than this between quad runs are drawn as quads.
        self.min_sprite_run = _MIN_SPRITE_RUN
        self._programs = {}
        self._tables = {}
        self._scenes = []
        self._released = False
        ctx = self.ctx
        self._color = ctx.texture((self.width, self.height), 4, dtype=FRAMEBUFFERS[framebuffer])
        self._fbo = ctx.framebuffer(color_attachments=[self._color])

    # ------------------------------------------------------------------ public
    @_current
    def scene(self, mesh, field=None, tf=None, layout=None, values=None):
        """Upload ``mesh`` with ``field`` (a name, or ``values`` (n,) float) and
        ``tf`` (a :class:`renderer.transfer.TransferFunction`); returns a :class:`Scene`."""
        self._check_alive()
        if tf is None:
            raise ValueError("scene() needs a transfer function: tf=TransferFunction(...)")
        self._scenes = [sc for sc in self._scenes if not sc._released]
        sc = Scene(self, mesh, field=field, tf=tf, layout=layout or self.layout, values=values)
        self._scenes.append(sc)
        return sc

    @_current
    def render(self, scene, cam=None, order=None, cull=True, sort_backend="auto", sort_mode="auto"):
        """Render ``scene`` seen by ``cam`` (default: ``Camera.default(mesh)``).

        order : (k,) int, optional
            Cells to draw, front to back (default: ``scene.sort(cam)``, the
            exact visibility order). Any subset in any order is drawn as given.
        sort_backend, sort_mode : passed to :meth:`Scene.sort` ("mpvo",
            "exact", "mpvonc" or "auto": exact when the mesh is not convex).
        cull : bool
            Leave out cells invisible under the transfer function and cells
            outside the view (the order of the others is kept).

        Returns a :class:`Frame`.
        """
        self._check_alive()
        scene._check_alive()
        if scene._renderer is not self:
            raise ValueError("this scene belongs to another Renderer")
        mgl = self._moderngl
        ctx = self.ctx
        mesh = scene.mesh
        if cam is None:
            from .camera import Camera
            cam = Camera.default(mesh)
        timings = {}
        t_start = time.perf_counter()
        frame = _camera_frame(cam, mesh, self.width, self.height)
        persp = frame["perspective"]

        t0 = time.perf_counter()
        if order is None:
            order = scene.sort(cam, backend=sort_backend, mode=sort_mode)
        else:
            order = np.asarray(order)
            if order.ndim != 1 or (order.size and not np.issubdtype(order.dtype, np.integer)):
                raise ValueError(f"order must be a 1D integer array, got {order.dtype} {order.shape}")
            if order.size and (order.min() < 0 or order.max() >= mesh.n_cells):
                raise ValueError(f"order holds cell ids outside 0..{mesh.n_cells - 1}")
            order = order.astype(np.int32, copy=False)
        timings["sort"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        drawn, classes, n_tf, n_view = self._cull(scene, frame, order, cull)
        runs = _runs(classes, self.min_sprite_run)
        timings["cull"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        n = len(drawn)
        if n:
            scene._index.write(np.ascontiguousarray(drawn, dtype=np.int32))
        uniform_bytes = 0
        timings["upload"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self._fbo.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self._fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(mgl.DEPTH_TEST | mgl.CULL_FACE)
        ctx.enable(mgl.BLEND | mgl.PROGRAM_POINT_SIZE)
        ctx.blend_equation = mgl.FUNC_ADD
        ctx.blend_func = (mgl.ONE_MINUS_DST_ALPHA, mgl.ONE)
        scene._table_tex.use(location=0)
        if scene.layout == "compact":
            scene._points_tex.use(location=1)
            scene._scalar_tex.use(location=2)
        prepared = set()
        n_sprites = n_quads = 0
        for cls, start, count in runs:
            key = self._program_key(cls, persp, scene)
            prog = self._program(key)
            if key not in prepared:
                uniform_bytes += self._set_uniforms(prog, frame, scene)
                prepared.add(key)
            scene._vao(key, prog).render(mgl.POINTS, vertices=int(count), first=int(start))
            if cls == buffers.SPRITE:
                n_sprites += int(count)
            else:
                n_quads += int(count)
            if self.debug:
                self._check_error(f"drawing {count} cells with {dict(key)}")
        ctx.finish()
        timings["draw"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        image = self._read()
        timings["readback"] = time.perf_counter() - t0
        timings["total"] = time.perf_counter() - t_start
        return Frame(image=image, timings=timings, bytes_uploaded=4 * n + uniform_bytes,
                     n_drawn=n, n_sprites=n_sprites, n_quads=n_quads, n_runs=len(runs),
                     n_culled_tf=n_tf, n_culled_view=n_view, camera=cam)

    @property
    def error(self):
        """``glGetError`` of this renderer's context ("GL_NO_ERROR" when clean)."""
        self._check_alive()
        with self.ctx:
            return self.ctx.error

    def release(self):
        """Free every GL object and the context (idempotent)."""
        if self._released:
            return
        self.ctx.__enter__()
        for sc in self._scenes:
            sc.release()
        for tex in self._tables.values():
            tex[1].release()
        for prog in self._programs.values():
            prog.release()
        self._fbo.release()
        self._color.release()
        self.ctx.__exit__(None, None, None)
        self.ctx.release()
        self._released = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __repr__(self):
        return (f"Renderer({self.width}x{self.height}, {self.framebuffer}, fragment={self.fragment!r}, "
                f"vertex={self.vertex!r}, on {self.info['renderer']!r})")

    # ------------------------------------------------------------------ per frame
    def _cull(self, scene, frame, order, cull):
        """(drawn (k,) int32, classes (k,) uint8, n culled by TF, n culled by view)."""
        m = scene.mesh.n_cells
        paper_near = self.fragment == "paper" and frame["perspective"]
        n_tf = n_view = 0
        if cull and scene._visible is not None:
            keep = scene._visible[order]
            n_tf = int(len(order) - keep.sum())
            order = order[keep]
        if self._all_sprites(scene, frame):
            return order, np.full(len(order), buffers.SPRITE, np.uint8), n_tf, 0
        if len(order) < m // 4:
            cls = buffers.classify_cells(scene._centres[order], scene._radii[order], frame,
                                         self.max_point_size, paper_near)
        else:
            cls = buffers.classify_cells(scene._centres, scene._radii, frame,
                                         self.max_point_size, paper_near)[order]
        if cull:
            keep = cls != buffers.CULLED
            n_view = int(len(order) - keep.sum())
            order, cls = order[keep], cls[keep]
        else:
            # Drawn anyway: the quad path draws any cell (nothing, if off screen).
            cls[cls == buffers.CULLED] = buffers.QUAD
        return order, cls, n_tf, n_view

    def _all_sprites(self, scene, frame):
        """True when every cell is in view and fits a sprite (orthographic,
        decided from the mesh's bounding sphere and the largest cell)."""
        if frame["perspective"]:
            return False
        r = scene._mesh_radius
        o = np.asarray(frame["origin"])
        x = float(np.dot(-o, frame["right"]))
        y = float(np.dot(-o, frame["up"]))
        inside = abs(x) + r <= frame["sx"] and abs(y) + r <= frame["sy"]
        ppu = 0.5 * self.height / frame["sy"]
        small = 2 * float(scene._radii.max()) * ppu + 1.0 <= self.max_point_size
        return inside and small

    def _read(self):
        dtype = FRAMEBUFFERS[self.framebuffer]
        raw = self._fbo.read(components=4, dtype=dtype, alignment=1)
        img = np.frombuffer(raw, dtype=np.dtype(dtype) if dtype != "f1" else np.uint8)
        img = img.reshape(self.height, self.width, 4)[::-1]
        if dtype == "f1":
            return (img.astype(np.float32) / 255.0)
        return np.ascontiguousarray(img, dtype=np.float32)

    # ------------------------------------------------------------------ programs
    def _program_key(self, cls, persp, scene):
        quad = cls != buffers.SPRITE
        alg = self.fragment
        if cls == buffers.NEAR:
            alg = "planes"
        return (("quad", quad), ("persp", persp), ("alg", alg), ("vertex", self.vertex),
                ("layout", scene.layout), ("log_scale", scene.tf.scale == "log"),
                ("log_length", scene._table.length_axis == "log"))

    def _program(self, key):
        prog = self._programs.get(key)
        if prog is None:
            k = dict(key)
            defines = {
                "PERSPECTIVE": int(k["persp"]),
                "LAYOUT_COMPACT": int(k["layout"] == "compact"),
                "TEXTURE_WIDTH": buffers.TEXTURE_WIDTH,
                "TEXTURE_SHIFT": _TEXTURE_SHIFT,
                "LOG_SCALE": int(k["log_scale"]),
                "LOG_LENGTH": int(k["log_length"]),
                "QUAD_PATH": True if k["quad"] else None,
                "VERTEX_NULL": True if k["vertex"] == "null" else None,
                f"ALG_{k['alg'].upper()}": True,
            }
            src = program_sources(_SHADER, defines, geometry=k["quad"])
            try:
                prog = self.ctx.program(**src)
            except Exception as exc:
                raise GLError(f"building {_SHADER} with {defines} failed: {exc}") from exc
            self._programs[key] = prog
        return prog

    def _set_uniforms(self, prog, frame, scene):
        """Write the per-frame uniforms of ``prog``; returns the bytes written."""
        w, h = self.width, self.height
        sx, sy = frame["sx"], frame["sy"]
        table = scene._table
        tf = scene.tf
        res_l, res_s = table.rgba.shape[0], table.rgba.shape[1]
        lo, hi = table.s_range
        a = (res_s - 1) / (res_s * (hi - lo))
        if table.length_axis == "log":
            k = 1.0 / np.log(table.max_length / table.min_length)
            lmap = (k, -np.log(table.min_length) * k)
        else:
            lmap = (1.0 / table.max_length, 0.0)
        values = {
            "u_origin": tuple(frame["origin"]),
            "u_right": tuple(frame["right"]),
            "u_up": tuple(frame["up"]),
            "u_fwd": tuple(frame["forward"]),
            "u_viewport": (float(w), float(h)),
            "u_to_window": (0.5 * w / sx, 0.5 * h / sy),
            "u_pix": (2 * sx / w, 2 * sy / h, -sx, -sy),
            "u_smap": (a, 0.5 / res_s - lo * a),
            "u_lmap": (lmap[0], lmap[1], (res_l - 1) / res_l, 0.5 / res_l),
            "u_min_length": float(max(table.min_length, 1e-30)),
            "u_smin": float(10.0 ** lo) if tf.scale == "log" else 0.0,
            "u_zero": 0.0,
            "u_table": 0,
            "u_points": 1,
            "u_scalars": 2,
        }
        nbytes = 0
        for name, v in values.items():
            if name in prog:
                prog[name].value = v
                nbytes += 4 * (len(v) if isinstance(v, tuple) else 1)
        return nbytes

    def _table_for(self, tf, s_range, max_length):
        """(PreintegrationTable, 3D texture), cached by the TF's key and the table's extent."""
        res_s, res_l = self.table_res
        key = (tf.key(), res_s, res_l, self.length_axis, s_range, float(max_length), self.table_format)
        hit = self._tables.pop(key, None)
        if hit is None:
            _warn_if_coarse(tf, s_range, res_s)
            table = tf.preintegrate(res_s=res_s, res_l=res_l, max_length=max_length,
                                    length_axis=self.length_axis, s_range=s_range)
            data = table.rgba if self.table_format == "f4" else table.rgba.astype(np.float16)
            tex = self.ctx.texture3d((res_s, res_s, res_l), 4, np.ascontiguousarray(data),
                                     dtype=self.table_format)
            tex.filter = (self._moderngl.LINEAR, self._moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            hit = (table, tex)
        self._tables[key] = hit            # most recently used last
        self._evict_tables(keep=hit[1])
        return hit

    def _evict_tables(self, keep):
        """Release the least recently used tables beyond ``_MAX_TABLES`` that no
        live scene uses (each is res_s^2 * res_l texels of 16 B)."""
        if len(self._tables) <= _MAX_TABLES:
            return
        in_use = {id(keep)} | {id(sc._table_tex) for sc in self._scenes if not sc._released}
        for key in list(self._tables):
            if len(self._tables) <= _MAX_TABLES:
                break
            tex = self._tables[key][1]
            if id(tex) not in in_use:
                tex.release()
                del self._tables[key]

    def _check_error(self, what):
        err = self.ctx.error
        if err != "GL_NO_ERROR":
            raise GLError(f"{err} after {what}")

    def _check_alive(self):
        if self._released:
            raise RuntimeError("this Renderer was released")


def _warn_if_coarse(tf, s_range, res_s):
    """Warn when the table's scalar axes are too coarse for the transfer
    function: sampled at the texels and interpolated linearly (what the
    texture does), the extinction or the emission departs from the transfer
    function by more than 10 % of its maximum somewhere in ``s_range``."""
    import warnings
    lo, hi = s_range
    u_tex = np.linspace(lo, hi, res_s)
    knots = tf.coordinate(tf.s)
    knots = knots[(knots > lo) & (knots < hi)]
    u_fine = np.union1d(np.linspace(lo, hi, 16 * (res_s - 1) + 1), knots)
    inv = (lambda u: 10.0 ** u) if tf.scale == "log" else (lambda u: u)

    def em(u):
        rgb, tau = tf.evaluate(inv(u))
        return np.column_stack([rgb * tau[:, None], tau])
    exact, coarse = em(u_fine), em(u_tex)
    interp = np.column_stack([np.interp(u_fine, u_tex, coarse[:, k]) for k in range(4)])
    scale = max(float(exact[:, 3].max()), 1e-300)
    dev = float(np.abs(interp - exact).max()) / scale
    if dev > 0.1:
        need = res_s
        while need < 4096:
            need *= 2
            ut = np.linspace(lo, hi, need)
            c = em(ut)
            uf = np.union1d(np.linspace(lo, hi, 4 * (need - 1) + 1), knots)
            e = em(uf)
            i = np.column_stack([np.interp(uf, ut, c[:, k]) for k in range(4)])
            if float(np.abs(i - e).max()) / scale <= 0.1:
                break
        warnings.warn(
            f"the transfer function has features narrower than the pre-integration table's "
            f"{res_s} texels over [{lo:.3g}, {hi:.3g}] (up to {dev:.0%} of its extinction is "
            f"smeared); Renderer(table_res=({need}, ...)) resolves it", RuntimeWarning, stacklevel=4)


def _runs(classes, min_sprite_run=_MIN_SPRITE_RUN):
    """Runs of equal class in draw order: list of (class, start, count).

    Short sprite runs between quad runs become quads, so that a view with
    scattered large cells does not cost a draw call per switch.
    """
    n = len(classes)
    if n == 0:
        return []
    cls = np.asarray(classes, dtype=np.uint8)
    starts, counts = _segments(cls)
    if len(starts) > 1:
        short = (cls[starts] == buffers.SPRITE) & (counts < min_sprite_run)
        if short.any():
            # Absorbed sprites take the plain quad path; NEAR cells stay NEAR.
            cls = np.where(np.repeat(short, counts), np.uint8(buffers.QUAD), cls)
            starts, counts = _segments(cls)
    return [(int(cls[s]), int(s), int(c)) for s, c in zip(starts, counts)]


def _segments(cls):
    """Starts and lengths of the runs of equal values of ``cls`` (k,)."""
    starts = np.concatenate([[0], np.flatnonzero(cls[1:] != cls[:-1]) + 1])
    return starts, np.diff(np.concatenate([starts, [len(cls)]]))
