"""Transfer functions and their pre-integration (data only, no OpenGL).

A :class:`TransferFunction` maps a field value to an RGB colour ``c`` in
[0, 1]^3 and an extinction coefficient ``tau >= 0`` (per unit length, mesh
units), piecewise linearly between control points and held constant outside
them (CONTRACT.md).  With ``scale="log"`` it is piecewise linear in
``log10(s)`` instead of ``s``.

Two engines integrate the emission-absorption model along a ray segment on
which the field varies linearly: :meth:`TransferFunction.segment` (the exact
one of :mod:`tetsprite.renderer.segments`, behind the exact reference
renderer) and :meth:`TransferFunction.preintegrate` (the table the GPU looks
up, :mod:`tetsprite.renderer.preintegration`).  Functions are saved and read
as JSON (:meth:`TransferFunction.to_json`, :meth:`TransferFunction.from_json`).
"""

import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from ..sorter.arrays import readonly
from .preintegration import PreintegrationTable, preintegrate as _preintegrate
from .colormaps import colormap_colors as _colormap_colors
from .segments import SegmentIntegrator

__all__ = ["TransferFunction", "PreintegrationTable", "COLORMAPS"]

_FORMAT = "tetsprite-transfer-function"
#: Colormap names the command line and the viewer offer (any matplotlib name
#: works too, reversed ``_r`` names included; see :mod:`.colormaps`).
COLORMAPS = ("viridis", "inferno", "magma", "plasma", "cividis", "turbo", "gray", "coolwarm",
             "jet")


