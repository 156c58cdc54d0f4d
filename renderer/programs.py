"""The renderer's GL programs: one per (path, projection, fragment algorithm,
vertex stage, layout, scales), built once per context from
``shaders/tet.glsl`` with ``#define`` lines, and their per-frame uniforms."""

from typing import Dict, Tuple

import numpy as np

from . import buffers, pieces as per_fragment
from .context import GLError
from .cull import HULL, NEAR, SPRITE
from .length_axis import POWER_ALPHA, SATURATED
from .shaders import program_sources

__all__ = ["ProgramCache", "program_key", "uniforms"]

SHADER = "tet.glsl"
_TEXTURE_SHIFT = int(np.log2(buffers.TEXTURE_WIDTH))


def program_key(cls, perspective, fragment, vertex, layout, log_scale, log_length, table=None,
                pieces=0, quadrature=True):
    """A hashable key naming one program: a tuple of (name, value) pairs.

    cls : the cell class of the run (SPRITE draws points; HULL the geometry
    stage's hull footprint; QUAD and NEAR the geometry-shader quad path; NEAR
    cells always take ``planes``).
    table : the scene's PreintegrationTable (its scalar axis: knot array
    size and segment clipping), or None for an even axis without clipping.
    pieces : 0 (the table lookup), or the capacity of the control-point
    arrays of the per-fragment integration (:mod:`.pieces`; no table then).
    quadrature : with pieces, whether the program holds the quadrature
    (:func:`.pieces.needs_quadrature`)."""
    alg = "planes" if cls == NEAR else fragment
    hull = cls == HULL
    pieces = 0 if alg == "null" else int(pieces)
    if pieces:
        table = None
        log_length = False
    warp = 0 if table is None else int(table.warp_size)
    clip = table is not None and table.clip is not None
    return (("quad", cls != SPRITE), ("hull", hull), ("persp", bool(perspective)),
            ("alg", alg),
            ("vertex", vertex), ("layout", layout), ("log_scale", bool(log_scale)),
            ("log_length", bool(log_length)), ("warp", warp), ("clip", clip),
            ("pieces", pieces), ("quadrature", bool(quadrature) if pieces else False))


class ProgramCache:
    """Programs of one GL context, built on first use and kept."""

    def __init__(self, ctx):
        self.ctx = ctx
        self._programs: Dict[Tuple, object] = {}

    def get(self, key):
        """The program for ``key`` (:func:`program_key`); raises GLError naming
        the defines when the driver refuses it."""
        prog = self._programs.get(key)
        if prog is None:
            k = dict(key)
            defines = {
                "PERSPECTIVE": int(k["persp"]),
                "LAYOUT_COMPACT": int(k["layout"] == "compact"),
                "TEXTURE_WIDTH": buffers.TEXTURE_WIDTH,
                "TEXTURE_SHIFT": _TEXTURE_SHIFT,
                "LOG_SCALE": int(k["log_scale"]),
                "LOG_LENGTH": int(k["log_length"]),
                "POWER_ALPHA": repr(float(POWER_ALPHA)),
                "SATURATED": repr(float(SATURATED)),
                "WARP_SIZE": int(k.get("warp", 0)),
                "TABLE_CLIP": int(k.get("clip", False)),
                "QUAD_PATH": True if k["quad"] else None,
                "HULL_PATH": True if k["hull"] else None,
                "VERTEX_NULL": True if k["vertex"] == "null" else None,
                f"ALG_{k['alg'].upper()}": True,
            }
            if k.get("pieces"):
                defines.update(per_fragment.defines(k["pieces"], k.get("quadrature", True)))
            src = program_sources(SHADER, defines, geometry=k["quad"])
            try:
                prog = self.ctx.program(**src)
            except Exception as exc:
                raise GLError(f"building {SHADER} with {defines} failed: {exc}") from exc
            self._programs[key] = prog
        return prog

    def release(self):
        for prog in self._programs.values():
            prog.release()
        self._programs.clear()


def uniforms(prog, frame, table, tf, offset=0.0):
    """Write the per-frame uniforms of ``prog`` for ``frame`` (LocalFrame),
    the pre-integration ``table`` (None: the per-fragment integration, whose
    control-point arrays are written instead) and transfer function ``tf``,
    for scalars uploaded less ``offset`` (the scene's ``field_offset``:
    every uniform in field units is shifted by it in float64 before float32;
    0 on a log scale); returns the bytes written."""
    buffers.check_field_offset(tf.scale, offset)
    w, h = frame.width, frame.height
    sx, sy = frame.sx, frame.sy
    values = {
        "u_origin": tuple(frame.origin),
        "u_right": tuple(frame.right),
        "u_up": tuple(frame.up),
        "u_fwd": tuple(frame.forward),
        "u_viewport": (float(w), float(h)),
        "u_to_window": (0.5 * w / sx, 0.5 * h / sy),
        "u_pix": (2 * sx / w, 2 * sy / h, -sx, -sy),
        "u_zero": 0.0,
        "u_points": 1,
        "u_scalars": 2,
    }
    if table is not None:
        values.update(_table_values(table, tf, offset))
    nbytes = 0
    for name, v in values.items():
        if name in prog:
            prog[name].value = v
            nbytes += 4 * (len(v) if isinstance(v, tuple) else 1)
    if "u_knots" in prog:
        knots = table.warp_uniform(offset).tobytes()
        prog["u_knots"].write(knots)
        nbytes += len(knots)
    if "u_ps" in prog:
        cap = per_fragment.capacity(tf)
        arrays = per_fragment.uniform_arrays(tf, cap, offset=offset)
        for name, arr in zip(("u_ps", "u_pv", "u_pm"), arrays):
            if name in prog:
                prog[name].write(arr.tobytes())
                nbytes += arr.nbytes
    return nbytes


def _table_values(table, tf, offset=0.0):
    """The uniforms of the table lookup, for scalars less ``offset``: name -> value."""
    res_l, res_s = table.res_l, table.res_s
    lo, hi = table.s_range
    a = (res_s - 1) / (res_s * (hi - lo))
    if table.length_axis == "log":
        k = 1.0 / np.log(table.max_length / table.min_length)
        lmap = (k, -np.log(table.min_length) * k)
    else:
        lmap = (1.0 / table.max_length, 0.0)
    return {
        "u_smap": (a, 0.5 / res_s - (lo - offset) * a),
        "u_lmap": (lmap[0], lmap[1], (res_l - 1) / res_l, 0.5 / res_l),
        "u_min_length": float(max(table.min_length, 1e-30)),
        "u_smin": float(10.0 ** lo) if tf.scale == "log" else 0.0,
        "u_clip": _clip(table.clip, offset),
        "u_table": 0,
    }


def _clip(clip, offset=0.0):
    """u_clip: the table's clip interval less ``offset`` as float32-safe
    values (open ends +-1e30)."""
    if clip is None:
        return (-1e30, 1e30)
    return tuple(float(np.clip(v - offset, -1e30, 1e30)) for v in clip)
