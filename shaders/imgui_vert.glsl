// Dear ImGui draw data: 2D positions in pixels, top-left origin (u_proj maps
// them to clip space), per-vertex colour and atlas UV.
uniform mat4 u_proj;
in vec2 in_pos;
in vec2 in_uv;
in vec4 in_col;
out vec2 v_uv;
out vec4 v_col;
void main() {
    v_uv = in_uv;
    v_col = in_col;
    gl_Position = u_proj * vec4(in_pos, 0.0, 1.0);
}
