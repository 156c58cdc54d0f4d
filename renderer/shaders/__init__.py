"""GLSL sources of the renderer, loaded from this package's ``*.glsl`` files.

A file holds every stage of one program family, each inside ``#if defined
VERTEX_SHADER`` / ``GEOMETRY_SHADER`` / ``FRAGMENT_SHADER``; :func:`source`
prepends ``#version``, the stage's define and the caller's ``#define`` lines.
No template engine: variants are plain preprocessor branches.
"""

from functools import lru_cache
from importlib import resources

__all__ = ["STAGES", "source", "program_sources"]

STAGES = {
    "vertex_shader": "VERTEX_SHADER",
    "geometry_shader": "GEOMETRY_SHADER",
    "fragment_shader": "FRAGMENT_SHADER",
}


@lru_cache(maxsize=None)
def _text(name):
    return resources.files(__name__).joinpath(name).read_text(encoding="utf-8")


def _define_lines(defines):
    lines = []
    for key, value in sorted((defines or {}).items()):
        if value is None or value is False:
            continue
        if not key.isidentifier():
            raise ValueError(f"not a preprocessor name: {key!r}")
        if value is True:
            value = 1
        lines.append(f"#define {key} {value}")
    return lines


@lru_cache(maxsize=None)
def _source(name, stage, defines, version):
    head = [f"#version {version} core", f"#define {stage}", *_define_lines(dict(defines))]
    # "#line 1" keeps the driver's line numbers those of the file.
    return "\n".join(head) + "\n#line 1\n" + _text(name)


def source(name, stage, defines=None, version=330):
    """The text of one stage of ``name`` (a ``.glsl`` file of this package).

    stage : "VERTEX_SHADER", "GEOMETRY_SHADER" or "FRAGMENT_SHADER"
    defines : dict of str -> int/float/str/bool; False and None are left out,
        True becomes 1.
    """
    if stage not in STAGES.values():
        raise ValueError(f"unknown stage {stage!r}; one of {sorted(STAGES.values())}")
    key = tuple(sorted((defines or {}).items()))
    return _source(name, stage, key, int(version))


def program_sources(name, defines=None, geometry=False, version=330):
    """Keyword arguments for ``ctx.program``: vertex and fragment stages, plus
    the geometry stage when ``geometry`` is true."""
    out = {}
    for kw, stage in STAGES.items():
        if stage == "GEOMETRY_SHADER" and not geometry:
            continue
        out[kw] = source(name, stage, defines, version)
    return out
