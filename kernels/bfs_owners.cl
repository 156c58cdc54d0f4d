/* Kernel 3, owner-partitioned: the level-synchronous search shared by two
 * workers without a single atomic on the in-degrees.
 *
 * CONTROL FLOW
 *   Every cell has an owner, OWNER(c) = (c >> OWN_SHIFT) & 1: blocks of
 *   2^OWN_SHIFT consecutive ids alternate between partition 0 and 1, so any
 *   view's frontier (a surface cutting many blocks) splits about evenly.
 *   Only the task of partition p ever writes the count of a cell p owns,
 *   with plain loads and stores.
 *
 *   Level k is two tasks, (k, 0) and (k, 1).  Task (k, p):
 *     1. copies level k-1 of p from its queue into the order (both halves of
 *        level k-1 are known by now: p's half first for p = 0, after
 *        partition 0's half for p = 1);
 *     2. applies the inbox: the decrements partition 1-p sent p while it
 *        expanded level k-1 (at level 0: takes p's sources from the order,
 *        where kernel 2 put them); cells reaching zero join p's level k;
 *     3. records the end of p's level k in its queue and expands it: a
 *        successor p owns is decremented (zero: appended to p's level k+1),
 *        one the other partition owns is appended to p's outbox;
 *     4. records the end of p's outbox for level k.
 *   A cell is therefore in level k+1 exactly when its last predecessor is
 *   in level k, as in the single-worker search: the levels are the same.
 *   The order is level 0 of p = 0, level 0 of p = 1, level 1 of p = 0, ...
 *
 *   Workers.  One work-item per work-group, two work-groups.  Worker w
 *   claims task (k, w) with a compare-and-swap on CLAIM(w), and task
 *   (k, 1-w) when the other worker has not joined (or has not claimed it
 *   for PATIENCE polls): any worker can run any task, so the search
 *   finishes even when the runtime runs the work-groups one after the other.
 *   The first worker to see both tasks of level k done advances the level.
 *   A complete, empty level ends the launch: every cell is placed, or the
 *   rest lies on or behind a visibility cycle and the host releases one
 *   cell (appending it to its owner's queue) and launches again, which
 *   redoes level k with that cell as its frontier.
 *
 * reads  nbr (m, 4), xflag/xlist (extra successors, extra.h), cell (m,) words,
 *        order[0 .. state[TAIL]) the sources (level 0 only)
 * writes cell counts, queue =
 *        [p0 queue | p1 queue at q1base], outbox = [p0 outbox | p1 outbox at
 *        ob1base], each with one spare entry at its end, rec[4 (k+1) + j]:
 *        j = p queue end of level k, j = 2 + p outbox end of level k
 *        (rec[0 .. 4) = 0), order, state
 */
#include "common.h"
#include "bfs_state.h"
#include "extra.h"

#if !defined(ST_PART) || !defined(ST_PART_STRIDE) || !defined(PO_CLAIM) || \
    !defined(PO_DONE) || !defined(PO_QTAIL) || !defined(PO_OBTAIL) || !defined(PO_INREAD) || \
    !defined(PO_STOLEN) || !defined(PO_POLLS)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif
#ifndef OWN_SHIFT
#error "build with OWN_SHIFT (the owner block shift, tetsprite.sorter.owners) as a -D option"
#endif
/* Polls before a worker takes the other partition's unclaimed task: long
 * enough for a running worker to claim its own (a microsecond), short enough
 * that a worker the OS has descheduled costs little. */
#ifndef PATIENCE
#define PATIENCE 256
#endif

#define OWNER(c) (((c) >> OWN_SHIFT) & 1)
#define PS(p, f) (ST_PART + (p) * ST_PART_STRIDE + (f))

