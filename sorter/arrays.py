"""Array helpers shared by the package."""

import numpy as np

__all__ = ["readonly"]


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` itself, marked read-only (derived arrays handed out by caches)."""
    a.setflags(write=False)
    return a
