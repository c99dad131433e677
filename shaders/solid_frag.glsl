uniform vec3 u_eye;
uniform vec3 u_key_dir;
in vec3 v_world;
in vec3 v_normal;
in vec4 v_color;
out vec4 f_color;
void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 v = normalize(u_eye - v_world);
    float light = 0.35 + 0.45 * max(dot(n, u_key_dir), 0.0) + 0.35 * max(dot(n, v), 0.0);
    vec3 c = v_color.rgb * light;
    f_color = vec4(pow(c, vec3(1.0 / 2.2)), 1.0);   // alpha 1: FXAA treats it (fxaa_frag)
}
