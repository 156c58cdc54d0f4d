"""tetsprite's renderer: point-sprite projected tetrahedra on OpenGL (headless EGL).

Names are imported on first use so that ``import renderer`` (and the
``tetsprite sort`` / ``info`` commands) work without a GL stack.
"""

import importlib

_EXPORTS = {
    "Renderer": "renderer.renderer",
    "Scene": "renderer.renderer",
    "Frame": "renderer.renderer",
    "Camera": "renderer.camera",
    "TransferFunction": "renderer.transfer",
    "render_reference": "renderer.reference",
    "save_png": "renderer.image",
    "save_gif": "renderer.image",
    "image_error": "renderer.image",
    "create_context": "renderer.context",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'renderer' has no attribute {name!r}")
