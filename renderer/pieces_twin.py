"""The numpy twin of the per-fragment integration (``shaders/tet.glsl``,
``SEGMENT_PIECES``; the method in :mod:`.pieces`): the same walk over the
transfer function's pieces, the same closed forms, parts, Gauss points and
cut, step for step, in float64 on the float32 arrays the shader reads
(or float64 ones).

It is the oracle the tests hold the shader's method to: against the exact
:class:`~tetsprite.renderer.segments.SegmentIntegrator` it shows the error
the method itself makes (the bound in :mod:`.pieces`), without float32 or
rasterisation in the way.  One segment at a time, in Python: for tests, not
for images.
"""

import math

import numpy as np

from . import pieces

__all__ = ["integrate", "one_minus_exp", "mean_one_minus_exp"]

_GL_X = (0.11270166537925831, 0.5, 0.88729833462074169)
_GL_W = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
_LOG10_E = 0.43429448190325182


def one_minus_exp(x):
    """``1 - exp(-x)``, x >= 0, as the shader computes it (in the type of
    ``x``: a numpy float32 scalar mirrors the shader's arithmetic)."""
    if x < 0.01:
        return x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)))
    return 1.0 - np.exp(-x)


def mean_one_minus_exp(x, om):
    """``1 - (1 - exp(-x)) / x`` given ``om = one_minus_exp(x)``, as the shader."""
    if x < 0.1:
        return x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)))
    return 1.0 - om / x


def _h_log(x):
    # the shader's h_log: seven terms of the series near 0 (five measured up
    # to 1.2e-7 off in an opacity on a log scale)
    if abs(x) < 0.1:
        return x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 12.0 - x * (0.05 - x * (
            1.0 / 30.0 - x * (1.0 / 42.0 - x / 56.0))))))
    return (1.0 + x) * math.log(1.0 + x) / x - 1.0


class _Arrays:
    def __init__(self, tf, dtype, offset=0.0):
        cap = pieces.capacity(tf)
        self.ps, self.pv, self.pm = (a.astype(np.float64)
                                     for a in pieces.uniform_arrays(tf, cap, dtype=dtype,
                                                                    offset=offset))
        self.cap = cap
        self.log = tf.scale == "log"

    def tf_at(self, e, x):
        ps, pv, pm = self.ps[e], self.pv[e], self.pm[e]
        x = min(max(x, ps[0]), ps[1])
        if self.log:
            u = ps[2] if not pm.any() else math.log10(x)
        else:
            u = x
        return np.maximum(pv + (u - ps[2]) * pm, 0.0)


def _depth_to(f, ta, tb, r, mt, dt):
    if mt != 0.0:
        return max(dt * f * (ta + mt * _LOG10_E * _h_log(r * f)), 0.0)
    return max(dt * f * (ta + 0.5 * (tb - ta) * f), 0.0)


