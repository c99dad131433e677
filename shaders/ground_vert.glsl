// Sky and ground in one full-screen pass.  The far-plane point under each
// pixel is interpolated in homogeneous form (noperspective), which is exact:
// inv(view_proj) * (x, y, 1, 1) is linear in screen x, y; the divide by w
// happens per pixel.
//
// PLANE: the triangle lies on the ground plane itself.  A plane's NDC depth
// is affine in NDC x, y (z = u_plane . (x, y, 1)), so giving each vertex
// that depth puts the plane's true depth on every pixel, and the clipper
// cuts away what lies beyond the far plane (the far ground and all that is
// above the horizon, where the same affine depth exceeds 1): only ground
// pixels are shaded, and with no gl_FragDepth the depth test can run
// before the shader (see morphplayer/render/ground.py).
//
// SKY_CLIP (the sky after the ground): the same affine plane depth z decides
// which pixels are sky: those where the plane lies beyond the far plane or
// behind the eye (z > 1; the affine function goes on growing past the
// horizon).  The vertex depth 1 - u_sky_clip (z - 1) is below 1 exactly
// there, so the clipper keeps only the sky's pixels and the ground's are
// never rasterised again (the depth test rejected them one by one before);
// u_sky_clip keeps the depth above -1 on the screen.  The pass writes no
// depth (the cleared 1 stays; see morphplayer/render/ground.py).
uniform mat4 u_inv_view_proj;
#if defined(PLANE) || defined(SKY_CLIP)
uniform vec3 u_plane;
#endif
#ifdef SKY_CLIP
uniform float u_sky_clip;
#endif
noperspective out vec4 v_far;
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    v_far = u_inv_view_proj * vec4(p, 1.0, 1.0);
#ifdef PLANE
    gl_Position = vec4(p, dot(u_plane, vec3(p, 1.0)), 1.0);
#elif defined(SKY_CLIP)
    gl_Position = vec4(p, 1.0 - u_sky_clip * (dot(u_plane, vec3(p, 1.0)) - 1.0), 1.0);
#else
    gl_Position = vec4(p, 1.0, 1.0);
#endif
}
