"""OpenCL C sources of tetsprite, shipped as package data.

``source(name)`` returns the text of ``<name>.cl`` with its headers inlined;
``build_options(defines)`` turns a dict of preprocessor values into the
``-D`` options of a build.  Building programs (once per context, with the
constants of :mod:`tetsprite.sorter.constants`) is the job of the host code
that owns the context (:mod:`tetsprite.sorter.device`); this module only
reads files, so it needs no OpenCL.
"""

if __name__ != "tetsprite.kernels":  # the folder is only ever loaded as part of tetsprite
    raise ImportError("this folder is the package tetsprite.kernels: import it as `tetsprite.kernels` "
                      "(in a source checkout, `make test` or `pip install -e .` installs it)")

import functools
import re
from importlib import resources

_INCLUDE = re.compile(r'^\s*#include\s+"([A-Za-z0-9_]+\.h)"\s*$')

__all__ = ["source", "names", "path_of", "build_options"]


@functools.lru_cache(maxsize=None)
def _read(filename):
    return resources.files(__name__).joinpath(filename).read_text(encoding="utf-8")


def names():
    """Names of the available ``.cl`` sources (without the extension)."""
    return sorted(p.name[:-3] for p in resources.files(__name__).iterdir()
                  if p.name.endswith(".cl"))


def path_of(name):
    """A readable location of ``<name>.cl`` for error messages."""
    return str(resources.files(__name__).joinpath(name + ".cl"))


_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@functools.lru_cache(maxsize=None)
def source(name):
    """Source text of kernel file ``<name>.cl``, headers inlined (cached)."""
    if name not in names():
        raise KeyError(f"no OpenCL source named {name!r} (have: {', '.join(names())})")
    return "\n".join(_inline(_read(name + ".cl"), set())) + "\n"


def build_options(defines):
    """``["-DNAME=VALUE", ...]`` for a dict of preprocessor values, sorted by name.

    Values are ints, floats or text without whitespace (one option each, so
    no shell quoting is involved).
    """
    out = []
    for key, value in sorted((defines or {}).items()):
        key, text = str(key), str(value)
        if not _NAME.match(key):
            raise ValueError(f"not a preprocessor name: {key!r}")
        if not text or any(c.isspace() for c in text):
            raise ValueError(f"the value of {key} must be non-empty text without spaces, got {text!r}")
        out.append(f"-D{key}={text}")
    return out


def _inline(text, seen):
    """Lines of ``text`` with each ``#include "x.h"`` of this package inlined once."""
    out = []
    for line in text.splitlines():
        m = _INCLUDE.match(line)
        if m:
            header = m.group(1)
            if header not in seen:
                seen.add(header)
                out.extend(_inline(_read(header), seen))
        else:
            out.append(line)
    return out
