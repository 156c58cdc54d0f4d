"""Time series: many time steps of one mesh (or of a changing one).

A :class:`TimeSeries` is a list of steps, each with a time and a way to
read that step's :class:`~tetsprite.sorter.mesh.TetMesh`.  It is read from

=========================  =============================================================
ParaView ``.pvd``          a collection of VTK files, each with a ``timestep``
XDMF ``.xdmf`` ``.xmf``    meshio's time-series reader (one mesh, fields per step)
Exodus II                  every time step, through netCDF4 (:mod:`.readers.exodus`)
numbered file sets         a glob pattern (``"step_*.vtu"``) or a list of files, in
                           natural order, times 0, 1, 2, ...
=========================  =============================================================

Steps are read on first use and the last few kept.  When the points and the
cells are the same in every step (:attr:`TimeSeries.static_mesh`), only the
scalars change from step to step: a renderer keeps the geometry resident and
uploads the new values alone (``Scene.set_field``, 4 B per vertex).

>>> ts = read_series("run.pvd")                      # doctest: +SKIP
>>> len(ts), ts.times, ts.field_names                # doctest: +SKIP
>>> ts.values("T", 3)                                # (n,) float64 at step 3
"""

import glob
import os
import re
import xml.etree.ElementTree as ET
from collections import OrderedDict

import numpy as np

from .errors import MeshFileError

__all__ = ["TimeSeries", "read_series", "is_series", "SERIES_EXTS"]

SERIES_EXTS = (".pvd", ".xdmf", ".xmf")
_EXODUS_EXTS = (".e", ".ex2", ".exo", ".gen", ".exii")
_KEEP = 3


class TimeSeries:
    """Time steps of a mesh.

    Parameters
    ----------
    loaders : list of callables, one per step, each returning a TetMesh
    times : (k,) float, strictly increasing
    source : str, what it was read from (named in messages)
    static : bool or None; True when the caller knows points and cells are the
        same in every step (an Exodus or XDMF file); None: found out by
        comparing each step with the first (which reads every step once)

    Attributes
    ----------
    times : (k,) float64, read-only
    source : str
    """

    def __init__(self, loaders, times, source="time series", static=None):
        times = np.array(times, dtype=np.float64)
        if len(loaders) == 0:
            raise MeshFileError(f"{source}: no time steps")
        if times.shape != (len(loaders),):
            raise ValueError(f"{source}: {len(loaders)} steps but times has shape {times.shape}")
        if len(times) > 1 and not (np.diff(times) > 0).all():
            i = int(np.flatnonzero(np.diff(times) <= 0)[0])
            raise MeshFileError(f"{source}: times must increase: step {i} at {times[i]!r}, "
                                f"step {i + 1} at {times[i + 1]!r}")
        times.setflags(write=False)
        self.times, self.source = times, source
        self._loaders = list(loaders)
        self._static = static
        self._cache = OrderedDict()

    def __len__(self):
        return len(self._loaders)

    def __repr__(self):
        return f"TimeSeries({len(self)} steps, t = {self.times[0]:g}..{self.times[-1]:g}, {self.source})"

    def _index(self, step):
        k = int(step)
        if k != step or not -len(self) <= k < len(self):
            raise IndexError(f"{self.source}: no step {step!r} (it has {len(self)}: 0..{len(self) - 1})")
        return k % len(self)

    def mesh(self, step=0):
        """The TetMesh of ``step`` carrying that step's point fields."""
        k = self._index(step)
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        m = self._loaders[k]()
        self._cache[k] = m
        while len(self._cache) > _KEEP:
            self._cache.popitem(last=False)
        return m

    def step_at(self, time):
        """The step whose time is nearest ``time`` (int)."""
        return int(np.argmin(np.abs(self.times - float(time))))

    @property
    def static_mesh(self):
        """True when points and cells are identical in every step."""
        if self._static is None:
            first = self.mesh(0)
            same = True
            for k in range(1, len(self)):
                m = self.mesh(k)
                if m.tets.shape != first.tets.shape or m.points.shape != first.points.shape \
                        or not np.array_equal(m.tets, first.tets) \
                        or not np.array_equal(m.points, first.points):
                    same = False
                    break
            self._static = same
        return self._static

    @property
    def field_names(self):
        """Point fields present in every step (sorted)."""
        names = set(self.mesh(0).fields)
        if not self._static:
            for k in range(1, len(self)):
                names &= set(self.mesh(k).fields)
        return sorted(names)

    def values(self, name, step):
        """(n,) float64 point values of field ``name`` at ``step``."""
        return self.mesh(step).field(name)

    def value_range(self, name):
        """(lo, hi) of field ``name`` over every step (reads every step)."""
        lo, hi = np.inf, -np.inf
        for k in range(len(self)):
            v = self.values(name, k)
            lo, hi = min(lo, float(np.nanmin(v))), max(hi, float(np.nanmax(v)))
        return lo, hi


# ------------------------------------------------------------------ readers
def _natural_key(path):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", os.path.basename(path))]


