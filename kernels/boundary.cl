/* The exact mode's boundary pass on the device: the extra visibility edges
 * of a non-convex or disconnected mesh for the pixel-centre rays of one
 * image (the same edges as tetsprite.sorter.nonconvex.boundary_edges, the
 * numpy oracle).
 *
 * CONTROL FLOW
 *   The host projects the boundary triangles that face the eye or away from
 *   it (edge-on ones dropped, perspective ones clipped at the near plane)
 *   to pixel coordinates x, y and depth z, in float64, with the oracle's
 *   own code, and uploads them as tri[9t .. 9t+9) = x0 x1 x2 y0 y1 y2 z0 z1 z2,
 *   with cellf[t] = the cell behind triangle t | FACE_ENTRY where the ray
 *   enters the mesh through it (none where it leaves).
 *   (host)         each triangle's pixel-centre box (the oracle's), and per
 *                  image row the triangles whose box spans it and their box
 *                  widths summed, as exclusive sums: rowstart (where a row's
 *                  triangles go in bins) and candstart (where its fragments
 *                  go in the scratch), uploaded in one int64 array info[]
 *                  with a zeroed cursor per row and the state words; rows
 *                  are split into slabs whose candidates fit the scratch.
 *   1. bin_fill    per triangle: the same box, its index into each of its
 *                  rows' bins, and the columns of that row it can cover
 *                  (its span).
 *   2. rows        per image row of a slab: counts the spans crossing each
 *                  pixel, tests coverage of the pixel centres in the spans
 *                  (inclusive on edges), places the fragments pixel by pixel
 *                  in its share of the scratch, sorts each pixel's list
 *                  by (depth, exits before entries, triangle index) -- the
 *                  oracle's stable lexsort -- and for every exit followed by
 *                  an entry of another cell that is not its face neighbour
 *                  inserts the edge (exit cell -> entry cell) into a hash
 *                  set; a new edge is appended to edges[].  An edge the
 *                  previous pixel of the row already had is not looked up
 *                  again.
 *   (host)         reads the state words and the edges; on a full set it
 *                  grows the set and runs step 2 again.  The set is not
 *                  cleared between views: each view has its own generation
 *                  in the keys, and a slot of another generation is free.
 *
 *   The banded path (B. bands) does steps 1 and 2 in one launch, with no
 *   per-row words from the host: P. project (the oracle's facing test,
 *   projection and pixel box per boundary triangle, on the device, from the
 *   mesh's boundary uploaded once) or the host (views that reach the near
 *   plane: it clips) gives the triangles and their pixel boxes; each work-item takes a band of rows, lists the triangles
 *   whose box meets its band, and per row the ones that span it, and treats
 *   the row as step 2 does in its own scratch.  The host takes it when the
 *   per-band lists (k triangles each at most) fit the budget; a row over
 *   the scratch is reported with its size and the view runs again with a
 *   scratch that holds it.
 *
 * Coverage and depth use the oracle's expressions in its order of
 * operations, float64, with contraction into fused multiply-adds off, so
 * that every fragment is bit for bit the oracle's.
 */
#pragma OPENCL FP_CONTRACT OFF
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL EXTENSION cl_khr_int64_base_atomics : enable

/* From tetsprite.sorter.constants as -D options:
 *   BND_CELL_BITS, BND_GEN_SHIFT       edge keys gen << GEN_SHIFT | src << CELL_BITS | dst
 *   BND_ST_EDGES, BND_ST_FULL,         the state words (int64): edges found; set full;
 *   BND_ST_FRAGS                       fragments
 *   BND_PREV_MAX                       edges of the previous pixel remembered */
#if !defined(BND_CELL_BITS) || !defined(BND_GEN_SHIFT) || !defined(BND_ST_EDGES) || \
    !defined(BND_ST_FULL) || !defined(BND_ST_FRAGS) || !defined(BND_PREV_MAX)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif

#ifndef BLOCK
#define BLOCK 1
#endif
/* From the table (tetsprite.sorter.constants): the banded path's out[]
 * holds its state words, then its edges from word BND_OUT_HEAD on; BND_ST_NEED is the
 * word that holds the largest row's candidate pixels when they did not fit
 * its scratch, BND_ST_CLIP the word project raises when a triangle reaches the
 * near plane (the host then projects the view itself). */
