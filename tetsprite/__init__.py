"""tetsprite: direct volume rendering of large unstructured tetrahedral meshes.

An exact visibility order of the cells computed by OpenCL kernels
(:mod:`tetsprite.sorter`, usable on its own with numpy alone) feeds the
element buffer of an OpenGL renderer that draws each tetrahedron as one point
sprite (:mod:`tetsprite.renderer`, headless EGL).

>>> import tetsprite
>>> mesh = tetsprite.sorter.seismic_grid(8)
>>> res = tetsprite.Sorter(mesh, backend="numpy").sort(view_dir=(1, 2, 3))
>>> tetsprite.check_order(tetsprite.Topology(mesh), res.order, view_dir=(1, 2, 3))
0

One line from what users of other tools already hold (a file, a time
series, a ``meshio.Mesh``, a PyVista or VTK data set) to a picture, shown
inline in Jupyter::

    pic = tetsprite.plot("fluid.vtu", cmap="turbo", screenshot="fluid.png")
    series = tetsprite.read("run.pvd")          # a TetMesh or a TimeSeries

Names are imported on first use: ``import tetsprite`` loads neither OpenCL
nor OpenGL, so the sorter works where there is no GL stack.

The package is built from the repository's top-level folders: ``kernels/``
is :mod:`tetsprite.kernels`, ``sorter/`` :mod:`tetsprite.sorter`,
``renderer/`` :mod:`tetsprite.renderer` and ``bench/``
:mod:`tetsprite.bench`; those folders cannot be imported under their own
names.  In a checkout, ``make test`` (or ``pip install -e .``) installs the
package in editable mode.
"""

import importlib

from ._version import __version__
from .errors import TetspriteError

_SUBPACKAGES = ("kernels", "sorter", "renderer", "bench", "cli", "viewer", "distributed")

_EXPORTS = {
    "TetMesh": "tetsprite.sorter.mesh",
    "Topology": "tetsprite.sorter.topology",
    "Sorter": "tetsprite.sorter.sort",
    "SortResult": "tetsprite.sorter.sort",
    "visibility_order": "tetsprite.sorter.sort",
    "check_order": "tetsprite.sorter.check",
    "read_mesh": "tetsprite.sorter.io",
    "read_mesh_report": "tetsprite.sorter.io",
    "MeshError": "tetsprite.sorter.errors",
    "Camera": "tetsprite.sorter.view",
    "PixelGrid": "tetsprite.sorter.view",
    "TransferFunction": "tetsprite.renderer.transfer",
    "Renderer": "tetsprite.renderer.draw",
    "Scene": "tetsprite.renderer.scene",
    "Frame": "tetsprite.renderer.frame",
    "render_reference": "tetsprite.renderer.exact",
    "save_png": "tetsprite.renderer.image",
    "image_error": "tetsprite.renderer.image",
    "plot": "tetsprite.plotting",
    "Picture": "tetsprite.plotting",
    "read": "tetsprite.interop",
    "as_mesh": "tetsprite.interop",
    "TimeSeries": "tetsprite.sorter.series",
}

__all__ = ["__version__", "TetspriteError", *sorted(_EXPORTS), *_SUBPACKAGES]


def __getattr__(name):
    if name in _SUBPACKAGES:
        return _import(f"tetsprite.{name}")
    if name in _EXPORTS:
        return getattr(_import(_EXPORTS[name]), name)
    raise AttributeError(f"module 'tetsprite' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


def _import(module):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("tetsprite.") and exc.name.count(".") == 1:
            raise ModuleNotFoundError(
                f"{exc.name} is not installed beside this tetsprite ({__file__}): in a source "
                "checkout run `make test` or `pip install -e .` first", name=exc.name) from None
        raise