def is_series(path):
    """True when ``path`` names a time series rather than one mesh: a .pvd or
    XDMF file, a glob pattern, a list of files, or an Exodus II file with more
    than one time step."""
    if isinstance(path, (list, tuple)):
        return True
    p = os.fspath(path)
    if any(c in p for c in "*?[") and not os.path.exists(p):
        return True
    ext = os.path.splitext(p)[1].lower()
    if ext in SERIES_EXTS:
        return True
    if ext in _EXODUS_EXTS and os.path.isfile(p):
        try:
            from .readers.exodus import exodus_times
            return len(exodus_times(p)) > 1
        except MeshFileError:
            return False
    return False


def _file_loader(path, **kw):
    from .io import read_mesh

    return lambda: read_mesh(path, drop_degenerate=True, **kw)


def _files(paths, source):
    paths = sorted((os.fspath(p) for p in paths), key=_natural_key)
    missing = [p for p in paths if not os.path.isfile(p)]
    if missing:
        raise MeshFileError(f"{source}: no such file {missing[0]!r}")
    return TimeSeries([_file_loader(p) for p in paths], np.arange(len(paths)), source)


def _pvd(path):
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise MeshFileError(f"{path}: not a readable .pvd file: {exc}") from None
    sets = root.findall(".//Collection/DataSet")
    if not sets:
        raise MeshFileError(f"{path}: a .pvd file needs <Collection><DataSet .../> entries")
    by_time = {}
    folder = os.path.dirname(os.path.abspath(path))
    for i, d in enumerate(sets):
        name = d.get("file")
        if not name:
            raise MeshFileError(f"{path}: DataSet {i} has no file attribute")
        try:
            t = float(d.get("timestep", i))
        except ValueError:
            raise MeshFileError(f"{path}: DataSet {i} has timestep {d.get('timestep')!r}, "
                                "not a number") from None
        by_time.setdefault(t, []).append(os.path.join(folder, name))
    multi = [t for t, f in by_time.items() if len(f) > 1]
    if multi:
        raise MeshFileError(f"{path}: time {multi[0]!r} has {len(by_time[multi[0]])} parts; "
                            "only one file per time step is supported (merge the parts first)")
    times = sorted(by_time)
    files = [by_time[t][0] for t in times]
    missing = [f for f in files if not os.path.isfile(f)]
    if missing:
        raise MeshFileError(f"{path}: lists {missing[0]!r}, which does not exist")
    return TimeSeries([_file_loader(f) for f in files], times, path)


def _exodus(path):
    from .readers.build import build_mesh
    from .readers.exodus import check_exodus, exodus_times, read_exodus

    check_exodus(path)
    times = exodus_times(path)
    if len(times) == 0:
        times = np.zeros(1)

    def loader(k):
        return lambda: build_mesh(read_exodus(path, k), path, drop_degenerate=True)[0]

    return TimeSeries([loader(k) for k in range(len(times))], times, path, static=True)


def _xdmf(path):
    try:
        import meshio
    except ImportError:
        raise MeshFileError(f"{path}: XDMF time series need meshio: `pip install meshio`") from None
    from .readers.build import build_mesh
    from .readers.meshio_reader import meshio_to_raw

    try:
        with meshio.xdmf.TimeSeriesReader(path) as reader:
            points, cells = reader.read_points_cells()
            steps = [reader.read_data(k) for k in range(reader.num_steps)]
    except Exception as exc:  # meshio and h5py raise many kinds
        raise MeshFileError(f"{path}: meshio cannot read it as an XDMF time series: "
                            f"{type(exc).__name__}: {exc}") from None
    if not steps:
        raise MeshFileError(f"{path}: an XDMF file with no time steps")

    def loader(pd, cd):
        m = meshio.Mesh(points, cells, point_data=pd, cell_data=cd)
        return lambda: build_mesh(meshio_to_raw(m, path, "xdmf"), path, drop_degenerate=True)[0]

    return TimeSeries([loader(pd, cd) for _, pd, cd in steps], [t for t, _, _ in steps], path,
                      static=True)


def read_series(source):
    """A :class:`TimeSeries` from a .pvd or XDMF file, an Exodus II file (every
    time step), a glob pattern (``"out/step_*.vtu"``) or a list of files.

    Raises MeshFileError (one line, naming the file) when it cannot be read.
    """
    if isinstance(source, (list, tuple)):
        return _files(source, f"{len(source)} files")
    p = os.fspath(source)
    ext = os.path.splitext(p)[1].lower()
    if not os.path.exists(p) and any(c in p for c in "*?["):
        found = glob.glob(p)
        if not found:
            raise MeshFileError(f"{p}: no file matches this pattern")
        return _files(found, p)
    if not os.path.exists(p):
        raise MeshFileError(f"{p}: no such file")
    if ext == ".pvd":
        return _pvd(p)
    if ext in (".xdmf", ".xmf"):
        return _xdmf(p)
    with open(p, "rb") as f:
        netcdf = f.read(3) == b"CDF"
    if ext in _EXODUS_EXTS or netcdf:
        return _exodus(p)
    return TimeSeries([_file_loader(p)], [0.0], p, static=True)
