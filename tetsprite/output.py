"""Writing output files without ever leaving a partial one or destroying anything.

Every file tetsprite writes (images, orders, transfer functions, benchmark
results) goes through :func:`atomic_write`:

* a **regular file** (or a new name) gets its content in a temporary file
  beside it, renamed over it once complete, so an error or an interrupt
  (SIGINT, SIGTERM, SIGHUP) leaves the old file (or none), never half of a
  new one, and no temporary file either.  A symbolic link is followed first
  (the target is updated, the link stays); a file with several hard links is
  rewritten in place once the new content is complete, so every link sees it.
* anything else that exists at the path (``/dev/null``, ``/dev/stdout``, a
  named pipe, a terminal) is written straight through, never replaced.
* ``-`` is standard output.
* a path that is one of the protected inputs (:func:`protect_inputs`, which
  the command line sets to the files it reads) is refused with
  :class:`OutputIsInputError` before anything is written.

The result gets the permissions a plain ``open()`` would give it (``0666``
less the umask; an existing file keeps its mode), not the private mode of a
temporary file.  Messages name the output path, never the temporary file.
"""

import contextlib
import errno
import io
import os
import shutil
import signal
import stat
import sys
import tempfile
import threading
from pathlib import Path

from .errors import TetspriteError, UsageError

__all__ = ["atomic_write", "write_text", "write_npy", "OutputError", "OutputIsInputError",
           "protect_inputs", "check_outputs", "is_stdout", "STDOUT"]

#: The output name that stands for standard output.
STDOUT = "-"

_PROTECTED = []          # paths of the inputs of the running command
_SIGNALS = tuple(getattr(signal, s) for s in ("SIGTERM", "SIGHUP") if hasattr(signal, s))


class OutputError(TetspriteError, OSError):
    """An output file cannot be written (the message names the path and why)."""


class OutputFolderError(OutputError, FileNotFoundError):
    """The folder an output file should go to does not exist."""


class OutputIsDirectoryError(OutputError, IsADirectoryError):
    """The output path is a directory."""


class OutputIsInputError(UsageError):
    """The output path is (resolves to) a file the command reads."""


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _identity(path):
    """(device, inode) of the file ``path`` resolves to, or None."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def is_stdout(path):
    """True when writing ``path`` writes this process's standard output
    (``-``, ``/dev/stdout``, or the file standard output is redirected to)."""
    if path is None:
        return False
    if os.fspath(path) == STDOUT:
        return True
    try:
        st = os.fstat(sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        return False
    return _identity(path) == (st.st_dev, st.st_ino)


@contextlib.contextmanager
def protect_inputs(*paths):
    """Within the block, :func:`atomic_write` refuses to write any of ``paths``
    (or anything that resolves to the same file): what the command line
    wraps around a command that reads them."""
    keep = [os.fspath(p) for p in paths if p is not None and os.fspath(p) != STDOUT]
    _PROTECTED.extend(keep)
    try:
        yield
    finally:
        for p in keep:
            _PROTECTED.remove(p)


def check_outputs(outputs, inputs=()):
    """Raise :class:`OutputIsInputError` when an output resolves to an input
    (or to a protected one); to call before any work is done.

    outputs, inputs : iterables of str or PathLike (None entries ignored)."""
    ins = [os.fspath(p) for p in (*inputs, *_PROTECTED) if p is not None]
    for out in outputs:
        if out is None or os.fspath(out) == STDOUT:
            continue
        out = os.fspath(out)
        oid, oreal = _identity(out), os.path.realpath(out)
        for src in ins:
            if (oid is not None and oid == _identity(src)) or oreal == os.path.realpath(src):
                raise OutputIsInputError(
                    f"output {out!r} is the input file {src!r}: refusing to overwrite it; "
                    "choose another output name")


def _resolve(path):
    """(path to write, its stat or None, write through?): symbolic links
    followed (a link to a missing file gives the missing target); anything
    that is not a regular file, and the kernel's links to open files
    (``/dev/stdout``, ``/proc/self/fd/1``), are written through as named."""
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f"cannot write {str(path)!r}: symbolic link loop") from None
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputIsDirectoryError(f"cannot write {str(path)!r}: it is a directory; name a "
                                     "file inside it")
    if st is not None and not stat.S_ISREG(st.st_mode):
        return Path(path), st, True
    target = Path(os.path.realpath(path))
    if st is not None and _identity(target) != (st.st_dev, st.st_ino):
        return Path(path), st, True       # a link into /proc: the open file itself
    return target, st, False


@contextlib.contextmanager
def _signals_raise():
    """Turn SIGTERM and SIGHUP into an exception for the block (main thread
    only), so that the temporary file is removed; the signal is delivered
    again, with the old handler, afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []

    class _Signalled(BaseException):
        pass

    def handler(signum, _frame):
        got.append(signum)
        raise _Signalled()

    old = {}
    for s in _SIGNALS:
        if signal.getsignal(s) is signal.SIG_DFL:   # leave ignored or handled signals alone
            old[s] = signal.signal(s, handler)
    try:
        yield
    except _Signalled:
        pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if got:
        os.kill(os.getpid(), got[0])       # the old handler's action (default: end)
        raise KeyboardInterrupt             # a handler that returned: stop anyway


def _through(path, write, binary, name):
    """Write the whole content to ``path`` (not a regular file) in one go."""
    buf = io.BytesIO() if binary else io.StringIO()
    write(buf)
    data = buf.getvalue()
    try:
        if path == STDOUT:
            out = sys.stdout.buffer if binary else sys.stdout
            out.write(data)
            out.flush()
            return
        with open(path, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            f.write(data)
    except OSError as exc:
        raise OutputError(f"cannot write {name!r}: {exc.strerror or exc}") from None


def atomic_write(path, write, binary=True):
    """Call ``write(file_object)`` and put what it wrote at ``path``, atomically
    for regular files (see the module docstring).

    Returns ``Path(path)``.  Raises :class:`OutputError` (an ``OSError``)
    naming ``path`` when it cannot be written, :class:`OutputIsInputError`
    when it is a protected input; an error raised by ``write`` propagates,
    and in every case nothing is left behind.
    """
    name = os.fspath(path)
    if name == STDOUT:
        _through(STDOUT, write, binary, "standard output")
        return Path(STDOUT)
    check_outputs([name])
    target, st, through = _resolve(name)
    if through:
        _through(target, write, binary, name)
        return Path(name)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputFolderError(f"cannot write {name!r}: folder {str(folder)!r} does not exist")
    with _signals_raise():
        try:
            fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + target.name + ".", suffix=".tmp")
        except OSError as exc:
            raise OutputError(f"cannot write {name!r}: {exc.strerror or exc}") from None
        try:
            with os.fdopen(fd, "wb" if binary else "w",
                           **({} if binary else {"encoding": "utf-8"})) as f:
                write(f)
            if st is not None and st.st_nlink > 1:       # keep every hard link
                shutil.copyfile(tmp, target)
                os.unlink(tmp)
            else:
                os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None
                         else 0o666 & ~_umask())
                os.replace(tmp, target)
        except BaseException as exc:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            if isinstance(exc, OSError) and not isinstance(exc, TetspriteError) and \
                    getattr(exc, "filename", None) is not None:
                raise OutputError(f"cannot write {name!r}: {exc.strerror or exc}") from None
            raise
    return Path(name)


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
