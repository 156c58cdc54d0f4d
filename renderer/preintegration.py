"""Pre-integration of a transfer function: the 3D table (s_front, s_back,
length) -> premultiplied RGBA that the fragment stage looks up, and its numpy
emulation of the GPU's trilinear texture fetch.

The table is exact for the emission-absorption model of CONTRACT.md with the
field linear along each segment: per (s_front, s_back) pair the segment is cut
into sub-steps over which colour and extinction come from the transfer
function's closed-form antiderivative, and the transparency is carried
analytically from sub-step to sub-step.  Length axis linear or logarithmic
(Kraus et al. 2004).

Scalar axes (``axis``):

* ``"uniform"``: ``res_s`` evenly spaced texels over the range;
* ``"support"``: the same over the part of the range where the extinction is
  not identically 0 (:meth:`TransferFunction.support`); the fragment stage
  first clips each segment to that interval (the parts outside it emit and
  absorb nothing), so a narrow feature gets all the texels;
* ``"pieces"``: as ``"support"``, with a non-uniform axis: every control
  point of the transfer function lies on a texel, and each linear piece gets
  its own texels (at least :data:`PER_PIECE`, the rest by width), so no
  texel interval straddles a bend of the function.  The fragment stage maps
  the TF coordinate to the texel coordinate through the axis' knots (a
  monotone piecewise-linear warp, one uniform array, binary search).
* ``"auto"`` (the renderer's default): ``"pieces"`` only where an even axis
  over the support would smear the function visibly, else ``"support"``
  (:func:`auto_axis`): sampled at ``res_s`` even texels and interpolated
  linearly, the function must stay within :data:`AUTO_SMEAR` (2/255, the
  accuracy goal for an image's largest error) of its largest extinction
  (:func:`table_smearing`; an opaque segment takes its colour from the
  function near its front, so this departure is what such a pixel shows).
  A piece with fewer than ~4 even texels and a real bend at its ends fails
  this; a gentle bend does not need the knots, whose lookup costs a binary
  search per fragment end.  On a log length axis "auto" also sets the
  shortest tabulated length (:func:`auto_min_length`) from the largest
  optical depth ``tau_max * max_length``.  :func:`preintegrate` keeps the
  ``res_s`` it is given; a renderer's ``table_axis="auto"``
  (:func:`auto_resolution`) first tries an even support axis of up to twice
  the texels asked for, and takes the knots only where that still smears.

Length axis ``"auto"`` (the renderer's default): ``"linear"`` or ``"log"``,
whichever interpolates ``1 - exp(-d L)`` more closely for extinctions up to
``tau_max`` (:func:`tetsprite.renderer.length_axis.auto_length_axis`; the
log axis with the shortest length of :func:`auto_min_length`).
:func:`preintegrate` keeps the ``res_l`` it is given; a renderer's
``length_axis="auto"`` (:func:`tetsprite.renderer.length_axis.auto_layers`)
also takes up to twice the layers asked for where those interpolate the
opacity between them by more than 0.03/255.

The choice of the scalar axis lives in :mod:`tetsprite.renderer.table_axes`
(its names are re-exported here).
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from ..sorter.arrays import readonly
from ..sorter.workers import map_blocks, threads
from .length_axis import LENGTH_AXES, auto_length_axis, shorter_than_shortest
from .table_axes import (AUTO_SMEAR, AXES, LINEAR_DEPTH, MAX_KNOTS, PER_PIECE,  # noqa: F401
                         auto_axis, auto_min_length, auto_resolution, piece_knots,
                         support_range as _support_range, table_smearing)

__all__ = ["preintegrate", "plan_table", "build_table", "pair_substeps", "fill_texels",
           "TablePlan", "PreintegrationTable", "table_smearing", "piece_knots", "auto_axis",
           "auto_resolution", "auto_min_length", "AXES", "MAX_KNOTS", "PER_PIECE", "AUTO_SMEAR", "LINEAR_DEPTH"]



def preintegrate(tf, res_s=128, res_l=64, max_length=None, length_axis="log",
                 min_length=None, s_range=None, n_steps=None, axis="uniform"):
    """The 3D pre-integration table ``(s_front, s_back, length) -> RGBA`` of
    transfer function ``tf`` (:meth:`TransferFunction.preintegrate`).

    Parameters
    ----------
    res_s, res_l : int >= 2
        Texels along each scalar axis and along the length axis.
    max_length : float > 0
        Longest segment the table covers (e.g. the mesh's longest edge);
        longer segments are clamped to it.
    length_axis : {"log", "linear", "auto"}
        log: layer ``l`` holds length ``min_length * (max_length /
        min_length) ** (l / (res_l - 1))``; linear: ``max_length * l / (res_l - 1)``
        (layer 0 is length 0); auto: the one of the two that interpolates
        the opacity more closely (module doc), its log axis with the shortest
        length of :func:`auto_min_length` unless ``min_length`` is given.
    min_length : float, optional
        Shortest tabulated length of the log axis (default ``max_length / 1000``).
    s_range : (lo, hi), optional
        Range of the TF coordinate (log10 of the field for log scale) the
        scalar axes cover; default :attr:`coordinate_range`.
    n_steps : int, optional
        Sub-steps per segment (default from the largest optical depth); the
        control points a segment crosses are added as sub-step ends.
    axis : {"uniform", "support", "pieces", "auto"}
        The scalar axes (module doc); "pieces" falls back to "support" when
        the function has more pieces than the axis can hold; "auto" is
        "pieces" or "support" (:func:`auto_axis`) and on a log length axis
        without ``min_length`` also sets it (:func:`auto_min_length`).

    Returns
    -------
    PreintegrationTable
    """
    return build_table(tf, plan_table(tf, res_s, res_l, max_length, length_axis, min_length,
                                      s_range, n_steps, axis))


class TablePlan(NamedTuple):
    """Everything about a table but its texels (:func:`plan_table`): its
    axes, as :class:`PreintegrationTable` has them, and the sub-steps of its
    integration."""
    res_s: int
    res_l: int
    s_range: tuple
    length_axis: str
    min_length: float
    max_length: float
    scale: str
    axis: str
    knots: tuple
    clip: Optional[tuple]
    lengths: np.ndarray        # (res_l,) float64
    sig_axis: np.ndarray       # (res_s,) float64, field value (not TF coordinate) of each texel
    n_steps: int
    ctrl: np.ndarray           # control points strictly inside the axis: sub-step ends too

    @property
    def n_sub(self):
        """Sub-steps per (s_front, s_back) pair."""
        return self.n_steps + len(self.ctrl)


def plan_table(tf, res_s=128, res_l=64, max_length=None, length_axis="log", min_length=None,
               s_range=None, n_steps=None, axis="uniform") -> TablePlan:
    """The axes and sub-steps :func:`preintegrate` would use (its arguments,
    validated and resolved), without integrating anything."""
    if max_length is None:
        raise ValueError("preintegrate needs max_length (e.g. the mesh's longest edge)")
    max_length = float(max_length)
    if not np.isfinite(max_length) or max_length <= 0:
        raise ValueError(f"max_length must be a positive number, got {max_length!r}")
    for name, r in (("res_s", res_s), ("res_l", res_l)):
        if int(r) != r or r < 2:
            raise ValueError(f"{name} must be an integer >= 2, got {r!r}")
    res_s, res_l = int(res_s), int(res_l)
    lo, hi = tf.coordinate_range if s_range is None else (float(v) for v in s_range)
    if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
        raise ValueError(f"s_range must be finite with lo < hi, got {(lo, hi)!r}")
    if axis not in AXES:
        raise ValueError(f"axis must be one of {AXES}, got {axis!r}")
    if length_axis not in LENGTH_AXES:
        raise ValueError(f"length_axis must be one of {LENGTH_AXES}, got {length_axis!r}")
    if length_axis == "auto":
        lmin = auto_min_length(tf, max_length) if min_length is None else float(min_length)
        length_axis = auto_length_axis(tf.tau_max, max_length, res_l, lmin)
        if length_axis == "log":
            min_length = lmin
    if axis == "auto":
        axis = auto_axis(tf, (lo, hi), res_s)
        if length_axis == "log" and min_length is None:
            min_length = auto_min_length(tf, max_length)
    if length_axis == "log":
        min_length = max_length / 1000 if min_length is None else float(min_length)
        if not 0 < min_length < max_length:
            raise ValueError(f"need 0 < min_length < max_length, got {min_length!r}, {max_length!r}")
        lengths = min_length * (max_length / min_length) ** (np.arange(res_l) / (res_l - 1))
    else:
        min_length = 0.0
        lengths = max_length * np.arange(res_l) / (res_l - 1)
    clip = None
    if axis != "uniform":
        (lo, hi), clip = _support_range(tf, (lo, hi))
    knots = piece_knots(tf, (lo, hi), res_s) if axis == "pieces" else None
    if knots is None:
        axis = "uniform" if axis == "uniform" else "support"
        knots = (np.array([lo, hi]), np.array([0.0, res_s - 1.0]))
    u = np.interp(np.arange(res_s), knots[1], knots[0])
    sig_axis = 10.0 ** u if tf.scale == "log" else u
    if n_steps is None:
        n_steps = int(np.clip(np.ceil(12 * np.sqrt(tf.tau_max * max_length)), 24, 128))
    # Control points inside the axis: sub-step ends too, so that no sub-step
    # straddles a bend of the transfer function.
    ctrl = np.asarray(tf.s, dtype=np.float64)
    ctrl = ctrl[(ctrl > sig_axis[0]) & (ctrl < sig_axis[-1])]
    return TablePlan(res_s, res_l, (float(lo), float(hi)), length_axis, float(min_length),
                     max_length, tf.scale, axis, knots, clip, lengths, sig_axis, int(n_steps), ctrl)


def pair_substeps(tf, plan: TablePlan, i_back, i_front):
    """The sub-steps of the (s_front, s_back) pairs ``(s_axis[i_front],
    s_axis[i_back])`` ((P,) int each): ``(depth (P, n_sub) float32, optical
    depth per unit length at the end of each sub-step (cumulative), cavg (3,
    P, n_sub) float32, each sub-step's mean colour)``.  Each pair's figures
    depend on that pair alone: the same whichever pairs are computed together."""
    i_back, i_front = np.asarray(i_back, np.int64), np.asarray(i_front, np.int64)
    n_sub, ctrl = plan.n_sub, plan.ctrl
    depth = np.empty((len(i_back), n_sub), np.float32)
    cavg = np.empty((3, len(i_back), n_sub), np.float32)
    q = np.arange(plan.n_steps + 1) / plan.n_steps
    span = float(plan.sig_axis[-1] - plan.sig_axis[0])
    chunk = max(1, 2_000_000 // (n_sub * 4))
    for p0 in range(0, len(i_back), chunk):
        sb = plan.sig_axis[i_back[p0:p0 + chunk]]          # (P,) s_back
        sf = plan.sig_axis[i_front[p0:p0 + chunk]]         # (P,) s_front
        ds = sb - sf
        qq = np.broadcast_to(q, ds.shape + q.shape)
        if len(ctrl):
            with np.errstate(divide="ignore", invalid="ignore"):
                qc = np.clip((ctrl - sf[..., None]) / ds[..., None], 0.0, 1.0)
            qc = np.where(np.isfinite(qc), qc, 0.0)
            qq = np.sort(np.concatenate([qq, qc], axis=-1), axis=-1)
        sig = sf[..., None] + ds[..., None] * qq           # (P, n_sub+1)
        sig[..., 0] = sf
        sig[..., -1] = sb
        dF = np.diff(tf.antiderivative(sig), axis=-2)      # (P, n_sub, 4)
        flat = np.abs(ds) <= 1e-9 * np.maximum(np.maximum(np.abs(sb), np.abs(sf)), span)
        with np.errstate(divide="ignore", invalid="ignore"):
            per_u = dF / np.where(flat, 1.0, ds)[..., None, None]
        if flat.any():
            c, t = tf.evaluate(0.5 * (sig[..., 1:] + sig[..., :-1])[flat])
            dq = np.diff(qq, axis=-1)[flat]
            per_u[flat] = np.concatenate([c * t[..., None], t[..., None]], axis=-1) * dq[..., None]
        d1 = np.maximum(per_u[..., 3], 0.0)                # optical depth per unit length
        with np.errstate(divide="ignore", invalid="ignore"):
            ca = np.where(d1[..., None] > 0, per_u[..., :3] / d1[..., None], 0.0)
        ca = np.clip(ca, 0.0, 1.0)
        n = len(sb)
        depth[p0:p0 + n] = np.cumsum(d1, axis=-1)
        cavg[:, p0:p0 + n] = np.moveaxis(ca, -1, 0)
    return depth, cavg


def build_table(tf, plan: TablePlan, known=None):
    """Every texel of ``plan`` (:func:`preintegrate`): a :class:`PreintegrationTable`.
    ``known``: ``(ids, depth, cavg)``, pairs (id ``i_back * res_s + i_front``,
    ascending) whose :func:`pair_substeps` were already computed."""
    res_s, res_l = plan.res_s, plan.res_l
    rgba = np.empty((res_l, res_s, res_s, 4), dtype=np.float32)
    rows = max(1, 2_000_000 // (res_s * plan.n_sub * 4))
    for b0 in range(0, res_s, rows):
        nb = min(rows, res_s - b0)
        ids = np.arange(b0 * res_s, (b0 + nb) * res_s)
        depth = np.empty((len(ids), plan.n_sub), np.float32)
        cavg = np.empty((3, len(ids), plan.n_sub), np.float32)
        todo = np.ones(len(ids), bool)
        if known is not None and len(known[0]):
            at = np.minimum(np.searchsorted(known[0], ids), len(known[0]) - 1)
            have = known[0][at] == ids
            depth[have], cavg[:, have] = known[1][at[have]], known[2][:, at[have]]
            todo = ~have
        if todo.any():
            depth[todo], cavg[:, todo] = pair_substeps(tf, plan, ids[todo] // res_s,
                                                       ids[todo] % res_s)
        _fill_layers(rgba[:, b0:b0 + nb].reshape(res_l, nb * res_s, 4), depth, cavg, plan.lengths)
    return PreintegrationTable(rgba, plan.s_range, plan.length_axis, plan.min_length,
                               plan.max_length, plan.scale, axis=plan.axis, knots=plan.knots,
                               clip=plan.clip)


def fill_texels(depth, cavg, lengths):
    """The texels of single (pair, layer) entries: ``depth`` (T, n_sub) and
    ``cavg`` (3, T, n_sub) float32 (:func:`pair_substeps` rows), ``lengths``
    (T,) float64; (T, 4) float32, by :func:`_fill_layers`' arithmetic."""
    trans = depth * (-np.asarray(lengths, np.float64)).astype(np.float32)[:, None]
    np.exp(trans, out=trans)
    wgt = np.empty_like(trans)
    np.subtract(np.float32(1.0), trans[:, 0], out=wgt[:, 0])
    np.subtract(trans[:, :-1], trans[:, 1:], out=wgt[:, 1:])
    out = np.empty((len(depth), 4), np.float32)
    out[:, :3] = np.einsum("ij,cij->ic", wgt, cavg)
    np.subtract(np.float32(1.0), trans[:, -1], out=out[:, 3])
    return out


def _fill_layers(out, depth32, cavg32, lengths):
    """Composite the sub-steps of every (s_front, s_back) pair for each length.

    out : (res_l, N, 4) float32 view, written; depth32 : (N, n_sub) float32,
    optical depth per unit length at the end of each sub-step (cumulative);
    cavg32 : (3, N, n_sub) float32, each sub-step's mean colour; lengths :
    (res_l,) float64.  Sub-step n emits cavg[:, n] with weight T(before n) -
    T(after n).  The per-layer arithmetic (one exponential per sub-step, the
    weights, their sum) is in float32, the table's own type: about 4x faster
    than float64, within about 1e-6 of it (1/4000 of 1/255), far below the
    table's interpolation errors.  The layers are independent: they are
    shared out over threads (:func:`tetsprite.sorter.workers.threads`; numpy
    releases the GIL in these loops), each filling every ``workers``-th
    layer: the same bytes whatever their number.
    """
    def layers(ls):
        trans = np.empty_like(depth32)
        wgt = np.empty_like(depth32)
        for l0 in ls:
            np.multiply(depth32, np.float32(-lengths[l0]), out=trans)
            np.exp(trans, out=trans)
            np.subtract(np.float32(1.0), trans[:, 0], out=wgt[:, 0])
            np.subtract(trans[:, :-1], trans[:, 1:], out=wgt[:, 1:])
            dst = out[l0]
            dst[:, :3] = np.einsum("ij,cij->ic", wgt, cavg32)
            np.subtract(np.float32(1.0), trans[:, -1], out=dst[:, 3])

    n = len(lengths)
    workers = 1 if depth32.size < 1 << 16 else min(threads(), n)
    map_blocks(lambda k: layers(range(k, n, workers)), range(workers), workers)


class PreintegrationTable:
    """A pre-integrated transfer function, laid out for a 3D texture.

    Attributes
    ----------
    rgba : (res_l, res_s, res_s, 4) float32, premultiplied, read-only
        ``rgba[l, b, f]`` is the segment of length ``lengths[l]`` whose TF
        coordinate goes linearly (in the field) from ``s_axis[f]`` at entry to
        ``s_axis[b]`` at exit.  C order, so it uploads as a 3D texture of size
        ``(res_s, res_s, res_l)`` with x = s_front, y = s_back, z = length.
    s_axis : (res_s,) float64, TF coordinate of each scalar texel
        (log10 of the field for a log scale): ``interp(arange(res_s),
        knot_i, knot_u)``, ``linspace(*s_range, res_s)`` on an even axis.
    knots : ((K,) float64 knot_u, (K,) float64 knot_i), the axis' knots
        (TF coordinates and their texel indices; K = 2 on an even axis).
    axis : "uniform" | "support" | "pieces" (module doc; "auto" resolved).
    clip : (lo, hi) float field values, or None: segments are clipped to this
        interval before the lookup (ends may be infinite).
    lengths : (res_l,) float64, segment length of each layer.
    s_range : (lo, hi) float; length_axis : "log" | "linear";
    min_length, max_length : float; scale : the TF's scale.

    Shader recipe (what :meth:`segment` and :meth:`lookup` emulate): the
    segment is clipped to ``clip`` (its field values are linear along it, so
    the entry, exit and length shrink in proportion); with ``u =
    coordinate(field)`` at entry and exit, ``x = (0.5 + interp(u_f, knot_u,
    knot_i)) / res_s`` (clamped at the ends; on an even axis ``clamp((u_f -
    lo) / (hi - lo), 0, 1) * (res_s - 1)`` inside), same for ``y`` with ``u_b``, ``z = (0.5 + a(L) *
    (res_l - 1)) / res_l`` with ``a(L) = clamp(log(L / min_length) /
    log(max_length / min_length), 0, 1)`` (log) or ``clamp(L / max_length, 0,
    1)`` (linear); ``rgba = texture(table, (x, y, z)) * k`` with linear
    filtering and clamp-to-edge, where on the log axis below min_length ``k =
    shorter_than_shortest(rgba.a, L / min_length)``
    (:func:`~.length_axis.shorter_than_shortest`: the fetched entry, of the
    shortest length, carried down with its mean extinction, so the opacity
    is exact there and L = 0 gives 0), and ``k = 1`` otherwise and on the
    linear axis (whose first layer is length 0).
    """

    def __init__(self, rgba, s_range, length_axis, min_length, max_length, scale="linear",
                 axis="uniform", knots=None, clip=None):
        self.rgba = readonly(np.ascontiguousarray(rgba, dtype=np.float32))
        self._set_axes(self.rgba.shape[0], self.rgba.shape[1], s_range, length_axis, min_length,
                       max_length, scale, axis, knots, clip)

    def _set_axes(self, res_l, res_s, s_range, length_axis, min_length, max_length, scale, axis,
                  knots, clip):
        self.res_l, self.res_s = int(res_l), int(res_s)
        self.s_range = (float(s_range[0]), float(s_range[1]))
        self.length_axis, self.scale = length_axis, scale
        self.min_length, self.max_length = float(min_length), float(max_length)
        self.axis = axis
        self.clip = None if clip is None else (float(clip[0]), float(clip[1]))
        if knots is None:
            knots = (np.array(self.s_range), np.array([0.0, res_s - 1.0]))
        self.knots = (readonly(np.asarray(knots[0], np.float64)),
                      readonly(np.asarray(knots[1], np.float64)))
        self.s_axis = readonly(np.interp(np.arange(res_s), self.knots[1], self.knots[0]))
        if length_axis == "log":
            r = self.max_length / self.min_length
            self.lengths = readonly(self.min_length * r ** (np.arange(res_l) / (res_l - 1)))
        else:
            self.lengths = readonly(self.max_length * np.arange(res_l) / (res_l - 1))

    @property
    def shape(self):
        """(res_l, res_s, res_s, 4), the shape of :attr:`rgba`."""
        return (self.res_l, self.res_s, self.res_s, 4)

    def _texels(self, iz, iy, ix):
        """Texels ``rgba[iz, iy, ix]`` ((...) int each): (..., 4) float32."""
        return self.rgba[iz, iy, ix]

    def texcoords(self, u_front, u_back, length):
        """Texture coordinates (..., 3) float64 (x, y, z) in [0, 1]; see the class doc."""
        res_l, res_s = self.res_l, self.res_s
        uf, ub, L = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (u_front, u_back, length)))
        ku, ki = self.knots
        x = (0.5 + np.interp(uf, ku, ki)) / res_s
        y = (0.5 + np.interp(ub, ku, ki)) / res_s
        if self.length_axis == "log":
            with np.errstate(divide="ignore"):
                a = np.log(np.maximum(L, 0) / self.min_length) / math.log(self.max_length / self.min_length)
        else:
            a = L / self.max_length
        z = (0.5 + np.clip(a, 0, 1) * (res_l - 1)) / res_l
        return np.stack([x, y, z], axis=-1)

    def length_scale(self, length, alpha):
        """k of the class doc for segments of ``length`` (...) whose fetched
        entry has opacity ``alpha`` (...): (...) float64."""
        L = np.asarray(length, dtype=np.float64)
        if self.length_axis != "log":
            return np.ones(np.broadcast_shapes(L.shape, np.shape(alpha)))
        return np.where(L < self.min_length,
                        shorter_than_shortest(alpha, L / self.min_length), 1.0)

    def lookup(self, u_front, u_back, length, texel_dtype=None):
        """Trilinear texture fetch, as a GPU with linear filtering, texel centres
        and clamp-to-edge would do it (in float64).

        u_front, u_back : (...) float, TF coordinates (``tf.coordinate(field)``)
        length : (...) float >= 0
        texel_dtype : None, or the dtype the texels are uploaded in
            (``np.float16`` for ``table_format="f2"``): each texel is rounded
            to it before the interpolation, as the GPU reads it
        Returns (..., 4) float64 premultiplied RGBA.
        """
        tc = self.texcoords(u_front, u_back, length)
        res = (self.res_s, self.res_s, self.res_l)                     # x, y, z sizes
        idx, frac = [], []
        for axis in range(3):
            p = tc[..., axis] * res[axis] - 0.5
            i0 = np.floor(p)
            frac.append((p - i0)[..., None])
            i0 = i0.astype(np.int64)
            idx.append((np.clip(i0, 0, res[axis] - 1), np.clip(i0 + 1, 0, res[axis] - 1)))
        out = 0.0
        for cz in (0, 1):
            wz = frac[2] if cz else 1 - frac[2]
            for cy in (0, 1):
                wy = frac[1] if cy else 1 - frac[1]
                for cx in (0, 1):
                    wx = frac[0] if cx else 1 - frac[0]
                    texel = self._texels(idx[2][cz], idx[1][cy], idx[0][cx])
                    if texel_dtype is not None:
                        texel = texel.astype(texel_dtype)
                    texel = texel.astype(np.float64)
                    out = out + wx * wy * wz * texel
        return out * self.length_scale(length, out[..., 3])[..., None]

    @property
    def warp_size(self):
        """Entries of the fragment stage's knot array: 0 on an even axis (a
        linear map), else the smallest power of two above the knot count."""
        if self.axis != "pieces":
            return 0
        return max(4, 1 << int(len(self.knots[0])).bit_length())

    def warp_uniform(self, offset=0.0):
        """(warp_size, 4) float32 knot array of the fragment stage: (u, x, dx/du,
        0) per knot, x the texture coordinate; padded with increasing u at
        the last x (so a search never leaves the axis).  ``u`` less
        ``offset`` (a linear scale's field offset, the scene's
        ``field_offset``), subtracted in float64."""
        n = self.warp_size
        ku, ki = self.knots
        res_s = self.res_s
        out = np.zeros((n, 4), dtype=np.float64)
        k = len(ku)
        out[:k, 0] = ku
        out[:k, 1] = (0.5 + ki) / res_s
        out[:k - 1, 2] = np.diff(out[:k, 1]) / np.diff(ku)
        pad = np.arange(1, n - k + 1)
        out[k:, 0] = ku[-1] + pad * (ku[-1] - ku[0] + 1.0)
        out[k:, 1] = out[k - 1, 1]
        out[:, 0] -= offset
        return out.astype(np.float32)

    def clip_segment(self, s_front, s_back, length):
        """The part of each segment inside :attr:`clip`, as the fragment stage
        takes it: ``(s_front, s_back, length)`` (...) float64 field values and
        lengths (length 0 where a segment misses the interval)."""
        sf, sb, L = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (s_front, s_back, length)))
        if self.clip is None:
            return sf, sb, L
        lo, hi = self.clip
        ds = sb - sf
        with np.errstate(divide="ignore", invalid="ignore"):
            fa = np.where(ds != 0, (lo - sf) / ds, np.where(sf >= lo, -np.inf, np.inf))
            fb = np.where(ds != 0, (hi - sf) / ds, np.where(sf <= hi, np.inf, -np.inf))
        f0 = np.clip(np.minimum(fa, fb), 0.0, 1.0)
        f1 = np.clip(np.maximum(fa, fb), 0.0, 1.0)
        f1 = np.maximum(f1, f0)
        return sf + ds * f0, sf + ds * f1, L * (f1 - f0)

    def segment(self, s_front, s_back, length, tf, texel_dtype=None):
        """What the fragment stage computes for segments with field values
        ``s_front``, ``s_back`` (...) and lengths ``length`` (...) of the
        table's transfer function ``tf``: clip, then :meth:`lookup` (with its
        ``texel_dtype``); (..., 4) float64."""
        sf, sb, L = self.clip_segment(s_front, s_back, length)
        return self.lookup(tf.coordinate(sf), tf.coordinate(sb), L, texel_dtype)

    def __repr__(self):
        res_l, res_s = self.res_l, self.res_s
        return (f"{type(self).__name__}({res_s}x{res_s}x{res_l}, {self.axis} axis, s_range={self.s_range}, "
                f"length_axis={self.length_axis!r}, lengths {self.min_length:.3g}..{self.max_length:.3g})")
