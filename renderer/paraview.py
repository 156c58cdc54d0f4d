"""ParaView colour-map presets (JSON) <-> TransferFunction.

ParaView exports presets ("Save to preset", then "Export") as a JSON list of
objects, each with ``Name``, ``ColorSpace``, ``RGBPoints`` (``x, r, g, b``
quadruples) and optionally ``Points`` (the opacity function: ``x, a,
midpoint, sharpness`` quadruples) and ``UseLogScale``.

Reading (:func:`from_paraview`):

* colours: ``RGBPoints`` interpolated linearly in RGB (a preset with another
  ``ColorSpace`` — Diverging, Lab, HSV — is sampled at its own points, which
  for ParaView's presets are dense enough that the difference is small);
* opacity: ParaView's opacity ``a`` is per unit distance ``d`` (the
  representation's "Scalar Opacity Unit Distance", which a preset does not
  hold: pass ``unit_distance``); it becomes the extinction
  ``tau = -ln(1 - a) / d`` (:mod:`.opacity`), exactly at each point, or
  ``tau = a / d`` with ``reading="attenuation"``, which is what ParaView's
  projected tetrahedra compute for an unstructured grid.  Between
  points VTK interpolates ``a`` (with a midpoint and a sharpness per
  interval: a Hermite curve, :func:`piecewise_value`); tetsprite's function
  is linear in ``tau``, so every interval is subdivided into
  :data:`SUBDIVIDE` pieces, sampled from VTK's curve;
* a preset without ``Points`` gets a linear opacity ramp from 0 to 0.95;
* ``field_range`` rescales the preset's range onto the data's, as ParaView
  does when it applies a preset (default: keep the preset's own values).

Writing (:func:`to_paraview`) gives one preset with the function's control
points, ``a = 1 - exp(-tau * d)``, midpoint 0.5, sharpness 0.
"""

import json
import os
from pathlib import Path

import numpy as np

from .opacity import DEFAULT_PEAK, extinction, opacity
from .transfer import TransferFunction

__all__ = ["from_paraview", "to_paraview", "piecewise_value", "is_paraview_json", "SUBDIVIDE"]

#: Opacity samples per interval of a preset's opacity function.
SUBDIVIDE = 8


def is_paraview_json(d):
    """True for parsed JSON that looks like a ParaView preset (a list of, or one,
    object with ``RGBPoints``)."""
    if isinstance(d, list):
        return bool(d) and isinstance(d[0], dict) and "RGBPoints" in d[0]
    return isinstance(d, dict) and "RGBPoints" in d


def piecewise_value(x, xs, ys, mids, sharps):
    """VTK's piecewise function (``vtkPiecewiseFunction``) at ``x`` (k,):
    nodes ``xs`` (m,) increasing with values ``ys``; each interval's midpoint
    and sharpness from its left node; held constant outside the nodes.
    Sharpness 0 is linear; above it a Hermite curve that steepens towards a
    step at sharpness 1 (as VTK 9 evaluates it)."""
    x = np.asarray(x, dtype=np.float64)
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    out = np.interp(x, xs, ys)
    if len(xs) < 2:
        return out
    i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
    inside = (x >= xs[0]) & (x <= xs[-1])
    x1, x2, y1, y2 = xs[i], xs[i + 1], ys[i], ys[i + 1]
    m = np.clip(np.asarray(mids, dtype=np.float64)[i], 1e-5, 1 - 1e-5)
    sh = np.asarray(sharps, dtype=np.float64)[i]
    u = np.where(x2 > x1, (x - x1) / np.where(x2 > x1, x2 - x1, 1.0), 0.0)
    u = np.where(u < m, 0.5 * u / m, 0.5 + 0.5 * (u - m) / (1.0 - m))
    linear = y1 + (y2 - y1) * u
    e = 1.0 + 10.0 * sh
    u = np.clip(u, 0.0, 1.0)
    v = np.where(u < 0.5, 0.5 * (2.0 * u) ** e, 1.0 - 0.5 * (2.0 * (1.0 - u)) ** e)
    v2, v3 = v * v, v * v * v
    h1, h2 = 2 * v3 - 3 * v2 + 1, -2 * v3 + 3 * v2
    h3, h4 = v3 - 2 * v2 + v, v3 - v2
    t = (1.0 - sh) * (y2 - y1)
    herm = h1 * y1 + h2 * y2 + h3 * t + h4 * t
    herm = np.clip(herm, np.minimum(y1, y2), np.maximum(y1, y2))
    val = np.where(sh < 0.01, linear, herm)
    return np.where(inside, val, out)


