"""``tetsprite.plot``: one line from a mesh object or file to a picture.

>>> pic = tetsprite.plot("fluid.vtu")                      # doctest: +SKIP
>>> pic = tetsprite.plot(grid, "pressure", cmap="turbo",   # a PyVista UnstructuredGrid
...                      clim=(0, 5), screenshot="p.png")  # doctest: +SKIP

In Jupyter the returned :class:`Picture` shows itself (``_repr_png_``).
Defaults, chosen to show the whole data set at a glance:

* ``scalars``: the first field (by name) that is not constant;
* ``clim``: that field's range (for a time series, the range over every step);
* ``opacity``: rising linearly over ``clim`` to 0.95 per ``unit_distance``,
  which defaults to a quarter of the mesh's bounding-box diagonal: the
  densest value lets 5 % of the light through across a quarter of the mesh,
  and the lower values, which fill most of a typical field, much more, so
  the whole data set shows, its dense parts brightest (see
  :mod:`tetsprite.renderer.opacity` for ParaView's and VTK's meaning of
  opacity per unit distance and its exact conversion to extinction);
* ``camera``: CONTRACT.md's default view (looking down -z, framing the mesh).
"""

import os

import numpy as np

__all__ = ["plot", "Picture"]


class Picture:
    """A rendered picture.

    Attributes
    ----------
    image : (height, width, 4) float32, premultiplied RGBA (CONTRACT.md)
    frame : the renderer's Frame (timings, bytes uploaded, ...)
    mesh : TetMesh; field : str or None; clim : (lo, hi); tf : TransferFunction
    camera : Camera
    background : (3,) float in [0, 1], or None (transparent)
    """

    def __init__(self, image, frame, mesh, field, clim, tf, camera, background):
        self.image, self.frame, self.mesh, self.field = image, frame, mesh, field
        self.clim, self.tf, self.camera, self.background = clim, tf, camera, background

    def rgb8(self):
        """(h, w, 3) uint8 over the background (black when transparent)."""
        from .renderer.image import to_rgb8
        return to_rgb8(self.image, self.background if self.background is not None else (0, 0, 0))

    def _repr_png_(self):
        from .renderer.formats import png_bytes
        return png_bytes(self.image, self.background)

    def save(self, path):
        """Write the picture by extension (.png, .jpg, .npy); returns the Path."""
        from .renderer.formats import save_image
        bg = self.background if self.background is not None else (0.0, 0.0, 0.0)
        transparent = self.background is None and str(path).lower().endswith(".png")
        return save_image(self.image, path, background=bg, transparent=transparent)

    def __repr__(self):
        h, w = self.image.shape[:2]
        return (f"Picture({w}x{h}, field {self.field!r}, clim {self.clim[0]:g}..{self.clim[1]:g}, "
                f"{self.mesh.n_cells:,} tets)")


def _background(background):
    if background is None:
        return (0.0, 0.0, 0.0)
    if isinstance(background, str):
        if background == "transparent":
            return None
        from PIL import ImageColor
        try:
            return tuple(c / 255.0 for c in ImageColor.getrgb(background)[:3])
        except ValueError:
            raise ValueError(f"background {background!r} is not a colour name or #rrggbb; "
                             "use e.g. 'white', '#202030' or (r, g, b) in [0, 1]") from None
    bg = tuple(float(c) for c in background)
    if len(bg) != 3 or not all(0 <= c <= 1 for c in bg):
        raise ValueError(f"background must be (r, g, b) in [0, 1], got {background!r}")
    return bg


def _values(mesh, series, scalars, step):
    """(field name or None, (n,) float64 values, default clim)."""
    if scalars is None:
        scalars = mesh.default_field()
        if scalars is None:
            raise ValueError("the mesh has no point field to render; pass scalars= "
                             "(a field name or one value per point)")
    if isinstance(scalars, str):
        v = mesh.field(scalars)
        if series is not None:
            return scalars, v, series.value_range(scalars)
        return scalars, v, (float(np.nanmin(v)), float(np.nanmax(v)))
    v = np.asarray(scalars, dtype=np.float64)
    if v.shape != (mesh.n_points,):
        raise ValueError(f"scalars must be a field name or one value per point "
                         f"({mesh.n_points},), got shape {v.shape}")
    return None, v, (float(np.nanmin(v)), float(np.nanmax(v)))


def color_range(values_range, clim=None, log_scale=False):
    """(lo, hi) with lo < hi: ``clim``, else the field's range (for a log scale
    starting at most 3 decades below its top when the field reaches 0)."""
    lo, hi = (float(c) for c in (clim if clim is not None else values_range))
    if log_scale and clim is None and lo <= 0:
        lo = hi * 1e-3 if hi > 0 else lo
    if hi <= lo:
        hi = lo + (abs(lo) * 1e-6 or 1.0)
    return lo, hi


