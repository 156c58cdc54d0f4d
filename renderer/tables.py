"""Pre-integration tables as 3D textures, cached per GL context.

A table depends on the transfer function, the range of the TF axis it
covers, the longest segment and the table's resolution and format; the cache
keeps the most recently used ones (each is ``res_s**2 * res_l`` texels of
16 B) and releases the least recently used that no live scene holds.

The default scalar axis ``"auto"`` may build more scalar texels than
asked for: an even axis over the transfer function's support of up to twice
``res_s`` (at most :data:`MAX_AUTO_RES` and the driver's 3D-texture limit)
where that smears the function by at most 2/255 of its largest extinction
(:func:`~.preintegration.auto_resolution`; the table's shape and the log
say what was built), else the knots of a ``"pieces"`` axis.  On a
``"pieces"`` axis the scalar resolution grows with the number of the function's linear pieces inside the
table's range, to :data:`PER_PIECE` texel intervals each, up to
:data:`MAX_AUTO_RES` texels.  The default length axis ``"auto"`` may build
more layers than asked for, up to twice ``res_l`` (and the 3D-texture
limit), where the layers asked for interpolate the opacity along the
length by more than :data:`~.length_axis.LAYER_TOLERANCE`
(:func:`~.length_axis.auto_layers`).
"""

import logging
import warnings

import numpy as np

from .buffers import format_range
from .length_axis import LAYER_TOLERANCE, LENGTH_AXES, auto_layers, layer_candidates
from .lazy_table import LazyTable
from .preintegration import (AUTO_SMEAR, AXES, PER_PIECE, auto_min_length, auto_resolution,
                             build_table, plan_table, table_smearing)
from .table_probe import TableProbe, check_table_size

__all__ = ["TableCache", "MAX_TABLES", "MAX_AUTO_RES", "scalar_resolution"]

log = logging.getLogger(__name__)

#: Tables kept per context (least recently used released first).
MAX_TABLES = 8
#: Largest scalar resolution the "pieces" and "auto" axes choose by themselves
#: (a 256 x 256 x 64 RGBA32F table is 64 MiB; llvmpipe samples a 512 x 512 x 64
#: one wrongly, :mod:`.table_probe`).
MAX_AUTO_RES = 256


def scalar_resolution(tf, s_range, res_s, axis):
    """Texels per scalar axis of a table of ``tf`` over ``s_range``: ``res_s``,
    or on a "pieces" axis enough for :data:`PER_PIECE` intervals per piece of
    the function inside the range (at most :data:`MAX_AUTO_RES`)."""
    if axis != "pieces":
        return int(res_s)
    w = tf.coordinate(tf.s)
    pieces = 1 + int(((w > s_range[0]) & (w < s_range[1])).sum())
    return int(max(res_s, min(MAX_AUTO_RES, PER_PIECE * pieces + 1)))


