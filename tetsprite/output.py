"""Writing output files without ever leaving a partial one.

Every file tetsprite writes (images, orders, transfer functions, benchmark
results) goes through :func:`atomic_write`: the content is written to a
temporary file in the destination folder and renamed over the target once
complete, so an error or an interrupt leaves the old file (or none), never
half of a new one.  The result gets the permissions a plain ``open()`` would
give it (``0666`` less the umask), not the private mode of a temporary file.
"""

import io
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write", "write_text", "write_npy"]


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path, write, binary=True):
    """Call ``write(file_object)`` on a temporary file beside ``path``, then
    rename it to ``path``; on any error (or KeyboardInterrupt) remove the
    temporary file and re-raise.  Returns ``Path(path)``."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {str(path)!r}: it is a directory")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            write(f)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_text(path, text):
    """Write ``text`` (str) to ``path`` atomically, UTF-8."""
    return atomic_write(path, lambda f: f.write(text), binary=False)


def write_npy(path, array):
    """Write ``array`` as a ``.npy`` file at ``path`` atomically (the name is kept
    as given: no ``.npy`` is appended)."""
    import numpy as np

    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return atomic_write(path, lambda f: f.write(buf.getbuffer()))
