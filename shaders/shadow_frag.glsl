in vec2 v_uv;
flat in float v_strength;
out vec4 f_shadow;
void main() {
    float r2 = dot(v_uv, v_uv);
    float a = 1.0 - min(r2, 1.0);
    f_shadow = vec4(v_strength * a * a, 0.0, 0.0, 1.0);
}
