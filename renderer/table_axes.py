"""The scalar axis of a pre-integration table: which texels it has.

``"auto"`` (the renderer's default) keeps an even axis over the transfer
function's support where linear interpolation between its texels stays
within :data:`AUTO_SMEAR` of the function (:func:`table_smearing`), trying
up to twice the texels asked for (:func:`auto_resolution`), and puts a texel
on every control point (:func:`piece_knots`) only where that still smears;
:func:`auto_min_length` is the shortest length of a log length axis.  The
axes themselves are described in :mod:`tetsprite.renderer.preintegration`,
which builds the tables.
"""

import math

import numpy as np

__all__ = ["AXES", "AUTO_SMEAR", "LINEAR_DEPTH", "MAX_KNOTS", "PER_PIECE", "piece_knots",
           "auto_axis", "auto_resolution", "auto_min_length", "support_range", "table_smearing"]

#: Scalar axes of a table (see the module doc).
AXES = ("auto", "uniform", "support", "pieces")
#: "auto": the largest departure of an even support axis from the transfer
#: function (a fraction of its largest extinction) that keeps the even axis.
AUTO_SMEAR = 2.0 / 255.0
#: "auto" on a log length axis: the optical depth (at tau_max) of the
#: shortest tabulated length, below which lookups carry the shortest entry
#: down with its mean extinction (the opacity exact, the colour's weighting
#: along the segment that of the shortest entry: off by about LINEAR_DEPTH / 2
#: of it; :func:`~.length_axis.shorter_than_shortest`).
LINEAR_DEPTH = 0.02
#: Most knots of a ``"pieces"`` axis (the fragment stage's search array; a
#: function with more pieces falls back to an even axis).
MAX_KNOTS = 64
#: Texel intervals each linear piece gets at least (when the axis has them).
PER_PIECE = 4


