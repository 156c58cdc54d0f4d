"""Opacity as ParaView and VTK mean it, converted exactly to extinction.

ParaView and VTK give a volume's opacity as a value ``a`` in [0, 1] per
*unit distance* ``d`` (``vtkVolumeProperty::ScalarOpacityUnitDistance``,
ParaView's "Scalar Opacity Unit Distance"): a slab of thickness ``d`` of
constant value lets ``1 - a`` of the light through, and a ray step of length
``L`` gets opacity ``1 - (1 - a)^(L / d)``.  That is CONTRACT.md's
emission-absorption model with the constant extinction

    tau = -ln(1 - a) / d          and back    a = 1 - exp(-tau * d),

so the conversion is exact at each control point.  Between control points
tetsprite interpolates ``tau`` linearly, ParaView ``a``: the functions built
here place enough control points (32 by default) that the two differ little.
``a = 1`` (opaque at once) has no finite extinction; it is taken as
``1 - 1e-6`` (``tau = 13.8 / d``).

That is VTK's documented meaning (``vtkVolumeProperty``: "over a distance
of 1.0 units, a given opacity is accumulated") and what its image-data ray
casters compute.  VTK's *unstructured-grid* mappers, and so ParaView's
volume rendering of tetrahedral meshes (projected tetrahedra), read the
same value as an attenuation instead: ``tau = a / d`` (the project's VTK
peer measures it: ``tetsprite.bench.vtk_peer.opacity_calibration``).  The
two agree for small ``a`` and differ by ``-ln(1 - a) / a`` (1.6x at 0.63).
``reading="attenuation"`` gives ParaView's unstructured picture;
``reading="opacity"`` (the default) the documented definition.

:func:`transfer_function` builds the whole look from the names users know:
a colormap, a colour range ``clim``, an opacity curve and a unit distance.
Its default opacity rises linearly over ``clim`` to :data:`DEFAULT_PEAK` =
0.95 per unit distance; :func:`tetsprite.plot` and ``tetsprite render`` take
a quarter of the mesh's bounding-box diagonal as the default unit distance,
so the densest value lets 5 % of the light through across a quarter of the
mesh and lower values far more: the whole data set shows at a glance.
"""

import math

import numpy as np

from .colormaps import colormap_colors
from .transfer import TransferFunction

__all__ = ["extinction", "opacity", "transfer_function", "opacity_curve", "DEFAULT_PEAK",
           "OPACITY_CURVES", "A_MAX", "READINGS"]

#: The default opacity per unit distance of the highest value of ``clim``.
DEFAULT_PEAK = 0.95
#: Opacities are clipped to this (``a = 1`` has no finite extinction).
A_MAX = 1.0 - 1e-6
#: Named opacity curves (PyVista's names where they exist): positions x in
#: [0, 1] over ``clim`` -> opacity fraction of the peak.
OPACITY_CURVES = ("linear", "linear_r", "flat", "sigmoid", "sigmoid_r", "geom", "geom_r")


#: How an opacity value per unit distance is read (see the module's docstring).
READINGS = ("opacity", "attenuation")


def _reading(reading):
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {', '.join(READINGS)}, got {reading!r}")
    return reading


def extinction(a, unit_distance, reading="opacity"):
    """Opacity ``a`` (...) in [0, 1] per ``unit_distance`` -> extinction (...)
    float64 per unit length: ``-ln(1 - a) / unit_distance`` (``reading=
    "opacity"``) or ``a / unit_distance`` (``"attenuation"``)."""
    d = _unit(unit_distance)
    a = np.asarray(a, dtype=np.float64)
    if not np.isfinite(a).all() or (a < 0).any() or (a > 1).any():
        raise ValueError("opacity values must lie in [0, 1]")
    if _reading(reading) == "attenuation":
        return a / d
    return -np.log1p(-np.minimum(a, A_MAX)) / d


