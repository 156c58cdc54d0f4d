/* The boundary pass's work on one image row (included by boundary.cl):
 * a projected triangle and its pixel box, the columns of a row it can cover
 * (row_span), the coverage test and depth of its fragments (cover_span), and
 * one_row: each pixel's fragments ordered by (depth, exits before entries,
 * triangle index) and the edges (exit cell -> entry cell) of the non-neighbour
 * pairs inserted into the view's edge set (insert_edge).  See boundary.cl for
 * the control flow and the defines it checks before including this file. */

#define FACE_ENTRY 0x80000000u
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

/* Least and greatest of two numbers by comparison (PoCL does not inline
 * fmin/fmax, ceil or floor: with these and the integer rounding below, the
 * device projection took 0.45-0.7x its time with the builtins, measured at
 * 512 x 512 on 2 PoCL threads on 2-8k boundary triangles); the same values
 * as the builtins for numbers. */
inline double dmin(double a, double b)
{
    return b < a ? b : a;
}

inline double dmax(double a, double b)
{
    return b > a ? b : a;
}

/* ceil(v) clamped to lo..hi, and floor(v) clamped to lo..hi (integers lo, hi;
 * the clamp first, so that the conversion to int is exact). */
inline int ceil_in(double v, int lo, int hi)
{
    if (!(v > (double)lo))
        return lo;
    if (v >= (double)hi)
        return hi;
    int c = (int)v;                /* v > lo >= 0 (lo is 0 where used): truncation is floor */
    return c + ((double)c < v);
}

inline int floor_in(double v, int lo, int hi)
{
    if (v <= (double)lo)
        return lo;
    if (!(v < (double)hi))
        return hi;
    int f = (int)v;                /* towards zero: one more down below zero */
    return f - ((double)f > v);
}

/* The pixel-centre box of a triangle: columns x..y, rows z..w (empty when
 * y < x or w < z), as the oracle (nonconvex.pixel_boxes) clips it. */
inline int4 pixel_box(const tri_t *T, int W, int H)
{
    double xmin = dmin(dmin(T->x[0], T->x[1]), T->x[2]);
    double xmax = dmax(dmax(T->x[0], T->x[1]), T->x[2]);
    double ymin = dmin(dmin(T->y[0], T->y[1]), T->y[2]);
    double ymax = dmax(dmax(T->y[0], T->y[1]), T->y[2]);
    return (int4)(ceil_in(xmin - 0.5, 0, W), floor_in(xmax - 0.5, -1, W - 1),
                  ceil_in(ymin - 0.5, 0, H), floor_in(ymax - 0.5, -1, H - 1));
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
