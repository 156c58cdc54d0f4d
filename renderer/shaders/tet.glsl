// One tetrahedron per GL_POINTS vertex: projected-tetrahedra volume rendering
// after Carrard & Juliachs (WSCG 2006), section 3.
//
// Programs built from this file (defines set by renderer.py):
//   sprite path   VERTEX_SHADER + FRAGMENT_SHADER: a point sprite covering the
//                 projection's bounding box (gl_PointSize <= the driver limit).
//   quad path     QUAD_PATH: VERTEX_SHADER + GEOMETRY_SHADER + FRAGMENT_SHADER;
//                 the geometry stage turns the same point into a screen quad of
//                 any size (tets over the sprite limit, tets reaching behind the eye).
//   hull path     QUAD_PATH + HULL_PATH: the geometry stage emits the projection's
//                 silhouette instead (the convex hull of the 4 projected vertices,
//                 grown by HULL_MARGIN pixels): 1-2 triangles' worth of fragments
//                 where the sprite rasterises the whole bounding square.
//
// Defines:
//   LAYOUT_COMPACT  vertex a_tet = 4 point indices; points and scalars fetched
//                   from 2D textures TEXTURE_WIDTH (= 1 << TEXTURE_SHIFT) texels wide.
//   (otherwise)     the paper's record: a_p0..a_p3 (positions) and a_s (scalars).
//   PERSPECTIVE     0: orthographic rays o = (X, Y, 0) + t (0, 0, 1);
//                   1: rays from the eye, t (X, Y, 1), t >= 0.
//   ALG_PLANES      fragment: ray interval from the tet's 4 face planes.
//   ALG_PAPER       fragment: the paper's normalized barycentric coordinates.
//   ALG_NULL        fragment: constant colour (the paper's Table 3).
//   VERTEX_NULL     vertex: projection and sprite size only (the paper's Table 4).
//   LOG_SCALE       the transfer function's axis is log10 of the field.
//   LOG_LENGTH      the table's length axis is logarithmic.
//   POWER_ALPHA     below its shortest length: the opacity above which the
//                   shortest entry is carried down by the power law
//                   (renderer/length_axis.py, shorter_than_shortest).
//   SATURATED       the least transparency 1 - a the power law takes (float32's
//                   step below 1: a stored 1 is an optical depth of ~16.6).
//   WARP_SIZE       > 0: the table's scalar axis is non-uniform (u_knots).
//   TABLE_CLIP      segments are clipped to the transfer function's support.
//   SEGMENT_PIECES  > 0: no table; the fragment stage integrates the transfer
//                   function's linear pieces the segment crosses (control
//                   points in uniform arrays of SEGMENT_PIECES + 1 rows; see
//                   renderer/pieces.py for the method and its error bound).
//
// Camera space (all per-tet constants live there): X along right, Y along up',
// Z along forward (the view direction); the frame is left-handed. The screen
// point of a fragment is P = gl_FragCoord.xy * u_pix.xy + u_pix.zw: the image
// plane coordinates of CONTRACT.md's pixel-centre ray (orthographic: mesh
// units; perspective: X/Z, Y/Z). Rows are flipped at read-back.

#define BIG 1e30

#if WARP_SIZE && !defined ALG_NULL && !defined VERTEX_NULL
#define CELL_WARP 1
// The table's non-uniform scalar axis: knot k = (TF coordinate, texture
// coordinate, slope to knot k + 1, 0), padded past the last knot with
// increasing coordinates and slope 0.
uniform vec4 u_knots[WARP_SIZE];
// Per cell (vertex stage): the knot at or below the cell's lowest TF
// coordinate and the next one (warp, warp2: x, y, slope of each) and the
// indices of the knots at or below its lowest and highest (wrange).  A cell
// inside one piece of the axis or across one knot (nearly every cell of a
// fine mesh) then picks its piece with one comparison; only cells across
// more knots search the whole axis.
#define WARP_VARYINGS flat vec3 warp; flat vec3 warp2; flat ivec2 wrange;
#define COPY_WARP(o, i) o.warp = i.warp; o.warp2 = i.warp2; o.wrange = i.wrange;

// The last knot at or below u (the first when u lies below it): binary search.
int knot_index(float u)
{
    int i = 0;
    for (int step = WARP_SIZE / 2; step > 0; step /= 2)
        if (u_knots[i + step].x <= u) i += step;
    return i;
}
#else
#define WARP_VARYINGS
#define COPY_WARP(o, i)
#endif

#if SEGMENT_PIECES && !defined ALG_NULL && !defined VERTEX_NULL
#define CELL_PIECES 1
// One row per extended interval e of the transfer function (0 below s[0],
// k above s[k-1]; rows past k padded with bounds at 1e30):
uniform vec4 u_ps[SEGMENT_PIECES + 1];  // (lower, upper bound in field units, TF coordinate w_e,
                                        //  largest tau on the interval)
uniform vec4 u_pv[SEGMENT_PIECES + 1];  // (r, g, b, tau) at w_e
uniform vec4 u_pm[SEGMENT_PIECES + 1];  // their slopes per unit of the TF coordinate
// Per cell (vertex stage): the intervals of its lowest and highest field
// value; a fragment's segment lies between them.
#define PIECE_VARYINGS flat ivec2 prange;
#define COPY_PIECES(o, i) o.prange = i.prange;

// The extended interval of field value x: the number of control points <= x
// (small arrays: counted with constant indices, which llvmpipe reads
// cheaper than the binary search's computed ones).
int piece_index(float x)
{
    int e = 0;
#if SEGMENT_PIECES <= 16
    for (int i = 0; i < SEGMENT_PIECES; i++) e += int(u_ps[i].y <= x);
#else
    for (int step = SEGMENT_PIECES; step > 0; step /= 2)
        if (e + step <= SEGMENT_PIECES && u_ps[e + step - 1].y <= x) e += step;
#endif
    return e;
}
#else
#define PIECE_VARYINGS
#define COPY_PIECES(o, i)
#endif

