/* The exact mode's boundary pass on the device: the extra visibility edges
 * of a non-convex or disconnected mesh for the pixel-centre rays of one
 * image (the same edges as tetsprite.sorter.nonconvex.boundary_edges, the
 * numpy oracle).
 *
 * CONTROL FLOW
 *   The host projects the boundary triangles that face the eye or away from
 *   it (edge-on ones dropped, perspective ones clipped at the near plane)
 *   to pixel coordinates x, y and depth z, in float64, with the oracle's
 *   own code, and uploads them as tri[9t .. 9t+9) = x0 x1 x2 y0 y1 y2 z0 z1 z2.
 *   1. bin_count   per triangle: its pixel-centre box (box[4t..]); per image
 *                  row it spans, one more triangle (rowtris) and the box
 *                  width more candidate pixels (rowcand).
 *   (host)         exclusive sums of both: rowstart (where a row's triangles
 *                  go in bins) and candstart (where its fragments go in the
 *                  scratch); rows are split into slabs whose candidates fit
 *                  the scratch.
 *   2. bin_fill    per triangle: its index into each of its rows' bins.
 *   3. rows        per image row of a slab, one work-item: counts the
 *                  fragments of each pixel (coverage of its triangles at the
 *                  pixel centres, inclusive on edges), places them pixel by
 *                  pixel in its share of the scratch, sorts each pixel's list
 *                  by (depth, exits before entries, triangle index) -- the
 *                  oracle's stable lexsort -- and for every exit followed by
 *                  an entry of another cell that is not its face neighbour
 *                  inserts the edge (exit cell -> entry cell) into a hash
 *                  set; a new edge is appended to edges[].  An edge the
 *                  previous pixel of the row already had is not looked up
 *                  again.
 *   (host)         reads the edge count and the edges; on a full set it
 *                  grows the set and runs step 3 again.
 *
 * Coverage and depth use the oracle's expressions in its order of
 * operations, float64, with contraction into fused multiply-adds off, so
 * that every fragment is bit for bit the oracle's.
 */
#pragma OPENCL FP_CONTRACT OFF
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL EXTENSION cl_khr_int64_base_atomics : enable

/* From tetsprite.sorter.constants as -D options:
 *   BND_EMPTY_KEY              a free slot of the edge set (no edge has it)
 *   BND_ST_EDGES, BND_ST_FULL  the state words: edges found; set full
 *   BND_PREV_MAX               edges of the previous pixel remembered */
#if !defined(BND_EMPTY_KEY) || !defined(BND_ST_EDGES) || !defined(BND_ST_FULL) || \
    !defined(BND_PREV_MAX)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif

#ifndef BLOCK
#define BLOCK 1
#endif
/* PERSP (0 or 1) is a build-time define: perspective depths are 1 / the
 * screen-linear 1/z, and fragments at depth <= 0 are left out. */

/* The pixel-centre box of triangle t: columns i0..i1, rows j0..j1 (empty
 * when i1 < i0 or j1 < j0), as the oracle clips it to the image. */
inline int4 pixel_box(__global const double *tri, int t, int W, int H)
{
    __global const double *x = tri + 9 * (size_t)t, *y = x + 3;
    double xmin = fmin(fmin(x[0], x[1]), x[2]), xmax = fmax(fmax(x[0], x[1]), x[2]);
    double ymin = fmin(fmin(y[0], y[1]), y[2]), ymax = fmax(fmax(y[0], y[1]), y[2]);
    int4 b;
    b.x = (int)clamp(ceil(xmin - 0.5), 0.0, (double)W);
    b.y = (int)clamp(floor(xmax - 0.5), -1.0, (double)(W - 1));
    b.z = (int)clamp(ceil(ymin - 0.5), 0.0, (double)H);
    b.w = (int)clamp(floor(ymax - 0.5), -1.0, (double)(H - 1));
    return b;
}

/* 1. Reads tri; writes box, and adds to rowtris and rowcand (zeroed by the host). */
__kernel void bin_count(__global const double *tri, const int k, const int W, const int H,
                        __global int4 *box, volatile __global int *rowtris,
                        volatile __global long *rowcand)
{
    int t0 = get_global_id(0) * BLOCK, t1 = min(k, t0 + BLOCK);
    for (int t = t0; t < t1; ++t) {
        int4 b = pixel_box(tri, t, W, H);
        box[t] = b;
        int nw = b.y - b.x + 1;
        if (nw <= 0)
            continue;
        for (int j = b.z; j <= b.w; ++j) {
            atomic_inc(&rowtris[j]);
            atom_add(&rowcand[j], (long)nw);
        }
    }
}

/* 2. Reads box, rowstart; writes bins, counting in cursor (zeroed by the host). */
__kernel void bin_fill(__global const int4 *box, const int k, __global const int *rowstart,
                       volatile __global int *cursor, __global int *bins)
{
    int t0 = get_global_id(0) * BLOCK, t1 = min(k, t0 + BLOCK);
    for (int t = t0; t < t1; ++t) {
        int4 b = box[t];
        if (b.y < b.x)
            continue;
        for (int j = b.z; j <= b.w; ++j)
            bins[rowstart[j] + atomic_inc(&cursor[j])] = t;
    }
}

/* Coverage of pixel (i, j)'s centre by triangle t and the depth there: the
 * oracle's edge functions, barycentric weights and interpolation. */
