"""Check that the GL driver samples a pre-integration table as uploaded.

Some drivers accept a large 3D texture without any GL error and then sample
garbage from it (llvmpipe with a 512 x 512 x 64 RGBA32F table).  After each
upload, :meth:`TableProbe.verify` samples a few texel centres (corners and a
fixed spread inside) with the same ``texture()`` call and filter the tet
program uses, into a small float framebuffer, and compares them with the
uploaded values; a table the driver cannot hold raises
:class:`TableTooLargeError` instead of rendering a wrong image.
"""

import numpy as np

from ..errors import TetspriteError
from .shaders import program_sources

__all__ = ["TableTooLargeError", "TableProbe", "check_table_size"]

N_PROBES = 32



class TableTooLargeError(TetspriteError, ValueError):
    """The GL driver cannot hold or sample a pre-integration table of this size."""


def _hint(shape, nbytes, renderer):
    return (f"the pre-integration table of {shape[0]}x{shape[1]}x{shape[2]} texels "
            f"({nbytes / 2**20:.0f} MiB) is not usable on {renderer}; "
            "pass a smaller Renderer(table_res=(res_s, res_l)), e.g. (256, 64)")


def check_table_size(shape, nbytes, info):
    """Raise :class:`TableTooLargeError` where ``shape`` exceeds the driver's
    GL_MAX_3D_TEXTURE_SIZE (``info``: :func:`~tetsprite.renderer.context.context_info`)."""
    limit = int(info.get("max_3d_texture_size") or 0)
    if limit and max(shape) > limit:
        raise TableTooLargeError(_hint(shape, nbytes, info.get("renderer", "this GL driver"))
                                 + f" (GL_MAX_3D_TEXTURE_SIZE is {limit})")


def _probe_texels(shape):
    """(N_PROBES, 3) int texel indices: the 8 corners, then a fixed spread."""
    corners = np.array([[(k >> a & 1) * (shape[a] - 1) for a in range(3)] for k in range(8)])
    rng = np.random.default_rng(12345)
    inner = np.stack([rng.integers(0, n, N_PROBES - 8) for n in shape], axis=1)
    return np.concatenate([corners, inner])


class TableProbe:
    """The probe program and its small framebuffer, made once per context
    (a framebuffer released while bound leaves the context in error)."""

    def __init__(self, ctx, mgl, info):
        self.ctx, self.mgl, self.info = ctx, mgl, info
        self.prog = ctx.program(**program_sources("screen.glsl", {"TABLE_PROBE": True,
                                                                   "N_PROBES": N_PROBES}))
        self.prog["u_table"].value = 0
        self.out = ctx.texture((N_PROBES, 1), 4, dtype="f4")
        self.fbo = ctx.framebuffer(color_attachments=[self.out])
        self.vao = ctx.vertex_array(self.prog, [])

    def verify(self, tex, data):
        """Sample ``tex`` (a 3D texture of ``data`` (res_l, res_s, res_s, 4)) at
        probe texel centres; raise :class:`TableTooLargeError` on a mismatch.
        Leaves blending and the depth test off and this framebuffer bound
        (each frame sets its own state)."""
        ctx, mgl = self.ctx, self.mgl
        shape = tex.size                           # (w, h, d) = (res_s, res_s, res_l)
        idx = _probe_texels(shape)
        coords = (idx + 0.5) / np.array(shape, dtype=np.float64)
        want = data[idx[:, 2], idx[:, 1], idx[:, 0]].astype(np.float64)
        self.prog["u_coords"].write(coords.astype(np.float32).tobytes())
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(mgl.BLEND | mgl.DEPTH_TEST)
        ctx.viewport = (0, 0, N_PROBES, 1)
        tex.use(location=0)
        self.vao.render(mgl.TRIANGLES, vertices=3)
        got = np.frombuffer(self.fbo.read(components=4, dtype="f4"), np.float32)
        got = got.reshape(N_PROBES, 4)
        rel = 1e-3 if data.dtype == np.float16 else 1e-5
        if not np.all(np.abs(got - want) <= rel * np.maximum(np.abs(want), 1.0)):
            raise TableTooLargeError(_hint(shape, data.nbytes, self.info.get("renderer", "this GL driver"))
                                     + " (its texels sample back wrong)")

    def release(self):
        for obj in (self.vao, self.fbo, self.out, self.prog):
            obj.release()
