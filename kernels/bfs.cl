/* Kernel 3: level-synchronous breadth-first search (Kahn) over the
 * visibility DAG, the order buffer doubling as the queue.
 *
 * CONTROL FLOW
 *   The order is one queue: order[0 .. TAIL) holds every cell placed so far,
 *   level k is order[L_k .. L_{k+1}).  Kernel 2 wrote the sources (level 0)
 *   and set TAIL; the host set LEVEL_END = TAIL, HEAD = DONE = 0.
 *   Expanding a cell u decrements the in-degree of each successor s (the
 *   count bits of cell[s]); the one expansion that brings it to zero appends
 *   s at TAIL.  A count read as 1 means this expansion is the last one
 *   outstanding, so it needs no atomic.  A level is complete
 *   when DONE == LEVEL_END; then the next level is [LEVEL_END, TAIL).
 *   When a level completes with TAIL == LEVEL_END the frontier is empty:
 *   either every cell is placed or the rest lies on or behind a visibility
 *   cycle; the host then releases one cell and launches again.
 *
 * Two drivers share that state:
 *   bfs_persistent  one work-item per work-group, one work-group per compute
 *                   unit (CPU devices).  Workers claim chunks of the current
 *                   level with a compare-and-swap on HEAD and wait for the
 *                   level to complete; the first to see it advances
 *                   LEVEL_END.  A worker that starts late (or never) costs
 *                   nothing: the others take every chunk, so progress never
 *                   depends on two work-groups running at once.  The whole
 *                   search runs in one launch.
 *   bfs_single      one work-item runs the whole search with plain loads and
 *                   stores (no atomics, no waiting): Kahn's loop as a C
 *                   program would write it, for CPU devices where the other
 *                   cores are busy or too few to pay for the level barriers.
 *   bfs_level       one work-item per frontier cell (GPU devices), appends
 *                   aggregated per work-group; the host launches once per
 *                   level and learns only the new TAIL.
 * A fourth driver, without atomics on the in-degrees, has a file of its own:
 * bfs_owners.cl (two workers, each owning the counters of alternate blocks
 * of cell ids).
 */
#include "common.h"
#include "bfs_state.h"
#include "extra.h"

#ifndef CHUNK
#define CHUNK 512
#endif
#define BUFCAP 128

/* One expansion of the edge u -> s: true when it was the last one s waited for.
 * A count read as 1 means this expansion is the last one outstanding: no
 * atomic needed. */
inline int release_edge(volatile __global uint *cell, int s)
{
    uint w = cell[s];
    if ((w & COUNT_MASK) == 1u) {
        cell[s] = w & ~COUNT_MASK;
        return 1;
    }
    return (atomic_dec(&cell[s]) & COUNT_MASK) == 1u;
}

__kernel void bfs_persistent(__global const int *nbr,
                             __global const uchar *xflag,
                             __global const int *xlist,
                             const int nx,
                             volatile __global uint *cell,
                             __global int *order,
                             __global int *levels,
                             volatile __global int *state)
{
    int buf[BUFCAP];
    atomic_inc(&state[ST_WORKERS]);
    for (;;) {
        if (state[ST_STATUS] != STATUS_OK)
            break;
        int lend = state[ST_LEVEL_END];
        int h = state[ST_HEAD];
        if (h < lend) {
            int take = min(CHUNK, lend - h);
            if (atomic_cmpxchg(&state[ST_HEAD], h, h + take) != h)
                continue;
            int nb = 0;
            for (int p = h; p < h + take; ++p) {
                int u = order[p];
                uint mask = cell[u] >> SUCC_SHIFT;
                int e = (nx > 0 && xflag[u]) ? extra_first(xlist, nx, u) : nx;
                for (int j = 0; mask || (e < nx && xlist[e] == u); ++j) {
                    int s;
                    if (mask) {
                        int bit = mask & 1u;
                        mask >>= 1;
                        if (!bit)
                            continue;
                        s = nbr[4 * u + j];
                    } else {
                        s = xlist[nx + e++];
                    }
                    if (release_edge(cell, s)) {
                        buf[nb++] = s;
                        if (nb == BUFCAP) {
                            int at = atomic_add(&state[ST_TAIL], nb);
                            for (int q = 0; q < nb; ++q)
                                order[at + q] = buf[q];
                            nb = 0;
                        }
                    }
                }
            }
            if (nb) {
                int at = atomic_add(&state[ST_TAIL], nb);
                for (int q = 0; q < nb; ++q)
                    order[at + q] = buf[q];
            }
            /* appends are visible before the level can be seen complete */
            mem_fence(CLK_GLOBAL_MEM_FENCE);
            atomic_add(&state[ST_DONE], take);
            continue;
        }
        if (state[ST_DONE] != lend)
            continue;                      /* others still expanding this level */
        int tail = state[ST_TAIL];
        if (tail == lend)
            break;                         /* frontier empty */
        if (state[ST_NLEVELS] + LEVEL_MARGIN >= state[ST_LEVEL_CAP]) {
            atomic_cmpxchg(&state[ST_STATUS], STATUS_OK, STATUS_LEVELS_FULL);
            break;
        }
        if (atomic_cmpxchg(&state[ST_LEVEL_END], lend, tail) == lend) {
            /* boundaries may land out of order; the host sorts them */
            int k = atomic_inc(&state[ST_NLEVELS]);
            levels[k + 1] = tail;
        }
    }
}

