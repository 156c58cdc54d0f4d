/* Kernel 2: successors and in-degree of every cell, gathered (no atomics on
 * the per-cell words), plus the compaction of the sources (in-degree 0)
 * into the first positions of the order with one global atomic per
 * work-group.
 *
 * reads  cface (m, 4), dec (nf,), xindeg (m,) extra in-degree (has_extra)
 * writes cell (m,) = in-degree | successor mask << SUCC_SHIFT,
 *        order[0 .. #sources), state[TAIL] += #sources
 */
#include "common.h"
#include "bfs_state.h"

__kernel __attribute__((reqd_work_group_size(WG, 1, 1)))
void successors(__global const int *cface,
                __global const char *dec,
                __global const int *xindeg,
                __global uint *cell,
                __global int *order,
                __global int *state,
                const int m, const int has_extra)
{
    __local int count;
    __local int base;
    int c = get_global_id(0);
    int lid = get_local_id(0);
    if (lid == 0)
        count = 0;
    barrier(CLK_LOCAL_MEM_FENCE);

    int slot = -1;
    if (c < m) {
        int deg = 0;
        uint mask = 0;
        for (int j = 0; j < 4; ++j) {
            int cf = cface[4 * c + j];
            if (cf < 0)
                continue;
            char d = dec[cf >> 1];
            if (d == DEC_NONE)
                continue;
            /* this cell is in front when it is a and the edge is a -> b, or b and b -> a */
            if ((d == DEC_AB) == ((cf & 1) == 0))
                mask |= 1u << j;
            else
                ++deg;
        }
        if (has_extra)
            deg += xindeg[c];
        cell[c] = (uint)deg | (mask << SUCC_SHIFT);
        if (deg == 0)
            slot = atomic_inc(&count);
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (lid == 0)
        base = count ? atomic_add(&state[ST_TAIL], count) : 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (slot >= 0)
        order[base + slot] = c;
}