#if defined ALG_PAPER
#if PERSPECTIVE
#define PAPER_W flat vec4 vw;
#define COPY_PAPER_W(o, i) o.vw = i.vw;
#else
#define PAPER_W
#define COPY_PAPER_W(o, i)
#endif
// box: window-space bounding box; lx, ly, lc: edges 01 02 03 12 as lines
// lx X + ly Y + lc; l4, l5: edges 13 and 23; r0..r3: reciprocals of the
// opposite line at each vertex of faces 0..3; vz, vs: per-vertex depth and
// scalar (times vw = 1/Z in perspective); facing: +1 front, -1 back, 0 edge-on.
#define TET_VARYINGS flat vec4 box; flat vec4 lx; flat vec4 ly; flat vec4 lc; flat vec3 l4; flat vec3 l5; flat vec3 r0; flat vec3 r1; flat vec3 r2; flat vec3 r3; flat vec4 vz; flat vec4 vs; PAPER_W flat vec4 facing; WARP_VARYINGS PIECE_VARYINGS
#define COPY_VARYINGS(o, i) o.box = i.box; o.lx = i.lx; o.ly = i.ly; o.lc = i.lc; o.l4 = i.l4; o.l5 = i.l5; o.r0 = i.r0; o.r1 = i.r1; o.r2 = i.r2; o.r3 = i.r3; o.vz = i.vz; o.vs = i.vs; COPY_PAPER_W(o, i) o.facing = i.facing; COPY_WARP(o, i) COPY_PIECES(o, i)
#define SUM_VARYINGS(i) (i.box + i.lx + i.ly + i.lc + i.l4.xyzz + i.l5.xyzz + i.r0.xyzz + i.r1.xyzz + i.r2.xyzz + i.r3.xyzz + i.vz + i.vs + i.facing)
#elif defined VERTEX_NULL
#define TET_VARYINGS flat vec4 box;
#define COPY_VARYINGS(o, i) o.box = i.box;
#define SUM_VARYINGS(i) (i.box)
#else
// The four face planes n.x = d (outward n), transposed: nx = (n0.x, n1.x,
// n2.x, n3.x), ...; grad = (G, g0) with s(x) = G.x + g0.
#define TET_VARYINGS flat vec4 box; flat vec4 nx; flat vec4 ny; flat vec4 nz; flat vec4 nd; flat vec4 grad; WARP_VARYINGS PIECE_VARYINGS
#define COPY_VARYINGS(o, i) o.box = i.box; o.nx = i.nx; o.ny = i.ny; o.nz = i.nz; o.nd = i.nd; o.grad = i.grad; COPY_WARP(o, i) COPY_PIECES(o, i)
#define SUM_VARYINGS(i) (i.box + i.nx + i.ny + i.nz + i.nd + i.grad)
#endif

// ------------------------------------------------------------------ vertex
#if defined VERTEX_SHADER

uniform vec3 u_origin;      // ortho: centre; perspective: eye (recentred coordinates)
uniform vec3 u_right;
uniform vec3 u_up;
uniform vec3 u_fwd;
uniform vec2 u_viewport;    // width, height in pixels
uniform vec2 u_to_window;   // window = P * u_to_window + 0.5 * u_viewport
#if LOG_SCALE
uniform float u_smin;       // log scale: the field value of the table's first texel
#endif

#if LAYOUT_COMPACT
in ivec4 a_tet;
uniform sampler2D u_points;
uniform sampler2D u_scalars;
ivec2 texel(int i) { return ivec2(i & (TEXTURE_WIDTH - 1), i >> TEXTURE_SHIFT); }
#else
in vec3 a_p0;
in vec3 a_p1;
in vec3 a_p2;
in vec3 a_p3;
in vec4 a_s;
#endif

out TetData { TET_VARYINGS } tet;
#if defined HULL_PATH
// Window coordinates of the 4 projected vertices, for the geometry stage only
// (x of hull_w01 is BIG when a vertex lies behind the eye: the box is drawn).
out vec4 hull_w01;
out vec4 hull_w23;
#endif

vec3 to_camera(vec3 p)
{
    vec3 d = p - u_origin;
    return vec3(dot(d, u_right), dot(d, u_up), dot(d, u_fwd));
}

// Extend the screen box (lo, hi) by the screen point p.
void extend(inout vec2 lo, inout vec2 hi, vec2 p) { lo = min(lo, p); hi = max(hi, p); }

#if !defined ALG_PAPER && !defined VERTEX_NULL
bool before(vec3 a, vec3 b)
{
    return a.x < b.x || (a.x == b.x && (a.y < b.y || (a.y == b.y && a.z < b.z)));
}

// The plane (n, d), n.x = d, n outward (away from opp), of face a b c,
// computed from its vertices sorted lexicographically: the same float
// operations whichever cell asks, up to an exact change of sign.
vec4 canonical_plane(vec3 a, vec3 b, vec3 c, vec3 opp)
{
    vec3 t;
    if (before(b, a)) { t = a; a = b; b = t; }
    if (before(c, b)) { t = b; b = c; c = t; }
    if (before(b, a)) { t = a; a = b; b = t; }
    vec3 n = cross(b - a, c - a);
    float d = dot(n, a);
    return dot(n, opp) > d ? vec4(-n, -d) : vec4(n, d);
}
#endif

#if PERSPECTIVE
// Edge a-b crossing the eye plane Z = 0: the visible part projects to
// infinity along the crossing point's (X, Y), so the box opens that way.
void open_box(inout vec2 lo, inout vec2 hi, vec3 a, vec3 b)
{
    if ((a.z > 0.0) == (b.z > 0.0)) return;
    vec2 c = mix(a.xy, b.xy, a.z / (a.z - b.z));
    if (c.x > 0.0) hi.x = BIG;
    if (c.x < 0.0) lo.x = -BIG;
    if (c.y > 0.0) hi.y = BIG;
    if (c.y < 0.0) lo.y = -BIG;
    if (c.x == 0.0 && c.y == 0.0) { lo = vec2(-BIG); hi = vec2(BIG); }
}
#endif