#if !defined(BND_ST_NEED) || !defined(BND_ST_CLIP) || !defined(BND_OUT_HEAD)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif
/* PERSP (0 or 1) is a build-time define: perspective depths are 1 / the
 * screen-linear 1/z, and fragments at depth <= 0 are left out. */

#define FACE_ENTRY 0x80000000u
/* Boxes narrower than this many columns are their own span (banded path). */
#define NARROW_BOX 8
#define CELL_MASK 0x7FFFFFFFu

/* One projected triangle in registers. */
typedef struct {
    double x[3], y[3], z[3];
} tri_t;

inline tri_t load_tri(__global const double *restrict tri, int t)
{
    __global const double *p = tri + 9 * (size_t)t;
    tri_t r;
    for (int k = 0; k < 3; ++k) {
        r.x[k] = p[k];
        r.y[k] = p[3 + k];
        r.z[k] = p[6 + k];
    }
    return r;
}

/* The pixel-centre box of a triangle: columns x..y, rows z..w (empty when
 * y < x or w < z), as the oracle (nonconvex.pixel_boxes) clips it. */
inline int4 pixel_box(const tri_t *T, int W, int H)
{
    double xmin = fmin(fmin(T->x[0], T->x[1]), T->x[2]);
    double xmax = fmax(fmax(T->x[0], T->x[1]), T->x[2]);
    double ymin = fmin(fmin(T->y[0], T->y[1]), T->y[2]);
    double ymax = fmax(fmax(T->y[0], T->y[1]), T->y[2]);
    int4 b;
    b.x = (int)clamp(ceil(xmin - 0.5), 0.0, (double)W);
    b.y = (int)clamp(floor(xmax - 0.5), -1.0, (double)(W - 1));
    b.z = (int)clamp(ceil(ymin - 0.5), 0.0, (double)H);
    b.w = (int)clamp(floor(ymax - 0.5), -1.0, (double)(H - 1));
    return b;
}

/* Where the line y = py crosses the edge (xa, ya) - (xb, yb): widens
 * [*xl, *xr] to hold that point (both ends for an edge along the line). */
inline void edge_cross(double xa, double ya, double xb, double yb, double py,
                       double *xl, double *xr)
{
    double lo = ya < yb ? ya : yb, hi = ya < yb ? yb : ya;
    if (py < lo || py > hi)
        return;
    double x0 = xa, x1 = xb;
    if (ya != yb)
        x0 = x1 = xa + (py - ya) * (xb - xa) / (yb - ya);
    double m0 = x0 < x1 ? x0 : x1, m1 = x0 < x1 ? x1 : x0;
    *xl = m0 < *xl ? m0 : *xl;
    *xr = m1 > *xr ? m1 : *xr;
}

/* The columns lo..hi of row j (pixel centres at y = j + 0.5) that can hold
 * a fragment of the triangle: where the row's line crosses its edges,
 * widened by far more than the rounding of either this or the coverage
 * test, within its box b.  Only a filter: the coverage test decides. */
inline int2 row_span(const tri_t *T, int j, int4 b)
{
    double py = (double)j + 0.5;
    double xl = INFINITY, xr = -INFINITY;
    edge_cross(T->x[0], T->y[0], T->x[1], T->y[1], py, &xl, &xr);
    edge_cross(T->x[1], T->y[1], T->x[2], T->y[2], py, &xl, &xr);
    edge_cross(T->x[2], T->y[2], T->x[0], T->y[0], py, &xl, &xr);
    if (!(xl <= xr))
        return (int2)(b.x, b.y);
    double big = fabs(T->x[0]) + fabs(T->x[1]) + fabs(T->x[2]);
    double eps = 1e-6 + 1e-9 * big;
    /* columns i with xl - eps <= i + 0.5 <= xr + eps, within b (the box is
     * never wider than the image, so the bounds fit an int once clamped) */
    double l = xl - eps - 0.5, r = xr + eps - 0.5;
    if (l > (double)b.y || r < (double)b.x)
        return (int2)(1, 0);
    int il = b.x, ir = b.y;
    if (l > (double)b.x) {
        il = (int)l;
        il += (double)il < l;
    }
    if (r < (double)b.y) {
        ir = (int)r;
        ir -= (double)ir > r;
    }
    return (int2)(il, ir);
}

/* The per-row words of one view, one int64 array from the host:
 * rowstart[H + 1], candstart[H + 1], cursor[H] (zeros), state[BND_ST_SIZE]. */
