// Skinned mesh vertex shader: linear blend skinning (default) or dual
// quaternion skinning (#define SKIN_DQ), from a joint texture.
//
// u_joints is RGBA32F, one row per instance (gl_InstanceID), per joint j:
//   LBS: texels 3j..3j+2 = the three top rows of the row-major 4x4 skinning
//        matrix world(j) @ [stretch(j) @] inverse_bind(j) (the 4th row is
//        0 0 0 1), so p' = (dot(r0, p), dot(r1, p), dot(r2, p));
//   DQ:  texels 5j..5j+4 = rigid part as a unit dual quaternion (real wxyz,
//        dual wxyz) and a 3x3 scale/stretch part P (rows, xyz): M = [R|t] P.
// Morph targets come first (glTF: morph, then skin): u_morph_deltas holds,
// for target t and vertex v, texel i = 2 (t V + v) (position delta) and i + 1
// (normal delta) at (i % MORPH_ROW, i / MORPH_ROW); u_morph_weights holds
// weight t in component t % 4 of texel t / 4 of row gl_InstanceID.  A mesh
// without targets has u_morph_count 0 and reads neither.  Reference:
// morphplayer.core.morph_targets.blend_positions.
// The numpy reference is morphplayer.core.skinning (LBS) and
// morphplayer.render.skinning_data.skin_vertices_dq (DQ); tests compare them
// with what this shader writes through transform feedback (v_world).
uniform sampler2D u_joints;
uniform mat4 u_view_proj;

in vec3 a_position;
in vec3 a_normal;
in vec2 a_uv;
in ivec4 a_joints;
in vec4 a_weights;
in float a_visibility;   // per instance: dissolve amount 0..1

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
flat out float v_visibility;

#include "morph_fetch.glsl"   // morph_texel(i), morph_weight(t)

// a_position / a_normal with the instance's morph weights applied.
void morphed(out vec3 p, out vec3 n) {
    p = a_position;
    n = a_normal;
    for (int t = 0; t < u_morph_count; ++t) {
        float w = morph_weight(t);
        if (w != 0.0) {   // most targets rest at 0: skip their fetches
            int i = 2 * (t * u_morph_vertices + gl_VertexID);
            p += w * morph_texel(i).xyz;
            n += w * morph_texel(i + 1).xyz;
        }
    }
}

#ifndef SKIN_DQ
#include "skin_lbs.glsl"

void main() {
    mat4 skin = a_weights.x * joint_matrix(a_joints.x)
              + a_weights.y * joint_matrix(a_joints.y)
              + a_weights.z * joint_matrix(a_joints.z)
              + a_weights.w * joint_matrix(a_joints.w);
    vec3 pos, nrm;
    morphed(pos, nrm);
    vec4 world = skin * vec4(pos, 1.0);
    v_world = world.xyz;
    v_normal = cofactor(mat3(skin)) * nrm;
    v_uv = a_uv;
    v_visibility = a_visibility;
    gl_Position = u_view_proj * world;
}
#else
vec4 texel(int j, int k) { return texelFetch(u_joints, ivec2(5 * j + k, gl_InstanceID), 0); }

mat3 scale_part(int j) {
    return transpose(mat3(texel(j, 2).xyz, texel(j, 3).xyz, texel(j, 4).xyz));
}

vec3 qrot(vec4 q, vec3 v) {   // q is w x y z
    vec3 t = 2.0 * cross(q.yzw, v);
    return v + q.x * t + cross(q.yzw, t);
}

vec4 qmul(vec4 a, vec4 b) {
    return vec4(a.x * b.x - dot(a.yzw, b.yzw),
                a.x * b.yzw + b.x * a.yzw + cross(a.yzw, b.yzw));
}

void main() {
    int js[4] = int[4](a_joints.x, a_joints.y, a_joints.z, a_joints.w);
    float ws[4] = float[4](a_weights.x, a_weights.y, a_weights.z, a_weights.w);
    vec4 r0 = texel(js[0], 0);
    vec4 real = vec4(0.0), dual = vec4(0.0);
    mat3 scale = mat3(0.0);
    for (int k = 0; k < 4; ++k) {
        vec4 r = texel(js[k], 0);
        vec4 d = texel(js[k], 1);
        // Antipodal quaternions are the same rotation: blend in r0's hemisphere.
        float w = dot(r, r0) < 0.0 ? -ws[k] : ws[k];
        real += w * r;
        dual += w * d;
        scale += ws[k] * scale_part(js[k]);
    }
    float n = length(real);
    real /= n;
    dual /= n;
    // Translation of a unit dual quaternion: 2 * dual * conj(real).
    vec3 t = 2.0 * qmul(dual, vec4(real.x, -real.yzw)).yzw;
    vec3 pos, nrm;
    morphed(pos, nrm);
    vec3 p = qrot(real, scale * pos) + t;
    v_world = p;
    mat3 s = scale;
    mat3 cof = mat3(cross(s[1], s[2]), cross(s[2], s[0]), cross(s[0], s[1]));
    v_normal = qrot(real, cof * nrm);
    v_uv = a_uv;
    v_visibility = a_visibility;
    gl_Position = u_view_proj * vec4(p, 1.0);
}
#endif
