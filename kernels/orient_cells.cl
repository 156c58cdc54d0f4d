/* Kernels 1 and 2 fused (devices with float64): one pass over the cells.
 * Each cell decides its four faces from the faces' plane records with the
 * expressions of decide.h (float32, then float64 inside the rounding bound),
 * the same computation its neighbour makes for the shared face, so the two
 * sides always agree.  The owner side (side 0) also stores the decision in
 * dec, which nothing downstream reads but the stage checks.
 *
 * Each work-item takes BLOCK consecutive cells (CPU devices: a plain loop
 * over contiguous memory instead of one work-item per cell; GPU devices:
 * BLOCK 1).  Sources (in-degree 0) are gathered per work-item and appended
 * to the order with one atomic per SRCBUF of them.
 *
 * reads  cface (m, 4), plane (nf, 4), owner/tets/pts (undecided faces only),
 *        xindeg (m,) when has_extra
 * writes dec (nf,), cell (m,), order[0 .. #sources), state[TAIL] += #sources
 */
#include "common.h"
#include "bfs_state.h"
#include "decide.h"

#ifndef BLOCK
#define BLOCK 1
#endif
#define SRCBUF 64

__kernel void orient_cells(__global const float4 *plane,
                           __global const int *owner,
                           __global const int *tets,
                           __global const real64 *pts,
                           __global const int *cface,
                           __global const int *xindeg,
                           __global char *dec,
                           __global uint *cell,
                           __global int *order,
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
            if (d == DEC_UNDECIDED)
                d = decide64(owner, tets, pts, f, PERSP, wx, wy, wz);
            if ((cf & 1) == 0)
                dec[f] = d;
            if (d == DEC_NONE)
                continue;
            /* this cell is in front when it is a and the edge is a -> b, or b and b -> a */
            if ((d == DEC_AB) == ((cf & 1) == 0))
                mask |= 1u << j;
            else
                ++deg;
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
