"""The look options of ``tetsprite render``: colours, opacity, camera (no GL).

``--tf`` takes a colormap name (any matplotlib name, ``_r`` reversed), a
tetsprite transfer-function ``.json``, a ParaView preset ``.json``, or either
JSON inline.  ``--clim``, ``--opacity``, ``--unit-distance`` and ``--log``
shape a colormap (:func:`tetsprite.renderer.opacity.transfer_function`);
a ParaView preset is rescaled onto ``--clim`` (default: the field's range)
as ParaView applies one, its opacity taken per ``--unit-distance``.
"""

import argparse
import json
import os

import numpy as np

from ..errors import UsageError
from ..sorter.named_views import NAMED_VIEWS
from .args import finite

__all__ = ["add_look_options", "add_camera_options", "clim", "tf_of", "camera_of"]


def clim(text):
    """``"lo,hi"`` -> (lo, hi) floats with lo < hi (an argparse type)."""
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers lo,hi, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise argparse.ArgumentTypeError(f"--clim needs finite lo < hi, got {text!r}")
    return lo, hi


def opacity_arg(text):
    """A curve name or a number in [0, 1] (an argparse type)."""
    try:
        v = float(text)
    except ValueError:
        from ..renderer.opacity import OPACITY_CURVES
        if text not in OPACITY_CURVES + ("ramp", "ramp_r"):
            raise argparse.ArgumentTypeError(
                f"--opacity is a number in [0, 1] or one of {', '.join(OPACITY_CURVES)}; "
                f"got {text!r}") from None
        return text
    if not 0 <= v <= 1:
        raise argparse.ArgumentTypeError(f"--opacity as a number must lie in [0, 1], got {text!r}")
    return v


def positive(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return v


def view(text):
    """A named view (``+x``, ``iso``, ...) or a direction ``x,y,z``."""
    if text.lower() in NAMED_VIEWS:
        return text.lower()
    from .args import vec3
    return vec3(text)


def add_look_options(r):
    r.add_argument("--tf", default="viridis",
                   help="colormap name (any matplotlib name, '_r' reversed), a transfer-function "
                        ".json, a ParaView preset .json, or either as inline JSON")
    r.add_argument("--clim", type=clim, metavar="LO,HI",
                   help="colour range (default: the field's range; for a time series over "
                        "every step, so that a movie does not flicker)")
    r.add_argument("--opacity", type=opacity_arg, default="linear",
                   help="opacity per --unit-distance over the colour range: a curve (linear, "
                        "linear_r, flat, sigmoid, geom; a named curve peaks at 0.95) or a "
                        "number in [0, 1] (flat)")
    r.add_argument("--unit-distance", type=positive, metavar="D",
                   help="distance (mesh units) over which --opacity applies, as ParaView's "
                        "Scalar Opacity Unit Distance (default: a quarter of the bounding-box diagonal)")
    r.add_argument("--opacity-reading", choices=["opacity", "attenuation"], default="opacity",
                   help="opacity: a is accumulated over --unit-distance (VTK's definition, "
                        "tau = -ln(1-a)/D); attenuation: tau = a/D, what ParaView's projected "
                        "tetrahedra draw for unstructured grids")
    r.add_argument("--log", action="store_true", help="colours and opacity linear in log10 "
                                                      "of the field")


def add_camera_options(r):
    g = r.add_mutually_exclusive_group()
    g.add_argument("--view", type=view, metavar="DIR",
                   help=f"orthographic view framing the mesh: a direction x,y,z or a named "
                        f"view ({', '.join(NAMED_VIEWS)}; '+x' looks along +x)")
    g.add_argument("--eye", type=_vec3, help="perspective eye point x,y,z")
    g.add_argument("--azimuth", type=finite, help="orbit view: degrees about +y (with --elevation)")
    r.add_argument("--target", type=_vec3, help="perspective: the point looked at (default: the "
                                                "bounding-box centre; needs --eye)")
    r.add_argument("--fov", type=finite, default=30.0, help="perspective: vertical field of view, degrees")
    r.add_argument("--elevation", type=finite, help="orbit view: degrees towards +y (alone: "
                                                   "azimuth 0)")
    r.add_argument("--zoom", type=positive, default=1.0, help="magnification (2: half the view)")
    r.add_argument("--up", type=_vec3, help="up vector x,y,z (default: the view's own)")
    r.add_argument("--roll", type=finite, default=0.0,
                   help="degrees to turn the picture counter-clockwise about the view direction")


def _vec3(text):
    from .args import vec3
    return vec3(text)


def _preset_json(spec):
    """Parsed JSON of ``spec`` (inline text or a .json file), or None for a name."""
    text = spec.strip()
    if text.startswith(("{", "[")):
        where = "--tf (inline JSON)"
    elif os.path.exists(spec) and not os.path.isfile(spec):
        raise ValueError(f"--tf {spec!r} is not a regular file: give a colormap name, a "
                         "transfer-function .json or inline JSON")
    elif spec.lower().endswith(".json") or os.path.isfile(spec):
        where = f"--tf {spec!r}"
        try:
            with open(spec, encoding="utf-8") as f:
                text = f.read()
        except OSError as exc:
            raise ValueError(f"{where}: cannot read it: {exc.strerror or exc}") from None
    else:
        return None, None
    try:
        return json.loads(text), where
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where} is not valid JSON: {exc}") from None


def tf_of(args, mesh, values_range):
    """(TransferFunction, clim) of the look options for ``mesh`` whose field
    spans ``values_range`` (the whole series for a time series)."""
    from ..plotting import color_range, default_unit_distance, look
    from ..renderer.paraview import from_paraview, is_paraview_json
    from ..renderer.transfer import TransferFunction
    d, where = _preset_json(args.tf)
    if d is None:
        tf, lim, _ = look(mesh, values_range, cmap=args.tf, clim=args.clim, opacity=args.opacity,
                          unit_distance=args.unit_distance, log_scale=args.log,
                          reading=args.opacity_reading)
        return tf, lim
    lim = color_range(values_range, args.clim, args.log)
    unit = args.unit_distance or default_unit_distance(mesh)
    if is_paraview_json(d):
        return from_paraview(d, unit_distance=unit, field_range=lim,
                             reading=args.opacity_reading), lim
    try:
        tf = TransferFunction.from_json(json.dumps(d))
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return tf, lim


def camera_of(args, mesh, width, height):
    """The camera the options name (one of --view, --eye, --azimuth/--elevation,
    or CONTRACT.md's default view), then --zoom, --up, --roll."""
    from ..sorter.named_views import adjust, named_view
    from ..sorter.view import Camera, default_up
    if args.target is not None and args.eye is None:
        raise UsageError("--target needs --eye (a perspective view)")
    if args.eye is not None:
        target = args.target if args.target is not None else mesh.bounds.mean(axis=0)
        cam = Camera.perspective(args.eye, target, default_up(np.subtract(target, args.eye)),
                                 args.fov)
    elif isinstance(args.view, str):
        cam = named_view(mesh, args.view, aspect=width / height)
    elif args.view is not None:
        cam = Camera.framing(mesh, view_dir=args.view, aspect=width / height)
    elif args.azimuth is not None or args.elevation is not None:
        cam = Camera.orbit(mesh, args.azimuth or 0.0, args.elevation or 0.0)
    else:
        cam = Camera.default(mesh)
    return adjust(cam, zoom=args.zoom, up=args.up, roll=args.roll)
