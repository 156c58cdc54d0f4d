"""The one data set a viewer shows: a TetMesh, or a time series of them.

:class:`Dataset` gives both the same face: ``n_steps``, ``times``,
``field_names``, ``mesh(step)``, ``values(name, step)``, ``static_mesh``,
``bounds``.  A time series is anything with the interface of
``tetsprite.sorter.series.TimeSeries`` (``len``, ``times``,
``static_mesh``, ``field_names``, ``mesh(step)``, ``values(name, step)``).
"""

import numpy as np

from ..sorter.mesh import TetMesh

__all__ = ["Dataset", "default_field"]


def default_field(mesh):
    """The field a viewer starts with: the first (by name) that is not
    constant, else the first, else None (``TetMesh.default_field`` where the
    mesh has it)."""
    method = getattr(mesh, "default_field", None)
    if callable(method):
        return method()
    names = sorted(mesh.fields)
    for name in names:
        v = np.asarray(mesh.fields[name], dtype=np.float64)
        v = v[np.isfinite(v)]
        if v.size and v.min() < v.max():
            return name
    return names[0] if names else None


class Dataset:
    """A mesh or a time series, seen by the viewer.

    source : TetMesh, or a time series (see the module docstring)
    """

    def __init__(self, source):
        if isinstance(source, TetMesh):
            self._mesh, self._series = source, None
        elif all(hasattr(source, a) for a in ("times", "field_names", "mesh", "values")):
            self._mesh, self._series = None, source
            if len(source) < 1:
                raise ValueError("the time series has no steps")
        else:
            raise TypeError(f"expected a TetMesh or a time series, got {type(source).__name__}")
        first = self.mesh(0)
        self.bounds = np.asarray(first.bounds, dtype=np.float64)
        self.n_cells = int(first.n_cells)
        self._ranges = {}

    @property
    def is_series(self):
        return self._series is not None

    @property
    def n_steps(self):
        return 1 if self._series is None else len(self._series)

    @property
    def times(self):
        """(k,) float64: the time of every step (0.0 for a single mesh)."""
        if self._series is None:
            return np.zeros(1)
        return np.asarray(self._series.times, dtype=np.float64)

    @property
    def static_mesh(self):
        """True when only the scalars change from step to step."""
        return True if self._series is None else bool(self._series.static_mesh)

    @property
    def field_names(self):
        if self._series is None:
            return sorted(self._mesh.fields)
        return list(self._series.field_names)

    def default_field(self):
        return default_field(self.mesh(0))

    def mesh(self, step=0):
        """The TetMesh of ``step``."""
        self._check_step(step)
        return self._mesh if self._series is None else self._series.mesh(int(step))

    def values(self, name, step=0):
        """(n,) float64 point values of field ``name`` at ``step``."""
        self._check_step(step)
        if self._series is None:
            return np.asarray(self._mesh.field(name), dtype=np.float64)
        return np.asarray(self._series.values(name, int(step)), dtype=np.float64)

    def field_range(self, name, step=0):
        """(lo, hi) of field ``name`` at ``step`` (finite values; hi > lo)."""
        key = (name, int(step))
        if key not in self._ranges:
            v = self.values(name, step)
            v = v[np.isfinite(v)]
            lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
            self._ranges[key] = (lo, hi if hi > lo else lo + 1.0)
        return self._ranges[key]

    def _check_step(self, step):
        if not 0 <= int(step) < self.n_steps:
            raise IndexError(f"step {step} is outside 0..{self.n_steps - 1}")
