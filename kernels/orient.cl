/* Kernel 1: one decision per interior face (never one per cell side).
 * Built twice: PERSP 0 (orthographic) and PERSP 1 (perspective).
 *
 * Orthographic, view direction v:  s = n . v;  s > 0  ->  a in front of b.
 * Perspective, eye e:              s = d - n . e;  s > 0  ->  eye on a's side.
 * (n points out of a into b; the plane is n . x = d.)
 *
 * Fast path in float32 with a rounding bound (kernel orient); inside the
 * bound the face is marked DEC_UNDECIDED and its sign recomputed in float64
 * from the cell's vertices (kernel orient_resolve, HAVE_FP64), or on the
 * host when the device has no float64.  A face whose float64 value
 * is also inside its bound is edge-on (or contains the eye): no edge.
 * Faces stored with plane (0, 0, 0, 0) always take the float64 path.
 */
#include "common.h"

#include "decide.h"

/* Fast path: float32 decision, DEC_UNDECIDED inside the rounding bound.
 * PERSP (0 or 1) is a build-time define so the loop body has no branch on it. */
__kernel void orient(__global const float4 *plane,
                     __global char *dec,
                     const int nf,
                     const float vx, const float vy, const float vz)
{
    int f = get_global_id(0);
    if (f >= nf)
        return;
    dec[f] = decide32(plane[f], vx, vy, vz);
}

#ifdef HAVE_FP64
/* Slow path: the faces the fast path left undecided, in float64 from the
 * owner's vertices.  Reads dec (1 B per face); touches only the few faces
 * marked DEC_UNDECIDED. */
__kernel void orient_resolve(__global const int *owner,
                             __global const int *tets,
                             __global const real64 *pts,
                             __global char *dec,
                             const int nf,
                             const real64 wx, const real64 wy, const real64 wz)
{
    int f = get_global_id(0);
    if (f >= nf || dec[f] != DEC_UNDECIDED)
        return;
    dec[f] = decide64(owner, tets, pts, f, PERSP, wx, wy, wz);
}
#endif
