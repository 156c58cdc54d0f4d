"""Renderer: the one class that draws.

One tetrahedron is one ``GL_POINTS`` vertex (Carrard & Juliachs 2006, section 3).
A :class:`~tetsprite.renderer.scene.Scene` holds what is resident on the GPU
for one mesh, field and transfer function; per view only the visibility
order travels, as the element buffer (4 B per drawn tetrahedron)::

    r = Renderer(512, 512)                    # one headless EGL context
    scene = r.scene(mesh, field="seismic", tf=tf)
    frame = r.render(scene, cam)              # frame.image: (h, w, 4) float32
    scene.set_field(values)                   # a new time step: the scalars only
    r.release()

Per frame: sort (``Scene.sort``, or an explicit ``order``), cull
(:mod:`~tetsprite.renderer.cull`: cells the transfer function makes
invisible, cells outside the view; the order of the rest is kept), upload
the order, draw it as runs of consecutive cells sharing a program
(:mod:`~tetsprite.renderer.programs`), read back (rows flipped: row 0 is the
top, CONTRACT.md).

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
* **Table lookup.** On a non-uniform scalar axis (texels on the transfer
  function's control points) the vertex stage finds, once per cell, the knots
  its four field values span and hands the fragment stage the first two: a
  cell inside one piece or across one knot (nearly every cell of a fine mesh)
  picks its piece with one comparison; only cells across more knots search
  the whole axis.  The length axis' logarithm is a short series on the
  float's mantissa (error < 1e-9), not the driver's general ``log``.
* **Per-fragment integration.** ``integration="pieces"`` builds no table:
  the fragment stage integrates the pieces of the transfer function its
  segment crosses (:mod:`~tetsprite.renderer.pieces`).  The default
  ``"auto"`` takes it per scene where it draws about as fast as the table,
  or where the table, probed on the scene's own segments, is off
  (:mod:`~tetsprite.renderer.integration_choice`).
* **Sprite limit.** Per view, each cell's bounding sphere decides (numpy,
  conservative) whether its projection fits a point sprite of at most
  :attr:`Renderer.max_point_size` pixels; cells that do not, and cells
  reaching behind the eye, are drawn by a geometry shader that expands the
  same point into a screen quad (clipped to the part of the cone in front of
  the eye). Runs of consecutive cells share a program, so the order holds
  across the switch; short sprite runs between quads are drawn as quads.
* **Footprint.** A cell that fits a sprite rasterises either the paper's
  point sprite, covering its projection's bounding square, or its
  projection's silhouette: the geometry stage emits the convex hull of the 4
  projected vertices (1 or 2 triangles' worth), grown by 1/8 pixel so that
  no pixel centre of the projection is lost to rounding.  The hull costs a
  geometry stage and more triangles per cell, which pays only where the
  square wastes many fragments: ``footprint="auto"`` (the default) takes it
  for cells whose sprite is at least :attr:`Renderer.hull_min_size` pixels
  wide (runs of fewer than :attr:`Renderer.min_sprite_run` such cells take
  the sprite), and for every cell that fits a sprite when those are at
  least half of them (:func:`~tetsprite.renderer.cull.hull_majority`: large
  cells lie scattered through the order, so their runs are mostly short);
  then every run keeps the hull, however short, as ``footprint="hull"``
  draws it.  Either way the fragment stage clips the pixel's ray exactly:
  only the number of fragments shaded differs (``Renderer(statistics=True)``
  counts them).
* **Bytes.** Resident: compact layout 16 B/tet + 16 B/vertex, paper layout
  64 B/tet. Per view: the element buffer, 4 B per drawn cell, plus ~150 B of
  uniforms. Per time step (:meth:`Scene.set_field`): 4 B/vertex (compact) or
  16 B/tet (paper).

Compositing is front to back with premultiplied colour, blend
``(ONE_MINUS_DST_ALPHA, ONE)`` for colour and alpha, into RGBA32F (default),
RGBA16F or RGBA8, over transparent black.
"""

import time

import numpy as np

from . import buffers, cull as culling
from ..sorter.memory import check_memory, gib
from .termination import DEFAULT_CHUNK, DEFAULT_OPAQUE, EarlyTermination, split_runs
from ..sorter.view import Camera, PixelGrid
from .context import GLError, check_error, context_info, create_context, current
from .frame import Frame
from .programs import ProgramCache, program_key, uniforms
from .scene import Scene
from .length_axis import LENGTH_AXES
from .preintegration import AXES
from .pieces import INTEGRATIONS, capacity as pieces_capacity, needs_quadrature
from .statistics import FragmentCounter
from .tables import TableCache

