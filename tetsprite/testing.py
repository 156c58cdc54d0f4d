"""Helpers for tests of tetsprite (and of code built on it).

The real-mesh collection (SPX, Combustion Chamber, VTK examples, ...) lives
outside the repository; :func:`data_file` finds one of its files or skips
the calling test with the reason.
"""

import os
import pathlib

__all__ = ["DATA", "data_file", "opencl_ok", "grid_file", "one_error_line", "band_grid",
           "narrow_step_grid", "narrow_step_scene", "random_views"]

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


def band_grid(tau_max, n=8):
    """(mesh, tf): an ``n``^3 grid of tets with the seismic field ``"f"`` and
    viridis with an opaque band 20 % of the field range wide at its middle,
    of extinction ``tau_max``."""
    from .renderer.transfer import TransferFunction
    from .sorter.mesh import TetMesh
    from .sorter.samples import grid_tets, seismic_field
    pts, tets = grid_tets(n)
    mesh = TetMesh(pts, tets, fields={"f": seismic_field(pts)})
    v = mesh.field("f")
    tf = TransferFunction.from_colormap("viridis", (float(v.min()), float(v.max())),
                                        tau_max=tau_max, opacity="band", band_center=0.5,
                                        band_width=0.2)
    return mesh, tf


def narrow_step_grid(n=8):
    """(mesh, tf): an ``n``^3 grid of tets with the seismic field and a
    transfer function whose opaque band is 2 % of the field range wide and
    holds a colour step 0.2 % wide (optical depth tau_max * longest edge
    about 13 at n = 8): a scene where the pre-integration table's axes matter."""
    import numpy as np

    from .renderer.transfer import TransferFunction
    from .sorter.mesh import TetMesh
    from .sorter.samples import grid_tets, seismic_field
    pts, tets = grid_tets(n)
    mesh = TetMesh(pts, tets, fields={"f": seismic_field(pts)})
    v = mesh.field("f")
    lo, hi = float(v.min()), float(v.max())
    c, w, h = 0.5, 0.02, 0.002
    x = np.array([0.0, c - w / 2, c - w / 4, c - h / 2, c + h / 2, c + w / 4, c + w / 2, 1.0])
    warm, cold = (1.0, 0.45, 0.05), (0.1, 0.45, 1.0)
    rgb = [(0.3, 0.0, 0.3), warm, warm, warm, cold, cold, cold, (1.0, 1.0, 0.0)]
    tf = TransferFunction(lo + x * (hi - lo), rgb, 60.0 * np.array([0, 0, 1, 1, 1, 1, 0, 0.0]))
    return mesh, tf


def narrow_step_scene(perspective=False, size=48):
    """(mesh, tf, cam, ref): :func:`narrow_step_grid` seen from orbit (30, 20),
    orthographic or ``perspective``, and its exact image (``size`` x ``size``,
    float64 premultiplied RGBA) from ``renderer.render_reference``."""
    from .renderer.exact import render_reference
    from .sorter.view import Camera
    mesh, tf = narrow_step_grid()
    cam = Camera.orbit(mesh, 30, 20, perspective=perspective)
    return mesh, tf, cam, render_reference(mesh, "f", tf, cam, size, size)


def random_views():
    """A hypothesis strategy of views for ``Sorter.sort`` / ``PixelGrid.covering``
    keyword arguments: ``{"view_dir": (3,) floats}`` (not near zero) or ``{"eye":
    (3,) floats}`` around the unit cube (hypothesis is imported here: it is a
    test dependency)."""
    import numpy as np
    from hypothesis import strategies as st
    return st.one_of(
        st.builds(lambda v: dict(view_dir=tuple(v)),
                  st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
                      lambda v: np.linalg.norm(v) > 0.05)),
        st.builds(lambda e: dict(eye=tuple(e)),
                  st.lists(st.floats(-1.5, 2.5), min_size=3, max_size=3)))
