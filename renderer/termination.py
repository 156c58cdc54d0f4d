"""Early ray termination between chunks of the front-to-back order.

The order is front to back, so once a pixel's accumulated opacity reaches
``opaque`` whatever lies behind it adds at most ``1 - opaque`` of its
colour.  Between chunks of the order, :class:`EarlyTermination` marks such
pixels in a depth buffer shared with the colour framebuffer (depth 0 where
saturated, 1 elsewhere); the cells are drawn at depth 0.5 with the depth
test on and depth writes off, so the rasteriser rejects their fragments in
saturated pixels before the fragment program runs.

Per frame: ``begin()`` after the clear, ``mark()`` at each chunk boundary,
``end()`` before the read-back.  The mark pass reads the colour texture
through a depth-only framebuffer, so the texture is never sampled while it
is a render target.  An occlusion query counts the saturated pixels; the
depth test stays off (it costs every fragment a depth read) until a mark
finds one, so a scene that never saturates pays only the mark passes.
"""

from typing import List, Tuple

from .shaders import program_sources

__all__ = ["EarlyTermination", "split_runs", "DEFAULT_OPAQUE", "DEFAULT_CHUNK"]

#: Opacity from which a pixel counts as saturated: what it hides is at most
#: 1/4096 of full intensity (0.06/255).
DEFAULT_OPAQUE = 1.0 - 1.0 / 4096.0
#: Cells per chunk of the order between two mark passes.  Each mark is a
#: full-screen pass (about as costly as drawing 20k-60k cells on llvmpipe at
#: 512^2); bench/termination.py's sweep on the 1.25M-cell grid at 512^2 put
#: 262144 (4 marks) ahead of 65536 (19) and 16384 (76).
DEFAULT_CHUNK = 262144
#: Texture unit of the colour buffer in the mark pass (the tet programs use 0-2).
COLOR_UNIT = 7



def split_runs(runs, n_cells: int, chunk: int) -> List[Tuple[int, int, int, bool]]:
    """Runs ``(cls, start, count)`` cut at multiples of ``chunk`` cells.

    Returns ``(cls, start, count, mark_before)`` pieces; ``mark_before`` is
    True for a piece that starts a new chunk (never the first).
    """
    out = []
    for cls, start, count in runs:
        pos, end = int(start), int(start) + int(count)
        while pos < end:
            nxt = min(end, (pos // chunk + 1) * chunk)
            out.append((cls, pos, nxt - pos, pos > 0 and pos % chunk == 0))
            pos = nxt
    return out


class EarlyTermination:
    """The depth buffer, the depth-only framebuffer and the mark program of
    one :class:`~tetsprite.renderer.draw.Renderer`'s colour texture."""

    def __init__(self, ctx, moderngl, color, opaque: float = DEFAULT_OPAQUE):
        if not 0.0 < opaque <= 1.0:
            raise ValueError(f"early termination opacity must lie in (0, 1], got {opaque!r}")
        self.ctx, self.mgl, self.color, self.opaque = ctx, moderngl, color, float(opaque)
        self.depth = ctx.depth_renderbuffer(color.size)
        self.mark_fbo = ctx.framebuffer(depth_attachment=self.depth)
        self.prog = ctx.program(**program_sources("screen.glsl", {"MARK_PASS": True}))
        self.prog["u_color"].value = COLOR_UNIT
        self.prog["u_opaque"].value = self.opaque
        self.vao = ctx.vertex_array(self.prog, [])
        self.query = ctx.query(samples=True)
        #: Mark passes of the last frame and the pixels the last one found saturated.
        self.marks = 0
        self.saturated = 0

    def begin(self, fbo):
        """After ``fbo`` (colour + this depth) is cleared: depth writes off;
        the depth test off until a mark finds a saturated pixel."""
        self.marks = self.saturated = 0
        self.ctx.disable(self.mgl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        fbo.depth_mask = False

    def mark(self, fbo):
        """Write depth 0 where the colour's alpha reached ``opaque``; ``fbo`` is
        bound again afterwards (the caller re-binds its program)."""
        self.marks += 1
        ctx, mgl = self.ctx, self.mgl
        self.mark_fbo.use()
        self.mark_fbo.depth_mask = True
        ctx.disable(mgl.BLEND)
        ctx.enable(mgl.DEPTH_TEST)
        ctx.depth_func = "1"          # always
        self.color.use(location=COLOR_UNIT)
        with self.query:
            self.vao.render(mgl.TRIANGLES, vertices=3)
        self.saturated = int(self.query.samples)
        ctx.depth_func = "<"
        ctx.enable(mgl.BLEND)
        if not self.saturated:
            ctx.disable(mgl.DEPTH_TEST)
        fbo.use()
        fbo.depth_mask = False

    def end(self):
        self.ctx.disable(self.mgl.DEPTH_TEST)

    def release(self):
        for obj in (self.vao, self.prog, self.mark_fbo, self.depth):
            obj.release()
