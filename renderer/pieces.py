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
* a piece whose extinction is 0 at both ends is skipped (it is 0 on all of
  it); on a log scale a piece inside the control points is cut further, at
  geometrically spaced field values, so that the field changes by at most a
  factor 2 per sub-piece (at most :data:`MAX_GEOMETRIC` sub-pieces: beyond
  2**64 the factor grows);
* each (sub-)piece is cut evenly into ``ceil(D / DEPTH_STEP)`` parts, ``D``
  its optical depth in closed form (linear scale: ``tau`` is linear in the
  ray parameter; log scale: ``int log(1 + r x) dx`` in closed form), at most
  :data:`MAX_SPLIT`; the transparency is carried in closed form and the
  colour integral ``int c tau T dt`` taken by :data:`GAUSS_POINTS`-point
  Gauss-Legendre quadrature per part; parts are composited front to back;
* once the segment's optical depth reaches :data:`DEPTH_CUT` the rest of it
  is dropped (the piece that crosses it is cut there, by bisection on its
  closed-form depth): what lies behind adds less than ``exp(-DEPTH_CUT)``
  (1.1e-7) of full intensity, and the segment's opacity is then
  ``1 - exp(-DEPTH_CUT)``.

Error bound: ``DEPTH_CUT / DEPTH_STEP <= MAX_SPLIT``, so every part has an
optical depth of at most :data:`DEPTH_STEP` (0.5).  Over a part of depth
0.5 with colour and extinction linear along it, the 3-point rule is off by
at most 7.3e-5 of full intensity (measured over colour and extinction ramps
up and down); the parts of one segment, each dimmed by those in front
(``sum exp(-0.5 j) < 2.6``), add at most 1.9e-4 (0.05/255) per segment,
plus float32 rounding.  The loops are bounded: at most ``capacity + 1``
pieces, :data:`MAX_GEOMETRIC` geometric and :data:`MAX_SPLIT` even cuts each.

The control points travel as three uniform arrays of ``capacity + 1``
``vec4`` (one per extended interval): ``u_ps`` = (lower bound, upper bound in
field units, TF coordinate of the values, 0), ``u_pv`` = (r, g, b, tau) there,
``u_pm`` = their slopes per unit of the TF coordinate.  ``capacity`` is a
power of two from 8 to :data:`MAX_POINTS` (one program per capacity); a
function with more control points is refused
(:class:`TooManyControlPointsError`).
"""

import numpy as np

from ..errors import TetspriteError

__all__ = ["INTEGRATIONS", "MAX_POINTS", "TooManyControlPointsError", "capacity", "defines",
           "uniform_arrays"]

#: Renderer(integration=...): the table or these pieces, chosen per scene
#: (:mod:`.integration_choice`); the pre-integration table; these pieces.
INTEGRATIONS = ("auto", "table", "pieces")
#: The most control points a transfer function may have here (3 * 65 vec4
#: uniforms = 780 components, within GL 3.3's minimum of 1024 per stage).
MAX_POINTS = 64
#: Smallest array capacity (fewer programs: 8, 16, 32, 64).
MIN_CAPACITY = 8
#: Largest optical depth of one quadrature part.
DEPTH_STEP = 0.5
#: Optical depth after which the rest of a segment is dropped.
DEPTH_CUT = 16.0
#: Most even parts per (sub-)piece: DEPTH_CUT / DEPTH_STEP.
MAX_SPLIT = 32
#: Most geometric sub-pieces of one log-scale piece (a factor 2 each).
MAX_GEOMETRIC = 64
#: Gauss-Legendre points per part.
GAUSS_POINTS = 3
#: Bisection steps that cut the piece crossing DEPTH_CUT.
BISECTION_STEPS = 24

assert DEPTH_CUT / DEPTH_STEP <= MAX_SPLIT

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


def defines(cap: int) -> dict:
    """The ``#define`` lines of a pieces program of capacity ``cap``."""
    return {"SEGMENT_PIECES": int(cap), "PIECES_DEPTH_STEP": repr(float(DEPTH_STEP)),
            "PIECES_DEPTH_CUT": repr(float(DEPTH_CUT)), "PIECES_MAX_SPLIT": MAX_SPLIT,
            "PIECES_MAX_GEOMETRIC": MAX_GEOMETRIC, "PIECES_BISECTION": BISECTION_STEPS}


def uniform_arrays(tf, cap: int):
    """``(u_ps, u_pv, u_pm)``: three ``(cap + 1, 4) float32`` arrays, one row
    per extended interval of ``tf`` (rows past ``k`` repeat the last one,
    with bounds at +1e30), see the module docstring.  Slopes are computed in
    float64."""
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
    lower = np.concatenate([[-_BIG], s, np.full(cap - k, _BIG)])              # (cap + 1,)
    upper = np.concatenate([s, np.full(cap + 1 - k, _BIG)])
    ps[:, 0], ps[:, 1] = lower, upper
    ps[0, 2], ps[1:k, 2], ps[k:, 2] = w[0], w[:-1], w[-1]
    pv[0], pv[1:k], pv[k:] = v[0], v[:-1], v[-1]
    pm[1:k] = slope
    return tuple(np.ascontiguousarray(a, dtype=np.float32) for a in (ps, pv, pm))
