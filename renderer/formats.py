"""Images and movies written by file extension (atomically, via tetsprite.output).

==========  ==================================================================
``.png``    8-bit RGB over the background, or RGBA with ``transparent=True``
            (straight alpha: colour divided by opacity)
``.jpg``    8-bit RGB over the background (quality 95)
``.npy``    CONTRACT.md's image itself: (H, W, 4) float32 premultiplied RGBA
``.gif``    a movie: 8-bit palette frames, ``1000 / fps`` ms each, looping
``.mp4``    a movie: H.264 through imageio-ffmpeg (``pip install tetsprite[movie]``)
==========  ==================================================================

Any other extension is refused with :class:`OutputFormatError` before anything
is rendered (call :func:`check_output` first).
"""

import io
import os
import shutil
import tempfile

import numpy as np

from ..errors import TetspriteError
from ..output import atomic_write, write_npy
from .image import to_rgb8

__all__ = ["IMAGE_EXTS", "MOVIE_EXTS", "OutputFormatError", "check_output", "save_image",
           "MovieWriter", "rgba8", "is_movie"]

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".npy")
MOVIE_EXTS = (".gif", ".mp4")
MOVIE_HINT = "pip install tetsprite[movie]"


class OutputFormatError(TetspriteError, ValueError):
    """An output file name whose extension tetsprite cannot write."""


def _ext(path):
    return os.path.splitext(os.fspath(path))[1].lower()


def is_movie(path):
    return _ext(path) in MOVIE_EXTS


def check_output(path, movie=None):
    """Refuse an output name tetsprite cannot write (before any work).

    movie : None (either kind), True (must be .gif/.mp4), False (an image).
    Returns the lower-case extension.
    """
    ext = _ext(path)
    allowed = {None: IMAGE_EXTS + MOVIE_EXTS, True: MOVIE_EXTS, False: IMAGE_EXTS}[movie]
    if ext not in allowed:
        what = {None: "an image or a movie", True: "a movie", False: "an image"}[movie]
        raise OutputFormatError(
            f"output {os.fspath(path)!r}: cannot write {ext or 'a file without an extension'} as "
            f"{what}; use one of {', '.join(allowed)}")
    if ext == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise OutputFormatError(f"output {os.fspath(path)!r}: writing .mp4 needs "
                                    f"imageio-ffmpeg: `{MOVIE_HINT}` (or write .gif)") from None
    folder = os.path.dirname(os.fspath(path)) or "."
    if not os.path.isdir(folder):
        raise OutputFormatError(f"output {os.fspath(path)!r}: folder {folder!r} does not exist")
    return ext


def rgba8(image):
    """Premultiplied (h, w, 4) float -> (h, w, 4) uint8 with straight alpha
    (colour divided by opacity, as PNG expects)."""
    a = np.asarray(image, dtype=np.float64)
    alpha = np.clip(a[..., 3:4], 0.0, 1.0)
    rgb = np.where(alpha > 0, a[..., :3] / np.maximum(alpha, 1e-12), 0.0)
    out = np.concatenate([np.clip(rgb, 0, 1), alpha], axis=-1)
    return np.round(out * 255.0).astype(np.uint8)


def save_image(image, path, background=(0.0, 0.0, 0.0), transparent=False):
    """Write one image (h, w, 4) float premultiplied RGBA to ``path`` by its
    extension (:data:`IMAGE_EXTS`).  Atomic; returns the Path."""
    ext = check_output(path, movie=False)
    if ext == ".npy":
        return write_npy(path, np.ascontiguousarray(image, dtype=np.float32))
    from PIL import Image
    if transparent:
        if ext != ".png":
            raise OutputFormatError(f"output {os.fspath(path)!r}: a transparent background "
                                    "needs .png (or .npy, which keeps the opacity)")
        pic = Image.fromarray(rgba8(image), mode="RGBA")
    else:
        pic = Image.fromarray(to_rgb8(image, background))
    fmt, opts = ("PNG", {}) if ext == ".png" else ("JPEG", {"quality": 95})
    return atomic_write(path, lambda f: pic.save(f, format=fmt, **opts))