/* One task (k, p): see CONTROL FLOW. */
static void owners_task(int k, int p,
                        __global const int *nbr,
                        __global const uchar *xflag,
                        __global const int *xlist,
                        const int nx,
                        __global uint *cell,
                        __global int *order,
                        __global int *queue,
                        __global int *outbox,
                        volatile __global int *rec,
                        volatile __global int *state,
                        const int m, const int q1base, const int ob1base)
{
    __global int *q = queue + (p ? q1base : 0);
    __global int *ob = outbox + (p ? ob1base : 0);
    __global const int *ib = outbox + (p ? 0 : ob1base);
    int qt = state[PS(p, PO_QTAIL)];
    int ot = state[PS(p, PO_OBTAIL)];
    int ir = state[PS(p, PO_INREAD)];
    int qstart = rec[4 * k + p];

    if (k >= 1) {                          /* 1. level k-1 of p into the order */
        int a = rec[4 * (k - 1) + p];
        int at = rec[4 * (k - 1)] + rec[4 * (k - 1) + 1] +
                 (p ? rec[4 * k] - rec[4 * (k - 1)] : 0);
        for (int i = a; i < qstart; ++i)
            order[at + i - a] = q[i];
    }
    if (k == 0) {                          /* 2. level 0: p's sources */
        int nsrc = state[ST_TAIL];
        for (int i = 0; i < nsrc; ++i) {
            int c = order[i];
            if (OWNER(c) == p)
                q[qt++] = c;
        }
    } else {                               /* 2. the inbox of level k-1 */
        int iend = rec[4 * k + 2 + (1 - p)];
        for (; ir < iend; ++ir) {
            int s = ib[ir];
            uint w = cell[s] - 1u;
            cell[s] = w;
            if ((w & COUNT_MASK) == 0u)
                q[qt++] = s;
        }
    }
    rec[4 * (k + 1) + p] = qt;             /* 3. end of p's level k */
    int lend = qt;
    for (int h = qstart; h < lend; ++h) {
        int u = q[h];
        uint mask = cell[u] >> SUCC_SHIFT;
        /* a plain loop over the successor bits, as bfs_single's: a
         * branch-free version (every slot decrementing a word, its
         * successor's or a scratch word, and writing a queue and an outbox
         * entry kept only when they count) measured 1.6x slower per cell
         * on the PoCL CPU device */
        for (int j = 0; mask; ++j, mask >>= 1) {
            if (!(mask & 1u))
                continue;
            int s = nbr[4 * u + j];
            if (OWNER(s) == p) {
                uint w = cell[s] - 1u;
                cell[s] = w;
                if ((w & COUNT_MASK) == 0u)
                    q[qt++] = s;
            } else {
                ob[ot++] = s;
            }
        }
        if (nx > 0 && xflag[u]) {
            for (int e = extra_first(xlist, nx, u); e < nx && xlist[e] == u; ++e) {
                int s = xlist[nx + e];
                if (OWNER(s) == p) {
                    uint w = cell[s] - 1u;
                    cell[s] = w;
                    if ((w & COUNT_MASK) == 0u)
                        q[qt++] = s;
                } else {
                    ob[ot++] = s;
                }
            }
        }
    }
    rec[4 * (k + 1) + 2 + p] = ot;         /* 4. end of p's outbox for level k */
    state[PS(p, PO_QTAIL)] = qt;
    state[PS(p, PO_OBTAIL)] = ot;
    state[PS(p, PO_INREAD)] = ir;
}

__kernel void bfs_owners(__global const int *nbr,
                         __global const uchar *xflag,
                         __global const int *xlist,
                         const int nx,
                         __global uint *cell,
                         __global int *order,
                         __global int *queue,
                         __global int *outbox,
                         volatile __global int *rec,
                         volatile __global int *state,
                         const int m, const int q1base, const int ob1base)
{
    int me = get_group_id(0) & 1, other = 1 - me;
    int polls = 0, waited = 0, stolen = 0;
    atomic_inc(&state[ST_WORKERS]);
    for (;;) {
        if (state[ST_STATUS] != STATUS_OK)
            break;
        ++waited;
        int k = state[ST_NLEVELS];
        if (state[PS(0, PO_DONE)] == k && state[PS(1, PO_DONE)] == k) {
            mem_fence(CLK_GLOBAL_MEM_FENCE);
            /* level k complete: empty ends the launch, else advance */
            if (rec[4 * (k + 1)] == rec[4 * k] && rec[4 * (k + 1) + 1] == rec[4 * k + 1])
                break;
            if (k + 2 + LEVEL_MARGIN >= state[ST_LEVEL_CAP]) {
                atomic_cmpxchg(&state[ST_STATUS], STATUS_OK, STATUS_LEVELS_FULL);
                break;
            }
            atomic_cmpxchg(&state[ST_NLEVELS], k, k + 1);
            polls = 0;
            continue;
        }
        int p = -1;
        if (state[PS(me, PO_CLAIM)] == k - 1) {
            if (atomic_cmpxchg(&state[PS(me, PO_CLAIM)], k - 1, k) == k - 1)
                p = me;
        } else if (state[PS(other, PO_CLAIM)] == k - 1 &&
                   (state[ST_WORKERS] < 2 || ++polls > PATIENCE)) {
            polls = 0;
            if (atomic_cmpxchg(&state[PS(other, PO_CLAIM)], k - 1, k) == k - 1)
                p = other;
        }
        if (p < 0)
            continue;
        --waited;
        stolen += p != me;
        mem_fence(CLK_GLOBAL_MEM_FENCE);
        owners_task(k, p, nbr, xflag, xlist, nx, cell, order, queue, outbox, rec,
                    state, m, q1base, ob1base);
        /* the task's writes are visible before it can be seen done */
        mem_fence(CLK_GLOBAL_MEM_FENCE);
        state[PS(p, PO_DONE)] = k;
    }
    /* diagnostics, in this worker's own line: polls that found no task,
     * and tasks of the other partition it ran */
    state[PS(me, PO_POLLS)] += waited;
    state[PS(other, PO_STOLEN)] += stolen;
}
