/* Kernel 1: one decision per interior face (never one per cell side).
 *
 * Orthographic, view direction v:  s = n . v;  s > 0  ->  a in front of b.
 * Perspective, eye e:              s = d - n . e;  s > 0  ->  eye on a's side.
 * (n points out of a into b; the plane is n . x = d.)
 *
 * Fast path in float32 with a rounding bound; inside the bound the sign is
 * recomputed in float64 from the cell's vertices (HAVE_FP64), or the face is
 * marked DEC_UNDECIDED for the host to resolve.  A face whose float64 value
 * is also inside its bound is edge-on (or contains the eye): no edge.
 * Faces stored with plane (0, 0, 0, 0) always take the float64 path.
 */
#include "common.h"

#define GAMMA32 1.0e-6f
#define GAMMA64 2.0e-15

/* Outward vertex triples of the faces of a positively oriented tet. */
__constant int FACE_VERTS[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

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

__kernel void orient(__global const float4 *plane,
                     __global const int *owner,
                     __global const int *tets,
                     __global const real64 *pts,
                     __global char *dec,
                     const int nf, const int persp,
                     const float vx, const float vy, const float vz,
                     const real64 wx, const real64 wy, const real64 wz)
{
    int f = get_global_id(0);
    if (f >= nf)
        return;
    float4 p = plane[f];
    float s, bound;
    if (persp) {
        float t = p.x * vx + p.y * vy + p.z * vz;
        s = p.w - t;
        bound = GAMMA32 * (fabs(p.x * vx) + fabs(p.y * vy) + fabs(p.z * vz) + fabs(p.w));
    } else {
        s = p.x * vx + p.y * vy + p.z * vz;
        bound = GAMMA32 * (fabs(p.x * vx) + fabs(p.y * vy) + fabs(p.z * vz));
    }
    char d;
    if (fabs(s) > bound) {
        d = s > 0.0f ? DEC_AB : DEC_BA;
    } else {
#ifdef HAVE_FP64
        d = decide64(owner, tets, pts, f, persp, wx, wy, wz);
#else
        d = DEC_UNDECIDED;
#endif
    }
    dec[f] = d;
}