void main()
{
#if LAYOUT_COMPACT
    vec3 q0 = to_camera(texelFetch(u_points, texel(a_tet.x), 0).xyz);
    vec3 q1 = to_camera(texelFetch(u_points, texel(a_tet.y), 0).xyz);
    vec3 q2 = to_camera(texelFetch(u_points, texel(a_tet.z), 0).xyz);
    vec3 q3 = to_camera(texelFetch(u_points, texel(a_tet.w), 0).xyz);
    vec4 s = vec4(texelFetch(u_scalars, texel(a_tet.x), 0).r,
                  texelFetch(u_scalars, texel(a_tet.y), 0).r,
                  texelFetch(u_scalars, texel(a_tet.z), 0).r,
                  texelFetch(u_scalars, texel(a_tet.w), 0).r);
#else
    vec3 q0 = to_camera(a_p0);
    vec3 q1 = to_camera(a_p1);
    vec3 q2 = to_camera(a_p2);
    vec3 q3 = to_camera(a_p3);
    vec4 s = a_s;
#endif

#if defined CELL_WARP
    // The knots the cell's scalars span (the field is linear in the cell, so
    // every fragment's entry and exit value lies between its extremes).
#if LOG_SCALE
    vec4 u4 = log2(max(s, vec4(u_smin))) * 0.30102999566398120;
#else
    vec4 u4 = s;
#endif
    int k_lo = knot_index(min(min(u4.x, u4.y), min(u4.z, u4.w)));
    tet.warp = u_knots[k_lo].xyz;
    tet.warp2 = u_knots[min(k_lo + 1, WARP_SIZE - 1)].xyz;
    tet.wrange = ivec2(k_lo, knot_index(max(max(u4.x, u4.y), max(u4.z, u4.w))));
#endif
#if defined CELL_PIECES
    tet.prange = ivec2(piece_index(min(min(s.x, s.y), min(s.z, s.w))),
                       piece_index(max(max(s.x, s.y), max(s.z, s.w))));
#endif

    // Screen points and their bounding box.
    vec2 lo = vec2(BIG), hi = vec2(-BIG);
#if PERSPECTIVE
    vec4 z = vec4(q0.z, q1.z, q2.z, q3.z);
    vec2 p0 = q0.xy / q0.z, p1 = q1.xy / q1.z, p2 = q2.xy / q2.z, p3 = q3.xy / q3.z;
    if (all(greaterThan(z, vec4(0.0)))) {
        extend(lo, hi, p0); extend(lo, hi, p1); extend(lo, hi, p2); extend(lo, hi, p3);
    } else {
        if (z.x > 0.0) extend(lo, hi, p0);
        if (z.y > 0.0) extend(lo, hi, p1);
        if (z.z > 0.0) extend(lo, hi, p2);
        if (z.w > 0.0) extend(lo, hi, p3);
        if (any(greaterThan(z, vec4(0.0)))) {
            open_box(lo, hi, q0, q1); open_box(lo, hi, q0, q2); open_box(lo, hi, q0, q3);
            open_box(lo, hi, q1, q2); open_box(lo, hi, q1, q3); open_box(lo, hi, q2, q3);
        }
    }
#else
    vec2 p0 = q0.xy, p1 = q1.xy, p2 = q2.xy, p3 = q3.xy;
    extend(lo, hi, p0); extend(lo, hi, p1); extend(lo, hi, p2); extend(lo, hi, p3);
#endif
    // Window pixels, clamped to the viewport (a sprite centred in the visible
    // part of the box is never dropped by point clipping).
    vec2 half_vp = 0.5 * u_viewport;
    vec2 wlo = clamp(lo * u_to_window + half_vp, vec2(0.0), u_viewport);
    vec2 whi = clamp(hi * u_to_window + half_vp, vec2(0.0), u_viewport);
    tet.box = vec4(wlo, whi);
    bool empty = any(greaterThan(wlo, whi)) || any(equal(wlo, u_viewport))
                 || any(equal(whi, vec2(0.0)));
    vec2 centre = 0.5 * (wlo + whi);
    gl_Position = empty ? vec4(2.0, 2.0, 2.0, 1.0)
                        : vec4(centre / half_vp - 1.0, 0.0, 1.0);
#if !defined QUAD_PATH
    // A point covers the pixel centres inside its square; 1/8 px of margin for
    // the rasteriser's snapping (a centre on the box edge only touches the cell).
    gl_PointSize = empty ? 1.0 : max(whi.x - wlo.x, whi.y - wlo.y) + 0.125;
#endif
#if defined HULL_PATH
    hull_w01 = vec4(p0 * u_to_window + half_vp, p1 * u_to_window + half_vp);
    hull_w23 = vec4(p2 * u_to_window + half_vp, p3 * u_to_window + half_vp);
#if PERSPECTIVE
    if (!all(greaterThan(z, vec4(0.0)))) hull_w01.x = BIG;
#endif
#endif

#if defined ALG_PAPER
    // Faces k opposite vertex k; outward normals (left-handed camera frame).
    vec3 e1 = q1 - q0, e2 = q2 - q0, e3 = q3 - q0;
    vec3 n0 = cross(q3 - q1, q2 - q1), n1 = cross(e2, e3), n2 = cross(e3, e1), n3 = cross(e1, e2);
#if PERSPECTIVE
    // Front face: the eye (the origin) on the outer side, n.(0 - q) > 0.
    vec4 side = -vec4(dot(n0, q1), dot(n1, q0), dot(n2, q0), dot(n3, q0));
    vec4 tol = 1e-5 * vec4(length(n0) * length(q1), length(n1) * length(q0),
                           length(n2) * length(q0), length(n3) * length(q0));
#else
    vec4 side = -vec4(n0.z, n1.z, n2.z, n3.z);
    vec4 tol = 1e-5 * vec4(length(n0), length(n1), length(n2), length(n3));
#endif
    tet.facing = vec4(greaterThan(side, tol)) - vec4(lessThan(side, -tol));
    // The 6 projected edges as lines L(P) = cross(b - a, P - a).
    vec2 d01 = p1 - p0, d02 = p2 - p0, d03 = p3 - p0, d12 = p2 - p1, d13 = p3 - p1, d23 = p3 - p2;
    tet.lx = vec4(-d01.y, -d02.y, -d03.y, -d12.y);
    tet.ly = vec4(d01.x, d02.x, d03.x, d12.x);
    tet.lc = vec4(d01.y * p0.x - d01.x * p0.y, d02.y * p0.x - d02.x * p0.y,
                  d03.y * p0.x - d03.x * p0.y, d12.y * p1.x - d12.x * p1.y);
    tet.l4 = vec3(-d13.y, d13.x, d13.y * p1.x - d13.x * p1.y);
    tet.l5 = vec3(-d23.y, d23.x, d23.y * p2.x - d23.x * p2.y);
    // Line values at the vertices opposite each edge within its face; the
    // twelve reciprocals normalize the fragment's distances to barycentrics.
    float L01_2 = dot(vec3(tet.lx.x, tet.ly.x, tet.lc.x), vec3(p2, 1.0));
    float L01_3 = dot(vec3(tet.lx.x, tet.ly.x, tet.lc.x), vec3(p3, 1.0));
    float L02_1 = dot(vec3(tet.lx.y, tet.ly.y, tet.lc.y), vec3(p1, 1.0));
    float L02_3 = dot(vec3(tet.lx.y, tet.ly.y, tet.lc.y), vec3(p3, 1.0));
    float L03_1 = dot(vec3(tet.lx.z, tet.ly.z, tet.lc.z), vec3(p1, 1.0));
    float L03_2 = dot(vec3(tet.lx.z, tet.ly.z, tet.lc.z), vec3(p2, 1.0));
    float L12_0 = dot(vec3(tet.lx.w, tet.ly.w, tet.lc.w), vec3(p0, 1.0));
    float L12_3 = dot(vec3(tet.lx.w, tet.ly.w, tet.lc.w), vec3(p3, 1.0));
    float L13_0 = dot(tet.l4, vec3(p0, 1.0)), L13_2 = dot(tet.l4, vec3(p2, 1.0));
    float L23_0 = dot(tet.l5, vec3(p0, 1.0)), L23_1 = dot(tet.l5, vec3(p1, 1.0));
    // Edge-on faces get zero reciprocals (and facing 0): never selected.
    bvec4 on = notEqual(tet.facing, vec4(0.0));
    tet.r0 = on.x ? 1.0 / vec3(L23_1, L13_2, L12_3) : vec3(0.0);  // face 0: vertices 1 2 3
    tet.r1 = on.y ? 1.0 / vec3(L23_0, L03_2, L02_3) : vec3(0.0);  // face 1: vertices 0 2 3
    tet.r2 = on.z ? 1.0 / vec3(L13_0, L03_1, L01_3) : vec3(0.0);  // face 2: vertices 0 1 3
    tet.r3 = on.w ? 1.0 / vec3(L12_0, L02_1, L01_2) : vec3(0.0);  // face 3: vertices 0 1 2
#if PERSPECTIVE
    // Depth and scalar are not affine in the screen; 1/Z and s/Z are.
    tet.vw = 1.0 / z;
    tet.vz = vec4(1.0);
    tet.vs = s * tet.vw;
#else
    tet.vz = vec4(q0.z, q1.z, q2.z, q3.z);
    tet.vs = s;
#endif
#elif !defined VERTEX_NULL
    // Faces k opposite vertex k; outward normals (the camera frame is
    // left-handed, so the windings are those of the mirrored tet).
    vec3 e1 = q1 - q0, e2 = q2 - q0, e3 = q3 - q0;
    vec3 n0 = cross(q3 - q1, q2 - q1), n1 = cross(e2, e3), n2 = cross(e3, e1), n3 = cross(e1, e2);
    // The linear field: G.e_k = s_k - s_0 through the dual basis n1, n2, n3.
    vec3 ds = s.yzw - s.x;
    vec3 G = (ds.x * n1 + ds.y * n2 + ds.z * n3) / dot(e1, n1);
    tet.grad = vec4(G, s.x - dot(G, q0));
    vec4 nd = vec4(dot(n0, q1), dot(n1, q0), dot(n2, q0), dot(n3, q0));
    // Faces that some rays may run inside (orthographic: parallel to the view;
    // perspective: through the eye) get their plane again from their vertices
    // in a canonical order: the two cells sharing such a face then hold exactly
    // opposite planes, and the fragment stage's tie rule counts a ray lying in
    // the face once (axis-aligned views of grids are full of such faces).
    // (|d| <= 1e-5 |n| |q|, resp. |n.z| <= 1e-5 |n|, compared squared.)
    vec4 nn = vec4(dot(n0, n0), dot(n1, n1), dot(n2, n2), dot(n3, n3));
#if PERSPECTIVE
    vec4 par = nd * nd - 1e-10 * nn * vec4(dot(q1, q1), vec3(dot(q0, q0)));
#else
    vec4 nz = vec4(n0.z, n1.z, n2.z, n3.z);
    vec4 par = nz * nz - 1e-10 * nn;
#endif
    if (any(lessThanEqual(par, vec4(0.0)))) {
        vec4 c;
        if (par.x <= 0.0) { c = canonical_plane(q1, q2, q3, q0); n0 = c.xyz; nd.x = c.w; }
        if (par.y <= 0.0) { c = canonical_plane(q0, q2, q3, q1); n1 = c.xyz; nd.y = c.w; }
        if (par.z <= 0.0) { c = canonical_plane(q0, q1, q3, q2); n2 = c.xyz; nd.z = c.w; }
        if (par.w <= 0.0) { c = canonical_plane(q0, q1, q2, q3); n3 = c.xyz; nd.w = c.w; }
    }
    tet.nx = vec4(n0.x, n1.x, n2.x, n3.x);
    tet.ny = vec4(n0.y, n1.y, n2.y, n3.y);
    tet.nz = vec4(n0.z, n1.z, n2.z, n3.z);
    tet.nd = nd;
#endif
}
#endif

