// Morph-target fetch, shared by skinned_vert.glsl and surface_vert.glsl (both
// include this file; render/shaders.py expands it).
// u_morph_deltas: for target t and vertex v, texel i = 2 (t V + v) holds the
// position delta and i + 1 the normal delta, at (i % MORPH_ROW, i / MORPH_ROW);
// u_morph_weights: weight t in component t % 4 of texel t / 4 of row
// gl_InstanceID.  u_morph_count 0: no targets, neither texture is read.
uniform int u_morph_count;
uniform int u_morph_vertices;
uniform sampler2D u_morph_deltas;
uniform sampler2D u_morph_weights;
const int MORPH_ROW = 4096;   // = render.skinned_morph.MORPH_ROW

vec4 morph_texel(int i) { return texelFetch(u_morph_deltas, ivec2(i % MORPH_ROW, i / MORPH_ROW), 0); }

// This instance's weight of target t.
float morph_weight(int t) { return texelFetch(u_morph_weights, ivec2(t / 4, gl_InstanceID), 0)[t % 4]; }
