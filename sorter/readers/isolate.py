"""Run a third-party reader in a forked child, so that a crash in its C++
code (a segfault, ``std::bad_alloc``) becomes a MeshFileError, not the end of
the calling process.  Plain ``os.fork`` (so it also works inside daemonic
worker processes); Linux only, elsewhere the reader runs in-process."""

import os
import pickle
import select
import signal
import sys

from ..errors import MeshFileError
from . import one_line

__all__ = ["run_isolated", "can_isolate"]


def can_isolate():
    """True where readers can run in a forked child (Linux)."""
    return sys.platform.startswith("linux")


def _in_child(fn, args, out):
    import faulthandler
    faulthandler.disable()  # a crash here is reported by the parent, once
    try:  # the C++ runtime writes to fd 2 when it aborts: keep the terminal clean
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
    except OSError:
        pass
    try:
        msg = ("ok", fn(*args))
    except MeshFileError as exc:
        msg = ("error", str(exc))
    except BaseException as exc:  # everything else, as one line
        msg = ("error", f"{type(exc).__name__}: {one_line(exc, 200)}")
    try:
        data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        data = pickle.dumps(("error", f"result cannot be passed back: {one_line(exc, 100)}"))
    with os.fdopen(out, "wb") as f:
        f.write(data)


def time_limit(path):
    """Seconds a reader may take on ``path``: 30 s plus 2 s per MB."""
    try:
        return 30.0 + 2.0 * os.path.getsize(path) / 1e6
    except OSError:
        return 30.0


def run_isolated(fn, args, path, what):
    """``fn(*args)`` in a forked child; its result (pickled back) or its error.

    The child is killed after :func:`time_limit` seconds (a reader looping on
    a damaged file).

    Parameters
    ----------
    fn : callable returning a picklable result
    args : tuple
    path : str, the file (named in messages)
    what : str, the reader's name (named in messages)

    Raises
    ------
    MeshFileError: ``fn`` raised (its message), the child died or ran out
    of time.
    """
    import time
    deadline = time.monotonic() + time_limit(path)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: never returns
        code = 0
        try:
            os.close(r)
            _in_child(fn, args, w)
        except BaseException:
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    chunks, late = [], False
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([r], [], [], left)[0]:
                late = True
                os.kill(pid, signal.SIGKILL)
                break
            b = os.read(r, 1 << 20)
            if not b:
                break
            chunks.append(b)
    finally:
        os.close(r)
        _, status = os.waitpid(pid, 0)
    if late:
        raise MeshFileError(f"{path}: the {what} reader did not finish in "
                            f"{time_limit(path):.0f} s; the file is damaged or too large")
    if chunks:
        try:
            kind, value = pickle.loads(b"".join(chunks))
        except Exception:
            kind, value = None, None
        if kind == "ok":
            return value
        if kind == "error":
            raise MeshFileError(value if value.startswith(path) else f"{path}: {value}")
    how = (f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
           else f"exit status {os.WEXITSTATUS(status)}")
    raise MeshFileError(f"{path}: the {what} reader crashed on this file ({how}); the file "
                        "is damaged or holds data that reader cannot handle")
