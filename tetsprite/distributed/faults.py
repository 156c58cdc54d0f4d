"""Failing together: a rank's error becomes every rank's error, never a hang.

Each stage of the distributed pipeline that does local work runs inside
:func:`agree`: every rank runs its part, then all ranks exchange one short
message (``None`` or the error) before the next collective call, and if any
rank failed every rank raises :class:`RankFailedError` naming the first rank
that failed, its stage and its message.  No rank is left waiting in a
collective call for a rank that died in local work.
"""

import logging

from ..errors import TetspriteError

__all__ = ["DistributedError", "MPIUnavailableError", "RankFailedError", "agree", "mpi_comm_world"]

log = logging.getLogger("tetsprite.distributed")


class DistributedError(TetspriteError):
    """Base class of the distributed path's errors."""


class MPIUnavailableError(DistributedError, ImportError):
    """mpi4py (or an MPI library) is missing."""


class RankFailedError(DistributedError):
    """One rank failed; raised on every rank, with that rank's message."""

    def __init__(self, rank, size, stage, message):
        super().__init__(f"rank {rank}/{size} failed in {stage}: {message}")
        self.rank, self.size, self.stage, self.message = rank, size, stage, message


def _message(exc):
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def agree(comm, stage, fn, *args, **kwargs):
    """Run ``fn(*args, **kwargs)`` on this rank, then check with every rank.

    Returns ``fn``'s result when no rank failed; otherwise raises
    :class:`RankFailedError` (the lowest failed rank's message) on all ranks."""
    result, err = None, None
    try:
        result = fn(*args, **kwargs)
    except Exception as exc:  # reported to every rank, then raised again below
        err = _message(exc)
        log.debug("rank %d failed in %s", comm.rank, stage, exc_info=True)
    errors = comm.allgather(err)
    for r, e in enumerate(errors):
        if e is not None:
            raise RankFailedError(r, comm.size, stage, e)
    return result


def mpi_comm_world():
    """``mpi4py.MPI.COMM_WORLD``, or :class:`MPIUnavailableError` with the install hint."""
    try:
        from mpi4py import MPI
    except ImportError as exc:
        raise MPIUnavailableError(
            f"the distributed renderer needs mpi4py and an MPI library ({exc}); "
            "install them with: pip install 'tetsprite[mpi]'") from None
    return MPI.COMM_WORLD
