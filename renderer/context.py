"""The one place where OpenGL contexts are made, and the guards around them.

:func:`create_context` returns a headless moderngl context on EGL (OpenGL 3.3+
core): Mesa llvmpipe on a machine without a GPU (``LP_NUM_THREADS`` sets its
thread count), the vendor driver where there is one. Everything else in the
renderer receives its context from here.  :func:`current` makes a method run
with its object's context current; :func:`check_error` turns the GL error
state into :class:`GLError`.
"""

import ctypes
import ctypes.util
import functools

from ..errors import TetspriteError

__all__ = ["GLUnavailableError", "GLError", "create_context", "context_info", "max_point_size",
           "current", "check_error"]

_INSTALL_HINT = (
    "tetsprite renders through a headless EGL OpenGL 3.3+ context. Install the "
    "Python side with `pip install moderngl glcontext` and the system side with "
    "Mesa's EGL and llvmpipe (Debian/Ubuntu: `apt-get install libegl1 libgl1 "
    "libegl-mesa0 libgl1-mesa-dri`; Fedora: `dnf install mesa-libEGL mesa-dri-drivers`), "
    "or a GPU driver that provides libEGL. On a machine with several devices, "
    "GLCONTEXT_DEVICE_INDEX picks one.")

# GL enums queried directly (moderngl's ctx.info lists GL_POINT_SIZE_RANGE only).
_GL_ALIASED_POINT_SIZE_RANGE = 0x846D


class GLUnavailableError(TetspriteError, RuntimeError):
    """No OpenGL 3.3+ context could be created (EGL, Mesa or moderngl missing)."""


class GLError(TetspriteError, RuntimeError):
    """OpenGL reported an error, or a GL object could not be made."""


def current(method):
    """Run ``method`` with its object's GL context current (several renderers,
    each with its own context, may live in one process).  The object has
    ``gl_context()`` (the moderngl context) and ``check_alive()`` (raises once
    it was released)."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        self.check_alive()
        with self.gl_context():
            return method(self, *args, **kwargs)
    return wrapper


def check_error(ctx, what):
    """Raise :class:`GLError` naming ``what`` unless ``ctx`` reports GL_NO_ERROR."""
    err = ctx.error
    if err != "GL_NO_ERROR":
        raise GLError(f"{err} after {what}")


def create_context(require=330, device_index=None):
    """A standalone moderngl context on EGL.

    Parameters
    ----------
    require : int
        Minimum OpenGL version, as ``major * 100 + minor * 10`` (330 = 3.3 core).
    device_index : int, optional
        The EGL device to use (default: glcontext's choice, or the
        ``GLCONTEXT_DEVICE_INDEX`` environment variable).

    Returns
    -------
    moderngl.Context

    Raises
    ------
    GLUnavailableError
        moderngl is not installed, EGL cannot be loaded, or the driver offers
        less than ``require``; the message says how to install what is missing.
    """
    try:
        import moderngl
    except ImportError as exc:
        raise GLUnavailableError(f"moderngl is not installed ({exc}). {_INSTALL_HINT}") from exc
    kwargs = {"backend": "egl", "require": int(require)}
    if device_index is not None:
        kwargs["device_index"] = int(device_index)
    try:
        ctx = moderngl.create_standalone_context(**kwargs)
    except Exception as exc:  # glcontext raises plain Exception for a missing libEGL
        raise GLUnavailableError(
            f"cannot create an EGL OpenGL {require // 100}.{(require % 100) // 10} core "
            f"context: {exc}. {_INSTALL_HINT}") from exc
    if ctx.version_code < require:
        version = ctx.info.get("GL_VERSION", "?")
        ctx.release()
        raise GLUnavailableError(
            f"the EGL driver offers OpenGL {version}, tetsprite needs "
            f"{require // 100}.{(require % 100) // 10}. {_INSTALL_HINT}")
    return ctx


def max_point_size(ctx):
    """The largest ``gl_PointSize`` (pixels) the driver rasterises.

    The smaller of ``GL_POINT_SIZE_RANGE`` (what a core profile reports, via
    ``ctx.info``) and ``GL_ALIASED_POINT_SIZE_RANGE`` where the driver answers
    that query; 255 on Mesa llvmpipe.
    """
    sizes = [float(ctx.info.get("GL_POINT_SIZE_RANGE", (1.0, 64.0))[1])]
    aliased = _aliased_point_size_range()
    if aliased is not None and aliased[1] >= 1.0:
        sizes.append(aliased[1])
    return min(sizes)


def _aliased_point_size_range():
    """(lo, hi) of GL_ALIASED_POINT_SIZE_RANGE for the current context, or None."""
    name = ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL")
    if not name:
        return None
    try:
        lib = ctypes.CDLL(name)
        get_floatv, get_error = lib.glGetFloatv, lib.glGetError
    except (OSError, AttributeError):
        return None
    get_floatv.argtypes = [ctypes.c_uint, ctypes.c_void_p]
    get_floatv.restype = None
    get_error.restype = ctypes.c_uint
    while get_error():  # keep the caller's error state out of this query
        pass
    out = (ctypes.c_float * 2)(0.0, 0.0)
    get_floatv(_GL_ALIASED_POINT_SIZE_RANGE, out)
    if get_error():  # not a core-profile enum on every driver
        return None
    return float(out[0]), float(out[1])


def context_info(ctx):
    """A dict describing the context: vendor, renderer, version, point sizes.

    Keys: ``vendor``, ``renderer``, ``version``, ``version_code``,
    ``max_point_size`` (pixels), ``point_size_range`` ((lo, hi) from
    ``GL_POINT_SIZE_RANGE``), ``max_3d_texture_size``, ``max_texture_size``,
    ``software`` (True for llvmpipe/softpipe/swrast).
    """
    info = ctx.info
    renderer = str(info.get("GL_RENDERER", ""))
    return {
        "vendor": str(info.get("GL_VENDOR", "")),
        "renderer": renderer,
        "version": str(info.get("GL_VERSION", "")),
        "version_code": int(ctx.version_code),
        "max_point_size": max_point_size(ctx),
        "point_size_range": tuple(float(x) for x in info.get("GL_POINT_SIZE_RANGE", (1.0, 1.0))),
        "max_3d_texture_size": int(info.get("GL_MAX_3D_TEXTURE_SIZE", 0)),
        "max_texture_size": int(info.get("GL_MAX_TEXTURE_SIZE", 0)),
        "software": any(k in renderer.lower() for k in ("llvmpipe", "softpipe", "swrast")),
    }