def piece_knots(tf, s_range, res_s, per_piece=PER_PIECE):
    """Knots of a ``"pieces"`` axis of ``res_s`` texels over ``s_range``.

    The control points' TF coordinates inside ``s_range`` and its two ends
    are the knots; piece ``i`` gets ``n_i`` texel intervals: ``min(per_piece,
    (res_s - 1) // pieces)`` each, the rest shared by width (largest
    remainder).  Returns ``(knot_u, knot_i)``, (K,) float64 TF coordinates and
    (K,) float64 texel indices (integers, 0 .. res_s - 1), or None when the
    function has more pieces than the axis has intervals (or than
    :data:`MAX_KNOTS` - 1), or knots that float32 cannot tell apart.
    """
    lo, hi = (float(v) for v in s_range)
    w = tf.coordinate(tf.s)
    u = np.concatenate([[lo], w[(w > lo) & (w < hi)], [hi]])
    widths = np.diff(u)
    pieces, n_int = len(widths), int(res_s) - 1
    if pieces > n_int or len(u) > MAX_KNOTS - 1:
        return None
    if not (np.diff(u.astype(np.float32)) > 0).all():
        return None
    m = min(int(per_piece), n_int // pieces)
    share = widths / widths.sum() * (n_int - m * pieces)
    n = m + np.floor(share).astype(np.int64)
    left = n_int - int(n.sum())
    if left > 0:
        n[np.argsort(np.floor(share) - share, kind="stable")[:left]] += 1
    return u, np.concatenate([[0], np.cumsum(n)]).astype(np.float64)


def auto_axis(tf, s_range, res_s) -> str:
    """The scalar axis ``"auto"`` takes for ``tf`` on a table of ``res_s``
    texels over the TF-coordinate range ``s_range``: ``"pieces"`` where
    linear interpolation between ``res_s`` even texels over the support
    departs from the function by more than :data:`AUTO_SMEAR` of its largest
    extinction (:func:`table_smearing`) and the knots fit the axis, else
    ``"support"`` (module doc)."""
    (lo, hi), clip = support_range(tf, s_range)
    if clip is None:
        return "support"
    dev, _ = table_smearing(tf, (lo, hi), int(res_s))
    if dev > AUTO_SMEAR and piece_knots(tf, (lo, hi), int(res_s)) is not None:
        return "pieces"
    return "support"


def auto_resolution(tf, s_range, res_s, max_res=None) -> tuple:
    """The scalar axis and resolution a renderer's ``table_axis="auto"`` takes
    for ``tf`` over the TF-coordinate range ``s_range`` when ``res_s`` texels
    are asked for: ``("support", n)`` with the smallest ``n`` of ``res_s,
    res_s + res_s // 4, ..., 2 * res_s`` (at most ``max_res``) at which an even
    axis over the support smears the function by at most :data:`AUTO_SMEAR`
    (:func:`table_smearing`), else :func:`auto_axis` at ``res_s`` (knots,
    ``"pieces"``, where they fit).  An even axis is looked up with one
    multiply-add per fragment end, the knots with a binary search: a finer
    even table costs build time and memory once, not draw time."""
    res_s = int(res_s)
    top = 2 * res_s if max_res is None else max(res_s, min(2 * res_s, int(max_res)))
    (lo, hi), clip = support_range(tf, s_range)
    if clip is None:
        return "support", res_s
    step = max(1, res_s // 4)
    for n in range(res_s, top + 1, step):
        if table_smearing(tf, (lo, hi), n)[0] <= AUTO_SMEAR:
            return "support", n
    return auto_axis(tf, s_range, res_s), res_s


def auto_min_length(tf, max_length) -> float:
    """The shortest length of a log length axis under ``"auto"``: where the
    optical depth at ``tf.tau_max`` is :data:`LINEAR_DEPTH`, within
    ``[max_length / 1000, max_length / 100]``.  Where ``tau_max *
    max_length`` is small the whole table is nearly linear in the length,
    and a shorter range spaces the layers finer (the error of their
    interpolation falls with the square of the spacing); where it is large
    the part below the shortest length, where a segment's colour is weighted
    along it as the shortest entry's is, must stay short."""
    max_length = float(max_length)
    tau = float(tf.tau_max)
    want = LINEAR_DEPTH / tau if tau > 0 else math.inf
    return float(min(max(want, max_length / 1000), max_length / 100))


def support_range(tf, s_range):
    """``s_range`` narrowed to the TF coordinates of ``tf.support()`` and the
    field interval segments are clipped to: ``((lo, hi), (clip_lo, clip_hi))``
    (clip ends infinite where the support is open), or ``(s_range, None)``."""
    sup = tf.support()
    if sup is None:
        return s_range, None
    lo, hi = s_range
    cl = -math.inf if not np.isfinite(sup[0]) else float(tf.coordinate(sup[0]))
    ch = math.inf if not np.isfinite(sup[1]) else float(tf.coordinate(sup[1]))
    nlo, nhi = max(lo, cl), min(hi, ch)
    if not nlo < nhi:
        return s_range, None
    return (nlo, nhi), sup


def table_smearing(tf, s_range, res_s, axis_knots=None):
    """How much a table of ``res_s`` texels over the TF-axis range ``s_range``
    smears ``tf``: sampled at the texels and interpolated linearly (what the
    texture does), the largest departure of the extinction or the emission
    from the transfer function, as a fraction of its largest extinction;
    and the smallest power-of-two resolution (up to 4096) that brings it to
    10 % or less.  ``axis_knots``: those of a non-uniform axis
    (:attr:`PreintegrationTable.knots`; default: an even axis).  Returns
    ``(deviation, resolution)``."""
    lo, hi = s_range
    knots = tf.coordinate(tf.s)
    knots = knots[(knots > lo) & (knots < hi)]
    inv = (lambda u: 10.0 ** u) if tf.scale == "log" else (lambda u: u)

    def em(u):
        rgb, tau = tf.evaluate(inv(u))
        return np.column_stack([rgb * tau[:, None], tau])

    def deviation(res, oversample):
        if axis_knots is not None and res == res_s:
            u_tex = np.interp(np.arange(res), axis_knots[1], axis_knots[0])
        else:
            u_tex = np.linspace(lo, hi, res)
        u_fine = np.union1d(np.linspace(lo, hi, oversample * (res - 1) + 1), knots)
        exact, coarse = em(u_fine), em(u_tex)
        interp = np.column_stack([np.interp(u_fine, u_tex, coarse[:, k]) for k in range(4)])
        return float(np.abs(interp - exact).max()), float(exact[:, 3].max())

    dev, top = deviation(res_s, 16)
    scale = max(top, 1e-300)
    need = res_s
    if dev / scale > 0.1:
        while need < 4096:
            need *= 2
            if deviation(need, 4)[0] / scale <= 0.1:
                break
    return dev / scale, need