def _load(source):
    """Parsed preset from a path or JSON text -> the first preset object."""
    if isinstance(source, (dict, list)):
        d, where = source, "ParaView preset"
    else:
        text = str(source)
        if text.lstrip().startswith(("[", "{")):
            where = "ParaView preset text"
        else:
            where = f"ParaView preset {text!r}"
            try:
                text = Path(source).read_text()
            except OSError as exc:
                raise ValueError(f"{where}: cannot read it: {exc.strerror or exc}") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where} is not valid JSON: {exc}") from None
    if isinstance(d, list):
        if not d:
            raise ValueError(f"{where} is an empty list: it holds no preset")
        d = d[0]
    if not isinstance(d, dict) or "RGBPoints" not in d:
        raise ValueError(f"{where} has no RGBPoints: export a colour map preset from ParaView "
                         "(a list of objects with RGBPoints and Points)")
    return d, where


def _quads(d, key, where):
    a = np.asarray(d[key], dtype=np.float64)
    if a.ndim != 1 or len(a) < 8 or len(a) % 4:
        raise ValueError(f"{where}: {key} must be a flat list of quadruples (at least 2), "
                         f"got {len(a)} numbers")
    q = a.reshape(-1, 4)
    if not np.isfinite(q).all() or (np.diff(q[:, 0]) < 0).any():
        raise ValueError(f"{where}: {key} needs finite values with increasing x")
    return q


def from_paraview(source, unit_distance=1.0, field_range=None, reading="opacity"):
    """A TransferFunction from a ParaView preset (a path, JSON text, or the
    parsed list/dict).  See the module's docstring; ``reading``: "opacity"
    (VTK's documented meaning) or "attenuation" (what ParaView's projected
    tetrahedra compute, :mod:`.opacity`)."""
    d, where = _load(source)
    rgbq = _quads(d, "RGBPoints", where)
    log = bool(d.get("UseLogScale", False))
    xs = rgbq[:, 0]
    lo, hi = float(xs[0]), float(xs[-1])
    if "Points" in d:
        opq = _quads(d, "Points", where)
        if ((opq[:, 1] < 0) | (opq[:, 1] > 1)).any():
            raise ValueError(f"{where}: opacities in Points must lie in [0, 1]")
    else:
        opq = np.array([[lo, 0.0, 0.5, 0.0], [hi, DEFAULT_PEAK, 0.5, 0.0]])
    # Sample positions: every node of both functions, each opacity interval subdivided.
    pos = [xs, opq[:, 0]]
    for (x1, _, _, _), (x2, _, _, _) in zip(opq[:-1], opq[1:]):
        pos.append(np.linspace(x1, x2, SUBDIVIDE + 1))
    s = np.unique(np.concatenate(pos))
    s = s[np.concatenate([[True], np.diff(s) > 1e-12 * max(abs(hi - lo), 1e-300)])]
    rgb = np.stack([np.interp(s, xs, rgbq[:, c]) for c in (1, 2, 3)], axis=-1)
    a = piecewise_value(s, opq[:, 0], opq[:, 1], opq[:, 2], opq[:, 3])
    tau = extinction(np.clip(a, 0, 1), unit_distance, reading)
    if field_range is not None:
        flo, fhi = (float(v) for v in field_range)
        if not flo < fhi:
            raise ValueError(f"field_range must have lo < hi, got {field_range!r}")
        span = (s[-1] - s[0]) or 1.0
        if log and s[0] > 0 and flo > 0:
            w = (np.log10(s) - np.log10(s[0])) / (np.log10(s[-1]) - np.log10(s[0]) or 1.0)
            s = 10.0 ** (np.log10(flo) + w * (np.log10(fhi) - np.log10(flo)))
        else:
            s = flo + (s - s[0]) / span * (fhi - flo)
    if len(s) < 2:
        raise ValueError(f"{where}: needs at least two distinct x values")
    return TransferFunction(s, np.clip(rgb, 0, 1), tau, scale="log" if log and s[0] > 0 else "linear")


def to_paraview(tf, path=None, unit_distance=1.0, name="tetsprite", reading="opacity"):
    """ParaView preset JSON text of ``tf`` (a list with one preset); with
    ``path``, also written there atomically.  With ``reading="attenuation"``
    the opacities are ``tau * unit_distance`` (clipped to 1)."""
    a = np.minimum(opacity(tf.tau, unit_distance, reading), 1.0)
    preset = {
        "Name": name, "ColorSpace": "RGB", "Creator": "tetsprite",
        "RGBPoints": np.column_stack([tf.s, tf.rgb]).ravel().tolist(),
        "Points": np.column_stack([tf.s, a, np.full(len(a), 0.5), np.zeros(len(a))]).ravel().tolist(),
    }
    if tf.scale == "log":
        preset["UseLogScale"] = 1
    text = json.dumps([preset], indent=1)
    if path is not None:
        from ..output import write_text
        write_text(os.fspath(path), text)
    return text
