// Linear blend skinning's joint fetch, shared by skinned_vert.glsl and
// surface_vert.glsl (both include this file; render/shaders.py expands it).
// Needs `uniform sampler2D u_joints`: RGBA32F, one row per instance
// (gl_InstanceID), texels 3j..3j+2 = the three top rows of joint j's
// row-major 4x4 skinning matrix (the 4th row is 0 0 0 1).
mat4 joint_matrix(int j) {
    int x = 3 * j;
    int y = gl_InstanceID;
    // Rows of the row-major matrix; GLSL's mat4() takes columns, so the rows
    // become columns here and the transpose gives back the matrix.
    return transpose(mat4(texelFetch(u_joints, ivec2(x, y), 0),
                          texelFetch(u_joints, ivec2(x + 1, y), 0),
                          texelFetch(u_joints, ivec2(x + 2, y), 0),
                          vec4(0.0, 0.0, 0.0, 1.0)));
}

// Cofactor of the upper 3x3: transforms normals correctly under the
// non-uniform scale a bone stretch introduces (same as the inverse
// transpose up to a positive factor, without a division).
mat3 cofactor(mat3 m) {
    return mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
}
