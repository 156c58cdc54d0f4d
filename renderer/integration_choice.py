"""``Renderer(integration="auto")``, the default: the per-fragment
integration of the transfer function's pieces where it draws about as fast
as the pre-integration table (below), else the table where it is accurate
on the scene, and the pieces where it is not.

The table is exact at its texels only; between them it interpolates the
segment integral trilinearly in (entry value, exit value, length).  Where a
cell's optical depth is large, that integral changes faster along the scalar
axes than the texels follow: the colour of an opaque segment is that of the
first ``1 / depth`` of it, a scale that shrinks with the depth while the
texel spacing does not.  No texel count fixes this for every depth, and it
is invisible to the table's own checks (they look at the transfer function,
not at the depths the mesh gives it).

So the choice is made on the scene's own segments.  :func:`sample_segments`
draws ray segments through cells the transfer function leaves visible: a
cell at random, a point on one of its faces and a point on another, the
field linear in between (a straight ray enters and leaves a tetrahedron
through two faces), every second one cut short (rays near an edge or a
corner, served by the table's shortest lengths).  :func:`table_error`
compares what the table's lookup gives
(:meth:`~.preintegration.PreintegrationTable.segment`, the fragment stage's
recipe in float64) with the exact integral
(:meth:`~.segments.SegmentIntegrator.segment`), and :func:`choose` takes the
pieces where the mean of the largest 1 % of the :data:`SAMPLES` segment
errors (``tail_255``) exceeds :data:`TAIL_TOLERANCE` (when the function has
at most :data:`~.pieces.MAX_POINTS` control points; else the table stays,
with a warning).  The tail's mean, not the largest error: the largest of
4096 draws from a heavy tail moved 3-10x between seeds, the tail's mean
within 2x.

Calibration (4096 segments, seeds 0-4, the default table; image errors at
96^2 against the exact reference): on the eight scenes of the speed-vs-error
report the tail is 0.008-0.049/255; on the 20k-point ball under the narrow
band of optical depth 10, 20 and 50 across it is 0.08-0.11, 0.12-0.20 and
0.27-0.50/255, where the table's image is off by up to 0.62, 1.10 and
4.84/255; on a 6^3 grid with cells of optical depth in the hundreds
0.64-1.9/255 (image at 64^2 off by 2.65/255 with the table, 0.006/255 with
the pieces).  The image's largest error was 0.7-13x the tail's mean,
so :data:`TAIL_TOLERANCE` is the accuracy goal's 2/255 over 16.  It errs
towards the pieces: a segment's error counts fully even where what lies in
front hides it (a 24^3 grid under the band at depth 300: the tail says
pieces, the table's image is within 0.03/255).

The pieces are also taken for speed, before the table is probed, where
they cost about what the table's lookup does (:func:`fast_pieces`): a
function on a linear scale whose pieces need no quadrature
(:func:`~.pieces.needs_quadrature`: the program is then a few closed forms
per piece), whose features made the table grow past the renderer's
``table_res`` (more scalar texels for narrow features, or more length
layers for deep ones: a larger table to build and to read) and whose
control points the probed segments
cross :data:`FAST_CROSSINGS` times or fewer on average (:func:`crossings`;
each one crossed is one more trip through the fragment stage's loop).
Calibration (``tetsprite bench integration-speed``,
bench/results/integration_speed.md: llvmpipe on 2 cores, table and pieces
drawn in alternating rounds on one view): on the 11 scenes it takes the
pieces for speed (the narrow and deep bands on the 20k-point ball and the
24^3 grid, functions of 2-31 constant-colour bands on the ball and on 4^3-
24^3 grids, the termination benchmark's functions on the 1.25M-tet grid;
0.02-0.96 crossings) they drew at 0.78-1.09x the table's frame time, with
no trend in the crossings; they are exact, and no table is built (0.3-4 s).
Where the table kept the renderer's size the lean pieces measured
0.87-1.11x (1.11x: the 1.25M-tet grid, every cell visible under viridis),
so the table stays there; at 1.8-6.1 crossings (31 bands on 2^3-8^3 grids)
they measured 1.56-1.74x.
Functions that need the quadrature (colour and extinction ramping together,
the wide bands of the speed-vs-error report) drew at 1.44-1.62x and keep
the table where it is accurate.
"""

import numpy as np

from .pieces import needs_quadrature

__all__ = ["SAMPLES", "SEED", "TAIL", "TAIL_TOLERANCE", "FAST_CROSSINGS", "sample_segments",
           "table_error", "crossings", "fast_pieces", "choose"]

#: Segments probed per scene and transfer function.
SAMPLES = 4096
#: Seed of the probe's random draw (the choice is reproducible).
SEED = 0
#: The share of the probed segments, the largest errors, whose mean is the tail.
TAIL = 0.01
#: The tail's mean error (opacity and premultiplied colour, 0..1) above
#: which "auto" integrates per fragment: 2/255 / 16.
TAIL_TOLERANCE = 0.125 / 255.0
#: Mean control points crossed per probed segment up to which "auto" takes
#: the pieces for speed (functions on a linear scale without quadrature).
FAST_CROSSINGS = 1.0

# The three other faces of each vertex's opposite face: face k leaves vertex k out.
_FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


