// Blob shadows: one soft disc per point (joints and bone midpoints), drawn
// top-down into a small shadow texture with MAX blending.
uniform vec4 u_rect;     // x0, z0, 1/width, 1/depth: world xz -> 0..1
in vec2 a_corner;        // -1..1 quad corner
in vec4 a_blob;          // per instance: x, z, radius, strength
out vec2 v_uv;
flat out float v_strength;
void main() {
    vec2 xz = a_blob.xy + a_corner * a_blob.z;
    vec2 st = (xz - u_rect.xy) * u_rect.zw;
    v_uv = a_corner;
    v_strength = a_blob.w;
    gl_Position = vec4(st * 2.0 - 1.0, 0.0, 1.0);
}
