"""Fragment statistics of a frame: what the rasteriser sent to the fragment
stage, and what reached the framebuffer.

With :attr:`Renderer.statistics <tetsprite.renderer.draw.Renderer>` on,
every draw call of a frame runs inside two queries:

* ``GL_FRAGMENT_SHADER_INVOCATIONS_ARB`` (ARB_pipeline_statistics_query,
  core in GL 4.6): fragment-program invocations -- the fragments *shaded*,
  including those the program discards (outside the tetrahedron).  Mesa's
  llvmpipe exposes it; moderngl does not wrap it, so it is called through
  ctypes on the current context.
* ``GL_SAMPLES_PASSED`` (moderngl's occlusion query): fragments written --
  inside the cell, not discarded, not rejected by early termination.

The queries are per draw call (the early-termination mark pass runs its own
occlusion query between calls) and summed.  They cost a little time, so the
mode is off by default and frames timed for a benchmark are rendered without
it.
"""

import ctypes
import ctypes.util
from typing import Dict, Optional

__all__ = ["FragmentCounter", "pipeline_statistics_available"]

GL_FRAGMENT_SHADER_INVOCATIONS = 0x82F4
GL_QUERY_RESULT = 0x8866
_EXTENSION = "GL_ARB_pipeline_statistics_query"


def _gl():
    name = ctypes.util.find_library("OpenGL") or ctypes.util.find_library("GL")
    if not name:
        return None
    try:
        lib = ctypes.CDLL(name)
        fns = {n: getattr(lib, n) for n in ("glGenQueries", "glDeleteQueries", "glBeginQuery",
                                             "glEndQuery", "glGetQueryObjectui64v")}
    except (OSError, AttributeError):
        return None
    fns["glGenQueries"].argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_uint)]
    fns["glDeleteQueries"].argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_uint)]
    fns["glBeginQuery"].argtypes = [ctypes.c_uint, ctypes.c_uint]
    fns["glEndQuery"].argtypes = [ctypes.c_uint]
    fns["glGetQueryObjectui64v"].argtypes = [ctypes.c_uint, ctypes.c_uint,
                                             ctypes.POINTER(ctypes.c_uint64)]
    for f in fns.values():
        f.restype = None
    return fns


def pipeline_statistics_available(ctx) -> bool:
    """True when ``ctx`` (moderngl) offers ARB_pipeline_statistics_query."""
    return _EXTENSION in ctx.extensions and _gl() is not None


class FragmentCounter:
    """Counts the fragments of one frame's draw calls (context current).

    ``with counter:`` around each draw call, ``result(pixels)`` at the end of
    the frame: a dict with ``fragments_shaded`` (None without the
    extension), ``fragments_written`` and both per pixel.
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self._fns = _gl() if pipeline_statistics_available(ctx) else None
        self._id = ctypes.c_uint(0)
        if self._fns is not None:
            self._fns["glGenQueries"](1, ctypes.byref(self._id))
        self._samples = ctx.query(samples=True)
        self.shaded = 0
        self.written = 0

    def reset(self):
        self.shaded = self.written = 0

    def __enter__(self):
        if self._fns is not None:
            self._fns["glBeginQuery"](GL_FRAGMENT_SHADER_INVOCATIONS, self._id)
        self._samples.__enter__()
        return self

    def __exit__(self, *exc):
        self._samples.__exit__(*exc)
        self.written += int(self._samples.samples)
        if self._fns is not None:
            self._fns["glEndQuery"](GL_FRAGMENT_SHADER_INVOCATIONS)
            out = ctypes.c_uint64(0)
            self._fns["glGetQueryObjectui64v"](self._id, GL_QUERY_RESULT, ctypes.byref(out))
            self.shaded += int(out.value)

    def result(self, pixels: int) -> Dict[str, Optional[float]]:
        shaded = self.shaded if self._fns is not None else None
        return {"fragments_shaded": shaded, "fragments_written": self.written,
                "shaded_per_pixel": None if shaded is None else shaded / pixels,
                "written_per_pixel": self.written / pixels}

    def release(self):
        if self._fns is not None and self._id.value:
            self._fns["glDeleteQueries"](1, ctypes.byref(self._id))
            self._id = ctypes.c_uint(0)
        self._samples = None          # moderngl queries have no release()
