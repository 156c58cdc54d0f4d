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
 * The work on one image row (row spans, coverage, each pixel's order and
 * the edge set; steps 2 and B) is in boundary_row.h, included below.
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

/* Boxes narrower than this many columns are their own span (banded path);
 * wider ones get the row's span (row_span).  Measured at 512 x 512 on 2 PoCL
 * threads: 3 is 0-8 % faster than 8 on the real meshes of 1.7-8k boundary
 * triangles (fewer candidates to test), the same on the smaller ones; 12 and
 * more are slower. */
#define NARROW_BOX 3

/* CULL (0 or 1) and TILE (pixels) are build-time defines: with CULL, the
 * banded path rasterises each triangle, in each tile row, only from the
 * first to the last tile where it can pair (tetsprite.sorter.boundary_cull,
 * its numpy twin and the proof that the edges stay the same). */
#ifndef CULL
#define CULL 0
#endif
#if CULL && !defined(TILE)
#error "CULL needs TILE (the tile side in pixels) from tetsprite.sorter.boundary_cull"
#endif

#include "boundary_row.h"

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

/* The depth bounds of a triangle (tetsprite.sorter.boundary_cull.depth_bounds):
 * its corners' least and greatest depth widened by 1e-9 of the larger magnitude. */
inline double2 depth_bounds(__global const double *restrict tri, int t)
{
    /* comparisons rather than fmin/fmax (not inlined by PoCL): the same
     * values, depths being numbers (a -0.0 for a 0.0 compares the same) */
    __global const double *z = tri + 9 * (size_t)t + 6;
    double zl = z[0] < z[1] ? z[0] : z[1], zh = z[0] < z[1] ? z[1] : z[0];
    zl = z[2] < zl ? z[2] : zl;
    zh = z[2] > zh ? z[2] : zh;
    double al = zl < 0.0 ? -zl : zl, ah = zh < 0.0 ? -zh : zh;
    double m = (al > ah ? al : ah) * 1e-9;
    return (double2)(zl - m, zh + m);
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
 * writes the edge set, and the state words and the edges in out[].
 *
 * With CULL the band is widened to whole tile rows for the listing; from
 * its triangles (those with a box of pixels) the work-item takes each
 * tile's least exit depth and greatest entry depth (tstat: 2 doubles per
 * tile of its tile rows), and at each tile row lists the triangles that can
 * pair there with their columns, from the first to the last tile where they
 * can (act, k per work-item); the rows of the tile row are rasterised from
 * that list, within those columns only. */
__kernel void bands(__global const double *restrict tri, __global const uint *restrict cellf,
                    __global const int *restrict nbr, __global const int4 *restrict box,
                    const int k, const int W, const int H, const int band,
                    __global int *restrict tlist_all, __global int *restrict rt_all,
                    __global int2 *restrict rsp_all, __global int *restrict hist_all,
                    __global double *restrict depth_all, __global uint *restrict key_all,
                    const long scratch, volatile __global ulong *table, const uint mask,
                    const ulong gen, __global long *out, const long cap,
                    __global int4 *restrict act_all, __global double *restrict tstat_all)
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
#if CULL
    /* the band's tile rows ty0..ty1, listed over rows R0..R1 */
    int ty0 = r0 / TILE, ty1 = (r1 - 1) / TILE, nx = (W + TILE - 1) / TILE;
    int R0 = ty0 * TILE, R1 = min(H, (ty1 + 1) * TILE);
    __global int4 *act = act_all + (size_t)g * k;
    int n_act = 0;
    __global double *exit_lo = tstat_all + (size_t)g * 2 * nx * ((band + TILE - 1) / TILE + 1);
    __global double *entry_hi = exit_lo + (size_t)nx * (ty1 - ty0 + 1);
    for (int q = 0; q < nx * (ty1 - ty0 + 1); ++q) {
        exit_lo[q] = INFINITY;
        entry_hi[q] = -INFINITY;
    }
#else
    int R0 = r0, R1 = r1;
#endif
    int n = 0;
    for (int t = 0; t < k; ++t) {
        int4 b = box[t];
        if (b.z < R1 && b.w >= R0) {
            tlist[n] = t;
            trows[n++] = b.zw;
#if CULL
            if (b.y < b.x || b.w < b.z)     /* no pixel centre (the oracle's live boxes) */
                continue;
            double2 lh = depth_bounds(tri, t);
            int is_exit = !(cellf[t] & FACE_ENTRY);
            int ya = max(b.z / TILE, ty0), yb = min(b.w / TILE, ty1);
            for (int ty = ya; ty <= yb; ++ty)
                for (int tx = b.x / TILE; tx <= b.y / TILE; ++tx) {
                    int q = (ty - ty0) * nx + tx;
                    if (is_exit)
                        exit_lo[q] = lh.x < exit_lo[q] ? lh.x : exit_lo[q];
                    else
                        entry_hi[q] = lh.y > entry_hi[q] ? lh.y : entry_hi[q];
                }
#endif
        }
    }
    for (int j = r0; j < r1; ++j) {
#if CULL
        if (j == r0 || j % TILE == 0) {     /* a new tile row: the triangles left, their columns */
            int ty = j / TILE;
            n_act = 0;
            for (int q = 0; q < n; ++q) {
                int t = tlist[q];
                int4 b = box[t];
                if (b.y >= b.x && b.z / TILE <= ty && b.w / TILE >= ty) {
                    double2 lh = depth_bounds(tri, t);
                    int is_exit = !(cellf[t] & FACE_ENTRY);
                    int first = -1, last = -1;
                    for (int tx = b.x / TILE; tx <= b.y / TILE; ++tx) {
                        int c = (ty - ty0) * nx + tx;
                        if (is_exit ? entry_hi[c] >= lh.x : exit_lo[c] <= lh.y) {
                            first = first < 0 ? tx : first;
                            last = tx;
                        }
                    }
                    if (last >= 0)
                        act[n_act++] = (int4)(q, max(b.x, first * TILE),
                                              min(b.y, last * TILE + TILE - 1), 0);
                }
            }
        }
        int n_row = n_act;
#else
        int n_row = n;
#endif
        int m = 0;
        long need = 0;
        for (int a = 0; a < n_row; ++a) {
#if CULL
            int4 e = act[a];
            int q = e.x;
#else
            int q = a;
#endif
            int2 rows = trows[q];
            if (rows.x > j || rows.y < j)
                continue;
            int t = tlist[q];
            int4 b = box[t];
#if CULL
            b.xy = e.yz;
            int narrow = b.y - b.x < NARROW_BOX;     /* the columns left */
#else
            int narrow = b.y - b.x < NARROW_BOX;
#endif
            int2 sp = b.xy;
            if (!narrow) {     /* a wide box: the row's own span */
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
