// FXAA (after Timothy Lottes' FXAA 3.11 "console" variant): find the local
// edge direction from luma and blend along it.  The antialiasing for
// software rasterisers, where MSAA costs as much as 4x supersampling.
//
// The contrast test reads the centre and its 4 direct neighbours with
// texelFetch (cheap on llvmpipe) and leaves flat pixels before any filtered
// fetch; only edge pixels pay for the 4 bilinear taps.  Pixels whose
// neighbourhood is all sky/ground (alpha 0: the grid is antialiased in its
// own shader) are left alone too: the grid's lines would otherwise send
// nearly every pixel block down the expensive path (18 ms instead of 4 at
// 1280x720 on llvmpipe).
uniform sampler2D u_image;
uniform vec2 u_texel;             // 1 / size
out vec4 f_color;

const vec3 LUMA = vec3(0.299, 0.587, 0.114);
const float REDUCE_MIN = 1.0 / 128.0;
const float REDUCE_MUL = 1.0 / 8.0;
const float SPAN_MAX = 8.0;
const float EDGE_MIN = 1.0 / 24.0;   // below this contrast a pixel is left alone

void main() {
    ivec2 ip = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(u_image, 0) - 1;
    vec4 m4 = texelFetch(u_image, ip, 0);
    vec4 n4 = texelFetch(u_image, min(ip + ivec2(0, 1), last), 0);
    vec4 s4 = texelFetch(u_image, max(ip - ivec2(0, 1), ivec2(0)), 0);
    vec4 e4 = texelFetch(u_image, min(ip + ivec2(1, 0), last), 0);
    vec4 w4 = texelFetch(u_image, max(ip - ivec2(1, 0), ivec2(0)), 0);
    vec3 m = m4.rgb;
    float figure = max(m4.a, max(max(n4.a, s4.a), max(e4.a, w4.a)));
    float lm = dot(m, LUMA), ln = dot(n4.rgb, LUMA), ls = dot(s4.rgb, LUMA);
    float le = dot(e4.rgb, LUMA), lw = dot(w4.rgb, LUMA);
    float lo = min(lm, min(min(ln, ls), min(le, lw)));
    float hi = max(lm, max(max(ln, ls), max(le, lw)));
    if (figure == 0.0 || hi - lo < max(EDGE_MIN, hi * 0.125)) {
        f_color = vec4(m, 1.0);
        return;
    }
    vec2 uv = gl_FragCoord.xy * u_texel;
    float lnw = dot(texture(u_image, uv + vec2(-0.5, -0.5) * u_texel).rgb, LUMA);
    float lne = dot(texture(u_image, uv + vec2(0.5, -0.5) * u_texel).rgb, LUMA);
    float lsw = dot(texture(u_image, uv + vec2(-0.5, 0.5) * u_texel).rgb, LUMA);
    float lse = dot(texture(u_image, uv + vec2(0.5, 0.5) * u_texel).rgb, LUMA);
    lo = min(lo, min(min(lnw, lne), min(lsw, lse)));
    hi = max(hi, max(max(lnw, lne), max(lsw, lse)));
    vec2 dir = vec2(-((lnw + lne) - (lsw + lse)), (lnw + lsw) - (lne + lse));
    float reduce = max((lnw + lne + lsw + lse) * 0.25 * REDUCE_MUL, REDUCE_MIN);
    float rcp_min = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * rcp_min, vec2(-SPAN_MAX), vec2(SPAN_MAX)) * u_texel;
    vec3 a = 0.5 * (texture(u_image, uv + dir * (1.0 / 3.0 - 0.5)).rgb
                  + texture(u_image, uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = 0.5 * a + 0.25 * (texture(u_image, uv - 0.5 * dir).rgb + texture(u_image, uv + 0.5 * dir).rgb);
    float lb = dot(b, LUMA);
    f_color = vec4((lb < lo || lb > hi) ? a : b, 1.0);
}
