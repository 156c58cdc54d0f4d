"""Image output: compositing over a background, PNG and GIF files, image error.

Images are CONTRACT.md's ``(height, width, 4)`` float arrays of premultiplied
``(colour, alpha)``, row 0 at the top.  Files are written atomically: to a
temporary file in the destination folder, then renamed over the target, so
a failed write never leaves a half-written file behind.
"""

import os
from pathlib import Path
from typing import Dict, Sequence, Union

import numpy as np

from ..output import atomic_write

__all__ = ["composite_over", "to_rgb8", "save_png", "save_gif", "image_error"]


def _check_image(image, name="image"):
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 4 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"{name} must be a (height, width, 4) premultiplied RGBA array, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.floating):
        raise ValueError(f"{name} must be a float array (premultiplied RGBA in [0, 1]), got dtype {a.dtype}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _check_background(background):
    bg = np.asarray(background, dtype=np.float64)
    if bg.shape != (3,) or not np.isfinite(bg).all() or (bg < 0).any() or (bg > 1).any():
        raise ValueError(f"background must be 3 floats in [0, 1] (r, g, b), got {background!r}")
    return bg


def composite_over(image: np.ndarray, background: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Premultiplied ``image`` (h, w, 4) float over an opaque ``background``
    colour (3,) in [0, 1]: ``C + (1 - A) * background`` -> (h, w, 3) float64."""
    a = _check_image(image).astype(np.float64)
    bg = _check_background(background)
    return a[..., :3] + (1.0 - a[..., 3:4]) * bg


def to_rgb8(image, background=(0.0, 0.0, 0.0)):
    """:func:`composite_over`, clipped to [0, 1] and rounded to (h, w, 3) uint8."""
    rgb = composite_over(image, background)
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


def save_png(image: np.ndarray, path: Union[str, os.PathLike],
             background: Sequence[float] = (0.0, 0.0, 0.0)) -> Path:
    """Write ``image`` (h, w, 4) float premultiplied RGBA as an 8-bit RGB PNG,
    composited over ``background`` (3,) in [0, 1].  Atomic; returns the Path."""
    from PIL import Image

    rgb = to_rgb8(image, background)
    return atomic_write(path, lambda f: Image.fromarray(rgb).save(f, format="PNG"))


def save_gif(frames, path, duration_ms=100, background=(0.0, 0.0, 0.0), loop=0):
    """Write an animated GIF of ``frames`` (a sequence of (h, w, 4) float
    premultiplied RGBA images of one shape), each shown ``duration_ms``
    milliseconds, looping ``loop`` times (0: forever).  Atomic; returns the Path."""
    from PIL import Image

    frames = list(frames)
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    shape = _check_image(frames[0], "frame 0").shape
    for i, fr in enumerate(frames):
        if _check_image(fr, f"frame {i}").shape != shape:
            raise ValueError(f"frame {i} has shape {np.shape(fr)}, frame 0 has {shape}")
    if not duration_ms > 0:
        raise ValueError(f"duration_ms must be > 0, got {duration_ms!r}")
    images = [Image.fromarray(to_rgb8(fr, background)).quantize(colors=256)
              for fr in frames]

    def write(f):
        images[0].save(f, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(round(duration_ms)), loop=int(loop))

    return atomic_write(path, write)


def image_error(image: np.ndarray, ref: np.ndarray) -> Dict[str, float]:
    """Error of ``image`` against ``ref``, both (h, w, 4) float premultiplied RGBA.

    Returns ``{"rmse_255": float, "max_255": float}``: root-mean-square and
    largest absolute difference over all pixels and all four channels, in
    units of 1/255.
    """
    a = _check_image(image, "image").astype(np.float64)
    b = _check_image(ref, "ref").astype(np.float64)
    if a.shape != b.shape:
        raise ValueError(f"image shape {a.shape} does not match reference shape {b.shape}")
    d = (a - b) * 255.0
    return {"rmse_255": float(np.sqrt(np.mean(d * d))), "max_255": float(np.abs(d).max())}