// ---------------------------------------------------------------- geometry
#if defined GEOMETRY_SHADER
layout(points) in;
#if defined HULL_PATH
layout(triangle_strip, max_vertices = 8) out;
in vec4 hull_w01[];
in vec4 hull_w23[];
#else
layout(triangle_strip, max_vertices = 4) out;
#endif

uniform vec2 u_viewport;

in TetData { TET_VARYINGS } tet_in[];
out TetData { TET_VARYINGS } tet;

void corner(vec2 w)
{
    gl_Position = vec4(w / u_viewport * 2.0 - 1.0, 0.0, 1.0);
    COPY_VARYINGS(tet, tet_in[0])
    EmitVertex();
}

#if defined HULL_PATH
// Pixels the silhouette grows by: every point of the projection lies at least
// this far inside the emitted polygon, so float rounding and the rasteriser's
// snapping lose no pixel centre (the fragment stage clips the ray exactly).
#define HULL_MARGIN 0.125

float orient(vec2 a, vec2 b, vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

// Emit the convex hull of the 4 window points grown by HULL_MARGIN as one
// convex polygon (a strip zig-zagging across it, no pixel covered twice);
// false when the projection is degenerate (all 4 points nearly on a line) or
// reaches behind the eye: the caller draws the box.
bool hull_footprint(vec4 box)
{
    vec2 w[4] = vec2[4](hull_w01[0].xy, hull_w01[0].zw, hull_w23[0].xy, hull_w23[0].zw);
    if (!(hull_w01[0].x < 0.5 * BIG)) return false;
    // a_k: signed area of the triangle of the 3 points other than k. Edges
    // i-j and k-l are the diagonals of a quadrilateral hull when they cross.
    vec4 a = vec4(orient(w[1], w[2], w[3]), orient(w[0], w[2], w[3]),
                  orient(w[0], w[1], w[3]), orient(w[0], w[1], w[2]));
    ivec4 idx;
    int n = 4;
    if (a.w * a.z < 0.0 && a.y * a.x < 0.0) idx = ivec4(0, 2, 1, 3);       // 01 x 23
    else if (a.w * a.y > 0.0 && a.z * a.x > 0.0) idx = ivec4(0, 1, 2, 3);  // 02 x 13
    else if (a.z * a.y < 0.0 && a.w * a.x < 0.0) idx = ivec4(0, 1, 3, 2);  // 03 x 12
    else {
        // One point inside the others' triangle: the hull is the largest triangle.
        vec4 m = abs(a);
        float big = max(max(m.x, m.y), max(m.z, m.w));
        float ext = max(box.z - box.x, box.w - box.y) + 1.0;
        if (big <= 1e-3 * ext * ext) return false;
        n = 3;
        idx = m.x == big ? ivec4(1, 2, 3, 0) : m.y == big ? ivec4(0, 2, 3, 1)
            : m.z == big ? ivec4(0, 1, 3, 2) : ivec4(0, 1, 2, 3);
    }
    vec2 v[4] = vec2[4](w[idx.x], w[idx.y], w[idx.z], w[idx.w]);
    if (orient(v[0], v[1], v[2]) < 0.0) {          // counter-clockwise
        vec2 t = v[0]; v[0] = v[n - 1]; v[n - 1] = t;
        if (n == 4) { t = v[1]; v[1] = v[2]; v[2] = t; }
    }
    // Grown polygon: each edge moved out by the margin; a corner sharper than
    // a right angle is cut square at the margin (no long spike), so it keeps
    // at most 2 points per vertex and stays convex.
    vec2 u[8];
    int k = 0;
    for (int i = 0; i < n; i++) {
        vec2 c = v[i];
        vec2 din = normalize(c - v[(i + n - 1) % n]), dout = normalize(v[(i + 1) % n] - c);
        vec2 nin = vec2(din.y, -din.x), nout = vec2(dout.y, -dout.x);
        float cs = dot(nin, nout);
        if (cs >= 0.0) {
            u[k++] = c + HULL_MARGIN * (nin + nout) / (1.0 + cs);
        } else {
            u[k++] = c + HULL_MARGIN * (nin + din);
            u[k++] = c + HULL_MARGIN * (nout - dout);
        }
    }
    // Strip order over a convex polygon: 0, 1, k-1, 2, k-2, ...
    int lo = 1, hi = k - 1;
    corner(u[0]);
    for (int j = 1; j < k; j++) {
        if ((j & 1) == 1) corner(u[lo++]);
        else corner(u[hi--]);
    }
    EndPrimitive();
    return true;
}
#endif

void main()
{
    vec4 b = tet_in[0].box;
    if (b.x > b.z || b.y > b.w) return;
#if defined HULL_PATH
    if (hull_footprint(b)) return;
#endif
    // Half a pixel of margin: every pixel centre of the box is covered.
    vec2 lo = max(b.xy - 0.5, vec2(0.0)), hi = min(b.zw + 0.5, u_viewport);
    corner(vec2(lo.x, lo.y));
    corner(vec2(hi.x, lo.y));
    corner(vec2(lo.x, hi.y));
    corner(vec2(hi.x, hi.y));
    EndPrimitive();
}
#endif

// ---------------------------------------------------------------- fragment
#if defined FRAGMENT_SHADER
in TetData { TET_VARYINGS } tet;
out vec4 o_color;

uniform vec4 u_pix;         // P = gl_FragCoord.xy * u_pix.xy + u_pix.zw
uniform sampler3D u_table;  // pre-integrated (s_front, s_back, length) -> premultiplied RGBA
uniform vec2 u_smap;        // texture coordinate of the TF axis value u: u * x + y
uniform vec4 u_lmap;        // length: z = log(L) * x + y (log axis) or L * x + y; tc = z * z' + w
uniform float u_min_length; // segments shorter than this scale the shortest entry
uniform float u_zero;       // 0: keeps the null program's inputs alive
uniform float u_smin;       // log scale: the field value of the table's first texel
#if TABLE_CLIP
uniform vec2 u_clip;        // field values outside which the extinction is 0 (+-BIG: open)
#endif

// Natural logarithm of a positive normal float (the table's length axis):
// exponent and mantissa m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(t) with
// t = (m - 1) / (m + 1), |t| < 0.172, to t^9 (truncation < 1e-9): a few
// multiply-adds where the driver's log handles every special case.
float log_positive(float x)
{
    int b = floatBitsToInt(x);
    int e = (b >> 23) - 127;
    float m = intBitsToFloat((b & 0x007fffff) | 0x3f800000);
    if (m > 1.41421356) { m *= 0.5; e += 1; }
    float t = (m - 1.0) / (m + 1.0), t2 = t * t;
    float p = t * (2.0 + t2 * (0.66666667 + t2 * (0.4 + t2 * (0.28571429 + t2 * 0.22222222))));
    return float(e) * 0.69314718 + p;
}

float table_s(float s)
{
#if LOG_SCALE
    s = log2(max(s, u_smin)) * 0.30102999566398120;  // log10, clamped at the table's start
#endif
#if defined CELL_WARP
    // The last knot at or below s (see WARP_VARYINGS); below the cell's first
    // knot only by rounding, where its piece extends continuously.  Clamped
    // at the axis' first knot.
    s = max(s, u_knots[0].x);
    vec3 k = s >= tet.warp2.x ? tet.warp2 : tet.warp;
    if (tet.wrange.y > tet.wrange.x + 1) {
        int i = knot_index(s);
        k = u_knots[i].xyz;
    }
    return k.y + (s - k.x) * k.z;
#else
    return s * u_smap.x + u_smap.y;
#endif
}

#if defined CELL_PIECES
// ---- per-fragment integration of the transfer function's linear pieces
// (renderer/pieces.py: the method, its bounds and its error).
// Gauss-Legendre on [0, 1], 3 points.
const vec3 GL_X = vec3(0.11270166537925831, 0.5, 0.88729833462074169);
const vec3 GL_W = vec3(0.27777777777777778, 0.44444444444444444, 0.27777777777777778);

// Colour and extinction (r, g, b, tau) at field value x in extended interval
// e (x clamped to the interval: rounding never extrapolates a piece).
vec4 tf_at(int e, float x)
{
    x = clamp(x, u_ps[e].x, u_ps[e].y);
#if LOG_SCALE
    // Outside the control points the slopes are 0 (and x may be <= 0).
    float u = u_pm[e].w == 0.0 && u_pm[e].xyz == vec3(0.0)
              ? u_ps[e].z : log2(x) * 0.30102999566398120;
#else
    float u = x;
#endif
    return max(u_pv[e] + (u - u_ps[e].z) * u_pm[e], vec4(0.0));
}

// ((1 + x) ln(1 + x) - x) / x for x > -1 (near 0 its series, seven terms:
// what they leave out is under 1.6e-10 there).
float h_log(float x)
{
    if (abs(x) < 0.1)
        return x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 12.0 - x * (0.05 - x * (1.0 / 30.0
                    - x * (1.0 / 42.0 - x / 56.0))))));
    return (1.0 + x) * log(1.0 + x) / x - 1.0;
}