def sample_segments(points, tets, values, cells=None, n=SAMPLES, seed=SEED):
    """Ray segments through random cells.

    points : (n_points, 3) float, tets : (m, 4) int, values : (n_points,)
    float, the field at the points; cells : (k,) int, the cells to draw from
    (default: all); n : segments; seed : of the random draw.

    Returns ``(s_front, s_back, length)``, three (n',) float64 arrays: the
    field at a point of one face of the cell and at a point of another
    (uniform on each face), and the distance between them; every second
    segment is cut to a random fraction ``u**4`` of itself from its front
    (the short crossings of rays near an edge or a corner).  Segments whose
    field is not finite are left out (n' <= n); none when ``cells`` is empty.
    """
    rng = np.random.default_rng(seed)
    pool = np.arange(len(tets)) if cells is None else np.asarray(cells)
    if len(pool) == 0 or n <= 0:
        empty = np.zeros(0)
        return empty, empty.copy(), empty.copy()
    t = np.asarray(tets)[pool[rng.integers(0, len(pool), n)]]        # (n, 4)
    first = rng.integers(0, 4, n)
    second = (first + rng.integers(1, 4, n)) % 4
    p = np.asarray(points, np.float64)[t]                           # (n, 4, 3)
    v = np.asarray(values, np.float64)[t]                           # (n, 4)
    ends = []
    for face in (first, second):
        w = np.zeros((n, 4))
        np.put_along_axis(w, _FACES[face], rng.dirichlet(np.ones(3), n), axis=1)
        ends.append((np.einsum("nk,nkd->nd", w, p), (w * v).sum(axis=1)))
    (p0, s0), (p1, s1) = ends
    # Every second segment shortened to a random fraction u**4 of itself (from
    # 1 to ~1e-4, most of them short): rays that clip an edge or a corner,
    # which the table's shortest lengths serve.
    frac = np.ones(n)
    frac[1::2] = rng.random(n // 2) ** 4
    s1 = s0 + (s1 - s0) * frac
    length = np.linalg.norm(p1 - p0, axis=1) * frac
    ok = np.isfinite(s0) & np.isfinite(s1) & np.isfinite(length)
    return s0[ok], s1[ok], length[ok]


def table_error(table, tf, segments, texel_dtype=None) -> dict:
    """How far ``table`` (a PreintegrationTable of ``tf``) is from the exact
    segment integrals of ``segments`` (``(s_front, s_back, length)``, as
    :func:`sample_segments` returns them).  ``texel_dtype``: the dtype the
    table is uploaded in (``np.float16`` for ``table_format="f2"``; None:
    float32 as built), so that the probe reads the texels the GPU reads.

    Each segment's error is its largest difference over the four
    premultiplied RGBA channels.  Returns ``{"max_255", "tail_255",
    "rms_255", "samples"}``: the largest, the mean of the largest
    :data:`TAIL` share (at least one) and the root mean square, in 1/255
    units (all 0 for no segments).
    """
    s0, s1, length = segments
    if len(s0) == 0:
        return {"max_255": 0.0, "tail_255": 0.0, "rms_255": 0.0, "samples": 0}
    got = table.segment(s0, s1, length, tf, texel_dtype)
    exact = tf.integrator.segment(s0, s1, length)
    d = 255.0 * np.abs(got - exact).max(axis=1)
    k = max(1, int(round(TAIL * len(d))))
    tail = np.partition(d, len(d) - k)[len(d) - k:]
    return {"max_255": float(d.max()), "tail_255": float(tail.mean()),
            "rms_255": float(np.sqrt(np.mean(d * d))), "samples": int(len(d))}


def crossings(tf, segments) -> float:
    """The mean number of ``tf``'s control points (field units) strictly
    inside each segment's field interval (``segments`` as
    :func:`sample_segments` returns them): the pieces past the first that
    the fragment stage walks for such a segment.  A proxy, calibrated as it
    is: half the probed segments are cut short, and the mean is over
    segments, not weighted by the fragments they stand for.  On a log scale
    it leaves out the pieces' geometric cuts.  0 for no segments."""
    s0, s1, _ = segments
    if len(s0) == 0:
        return 0.0
    lo, hi = np.minimum(s0, s1), np.maximum(s0, s1)
    s = np.asarray(tf.s, np.float64)
    inside = np.searchsorted(s, hi, "left") - np.searchsorted(s, lo, "right")
    return float(np.maximum(inside, 0).mean())


def fast_pieces(tf, segments, fits_pieces: bool, table_grew: bool):
    """``(fast, crossed)``: whether the pieces draw about as fast as the
    table for ``tf`` on ``segments``: there are segments, the control points
    fit, the scale is linear, no piece needs the quadrature, the table had
    to grow past the renderer's ``table_res`` (``table_grew``: more scalar
    texels or more length layers) and :func:`crossings` is at most
    :data:`FAST_CROSSINGS`; and the crossings (None where the other
    conditions already fail)."""
    if (len(segments[0]) == 0 or not (fits_pieces and table_grew) or tf.scale != "linear"
            or needs_quadrature(tf)):
        return False, None
    crossed = crossings(tf, segments)
    return crossed <= FAST_CROSSINGS, crossed


def choose(error, fits_pieces: bool) -> str:
    """``"pieces"`` where the probed table's tail (``error["tail_255"]``,
    :func:`table_error`) is over :data:`TAIL_TOLERANCE` and the function's
    control points fit the per-fragment arrays (``fits_pieces``), else
    ``"table"``."""
    if error["tail_255"] > 255.0 * TAIL_TOLERANCE and fits_pieces:
        return "pieces"
    return "table"