class TableCache:
    """Tables of one GL context.

    ctx : moderngl context; moderngl : the module (for filter constants)
    table_res : (res_s, res_l); length_axis : "auto" | "log" | "linear"
    ("auto" picks per transfer function and longest segment the axis and
    ``res_l`` to ``2 * res_l`` layers, :func:`~.length_axis.auto_layers`; the
    choice is logged and is the table's ``length_axis`` and shape; an
    explicit axis keeps ``res_l``)
    table_format : "f4" | "f2"
    table_axis : "auto" | "pieces" | "support" | "uniform" (:mod:`.preintegration`;
    "auto" picks per transfer function and range an even "support" axis of
    ``res_s`` to ``2 * res_s`` texels or, where even that smears, "pieces",
    and the log length axis' shortest length; an explicit axis keeps
    ``res_s``)
    """

    def __init__(self, ctx, moderngl, table_res, length_axis, table_format, table_axis="auto"):
        if table_axis not in AXES:
            raise ValueError(f"table_axis must be one of {AXES}, got {table_axis!r}")
        if length_axis not in LENGTH_AXES:
            raise ValueError(f"length_axis must be one of {LENGTH_AXES}, got {length_axis!r}")
        self.ctx, self._mgl = ctx, moderngl
        self.res_s, self.res_l = int(table_res[0]), int(table_res[1])
        self.length_axis, self.table_format = length_axis, table_format
        self.table_axis = table_axis
        self._tables = {}
        self._lazy = None            # (key, LazyTable) of the last lazy() without a get()
        self._probe = None

    def key(self, tf, s_range, max_length):
        """What a table of this cache depends on (the cache's key)."""
        return (tf.key(), self.res_s, self.res_l, self.length_axis, s_range, float(max_length),
                self.table_format, self.table_axis)

    def _info(self):
        if self._probe is None:
            from .context import context_info
            self._probe = TableProbe(self.ctx, self._mgl, context_info(self.ctx))
        return self._probe.info

    def _plan(self, tf, s_range, max_length):
        """The :class:`~.preintegration.TablePlan` of ``tf``'s table (the
        automatic axes resolved and logged)."""
        axis, min_length, length_axis = self.table_axis, None, self.length_axis
        res_l = self.res_l
        if length_axis == "auto":
            length_axis, res_l = _auto_length_axis(tf, max_length, self.res_l, self._info())
            min_length = auto_min_length(tf, max_length) if length_axis == "log" else None
        res_s = self.res_s
        if axis == "auto":
            axis, res_s = _auto_scalar_axis(tf, s_range, self.res_s, self._info())
            if length_axis == "log":
                min_length = auto_min_length(tf, max_length)
        res_s = scalar_resolution(tf, s_range, res_s, axis)
        return plan_table(tf, res_s=res_s, res_l=res_l, max_length=max_length,
                          length_axis=length_axis, s_range=s_range, axis=axis,
                          min_length=min_length)

    def lazy(self, tf, s_range, max_length):
        """The table :meth:`get` would give, without building it: the cached
        table itself when there is one, else a :class:`~.lazy_table.LazyTable`
        (texels integrated as they are read; kept, one per key, for
        :meth:`get` to build from)."""
        key = self.key(tf, s_range, max_length)
        if key in self._tables:
            return self._tables[key][0]
        if self._lazy is None or self._lazy[0] != key:
            self._lazy = (key, LazyTable(tf, self._plan(tf, s_range, max_length)))
        return self._lazy[1]

    def forget_lazy(self, key):
        """Drop the :meth:`lazy` table of ``key`` (its integrated pairs), as
        when the pieces replace it."""
        if self._lazy is not None and self._lazy[0] == key:
            self._lazy = None

    def get(self, tf, s_range, max_length, in_use=()):
        """(PreintegrationTable, 3D texture) for ``tf`` over ``s_range`` with
        segments up to ``max_length``.  ``in_use``: textures live scenes hold
        (never released).  A :meth:`lazy` table of the same key lends the
        pairs it has integrated to the build."""
        key = self.key(tf, s_range, max_length)
        hit = self._tables.pop(key, None)
        if hit is None:
            lazy = self._lazy[1] if self._lazy is not None and self._lazy[0] == key else None
            plan = lazy.plan if lazy is not None else self._plan(tf, s_range, max_length)
            shape = (plan.res_s, plan.res_s, plan.res_l)
            texel_bytes = 16 if self.table_format == "f4" else 8
            # refused before it is built (the plan knows the shape)
            check_table_size(shape, texel_bytes * int(np.prod(shape)), self._info())
            table = lazy.build() if lazy is not None else build_table(tf, plan)
            self._lazy = None
            _warn_if_coarse(tf, table)
            data = table.rgba if self.table_format == "f4" else table.rgba.astype(np.float16)
            tex = self.ctx.texture3d(shape, 4, np.ascontiguousarray(data), dtype=self.table_format)
            tex.filter = (self._mgl.LINEAR, self._mgl.LINEAR)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            try:
                self._probe.verify(tex, data)
            except Exception:
                tex.release()
                raise
            hit = (table, tex)
        self._tables[key] = hit            # most recently used last
        self._evict({id(hit[1])} | {id(t) for t in in_use})
        return hit

    def _evict(self, keep_ids):
        if len(self._tables) <= MAX_TABLES:
            return
        for key in list(self._tables):
            if len(self._tables) <= MAX_TABLES:
                break
            tex = self._tables[key][1]
            if id(tex) not in keep_ids:
                tex.release()
                del self._tables[key]

    def __len__(self):
        return len(self._tables)

    def __contains__(self, key):
        """Whether the table of ``key`` (:meth:`key`) is built and cached."""
        return key in self._tables

    def release(self):
        for _, tex in self._tables.values():
            tex.release()
        self._tables.clear()
        self._lazy = None
        if self._probe is not None:
            self._probe.release()
            self._probe = None


def _auto_length_axis(tf, max_length, res_l, info):
    """(axis, layers) the length axis "auto" takes for ``tf`` and segments up to
    ``max_length`` (:func:`~.length_axis.auto_layers`: ``res_l`` to ``2 * res_l``
    layers, at most the driver's GL_MAX_3D_TEXTURE_SIZE in ``info``), logged
    with the errors."""
    lmin = auto_min_length(tf, max_length)
    limit = int(info.get("max_3d_texture_size") or 0)
    choice, n, err, between = auto_layers(tf.tau_max, max_length, res_l, lmin, max_layers=limit)
    log.info("table length axis auto -> %s, %d layers (%d asked for; tau_max * max_length = %.3g; "
             "largest opacity error along %d layers: linear %.3g/255, log %.3g/255; between "
             "layers %.3g/255, kept at most %.3g/255 with up to %d layers)", choice, n, int(res_l),
             float(tf.tau_max) * float(max_length), n, 255 * err["linear"], 255 * err["log"],
             255 * between, 255 * LAYER_TOLERANCE, layer_candidates(res_l, limit)[-1])
    return choice, n


def _auto_scalar_axis(tf, s_range, res_s, info):
    """(axis, res_s) "auto" takes (:func:`~.preintegration.auto_resolution`):
    an even support axis of up to twice ``res_s`` texels (at most
    :data:`MAX_AUTO_RES` and the driver's GL_MAX_3D_TEXTURE_SIZE in ``info``)
    where that resolves the function, else the knots; logged."""
    cap = max(int(res_s), MAX_AUTO_RES)
    limit = int(info.get("max_3d_texture_size") or 0)
    if limit:
        cap = min(cap, limit)
    axis, res = auto_resolution(tf, s_range, res_s, max_res=cap)
    log.info("table scalar axis auto -> %s, %d texels (%d asked for; an even axis of up to %d "
             "texels tried first, kept where it smears the function by at most %.3g/255)",
             axis, res, int(res_s), min(2 * int(res_s), cap), 255 * AUTO_SMEAR)
    return axis, res


def _warn_if_coarse(tf, table):
    """Warn (the user should change the table size) when sampling the transfer
    function at the table's texels smears more than 10 % of its extinction."""
    res_s = table.res_s
    dev, need = table_smearing(tf, table.s_range, res_s,
                               axis_knots=table.knots if table.axis == "pieces" else None)
    if dev > 0.1:
        lo, hi = table.s_range
        warnings.warn(
            f"the transfer function has features narrower than the pre-integration table's "
            f"{res_s} texels over {format_range(lo, hi)} (up to {dev:.0%} of its extinction is "
            f"smeared); Renderer(table_res=({need}, ...)) resolves it", RuntimeWarning, stacklevel=5)
