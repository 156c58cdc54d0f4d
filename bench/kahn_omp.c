/* Diagnostic only (not the yardstick, which is kahn.c): the algorithm of
 * kahn.c on two OpenMP threads, to show what these cores do with plain
 * compiled code.  Same entry point and arrays as kahn.c.
 *
 *   orient, successors: parallel loops (static halves); each thread
 *       collects the sources of its half, concatenated afterwards
 *   search: level-synchronous; each thread expands a static half of the
 *       level, decrements in-degrees with relaxed atomics and appends the
 *       cells it brings to zero to its own buffer; at the level barrier the
 *       two buffers are copied one after the other behind the level.
 *
 * Cells on a cycle are not released (the benchmark meshes are acyclic); the
 * function returns the number of cells placed.
 */
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define THREADS 2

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
    static int32_t *buf[THREADS];
    static int cap = 0;
    if (cap < m) {
        for (int t = 0; t < THREADS; ++t) {
            free(buf[t]);
            buf[t] = malloc(sizeof(int32_t) * (size_t)(m > 0 ? m : 1));
        }
        cap = m;
    }
    int count[THREADS];
    double t0 = now(), t1 = 0, t2 = 0;
    int lstart = 0, lend = 0, k = 0;
    levels[0] = 0;
#pragma omp parallel num_threads(THREADS)
    {
        int t = omp_get_thread_num(), nt = omp_get_num_threads();
#pragma omp for schedule(static)
        for (int f = 0; f < nf; ++f) {
            const float *p = plane + 4 * f;
            float s = p[0] * vx + p[1] * vy + p[2] * vz;
            dec[f] = s > 0.0f ? 1 : (s < 0.0f ? -1 : 0);
        }
#pragma omp single
        t1 = now();
        int c0 = (int)((int64_t)m * t / nt), c1 = (int)((int64_t)m * (t + 1) / nt);
        int nb = 0;
        for (int c = c0; c < c1; ++c) {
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
                buf[t][nb++] = c;
        }
        count[t] = nb;
#pragma omp barrier
        int at = 0;
        for (int q = 0; q < t; ++q)
            at += count[q];
        memcpy(order + at, buf[t], sizeof(int32_t) * nb);
#pragma omp barrier
#pragma omp single
        {
            for (int q = 0; q < nt; ++q)
                lend += count[q];
            if (lend > 0)
                levels[++k] = lend;
            t2 = now();
        }
        while (lstart < lend) {
            int n = lend - lstart;
            int a = lstart + (int)((int64_t)n * t / nt), b = lstart + (int)((int64_t)n * (t + 1) / nt);
            nb = 0;
            for (int p = a; p < b; ++p) {
                int u = order[p];
                for (int j = 0, mask = succ[u]; mask; ++j, mask >>= 1) {
                    if (!(mask & 1))
                        continue;
                    int s = nbr[4 * u + j];
                    if (__atomic_sub_fetch(&indeg[s], 1, __ATOMIC_RELAXED) == 0)
                        buf[t][nb++] = s;
                }
            }
            count[t] = nb;
#pragma omp barrier
            at = lend;
            for (int q = 0; q < t; ++q)
                at += count[q];
            memcpy(order + at, buf[t], sizeof(int32_t) * nb);
#pragma omp barrier
#pragma omp single
            {
                int next = lend;
                for (int q = 0; q < nt; ++q)
                    next += count[q];
                lstart = lend;
                lend = next;
                if (lend > lstart)
                    levels[++k] = lend;
            }
        }
    }
    double t3 = now();
    *nlevels = k;
    seconds[0] = t1 - t0;
    seconds[1] = t2 - t1;
    seconds[2] = t3 - t2;
    return lend;
}
