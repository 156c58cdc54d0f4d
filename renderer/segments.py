"""Exact integration of the emission-absorption model along ray segments.

Along a segment of length ``L`` on which the field varies linearly from
``s_front`` (entry) to ``s_back`` (exit), a transfer function gives::

    alpha = 1 - exp(-int_0^L tau dt),   colour = int_0^L c tau T dt   (premultiplied)

:class:`SegmentIntegrator` computes it carefully for the exact reference
renderer: the segment is cut where the field crosses a control point, each
piece further so that its optical depth stays below 0.5 (and, on a log
scale, the field changes by at most a factor 2), the transparency inside each
piece is carried in closed form and the colour integral is done by
Gauss-Legendre quadrature.  Its :meth:`~SegmentIntegrator.antiderivative`,
the exact integral of ``(c tau, tau)`` over the field value, is what the
pre-integration table (:mod:`tetsprite.renderer.preintegration`) is built
from.  Everything is float64.
"""

import math

import numpy as np

__all__ = ["SegmentIntegrator"]

_LN10 = math.log(10.0)

# Inside one segment, what lies behind this optical depth is dropped (< 2e-22).
_DEPTH_CUT = 50.0


def _h(r):
    """((1 + r) ln(1 + r) - r) / r, stable near 0; r (...) > -1 float64."""
    r = np.asarray(r, dtype=np.float64)
    small = np.abs(r) < 1e-3
    safe = np.where(small, 1.0, r)
    exact = (1.0 + safe) * np.log1p(safe) / safe - 1.0
    series = r * (0.5 - r * (1.0 / 6.0 - r * (1.0 / 12.0 - r / 20.0)))
    return np.where(small, series, exact)