#define ROWSTART(info, H) (info)
#define CANDSTART(info, H) ((info) + (H) + 1)
#define CURSOR(info, H) ((info) + 2 * (H) + 2)
#define STATE(info, H) ((info) + 3 * (H) + 2)

/* 1. Reads tri, rowstart; writes bins and span (one entry per (triangle,
 * row)), counting in cursor. */
__kernel void bin_fill(__global const double *restrict tri, const int k, const int W,
                       const int H, __global long *info, __global int *restrict bins,
                       __global int2 *restrict span)
{
    __global const long *rowstart = ROWSTART(info, H);
    volatile __global long *cursor = CURSOR(info, H);
    int t0 = get_global_id(0) * BLOCK, t1 = min(k, t0 + BLOCK);
    for (int t = t0; t < t1; ++t) {
        tri_t T = load_tri(tri, t);
        int4 b = pixel_box(&T, W, H);
        if (b.y < b.x)
            continue;
        for (int j = b.z; j <= b.w; ++j) {
            int q = (int)(rowstart[j] + atom_inc(&cursor[j]));
            bins[q] = t;
            span[q] = row_span(&T, j, b);
        }
    }
}

/* Adds edge a -> b to the set of generation gen (open addressing; a slot
 * of another generation is free); a new edge is appended to edges[].
 * Stops adding, and raises the FULL word, once cap edges are in. */
inline void insert_edge(volatile __global ulong *table, const uint mask, const ulong gen,
                        __global ulong *edges, const long cap, volatile __global long *state,
                        int a, int b)
{
    ulong edge = ((ulong)a << BND_CELL_BITS) | (ulong)b;
    ulong key = (gen << BND_GEN_SHIFT) | edge;
    uint slot = (uint)((edge * 0x9E3779B97F4A7C15ul) >> 32) & mask;
    for (uint probe = 0; probe <= mask;) {
        ulong v = table[slot];
        if ((v >> BND_GEN_SHIFT) != gen) {
            if (atom_cmpxchg(&table[slot], v, key) == v) {
                long n = atom_inc(&state[BND_ST_EDGES]);
                if (n < cap)
                    edges[n] = key;
                else
                    state[BND_ST_FULL] = 1;
                return;
            }
            continue;          /* the slot changed under us: look at it again */
        }
        if (v == key)
            return;
        slot = (slot + 1) & mask;
        ++probe;
    }
    state[BND_ST_FULL] = 1;
}

inline int neighbours(__global const int *nbr, int a, int b)
{
    __global const int *n = nbr + 4 * (size_t)a;
    return n[0] == b || n[1] == b || n[2] == b || n[3] == b;
}

/* The fragments of triangle T (sort key kt) in columns sp of row j: the
 * oracle's edge functions at the pixel centres (the factors that do not
 * depend on the column computed once, by the same operations), its
 * barycentric weights and depth; appended to each pixel's list at end[i].
 * Returns the number of fragments. */
inline int cover_span(const tri_t *T, uint kt, int j, int2 sp, __global int *restrict end,
                      __global double *restrict dep, __global uint *restrict key)
{
    double py = (double)j + 0.5;
    double X0 = T->x[0], X1 = T->x[1], X2 = T->x[2];
    double Y0 = T->y[0], Y1 = T->y[1], Y2 = T->y[2];
    double c0 = (X2 - X1) * (py - Y1), d0 = Y2 - Y1;
    double c1 = (X0 - X2) * (py - Y2), d1 = Y0 - Y2;
    double c2 = (X1 - X0) * (py - Y0), d2 = Y1 - Y0;
#if PERSP
    double w0 = 1.0 / T->z[0], w1 = 1.0 / T->z[1], w2 = 1.0 / T->z[2];
#else
    double w0 = T->z[0], w1 = T->z[1], w2 = T->z[2];
#endif
    int n = 0;
    for (int i = sp.x; i <= sp.y; ++i) {
        double px = (double)i + 0.5;
        double e0 = c0 - d0 * (px - X1);
        double e1 = c1 - d1 * (px - X2);
        double e2 = c2 - d2 * (px - X0);
        double tot = e0 + e1 + e2;
        if (!(tot != 0.0 && ((e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) ||
                             (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0))))
            continue;
        double d = e0 / tot * w0 + e1 / tot * w1 + e2 / tot * w2;
#if PERSP
        d = 1.0 / d;
        if (!(d > 0.0))
            continue;
#endif
        int p = end[i]++;
        dep[p] = d;
        key[p] = kt;
        ++n;
    }
    return n;
}

