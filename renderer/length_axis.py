"""The pre-integration table's length axis chosen from the scene
(``length_axis="auto"``, the renderer's default).

Along the length axis a table entry is, for a segment whose mean extinction
per unit length is ``d`` (0 .. the transfer function's ``tau_max``), the
opacity ``1 - exp(-d L)`` (the premultiplied colour is the same curve scaled
by a colour <= 1).  The texture interpolates it linearly between layers: in
``L`` on a linear axis (layers at ``max_length * l / (res_l - 1)``), in
``log L`` on a log axis (layers from ``min_length`` to ``max_length``, and
below ``min_length`` the first layer carried down the length by
:func:`shorter_than_shortest`: the segment's mean extinction is that of the
first layer's entry, since it depends on the field values only, so its
opacity ``1 - (1 - a_min) ** (L / min_length)`` is exact, and the colour
keeps that entry's ratio to the opacity).  Where
``tau_max * max_length`` is small the curve is nearly straight and the
linear axis' even steps are finer where most of the length range is; where
it is large the curve bends within the first linear step and only the log
axis resolves it.

:func:`length_axis_errors` measures both: the largest departure of the
interpolated curve from the exact one over a fine grid of lengths and a
spread of extinctions up to ``tau_max``; :func:`auto_length_axis` takes the
axis with the smaller one (the linear axis on a tie: its lookup has no
logarithm and no scaling).

"auto" also takes its number of layers (:func:`auto_layers`): the fewest of
``res_l, res_l + res_l // 4, ..., 2 res_l`` at which the interpolation
error between the layers (:func:`length_axis_errors` with
``part="layers"``: on the log axis without the lengths below
``min_length``, where the opacity is exact for a constant extinction and
what error is left is set by ``min_length``, not by the layers) is
at most :data:`LAYER_TOLERANCE`, else the most of them.  Measured on the
speed-vs-error scenes, the image RMSE this error causes is about 1/8 of
the estimate (a 1000:1 log axis: 0.12/255 at 64 layers, RMSE 0.015/255 on
the narrow-band ball; 0.029/255 at 128 layers, 0.004/255), so the tolerance
keeps the length axis' share of the RMSE near 0.004/255, below what the
scalar axes leave.
"""

import math

import numpy as np

__all__ = ["LENGTH_AXES", "LAYER_TOLERANCE", "POWER_ALPHA", "SATURATED", "shorter_than_shortest",
           "length_axis_errors", "smaller_error_axis", "auto_length_axis", "layer_candidates",
           "auto_layers"]

#: Length axes of a table; "auto" is resolved to one of the others.
LENGTH_AXES = ("auto", "log", "linear")
#: "auto": the largest interpolation error of the opacity between layers
#: (0..1; 0.03/255) at which a number of layers is enough (module doc).
LAYER_TOLERANCE = 0.03 / 255.0

#: Below the log axis' shortest length: the opacity of the shortest entry
#: above which :func:`shorter_than_shortest` takes the power law (below it
#: the linear scaling is within a_min**2 / 8 < 1.3e-7 of it, and float32's
#: ``log2(1 - a_min)`` would lose the digits the power law needs).
POWER_ALPHA = 1e-3
#: The least transparency ``1 - a_min`` the power law takes: float32's step
#: below 1, so a shortest entry stored as opaque (optical depth >= ~16.6)
#: counts as that depth, the least it can be.
SATURATED = 2.0 ** -24

# Extinctions probed (as optical depths d * max_length, up to tau_max * max_length)
# and lengths per layer interval of the finer axis.
_N_DEPTHS = 48
_PER_STEP = 8


def _layers(axis, res_l, max_length, min_length):
    if axis == "linear":
        return max_length * np.arange(res_l) / (res_l - 1)
    return min_length * (max_length / min_length) ** (np.arange(res_l) / (res_l - 1))


def shorter_than_shortest(alpha_min, fraction):
    """The factor that carries the log axis' shortest entry down to a segment
    of ``fraction`` (0..1) of its length: the entry's opacity ``alpha_min``
    becomes ``1 - (1 - alpha_min) ** fraction`` (exact: the mean extinction
    along a segment depends on its field values, not on its length), and its
    premultiplied colour is scaled alike.  Where ``alpha_min <=``
    :data:`POWER_ALPHA`, ``fraction`` itself (the linear limit).  Arrays
    broadcast; float64; what the fragment stage computes in float32."""
    am = np.asarray(alpha_min, dtype=np.float64)
    f = np.clip(np.asarray(fraction, dtype=np.float64), 0.0, 1.0)
    big = am > POWER_ALPHA
    with np.errstate(divide="ignore", invalid="ignore"):
        a = -np.expm1(f * np.log(np.maximum(1.0 - am, SATURATED)))
        ratio = np.where(big, a / np.where(big, am, 1.0), f)
    return ratio


