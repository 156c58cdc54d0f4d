"""The EGL context factory, the shader loader, and that every program variant builds."""

import sys

import pytest

from tetsprite.renderer import context, shaders
from tetsprite.renderer.length_axis import POWER_ALPHA, SATURATED

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def ctx():
    try:
        c = context.create_context()
    except context.GLUnavailableError as exc:
        pytest.skip(str(exc))
    yield c
    c.release()


@pytest.fixture(autouse=True)
def gl_clean(request):
    """The GL error state is clean before and after each test that uses GL."""
    if "ctx" not in request.fixturenames:
        yield
        return
    c = request.getfixturevalue("ctx")
    assert c.error == "GL_NO_ERROR"
    yield
    assert c.error == "GL_NO_ERROR"


def test_context_is_gl33_core_with_a_point_size_limit(ctx):
    assert ctx.version_code >= 330
    info = context.context_info(ctx)
    assert info["renderer"]
    assert info["version_code"] >= 330
    assert info["max_point_size"] >= 1.0
    assert info["point_size_range"][1] >= info["max_point_size"]
    if "llvmpipe" in info["renderer"]:
        assert info["max_point_size"] == 255.0
        assert info["software"]


def test_missing_egl_raises_with_an_install_hint(monkeypatch):
    import moderngl

    def broken(**kw):
        raise Exception("libEGL.so: cannot open shared object file")

    monkeypatch.setattr(moderngl, "create_standalone_context", broken)
    with pytest.raises(context.GLUnavailableError, match="apt-get install"):
        context.create_context()


def test_missing_moderngl_raises_with_an_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "moderngl", None)
    with pytest.raises(context.GLUnavailableError, match="pip install moderngl"):
        context.create_context()
    assert issubclass(context.GLUnavailableError, RuntimeError)


def test_loader_prepends_version_stage_and_defines():
    src = shaders.source("tet.glsl", "FRAGMENT_SHADER", {"PERSPECTIVE": 1, "ALG_PLANES": True,
                                                        "QUAD_PATH": None, "X": False})
    head = src.splitlines()[:5]
    assert head[0] == "#version 330 core"
    assert head[1] == "#define FRAGMENT_SHADER"
    assert "#define ALG_PLANES 1" in head and "#define PERSPECTIVE 1" in head
    assert "QUAD_PATH" not in "\n".join(head) and "#define X" not in src
    assert shaders.source("tet.glsl", "FRAGMENT_SHADER", {"PERSPECTIVE": 1, "ALG_PLANES": True}) is \
        shaders.source("tet.glsl", "FRAGMENT_SHADER", {"ALG_PLANES": True, "PERSPECTIVE": 1})
    progs = shaders.program_sources("tet.glsl", {}, geometry=True)
    assert set(progs) == {"vertex_shader", "geometry_shader", "fragment_shader"}
    with pytest.raises(ValueError, match="unknown stage"):
        shaders.source("tet.glsl", "COMPUTE")
    with pytest.raises(ValueError, match="preprocessor"):
        shaders.source("tet.glsl", "VERTEX_SHADER", {"A-B": 1})


def _variants():
    for alg in ("PLANES", "PAPER", "NULL"):
        for persp in (0, 1):
            for quad in (False, True):
                for compact in (0, 1):
                    yield {"ALG_" + alg: True, "PERSPECTIVE": persp, "QUAD_PATH": quad or None,
                           "LAYOUT_COMPACT": compact, "LOG_SCALE": persp, "LOG_LENGTH": 1 - compact}
    for quad in (False, True):
        yield {"ALG_NULL": True, "VERTEX_NULL": True, "PERSPECTIVE": 1, "QUAD_PATH": quad or None,
               "LAYOUT_COMPACT": 1, "LOG_SCALE": 0, "LOG_LENGTH": 1}


def test_every_program_variant_builds(ctx):
    for defines in _variants():
        d = dict(defines, TEXTURE_WIDTH=4096, TEXTURE_SHIFT=12, POWER_ALPHA=repr(POWER_ALPHA),
                 SATURATED=repr(SATURATED))
        prog = ctx.program(**shaders.program_sources("tet.glsl", d, geometry=bool(d["QUAD_PATH"])))
        assert "u_origin" in prog and "u_viewport" in prog, d
        prog.release()