__all__ = ["Renderer", "GLError", "FRAGMENTS", "VERTICES", "FRAMEBUFFERS", "FOOTPRINTS",
           "HULL_MIN_SIZE"]

FRAGMENTS = ("planes", "paper", "null")
VERTICES = ("full", "null")
FRAMEBUFFERS = {"rgba32f": "f4", "rgba16f": "f2", "rgba8": "f1"}
FOOTPRINTS = ("auto", "hull", "sprite")
#: footprint="auto": cells whose sprite would be at least this many pixels wide
#: take the hull.  Measured on llvmpipe (2 cores), draw time of the hull over
#: the sprite's with every cell visible: 1.54 at 9 px (1.25M tets, 512^2), 1.05
#: at 17 px (1024^2), 0.69 at 43 px (69k tets, 1024^2): even near 20 px.
HULL_MIN_SIZE = 24.0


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
        Pre-integration texels per scalar axis and along the length axis
        (``table_axis="auto"`` may build up to twice ``res_s``, and
        ``length_axis="auto"`` up to twice ``res_l``, see below).
    length_axis : {"auto", "log", "linear"}
        The table's length axis: logarithmic (Kraus et al. 2004), linear, or
        auto (default): per table the one that interpolates the opacity along
        the length more closely for the transfer function's largest
        extinction (:mod:`tetsprite.renderer.length_axis`), with the fewest
        of ``res_l`` to ``2 * res_l`` layers that interpolate it within
        0.03/255 (the most where none does); the scene's
        ``table.length_axis`` names the one taken and ``table`` has the
        shape built.  An explicit axis keeps ``res_l``.
    layout : {"compact", "paper"}
        Default resident layout of scenes (see :mod:`tetsprite.renderer.buffers`).
    table_format : {"f4", "f2"}
        Texel type of the 3D table texture.
    table_axis : {"auto", "pieces", "support", "uniform"}
        The table's scalar axes (:mod:`tetsprite.renderer.preintegration`):
        pieces puts texels on the transfer function's control points over
        the range where it has extinction, support spreads them evenly over
        that range, uniform over the whole field range; auto (default) takes
        an even support axis of ``res_s`` up to ``2 * res_s`` texels (the
        fewest that smear the function by at most 2/255; the scene's
        ``table`` has the shape built) and pieces only where even that
        smears.  An explicit axis keeps ``table_res``.
    debug : bool
        Check the GL error state after every draw (raises :class:`GLError`).
    early_termination : bool
        Between chunks of :attr:`termination_chunk` cells of the order, stop
        drawing into pixels whose opacity reached ``opaque`` (at most
        ``1 - opaque`` of full intensity is lost there; see
        :mod:`tetsprite.renderer.termination`).
    opaque : float
        The saturation opacity of early termination (default 1 - 1/4096).
    footprint : {"auto", "hull", "sprite"}
        What a cell that fits a sprite rasterises: hull, the silhouette of its
        projection (a geometry stage emits the convex hull of the 4 projected
        vertices, grown by 1/8 pixel); sprite, a point sprite covering the
        projection's bounding square (the paper's); auto, the hull for cells
        whose sprite would be at least :attr:`hull_min_size` pixels wide
        (default :data:`HULL_MIN_SIZE`), the sprite for smaller ones, and the
        hull for all of them in a view where the median sprite is that wide.
    statistics : bool
        Count the fragments of every frame (``frame.statistics``; see
        :mod:`tetsprite.renderer.statistics`); costs some time.
    integration : {"auto", "table", "pieces"}
        auto (default): per scene and transfer function, from 4096 segments
        of the visible cells (:meth:`Scene.set_tf`,
        :mod:`tetsprite.renderer.integration_choice`; ``scene.integration``
        says which): the pieces where they draw about as fast as the table
        (a linear scale, no quadrature, features that grow the table, at
        most one control point crossed per segment on average), else the
        table where
        its lookup on those segments is accurate, else the pieces (the
        largest 1 % of its errors average more than 0.125/255: cells of high
        optical depth); table: one lookup in the
        pre-integration table (the options above); pieces: no table, the
        fragment stage integrates the transfer function's linear pieces the
        segment crosses (optical depth, transparency and the colour's
        boundary terms in closed form, 3-point Gauss-Legendre only where
        colour and extinction both vary: at most 8.9e-5 of a piece's colour
        change, whatever the features' width; :mod:`tetsprite.renderer.pieces`);
        a function of more than 64 control points is refused
        (``TooManyControlPointsError``; "auto" keeps the table for it, with a
        warning where the table is off; each scene decides for its own cells,
        and a distributed render takes the pieces on every rank when any
        rank's scene took them).  Both work
        on every draw path, projection, fragment algorithm and with early
        termination.
    """

    def __init__(self, width, height, framebuffer="rgba32f", fragment=None, vertex="full",
                 table_res=(128, 64), length_axis="auto", layout="compact", table_format="f4",
                 debug=False, early_termination=True, opaque=DEFAULT_OPAQUE, footprint="auto",
                 statistics=False, table_axis="auto", integration="auto"):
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
        if length_axis not in LENGTH_AXES:
            raise ValueError(f"length_axis must be one of {LENGTH_AXES}, got {length_axis!r}")
        if footprint not in FOOTPRINTS:
            raise ValueError(f"footprint must be one of {FOOTPRINTS}, got {footprint!r}")
        if table_format not in ("f4", "f2"):
            raise ValueError(f"table_format must be 'f4' or 'f2', got {table_format!r}")
        if table_axis not in AXES:
            raise ValueError(f"table_axis must be one of {AXES}, got {table_axis!r}")
        if integration not in INTEGRATIONS:
            raise ValueError(f"integration must be one of {INTEGRATIONS}, got {integration!r}")
        #: "auto" (per scene: ``scene.integration``), "table" (pre-integration
        #: lookup) or "pieces" (per-fragment integration).
        self.integration = integration
        self.width, self.height = int(width), int(height)
        self.framebuffer, self.fragment, self.vertex = framebuffer, fragment, vertex
        self.table_res = (int(table_res[0]), int(table_res[1]))
        self.length_axis, self.layout, self.table_format = length_axis, layout, table_format
        self.debug = bool(debug)
        self.footprint = footprint
        #: footprint="auto": smallest sprite (pixels) drawn with the hull instead.
        self.hull_min_size = HULL_MIN_SIZE
        #: footprint="auto": every fitting cell takes the hull in a view where
        #: the cells of at least ``hull_min_size`` pixels hold most of the sprite
        #: pixels (:func:`tetsprite.renderer.cull.hull_majority`); False keeps
        #: the per-cell size rule alone.
        self.hull_majority = True
        #: Scenes upload a field under a linear function less the middle of
        #: its range (:func:`tetsprite.renderer.buffers.field_offset`); False
        #: uploads every field as it is (the behaviour before the offset,
        #: kept for the speed-vs-error report's comparison).
        self.field_offsets = True
        #: Count fragments per frame (``frame.statistics``).
        self.statistics = bool(statistics)
        self._counter = None
        self._released = True            # until the context exists
        self.ctx = create_context()      # GLUnavailableError, with an install hint
        self._released = False
        import moderngl
        self.moderngl = moderngl
        self.info = context_info(self.ctx)
        #: Largest point sprite (pixels) before a cell takes the quad path
        #: (the driver's limit; lower it to send more cells through quads).
        self.max_point_size = self.info["max_point_size"]
        #: Sprite runs shorter than this between quad runs are drawn as quads.
        self.min_sprite_run = culling.MIN_SPRITE_RUN
        self.programs = ProgramCache(self.ctx)
        self.tables = TableCache(self.ctx, moderngl, self.table_res, length_axis, table_format,
                                 table_axis)
        self._scenes = []
        #: Early termination (None when off) and its chunk of cells.
        self.termination = None
        self.termination_chunk = DEFAULT_CHUNK
        self._opaque = float(opaque) if early_termination else None
        try:
            self._make_framebuffer()
        except BaseException:
            self.ctx.release()
            self._released = True
            raise

    def _make_framebuffer(self):
        """The colour texture and framebuffer, after checking that the size fits
        the driver and the machine (GLError / OutOfMemoryError say which)."""
        ctx, w, h = self.ctx, self.width, self.height
        limit = self.info["max_texture_size"]
        if max(w, h) > limit:
            raise GLError(f"a {w}x{h} image is larger than the GL driver's largest "
                          f"framebuffer ({limit}x{limit} on {self.info['renderer']}); "
                          "render a smaller size")
        px = w * h
        bpp = 4 * np.dtype(FRAMEBUFFERS[self.framebuffer].replace("f1", "u1")).itemsize
        size = f"{w}x{h} {self.framebuffer} framebuffer ({gib(bpp * px)})"
        # the GL texture (in host memory on a software renderer), its read-back
        # copy and the (h, w, 4) float32 image with its flipped copy
        need = px * (bpp * (2 if self.info.get("software") else 1) + 32
                     + (4 if self._opaque is not None else 0))  # its depth buffer
        check_memory(need, f"the {size} and its image", "render a smaller size or use "
                     "framebuffer='rgba8'")
        try:
            self._color = ctx.texture((w, h), 4, dtype=FRAMEBUFFERS[self.framebuffer])
            if self._opaque is not None:
                self.termination = EarlyTermination(ctx, self.moderngl, self._color, self._opaque)
            depth = self.termination.depth if self.termination else None
            self._fbo = ctx.framebuffer(color_attachments=[self._color], depth_attachment=depth)
        except self.moderngl.Error as exc:
            raise GLError(f"the GL driver ({self.info['renderer']}) cannot allocate the {size}: "
                          f"{exc}; render a smaller size or use framebuffer='rgba8' "
                          "(4 B per pixel)") from None

    # ------------------------------------------------------------------ guards
    def gl_context(self):
        return self.ctx

    def check_alive(self):
        if self._released:
            raise RuntimeError("this Renderer was released")

    # ------------------------------------------------------------------ public
    @current
    def scene(self, mesh, field=None, tf=None, layout=None, values=None):
        """Upload ``mesh`` with ``field`` (a name, or ``values`` (n,) float) and
        ``tf`` (a :class:`~tetsprite.renderer.transfer.TransferFunction`);
        returns a :class:`~tetsprite.renderer.scene.Scene`."""
        if tf is None:
            raise ValueError("scene() needs a transfer function: tf=TransferFunction(...)")
        self._scenes = [sc for sc in self._scenes if not sc.released]
        sc = Scene(self, mesh, field=field, tf=tf, layout=layout or self.layout, values=values)
        self._scenes.append(sc)
        return sc

    def table_for(self, tf, s_range, max_length):
        """(PreintegrationTable, 3D texture) from this context's table cache."""
        live = [sc.table_texture for sc in self._scenes if not sc.released and sc.table_texture]
        return self.tables.get(tf, s_range, max_length, in_use=live)

    @current
    def resize(self, width, height):
        """Draw ``width`` x ``height`` images from now on: a new framebuffer;
        scenes, tables and programs are kept (a viewer's previews at a lower
        resolution share the resident mesh with its full frames)."""
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if (int(width), int(height)) == (self.width, self.height):
            return
        old = (self.width, self.height)
        self._fbo.release()
        if self.termination is not None:
            self.termination.release()
            self.termination = None
        self._color.release()
        self.width, self.height = int(width), int(height)
        try:
            self._make_framebuffer()
        except Exception:
            self.width, self.height = old      # keep a working framebuffer
            self._make_framebuffer()
            raise

    @current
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

        Returns a :class:`~tetsprite.renderer.frame.Frame`.
        """
        scene.check_alive()
        if scene.renderer is not self:
            raise ValueError("this scene belongs to another Renderer")
        mgl, ctx, mesh = self.moderngl, self.ctx, scene.mesh
        if cam is None:
            cam = Camera.default(mesh)
        if not isinstance(cam, Camera):
            raise TypeError(f"cam must be a tetsprite Camera, got {type(cam).__name__}")
        timings = {}
        t_start = time.perf_counter()
        frame = PixelGrid(cam, self.width, self.height).local_frame(mesh.offset)

        t0 = time.perf_counter()
        order = scene.sort(cam, backend=sort_backend, mode=sort_mode) if order is None \
            else _checked_order(order, mesh.n_cells)
        if scene.missing_cells is not None:      # NaN values: transparent, cull or not
            order = order[~scene.missing_cells[order]]
        timings["sort"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        paper_near = self.fragment == "paper" and frame.perspective
        drawn, classes, n_tf, n_view = culling.cull(
            order, frame, scene.centres, scene.radii, scene.mesh_radius, scene.visible,
            self.max_point_size, paper_near, enabled=cull, hull_min=self._hull_min(),
            majority=self.footprint == "auto" and bool(self.hull_majority))
        runs = culling.runs(classes, self.min_sprite_run, self._min_hull_run(classes))
        timings["cull"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        n_bytes = scene.upload_order(drawn)
        timings["upload"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self._fbo.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self._fbo.depth_mask = True      # glClear honours the depth mask
        self._fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.disable(mgl.DEPTH_TEST | mgl.CULL_FACE)
        ctx.enable(mgl.BLEND | mgl.PROGRAM_POINT_SIZE)
        ctx.blend_equation = mgl.FUNC_ADD
        ctx.blend_func = (mgl.ONE_MINUS_DST_ALPHA, mgl.ONE)
        scene.bind_textures()
        prepared = set()
        pieces_cap = pieces_capacity(scene.tf) if scene.table is None else 0
        quadrature = bool(pieces_cap) and needs_quadrature(scene.tf)
        n_sprites = n_quads = n_hull = 0
        counter = self._fragment_counter() if self.statistics else None
        ert = self.termination
        if ert is not None:
            ert.begin(self._fbo)
            pieces = split_runs(runs, len(drawn), max(1, int(self.termination_chunk)))
        else:
            pieces = [(cls, start, count, False) for cls, start, count in runs]
        for cls, start, count, mark in pieces:
            if mark:
                ert.mark(self._fbo)
            key = program_key(cls, frame.perspective, self.fragment, self.vertex, scene.layout,
                              scene.tf.scale == "log",
                              scene.table is not None and scene.table.length_axis == "log",
                              scene.table, pieces=pieces_cap, quadrature=quadrature)
            prog = self.programs.get(key)
            if key not in prepared:
                n_bytes += uniforms(prog, frame, scene.table, scene.tf, scene.field_offset)
                prepared.add(key)
            vao = scene.vertex_array(key, prog)
            if counter is None:
                vao.render(mgl.POINTS, vertices=int(count), first=int(start))
            else:
                with counter:
                    vao.render(mgl.POINTS, vertices=int(count), first=int(start))
            if cls in (culling.SPRITE, culling.HULL):
                n_sprites += int(count)
                n_hull += int(count) if cls == culling.HULL else 0
            else:
                n_quads += int(count)
            if self.debug:
                check_error(ctx, f"drawing {count} cells with {dict(key)}")
        if ert is not None:
            ert.end()
        ctx.finish()
        timings["draw"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        image = self._read()
        timings["readback"] = time.perf_counter() - t0
        timings["total"] = time.perf_counter() - t_start
        stats = None
        if counter is not None:
            stats = counter.result(self.width * self.height)
            stats["marks"] = ert.marks if ert is not None else 0
        return Frame(image=image, timings=timings, bytes_uploaded=n_bytes,
                     n_drawn=len(drawn), n_sprites=n_sprites, n_quads=n_quads, n_hull=n_hull,
                     n_runs=len(runs),
                     n_culled_tf=n_tf, n_culled_view=n_view, camera=cam, statistics=stats)

    def _hull_min(self):
        """Sprite size (pixels) from which cells take the hull footprint."""
        return {"hull": 0.0, "sprite": np.inf}.get(self.footprint, float(self.hull_min_size))

    def _min_hull_run(self, classes):
        """Hull runs shorter than this take the sprite (:func:`~.cull.runs`),
        and then, between quads, the quad path.  None do where every drawn cell
        that fits a sprite takes the hull (footprint "hull", or "auto" where
        :func:`~.cull.hull_majority` gave it to all of them or all are wide):
        a short run between quads stays on the hull, as footprint "hull"
        draws it."""
        if self.footprint == "hull":
            return 0
        if self.footprint == "auto" and len(classes) and (classes == culling.HULL).any() \
                and not (classes == culling.SPRITE).any():
            return 0
        return self.min_sprite_run

    def _fragment_counter(self):
        if self._counter is None:
            self._counter = FragmentCounter(self.ctx)
        self._counter.reset()
        return self._counter

    @property
    def error(self):
        """``glGetError`` of this renderer's context ("GL_NO_ERROR" when clean)."""
        self.check_alive()
        with self.ctx:
            return self.ctx.error

    def release(self):
        """Free every GL object and the context (idempotent)."""
        if self._released:
            return
        self.ctx.__enter__()
        for sc in self._scenes:
            sc.release()
        self.tables.release()
        self.programs.release()
        if self._counter is not None:
            self._counter.release()
        self._fbo.release()
        if self.termination is not None:
            self.termination.release()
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
                f"vertex={self.vertex!r}, footprint={self.footprint!r}, on {self.info['renderer']!r})")

    def _read(self):
        dtype = FRAMEBUFFERS[self.framebuffer]
        raw = self._fbo.read(components=4, dtype=dtype, alignment=1)
        img = np.frombuffer(raw, dtype=np.dtype(dtype) if dtype != "f1" else np.uint8)
        img = img.reshape(self.height, self.width, 4)[::-1]
        if dtype == "f1":
            return img.astype(np.float32) / 255.0
        return np.ascontiguousarray(img, dtype=np.float32)


def _checked_order(order, m):
    order = np.asarray(order)
    if order.ndim != 1 or (order.size and not np.issubdtype(order.dtype, np.integer)):
        raise ValueError(f"order must be a 1D integer array, got {order.dtype} {order.shape}")
    if order.size and (order.min() < 0 or order.max() >= m):
        raise ValueError(f"order holds cell ids outside 0..{m - 1}")
    return order.astype(np.int32, copy=False)