def _interpolated(axis, res_l, max_length, min_length, lengths, d):
    """What the texture returns along the length axis: (n_d, n_L) float64
    interpolated opacity for extinctions ``d`` (n_d,) at ``lengths`` (n_L,)."""
    layers = _layers(axis, res_l, max_length, min_length)
    exact_layers = 1.0 - np.exp(-np.outer(d, layers))              # (n_d, res_l)
    if axis == "linear":
        a = np.clip(lengths / max_length, 0.0, 1.0)
    else:
        with np.errstate(divide="ignore"):
            a = np.log(np.maximum(lengths, 0.0) / min_length) / math.log(max_length / min_length)
        a = np.clip(a, 0.0, 1.0)
    p = a * (res_l - 1)
    i0 = np.minimum(np.floor(p).astype(np.int64), res_l - 2)
    f = p - i0
    v = exact_layers[:, i0] * (1 - f) + exact_layers[:, i0 + 1] * f
    if axis == "log":
        short = lengths < min_length
        v[:, short] *= shorter_than_shortest(v[:, short], lengths[short] / min_length)
    return v


def length_axis_errors(tau_max: float, max_length: float, res_l: int,
                       log_min_length: float, part: str = "all") -> dict:
    """Largest interpolation error of the opacity along each length axis.

    tau_max : the transfer function's largest extinction (per unit length);
    max_length : the table's longest segment; res_l : its layers;
    log_min_length : the log axis' shortest tabulated length.  Returns
    ``{"linear": float, "log": float}``, errors in opacity (0..1): the largest
    ``|interpolated - (1 - exp(-d L))|`` over ``L`` in ``[0, max_length]``
    (a grid of :data:`_PER_STEP` points per layer interval of either axis,
    plus every layer) and ``d`` in ``(0, tau_max]`` (geometric, with
    ``tau_max`` itself).  Both are 0 where ``tau_max`` is 0.  ``part="layers"``:
    the log axis' error over ``[log_min_length, max_length]`` only (between
    its layers; below them the first layer is carried down the length,
    exact for a constant extinction, so the two parts agree up to rounding);
    the linear axis' is the same for both parts.
    """
    if part not in ("all", "layers"):
        raise ValueError(f"part must be 'all' or 'layers', got {part!r}")
    both = _both_parts(tau_max, max_length, res_l, log_min_length)
    k = 0 if part == "all" else 1
    return {axis: v[k] for axis, v in both.items()}


def _both_parts(tau_max, max_length, res_l, log_min_length):
    """``{axis: (error over all lengths, error between layers)}`` of
    :func:`length_axis_errors`, from one evaluation."""
    tau, Lmax, res_l = float(tau_max), float(max_length), int(res_l)
    if not tau > 0 or not math.isfinite(tau):
        return {"linear": (0.0, 0.0), "log": (0.0, 0.0)}
    Lmin = float(log_min_length)
    depth = tau * Lmax
    d = np.geomspace(min(1e-3, depth), depth, _N_DEPTHS) / Lmax
    fine = np.linspace(0.0, 1.0, _PER_STEP * (res_l - 1) + 1)
    lin = Lmax * fine
    log = Lmin * (Lmax / Lmin) ** fine
    lengths = np.unique(np.concatenate([lin, log, Lmin * fine]))
    exact = 1.0 - np.exp(-np.outer(d, lengths))
    out = {}
    for axis in ("linear", "log"):
        dev = np.abs(_interpolated(axis, res_l, Lmax, Lmin, lengths, d) - exact).max(axis=0)
        every = float(dev.max())
        out[axis] = (every, float(dev[lengths >= Lmin].max()) if axis == "log" else every)
    return out


def smaller_error_axis(errors: dict) -> str:
    """``"linear"`` or ``"log"``: the axis with the smaller error of
    ``errors`` (as :func:`length_axis_errors` returns them; linear, the
    cheaper lookup, on a tie)."""
    return "log" if errors["log"] < errors["linear"] else "linear"


def auto_length_axis(tau_max: float, max_length: float, res_l: int,
                     log_min_length: float) -> str:
    """``"linear"`` or ``"log"``: the axis with the smaller
    :func:`length_axis_errors` (linear on a tie)."""
    return smaller_error_axis(length_axis_errors(tau_max, max_length, res_l, log_min_length))


def layer_candidates(res_l: int, max_layers: int = 0) -> list:
    """The layer counts "auto" tries, fewest first: ``res_l, res_l + res_l //
    4, ..., 2 res_l`` (steps of at least 1), none above ``max_layers`` (0: no
    limit) but always ``res_l`` itself."""
    res_l, cap = int(res_l), int(max_layers)
    top = 2 * res_l if cap <= 0 else max(res_l, min(2 * res_l, cap))
    return list(range(res_l, top + 1, max(1, res_l // 4)))


def auto_layers(tau_max: float, max_length: float, res_l: int, log_min_length: float,
                max_layers: int = 0, tolerance: float = LAYER_TOLERANCE) -> tuple:
    """The length axis and number of layers ``length_axis="auto"`` takes:
    ``(axis, n, errors, layer_error)``.  For each of :func:`layer_candidates`
    (``max_layers``: e.g. GL_MAX_3D_TEXTURE_SIZE) the axis with the smaller
    :func:`length_axis_errors` (``errors``, that dict) is taken, and the
    first count whose error between layers (``part="layers"``, of that axis:
    ``layer_error``) is at most ``tolerance`` is kept, else the last one
    tried (the most accurate)."""
    for n in layer_candidates(res_l, max_layers):
        both = _both_parts(tau_max, max_length, n, log_min_length)
        err = {a: v[0] for a, v in both.items()}
        axis = smaller_error_axis(err)
        between = both[axis][1]
        if between <= tolerance:
            break
    return axis, n, err, between
