// Shadow over the ground already drawn (ground_frag.glsl), with blending
// (ONE, ONE_MINUS_SRC_ALPHA) on colour and the destination's alpha kept.
// The ground pass wrote q = mix(c, horizon, f) for the grid colour c and
// fog f; the shadowed colour mix(c (1 - a), horizon, f) with a = 0.6 s is
// q (1 - a) + a f horizon: the destination times (1 - alpha) plus this
// colour, exact up to the framebuffer's 8-bit rounding of q.
uniform sampler2D u_shadow;       // R8: shadow amount 0..1, top-down
uniform vec4 u_shadow_rect;       // x0, z0, 1/width, 1/depth of the shadow texture
uniform vec3 u_center;            // ground point under the camera target
uniform vec3 u_horizon;
uniform vec2 u_fog;               // fog start, end (distance from u_center)
in vec3 v_world;
out vec4 f_color;
void main() {
    vec2 st = (v_world.xz - u_shadow_rect.xy) * u_shadow_rect.zw;
    float a = 0.6 * texture(u_shadow, st).r;
    float f = smoothstep(u_fog.x, u_fog.y, length(v_world.xz - u_center.xz));
    f_color = vec4(a * f * u_horizon, a);
}