def png_bytes(image, background=None):
    """PNG file content of ``image``: over ``background`` (3,), or with its
    opacity (RGBA) when ``background`` is None."""
    from PIL import Image
    buf = io.BytesIO()
    pic = Image.fromarray(rgba8(image), mode="RGBA") if background is None \
        else Image.fromarray(to_rgb8(image, background))
    pic.save(buf, format="PNG")
    return buf.getvalue()


class MovieWriter:
    """Frames to one ``.gif`` or ``.mp4`` file, added one at a time::

        with MovieWriter("spin.mp4", fps=24) as movie:
            for image in images:          # (h, w, 4) float premultiplied
                movie.add(image)

    The file appears (atomically) when the block ends without an error; an
    error leaves no file.  GIF frames are kept as 8-bit palette images until
    then; MP4 frames stream to ffmpeg (writing into a temporary folder beside
    nothing the user sees).  MP4 frame sizes are rounded up to even numbers
    (H.264 needs them) by padding with the background.
    """

    def __init__(self, path, fps=10.0, background=(0.0, 0.0, 0.0)):
        self.path = os.fspath(path)
        self.ext = check_output(path, movie=True)
        self.fps = float(fps)
        if not self.fps > 0:
            raise OutputFormatError(f"fps must be > 0, got {fps!r}")
        self.background = background
        self.n_frames = 0
        self._shape = None
        self._gif = []
        self._tmp = self._ffmpeg = None

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is None:
            self.close()
        else:
            self.abort()

    def add(self, image):
        """Append one frame: (h, w, 4) float premultiplied RGBA, all of one shape."""
        rgb = to_rgb8(image, self.background)
        if self._shape is None:
            self._shape = rgb.shape
        elif rgb.shape != self._shape:
            raise ValueError(f"frame {self.n_frames} has shape {rgb.shape[:2]}, "
                             f"the first had {self._shape[:2]}")
        if self.ext == ".gif":
            from PIL import Image
            self._gif.append(Image.fromarray(rgb).quantize(colors=256))
        else:
            h, w = rgb.shape[:2]
            if h % 2 or w % 2:
                bg = np.round(np.clip(np.asarray(self.background), 0, 1) * 255).astype(np.uint8)
                pad = np.empty((h + h % 2, w + w % 2, 3), dtype=np.uint8)
                pad[:] = bg
                pad[:h, :w] = rgb
                rgb = pad
            if self._ffmpeg is None:
                import imageio_ffmpeg
                self._tmp = tempfile.mkdtemp(prefix="tetsprite-movie-")
                self._ffmpeg = imageio_ffmpeg.write_frames(
                    os.path.join(self._tmp, "movie.mp4"), (rgb.shape[1], rgb.shape[0]),
                    fps=self.fps, quality=8, macro_block_size=1, pix_fmt_out="yuv420p",
                    ffmpeg_log_level="error")
                self._ffmpeg.send(None)
            self._ffmpeg.send(np.ascontiguousarray(rgb))
        self.n_frames += 1

    def close(self):
        """Finish the file (atomically); returns its Path."""
        if self.n_frames == 0:
            self.abort()
            raise ValueError(f"{self.path}: a movie needs at least one frame")
        try:
            if self.ext == ".gif":
                frames = self._gif
                ms = int(round(1000.0 / self.fps))
                return atomic_write(self.path, lambda f: frames[0].save(
                    f, format="GIF", save_all=True, append_images=frames[1:], duration=ms, loop=0))
            self._ffmpeg.close()
            self._ffmpeg = None
            src = os.path.join(self._tmp, "movie.mp4")
            with open(src, "rb") as fin:
                return atomic_write(self.path, lambda f: shutil.copyfileobj(fin, f))
        finally:
            self.abort()

    def abort(self):
        """Drop everything (no file is written)."""
        self._gif = []
        if self._ffmpeg is not None:
            try:
                self._ffmpeg.close()
            except Exception:  # ffmpeg already gone: nothing to keep
                pass
            self._ffmpeg = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None