#: The default unit distance as a fraction of the bounding-box diagonal.
UNIT_FRACTION = 0.25


def default_unit_distance(mesh):
    """A quarter of the bounding-box diagonal of ``mesh`` (mesh units; 1 for a
    flat box): the default ``unit_distance``."""
    return UNIT_FRACTION * float(np.linalg.norm(np.ptp(mesh.points, axis=0))) or 1.0


def look(mesh, values_range, cmap="viridis", clim=None, opacity="linear", unit_distance=None,
         log_scale=False, reading="opacity"):
    """The transfer function and colour range of :func:`plot`'s options
    (no GL): ``(tf, clim, unit_distance)``."""
    from .renderer.opacity import transfer_function
    lo, hi = color_range(values_range, clim, log_scale)
    d = default_unit_distance(mesh) if unit_distance is None else float(unit_distance)
    tf = transfer_function((lo, hi), cmap=cmap, opacity="linear" if opacity is None else opacity,
                           unit_distance=d, log_scale=log_scale, reading=reading)
    return tf, (lo, hi), d


def plot(data, scalars=None, *, cmap="viridis", clim=None, opacity="linear",
         unit_distance=None, log_scale=False, camera=None, size=(512, 512), screenshot=None,
         background=None, scalar_bar=False, step=0, tf=None, zoom=None, roll=None,
         opacity_reading="opacity"):
    """Render ``data`` and return the :class:`Picture`.

    Parameters
    ----------
    data : a file path, TetMesh, TimeSeries, ``meshio.Mesh``, PyVista data set
        or VTK ``vtkDataSet`` (:func:`tetsprite.interop.as_mesh`)
    scalars : field name or (n,) float point values (default: the first
        non-constant field)
    cmap : colormap name (any matplotlib name, ``_r`` reversed) or Colormap
    clim : (lo, hi), the colour range (default: the field's range)
    opacity : "linear" (default), "linear_r", "flat", "sigmoid", "geom", ...,
        a number in [0, 1] or a list of values in [0, 1] over ``clim``:
        opacity per ``unit_distance`` (:mod:`tetsprite.renderer.opacity`)
    unit_distance : float, mesh units (default: a quarter of the bounding-box diagonal)
    log_scale : colours and opacity linear in log10 of the field
    camera : None, a Camera, a view name ("+x", "-y", "iso", ...), a PyVista
        cpos or a vtkCamera (:func:`tetsprite.sorter.named_views.camera_from`)
    size : (width, height) pixels
    screenshot : path to write (.png, .jpg, .npy), optional
    background : None (black), "transparent", a colour name or (r, g, b)
    scalar_bar : draw a colour bar (needs matplotlib)
    step : the time step of a time series
    tf : a TransferFunction to use instead of cmap/opacity/unit_distance
    zoom, roll : applied to the camera (:func:`~tetsprite.sorter.named_views.adjust`)
    opacity_reading : "opacity" (VTK's definition: ``a`` accumulated over
        ``unit_distance``) or "attenuation" (``tau = a / unit_distance``, as
        ParaView draws unstructured grids; :mod:`tetsprite.renderer.opacity`)
    """
    from .interop import as_mesh, kind_of
    from .renderer import Renderer
    from .sorter.named_views import adjust, camera_from
    if isinstance(data, (str, os.PathLike)):
        from .interop import read
        data = read(data)
    series = data if kind_of(data) == "series" else None
    mesh = as_mesh(data, step=step)
    name, values, vrange = _values(mesh, series, scalars, step)
    if tf is None:
        tf, clim, _ = look(mesh, vrange, cmap, clim, opacity, unit_distance, log_scale,
                           opacity_reading)
    else:
        clim = color_range(vrange, clim, log_scale)
    w, h = (int(s) for s in size)
    cam = adjust(camera_from(camera, mesh, aspect=w / h), zoom=zoom, roll=roll)
    bg = _background(background)
    with Renderer(w, h) as r:
        scene = r.scene(mesh, tf=tf, values=values)
        frame = r.render(scene, cam)
    image = frame.image
    if scalar_bar:
        from .renderer.scalar_bar import draw_scalar_bar
        t = None if series is None else float(series.times[step])
        image = draw_scalar_bar(image, tf, clim, name or "scalars", time=t)
    pic = Picture(image, frame, mesh, name, clim, tf, cam, bg)
    if screenshot is not None:
        pic.save(screenshot)
    return pic