class TransferFunction:
    """Piecewise linear colour and extinction over a scalar field.

    Parameters
    ----------
    s : (k,) float, k >= 2, strictly increasing
        Control points, in field units (``> 0`` for ``scale="log"``).
    rgb : (k, 3) float in [0, 1]
        Colour at each control point.
    tau : (k,) float >= 0
        Extinction coefficient at each control point, per unit length (mesh units).
    scale : {"linear", "log"}
        The axis on which the function is linear between control points:
        ``s`` itself or ``log10(s)``.

    Evaluation (:meth:`evaluate`) maps a value ``v`` to ``u = coordinate(v)``
    (``v``, or ``log10(max(v, s[0]))`` on a log scale, so values <= 0 take the
    first control point's colour and extinction) and interpolates linearly in
    ``u`` between the control coordinates ``coordinate(s)``, holding the end
    values outside them.  Everything is float64.
    """

    def __init__(self, s, rgb, tau, scale="linear"):
        s = np.array(s, dtype=np.float64)
        rgb = np.array(rgb, dtype=np.float64)
        tau = np.array(tau, dtype=np.float64)
        if s.ndim != 1 or len(s) < 2:
            raise ValueError(f"s must be a 1-D array of at least 2 control points, got shape {s.shape}")
        k = len(s)
        if rgb.shape != (k, 3):
            raise ValueError(f"rgb must have shape ({k}, 3) to match s, got {rgb.shape}")
        if tau.shape != (k,):
            raise ValueError(f"tau must have shape ({k},) to match s, got {tau.shape}")
        for name, a in (("s", s), ("rgb", rgb), ("tau", tau)):
            if not np.isfinite(a).all():
                raise ValueError(f"{name} contains NaN or infinite values")
        if not (np.diff(s) > 0).all():
            i = int(np.flatnonzero(np.diff(s) <= 0)[0])
            raise ValueError(f"s must be strictly increasing: s[{i}] = {s[i]!r} >= s[{i + 1}] = {s[i + 1]!r}")
        if (rgb < 0).any() or (rgb > 1).any():
            raise ValueError("rgb values must lie in [0, 1]")
        if (tau < 0).any():
            i = int(np.flatnonzero(tau < 0)[0])
            raise ValueError(f"tau must be >= 0: tau[{i}] = {tau[i]!r}")
        if scale not in ("linear", "log"):
            raise ValueError(f"scale must be 'linear' or 'log', got {scale!r}")
        if scale == "log" and s[0] <= 0:
            raise ValueError(f"a log-scale transfer function needs control points > 0, got s[0] = {s[0]!r}")
        self._scale = scale
        self._s, self._rgb, self._tau = readonly(s), readonly(rgb), readonly(tau)
        w = np.log10(s) if scale == "log" else s.copy()
        if not (np.diff(w) > 0).all():
            raise ValueError("control points too close together to separate in log10")
        self._w = readonly(w)
        self._v = np.concatenate([rgb, tau[:, None]], axis=1)          # (k, 4): r, g, b, tau
        self._integrator = None

    # --------------------------------------------------------------- basics
    @property
    def s(self):
        """(k,) float64 control points (field units)."""
        return self._s

    @property
    def rgb(self):
        """(k, 3) float64 control colours."""
        return self._rgb

    @property
    def tau(self):
        """(k,) float64 control extinction coefficients."""
        return self._tau

    @property
    def scale(self):
        return self._scale

    @property
    def tau_max(self):
        return float(self._tau.max())

    def coordinate(self, values):
        """Field values (...) -> the axis the function is linear on (...) float64:
        the values themselves, or ``log10(max(values, s[0]))`` on a log scale."""
        v = np.asarray(values, dtype=np.float64)
        if self._scale == "log":
            return np.log10(np.maximum(v, self._s[0]))
        return v.copy()

    @property
    def coordinate_range(self):
        """(lo, hi): the control points' coordinates ``coordinate(s[0]), coordinate(s[-1])``."""
        return float(self._w[0]), float(self._w[-1])

    def evaluate(self, values):
        """Colour and extinction at field ``values`` (...) float.

        Returns rgb (..., 3) float64 and tau (...) float64.
        """
        u = self.coordinate(values)
        out = np.stack([np.interp(u, self._w, self._v[:, c]) for c in range(4)], axis=-1)
        return out[..., :3], out[..., 3]

    def support(self):
        """The field interval ``(lo, hi)`` outside which ``tau`` is exactly 0:
        ``lo = s[i - 1]`` where ``tau[i]`` is the first non-zero control value
        (``-inf`` when it is ``tau[0]``, held constant below ``s[0]``), and
        ``hi`` likewise from the end; None when ``tau`` is 0 everywhere.
        Returns two floats (field units) or None."""
        nz = np.flatnonzero(self._tau > 0)
        if not len(nz):
            return None
        i, j = int(nz[0]), int(nz[-1])
        lo = -math.inf if i == 0 else float(self._s[i - 1])
        hi = math.inf if j == len(self._s) - 1 else float(self._s[j + 1])
        return lo, hi

    def transparent(self, lo, hi):
        """True where ``tau`` is exactly 0 on the whole field interval [lo, hi].

        lo, hi : (...) float, ``lo <= hi`` (e.g. a cell's smallest and largest
        vertex value; the field inside a tet never leaves that interval).
        Returns (...) bool.  Such a cell contributes nothing to an image.
        """
        lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64))
        zero = self._tau == 0
        # Runs of consecutive zero control points, as field intervals.
        edges = np.diff(np.concatenate([[0], zero.astype(np.int8), [0]]))
        first, last = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        run_lo = self._s[first].copy()
        run_hi = self._s[last].copy()
        run_lo[first == 0] = -np.inf
        run_hi[last == len(self._s) - 1] = np.inf
        out = np.zeros(lo.shape, dtype=bool)
        if len(first):
            i = np.searchsorted(run_lo, lo, side="right") - 1
            ok = i >= 0
            out = ok & (hi <= run_hi[np.maximum(i, 0)])
        point = lo == hi
        if point.any():
            out = out | (point & (self.evaluate(lo)[1] == 0))
        return out

    # --------------------------------------------------------------- constructors
    @classmethod
    def from_colormap(cls, name="viridis", field_range=(0.0, 1.0), tau_max=1.0, opacity="ramp",
                      scale="linear", n=None, band_center=0.5, band_width=0.1):
        """A transfer function from a named colormap.

        Parameters
        ----------
        name : str, a colormap name (:func:`.colormaps.colormap_colors`):
            viridis and gray (and their ``_r`` reversals) are built in; any
            other matplotlib name needs matplotlib.
        field_range : (lo, hi) float
            Field values of the first and last control points (``lo > 0`` for log).
        tau_max : float >= 0 or None
            Largest extinction coefficient (per unit length, mesh units;
            None: 1.0).  A good value is a few times 1 / (mesh size).
        opacity : "ramp" | "flat" | "band" | (n,) float in [0, 1]
            ramp: tau rises linearly from 0 at ``lo`` to ``tau_max`` at ``hi``;
            flat: ``tau_max`` everywhere; band: ``tau_max`` on
            ``[band_center - band_width / 4, band_center + band_width / 4]``,
            falling linearly to 0 at ``band_center -+ band_width / 2`` and 0
            elsewhere (positions are fractions of the coordinate axis, log10 for
            log scale); an array: ``tau_max`` times its values at the ``n``
            evenly spaced control points.
        scale : {"linear", "log"}
        n : int >= 2, optional
            Number of evenly spaced control points (default 16, or the length
            of an opacity array); "band" adds the band's four corners.
        """
        lo, hi = (float(v) for v in field_range)
        if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
            raise ValueError(f"field_range must be finite with lo < hi, got {field_range!r}")
        if scale == "log" and lo <= 0:
            raise ValueError(f"a log scale needs field_range > 0, got {field_range!r}")
        tau_max = 1.0 if tau_max is None else float(tau_max)
        if not np.isfinite(tau_max) or tau_max < 0:
            raise ValueError(f"tau_max must be a finite number >= 0, got {tau_max!r}")
        profile = None
        if not isinstance(opacity, str):
            profile = np.asarray(opacity, dtype=np.float64)
            if profile.ndim != 1 or len(profile) < 2:
                raise ValueError(f"an opacity array must be 1-D with >= 2 values, got shape {profile.shape}")
            if not np.isfinite(profile).all() or (profile < 0).any() or (profile > 1).any():
                raise ValueError("opacity array values must lie in [0, 1]")
            if n is not None and n != len(profile):
                raise ValueError(f"opacity array has {len(profile)} values but n = {n}")
            n = len(profile)
        elif opacity not in ("ramp", "flat", "band"):
            raise ValueError(f"opacity must be 'ramp', 'flat', 'band' or an array, got {opacity!r}")
        n = 16 if n is None else int(n)
        if n < 2:
            raise ValueError(f"n must be >= 2, got {n}")
        x = np.linspace(0.0, 1.0, n)
        if profile is None and opacity == "band":
            c, w = float(band_center), float(band_width)
            if not 0 <= c <= 1 or not 0 < w <= 1:
                raise ValueError(f"need band_center in [0, 1] and band_width in (0, 1], got {c}, {w}")
            corners = np.clip([c - w / 2, c - w / 4, c + w / 4, c + w / 2], 0, 1)
            x = np.unique(np.concatenate([x, corners]))
            x = x[np.concatenate([[True], np.diff(x) > 1e-9])]
            t = tau_max * np.interp(x, [c - w / 2, c - w / 4, c + w / 4, c + w / 2], [0, 1, 1, 0],
                                    left=0.0, right=0.0)
        elif profile is not None:
            t = tau_max * profile
        elif opacity == "ramp":         # a string here (profile is None)
            t = tau_max * x
        else:
            t = np.full(n, tau_max)
        if scale == "log":
            a, b = math.log10(lo), math.log10(hi)
            s = 10.0 ** (a + x * (b - a))
        else:
            s = lo + x * (hi - lo)
        s[0], s[-1] = lo, hi
        return cls(s, _colormap_colors(name, x), t, scale=scale)

    # --------------------------------------------------------------- ParaView presets
    @classmethod
    def from_paraview(cls, source, unit_distance=1.0, field_range=None, reading="opacity"):
        """Read a ParaView colour-map preset (path, JSON text, or parsed JSON):
        colours from ``RGBPoints``, opacity per ``unit_distance`` from
        ``Points`` (extinction ``-ln(1 - a) / unit_distance``), optionally
        rescaled onto ``field_range``; ``reading="attenuation"`` takes the
        opacity as ParaView's projected tetrahedra do (``a / unit_distance``;
        :mod:`tetsprite.renderer.paraview`)."""
        from .paraview import from_paraview
        return from_paraview(source, unit_distance=unit_distance, field_range=field_range,
                             reading=reading)

    def to_paraview(self, path=None, unit_distance=1.0, name="tetsprite", reading="opacity"):
        """ParaView preset JSON of this function (opacity ``1 - exp(-tau *
        unit_distance)``, or ``tau * unit_distance`` with ``reading=
        "attenuation"``); with ``path``, also written there atomically."""
        from .paraview import to_paraview
        return to_paraview(self, path, unit_distance=unit_distance, name=name, reading=reading)

    # --------------------------------------------------------------- serialisation
    def to_dict(self):
        return {"format": _FORMAT, "version": 1, "scale": self._scale, "s": self._s.tolist(),
                "rgb": self._rgb.tolist(), "tau": self._tau.tolist()}

    def to_json(self, path=None):
        """JSON text of this function; with ``path``, also written there atomically."""
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            from ..output import write_text
            write_text(path, text)
        return text

    @classmethod
    def from_json(cls, text_or_path):
        """Read :meth:`to_json` output: JSON text, or a path to a file holding it.

        A mapping with ``"colormap"`` instead of control points is passed to
        :meth:`from_colormap`, e.g. ``{"colormap": "inferno", "field_range":
        [0, 1], "tau_max": 20, "opacity": "band"}``.
        """
        where = "transfer function text"
        if isinstance(text_or_path, (str, os.PathLike)) and not str(text_or_path).lstrip().startswith("{"):
            where = f"transfer function file {str(text_or_path)!r}"
            if os.path.exists(text_or_path) and not os.path.isfile(text_or_path):
                raise ValueError(f"{where} is not a regular file")
            text = Path(text_or_path).read_text()
        else:
            text = str(text_or_path)
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"{where} is not valid JSON: {e}") from None
        if not isinstance(d, dict):
            raise ValueError(f"{where} must hold a JSON object")
        if "colormap" in d:
            kw = {k: v for k, v in d.items() if k not in ("colormap", "format", "version")}
            try:
                return cls.from_colormap(d["colormap"], **kw)
            except (TypeError, ValueError) as e:
                raise ValueError(f"{where}: {e}") from None
        missing = [k for k in ("s", "rgb", "tau") if k not in d]
        if missing:
            raise ValueError(f"{where} lacks {', '.join(missing)} (or a 'colormap' entry)")
        try:
            return cls(d["s"], d["rgb"], d["tau"], scale=d.get("scale", "linear"))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{where}: {e}") from None

    def key(self):
        """A stable 16-hex-digit hash of the function (same function -> same key)."""
        canon = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()[:16]

    def __eq__(self, other):
        if not isinstance(other, TransferFunction):
            return NotImplemented
        return (self._scale == other._scale and np.array_equal(self._s, other._s)
                and np.array_equal(self._rgb, other._rgb) and np.array_equal(self._tau, other._tau))

    def __hash__(self):
        return hash(self.key())

    def __repr__(self):
        return (f"TransferFunction({len(self._s)} control points, scale={self._scale!r}, "
                f"s in [{self._s[0]:.6g}, {self._s[-1]:.6g}], tau_max={self.tau_max:.6g})")

    # --------------------------------------------------------------- integrals
    @property
    def integrator(self):
        """The :class:`~tetsprite.renderer.segments.SegmentIntegrator` of this function."""
        if self._integrator is None:
            self._integrator = SegmentIntegrator(self)
        return self._integrator

    def integrate(self, s_front, s_back, length, n=6, depth_step=0.5):
        """Colour (k, 3) and optical depth (k,) of ray segments:
        :meth:`SegmentIntegrator.integrate <tetsprite.renderer.segments.SegmentIntegrator.integrate>`."""
        return self.integrator.integrate(s_front, s_back, length, n=n, depth_step=depth_step)

    def segment(self, s_front, s_back, length, n=6):
        """Emission-absorption integral of ray segments, (k, 4) float64
        premultiplied ``(colour, alpha)``:
        :meth:`SegmentIntegrator.segment <tetsprite.renderer.segments.SegmentIntegrator.segment>`."""
        return self.integrator.segment(s_front, s_back, length, n=n)

    def antiderivative(self, sigma):
        """F(sigma) = integral from s[0] to sigma of (r tau, g tau, b tau, tau)
        over the field value, (..., 4) float64 (the table's building block)."""
        return self.integrator.antiderivative(sigma)

    def preintegrate(self, res_s=128, res_l=64, max_length=None, length_axis="log",
                     min_length=None, s_range=None, n_steps=None, axis="uniform"):
        """The 3D pre-integration table ``(s_front, s_back, length) -> RGBA``:
        a :class:`renderer.preintegration.PreintegrationTable`; see
        :func:`renderer.preintegration.preintegrate` for the parameters."""
        return _preintegrate(self, res_s, res_l, max_length, length_axis, min_length, s_range,
                             n_steps, axis)
