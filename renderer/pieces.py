"""Per-fragment integration of the piecewise-linear transfer function: the
host side of ``Renderer(integration="pieces")`` (no OpenGL here).

Instead of looking a segment up in the pre-integration table, the fragment
stage (``shaders/tet.glsl``, ``SEGMENT_PIECES``) integrates the linear pieces
of the transfer function the segment crosses, as CONTRACT.md defines the
integral (the vertex stage finds, once per cell, the pieces its four field
values span, so a fragment starts its walk there without a search):

* the segment ``[s_front, s_back]`` (the field is linear along the ray) is
  cut at the control points it crosses, in field units; each piece lies in
  one *extended interval* ``e`` of the function (0 below ``s[0]``, ``1 ..
  k-1`` between control points, ``k`` above ``s[-1]``: constant outside, as
  CONTRACT.md holds the end values), where colour and extinction are linear
  in the TF coordinate (the field, or ``log10`` of it on a log scale);
* a piece whose extinction is 0 on its whole interval is skipped; on a log
  scale a piece inside the control points is cut further, at geometrically
  spaced field values, so that the field changes by at most a factor 2 per
  sub-piece (at most :data:`MAX_GEOMETRIC` sub-pieces: beyond 2**64 the
  factor grows);
* each (sub-)piece's optical depth ``d`` is in closed form (linear scale:
  ``tau`` is linear in the ray parameter; log scale: ``int log(1 + r x) dx``
  in closed form), and so is its transparency ``exp(-d)``;
* its colour is integrated by parts: with ``D(f)`` the depth from the piece's
  start to the fraction ``f`` of it and ``c(f)`` the colour there,
  ``int c tau T = T0 (c(1) (1 - exp(-d)) - int_0^1 c'(f) (1 - exp(-D(f))) df)``,
  ``T0`` the transparency in front.  The last integral is 0 where the colour
  is constant, ``c' (1 - (1 - exp(-d)) / d)`` where ``tau`` is constant and
  the colour linear (both on a linear scale), and otherwise taken by
  :data:`GAUSS_POINTS`-point Gauss-Legendre over ``n`` even parts, ``n =
  ceil(tau_max L / DEPTH_STEP)`` over the range integrated (``tau`` is
  monotone on a piece: ``tau_max`` is the larger of its values at the ends
  of that range, and ``tau_max L / n`` bounds every part's depth; at least
  2 where the colour is curved, at most :data:`MAX_SPLIT`).  Where
  no piece of the function needs the quadrature (:func:`needs_quadrature`)
  the program is built without it: llvmpipe pays for code in every piece
  whether it runs or not;
* once the segment's optical depth reaches :data:`DEPTH_CUT` the rest of it
  is dropped: what lies behind adds less than ``exp(-DEPTH_CUT)`` (1.1e-7) of
  full intensity.  The piece that crosses the cut keeps its exact depth and
  boundary terms; its quadrature stops where the depth reaches the cut (a
  root of the quadratic depth on a linear scale, bisection on a log scale),
  the rest of the integral being ``c(1) - c(cut)`` to ``exp(-DEPTH_CUT)``.

Error bound: only the quadrature errs (besides float32 rounding), and in
proportion to the colour change ``|dc|`` of its piece.  Over a part of
optical depth at most ``DEPTH_STEP`` (1.0), with colour and extinction
ramps up and down, the 3-point rule on ``1 - exp(-D)`` is off by at most
8.9e-5 of the part's colour change; the parts of a piece share its ``dc``,
so a piece is off by at most 8.9e-5 ``|dc|`` (0.023/255 for a full swing;
on a log scale the slope of ``log10`` halves along a factor-2 sub-piece,
hence at least two parts there).  Measured with the numpy twin
(:mod:`.pieces_twin`) against the exact integrator, over lengths 0.01 to
200 and every direction of the ramps, the worst full swing was off by 1.0e-5
(linear scale) and 1.9e-5 (log scale): 0.005/255.  The loops are bounded:
at most ``capacity + 1`` pieces, :data:`MAX_GEOMETRIC` geometric sub-pieces
and :data:`MAX_SPLIT` parts each.  The clamp does not cut the parts short:
over the quadrature's range the depth is at most ``DEPTH_CUT``, and ``tau_max
L`` at most 2 times it for a linear ramp from 0 and 1 / (1 / ln 2 - 1) =
2.26 times it for a ramp in ``log10`` from 0 over a factor 2 (beyond
``2**MAX_GEOMETRIC`` per interval the factor, and so the parts, grow).

The control points travel as three uniform arrays of ``capacity + 1``
``vec4`` (one per extended interval): ``u_ps`` = (lower bound, upper bound in
field units, TF coordinate of the values, largest ``tau`` on the interval),
``u_pv`` = (r, g, b, tau) there,
``u_pm`` = their slopes per unit of the TF coordinate.  ``capacity`` is a
power of two from 8 to :data:`MAX_POINTS` (one program per capacity); a
function with more control points is refused
(:class:`TooManyControlPointsError`).
"""

import numpy as np

from ..errors import TetspriteError
from .buffers import check_field_offset

__all__ = ["INTEGRATIONS", "MAX_POINTS", "TooManyControlPointsError", "capacity", "defines",
           "needs_quadrature", "uniform_arrays"]

