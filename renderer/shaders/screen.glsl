// Full-screen passes of the renderer (no tetrahedra): one triangle covering the
// viewport, and a fragment stage chosen by a define.
//   MARK_PASS    early ray termination: depth 0 where the accumulated opacity
//                has reached u_opaque (renderer/termination.py)
//   TABLE_PROBE  N_PROBES texels of a pre-integration table sampled at
//                u_coords, one per pixel of a 1-row framebuffer (renderer/table_probe.py)

#if defined VERTEX_SHADER
void main()
{
    vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
#endif

#if defined FRAGMENT_SHADER && defined MARK_PASS
uniform sampler2D u_color;
uniform float u_opaque;
void main()
{
    if (texelFetch(u_color, ivec2(gl_FragCoord.xy), 0).a < u_opaque)
        discard;
    gl_FragDepth = 0.0;
}
#endif

#if defined FRAGMENT_SHADER && defined TABLE_PROBE
uniform sampler3D u_table;
uniform vec3 u_coords[N_PROBES];
out vec4 colour;
void main()
{
    colour = texture(u_table, u_coords[int(gl_FragCoord.x)]);
}
#endif
