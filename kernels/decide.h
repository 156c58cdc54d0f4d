/* The decision of one interior face (kernel 1, orient.cl): the float32 fast
 * path and the float64 path.  Needs common.h first. */
/* Outward vertex triples of the faces of a positively oriented tet. */
__constant int FACE_VERTS[4][3] = FACE_VERTS_INIT;

#ifdef HAVE_FP64
/* Float64 decision for face f owned by slot (owner & 3) of cell owner >> 2:
 * edge-on (DEC_NONE) when |s| <= GAMMA64 |a| |b| W, tested squared (no square
 * root: the float64 path ran 1.6x faster without its two), with no
 * contraction into fused multiply-adds, so that every operation rounds as
 * in the numpy twin (tetsprite.sorter.twin.decide64, the same expressions
 * in the same order). */
char decide64(__global const int *owner, __global const int *tets,
              __global const double *pts, int f, int persp,
              double wx, double wy, double wz)
{
#pragma OPENCL FP_CONTRACT OFF
    int o = owner[f];
    int c = o >> 2, j = o & 3;
    int i0 = tets[4 * c + FACE_VERTS[j][0]];
    int i1 = tets[4 * c + FACE_VERTS[j][1]];
    int i2 = tets[4 * c + FACE_VERTS[j][2]];
    double p0x = pts[3 * i0], p0y = pts[3 * i0 + 1], p0z = pts[3 * i0 + 2];
    double ax = pts[3 * i1] - p0x, ay = pts[3 * i1 + 1] - p0y, az = pts[3 * i1 + 2] - p0z;
    double bx = pts[3 * i2] - p0x, by = pts[3 * i2 + 1] - p0y, bz = pts[3 * i2 + 2] - p0z;
    double nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
    double s, g;
    if (persp) {
        /* eye on a's side: n . (e - p0) < 0 */
        double qx = wx - p0x, qy = wy - p0y, qz = wz - p0z;
        s = -(nx * qx + ny * qy + nz * qz);
        g = GAMMA64 * (fabs(wx) + fabs(wy) + fabs(wz) + fabs(p0x) + fabs(p0y) + fabs(p0z));
    } else {
        s = nx * wx + ny * wy + nz * wz;
        g = GAMMA64 * (fabs(wx) + fabs(wy) + fabs(wz));
    }
    double aa = ax * ax + ay * ay + az * az, bb = bx * bx + by * by + bz * bz;
    if (s * s <= aa * bb * (g * g))
        return DEC_NONE;
    return s > 0.0 ? DEC_AB : DEC_BA;
}
#endif


/* |x| by clearing the sign bit: exact, and inlined where the runtime's
 * fabs is a library call (PoCL: the fast path ran 3-4x slower with fabs). */
inline float abs32(float x)
{
    return as_float(as_uint(x) & 0x7FFFFFFFu);
}

/* Float32 fast path for the plane record p = (n, d) of one face: DEC_AB or
 * DEC_BA, or DEC_UNDECIDED inside the rounding bound.  PERSP (0 or 1) is a
 * build-time define, so the body has no branch on it; (vx, vy, vz) is the
 * view direction (orthographic) or the eye (perspective). */
inline char decide32(float4 p, float vx, float vy, float vz)
{
    float tx = p.x * vx, ty = p.y * vy, tz = p.z * vz;
#if PERSP
    float s = p.w - (tx + ty + tz);
    float bound = GAMMA32 * (abs32(tx) + abs32(ty) + abs32(tz) + abs32(p.w));
#else
    float s = tx + ty + tz;
    float bound = GAMMA32 * (abs32(tx) + abs32(ty) + abs32(tz));
#endif
    return abs32(s) > bound ? (s > 0.0f ? DEC_AB : DEC_BA) : DEC_UNDECIDED;
}
