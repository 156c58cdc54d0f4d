"""Helpers for tests of tetsprite (and of code built on it).

The real-mesh collection (SPX, Combustion Chamber, VTK examples, ...) lives
outside the repository; :func:`data_file` finds one of its files or skips
the calling test with the reason.
"""

import os
import pathlib

__all__ = ["DATA", "data_file", "opencl_ok"]

#: The real-mesh collection: ``$TETSPRITE_DATA``, else ``../shared/data``
#: beside the source checkout.
DATA = pathlib.Path(os.environ.get(
    "TETSPRITE_DATA", pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"))


def data_file(rel):
    """Path of file ``rel`` of the real-mesh collection, or skip the test
    (pytest) when the collection is not there."""
    p = DATA / rel
    if not p.exists():
        import pytest
        pytest.skip(f"real-mesh collection not found: {p} (set TETSPRITE_DATA)")
    return p


def opencl_ok():
    """True when an OpenCL device can be used."""
    from .sorter.device import opencl_available
    return opencl_available()
