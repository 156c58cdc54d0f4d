"""Helpers for tests of tetsprite (and of code built on it).

The real-mesh collection (SPX, Combustion Chamber, VTK examples, ...) lives
outside the repository; :func:`data_file` finds one of its files or skips
the calling test with the reason.
"""

import os
import pathlib

__all__ = ["DATA", "data_file", "opencl_ok", "grid_file", "one_error_line"]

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


def grid_file(tmp_path, name="grid.vtu", fields=None):
    """A 3^3-hexahedra grid of tetrahedra (135 cells, 64 points) written as
    .vtu into ``tmp_path`` with the point fields ``fields(points)`` (a dict;
    default: ``f = x``).  Returns the path."""
    import meshio

    from .sorter import grid_tets
    pts, tets = grid_tets(3)
    path = tmp_path / name
    point_data = fields(pts) if fields else {"f": pts[:, 0]}
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], point_data=point_data))
    return path


def one_error_line(capsys):
    """The one line a failed command printed on stderr (pytest's ``capsys``);
    fails the test unless there is exactly one."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]
