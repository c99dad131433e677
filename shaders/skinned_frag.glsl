// Skinned mesh fragment shader: dither dissolve, then key + head + sky light.
//
// Dissolve (the meta-mesh morph): an 8x8 ordered-dither threshold t per
// pixel; a mesh keeps the pixels with t < visibility, a complemented mesh
// (u_complement) those with 1 - t < visibility.  With visibilities 1 - w
// and w the two sets are complementary, so every pixel where the meshes
// overlap shows exactly one of them, in any draw order (no sorting).
// Compiled with DISSOLVE defined for meshes being dissolved; without it
// for solid ones.
uniform vec4 u_base_color;        // linear RGBA
uniform sampler2D u_base_texture; // sRGB-encoded RGBA8
uniform bool u_has_texture;
uniform bool u_complement;
uniform bool u_flat;              // no normals in the file: facet normals (glTF asks for flat shading)
uniform vec3 u_eye;
uniform vec3 u_key_dir;           // unit, towards the key light
uniform vec3 u_key_color;
uniform vec3 u_head_color;        // headlight: from the eye
uniform vec3 u_sky_color;
uniform vec3 u_ground_color;

in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
flat in float v_visibility;
#ifdef SURFACE
// The surface meta-mesh (surface_vert.glsl): the other side's albedo at the
// partner point, mixed in by v_other_mix (w for A's triangles, 1 - w for B's).
in vec3 v_other_color;
flat in float v_other_mix;
#endif

out vec4 f_color;

// 8x8 Bayer matrix by bit interleaving: a permutation of 0..63 whose
// neighbouring thresholds are far apart, so partial dissolves look even.
float bayer8(ivec2 p) {
    int x = p.x & 7;
    int xy = x ^ (p.y & 7);
    int v = ((xy & 1) << 5) | ((x & 1) << 4) | ((xy & 2) << 2)
          | ((x & 2) << 1) | ((xy & 4) >> 1) | ((x & 4) >> 2);
    return (float(v) + 0.5) / 64.0;
}

void main() {
#ifdef DISSOLVE
    // Only compiled in when needed: a shader that may discard costs llvmpipe
    // its early depth test, about a third of the mesh cost.
    float t = bayer8(ivec2(gl_FragCoord.xy));
    if (u_complement) t = 1.0 - t;
    if (t >= v_visibility) discard;
#endif

    vec3 albedo = u_base_color.rgb;
    if (u_has_texture) albedo *= pow(texture(u_base_texture, v_uv).rgb, vec3(2.2));
#ifdef SURFACE
    albedo = mix(albedo, v_other_color, v_other_mix);
#endif
    vec3 n;
    if (u_flat) {
        n = normalize(cross(dFdx(v_world), dFdy(v_world)));
    } else {
        n = normalize(v_normal);
        if (!gl_FrontFacing) n = -n;     // open or inside-out meshes still shade
    }
    vec3 v = normalize(u_eye - v_world);
    float key = max(dot(n, u_key_dir), 0.0);
    float head = max(dot(n, v), 0.0);
    vec3 hemi = mix(u_ground_color, u_sky_color, 0.5 + 0.5 * n.y);
    vec3 h = normalize(u_key_dir + v);
    float spec = pow(max(dot(n, h), 0.0), 40.0) * key;
    float rim = pow(1.0 - head, 4.0);
    vec3 c = albedo * (hemi + key * u_key_color + head * u_head_color)
           + 0.12 * spec * u_key_color + 0.18 * rim * u_sky_color;
    c = c / (1.0 + 0.25 * c);        // soft shoulder instead of a hard clip
    f_color = vec4(pow(c, vec3(1.0 / 2.2)), 1.0);
}
