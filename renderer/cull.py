"""Which cells a frame draws, and through which path: plain numpy, no GL.

Per field and transfer function, :func:`visible_mask` finds the cells the
transfer function makes invisible; per view, :func:`classify_cells` sorts the
others into outside the view, point sprite, hull footprint (fits a sprite but
projects to at least ``hull_min`` pixels), or screen quad (too large for a
sprite, or reaching behind the eye) from bounding spheres; :func:`cull`
applies both to a visibility order (keeping its order) and :func:`runs` cuts
the result into draw calls of one program each.
"""

import numpy as np

__all__ = ["CULLED", "SPRITE", "QUAD", "NEAR", "HULL", "visible_mask", "classify_cells", "cull",
           "all_sprites", "hull_majority", "runs", "MIN_SPRITE_RUN"]

# Cell classes of classify_cells.
CULLED, SPRITE, QUAD, NEAR, HULL = 0, 1, 2, 3, 4

#: Sprite runs shorter than this between quad runs are drawn as quads too
#: (one draw call fewer; the quad path draws every cell correctly).
MIN_SPRITE_RUN = 256


def visible_mask(lo, hi, tf, offset=0.0):
    """Cells whose scalar range meets positive extinction.

    A linear field takes every value of ``[lo, hi]`` inside a cell, so the cell
    is invisible exactly when the extinction is zero on that whole range
    (emission-absorption: no extinction, no colour) -- not merely at its four
    vertices, since a transfer function may peak between them.

    lo, hi : (m,) float, per-cell scalar range (:func:`cell_ranges`), field
        units less ``offset`` (the float32 the shader reads,
        :func:`~tetsprite.renderer.buffers.field_offset`)
    tf : TransferFunction (its ``transparent(lo, hi)`` decides, in float64)
    offset : float, added back to ``lo`` and ``hi`` in float64

    Returns
    -------
    (m,) bool, True where the cell may contribute.
    """
    if offset:
        lo = np.add(lo, offset, dtype=np.float64)
        hi = np.add(hi, offset, dtype=np.float64)
    return ~np.asarray(tf.transparent(lo, hi), dtype=bool)


def classify_cells(centres, radii, frame, limit, paper_near=False, hull_min=np.inf,
                   return_size=False):
    """Per view: which cells to draw, and through which path.

    Parameters
    ----------
    centres : (m, 3) float32, radii : (m,) float32
        Bounding spheres (:func:`bounding_spheres`), recentred coordinates.
    frame : LocalFrame
        The view in recentred coordinates (:class:`tetsprite.sorter.view.LocalFrame`).
    limit : float
        Largest point-sprite size in pixels.
    paper_near : bool
        Mark cells that reach behind the eye plane ``NEAR`` instead of ``QUAD``
        (the paper's projection needs every vertex in front of the eye).
    hull_min : float
        Cells that fit a sprite whose sprite would be at least this many
        pixels wide are ``HULL`` (0: every such cell; inf: none).
    return_size : bool
        Also return each cell's sprite size in pixels ((m,) float32, the
        bounding sphere's projected diameter plus 1 px of padding).

    Returns
    -------
    (m,) uint8: ``CULLED`` (entirely outside the view: beside the frustum or
    behind the eye), ``SPRITE`` (bounding box of its projection fits a point
    sprite), ``HULL`` (fits, drawn with the hull footprint), ``QUAD`` (drawn as a screen quad by the geometry-shader path),
    ``NEAR`` (``paper_near`` only).

    The tests are conservative (spheres): a cell kept may still turn out
    invisible, a cell culled never is.
    """
    c = np.asarray(centres, dtype=np.float32)
    r = np.asarray(radii, dtype=np.float32)
    basis = np.stack([frame.right, frame.up, frame.forward]).astype(np.float32)
    d = c - np.asarray(frame.origin, dtype=np.float32)
    # Three dot products per cell, not a matrix product: numpy hands (m, 3) @
    # (3, 3) to the BLAS, whose worker threads then spin for a while and take a
    # core from the GL driver's threads drawing the frame (on 2 cores: frames
    # of the 133k-tet Delaunay scene 10 % longer).
    x, y, z = (d[:, 0] * b[0] + d[:, 1] * b[1] + d[:, 2] * b[2] for b in basis)
    sx, sy = np.float32(frame.sx), np.float32(frame.sy)
    w, h = float(frame.width), float(frame.height)
    # Pixels per unit of the image plane, and the sprite's padding (pixels).
    ppu = np.float32(max(0.5 * w / float(sx), 0.5 * h / float(sy)))
    pad = np.float32(1.0)
    out = np.full(len(c), SPRITE, dtype=np.uint8)
    if not frame.perspective:
        outside = (np.abs(x) - r > sx) | (np.abs(y) - r > sy)
        size = 2 * r * ppu + pad
        out[size >= hull_min] = HULL
        big = size > limit
        out[big] = QUAD
        out[outside] = CULLED
        return (out, size) if return_size else out
    behind = z + r <= 0
    front = z - r
    near = front <= 1e-6 * np.maximum(np.abs(z), r)
    safe = np.where(near, np.float32(1), front)
    zz = np.where(near, np.float32(1), z)
    # |X/Z - x/z| <= r |q| / ((z - r) z) for every point of the sphere.
    rad = r * np.sqrt(x * x + y * y + z * z) / (safe * zz)
    outside = ~near & ((np.abs(x / zz) - rad > sx) | (np.abs(y / zz) - rad > sy))
    size = 2 * rad * ppu + pad
    out[size >= hull_min] = HULL
    big = size > limit
    out[big] = QUAD
    out[near] = NEAR if paper_near else QUAD
    out[outside | behind] = CULLED
    return (out, size) if return_size else out


