// Instanced solid shapes (skeleton bones and joints): a model matrix and a
// colour per instance.
uniform mat4 u_view_proj;
in vec3 a_position;
in vec3 a_normal;
in mat4 a_model;       // per instance, column-major (the renderer transposes)
in vec4 a_color;       // per instance, linear RGBA
out vec3 v_world;
out vec3 v_normal;
out vec4 v_color;
void main() {
    vec4 w = a_model * vec4(a_position, 1.0);
    mat3 m = mat3(a_model);
    v_world = w.xyz;
    v_normal = mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1])) * a_normal;
    v_color = a_color;
    gl_Position = u_view_proj * w;
}
