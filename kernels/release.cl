/* The candidates of a cycle release, found on the device.
 *
 * When the search's frontier empties with cells left, the host releases one
 * cell by the rule of the numpy twin (sorter/twin.py release_candidate):
 * among the unplaced cells those of the smallest remaining in-degree, of
 * them the one nearest the eye, then the smallest id.  release_candidates
 * does the part that reads every cell word, so that the host reads back the
 * few cells of the smallest in-degree instead of all m words.
 *
 * Work-item g scans cells [g * per, min(m, (g + 1) * per)) (per a multiple
 * of 8, read eight words at a time: one AVX2 register) and writes
 *   out[2g]      the smallest count of an unplaced cell of its share
 *                (UINT_MAX when it has none).  A count of 0 is placed or
 *                queued; one of RELEASED_COUNT or more was released;
 *   out[2g + 1]  how many cells of its share have that count;
 *   list[g * K ..]  the first K of them, in increasing id, each as
 *                id | successor mask << SUCC_SHIFT (ids below 2^SUCC_SHIFT),
 *                so that the host needs no other read for the cell it takes.
 * The host takes the smallest best[g] over the items and the union of those
 * items' lists (or reads every cell word when one of them has more than K),
 * so the cell it chooses does not depend on the number of items.
 */
#include "common.h"

#ifndef K
#define K 256
#endif

#define NO_COUNT 0xFFFFFFFFu

inline uint live_count(uint word)
{
    const uint c = word & COUNT_MASK;
    return (c != 0u && c < (uint)RELEASED_COUNT) ? c : NO_COUNT;
}

__kernel void release_candidates(__global const uint *cell, const int m, const int per,
                                 __global uint *out, __global uint *list)
{
    const int g = (int)get_global_id(0);
    const int lo = g * per;
    const int hi = min(m, lo + per);
    __global uint *mine = list + (long)g * K;
    uint best = NO_COUNT;
    int n = 0;
    int i = lo;
    for (; i + 8 <= hi; i += 8) {
        const uint8 c = vload8(0, cell + i) & (uint8)(COUNT_MASK);
        const int8 live = (c != (uint8)(0u)) & (c < (uint8)((uint)RELEASED_COUNT));
        const uint8 v = select((uint8)(NO_COUNT), c, live);
        const uint4 h4 = min(v.lo, v.hi);
        const uint2 h2 = min(h4.lo, h4.hi);
        const uint vmin = min(h2.x, h2.y);
        if (vmin == NO_COUNT || vmin > best)
            continue;
        if (vmin < best) {
            best = vmin;
            n = 0;
        }
        for (int l = 0; l < 8; ++l) {
            const uint w = cell[i + l];
            if (live_count(w) == best) {
                if (n < K)
                    mine[n] = (uint)(i + l) | (w & ~(uint)COUNT_MASK);
                ++n;
            }
        }
    }
    for (; i < hi; ++i) {
        const uint w = cell[i];
        const uint c = live_count(w);
        if (c == NO_COUNT || c > best)
            continue;
        if (c < best) {
            best = c;
            n = 0;
        }
        if (n < K)
            mine[n] = (uint)i | (w & ~(uint)COUNT_MASK);
        ++n;
    }
    out[2 * g] = best;
    out[2 * g + 1] = (uint)n;
}