inline int covers(__global const double *tri, int t, int i, int j, double *depth)
{
    __global const double *X = tri + 9 * (size_t)t, *Y = X + 3, *Z = X + 6;
    double px = (double)i + 0.5, py = (double)j + 0.5;
    double e0 = (X[2] - X[1]) * (py - Y[1]) - (Y[2] - Y[1]) * (px - X[1]);
    double e1 = (X[0] - X[2]) * (py - Y[2]) - (Y[0] - Y[2]) * (px - X[2]);
    double e2 = (X[1] - X[0]) * (py - Y[0]) - (Y[1] - Y[0]) * (px - X[0]);
    double tot = e0 + e1 + e2;
    if (!(tot != 0.0 && ((e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) ||
                         (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0))))
        return 0;
    double l0 = e0 / tot, l1 = e1 / tot, l2 = e2 / tot;
#if PERSP
    double iz = l0 * (1.0 / Z[0]) + l1 * (1.0 / Z[1]) + l2 * (1.0 / Z[2]);
    *depth = 1.0 / iz;
    return *depth > 0.0;
#else
    *depth = l0 * Z[0] + l1 * Z[1] + l2 * Z[2];
    return 1;
#endif
}

/* Sort key after the depth: exits (facing +1) before entries, then the
 * triangle index -- the order of the oracle's stable lexsort. */
inline uint frag_key(__global const char *facing, int t)
{
    return (facing[t] == 1 ? 0u : 0x80000000u) | (uint)t;
}

/* Adds edge a -> b to the set (open addressing); a new edge is appended to
 * edges[].  Stops adding, and raises BND_ST_FULL, once cap edges are in. */
inline void insert_edge(volatile __global ulong *table, const uint mask,
                        __global ulong *edges, const int cap,
                        volatile __global int *state, int a, int b)
{
    ulong key = ((ulong)(uint)a << 32) | (ulong)(uint)b;
    ulong h = key * 0x9E3779B97F4A7C15ul;
    uint slot = (uint)(h >> 32) & mask;
    for (uint probe = 0; probe <= mask; ++probe) {
        ulong old = atom_cmpxchg(&table[slot], (ulong)BND_EMPTY_KEY, key);
        if (old == (ulong)BND_EMPTY_KEY) {
            int n = atomic_inc(&state[BND_ST_EDGES]);
            if (n < cap)
                edges[n] = key;
            else
                state[BND_ST_FULL] = 1;
            return;
        }
        if (old == key)
            return;
        slot = (slot + 1) & mask;
    }
    state[BND_ST_FULL] = 1;
}

inline int neighbours(__global const int *nbr, int a, int b)
{
    __global const int *n = nbr + 4 * (size_t)a;
    return n[0] == b || n[1] == b || n[2] == b || n[3] == b;
}

/* 3. Rows row0 .. row0 + nrows of one slab, one work-item each.  Reads tri,
 * facing, cells, nbr, box, rowstart, bins, candstart; uses hist (W + 1 ints
 * per row of the slab) and its share of the scratch (depth, key) from
 * candstart[j] - cand0; writes rowfrags[j] (fragments of row j), the edge
 * set, edges[] and state. */
__kernel void rows(__global const double *tri, __global const char *facing,
                   __global const int *cells, __global const int *nbr,
                   __global const int4 *box, __global const int *rowstart,
                   __global const int *bins, __global const long *candstart,
                   const int W, const int row0, const int nrows, const long cand0,
                   __global int *hist_all, __global double *depth_all, __global uint *key_all,
                   __global int *rowfrags,
                   volatile __global ulong *table, const uint mask,
                   __global ulong *edges, const int cap, volatile __global int *state)
{
    int g = get_global_id(0);
    if (g >= nrows)
        return;
    int j = row0 + g;
    __global int *hist = hist_all + (size_t)g * (W + 1);
    __global double *dep = depth_all + (candstart[j] - cand0);
    __global uint *key = key_all + (candstart[j] - cand0);
    int b0 = rowstart[j], b1 = rowstart[j + 1];
    for (int i = 0; i <= W; ++i)
        hist[i] = 0;
    /* fragments per pixel, counted in hist[i + 1] */
    for (int q = b0; q < b1; ++q) {
        int t = bins[q];
        int4 b = box[t];
        double d;
        for (int i = b.x; i <= b.y; ++i)
            if (covers(tri, t, i, j, &d))
                hist[i + 1]++;
    }
    for (int i = 0; i < W; ++i)
        hist[i + 1] += hist[i];
    int n = hist[W];
    rowfrags[j] = n;
    if (n == 0)
        return;
    /* placed pixel by pixel: afterwards hist[i] is where pixel i + 1 starts */
    for (int q = b0; q < b1; ++q) {
        int t = bins[q];
        int4 b = box[t];
        double d;
        uint kt = frag_key(facing, t);
        for (int i = b.x; i <= b.y; ++i)
            if (covers(tri, t, i, j, &d)) {
                int p = hist[i]++;
                dep[p] = d;
                key[p] = kt;
            }
    }
    int prev_a[BND_PREV_MAX], prev_b[BND_PREV_MAX], cur_a[BND_PREV_MAX], cur_b[BND_PREV_MAX];
    int n_prev = 0;
    int s = 0;
    for (int i = 0; i < W; ++i) {
        int e = hist[i];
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
            /* an exit (top bit clear) followed by an entry (top bit set) */
            if ((k0 & 0x80000000u) || !(k1 & 0x80000000u))
                continue;
            int a = cells[k0 & 0x7FFFFFFFu], c = cells[k1 & 0x7FFFFFFFu];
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
                insert_edge(table, mask, edges, cap, state, a, c);
        }
        for (int r = 0; r < n_cur; ++r) {
            prev_a[r] = cur_a[r];
            prev_b[r] = cur_b[r];
        }
        n_prev = n_cur;
        s = e;
    }
}
