// Sky gradient above the horizon; below it the ground plane y = u_center.y:
// an anti-aliased grid (minor and major lines) fading into the horizon
// colour with distance.  The blob shadows are a second, small pass over
// this one (ground_shadow_*.glsl).  Ground pixels
// write their true depth, so figures are hidden where they dip below it.
// Alpha 0 marks sky and ground (already antialiased: the grid through
// fwidth) so FXAA skips them; figures write alpha 1.
//
// Variants (morphplayer/render/ground.py): none, the one pass above;
// GROUND_ONLY, the ground over the plane triangle (PLANE in ground_vert.glsl)
// whose rasterised depth is the plane's, so no gl_FragDepth; SKY_ONLY, the
// sky where the ground left the cleared depth.  Each pixel then runs one
// side of the branch and none writes gl_FragDepth (cheaper on llvmpipe).
uniform vec2 u_depth;             // -A and B / far of the projection (see below)
uniform vec3 u_eye;
uniform vec3 u_center;            // ground point under the camera target
uniform float u_spacing;          // minor grid spacing, world units
uniform vec3 u_color;             // sRGB
uniform vec3 u_line_color;
uniform vec3 u_horizon;
uniform vec3 u_zenith;
uniform vec2 u_fog;               // fog start, end (distance from u_center)
uniform bool u_show_ground;
#ifdef MESH
in vec2 v_p;                      // world xz / u_spacing (ground_mesh_vert.glsl)
in float v_fog;
#else
noperspective in vec4 v_far;
#endif
out vec4 f_color;

// w: fwidth(p), taken once for both grids (derivatives are not shared by
// the compiler, and llvmpipe pays for each).
// inv_w: 1 / max(w, 1e-6) (a product per pixel instead of a division).
float grid(vec2 p, vec2 w, vec2 inv_w) {
    vec2 g = abs(fract(p - 0.5) - 0.5) * inv_w;
    // Lines thinner than a pixel fade out instead of shimmering.
    return (1.0 - min(min(g.x, g.y), 1.0)) * clamp(1.5 - 1.5 * max(w.x, w.y), 0.0, 1.0);
}

#ifdef MESH
// The ground mesh: the grid as below, the fog from the vertices.
void main() {
    vec2 p = v_p;
    vec2 w = fwidth(p);
    vec2 inv_w = 1.0 / max(w, 1e-6);
    float line = max(0.45 * grid(p, w, inv_w), 0.9 * grid(0.2 * p, 0.2 * w, 5.0 * inv_w));
    f_color = vec4(mix(mix(u_color, u_line_color, line), u_horizon, v_fog), 0.0);
}
#elif defined(FAR_BAND)
// The ground beyond the fog's end: the horizon colour (what the grid's
// colour mixed with it at fog 1 is).
void main() {
    f_color = vec4(u_horizon, 0.0);
}
#else
void main() {
    vec3 ray = v_far.xyz / v_far.w - u_eye;
    vec3 dir = normalize(ray);
    float t = (u_center.y - u_eye.y) / ray.y;
#ifdef SKY_ONLY
    f_color = vec4(mix(u_horizon, u_zenith, sqrt(max(dir.y, 0.0))), 0.0);
#else
#ifndef GROUND_ONLY
    vec3 sky = mix(u_horizon, u_zenith, sqrt(max(dir.y, 0.0)));
    if (!u_show_ground || ray.y >= 0.0 || t > 1.0) {
        f_color = vec4(sky, 0.0);
        gl_FragDepth = 1.0;
        return;
    }
#endif
    vec3 hit = u_eye + t * ray;
    vec2 p = hit.xz / u_spacing;
    vec2 w = fwidth(p);
    vec2 inv_w = 1.0 / max(w, 1e-6);
    float line = max(0.45 * grid(p, w, inv_w), 0.9 * grid(0.2 * p, 0.2 * w, 5.0 * inv_w));
    vec3 c = mix(u_color, u_line_color, line);
    float d = length(hit.xz - u_center.xz);
    c = mix(c, u_horizon, smoothstep(u_fog.x, u_fog.y, d));
    f_color = vec4(c, 0.0);
#ifndef GROUND_ONLY
    // hit lies at view depth t * far (ray ends on the far plane), so its NDC
    // depth is -A + B / (t far) for a projection row (A, B): one division
    // instead of a matrix product per pixel.
    gl_FragDepth = clamp(0.5 * (u_depth.x + u_depth.y / t) + 0.5, 0.0, 1.0);
#endif
#endif
}
#endif
