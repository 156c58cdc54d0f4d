/* Kernel 2: successors and in-degree of every cell, gathered (no atomics on
 * the per-cell words), plus the compaction of the sources (in-degree 0)
 * into the first positions of the order.
 *
 * Each work-item takes BLOCK consecutive cells (CPU devices: a plain loop
 * over contiguous memory; GPU devices: BLOCK 1).  Sources are gathered per
 * work-item and appended with one atomic per SRCBUF of them.
 *
 * reads  cface (m, 4), dec (nf,), xlist (extra.h; nx == 0: no extra
 *        successors): each work-item finds its first cell among the sorted
 *        targets and sources once and walks on with its cells
 * writes cell (m,) = in-degree | successor mask << SUCC_SHIFT,
 *        xflag (m,) when nx > 0,
 *        order[0 .. #sources), state[TAIL] += #sources
 */
#include "common.h"
#include "bfs_state.h"
#include "extra.h"

#ifndef BLOCK
#define BLOCK 1
#endif
#define SRCBUF 64

__kernel void successors(__global const int *cface,
                         __global const char *dec,
                         __global const int *xlist,
                         const int nx,
                         __global uchar *xflag,
                         __global uint *cell,
                         __global int *order,
                         __global int *state,
                         const int m)
{
    int c0 = get_global_id(0) * BLOCK;
    int c1 = min(m, c0 + BLOCK);
    int buf[SRCBUF];
    int nb = 0;
    __global const int *xsrc = xlist;
    __global const int *xdst = xlist + 2 * nx;
    int xd = nx, xs = nx;
    if (nx > 0 && c0 < c1) {
        xd = extra_first(xdst, nx, c0);
        xs = extra_first(xsrc, nx, c0);
    }
    for (int c = c0; c < c1; ++c) {
        int deg = 0;
        if (nx > 0) {
            for (; xd < nx && xdst[xd] == c; ++xd)
                ++deg;
            uchar flag = 0;
            for (; xs < nx && xsrc[xs] == c; ++xs)
                flag = 1;
            xflag[c] = flag;
        }
        uint mask = 0;
        /* branch-free over the four slots (the in-front test is a coin toss
         * per face, a branch on it would mispredict half the time) */
        for (int j = 0; j < 4; ++j) {
            int cf = cface[4 * c + j];
            int valid = cf >= 0;
            char d = dec[valid ? cf >> 1 : 0];
            int edge = valid & (d != DEC_NONE);
            /* this cell is in front when it is a and the edge is a -> b, or b and b -> a */
            int front = (d == DEC_AB) == ((cf & 1) == 0);
            mask |= (uint)(edge & front) << j;
            deg += edge & !front;
        }
        cell[c] = (uint)deg | (mask << SUCC_SHIFT);
        if (deg == 0) {
            buf[nb++] = c;
            if (nb == SRCBUF) {
                int at = atomic_add(&state[ST_TAIL], nb);
                for (int q = 0; q < nb; ++q)
                    order[at + q] = buf[q];
                nb = 0;
            }
        }
    }
    if (nb) {
        int at = atomic_add(&state[ST_TAIL], nb);
        for (int q = 0; q < nb; ++q)
            order[at + q] = buf[q];
    }
}
