/* Baseline only: a plain single-thread Kahn sort over the same topology
 * arrays as the OpenCL kernels (plane32, cface, nbr), compiled with the
 * system C compiler and called through ctypes by bench/sort_throughput.py.
 *
 *   orient:     one float32 decision per interior face (sign of n . v)
 *   successors: per-cell successor mask and in-degree
 *   bfs:        FIFO Kahn search, level boundaries recorded
 *
 * Cells left on a cycle are not released here (the benchmark meshes are
 * acyclic); the function returns the number of cells placed.
 */
#include <stdint.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int kahn_sort(int nf, const float *plane, int m, const int32_t *cface, const int32_t *nbr,
              float vx, float vy, float vz, int8_t *dec, int32_t *indeg, uint8_t *succ,
              int32_t *order, int32_t *levels, int *nlevels, double *seconds)
{
    double t0 = now();
    for (int f = 0; f < nf; ++f) {
        const float *p = plane + 4 * f;
        float s = p[0] * vx + p[1] * vy + p[2] * vz;
        dec[f] = s > 0.0f ? 1 : (s < 0.0f ? -1 : 0);
    }
    double t1 = now();
    int tail = 0;
    for (int c = 0; c < m; ++c) {
        int deg = 0;
        uint8_t mask = 0;
        for (int j = 0; j < 4; ++j) {
            int cf = cface[4 * c + j];
            if (cf < 0)
                continue;
            int d = dec[cf >> 1];
            if (d == 0)
                continue;
            if ((d == 1) == ((cf & 1) == 0))
                mask |= (uint8_t)(1 << j);
            else
                ++deg;
        }
        indeg[c] = deg;
        succ[c] = mask;
        if (deg == 0)
            order[tail++] = c;
    }
    double t2 = now();
    int head = 0, k = 0;
    levels[0] = 0;
    while (head < tail) {
        int end = tail;
        for (; head < end; ++head) {
            int u = order[head];
            for (int j = 0, mask = succ[u]; mask; ++j, mask >>= 1)
                if ((mask & 1) && --indeg[nbr[4 * u + j]] == 0)
                    order[tail++] = nbr[4 * u + j];
        }
        levels[++k] = tail;
    }
    double t3 = now();
    *nlevels = k;
    seconds[0] = t1 - t0;
    seconds[1] = t2 - t1;
    seconds[2] = t3 - t2;
    return tail;
}
