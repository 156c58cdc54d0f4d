"""Colormaps by name: a few built in, any matplotlib colormap when it is installed.

:func:`colormap_colors` maps positions in [0, 1] to RGB.  Names:

* built in (the same with or without matplotlib): ``viridis``, ``gray``
  (``grey``), and their reversals ``viridis_r``, ``gray_r``;
* anything matplotlib knows (``turbo``, ``coolwarm``, ``RdBu_r``, ...,
  reversed ``_r`` names included) when matplotlib is installed
  (``pip install matplotlib``); a matplotlib ``Colormap`` object works too.
"""

import numpy as np

__all__ = ["colormap_colors", "builtin_colormaps", "is_colormap"]

# viridis (van der Walt & Smith, CC0), 33 evenly spaced samples.
_VIRIDIS = (
    (0.2670, 0.0049, 0.3294), (0.2770, 0.0503, 0.3757), (0.2823, 0.0950, 0.4173),
    (0.2829, 0.1359, 0.4534), (0.2788, 0.1755, 0.4834), (0.2706, 0.2141, 0.5071),
    (0.2590, 0.2515, 0.5247), (0.2450, 0.2877, 0.5373), (0.2297, 0.3224, 0.5457),
    (0.2143, 0.3556, 0.5512), (0.1994, 0.3876, 0.5546), (0.1856, 0.4186, 0.5568),
    (0.1727, 0.4488, 0.5579), (0.1607, 0.4785, 0.5581), (0.1490, 0.5081, 0.5573),
    (0.1378, 0.5375, 0.5549), (0.1276, 0.5669, 0.5506), (0.1206, 0.5964, 0.5436),
    (0.1206, 0.6258, 0.5335), (0.1323, 0.6550, 0.5197), (0.1579, 0.6838, 0.5017),
    (0.1966, 0.7118, 0.4792), (0.2461, 0.7389, 0.4520), (0.3041, 0.7647, 0.4199),
    (0.3692, 0.7889, 0.3829), (0.4401, 0.8111, 0.3410), (0.5160, 0.8312, 0.2943),
    (0.5958, 0.8487, 0.2433), (0.6785, 0.8637, 0.1895), (0.7624, 0.8764, 0.1371),
    (0.8456, 0.8873, 0.0997), (0.9261, 0.8973, 0.1041), (0.9932, 0.9062, 0.1439),
)
_BUILTIN = {"viridis": _VIRIDIS, "gray": ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))}
_ALIASES = {"grey": "gray", "greys_r": "gray", "grey_r": "gray_r", "greys": "gray_r"}


def builtin_colormaps():
    """Names that work without matplotlib (tuple of str)."""
    return tuple(sorted([*_BUILTIN, *(n + "_r" for n in _BUILTIN), *_ALIASES]))


def _builtin(name):
    name = _ALIASES.get(name, name)
    base, rev = (name[:-2], True) if name.endswith("_r") else (name, False)
    if base in _BUILTIN:
        return np.array(_BUILTIN[base], dtype=np.float64), rev
    return None, False


def _matplotlib_cmap(name):
    if not isinstance(name, str):
        return name                      # a matplotlib Colormap object
    try:
        import matplotlib
    except ImportError:
        raise ImportError(
            f"colormap {name!r} needs matplotlib: pip install matplotlib "
            f"(built in without it: {', '.join(builtin_colormaps())})") from None
    registry = getattr(matplotlib, "colormaps", None)
    try:
        return registry[name] if registry is not None else matplotlib.cm.get_cmap(name)
    except (KeyError, ValueError):
        import difflib
        names = list(registry) if registry is not None else []
        close = difflib.get_close_matches(name, names, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ValueError(f"unknown colormap {name!r}{hint}; any matplotlib colormap name works, "
                         "e.g. viridis, turbo, coolwarm, inferno_r") from None


def is_colormap(name):
    """True when ``name`` is a colormap name this installation can use."""
    try:
        colormap_colors(name, [0.0])
    except (ValueError, ImportError):
        return False
    return True


def colormap_colors(name, x):
    """RGB of colormap ``name`` at positions ``x`` (k,) in [0, 1] -> (k, 3) float64.

    name : str (see the module's list) or a matplotlib ``Colormap``.
    Raises ValueError for an unknown name, ImportError (with the install
    hint) for a matplotlib name without matplotlib.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    if isinstance(name, str):
        table, rev = _builtin(name)
        if table is not None:
            u = 1.0 - x if rev else x
            pos = np.linspace(0.0, 1.0, len(table))
            return np.stack([np.interp(u, pos, table[:, c]) for c in range(3)], axis=-1)
    cmap = _matplotlib_cmap(name)
    return np.asarray(cmap(x), dtype=np.float64)[..., :3]