def _add_piece(t, acc, e, a, b, dt, quadrature):
    """One piece [a, b] in interval e, ray length dt; acc = [r, g, b, depth,
    transparency]; False once the depth reached the cut."""
    if not dt > 0.0 or t.ps[e, 3] <= 0.0:
        return True
    va, vb = t.tf_at(e, a), t.tf_at(e, b)
    mt, ng, curved, ratio = 0.0, 1, False, 1.0
    if t.log:
        mt = t.pm[e, 3]
        curved = bool(t.pm[e].any())
        ratio = b / a if curved else 1.0
        if curved:
            ng = min(max(int(math.ceil(abs(math.log2(ratio)))), 1), pieces.MAX_GEOMETRIC)
    for i in range(ng):
        a_i, b_i, dt_i, v0, v1 = a, b, dt, va, vb
        if ng > 1:
            if i > 0:
                a_i = a * ratio ** (i / ng)
            if i + 1 < ng:
                b_i = a * ratio ** ((i + 1) / ng)
            dt_i = dt * (b_i - a_i) / (b - a)
            v0, v1 = t.tf_at(e, a_i), t.tf_at(e, b_i)
        r = (b_i - a_i) / a_i if mt != 0.0 else 0.0
        d = _depth_to(1.0, v0[3], v1[3], r, mt, dt_i)
        om = one_minus_exp(d)
        col = v1[:3] * om
        dc = v1[:3] - v0[:3]
        if dc.any():
            if not curved and t.pm[e, 3] == 0.0:
                col = col - dc * mean_one_minus_exp(d, om)
            elif quadrature:
                fe, tmax = 1.0, max(v0[3], v1[3])
                if acc[3] + d > pieces.DEPTH_CUT:
                    target = pieces.DEPTH_CUT - acc[3]
                    if t.log:
                        lo, hi = 0.0, 1.0
                        for _ in range(pieces.BISECTION_STEPS):
                            mid = 0.5 * (lo + hi)
                            if _depth_to(mid, v0[3], v1[3], r, mt, dt_i) < target:
                                lo = mid
                            else:
                                hi = mid
                        fe = hi
                    else:
                        k = target / dt_i
                        disc = max(v0[3] * v0[3] + 2.0 * (v1[3] - v0[3]) * k, 0.0)
                        fe = min(max(2.0 * k / (v0[3] + math.sqrt(disc)), 0.0), 1.0)
                    if t.log:
                        vf = t.tf_at(e, a_i + (b_i - a_i) * fe)
                        col = col - (v1[:3] - vf[:3])
                        tmax = max(v0[3], vf[3])
                    else:
                        col = col - dc * (1.0 - fe)
                        tmax = max(v0[3], v0[3] + (v1[3] - v0[3]) * fe)
                n = math.ceil(tmax * dt_i * fe / pieces.DEPTH_STEP)
                n = int(min(max(n, 2 if curved else 1), pieces.MAX_SPLIT))
                h = fe / n
                total = np.zeros(3)
                for j in range(n):
                    for x, w in zip(_GL_X, _GL_W):
                        f = h * (j + x)
                        slope = dc
                        if curved:
                            slope = t.pm[e, :3] * ((b_i - a_i) * _LOG10_E / (a_i + (b_i - a_i) * f))
                        total += w * slope * one_minus_exp(_depth_to(f, v0[3], v1[3], r, mt, dt_i))
                col = col - h * total
        acc[:3] += acc[4] * col
        acc[4] *= 1.0 - om
        acc[3] += d
        if acc[3] >= pieces.DEPTH_CUT:
            return False
    return True


def integrate(tf, s_front, s_back, length, quadrature=True, dtype=np.float32, offset=0.0):
    """Premultiplied ``(r, g, b, alpha)`` of segments as the shader integrates
    them.

    s_front, s_back : (N,) field values at entry and exit (linear between).
    length : (N,) ray lengths through the cell, >= 0.
    quadrature : False mirrors a program built without it
        (:func:`.pieces.needs_quadrature` false: the branch is never taken).
    dtype : of the control-point arrays, float32 as the shader reads them;
        float64 shows the method's own error (a steep ramp's slope rounded
        to float32 moves a segment's depth by up to ~1e-4 relative).
    offset : the scene's field offset (:func:`.buffers.field_offset`; 0 on
        a log scale): the arrays are built less it, as the shader's uniforms
        are, and the segments' values shifted by it in float64.
    Returns (N, 4) float64, everything else computed in float64.
    """
    t = _Arrays(tf, dtype, offset)
    s_front, s_back, length = np.broadcast_arrays(*(np.asarray(v, np.float64).ravel()
                                                    for v in (s_front, s_back, length)))
    if offset:
        s_front, s_back = s_front - offset, s_back - offset
    out = np.zeros((len(s_front), 4))
    for n, (sf, sb, ln) in enumerate(zip(s_front, s_back, length)):
        acc = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
        ds = sb - sf
        e = 0
        while e < t.cap and t.ps[e, 1] <= sf:
            e += 1
        a, f0 = sf, 0.0
        for _ in range(t.cap + 1):
            b, nxt = sb, -1
            if ds > 0.0 and t.ps[e, 1] < sb:
                b, nxt = t.ps[e, 1], e + 1
            elif ds < 0.0 and t.ps[e, 0] > sb:
                b, nxt = t.ps[e, 0], e - 1
            f1 = 1.0 if nxt < 0 else min(max((b - sf) / ds, f0), 1.0)
            if not _add_piece(t, acc, e, a, b, ln * (f1 - f0), quadrature) or nxt < 0:
                break
            a, f0, e = b, f1, nxt
        out[n, :3] = acc[:3]
        out[n, 3] = one_minus_exp(acc[3])
    return out
