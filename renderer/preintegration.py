"""Pre-integration of a transfer function: the 3D table (s_front, s_back,
length) -> premultiplied RGBA that the fragment stage looks up, and its numpy
emulation of the GPU's trilinear texture fetch.

The table is exact for the emission-absorption model of CONTRACT.md with the
field linear along each segment: per (s_front, s_back) pair the segment is cut
into sub-steps over which colour and extinction come from the transfer
function's closed-form antiderivative, and the transparency is carried
analytically from sub-step to sub-step.  Length axis linear or logarithmic
(Kraus et al. 2004).
"""

import math

import numpy as np

from ..sorter.arrays import readonly

__all__ = ["preintegrate", "PreintegrationTable", "table_smearing"]



def preintegrate(tf, res_s=128, res_l=64, max_length=None, length_axis="log",
             min_length=None, s_range=None, n_steps=None):
    """The 3D pre-integration table ``(s_front, s_back, length) -> RGBA`` of
    transfer function ``tf`` (:meth:`TransferFunction.preintegrate`).

    Parameters
    ----------
    res_s, res_l : int >= 2
        Texels along each scalar axis and along the length axis.
    max_length : float > 0
        Longest segment the table covers (e.g. the mesh's longest edge);
        longer segments are clamped to it.
    length_axis : {"log", "linear"}
        log: layer ``l`` holds length ``min_length * (max_length /
        min_length) ** (l / (res_l - 1))``; linear: ``max_length * l / (res_l - 1)``
        (layer 0 is length 0).
    min_length : float, optional
        Shortest tabulated length of the log axis (default ``max_length / 1000``).
    s_range : (lo, hi), optional
        Range of the TF coordinate (log10 of the field for log scale) the
        scalar axes cover; default :attr:`coordinate_range`.
    n_steps : int, optional
        Sub-steps per segment (default from the largest optical depth).

    Returns
    -------
    PreintegrationTable
    """
    if max_length is None:
        raise ValueError("preintegrate needs max_length (e.g. the mesh's longest edge)")
    max_length = float(max_length)
    if not np.isfinite(max_length) or max_length <= 0:
        raise ValueError(f"max_length must be a positive number, got {max_length!r}")
    for name, r in (("res_s", res_s), ("res_l", res_l)):
        if int(r) != r or r < 2:
            raise ValueError(f"{name} must be an integer >= 2, got {r!r}")
    res_s, res_l = int(res_s), int(res_l)
    if length_axis == "log":
        min_length = max_length / 1000 if min_length is None else float(min_length)
        if not 0 < min_length < max_length:
            raise ValueError(f"need 0 < min_length < max_length, got {min_length!r}, {max_length!r}")
        lengths = min_length * (max_length / min_length) ** (np.arange(res_l) / (res_l - 1))
    elif length_axis == "linear":
        min_length = 0.0
        lengths = max_length * np.arange(res_l) / (res_l - 1)
    else:
        raise ValueError(f"length_axis must be 'log' or 'linear', got {length_axis!r}")
    lo, hi = tf.coordinate_range if s_range is None else (float(v) for v in s_range)
    if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
        raise ValueError(f"s_range must be finite with lo < hi, got {(lo, hi)!r}")
    u = np.linspace(lo, hi, res_s)
    sig_axis = 10.0 ** u if tf.scale == "log" else u
    if n_steps is None:
        n_steps = int(np.clip(np.ceil(12 * np.sqrt(tf.tau_max * max_length)), 24, 128))
    rgba = np.empty((res_l, res_s, res_s, 4), dtype=np.float32)
    q = np.arange(n_steps + 1) / n_steps
    span = float(sig_axis[-1] - sig_axis[0])
    rows = max(1, 2_000_000 // (res_s * n_steps * 4))
    for b0 in range(0, res_s, rows):
        sb = sig_axis[b0:b0 + rows, None]                  # (nb, 1)   s_back
        sf = sig_axis[None, :]                             # (1, res_s) s_front
        ds = sb - sf                                       # (nb, res_s)
        sig = sf[..., None] + ds[..., None] * q            # (nb, res_s, N+1)
        sig[..., -1] = np.broadcast_to(sb, ds.shape)
        dF = np.diff(tf.antiderivative(sig), axis=-2)   # (nb, res_s, N, 4)
        flat = np.abs(ds) <= 1e-9 * np.maximum(np.maximum(np.abs(sb), np.abs(sf)), span)
        with np.errstate(divide="ignore", invalid="ignore"):
            per_u = dF / np.where(flat, 1.0, ds)[..., None, None]
        if flat.any():
            c, t = tf.evaluate(0.5 * (sig[..., 1:] + sig[..., :-1])[flat])
            per_u[flat] = np.concatenate([c * t[..., None], t[..., None]], axis=-1) / n_steps
        d1 = np.maximum(per_u[..., 3], 0.0)                # optical depth per unit length
        with np.errstate(divide="ignore", invalid="ignore"):
            cavg = np.where(d1[..., None] > 0, per_u[..., :3] / d1[..., None], 0.0)
        cavg = np.clip(cavg, 0.0, 1.0)
        nb = len(sb)
        d1 = d1.reshape(nb * res_s, n_steps)
        cavg = cavg.reshape(nb * res_s, n_steps, 3)
        wgt = np.empty_like(d1)
        for l0 in range(res_l):
            # Sub-step n emits cavg[n] with weight T(before n) - T(after n).
            trans = np.exp(-np.cumsum(lengths[l0] * d1, axis=-1))
            wgt[:, 0] = 1.0 - trans[:, 0]
            np.subtract(trans[:, :-1], trans[:, 1:], out=wgt[:, 1:])
            out = rgba[l0, b0:b0 + nb].reshape(nb * res_s, 4)
            out[:, :3] = np.matmul(wgt[:, None, :], cavg)[:, 0]
            out[:, 3] = 1.0 - trans[:, -1]
    return PreintegrationTable(rgba, (lo, hi), length_axis, min_length, max_length, tf.scale)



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
        (``linspace(*s_range, res_s)``; log10 of the field for a log scale).
    lengths : (res_l,) float64, segment length of each layer.
    s_range : (lo, hi) float; length_axis : "log" | "linear";
    min_length, max_length : float; scale : the TF's scale.

    Shader recipe (what :meth:`lookup` emulates): with ``u = coordinate(field)``
    at entry and exit, ``x = (0.5 + clamp((u_f - lo) / (hi - lo), 0, 1) *
    (res_s - 1)) / res_s`` (same for ``y`` with ``u_b``), ``z = (0.5 + a(L) *
    (res_l - 1)) / res_l`` with ``a(L) = clamp(log(L / min_length) /
    log(max_length / min_length), 0, 1)`` (log) or ``clamp(L / max_length, 0,
    1)`` (linear); ``rgba = texture(table, (x, y, z)) * k(L)`` with linear
    filtering and clamp-to-edge, where ``k(L) = clamp(L / min_length, 0, 1)``
    on the log axis (so L = 0 gives 0; below min_length the result is scaled
    linearly, exact to first order in the optical depth) and 1 on the linear
    axis (whose first layer is length 0).
    """

    def __init__(self, rgba, s_range, length_axis, min_length, max_length, scale="linear"):
        self.rgba = readonly(np.ascontiguousarray(rgba, dtype=np.float32))
        res_l, res_s = self.rgba.shape[0], self.rgba.shape[1]
        self.s_range = (float(s_range[0]), float(s_range[1]))
        self.length_axis, self.scale = length_axis, scale
        self.min_length, self.max_length = float(min_length), float(max_length)
        self.s_axis = readonly(np.linspace(*self.s_range, res_s))
        if length_axis == "log":
            r = self.max_length / self.min_length
            self.lengths = readonly(self.min_length * r ** (np.arange(res_l) / (res_l - 1)))
        else:
            self.lengths = readonly(self.max_length * np.arange(res_l) / (res_l - 1))

    @property
    def shape(self):
        return self.rgba.shape

    def texcoords(self, u_front, u_back, length):
        """Texture coordinates (..., 3) float64 (x, y, z) in [0, 1]; see the class doc."""
        lo, hi = self.s_range
        res_l, res_s = self.rgba.shape[0], self.rgba.shape[1]
        uf, ub, L = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (u_front, u_back, length)))
        x = (0.5 + np.clip((uf - lo) / (hi - lo), 0, 1) * (res_s - 1)) / res_s
        y = (0.5 + np.clip((ub - lo) / (hi - lo), 0, 1) * (res_s - 1)) / res_s
        if self.length_axis == "log":
            with np.errstate(divide="ignore"):
                a = np.log(np.maximum(L, 0) / self.min_length) / math.log(self.max_length / self.min_length)
        else:
            a = L / self.max_length
        z = (0.5 + np.clip(a, 0, 1) * (res_l - 1)) / res_l
        return np.stack([x, y, z], axis=-1)

    def length_scale(self, length):
        """k(L) of the class doc: (...) float64."""
        L = np.asarray(length, dtype=np.float64)
        if self.length_axis == "log":
            return np.clip(L / self.min_length, 0.0, 1.0)
        return np.ones_like(L)

    def lookup(self, u_front, u_back, length):
        """Trilinear texture fetch, as a GPU with linear filtering, texel centres
        and clamp-to-edge would do it (in float64).

        u_front, u_back : (...) float, TF coordinates (``tf.coordinate(field)``)
        length : (...) float >= 0
        Returns (..., 4) float64 premultiplied RGBA.
        """
        tc = self.texcoords(u_front, u_back, length)
        res = (self.rgba.shape[2], self.rgba.shape[1], self.rgba.shape[0])  # x, y, z sizes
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
                    texel = self.rgba[idx[2][cz], idx[1][cy], idx[0][cx]].astype(np.float64)
                    out = out + wx * wy * wz * texel
        return out * self.length_scale(length)[..., None]

    def __repr__(self):
        res_l, res_s = self.rgba.shape[0], self.rgba.shape[1]
        return (f"PreintegrationTable({res_s}x{res_s}x{res_l}, s_range={self.s_range}, "
                f"length_axis={self.length_axis!r}, lengths {self.min_length:.3g}..{self.max_length:.3g})")


def table_smearing(tf, s_range, res_s):
    """How much a table of ``res_s`` texels over the TF-axis range ``s_range``
    smears ``tf``: sampled at the texels and interpolated linearly (what the
    texture does), the largest departure of the extinction or the emission
    from the transfer function, as a fraction of its largest extinction;
    and the smallest power-of-two resolution (up to 4096) that brings it to
    10 % or less.  Returns ``(deviation, resolution)``."""
    lo, hi = s_range
    knots = tf.coordinate(tf.s)
    knots = knots[(knots > lo) & (knots < hi)]
    inv = (lambda u: 10.0 ** u) if tf.scale == "log" else (lambda u: u)

    def em(u):
        rgb, tau = tf.evaluate(inv(u))
        return np.column_stack([rgb * tau[:, None], tau])

    def deviation(res, oversample):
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
