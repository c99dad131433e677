// The ground as a mesh on the plane y = u_center.y (see ground_frag.glsl,
// MESH, and morphplayer/render/ground.py, ground_mesh): rings around the
// camera target's ground point u_center, with the fog computed at each
// vertex.  The fog is a function of the distance r from u_center alone, so
// on rings it is exact at every vertex and linear in between: 0 on the
// inner disc (r < fog start) and 1 on the outer band (r > fog end), exact
// there, and within the band the error of a piecewise linear smoothstep
// over u_rings.w equal steps (under 1.2% of the fog's range for 8 steps,
// under 0.5/255 of the colour).  World positions are interpolated with
// perspective (the triangles lie on the plane), so no pixel intersects a
// ray with the plane, and the rasterised depth is the plane's.
uniform mat4 u_view_proj;
uniform vec3 u_center;
uniform float u_spacing;
uniform vec4 u_rings;             // fog start, fog end, outer radius, steps K
in vec3 a_ring;                   // ring index k (0: centre, 1..K+1: the fog band, K+2: outer), cos, sin of the angle
out vec2 v_p;                     // world xz / u_spacing
out float v_fog;
void main() {
    float k = a_ring.x;
    float r = k < 0.5 ? 0.0 : (k > u_rings.w + 1.5 ? u_rings.z
                               : mix(u_rings.x, u_rings.y, (k - 1.0) / u_rings.w));
    vec2 xz = u_center.xz + r * a_ring.yz;
    v_fog = smoothstep(u_rings.x, u_rings.y, r);
    v_p = xz / u_spacing;
    gl_Position = u_view_proj * vec4(xz.x, u_center.y, xz.y, 1.0);
}
