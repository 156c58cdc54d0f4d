/* Kernel 1: one decision per interior face (never one per cell side).
 * Built twice: PERSP 0 (orthographic) and PERSP 1 (perspective).
 *
 * Orthographic, view direction v:  s = n . v;  s > 0  ->  a in front of b.
 * Perspective, eye e:              s = d - n . e;  s > 0  ->  eye on a's side.
 * (n points out of a into b; the plane is n . x = d.)
 *
 * Fast path in float32 with a rounding bound; inside the bound the sign is
 * recomputed in float64 from the cell's vertices in the same loop
 * (HAVE_FP64), or the face is marked DEC_UNDECIDED and decided on the host
 * when the device has no float64.  A face whose float64 value
 * is also inside its bound is edge-on (or contains the eye): no edge.
 * Faces stored with plane (0, 0, 0, 0) always take the float64 path.
 */
#include "common.h"

#include "decide.h"

#ifndef BLOCK
#define BLOCK 1
#endif

/* Each work-item decides BLOCK consecutive faces (CPU devices: a plain loop
 * over contiguous memory; GPU devices: BLOCK 1).  The float32 fast path
 * decides almost every face; inside its rounding bound the face is decided
 * in float64 from the owner's vertices right away (HAVE_FP64), or left
 * DEC_UNDECIDED for the host.  PERSP (0 or 1) is a build-time define.
 * Work-item 0 also copies the search's initial state words state0 into
 * state (ST_SIZE ints), so that a view needs no host write before kernel 2. */
__kernel void orient(__global const float4 *plane,
                     __global const int *owner,
                     __global const int *tets,
                     __global const real64 *pts,
                     __global char *dec,
                     const int nf,
                     const float vx, const float vy, const float vz,
                     const real64 wx, const real64 wy, const real64 wz,
                     __global int *state, __global const int *state0)
{
    /* the search state of the view, reset from its initial words (kernel 2
     * and the search read it after this launch) */
    if (get_global_id(0) == 0)
        for (int w = 0; w < ST_SIZE; ++w)
            state[w] = state0[w];
    int f0 = get_global_id(0) * BLOCK;
    int f1 = min(nf, f0 + BLOCK);
    /* two passes: a branch-free float32 loop that also lists the faces it
     * leaves undecided (an unconditional store, the count advanced by the
     * test), then the float64 path over that list.  On the 5-tet grid seen
     * along (0.3, 0.5, -0.8), where 10 % of the faces are edge-on, the kernel
     * took 12-17 % less time than with a second scan of the block testing
     * dec[f] (59^3 and 100^3 hexes, bench/results/sort_throughput.md). */
#ifdef HAVE_FP64
    int todo[BLOCK];
    int n64 = 0;
    for (int f = f0; f < f1; ++f) {
        char d = decide32(plane[f], vx, vy, vz);
        dec[f] = d;
        todo[n64] = f;
        n64 += d == DEC_UNDECIDED;
    }
    for (int i = 0; i < n64; ++i) {
        int f = todo[i];
        dec[f] = decide64(owner, tets, pts, f, PERSP, wx, wy, wz);
    }
#else
    for (int f = f0; f < f1; ++f)
        dec[f] = decide32(plane[f], vx, vy, vz);
#endif
}