def opacity(tau, unit_distance, reading="opacity"):
    """Extinction ``tau`` (...) >= 0 -> opacity per ``unit_distance`` (...)
    float64: ``1 - exp(-tau * unit_distance)``, or ``tau * unit_distance``
    for ``reading="attenuation"`` (the inverse of :func:`extinction`)."""
    t = np.asarray(tau, dtype=np.float64) * _unit(unit_distance)
    return t if _reading(reading) == "attenuation" else -np.expm1(-t)


def _unit(d):
    d = float(d)
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"unit_distance must be a finite number > 0, got {d!r}")
    return d


def opacity_curve(spec, x):
    """Opacity fractions (k,) in [0, 1] at positions ``x`` (k,) in [0, 1].

    spec : one of :data:`OPACITY_CURVES`; a number in [0, 1] (flat at that
        value, times the peak); or a sequence of values in [0, 1] spread
        evenly over [0, 1] (ParaView-style opacity points).
    """
    x = np.asarray(x, dtype=np.float64)
    if isinstance(spec, str):
        name = {"ramp": "linear", "ramp_r": "linear_r"}.get(spec, spec)
        base, rev = (name[:-2], True) if name.endswith("_r") else (name, False)
        u = 1.0 - x if rev else x
        if base == "linear":
            return u
        if base == "flat":
            return np.ones_like(u)
        if base == "sigmoid":
            y = 1.0 / (1.0 + np.exp(-10.0 * (u - 0.5)))
            return (y - y.min()) / (y.max() - y.min()) if len(y) > 1 else y
        if base == "geom":
            return np.expm1(3.0 * u) / math.expm1(3.0)
        raise ValueError(f"unknown opacity {spec!r}; use one of {', '.join(OPACITY_CURVES)}, "
                         "a number in [0, 1] or a list of values in [0, 1]")
    values = np.asarray(spec, dtype=np.float64)
    if values.ndim == 0:
        values = np.array([float(values)] * 2)
    if values.ndim != 1 or len(values) < 2 or not np.isfinite(values).all() \
            or (values < 0).any() or (values > 1).any():
        raise ValueError(f"an opacity must be a name, a number in [0, 1] or a list of >= 2 "
                         f"values in [0, 1], got {spec!r}")
    return np.interp(x, np.linspace(0.0, 1.0, len(values)), values)


def transfer_function(clim, cmap="viridis", opacity="linear", unit_distance=1.0,
                      log_scale=False, peak=None, n=32, reading="opacity"):
    """A TransferFunction from a colormap, a colour range and an opacity.

    clim : (lo, hi) float, lo < hi (> 0 for ``log_scale``): the field values
        of the colormap's ends (outside them the end colours hold).
    cmap : colormap name or matplotlib Colormap (:mod:`.colormaps`).
    opacity : see :func:`opacity_curve`.  A named curve reaches ``peak``
        (default :data:`DEFAULT_PEAK`) at its highest; a number or list gives
        opacities themselves.
    unit_distance : float > 0, mesh units: the distance over which the
        opacity values apply (see the module's docstring).
    n : control points, evenly spaced on the (log) axis.
    reading : "opacity" or "attenuation" (see the module's docstring).

    Returns a TransferFunction (scale "log" with ``log_scale``).
    """
    lo, hi = (float(v) for v in clim)
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ValueError(f"clim must be two finite numbers lo < hi, got {clim!r}")
    if log_scale and lo <= 0:
        raise ValueError(f"a log scale needs clim > 0, got {clim!r}; pass clim=(lo, hi) with lo > 0")
    x = np.linspace(0.0, 1.0, int(n))
    frac = opacity_curve(opacity, x)
    if isinstance(opacity, str):
        frac = frac * (DEFAULT_PEAK if peak is None else float(peak))
    tau = extinction(frac, unit_distance, reading)
    if log_scale:
        s = 10.0 ** (math.log10(lo) + x * (math.log10(hi) - math.log10(lo)))
    else:
        s = lo + x * (hi - lo)
    s[0], s[-1] = lo, hi
    return TransferFunction(s, colormap_colors(cmap, x), tau, scale="log" if log_scale else "linear")