def all_sprites(frame, mesh_radius, max_radius, limit):
    """True when every cell is in view and fits a sprite (``limit`` pixels):
    orthographic, decided from the mesh's bounding sphere (``mesh_radius``
    about the recentred origin) and the largest cell's radius."""
    if frame.perspective:
        return False
    o = np.asarray(frame.origin)
    x = float(np.dot(-o, frame.right))
    y = float(np.dot(-o, frame.up))
    inside = abs(x) + mesh_radius <= frame.sx and abs(y) + mesh_radius <= frame.sy
    ppu = 0.5 * frame.height / frame.sy
    return inside and 2 * float(max_radius) * ppu + 1.0 <= limit


def hull_majority(classes, size):
    """Every sprite cell ``HULL`` when the cells classed ``HULL`` (sprites at
    least ``hull_min`` pixels wide) hold at least half of the sprite pixels
    (sum of ``size``^2) of the cells that fit a sprite (``SPRITE`` or
    ``HULL``), else ``classes`` unchanged.

    The cells large enough for the hull lie scattered through a visibility
    order, so most of their runs are shorter than the shortest hull run worth
    a draw call (:func:`runs`) and would go back to the sprite; when they make
    most of the fragments, one footprint for all cells keeps the runs long.
    Measured on llvmpipe (2 cores, bench scenes at 256-1024 px), draw time
    with every fitting cell on the hull over the sprite's: median sprite
    14 px 1.06-1.23, 18 px 0.82 (Delaunay), 23 px 0.69-0.80 (Delaunay),
    28 px 0.87-0.96.

    classes : (d,) uint8; size : (d,) float, sprite sizes in pixels
    (:func:`classify_cells`) -> (d,) uint8 (a new array when changed)
    """
    cls = np.asarray(classes, dtype=np.uint8)
    hull = cls == HULL
    fit = hull | (cls == SPRITE)
    if not hull.any():
        return cls
    area = np.square(np.asarray(size, dtype=np.float64))
    if 2.0 * float(area[hull].sum()) < float(area[fit].sum()):
        return cls
    return np.where(fit, np.uint8(HULL), cls)


def cull(order, frame, centres, radii, mesh_radius, visible, limit, paper_near=False, enabled=True,
         hull_min=np.inf, majority=False):
    """The cells of ``order`` to draw and their classes.

    order : (k,) int32, front to back; frame : LocalFrame
    centres, radii : bounding spheres of every cell; mesh_radius : float
    visible : (m,) bool or None, :func:`visible_mask` (None: every cell)
    limit : largest sprite in pixels; paper_near, hull_min : see :func:`classify_cells`
    enabled : False draws every cell of ``order`` (off-screen ones as quads)
    majority : apply :func:`hull_majority` to the classes drawn

    Returns drawn (d,) int32, classes (d,) uint8, and the numbers of cells
    culled by the transfer function and by the view.
    """
    m = len(centres)
    n_tf = 0
    if enabled and visible is not None:
        keep = visible[order]
        n_tf = int(len(order) - keep.sum())
        order = order[keep]
    r_max = float(radii.max()) if len(radii) else 0.0
    if all_sprites(frame, mesh_radius, r_max, min(limit, hull_min - 1e-3)):
        return order, np.full(len(order), SPRITE, np.uint8), n_tf, 0
    if len(order) < m // 4:
        cls, size = classify_cells(centres[order], radii[order], frame, limit, paper_near,
                                   hull_min, return_size=True)
    else:
        cls, size = classify_cells(centres, radii, frame, limit, paper_near, hull_min,
                                   return_size=True)
        cls, size = cls[order], size[order]
    if not enabled:
        # Drawn anyway: the quad path draws any cell (nothing, if off screen).
        cls[cls == CULLED] = QUAD
        return order, hull_majority(cls, size) if majority else cls, n_tf, 0
    keep = cls != CULLED
    cls = hull_majority(cls[keep], size[keep]) if majority else cls[keep]
    return order[keep], cls, n_tf, int(len(order) - keep.sum())


def runs(classes, min_sprite_run=MIN_SPRITE_RUN, min_hull_run=MIN_SPRITE_RUN):
    """Runs of equal class in draw order: list of (class, start, count).

    Hull runs shorter than ``min_hull_run`` become sprite runs, and sprite
    runs shorter than ``min_sprite_run`` between quad runs become quads (each path draws those cells correctly), so that
    scattered large cells do not cost a draw call per switch.
    """
    if len(classes) == 0:
        return []
    cls = np.asarray(classes, dtype=np.uint8)
    if (cls == HULL).any():
        starts, counts = _segments(cls)
        short = (cls[starts] == HULL) & (counts < min_hull_run)
        if short.any():
            cls = np.where(np.repeat(short, counts), np.uint8(SPRITE), cls)
    starts, counts = _segments(cls)
    if len(starts) > 1:
        short = (cls[starts] == SPRITE) & (counts < min_sprite_run)
        if short.any():
            # Absorbed sprites take the plain quad path; NEAR cells stay NEAR.
            cls = np.where(np.repeat(short, counts), np.uint8(QUAD), cls)
            starts, counts = _segments(cls)
    return [(int(cls[s]), int(s), int(c)) for s, c in zip(starts, counts)]


def _segments(cls):
    """Starts and lengths of the runs of equal values of ``cls`` (k,)."""
    starts = np.concatenate([[0], np.flatnonzero(cls[1:] != cls[:-1]) + 1])
    return starts, np.diff(np.concatenate([starts, [len(cls)]]))