// Optical depth from the start of a part to its fraction f: tau ta at its
// start, tb at its end; on a log scale r = (b - a) / a of its field values
// and mt the slope of tau per decade (0 where tau is linear in the length).
float depth_to(float f, float ta, float tb, float r, float mt, float dt)
{
#if LOG_SCALE
    if (mt != 0.0) return max(dt * f * (ta + mt * 0.43429448190325182 * h_log(r * f)), 0.0);
#endif
    return max(dt * f * (ta + 0.5 * (tb - ta) * f), 0.0);
}

// 1 - exp(-x) for x >= 0, without the cancellation near 0.
float one_minus_exp(float x)
{
    return x < 0.01 ? x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0)))) : 1.0 - exp(-x);
}

// int_0^1 (1 - exp(-x f)) df = 1 - (1 - exp(-x)) / x for x >= 0, given
// om = one_minus_exp(x); the series below 0.1 (off by x^5 / 720 there),
// where om / x would carry exp's rounding times 1 / x.
float mean_one_minus_exp(float x, float om)
{
    return x < 0.1 ? x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0))) : 1.0 - om / x;
}

// One piece [a, b] of the segment inside interval e (field values), ray
// length dt.  Integrated by parts: with D(f) its optical depth from a to the
// fraction f, d = D(1) and c(f) its colour, it adds
//   exp(-depth so far) * (c(1) (1 - exp(-d)) - int_0^1 c'(f) (1 - exp(-D(f))) df),
// the integral in closed form where tau is constant and c linear, else by
// Gauss-Legendre over parts of optical depth <= PIECES_DEPTH_STEP (none where
// the colour is constant).  False once the segment's depth reached
// PIECES_DEPTH_CUT (the rest of it is dropped).
bool add_piece(inout vec4 acc, inout float trans, int e, float a, float b, float dt)
{
    if (!(dt > 0.0) || u_ps[e].w <= 0.0) return true;   // tau is 0 all along it
    vec4 va = tf_at(e, a), vb = tf_at(e, b);
    float mt = 0.0;
    int ng = 1;
    bool curved = false;                              // c, tau linear in log10 of the field
#if LOG_SCALE
    mt = u_pm[e].w;
    curved = u_pm[e] != vec4(0.0);
    float ratio = curved ? b / a : 1.0;
    if (curved) ng = clamp(int(ceil(abs(log2(ratio)))), 1, PIECES_MAX_GEOMETRIC);
#endif
    for (int i = 0; i < ng; i++) {
        float a_i = a, b_i = b, dt_i = dt;
        vec4 v0 = va, v1 = vb;
#if LOG_SCALE
        if (ng > 1) {
            // field values geometrically spaced: a factor <= 2 per sub-piece
            if (i > 0) a_i = a * pow(ratio, float(i) / float(ng));
            if (i + 1 < ng) b_i = a * pow(ratio, float(i + 1) / float(ng));
            dt_i = dt * (b_i - a_i) / (b - a);
            v0 = tf_at(e, a_i);
            v1 = tf_at(e, b_i);
        }
#endif
        float r = mt != 0.0 ? (b_i - a_i) / a_i : 0.0;
        float d = depth_to(1.0, v0.w, v1.w, r, mt, dt_i);
        float om = one_minus_exp(d);
        vec3 col = v1.rgb * om;
        vec3 dc = v1.rgb - v0.rgb;
        if (dc != vec3(0.0)) {
            if (!curved && u_pm[e].w == 0.0) {
                col -= dc * mean_one_minus_exp(d, om);    // tau constant, c linear
            }
#if PIECES_QUADRATURE
            else {
                // up to fe, where the depth reaches the cut; past it
                // 1 - exp(-D) is 1 (to exp(-PIECES_DEPTH_CUT)) and the
                // integral is c(1) - c(fe)
                float fe = 1.0, tmax = max(v0.w, v1.w);
                if (acc.a + d > PIECES_DEPTH_CUT) {
                    float target = PIECES_DEPTH_CUT - acc.a;
#if LOG_SCALE
                    float lo = 0.0, hi = 1.0;
                    for (int k = 0; k < PIECES_BISECTION; k++) {
                        float mid = 0.5 * (lo + hi);
                        if (depth_to(mid, v0.w, v1.w, r, mt, dt_i) < target) lo = mid; else hi = mid;
                    }
                    fe = hi;
#else
                    // D(f) = dt (ta f + (tb - ta) f^2 / 2): its root, stably
                    float k = target / dt_i;
                    fe = clamp(2.0 * k / (v0.w + sqrt(max(v0.w * v0.w + 2.0 * (v1.w - v0.w) * k,
                                                              0.0))), 0.0, 1.0);
#endif
#if LOG_SCALE
                    vec4 vf = tf_at(e, a_i + (b_i - a_i) * fe);
                    col -= v1.rgb - vf.rgb;
                    tmax = max(v0.w, vf.w);
#else
                    col -= dc * (1.0 - fe);         // the colour is linear in f
                    tmax = max(v0.w, v0.w + (v1.w - v0.w) * fe);
#endif
                }
                // tau is monotone on the piece: tmax is its largest on [0, fe]
                // (a curved colour: its slope halves over a sub-piece, two parts at least)
                int n = int(clamp(ceil(tmax * dt_i * fe / PIECES_DEPTH_STEP),
                                  curved ? 2.0 : 1.0, float(PIECES_MAX_SPLIT)));
                float h = fe / float(n);
                vec3 sum = vec3(0.0);
                for (int j = 0; j < n; j++) {
                    for (int g = 0; g < 3; g++) {
                        float f = h * (float(j) + GL_X[g]);
                        vec3 slope = dc;
#if LOG_SCALE
                        // dc/df = m dlog10(x)/df, x = a_i + (b_i - a_i) f
                        if (curved)
                            slope = u_pm[e].rgb * ((b_i - a_i) * 0.43429448190325182
                                                   / (a_i + (b_i - a_i) * f));
#endif
                        sum += GL_W[g] * slope
                               * one_minus_exp(depth_to(f, v0.w, v1.w, r, mt, dt_i));
                    }
                }
                col -= h * sum;
            }
#endif
        }
        acc.rgb += trans * col;
        trans *= 1.0 - om;
        acc.a += d;
        if (acc.a >= PIECES_DEPTH_CUT) return false;
    }
    return true;
}

