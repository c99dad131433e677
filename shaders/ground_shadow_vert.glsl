// The blob shadows laid over the drawn ground: a quad on the ground plane
// covering only the blobs' footprint (world xz), so the shadow texture is
// read for those pixels alone instead of every pixel of the view (llvmpipe
// runs a branch's both sides, so a lookup guarded by an if still costs the
// whole view: ~2.5 ms of CPU at 640x560).
uniform mat4 u_view_proj;
uniform vec4 u_quad;              // x0, z0, x1, z1 of the footprint
uniform float u_height;           // the ground plane's y
out vec3 v_world;
void main() {
    vec2 xz = vec2((gl_VertexID & 1) == 1 ? u_quad.z : u_quad.x, gl_VertexID >= 2 ? u_quad.w : u_quad.y);
    v_world = vec3(xz.x, u_height, xz.y);
    gl_Position = u_view_proj * vec4(v_world, 1.0);
}
