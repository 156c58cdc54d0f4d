"""Frame: one rendered image and what it cost."""

import numpy as np

__all__ = ["Frame"]


class Frame:
    """One rendered image and what it cost.

    Attributes
    ----------
    image : (height, width, 4) float32
        Premultiplied RGBA, row 0 at the top, over transparent black.
    timings : dict of str -> float
        Seconds: ``sort``, ``cull``, ``upload``, ``draw`` (GL finished),
        ``readback``, ``total``.
    bytes_uploaded : int
        Bytes sent to the GPU for this frame: the element buffer (4 B per drawn
        cell) and the uniforms.
    n_drawn : int
        Cells in the element buffer after culling.
    n_sprites, n_quads : int
        Cells that fit a point sprite (drawn with the renderer's footprint: the
        sprite or the projection's hull) and cells drawn through the
        geometry-shader quad path.
    n_hull : int
        Of the ``n_sprites``, the cells drawn with the hull footprint.
    n_runs : int
        Draw calls (runs of consecutive cells sharing a program).
    n_culled_tf, n_culled_view : int
        Cells left out: invisible under the transfer function; outside the view.
    camera : the Camera the frame was rendered with.
    statistics : dict or None
        With ``Renderer(statistics=True)``: ``fragments_shaded`` (fragment
        program invocations; None where the driver cannot count them),
        ``fragments_written``, both ``..._per_pixel``, and the early-termination
        ``marks`` (:mod:`tetsprite.renderer.statistics`).
    """

    __slots__ = ("image", "timings", "bytes_uploaded", "n_drawn", "n_sprites", "n_quads",
                 "n_hull", "n_runs", "n_culled_tf", "n_culled_view", "camera", "statistics")

    def __init__(self, **kw):
        unknown = set(kw) - set(self.__slots__)
        if unknown:
            raise TypeError(f"unknown Frame fields: {sorted(unknown)}")
        for k in self.__slots__:
            setattr(self, k, kw.get(k))

    @property
    def bytes_per_tet(self) -> float:
        """Bytes uploaded per drawn cell for this frame."""
        return self.bytes_uploaded / max(self.n_drawn, 1)

    @property
    def is_empty(self) -> bool:
        """True when no pixel has any opacity (everything transparent or culled)."""
        return not bool(np.any(self.image[..., 3] > 0))

    def __repr__(self):
        h, w = self.image.shape[:2]
        t = ", ".join(f"{k}={v * 1e3:.1f}ms" for k, v in self.timings.items())
        return f"Frame({w}x{h}, {self.n_drawn} cells in {self.n_runs} runs, {t})"
