"""What the render thread is asked to draw, and the queue that never holds a stale frame.

A :class:`RenderRequest` is a complete description of one frame (camera,
transfer function, field values, size, preview or full), so the render
thread needs nothing else.  :class:`NewestOnlyQueue` holds at most one
request: a new one replaces the one waiting (the intermediate camera states
of a drag are dropped, only the newest is rendered), and
:meth:`NewestOnlyQueue.take` blocks until there is one.
"""

import threading
from dataclasses import dataclass, field
from typing import Any, Optional

__all__ = ["RenderRequest", "NewestOnlyQueue", "Closed"]


@dataclass(frozen=True, eq=False)
class RenderRequest:
    """One frame to render.

    serial : int, increasing per request (the page shows only newer frames)
    camera : tetsprite Camera
    tf : TransferFunction
    data_key : hashable, names the mesh and field values (a new key makes
        the render thread fetch them through ``data``)
    data : callable () -> (mesh, values (n,) float64, reuse_mesh: bool)
    size : (width, height) of the full frame
    preview : bool, render at the preview resolution (while interacting)
    save_to : optional path, write the frame there as a PNG too
    made_at : time.perf_counter() when the request was made (latency)
    """
    serial: int
    camera: Any
    tf: Any
    data_key: Any
    data: Any
    size: tuple
    preview: bool = False
    save_to: Optional[str] = None
    made_at: float = 0.0
    extra: dict = field(default_factory=dict)


class Closed(Exception):
    """The queue was closed while waiting."""


class NewestOnlyQueue:
    """A queue of length one where a put replaces what is waiting.

    ``dropped`` counts the requests replaced before they were taken.
    """

    def __init__(self):
        self._cond = threading.Condition()
        self._item = None
        self._closed = False
        self.dropped = 0

    def put(self, item):
        with self._cond:
            if self._closed:
                raise Closed("the render queue is closed")
            if self._item is not None:
                self.dropped += 1
            self._item = item
            self._cond.notify_all()

    def take(self, timeout=None):
        """The newest item (removing it); None after ``timeout`` seconds with
        nothing; :class:`Closed` once the queue is closed."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._item is not None or self._closed, timeout):
                return None
            if self._closed:
                raise Closed("the render queue is closed")
            item, self._item = self._item, None
            return item

    def peek(self):
        """The waiting item without removing it (None when empty)."""
        with self._cond:
            return self._item

    def close(self):
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self):
        return self._closed
