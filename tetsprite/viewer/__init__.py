"""``tetsprite view``: interactive volume rendering in the browser.

The server renders with tetsprite's own renderer (headless EGL) and streams
images to a trame page.  GL-free parts: :mod:`~tetsprite.viewer.camera`
(rotate, zoom, pan), :mod:`~tetsprite.viewer.transfer` (the editor's nodes
as a transfer function), :mod:`~tetsprite.viewer.data` (a mesh or a time
series), :mod:`~tetsprite.viewer.requests` (the newest-frame-only queue) and
:mod:`~tetsprite.viewer.state` (all of it together).
:mod:`~tetsprite.viewer.render_service` is the render thread and
:mod:`~tetsprite.viewer.app` the page (needs ``pip install 'tetsprite[view]'``).
"""
