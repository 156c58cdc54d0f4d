/* Kernels 1 and 2 in one pass over the cells: each cell decides its own
 * interior faces and gathers its successors and in-degree.
 *
 * An interior face is decided twice, once by each of its two cells, by the
 * same expression on the same record (decide32 on plane[f], then decide64
 * from the owner's vertices inside the float32 bound), so the two cells
 * can never disagree: the edge is counted once as a successor of one and
 * once in the in-degree of the other, exactly as through dec[].  The owner
 * side (side 0) also writes dec[f], for read_decisions.  Built twice: PERSP
 * 0 (orthographic) and PERSP 1 (perspective).
 *
 * Each work-item takes BLOCK consecutive cells (CPU devices; GPU devices:
 * BLOCK 1).  Sources are gathered per work-item and appended with one
 * atomic per SRCBUF of them.
 *
 * reads  cface (m, 4), plane (nf,) float4 (owner, tets, pts inside the
 *        float32 bound), xindeg (m,) extra in-degree (has_extra)
 * writes dec (nf,), cell (m,) = in-degree | successor mask << SUCC_SHIFT,
 *        order[0 .. #sources), state[TAIL] += #sources
 */
#include "common.h"
#include "bfs_state.h"

#include "decide.h"

#ifndef BLOCK
#define BLOCK 1
#endif
#define SRCBUF 64

__kernel void orient_successors(__global const int *restrict cface,
                                __global const float4 *restrict plane,
                                __global const int *restrict owner,
                                __global const int *restrict tets,
                                __global const real64 *restrict pts,
                                __global char *restrict dec,
                                __global const int *restrict xindeg,
                                __global uint *restrict cell,
                                __global int *restrict order,
                                __global int *state,
                                const int m, const int has_extra,
                                const float vx, const float vy, const float vz,
                                const real64 wx, const real64 wy, const real64 wz)
{
    int c0 = get_global_id(0) * BLOCK;
    int c1 = min(m, c0 + BLOCK);
    int buf[SRCBUF];
    int nb = 0;
    for (int c = c0; c < c1; ++c) {
        int deg = has_extra ? xindeg[c] : 0;
        uint mask = 0;
        for (int j = 0; j < 4; ++j) {
            int cf = cface[4 * c + j];
            if (cf < 0)
                continue;
            int f = cf >> 1;
            char d = decide32(plane[f], vx, vy, vz);
#ifdef HAVE_FP64
            if (d == DEC_UNDECIDED)
                d = decide64(owner, tets, pts, f, PERSP, wx, wy, wz);
#endif
            if ((cf & 1) == 0)
                dec[f] = d;
            int edge = d != DEC_NONE && d != DEC_UNDECIDED;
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