/* One image row j (see rows and bands below): its triangles are
 * bins[b0 .. b1) with their spans span[b0 .. b1); start and end (W + 1 ints
 * each) are the work-item's, dep and key the row's share of the scratch
 * (room for every column of every span). */
inline void one_row(__global const double *restrict tri, __global const uint *restrict cellf,
                    __global const int *restrict nbr, const int b0, const int b1,
                    __global const int *restrict bins, __global const int2 *restrict span,
                    const int W, const int j, __global int *restrict start,
                    __global int *restrict end, __global double *restrict dep,
                    __global uint *restrict key, volatile __global ulong *table,
                    const uint mask, const ulong gen, __global ulong *edges, const long cap,
                    volatile __global long *state)
{
    /* the columns the spans occupy; how many spans cross each pixel */
    int lo = W, hi = -1;
    for (int q = b0; q < b1; ++q) {
        int2 sp = span[q];
        if (sp.x <= sp.y) {
            lo = min(lo, sp.x);
            hi = max(hi, sp.y);
        }
    }
    if (hi < lo)
        return;
    for (int i = lo; i <= hi + 1; ++i)
        start[i] = 0;
    for (int q = b0; q < b1; ++q) {
        int2 sp = span[q];
        if (sp.x <= sp.y) {
            start[sp.x]++;
            start[sp.y + 1]--;
        }
    }
    for (int i = lo, run = 0, c = 0; i <= hi; ++i) {
        run += start[i];
        start[i] = end[i] = c;
        c += run;
    }
    int n = 0;
    for (int q = b0; q < b1; ++q) {
        int2 sp = span[q];
        if (sp.x > sp.y)
            continue;
        int t = bins[q];
        tri_t T = load_tri(tri, t);
        /* sort key after the depth: exits before entries, then the triangle
         * index -- the order of the oracle's stable lexsort */
        n += cover_span(&T, (cellf[t] & FACE_ENTRY) | (uint)t, j, sp, end, dep, key);
    }
    if (n == 0)
        return;
    atom_add(&state[BND_ST_FRAGS], (long)n);
    int prev_a[BND_PREV_MAX], prev_b[BND_PREV_MAX], cur_a[BND_PREV_MAX], cur_b[BND_PREV_MAX];
    int n_prev = 0;
    for (int i = lo; i <= hi; ++i) {
        int s = start[i], e = end[i];
        int n_cur = 0;
        /* insertion sort of pixel i's fragments by (depth, key) */
        for (int p = s + 1; p < e; ++p) {
            double dp = dep[p];
            uint kp = key[p];
            int r = p - 1;
            while (r >= s && (dep[r] > dp || (dep[r] == dp && key[r] > kp))) {
                dep[r + 1] = dep[r];
                key[r + 1] = key[r];
                --r;
            }
            dep[r + 1] = dp;
            key[r + 1] = kp;
        }
        for (int p = s; p + 1 < e; ++p) {
            uint k0 = key[p], k1 = key[p + 1];
            /* an exit followed by an entry */
            if ((k0 & FACE_ENTRY) || !(k1 & FACE_ENTRY))
                continue;
            int a = (int)(cellf[k0 & CELL_MASK] & CELL_MASK);
            int c = (int)(cellf[k1 & CELL_MASK] & CELL_MASK);
            if (a == c)
                continue;
            int seen = 0;
            for (int r = 0; r < n_prev; ++r)
                seen |= (prev_a[r] == a) & (prev_b[r] == c);
            if (n_cur < BND_PREV_MAX) {
                cur_a[n_cur] = a;
                cur_b[n_cur] = c;
                ++n_cur;
            }
            if (!seen && !neighbours(nbr, a, c))
                insert_edge(table, mask, gen, edges, cap, state, a, c);
        }
        for (int r = 0; r < n_cur; ++r) {
            prev_a[r] = cur_a[r];
            prev_b[r] = cur_b[r];
        }
        n_prev = n_cur;
    }
}

/* 2. Rows row0 .. row0 + nrows of one slab: work-item g of G takes rows
 * row0 + g, row0 + g + G, ...  Reads tri, cellf, nbr, bins, span,
 * rowstart and candstart; uses hist (2 (W + 1) ints per work-item: where each
 * pixel's list starts, and its end so far) and the row's share of the
 * scratch (depth, key) from candstart[j] - cand0 (room for every column of
 * every box, so pixel i's list has room for every span that crosses it);
 * writes the edge set, edges[] and the state words. */