#: Renderer(integration=...): the table or these pieces, chosen per scene
#: (:mod:`.integration_choice`); the pre-integration table; these pieces.
INTEGRATIONS = ("auto", "table", "pieces")
#: The most control points a transfer function may have here (3 * 65 vec4
#: uniforms = 780 components, within GL 3.3's minimum of 1024 per stage).
MAX_POINTS = 64
#: Smallest array capacity (fewer programs: 8, 16, 32, 64).
MIN_CAPACITY = 8
#: Largest optical depth of one quadrature part (tau_max times its length).
DEPTH_STEP = 1.0
#: Optical depth after which the rest of a segment is dropped.
DEPTH_CUT = 16.0
#: Most even parts per (sub-)piece: at least 2.27 DEPTH_CUT / DEPTH_STEP (36.3).
MAX_SPLIT = 40
#: Most geometric sub-pieces of one log-scale piece (a factor 2 each).
MAX_GEOMETRIC = 64
#: Gauss-Legendre points per part.
GAUSS_POINTS = 3
#: Bisection steps that find where the depth crosses DEPTH_CUT (log scale).
BISECTION_STEPS = 24

assert 2.27 * DEPTH_CUT / DEPTH_STEP <= MAX_SPLIT

_BIG = 1e30


class TooManyControlPointsError(TetspriteError, ValueError):
    """A transfer function has more control points than the per-fragment
    integration's uniform arrays hold."""


def capacity(tf) -> int:
    """Array capacity (a power of two, 8 .. MAX_POINTS) for ``tf``'s control
    points; raises :class:`TooManyControlPointsError` when it has more than
    :data:`MAX_POINTS`."""
    k = len(tf.s)
    if k > MAX_POINTS:
        raise TooManyControlPointsError(
            f"the transfer function has {k} control points, more than the {MAX_POINTS} that "
            "Renderer(integration='pieces') holds in its fragment stage; resample it to at "
            f"most {MAX_POINTS} points or use integration='table'")
    cap = MIN_CAPACITY
    while cap < k:
        cap *= 2
    return cap


def defines(cap: int, quadrature: bool = True) -> dict:
    """The ``#define`` lines of a pieces program of capacity ``cap``, with or
    without the quadrature (:func:`needs_quadrature`)."""
    return {"SEGMENT_PIECES": int(cap), "PIECES_QUADRATURE": int(bool(quadrature)),
            "PIECES_DEPTH_STEP": repr(float(DEPTH_STEP)),
            "PIECES_DEPTH_CUT": repr(float(DEPTH_CUT)), "PIECES_MAX_SPLIT": MAX_SPLIT,
            "PIECES_MAX_GEOMETRIC": MAX_GEOMETRIC, "PIECES_BISECTION": BISECTION_STEPS}


def uniform_arrays(tf, cap: int, dtype=np.float32, offset=0.0):
    """``(u_ps, u_pv, u_pm)``: three ``(cap + 1, 4)`` arrays of ``dtype``
    (float32, what the shader reads), one row per extended interval of ``tf``
    (rows past ``k`` repeat the last one, with bounds at +1e30), see the
    module docstring.  Slopes are computed in float64.  The bounds (and on
    a linear scale the TF coordinates) are less ``offset``, the scene's
    ``field_offset``, subtracted in float64 before the rounding."""
    check_field_offset(tf.scale, offset)
    s = np.asarray(tf.s, np.float64)
    k = len(s)
    if k > cap:
        raise TooManyControlPointsError(f"{k} control points do not fit arrays of {cap}")
    w = tf.coordinate(s)
    v = np.concatenate([np.asarray(tf.rgb, np.float64),
                        np.asarray(tf.tau, np.float64)[:, None]], axis=1)       # (k, 4)
    slope = np.diff(v, axis=0) / np.diff(w)[:, None]                          # (k-1, 4)
    ps = np.zeros((cap + 1, 4))
    pv = np.zeros((cap + 1, 4))
    pm = np.zeros((cap + 1, 4))
    if offset:
        s, w = s - offset, w - offset           # linear: the coordinate is the field
    lower = np.concatenate([[-_BIG], s, np.full(cap - k, _BIG)])              # (cap + 1,)
    upper = np.concatenate([s, np.full(cap + 1 - k, _BIG)])
    ps[:, 0], ps[:, 1] = lower, upper
    tau = v[:, 3]
    ps[0, 3], ps[1:k, 3], ps[k:, 3] = tau[0], np.maximum(tau[:-1], tau[1:]), tau[-1]
    ps[0, 2], ps[1:k, 2], ps[k:, 2] = w[0], w[:-1], w[-1]
    pv[0], pv[1:k], pv[k:] = v[0], v[:-1], v[-1]
    pm[1:k] = slope
    return tuple(np.ascontiguousarray(a, dtype=dtype) for a in (ps, pv, pm))


def needs_quadrature(tf) -> bool:
    """Whether some piece of ``tf`` with extinction has a colour the closed
    forms do not cover: a colour slope together with a slope of ``tau`` (on a
    log scale, any colour slope: the colour is then curved along the ray).
    Without one, the program is built without the quadrature, which llvmpipe
    pays for in every piece whether it runs or not.  Decided on the float32
    arrays the shader reads."""
    ps, _, pm = uniform_arrays(tf, capacity(tf))
    needs = (pm[:, :3] != 0).any(axis=1) & (ps[:, 3] > 0)
    if tf.scale != "log":
        needs &= pm[:, 3] != 0
    return bool(needs.any())