class SegmentIntegrator:
    """The exact segment integrals of one transfer function ``tf``.

    Built once per function (``tf.integrator``); holds the function's linear
    pieces as "extended" intervals: 0 below ``s[0]``, 1..k-1 the interior
    ones, k above ``s[-1]``, each with its values and slopes per unit of the
    TF axis.
    """

    def __init__(self, tf):
        self._s = np.asarray(tf.s, dtype=np.float64)
        self._scale = tf.scale
        w = tf.coordinate(self._s)
        self._v = np.concatenate([np.asarray(tf.rgb, np.float64),
                                  np.asarray(tf.tau, np.float64)[:, None]], axis=1)  # (k, 4)
        m = np.diff(self._v, axis=0) / np.diff(w)[:, None]             # (k-1, 4) per unit u
        self._ext_w = np.concatenate([w[:1], w[:-1], w[-1:]])
        self._ext_v = np.concatenate([self._v[:1], self._v[:-1], self._v[-1:]])
        self._ext_m = np.concatenate([np.zeros((1, 4)), m, np.zeros((1, 4))])
        self._cum = self._interval_integrals()

    def _values_on(self, jj, sigma, log_interior):
        """Channel values (r, g, b, tau) at field values ``sigma`` lying in extended
        interval ``jj`` (broadcast together) -> (..., 4) float64."""
        interior = (jj > 0) & (jj < len(self._s))
        if self._scale == "log":
            u = np.where(log_interior, np.log10(np.where(log_interior, sigma, 1.0)), self._ext_w[jj])
        else:
            u = np.where(interior, sigma, self._ext_w[jj])
        return self._ext_v[jj] + (u - self._ext_w[jj])[..., None] * self._ext_m[jj]

    def _pieces(self, s0, s1):
        """Cut segments where the field crosses a control point.

        Returns seg (P,) int64 (segment of each piece, pieces in ray order),
        a, b (P,) float64 field values at the piece's ends, frac (P,) float64
        its share of the segment length, jj (P,) int64 its extended interval.
        """
        ctrl = self._s
        k = len(ctrl)
        lo, hi = np.minimum(s0, s1), np.maximum(s0, s1)
        i_lo = np.searchsorted(ctrl, lo, side="right")
        i_hi = np.searchsorted(ctrl, hi, side="left")
        ncross = np.maximum(i_hi - i_lo, 0)
        counts = ncross + 1
        seg = np.repeat(np.arange(len(s0)), counts)
        q = np.arange(len(seg)) - np.repeat(np.cumsum(counts) - counts, counts)
        inc, nc, ds = (s1 >= s0)[seg], ncross[seg], (s1 - s0)[seg]

        def crossing(m):
            idx = np.where(inc, i_lo[seg] + m, i_hi[seg] - 1 - m)
            return ctrl[np.clip(idx, 0, k - 1)]

        a = np.where(q == 0, s0[seg], crossing(q - 1))
        b = np.where(q == nc, s1[seg], crossing(q))
        with np.errstate(divide="ignore", invalid="ignore"):
            u0 = np.where(q == 0, 0.0, (a - s0[seg]) / ds)
            u1 = np.where(q == nc, 1.0, (b - s0[seg]) / ds)
        jj = np.searchsorted(ctrl, 0.5 * (a + b), side="right")
        return seg, a, b, u1 - u0, jj

    def _depth_to(self, phi, a, b, dt, jj, log_interior):
        """Optical depth from a piece's start to the fraction ``phi`` of it
        (broadcast against the (P,) piece arrays, extra axes last)."""
        exp = (lambda x: x[:, None]) if np.ndim(phi) else (lambda x: x)
        tau_a = self._values_on(jj, a, log_interior)[..., 3]
        m = self._ext_m[jj, 3]
        if self._scale == "log":
            r = np.where(log_interior, (b - a) / np.where(log_interior, a, 1.0), 0.0)
            inner = exp(tau_a) + exp(m / _LN10) * _h(exp(r) * phi)
        else:
            inner = exp(tau_a) + 0.5 * exp(m * (b - a)) * phi
        return np.maximum(exp(dt) * phi * inner, 0.0)

    @staticmethod
    def _split(seg, a, b, dt, jj, n, geometric):
        """Cut each piece into ``n`` (P,) int sub-pieces: evenly in length, or
        with geometrically spaced field values where ``geometric`` (P,) bool."""
        n = np.maximum(n, 1)
        rep = lambda x: np.repeat(x, n)
        i = np.arange(int(n.sum())) - rep(np.cumsum(n) - n)
        nn = rep(n)
        A, B, D, G = rep(a), rep(b), rep(dt), rep(geometric)
        f0, f1 = i / nn, (i + 1) / nn
        na, nb = A + (B - A) * f0, A + (B - A) * f1
        if G.any():
            ratio = np.where(G, B / np.where(G, A, 1.0), 1.0)
            na = np.where(G, A * ratio ** f0, na)
            nb = np.where(G, A * ratio ** f1, nb)
        na = np.where(i == 0, A, na)
        nb = np.where(i + 1 == nn, B, nb)
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(G, (nb - na) / (B - A), 1.0 / nn)
        return rep(seg), na, nb, D * share, rep(jj)

    def integrate(self, s_front, s_back, length, n=6, depth_step=0.5, chunk=100_000):
        """Colour and optical depth of ray segments.

        s_front, s_back : (k,) float, field values at entry and exit (field units);
            the field is linear in between.
        length : (k,) float >= 0, segment lengths (mesh units)
        n : int, Gauss-Legendre points per piece
        depth_step : float, largest optical depth of one piece

        Returns rgb (k, 3) float64, the premultiplied colour, and depth (k,)
        float64, the optical depth ``int tau dt`` (``alpha = 1 - exp(-depth)``;
        whatever lies behind the segment is dimmed by ``exp(-depth)``).
        """
        s0, s1, length = (np.ascontiguousarray(x, dtype=np.float64).ravel()
                          for x in np.broadcast_arrays(s_front, s_back, length))
        if not (np.isfinite(s0).all() and np.isfinite(s1).all() and np.isfinite(length).all()):
            raise ValueError("segment field values and lengths must be finite")
        if (length < 0).any():
            raise ValueError(f"segment lengths must be >= 0, got {length.min()!r}")
        k = len(s0)
        rgb, depth = np.zeros((k, 3)), np.zeros(k)
        xi, wt = np.polynomial.legendre.leggauss(int(n))
        phi, wt = 0.5 * (xi + 1.0), 0.5 * wt
        nk = len(self._s)
        for c0 in range(0, k, chunk):
            sl = slice(c0, min(k, c0 + chunk))
            seg, a, b, frac, jj = self._pieces(s0[sl], s1[sl])
            dt = frac * length[sl][seg]
            log_int = (self._scale == "log") & (jj > 0) & (jj < nk)
            if self._scale == "log":
                # Geometric cuts: the field changes by at most a factor 2 per piece.
                ratio = np.where(log_int, b, 1.0) / np.where(log_int, a, 1.0)
                nr = np.ceil(np.abs(np.log2(ratio))).astype(np.int64)
                seg, a, b, dt, jj = self._split(seg, a, b, dt, jj, nr, log_int & (nr > 1))
                log_int = (jj > 0) & (jj < nk)
            d = self._depth_to(1.0, a, b, dt, jj, log_int)
            nseg = sl.stop - sl.start
            depth[sl] = np.bincount(seg, d, minlength=nseg)
            seg, a, b, dt, jj, log_int = self._truncate_opaque(seg, a, b, dt, jj, log_int, d)
            d = self._depth_to(1.0, a, b, dt, jj, log_int)
            nd = np.clip(np.ceil(d / depth_step), 1, 4096).astype(np.int64)
            seg, a, b, dt, jj = self._split(seg, a, b, dt, jj, nd, np.zeros(len(nd), bool))
            log_int = (self._scale == "log") & (jj > 0) & (jj < nk)
            d = self._depth_to(1.0, a, b, dt, jj, log_int)
            # Transparency at each piece's start: exclusive running sum per segment.
            cum = np.cumsum(d) - d
            first = np.searchsorted(seg, seg, side="left")
            t_start = np.exp(-(cum - cum[first]))
            sig = a[:, None] + (b - a)[:, None] * phi
            vals = self._values_on(jj[:, None], sig, log_int[:, None])
            att = np.exp(-self._depth_to(phi, a, b, dt, jj, log_int))
            inner = np.einsum("pgc,pg,g->pc", vals[..., :3] * vals[..., 3:], att, wt)
            contrib = inner * (dt * t_start)[:, None]
            for c in range(3):
                rgb[sl, c] = np.bincount(seg, contrib[:, c], minlength=nseg)
        return rgb, depth

    def _truncate_opaque(self, seg, a, b, dt, jj, log_int, d):
        """Drop what lies behind optical depth ``_DEPTH_CUT`` inside each segment
        (it contributes less than exp(-_DEPTH_CUT) of the colour): pieces that
        start beyond it go, the piece that crosses it is cut where it does
        (bisection on the depth along the piece; the field is linear there)."""
        before = np.cumsum(d) - d
        before = before - before[np.searchsorted(seg, seg, side="left")]
        live = before < _DEPTH_CUT
        over = np.flatnonzero(live & (before + d > _DEPTH_CUT))
        if len(over):
            a, b, dt = a.copy(), b.copy(), dt.copy()
            target = _DEPTH_CUT - before[over]
            lo, hi = np.zeros(len(over)), np.ones(len(over))
            args = (a[over], b[over], dt[over], jj[over], log_int[over])
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                below = self._depth_to(mid[:, None], *args)[:, 0] < target
                lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
            b[over] = a[over] + (b[over] - a[over]) * hi
            dt[over] = dt[over] * hi
        return seg[live], a[live], b[live], dt[live], jj[live], log_int[live]

    def segment(self, s_front, s_back, length, n=6):
        """Emission-absorption integral of ray segments (the careful engine).

        s_front, s_back : (k,) float, field values at entry and exit (field units)
        length : (k,) float >= 0, segment lengths (mesh units)
        n : int, Gauss-Legendre points per piece

        Returns (k, 4) float64 premultiplied ``(colour, alpha)``.
        """
        rgb, depth = self.integrate(s_front, s_back, length, n=n)
        return np.concatenate([rgb, -np.expm1(-depth)[:, None]], axis=1)

    # --------------------------------------------------------------- antiderivative
    def _interval_integrals(self):
        """(k, 4) float64: antiderivative values F(s_i) (see :meth:`_antiderivative`)."""
        k = len(self._s)
        jj = np.arange(1, k)
        full = self._local_integral(jj, self._s[1:])
        return np.concatenate([np.zeros((1, 4)), np.cumsum(full, axis=0)])

    def _local_integral(self, jj, sigma):
        """Integral of (c tau, tau) over field values from s_j to sigma inside
        interior interval jj -> (..., 4) float64."""
        v, m = self._ext_v[jj], self._ext_m[jj]                       # (..., 4)
        t0, mt = v[..., 3:], m[..., 3:]
        c0 = np.concatenate([v[..., :3], np.ones_like(t0)], axis=-1)
        mc = np.concatenate([m[..., :3], np.zeros_like(mt)], axis=-1)
        p0, p1, p2 = c0 * t0, c0 * mt + t0 * mc, mc * mt
        sj = self._s[jj - 1][..., None]
        sig = np.asarray(sigma, dtype=np.float64)[..., None]
        if self._scale == "linear":
            x = sig - sj
            return x * (p0 + x * (p1 / 2 + x * p2 / 3))
        y = np.log10(sig / sj)
        i0 = sig - sj
        i1 = sig * y - i0 / _LN10
        i2 = sig * (y * y - 2 * y / _LN10) + 2 * i0 / _LN10 ** 2
        return p0 * i0 + p1 * i1 + p2 * i2

    def antiderivative(self, sigma):
        """F(sigma) = integral from s[0] to sigma of (r tau, g tau, b tau, tau) over
        the field value (clamped outside the control points): (..., 4) float64."""
        sigma = np.asarray(sigma, dtype=np.float64)
        k = len(self._s)
        jj = np.searchsorted(self._s, sigma, side="right")
        interior = (jj > 0) & (jj < k)
        jc = np.clip(jj, 1, k - 1)
        safe = np.where(interior, sigma, self._s[jc - 1])
        inside = self._cum[jc - 1] + self._local_integral(jc, safe)
        g0 = self._v[0, :3] * self._v[0, 3]
        g1 = self._v[-1, :3] * self._v[-1, 3]
        below = np.concatenate([g0, self._v[0, 3:]]) * (sigma - self._s[0])[..., None]
        above = self._cum[-1] + np.concatenate([g1, self._v[-1, 3:]]) * (sigma - self._s[-1])[..., None]
        return np.where(interior[..., None], inside, np.where((jj == 0)[..., None], below, above))