__kernel void rows(__global const double *restrict tri, __global const uint *restrict cellf,
                   __global const int *restrict nbr, __global long *info,
                   __global const int *restrict bins, __global const int2 *restrict span,
                   const int W, const int H, const int row0, const int nrows, const long cand0,
                   __global int *restrict hist_all, __global double *restrict depth_all,
                   __global uint *restrict key_all, volatile __global ulong *table,
                   const uint mask, const ulong gen, __global ulong *edges, const long cap)
{
    __global const long *rowstart = ROWSTART(info, H), *candstart = CANDSTART(info, H);
    volatile __global long *state = STATE(info, H);
    int g = get_global_id(0), G = get_global_size(0);
    __global int *start = hist_all + (size_t)g * 2 * (W + 1), *end = start + W + 1;
    for (int r = g; r < nrows; r += G) {
        int j = row0 + r;
        long off = candstart[j] - cand0;
        one_row(tri, cellf, nbr, (int)rowstart[j], (int)rowstart[j + 1], bins, span, W, j,
                start, end, depth_all + off, key_all + off, table, mask, gen, edges, cap, state);
    }
}

/* Atomic maximum of a 64-bit word (from compare-and-swap). */
inline void atom_max_long(volatile __global long *p, long v)
{
    long old = *p;
    while (old < v) {
        long seen = atom_cmpxchg(p, old, v);
        if (seen == old)
            return;
        old = seen;
    }
}

/* B. One launch for the whole view (the banded path, for boundaries whose
 * per-band lists fit the budget): work-item g takes the band of rows
 * g * band .. g * band + band.  Reads tri, cellf, nbr and box (the
 * oracle's pixel box of each triangle: columns x..y, rows z..w); lists the
 * triangles whose box meets the band (tlist, k ints per work-item), then
 * per row the ones that span it with their spans (rt, rsp, k each) and
 * hands the row to one_row with the work-item's pixel starts (hist, 2 (W +
 * 1) ints) and fragment scratch (depth, key: scratch entries).  A row with
 * more candidate pixels than that is skipped and its need raised in
 * state[BND_ST_NEED] (the host grows the scratch and runs the view again);
 * writes the edge set, and the state words and the edges in out[]. */
__kernel void bands(__global const double *restrict tri, __global const uint *restrict cellf,
                    __global const int *restrict nbr, __global const int4 *restrict box,
                    const int k, const int W, const int H, const int band,
                    __global int *restrict tlist_all, __global int *restrict rt_all,
                    __global int2 *restrict rsp_all, __global int *restrict hist_all,
                    __global double *restrict depth_all, __global uint *restrict key_all,
                    const long scratch, volatile __global ulong *table, const uint mask,
                    const ulong gen, __global long *out, const long cap)
{
    volatile __global long *state = out;
    __global ulong *edges = (__global ulong *)(out + BND_OUT_HEAD);
    int g = get_global_id(0);
    int r0 = g * band, r1 = min(H, r0 + band);
    if (r0 >= H)
        return;
    __global int *tlist = tlist_all + (size_t)g * k, *rt = rt_all + (size_t)g * k;
    __global int2 *rsp = rsp_all + (size_t)g * k;
    __global int *start = hist_all + (size_t)g * 2 * (W + 1), *end = start + W + 1;
    __global double *dep = depth_all + (size_t)g * scratch;
    __global uint *key = key_all + (size_t)g * scratch;
    __global int2 *trows = (__global int2 *)(tlist_all + (size_t)k * get_global_size(0))
                           + (size_t)g * k;
    int n = 0;
    for (int t = 0; t < k; ++t) {
        int4 b = box[t];
        if (b.z < r1 && b.w >= r0) {
            tlist[n] = t;
            trows[n++] = b.zw;
        }
    }
    for (int j = r0; j < r1; ++j) {
        int m = 0;
        long need = 0;
        for (int q = 0; q < n; ++q) {
            int2 rows = trows[q];
            if (rows.x > j || rows.y < j)
                continue;
            int t = tlist[q];
            int4 b = box[t];
            int2 sp = b.xy;
            if (b.y - b.x >= NARROW_BOX) {     /* a wide box: the row's own span */
                tri_t T = load_tri(tri, t);
                sp = row_span(&T, j, b);
            }
            if (sp.x > sp.y)
                continue;
            rt[m] = t;
            rsp[m] = sp;
            ++m;
            need += sp.y - sp.x + 1;
        }
        if (need > scratch) {
            atom_max_long(&state[BND_ST_NEED], need);
            continue;
        }
        if (m)
            one_row(tri, cellf, nbr, 0, m, rt, rsp, W, j, start, end, dep, key, table, mask,
                    gen, edges, cap, state);
    }
}