/* One expansion of u -> s by the only worker: append s when it was the last. */
#define SINGLE_RELEASE(s)                                  \
    do {                                                   \
        uint ws_ = cell[(s)] - 1u;                         \
        cell[(s)] = ws_;                                   \
        if ((ws_ & COUNT_MASK) == 0u)                      \
            order[tail++] = (s);                           \
    } while (0)

__kernel void bfs_single(__global const int *nbr,
                         __global const uchar *xflag,
                         __global const int *xlist,
                         const int nx,
                         __global uint *cell,
                         __global int *order,
                         __global int *levels,
                         __global int *state)
{
    int head = state[ST_HEAD], tail = state[ST_TAIL], lend = state[ST_LEVEL_END];
    int nl = state[ST_NLEVELS], cap = state[ST_LEVEL_CAP];
    int status = STATUS_OK;
    if (lend < 0) {
        /* first launch after kernel 2 (LEVEL_END still -1 from the reset):
         * level 0 is the sources, no host round trip to set it up */
        head = 0;
        lend = tail;
        nl = tail > 0 ? 1 : 0;
        levels[0] = 0;
        if (tail > 0)
            levels[1] = tail;
    }
    for (;;) {
        for (; head < lend; ++head) {
            int u = order[head];
            uint mask = cell[u] >> SUCC_SHIFT;
            for (int j = 0; mask; ++j, mask >>= 1)
                if (mask & 1u)
                    SINGLE_RELEASE(nbr[4 * u + j]);
            if (nx > 0 && xflag[u])
                for (int e = extra_first(xlist, nx, u); e < nx && xlist[e] == u; ++e)
                    SINGLE_RELEASE(xlist[nx + e]);
        }
        if (tail == lend)
            break;                         /* frontier empty */
        if (nl + LEVEL_MARGIN >= cap) {
            status = STATUS_LEVELS_FULL;
            break;
        }
        levels[++nl] = tail;
        lend = tail;
    }
    state[ST_HEAD] = state[ST_DONE] = head;
    state[ST_TAIL] = tail;
    state[ST_LEVEL_END] = lend;
    state[ST_NLEVELS] = nl;
    state[ST_STATUS] = status;
}

__kernel __attribute__((reqd_work_group_size(WG, 1, 1)))
void bfs_level(__global const int *nbr,
               __global const uchar *xflag,
               __global const int *xlist,
               const int nx,
               volatile __global uint *cell,
               __global int *order,
               __global int *state,
               const int start, const int end)
{
    __local int count;
    __local int base;
    __local int found[4 * WG];

    int lid = get_local_id(0);
    int p = start + get_global_id(0);
    if (lid == 0)
        count = 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (p < end) {
        int u = order[p];
        uint mask = cell[u] >> SUCC_SHIFT;
        for (int j = 0; j < 4; ++j) {
            if (mask & (1u << j)) {
                int s = nbr[4 * u + j];
                if ((atomic_dec(&cell[s]) & COUNT_MASK) == 1u)
                    found[atomic_inc(&count)] = s;
            }
        }
        if (nx > 0 && xflag[u]) {
            /* extra successors may exceed the local buffer: append them directly */
            for (int e = extra_first(xlist, nx, u); e < nx && xlist[e] == u; ++e) {
                int s = xlist[nx + e];
                if ((atomic_dec(&cell[s]) & COUNT_MASK) == 1u)
                    order[atomic_add(&state[ST_TAIL], 1)] = s;
            }
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (lid == 0)
        base = count ? atomic_add(&state[ST_TAIL], count) : 0;
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int q = lid; q < count; q += WG)
        order[base + q] = found[q];
}

/* The order in the user's cell ids, for a sort of renumbered cells:
 * out[i] = ids[order[i]], -1 where order[i] is no cell id.  Each work-item
 * maps BLOCK consecutive entries (CPU devices; GPU devices: BLOCK 1).
 * reads ids (m,) user id of each internal cell, order (m,); writes out (m,) */
#ifndef BLOCK
#define BLOCK 1
#endif
__kernel void map_ids(__global const int *restrict ids,
                      __global const int *restrict order,
                      __global int *restrict out,
                      const int m)
{
    int i0 = get_global_id(0) * BLOCK;
    int i1 = min(m, i0 + BLOCK);
    /* entries past the cells placed so far (a read-back taken before the
     * search ended, then dropped) hold anything: -1 for those not a cell id */
    for (int i = i0; i < i1; ++i) {
        int c = order[i];
        out[i] = (c >= 0 && c < m) ? ids[c] : -1;
    }
}