vec4 segment(float s_front, float s_back, float len)
{
    vec4 acc = vec4(0.0);           // colour so far, optical depth so far
    float trans = 1.0;              // exp(-optical depth so far)
    float ds = s_back - s_front;
    // The interval of the entry value, between the cell's extremes.
    int e = tet.prange.x;
    while (e < tet.prange.y && u_ps[e].y <= s_front) e++;
    float a = s_front, f0 = 0.0;
    for (int q = 0; q <= SEGMENT_PIECES; q++) {
        // This piece ends at the next control point towards s_back, or there.
        float b = s_back;
        int next = -1;
        if (ds > 0.0 && u_ps[e].y < s_back) { b = u_ps[e].y; next = e + 1; }
        else if (ds < 0.0 && u_ps[e].x > s_back) { b = u_ps[e].x; next = e - 1; }
        float f1 = next < 0 ? 1.0 : clamp((b - s_front) / ds, f0, 1.0);
        if (!add_piece(acc, trans, e, a, b, len * (f1 - f0)) || next < 0) break;
        a = b;
        f0 = f1;
        e = next;
    }
    return vec4(acc.rgb, one_minus_exp(acc.a));
}
#else
vec4 segment(float s_front, float s_back, float len)
{
#if TABLE_CLIP
    // Only the part of the segment inside u_clip emits or absorbs: the field
    // is linear along it, so entry, exit and length shrink in proportion.
    float ds = s_back - s_front;
    vec2 f = ds != 0.0 ? (u_clip - s_front) / ds
                       : vec2(s_front >= u_clip.x ? -BIG : BIG, s_front <= u_clip.y ? BIG : -BIG);
    float f0 = clamp(min(f.x, f.y), 0.0, 1.0), f1 = clamp(max(f.x, f.y), 0.0, 1.0);
    if (!(f1 > f0)) discard;
    s_back = s_front + ds * f1;
    s_front += ds * f0;
    len *= f1 - f0;
#endif
#if LOG_LENGTH
    float z = log_positive(max(len, u_min_length)) * u_lmap.x + u_lmap.y;
#else
    float z = len * u_lmap.x + u_lmap.y;
#endif
    vec3 tc = vec3(table_s(s_front), table_s(s_back), clamp(z, 0.0, 1.0) * u_lmap.z + u_lmap.w);
    vec4 c = texture(u_table, tc);
#if LOG_LENGTH
    // Below the table's shortest length: the shortest entry carried down with
    // its mean extinction (it depends on the field values, not the length),
    // so the opacity 1 - (1 - a)^f is exact; the colour is scaled alike; the
    // linear limit f where a is tiny (length_axis.shorter_than_shortest).
    float fl = len / u_min_length;
    if (fl < 1.0) {
        if (c.a > POWER_ALPHA)
            fl = (1.0 - exp2(fl * log2(max(1.0 - c.a, SATURATED)))) / c.a;
        c *= fl;
    }
#endif
    return c;
}
#endif

