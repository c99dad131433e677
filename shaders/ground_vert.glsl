// Sky and ground in one full-screen pass.  The far-plane point under each
// pixel is interpolated in homogeneous form (noperspective), which is exact:
// inv(view_proj) * (x, y, 1, 1) is linear in screen x, y; the divide by w
// happens per pixel.
uniform mat4 u_inv_view_proj;
noperspective out vec4 v_far;
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    v_far = u_inv_view_proj * vec4(p, 1.0, 1.0);
    gl_Position = vec4(p, 1.0, 1.0);
}
