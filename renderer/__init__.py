"""tetsprite's renderer: point-sprite projected tetrahedra on OpenGL (headless EGL).

Names are imported on first use so that ``import tetsprite.renderer`` (and
the ``tetsprite sort`` / ``info`` commands) work without a GL stack; only
:mod:`~tetsprite.renderer.context` and the modules that draw
(:mod:`~tetsprite.renderer.draw`, :mod:`~tetsprite.renderer.scene`,
:mod:`~tetsprite.renderer.tables`, :mod:`~tetsprite.renderer.programs`)
touch moderngl.
"""

if __name__ != "tetsprite.renderer":  # the folder is only ever loaded as part of tetsprite
    raise ImportError("this folder is the package tetsprite.renderer: import it as `tetsprite.renderer` "
                      "(in a source checkout, `make test` or `pip install -e .` installs it)")

import importlib

_EXPORTS = {
    "Renderer": "tetsprite.renderer.draw",
    "Scene": "tetsprite.renderer.scene",
    "Frame": "tetsprite.renderer.frame",
    "GLError": "tetsprite.renderer.context",
    "GLUnavailableError": "tetsprite.renderer.context",
    "Camera": "tetsprite.sorter.view",
    "TransferFunction": "tetsprite.renderer.transfer",
    "PreintegrationTable": "tetsprite.renderer.preintegration",
    "render_reference": "tetsprite.renderer.exact",
    "save_png": "tetsprite.renderer.image",
    "save_gif": "tetsprite.renderer.image",
    "image_error": "tetsprite.renderer.image",
    "create_context": "tetsprite.renderer.context",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'tetsprite.renderer' has no attribute {name!r}")
