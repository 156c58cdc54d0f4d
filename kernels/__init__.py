"""OpenCL C sources of tetsprite, shipped as package data.

``source(name, defines)`` returns the text of ``<name>.cl`` with ``common.h``
inlined and ``#define`` lines prepended.  Building programs (once per
context) is the job of the host code that owns the context
(``sorter.device``); this module only reads files, so it needs no OpenCL.
"""

import functools
import re
from importlib import resources

_INCLUDE = re.compile(r'^\s*#include\s+"([A-Za-z0-9_]+\.h)"\s*$')

__all__ = ["source", "names", "path_of"]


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


@functools.lru_cache(maxsize=None)
def _source(name, defines):
    if name not in names():
        raise KeyError(f"no OpenCL source named {name!r} (have: {', '.join(names())})")
    text = _read(name + ".cl")
    lines = [f"#define {k} {v}" for k, v in defines]
    return "\n".join(lines + _inline(text, set())) + "\n"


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


def source(name, defines=None):
    """Source text of kernel file ``name`` with ``defines`` (dict) prepended.

    The result is cached per ``(name, defines)``.
    """
    items = tuple(sorted((str(k), str(v)) for k, v in (defines or {}).items()))
    return _source(name, items)