void main()
{
    vec2 fc = gl_FragCoord.xy;
    // Cheapest rejection first: outside the projection's bounding box.
    if (any(lessThan(fc, tet.box.xy)) || any(greaterThan(fc, tet.box.zw))) discard;
    vec2 P = fc * u_pix.xy + u_pix.zw;
#if PERSPECTIVE
    float dlen = length(vec3(P, 1.0));
#else
    const float dlen = 1.0;
#endif

#if defined ALG_NULL
    o_color = vec4(1.0);
    // Never taken at run time; it keeps every input live, so that the linker
    // does not strip the vertex stage down to the projection.
    if (u_zero > 0.5) o_color = SUM_VARYINGS(tet);
#elif defined ALG_PAPER
    vec4 L = tet.lx * P.x + tet.ly * P.y + tet.lc;          // edges 01 02 03 12
    float L13 = dot(tet.l4, vec3(P, 1.0)), L23 = dot(tet.l5, vec3(P, 1.0));
    vec3 b0 = vec3(L23, L13, L.w) * tet.r0;                  // face 0: 1 2 3
    vec3 b1 = vec3(L23, L.z, L.y) * tet.r1;                  // face 1: 0 2 3
    vec3 b2 = vec3(L13, L.z, L.x) * tet.r2;                  // face 2: 0 1 3
    vec3 b3 = vec3(L.w, L.y, L.x) * tet.r3;                  // face 3: 0 1 2
    vec4 inside = vec4(all(greaterThanEqual(b0, vec3(0.0))), all(greaterThanEqual(b1, vec3(0.0))),
                       all(greaterThanEqual(b2, vec3(0.0))), all(greaterThanEqual(b3, vec3(0.0))));
    vec4 hit = inside * tet.facing;                           // +1 entry face, -1 exit face
    if (!(any(greaterThan(hit, vec4(0.0))) && any(lessThan(hit, vec4(0.0))))) discard;
    // Interpolate depth and scalar on each face; keep the entry and exit ones.
    vec4 z4 = vec4(dot(b0, tet.vz.yzw), dot(b1, tet.vz.xzw), dot(b2, tet.vz.xyw), dot(b3, tet.vz.xyz));
    vec4 s4 = vec4(dot(b0, tet.vs.yzw), dot(b1, tet.vs.xzw), dot(b2, tet.vs.xyw), dot(b3, tet.vs.xyz));
#if PERSPECTIVE
    vec4 w4 = vec4(dot(b0, tet.vw.yzw), dot(b1, tet.vw.xzw), dot(b2, tet.vw.xyw), dot(b3, tet.vw.xyz));
    z4 /= w4;
    s4 /= w4;
#endif
    // Select (not multiply: faces missing the pixel may hold inf or NaN).
    bvec4 bin = greaterThan(hit, vec4(0.0)), bout = lessThan(hit, vec4(0.0));
    vec4 zero = vec4(0.0), one = vec4(1.0);
    // Several faces can hold a pixel on a shared projected edge; they agree there.
    float nin = dot(mix(zero, one, bin), one), nout = dot(mix(zero, one, bout), one);
    float z_in = dot(mix(zero, z4, bin), one) / nin, z_out = dot(mix(zero, z4, bout), one) / nout;
    float s_in = dot(mix(zero, s4, bin), one) / nin, s_out = dot(mix(zero, s4, bout), one) / nout;
    float len = (z_out - z_in) * dlen;
    if (!(len > 0.0)) discard;
    o_color = segment(s_in, s_out, len);
#else
    // Each face bounds the ray parameter: t * (n.D) <= d - n.o.
#if PERSPECTIVE
    vec3 D = vec3(P, 1.0);
    vec4 num = tet.nd;
    vec4 den = tet.nx * P.x + tet.ny * P.y + tet.nz;
#else
    vec4 num = tet.nd - tet.nx * P.x - tet.ny * P.y;
    vec4 den = tet.nz;
#endif
    vec4 t = num / den;
    vec4 t_front = mix(vec4(-BIG), t, lessThan(den, vec4(0.0)));
    vec4 t_back = mix(vec4(BIG), t, greaterThan(den, vec4(0.0)));
    float t_in = max(max(t_front.x, t_front.y), max(t_front.z, t_front.w));
    float t_out = min(min(t_back.x, t_back.y), min(t_back.z, t_back.w));
    // A face parallel to the ray is a half-plane of the screen; a ray inside
    // the face belongs to one of its two cells only, by the sign of n.
    if (any(equal(den, vec4(0.0)))) {
        vec4 par = vec4(equal(den, vec4(0.0)));
        vec4 tie = vec4(greaterThan(tet.nx, vec4(0.0))) + vec4(equal(tet.nx, vec4(0.0)))
                   * (vec4(greaterThan(tet.ny, vec4(0.0)))
                      + vec4(equal(tet.ny, vec4(0.0))) * vec4(greaterThan(tet.nz, vec4(0.0))));
        vec4 out_ = vec4(lessThan(num, vec4(0.0))) + vec4(equal(num, vec4(0.0))) * (1.0 - tie);
        if (dot(par, out_) > 0.0) discard;
    }
#if PERSPECTIVE
    t_in = max(t_in, 0.0);   // the ray starts at the eye
#endif
    if (!(t_in < t_out)) discard;
#if PERSPECTIVE
    float gd = dot(tet.grad.xyz, D);
    float s_in = tet.grad.w + gd * t_in, s_out = tet.grad.w + gd * t_out;
#else
    float s0 = tet.grad.x * P.x + tet.grad.y * P.y + tet.grad.w;
    float s_in = s0 + tet.grad.z * t_in, s_out = s0 + tet.grad.z * t_out;
#endif
    o_color = segment(s_in, s_out, (t_out - t_in) * dlen);
#endif
}
#endif
