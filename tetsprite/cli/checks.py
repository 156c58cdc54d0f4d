"""Checks of a command's result before it is written (no GL imported)."""

import numpy as np

from ..errors import TetspriteError
from ..renderer.buffers import format_range

__all__ = ["EmptyImageError", "check_not_empty", "is_empty"]

#: Opacity below which a pixel rounds to the background in an 8-bit image.
_EMPTY_ALPHA = 0.5 / 255


class EmptyImageError(TetspriteError):
    """The rendered image shows nothing (every cell transparent or out of view)."""


def is_empty(image) -> bool:
    """True when ``image`` ((h, w, 4) float premultiplied RGBA) has no pixel
    that would show in an 8-bit PNG."""
    return not bool(np.nanmax(image[..., 3]) >= _EMPTY_ALPHA)


def check_not_empty(images, mesh, field: str, where: str) -> None:
    """Raise :class:`EmptyImageError` naming the field, every field's range and
    the way out, when every image of ``images`` is empty.

    images : list of (h, w, 4) float32; mesh : TetMesh; field : str, the field
    rendered; where : str, the mesh file (named in the message).
    """
    if not all(is_empty(im) for im in images):
        return
    lo, hi = mesh.field_range(field)
    why = ("it is constant, so the automatic transfer function makes every cell transparent"
           if lo == hi else "every cell is transparent under the transfer function or out of "
           "view")
    ranges = "; ".join(f"{k} {format_range(a, b, 4)}" for k, (a, b) in
                       ((k, mesh.field_range(k)) for k in sorted(mesh.fields)))
    raise EmptyImageError(
        f"{where}: the image is empty: field {field!r} ranges over {format_range(lo, hi, 4)} and "
        f"{why} (fields: {ranges}); choose a field with --field, a transfer function with "
        "--tf or a view, or pass --allow-empty to write it anyway")
