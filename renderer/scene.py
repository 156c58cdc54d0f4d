"""Scene: a mesh, one scalar field and a transfer function, resident on the GPU.

Made by :meth:`Renderer.scene <tetsprite.renderer.draw.Renderer.scene>`.
Resident buffers (see :mod:`tetsprite.renderer.buffers` for the layouts)
are uploaded once; :meth:`Scene.set_field` refreshes the scalars only (a new
time step: 4 B per vertex) and :meth:`Scene.set_tf` the pre-integration
table and the culling mask (and the scalars again where the function moves
between a linear and a log scale: the field travels less the middle of its
range on a linear one, as it is on a log one, :func:`~.buffers.field_offset`).
Per view the scene sorts its cells (:meth:`Scene.sort`, the topology built on
first use) and holds the element buffer the renderer draws from.

The raw field values are interpolated linearly in the cell (as the field
is); the TF coordinate (``log10`` for a log scale) is taken at entry and exit
in the shader, and the pre-integration table integrates the transfer
function with the *field* linear between the two, so log scales are exact up
to the table's resolution (with the renderer's ``integration="pieces"`` no
table is built: the fragment stage integrates the function itself,
:mod:`tetsprite.renderer.pieces`).  The table's scalar axes cover the field's range
and the control points together, so segments that leave the control points
are integrated right too.
"""

import logging
import time
import warnings

import numpy as np

from ..sorter.errors import FieldError
from . import buffers, integration_choice, pieces
from .context import current
from .cull import visible_mask

__all__ = ["Scene"]

logger = logging.getLogger("tetsprite.renderer")