/* P. The banded path's projection on the device (before B, for views that
 * clip nothing): per boundary triangle t of the mesh (k of them, its corners
 * corner[3t..3t+3) among the boundary vertices pts[3v..3v+3), its outward
 * normal[3t..], rounding bound[t] and cell[t]), the oracle's facing test and
 * projection (tetsprite.sorter.nonconvex.project_boundary: the same
 * expressions, in the same order) into tri[9t..], its pixel box into box[t]
 * (empty for an edge-on triangle) and cellf[t].  view[] = origin (the image
 * centre, or the eye), right, up, forward (3 each), sx, sy, near.  Work-item
 * 0 zeroes the state words of out[] but BND_ST_CLIP; a used triangle with a
 * corner at depth <= near (perspective) sets state[BND_ST_CLIP] to this view's
 * stamp (a count of the views that never repeats) and gets an empty box. */
__kernel void project(__global const double *restrict pts, __global const int *restrict corner,
                      __global const double *restrict normal, __global const double *restrict bound,
                      __global const int *restrict cell, const int k, const int W, const int H,
                      const double o0, const double o1, const double o2, const double r0,
                      const double r1, const double r2, const double u0, const double u1,
                      const double u2, const double f0, const double f1, const double f2,
                      const double sx, const double sy, const double near, const long stamp,
                      __global double *restrict tri, __global int4 *restrict box,
                      __global uint *restrict cellf, volatile __global long *out)
{
    int g = get_global_id(0);
    if (g == 0)
        for (int w = 0; w < BND_OUT_HEAD; ++w)
            if (w != BND_ST_CLIP)
                out[w] = 0;
    int t0 = g * BLOCK, t1 = min(k, t0 + BLOCK);
    for (int t = t0; t < t1; ++t) {
        double n0 = normal[3 * t], n1 = normal[3 * t + 1], n2 = normal[3 * t + 2];
        int c[3] = {corner[3 * t], corner[3 * t + 1], corner[3 * t + 2]};
#if PERSP
        __global const double *p = pts + 3 * (size_t)c[0];
        double s = n0 * (p[0] - o0) + n1 * (p[1] - o1) + n2 * (p[2] - o2);
#else
        double s = n0 * f0 + n1 * f1 + n2 * f2;
#endif
        double bd = bound[t];
        int facing = s > bd ? 1 : (s < -bd ? -1 : 0);
        cellf[t] = (uint)cell[t] | (facing == 1 ? 0u : FACE_ENTRY);
        if (facing == 0) {
            box[t] = (int4)(0, -1, 0, -1);
            continue;
        }
        tri_t T;
        int behind = 0;
        for (int v = 0; v < 3; ++v) {
            __global const double *p = pts + 3 * (size_t)c[v];
            double q0 = p[0] - o0, q1 = p[1] - o1, q2 = p[2] - o2;
            double a = q0 * r0 + q1 * r1 + q2 * r2;
            double b = q0 * u0 + q1 * u1 + q2 * u2;
            double z = q0 * f0 + q1 * f1 + q2 * f2;
#if PERSP
            behind |= !(z > near);
            a = a / z;
            b = b / z;
#endif
            T.x[v] = (a / sx + 1.0) * 0.5 * (double)W;
            T.y[v] = (1.0 - b / sy) * 0.5 * (double)H;
            T.z[v] = z;
        }
        if (behind) {
            out[BND_ST_CLIP] = stamp;
            box[t] = (int4)(0, -1, 0, -1);
            continue;
        }
        __global double *d = tri + 9 * (size_t)t;
        for (int v = 0; v < 3; ++v) {
            d[v] = T.x[v];
            d[3 + v] = T.y[v];
            d[6 + v] = T.z[v];
        }
        box[t] = pixel_box(&T, W, H);
    }
}
