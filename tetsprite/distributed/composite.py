"""Sort-last compositing of premultiplied RGBA images over MPI.

Every rank holds a full-viewport image ``(h, w, 4) float32`` (premultiplied,
row 0 at the top) of its own piece; ``order`` lists the ranks front to back.
The result, on rank 0, is ``I = I_order[0] over I_order[1] over ...`` with
``front over back = front + (1 - alpha_front) * back`` (associative, so any
grouping of neighbours in the order gives the same image).

* :func:`binary_swap` (P a power of two): log2 P rounds; in round ``b`` each
  rank swaps half of the rows it still owns with ``rank ^ b`` and composites
  the half it keeps.  The partners' groups are the two sides of one k-d tree
  node (leaves are numbered in tree order), so they are neighbours in
  ``order``.
* :func:`direct_send` (any P): the rows are cut into P strips; rank j
  receives strip j from every rank (one all-to-all) and composites it.

Both then gather the strips on rank 0.  Each rank sends ``16 (1 - 1/P)``
bytes per pixel of the viewport in the exchange and ``16 / P`` in the gather.
"""

from typing import List, Optional, Tuple

import numpy as np

__all__ = ["over", "composite", "binary_swap", "direct_send", "is_power_of_two"]


def over(front: np.ndarray, back: np.ndarray) -> np.ndarray:
    """``front over back`` for premultiplied RGBA arrays ``(..., 4) float32``."""
    return front + (1.0 - front[..., 3:4]) * back


def is_power_of_two(p: int) -> bool:
    return p >= 1 and (p & (p - 1)) == 0


def _rows(h: int, p: int) -> np.ndarray:
    """(p + 1,) int: row bounds of p strips of an image ``h`` rows high."""
    return np.linspace(0, h, p + 1).round().astype(np.int64)


def _gather(comm, r0: int, r1: int, strip: np.ndarray, shape) -> Tuple[Optional[np.ndarray], int]:
    """Assemble the strips ``[r0, r1)`` of every rank on rank 0."""
    parts = comm.gather((r0, r1, strip), root=0)
    sent = 0 if comm.rank == 0 else strip.nbytes
    if comm.rank != 0:
        return None, sent
    out = np.zeros(shape, dtype=np.float32)
    for a, b, s in parts:
        out[a:b] = s
    return out, sent


def binary_swap(comm, image: np.ndarray, order: List[int]) -> Tuple[Optional[np.ndarray], int]:
    """Binary-swap compositing (``comm.size`` a power of two).

    Returns ``(image on rank 0 / None elsewhere, bytes this rank sent)``."""
    p, rank = comm.size, comm.rank
    if not is_power_of_two(p):
        raise ValueError(f"binary swap needs a power-of-two number of ranks, got {p}")
    pos = {r: i for i, r in enumerate(order)}
    h = image.shape[0]
    r0, r1 = 0, h
    mine = np.ascontiguousarray(image, dtype=np.float32)
    sent = 0
    bit = 1
    while bit < p:
        partner = rank ^ bit
        mid = (r0 + r1) // 2
        if rank & bit:
            keep, give = (mid, r1), (r0, mid)
        else:
            keep, give = (r0, mid), (mid, r1)
        send = np.ascontiguousarray(mine[give[0] - r0:give[1] - r0])
        recv = np.empty((keep[1] - keep[0],) + image.shape[1:], dtype=np.float32)
        comm.Sendrecv(send, dest=partner, recvbuf=recv, source=partner)
        sent += send.nbytes
        own = mine[keep[0] - r0:keep[1] - r0]
        mine = over(own, recv) if pos[rank] < pos[partner] else over(recv, own)
        r0, r1 = keep
        bit <<= 1
    out, g = _gather(comm, r0, r1, mine, image.shape)
    return out, sent + g


def direct_send(comm, image: np.ndarray, order: List[int]) -> Tuple[Optional[np.ndarray], int]:
    """Direct-send compositing (any number of ranks).

    Returns ``(image on rank 0 / None elsewhere, bytes this rank sent)``."""
    p, rank = comm.size, comm.rank
    h, w = image.shape[:2]
    bounds = _rows(h, p)
    counts = (np.diff(bounds) * w * 4).astype(np.int64)
    displs = (bounds[:-1] * w * 4).astype(np.int64)
    send = np.ascontiguousarray(image, dtype=np.float32)
    r0, r1 = int(bounds[rank]), int(bounds[rank + 1])
    recv = np.empty((p, r1 - r0, w, 4), dtype=np.float32)
    from mpi4py import MPI
    n_mine = (r1 - r0) * w * 4
    comm.Alltoallv([send, (counts, displs), MPI.FLOAT],
                   [recv, ([n_mine] * p, [n_mine * k for k in range(p)]), MPI.FLOAT])
    sent = int(4 * (counts.sum() - counts[rank]))
    acc = recv[order[0]]
    for r in order[1:]:
        acc = over(acc, recv[r])
    out, g = _gather(comm, r0, r1, np.ascontiguousarray(acc), image.shape)
    return out, sent + g


def composite(comm, image: np.ndarray, order: List[int], method: str = "auto"
              ) -> Tuple[Optional[np.ndarray], int, str]:
    """Composite with ``method`` ("auto": binary swap where P is a power of
    two, direct send otherwise; or "binary-swap", "direct-send").

    Returns ``(image on rank 0 / None, bytes this rank sent, method used)``."""
    if comm.size == 1:
        return np.ascontiguousarray(image, dtype=np.float32), 0, "none"
    if method == "auto":
        method = "binary-swap" if is_power_of_two(comm.size) else "direct-send"
    if method == "binary-swap":
        img, sent = binary_swap(comm, image, order)
    elif method == "direct-send":
        img, sent = direct_send(comm, image, order)
    else:
        raise ValueError(f"composite method must be 'auto', 'binary-swap' or 'direct-send', "
                         f"got {method!r}")
    return img, sent, method