class Scene:
    """A mesh, one scalar field and a transfer function, resident on the GPU.

    Attributes
    ----------
    mesh : TetMesh
    field : str or None, the name of the current field (None for an array)
    tf : TransferFunction
    layout : "compact" or "paper"
    bytes_resident : int, bytes of geometry and scalars on the GPU
    bytes_field : int, bytes the last upload of the scalars took
        (:meth:`set_field`, or :meth:`set_tf` moving between scales)
    field_offset : float, what was subtracted from the field (float64)
        before its float32 upload, and from every uniform in field units:
        the middle of its range under a linear function, 0 under a log one
        (:func:`~.buffers.field_offset`; ``Renderer.field_offsets = False``:
        always 0)
    timings : dict, seconds of the scene's one-off work (``upload``,
        ``spheres``, ``field``, ``tf_cull``, ``table``, ``integration_probe``,
        ``topology``)
    integration : "table" or "pieces", how the segments are integrated (the
        renderer's ``integration``, "auto" resolved by :meth:`set_tf`)
    integration_choice : dict or None, with ``integration="auto"`` what the
        choice was made on (``choice``, ``reason``, ``samples``, ``crossings``
        and the table's probed ``max_255``, ``tail_255``, ``rms_255``, None
        where the pieces were taken for speed; :meth:`set_tf`); also read as
        ``table_error``, its former name
    last_sort : the SortResult of the last :meth:`sort`
    """

    def __init__(self, renderer, mesh, field=None, tf=None, layout="compact", values=None):
        if layout not in buffers.LAYOUTS:
            raise ValueError(f"layout must be one of {buffers.LAYOUTS}, got {layout!r}")
        self.renderer = renderer
        self.mesh = mesh
        self.layout = layout
        self.timings = {}
        self.last_sort = None
        self._sorter = None
        self._vaos = {}
        self._released = False
        ctx = renderer.ctx
        m, n = mesh.n_cells, mesh.n_points
        t0 = time.perf_counter()
        self.centres, self.radii = buffers.bounding_spheres(mesh.local_points, mesh.tets)
        #: Radius of the mesh about the recentred origin.
        self.mesh_radius = float(np.linalg.norm(mesh.local_points, axis=1).max())
        #: The longest chord of any cell (the table's longest segment).
        self.max_length = buffers.longest_edge(mesh.local_points, mesh.tets) * (1 + 1e-6)
        self.timings["spheres"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        points32 = mesh.local_points.astype(np.float32)
        self._gl = []
        if layout == "compact":
            rows = -(-n // buffers.TEXTURE_WIDTH)
            limit = renderer.info["max_texture_size"]
            if rows > limit:
                raise ValueError(f"{n} points exceed the per-vertex texture capacity "
                                 f"({buffers.TEXTURE_WIDTH} x {limit}); use layout='paper'")
            self._tet_buf = self._keep(ctx.buffer(np.ascontiguousarray(mesh.tets, dtype=np.int32)))
            self._points_tex = self._keep(self._texture(buffers.texture_rows(points32), 3))
            self._scalar_tex = self._keep(self._texture(buffers.texture_rows(np.zeros(n)), 1))
            self.bytes_resident = 16 * m + 16 * rows * buffers.TEXTURE_WIDTH
        else:
            self._pos_buf = self._keep(ctx.buffer(buffers.pack_positions(points32, mesh.tets)))
            self._scal_buf = self._keep(ctx.buffer(reserve=16 * m, dynamic=True))
            self.bytes_resident = 64 * m
        #: The element buffer: the cells to draw, front to back (4 B per cell).
        self.index_buffer = self._keep(ctx.buffer(reserve=4 * m, dynamic=True))
        self.timings["upload"] = time.perf_counter() - t0

        self.tf = None
        self.table = None
        self.table_texture = None
        self.integration_choice = None
        self.integration = None
        self._probed = None
        self._integration_asked = None
        self._visible = None
        self._values = None
        self._missing_cells = None
        self._nan_said = set()
        self.field = None
        if values is None:
            if field is None:
                if not mesh.fields:
                    raise ValueError("the mesh has no fields; pass field= or values=")
                field = mesh.default_field()
            values = field
        self.set_field(values, _tf=tf)

    # ------------------------------------------------------------------ guards
    def gl_context(self):
        return self.renderer.ctx

    def check_alive(self):
        self.renderer.check_alive()
        if self._released:
            raise RuntimeError("this scene was released")

    @property
    def released(self):
        return self._released

    # ------------------------------------------------------------------ resident data
    def _keep(self, obj):
        self._gl.append(obj)
        return obj

    def _texture(self, rows, components):
        tex = self.renderer.ctx.texture(
            (rows.shape[1], rows.shape[0]), components, np.ascontiguousarray(rows), dtype="f4")
        tex.filter = (self.renderer.moderngl.NEAREST, self.renderer.moderngl.NEAREST)
        return tex

    @current
    def set_field(self, values, _tf=None):
        """A new time step: upload the scalars, nothing else.

        values : (n,) float, or the name of a field of the mesh.  NaN marks
        points without a value: every cell touching one is left out
        (transparent), said once per field as a logged warning.

        Compact layout: 4 B per vertex travel (``bytes_field``); paper layout:
        the per-tet scalar stream, 16 B per tetrahedron. The transfer-function
        culling mask is recomputed on the CPU, and so is the pre-integration
        table if the new values leave the range it covers (with
        ``integration="auto"`` a new table is probed again; the same one
        keeps its choice).
        """
        mesh = self.mesh
        if isinstance(values, str):
            name, v = values, mesh.field(values)
        else:
            name, v = None, np.asarray(values, dtype=np.float64)
            if v.shape != (mesh.n_points,):
                raise ValueError(f"values must have one value per point, shape "
                                 f"({mesh.n_points},); got {v.shape}")
            if np.isinf(v).any():
                i = int(np.flatnonzero(np.isinf(v))[0])
                raise ValueError(f"values has infinite entries (first at point {i}); use NaN "
                                 "for points without a value")
        what = f"field {name!r}" if name is not None else "values"
        missing = np.isnan(v)
        if missing.all():
            raise FieldError(f"{what} is NaN at every point: there is nothing to render")
        self._missing_cells = None
        if missing.any():
            self._missing_cells = missing[mesh.tets].any(axis=1)
            if name not in self._nan_said:          # once per field (time steps repeat it)
                self._nan_said.add(name)
                logger.warning("%s is NaN at %d of %d points: the %d cells touching them are "
                               "transparent", what, int(missing.sum()), mesh.n_points,
                               int(self._missing_cells.sum()))
        given = v
        if self._missing_cells is not None:
            v = _fill_missing(v)
        tf = _tf if _tf is not None else self.tf
        self._linear_offset = buffers.field_offset(v.min(), v.max())
        t0 = time.perf_counter()
        staged = self._stage_field(v, self._offset_for(tf))
        self.timings["field"] = time.perf_counter() - t0
        self._upload_field(*staged)
        self._values = given
        self.field = name
        if tf is not None:
            self.set_tf(tf, integration=self._integration_asked)

    def _filled(self):
        """The current field as uploaded (the values given, NaN filled)."""
        v = np.asarray(self._values, dtype=np.float64)
        return _fill_missing(v) if self._missing_cells is not None else v

    def _stage_field(self, v, offset):
        """What an upload of ``v`` ((n,) float, finite) less ``offset`` needs,
        computed on the host: ``(offset, v32, lo, hi, field_range)``, the
        float32 scalars, the per-cell ranges the culling reads (float32,
        offset like the scalars) and the field's range (float64, field
        units)."""
        v32 = (np.subtract(v, offset, dtype=np.float64).astype(np.float32) if offset
               else np.asarray(v).astype(np.float32))
        lo, hi = buffers.cell_ranges(self.mesh.tets, v32)
        return offset, v32, lo, hi, (float(v32.min()) + offset, float(v32.max()) + offset)

    def _upload_field(self, offset, v32, lo, hi, field_range):
        """Upload the scalars :meth:`_stage_field` made and keep its ranges."""
        t0 = time.perf_counter()
        if self.layout == "compact":
            self._scalar_tex.write(np.ascontiguousarray(buffers.texture_rows(v32)))
            self.bytes_field = 4 * self.mesh.n_points
        else:
            per_tet = buffers.gather_scalars(self.mesh.tets, v32)
            self._scal_buf.write(per_tet)
            self.bytes_field = per_tet.nbytes
        self.timings["field_upload"] = time.perf_counter() - t0
        self.field_offset = offset
        self._lo, self._hi, self._field_range = lo, hi, field_range

    def _offset_for(self, tf):
        """The field offset the scalars need under ``tf`` (None: linear)."""
        if not self.renderer.field_offsets or (tf is not None and tf.scale == "log"):
            return 0.0
        return self._linear_offset

    @current
    def set_tf(self, tf, integration=None):
        """Use transfer function ``tf``: the culling mask and how segments are
        integrated (``integration``, default the renderer's, kept by later
        :meth:`set_field` calls; a distributed render passes the choice all
        ranks agreed on).  "table": the
        pre-integration table (cached by ``tf.key()`` and the range it
        covers); "pieces": no table, only a check that the function's control
        points fit (:class:`~tetsprite.renderer.pieces.TooManyControlPointsError`);
        "auto": the pieces where they draw about as fast as the table
        (a function on a linear scale without quadrature, features that make
        the table grow, control points the segments of the visible cells
        seldom cross), else the table, probed on those
        segments (:mod:`~tetsprite.renderer.integration_choice`) before it is
        built (only the texels the probe reads are integrated,
        :mod:`~tetsprite.renderer.lazy_table`), or the pieces where it is off
        by more than the probe's tolerance or cannot be built
        (:class:`~tetsprite.renderer.table_probe.TableTooLargeError`); a table
        the pieces replace is never built.  The
        probe runs once per function and table: a time step
        (:meth:`set_field`) that keeps both keeps the choice (the crossings
        are not measured again).  What was taken
        is :attr:`integration`, why :attr:`integration_choice`.  A move
        between a linear and a log scale uploads the scalars again (from the
        values the last :meth:`set_field` was given), with the other
        :attr:`field_offset`.  On an error nothing of the scene changes."""
        from .table_probe import TableTooLargeError
        mode = self.renderer.integration if integration is None else integration
        if mode not in pieces.INTEGRATIONS:
            raise ValueError(f"integration must be one of {pieces.INTEGRATIONS}, got {mode!r}")
        t0 = time.perf_counter()
        offset = self._offset_for(tf)
        staged = None
        if offset != self.field_offset:
            # a log scale takes the field as it is, a linear one less its
            # middle: staged here, uploaded once nothing below can fail
            staged = self._stage_field(self._filled(), offset)
        _, _, lo, hi, field_range = staged or (None, None, self._lo, self._hi, self._field_range)
        visible = visible_mask(lo, hi, tf, offset)
        if visible.all():
            visible = None
        t_cull = time.perf_counter() - t0
        error, t_probe, t_table = None, None, 0.0
        table, texture = None, None
        if mode == "pieces":
            pieces.capacity(tf)
        else:
            s_range = self._s_range(tf, field_range)
            if mode == "auto":
                # probed before it is built: a table the pieces replace is never built
                t0 = time.perf_counter()
                key = self.renderer.tables.key(tf, s_range, self.max_length)
                last = self._probed
                if last is not None and last[0] == key:
                    error = last[1]
                else:
                    error = self._probe(tf, visible, s_range)
                self._probed = (key, error)
                t_probe = time.perf_counter() - t0
            if mode == "table" or error["choice"] == "table":
                t0 = time.perf_counter()
                try:
                    table, texture = self.renderer.table_for(tf, s_range, self.max_length)
                except TableTooLargeError as exc:
                    if mode != "auto" or not _fits_pieces(tf):
                        raise
                    logger.warning("integration auto -> pieces: %s", exc)
                    error = dict(error, choice="pieces", reason="table too large")
                    self._probed = (key, error)         # not asked for again
                t_table = time.perf_counter() - t0
            if mode == "auto" and error["choice"] == "pieces":
                self.renderer.tables.forget_lazy(key)
        if staged is not None:
            self._upload_field(*staged)
        self.tf, self._visible, self.integration_choice = tf, visible, error
        self._integration_asked = integration
        self.table, self.table_texture = table, texture
        #: "table" or "pieces": how this scene's segments are integrated.
        self.integration = "table" if table is not None else "pieces"
        self.timings["tf_cull"], self.timings["table"] = t_cull, t_table
        if t_probe is not None:
            self.timings["integration_probe"] = t_probe

    @property
    def table_error(self):
        """:attr:`integration_choice` under its former name (it holds the
        choice and its reason, and the table's error only where it was probed)."""
        return self.integration_choice

    def _probe(self, tf, visible, s_range):
        """What "auto" takes for ``tf`` (:mod:`~.integration_choice`), from
        segments of this scene's cells that ``visible`` (None: all) leaves
        visible: the pieces for speed where they cost about what the table
        does (:func:`~.integration_choice.fast_pieces`; no table is looked
        at), else by the table's probed error
        (:func:`~.integration_choice.table_error` on the lazy table, only
        the texels read integrated).  Returns the dict :attr:`integration_choice`
        holds: ``choice``, ``reason`` ("speed" or "accuracy"), ``samples``,
        ``crossings`` (None where the function does not qualify) and the
        table's ``max_255``, ``tail_255``, ``rms_255`` (None where it was not
        probed).  Logged, and a warning where the table is off by more than
        the tolerance but the function has too many control points for the
        pieces."""
        cells = None
        if visible is not None or self._missing_cells is not None:
            keep = np.ones(self.mesh.n_cells, bool) if visible is None else visible.copy()
            if self._missing_cells is not None:
                keep &= ~self._missing_cells
            cells = np.flatnonzero(keep)
        segments = integration_choice.sample_segments(self.mesh.local_points, self.mesh.tets,
                                                      self._values, cells)
        fits = _fits_pieces(tf)
        tables = self.renderer.tables
        table = tables.lazy(tf, s_range, self.max_length)
        grew = table.res_s > tables.res_s or table.res_l > tables.res_l
        fast, crossed = integration_choice.fast_pieces(tf, segments, fits, grew)
        if fast:
            logger.info("integration auto -> pieces: a function without quadrature, %.3g control "
                        "points crossed per segment (at most %.3g), on %d segments of visible "
                        "cells", crossed, integration_choice.FAST_CROSSINGS, len(segments[0]))
            return {"max_255": None, "tail_255": None, "rms_255": None,
                    "samples": int(len(segments[0])), "crossings": crossed,
                    "choice": "pieces", "reason": "speed"}
        texel = np.float16 if self.renderer.table_format == "f2" else None
        err = integration_choice.table_error(table, tf, segments, texel)
        err["choice"] = integration_choice.choose(err, fits)
        err["reason"], err["crossings"] = "accuracy", crossed
        limit = 255.0 * integration_choice.TAIL_TOLERANCE
        logger.info("integration auto -> %s: the %dx%dx%d table, on %d segments of visible cells, "
                    "is off by %.3g/255 on the largest 1 %% (tolerance %.3g/255), at most "
                    "%.3g/255", err["choice"], table.res_s, table.res_s,
                    table.res_l, err["samples"], err["tail_255"], limit, err["max_255"])
        if err["tail_255"] > limit and not fits:
            warnings.warn(
                f"the pre-integration table is off by {err['tail_255']:.3g}/255 on the largest 1 % "
                f"of segments of this scene (more than {limit:.3g}/255; up to "
                f"{err['max_255']:.3g}/255), and the transfer function has {len(tf.s)} control "
                f"points, more than the {pieces.MAX_POINTS} of integration='pieces'; resample it "
                "to use the exact per-fragment integration", RuntimeWarning, stacklevel=4)
        return err

    def _s_range(self, tf, field_range=None):
        """The TF-coordinate range the table must cover: the transfer
        function's control points and the field's values together, so that the
        table integrates segments that leave the control points exactly."""
        lo, hi = tf.coordinate_range
        fmin, fmax = self._field_range if field_range is None else field_range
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
    def values(self):
        """(n,) float64, the current scalars (NaN where a point has no value)."""
        return self._values

    @property
    def visible(self):
        """(m,) bool, the cells the transfer function leaves visible, or None
        when it leaves every cell visible."""
        return self._visible

    @property
    def missing_cells(self):
        """(m,) bool, the cells touching a point whose value is NaN (never
        drawn), or None when every point has a value."""
        return self._missing_cells

    @property
    def n_visible(self):
        """Cells the current transfer function leaves visible."""
        return self.mesh.n_cells if self._visible is None else int(self._visible.sum())

    # ------------------------------------------------------------------ order
    def sort(self, cam, backend="auto", mode="auto"):
        """Front-to-back visibility order for ``cam`` from ``Sorter``:
        (m,) int32, exact for the renderer's pixel rays (``mode="auto"`` adds
        the boundary edges of non-convex and disconnected meshes).  The
        topology is built on first use (``timings["topology"]``); the result
        is kept as :attr:`last_sort`."""
        from ..sorter import PixelGrid, Sorter, Topology
        if self._sorter is None or (backend != "auto" and self._sorter.backend != backend):
            t0 = time.perf_counter()
            topo = self._sorter.topo if self._sorter is not None else Topology(self.mesh)
            self._sorter = Sorter(topo, backend=backend)
            self.timings["topology"] = time.perf_counter() - t0
        r = self.renderer
        grid = PixelGrid(cam, r.width, r.height)
        self.last_sort = self._sorter.sort(mode=mode, grid=grid, **cam.sort_args())
        return np.asarray(self.last_sort.order, dtype=np.int32)

    # ------------------------------------------------------------------ drawing
    def upload_order(self, cells):
        """Write ``cells`` ((k,) int32, front to back) into the element buffer;
        returns the bytes written."""
        if len(cells):
            self.index_buffer.write(np.ascontiguousarray(cells, dtype=np.int32))
        return 4 * len(cells)

    def bind_textures(self):
        """Bind the table (unit 0; none with per-fragment integration) and, in
        the compact layout, the points (1) and scalars (2) for drawing."""
        if self.table_texture is not None:
            self.table_texture.use(location=0)
        if self.layout == "compact":
            self._points_tex.use(location=1)
            self._scalar_tex.use(location=2)

    def vertex_array(self, key, program):
        """The vertex array of ``program`` over this scene's resident buffers and
        element buffer (made once per program key)."""
        vao = self._vaos.get(key)
        if vao is None:
            if self.layout == "compact":
                content = [(self._tet_buf, "4i", "a_tet")]
            else:
                content = [(self._pos_buf, "3f 3f 3f 3f", "a_p0", "a_p1", "a_p2", "a_p3"),
                           (self._scal_buf, "4f", "a_s")]
            vao = self.renderer.ctx.vertex_array(program, content, index_buffer=self.index_buffer,
                                                 index_element_size=4, skip_errors=True)
            self._vaos[key] = vao
        return vao

    def release(self):
        """Free the scene's GL objects (also done by :meth:`Renderer.release`)."""
        if self._released:
            return
        with self.renderer.ctx:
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


def _fill_missing(v):
    """``v`` with NaN replaced by its smallest value (never seen: the cells
    touching a missing value are culled)."""
    return np.where(np.isnan(v), np.nanmin(v), v)


def _fits_pieces(tf):
    """True when ``tf``'s control points fit the per-fragment integration."""
    try:
        pieces.capacity(tf)
    except pieces.TooManyControlPointsError:
        return False
    return True
