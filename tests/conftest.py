"""Fixtures shared by the suite: sort backends, a seeded generator, and the one
GL fixture (renderers shared across the session, the GL error state checked
before and after every test that uses one)."""

import numpy as np
import pytest

from tetsprite.testing import opencl_ok

BACKENDS = ["numpy", pytest.param("opencl", marks=pytest.mark.opencl)]


@pytest.fixture(params=BACKENDS)
def backend(request):
    if request.param == "opencl" and not opencl_ok():
        pytest.skip("no OpenCL device")
    return request.param


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def _renderers():
    cache = {}
    yield cache
    for r in cache.values():
        r.release()


@pytest.fixture
def renderer(_renderers):
    """``renderer(width, height, **options)``: a ``Renderer(..., debug=True)``
    shared by every test asking for the same options; skips the test where no
    EGL context can be made.  Its GL error state must be clean when the test
    gets it and when the test ends."""
    from tetsprite.renderer.context import GLUnavailableError
    from tetsprite.renderer.draw import Renderer
    used = []

    def get(width, height, **options):
        key = (int(width), int(height), tuple(sorted(options.items())))
        if key not in _renderers:
            try:
                _renderers[key] = Renderer(width, height, debug=True, **options)
            except GLUnavailableError as exc:
                pytest.skip(str(exc))
        r = _renderers[key]
        assert r.error == "GL_NO_ERROR", f"GL error left by an earlier test: {r.error}"
        used.append(r)
        return r

    yield get
    for r in used:
        assert r.error == "GL_NO_ERROR", f"GL error after the test: {r.error}"


@pytest.fixture
def gl_context(renderer):
    """The raw moderngl context of a small shared renderer (same checks)."""
    return renderer(8, 8).ctx


@pytest.fixture(scope="session")
def boundary_env():
    """The OpenCL environment of the device boundary pass; skips where there
    is no device, or one without float64 or 64-bit atomics."""
    from tetsprite.testing import opencl_ok
    if not opencl_ok():
        pytest.skip("no OpenCL device")
    from tetsprite.sorter.boundary_cl import device_supports
    from tetsprite.sorter.device import get_env
    e = get_env()
    if not device_supports(e):
        pytest.skip(f"{e.name} has no float64 or 64-bit atomics (the numpy pass is used)")
    return e
