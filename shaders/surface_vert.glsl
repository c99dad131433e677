// Surface meta-mesh vertex shader (the surface morph, morphplayer.core.meta_mesh).
//
// Each vertex has two rest positions, normals and 4-influence skins: side A
// (a_position, a_normal, a_joints, a_weights) on A's mesh joints and side B
// (a_position_b, ...) on B's.  u_joints is RGBA32F, one row per instance,
// linear-blend layout (as skinned_vert.glsl): 3 texels per joint, A's joints
// first, then B's (a_joints_b already carries B's offset).  With the morph
// weight w (per instance):
//   world  = mix(LBS_A(a_position), LBS_B(a_position_b), w)
//   normal = mix(unit(cof_A a_normal), unit(cof_B a_normal_b), w)
// so w = 0 is A's own skinning, w = 1 B's.  The numpy twin is
// morphplayer.core.meta_mesh.skin_meta_mesh; a transform-feedback test
// compares them.  A's triangles (a_side 0) fade out with visibility 1 - w and
// take the partner colour by w; B's (a_side 1) fade in with w and take their
// partner's colour by 1 - w (skinned_frag.glsl, SURFACE).
// Morph targets (morphplayer.core.meta_morph) come before skinning, as in
// skinned_vert.glsl and with its texture layout: targets t < u_morph_split
// (A's) move side A (a_position, a_normal), the others (B's) side B, each
// by its weight in row gl_InstanceID of u_morph_weights.
uniform sampler2D u_joints;
uniform mat4 u_view_proj;

in vec3 a_position;
in vec3 a_position_b;
in vec3 a_normal;
in vec3 a_normal_b;
in ivec4 a_joints;
in ivec4 a_joints_b;
in vec4 a_weights;
in vec4 a_weights_b;
in vec2 a_uv;
in vec3 a_other_color;
in float a_side;
in float a_w;            // per instance: morph weight 0..1

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
flat out float v_visibility;
out vec3 v_other_color;
flat out float v_other_mix;

#include "morph_fetch.glsl"   // morph_texel(i), morph_weight(t)
uniform int u_morph_split;

// Both sides' rest positions and normals with the instance's morph weights.
void morphed(out vec3 pa, out vec3 na, out vec3 pb, out vec3 nb) {
    pa = a_position; na = a_normal; pb = a_position_b; nb = a_normal_b;
    for (int t = 0; t < u_morph_count; ++t) {
        float w = morph_weight(t);
        if (w != 0.0) {   // most targets rest at 0: skip their fetches
            int i = 2 * (t * u_morph_vertices + gl_VertexID);
            vec3 dp = w * morph_texel(i).xyz, dn = w * morph_texel(i + 1).xyz;
            if (t < u_morph_split) { pa += dp; na += dn; } else { pb += dp; nb += dn; }
        }
    }
}

#include "skin_lbs.glsl"   // joint_matrix(j), cofactor(m)

mat4 blend(ivec4 j, vec4 w) {
    return w.x * joint_matrix(j.x) + w.y * joint_matrix(j.y)
         + w.z * joint_matrix(j.z) + w.w * joint_matrix(j.w);
}

void main() {
    mat4 sa = blend(a_joints, a_weights);
    mat4 sb = blend(a_joints_b, a_weights_b);
    vec3 ra, rna, rb, rnb;
    morphed(ra, rna, rb, rnb);
    vec3 pa = (sa * vec4(ra, 1.0)).xyz;
    vec3 pb = (sb * vec4(rb, 1.0)).xyz;
    vec3 na = normalize(cofactor(mat3(sa)) * rna);
    vec3 nb = normalize(cofactor(mat3(sb)) * rnb);
    // (1 - w) * pa + w * pb; the ends take one side alone, so a degenerate
    // partner (a zero normal, NaN once normalised) cannot reach them.
    vec3 world = a_w <= 0.0 ? pa : (a_w >= 1.0 ? pb : (1.0 - a_w) * pa + a_w * pb);
    v_world = world;
    v_normal = a_w <= 0.0 ? na : (a_w >= 1.0 ? nb : (1.0 - a_w) * na + a_w * nb);
    v_uv = a_uv;
    bool own_a = a_side < 0.5;
    v_visibility = own_a ? 1.0 - a_w : a_w;
    v_other_color = a_other_color;
    v_other_mix = own_a ? a_w : 1.0 - a_w;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
