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

/* Outward vertex triples of the faces of a positively oriented tet. */
__constant int FACE_VERTS[4][3] = FACE_VERTS_INIT;

#ifdef HAVE_FP64
/* Float64 decision for face f owned by slot (owner & 3) of cell owner >> 2. */
char decide64(__global const int *owner, __global const int *tets,
              __global const double *pts, int f, int persp,
              double wx, double wy, double wz)
{
    int o = owner[f];
    int c = o >> 2, j = o & 3;
    int i0 = tets[4 * c + FACE_VERTS[j][0]];
    int i1 = tets[4 * c + FACE_VERTS[j][1]];
    int i2 = tets[4 * c + FACE_VERTS[j][2]];
    double p0x = pts[3 * i0], p0y = pts[3 * i0 + 1], p0z = pts[3 * i0 + 2];
    double ax = pts[3 * i1] - p0x, ay = pts[3 * i1 + 1] - p0y, az = pts[3 * i1 + 2] - p0z;
    double bx = pts[3 * i2] - p0x, by = pts[3 * i2 + 1] - p0y, bz = pts[3 * i2 + 2] - p0z;
    double nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
    double s, scale;
    double ea = sqrt(ax * ax + ay * ay + az * az), eb = sqrt(bx * bx + by * by + bz * bz);
    if (persp) {
        /* eye on a's side: n . (e - p0) < 0 */
        double qx = wx - p0x, qy = wy - p0y, qz = wz - p0z;
        s = -(nx * qx + ny * qy + nz * qz);
        scale = ea * eb * (fabs(wx) + fabs(wy) + fabs(wz) + fabs(p0x) + fabs(p0y) + fabs(p0z));
    } else {
        s = nx * wx + ny * wy + nz * wz;
        scale = ea * eb * (fabs(wx) + fabs(wy) + fabs(wz));
    }
    if (fabs(s) <= GAMMA64 * scale)
        return DEC_NONE;
    return s > 0.0 ? DEC_AB : DEC_BA;
}
#endif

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
    float4 p = plane[f];
    float tx = p.x * vx, ty = p.y * vy, tz = p.z * vz;
#if PERSP
    float s = p.w - (tx + ty + tz);
    float bound = GAMMA32 * (fabs(tx) + fabs(ty) + fabs(tz) + fabs(p.w));
#else
    float s = tx + ty + tz;
    float bound = GAMMA32 * (fabs(tx) + fabs(ty) + fabs(tz));
#endif
    dec[f] = fabs(s) > bound ? (s > 0.0f ? DEC_AB : DEC_BA) : DEC_UNDECIDED;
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
