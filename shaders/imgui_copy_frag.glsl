// An opaque user image (the 3D view) drawn 1:1 onto whole pixels, untinted:
// a texel copy.  The general imgui shader interpolates UV and colour and
// filters; on llvmpipe this costs ~2/3 of it over the view's ~360k pixels,
// and gives the same pixels (a pixel centre samples its texel's centre).
// texel = u_dir * (pixel - u_origin), per axis (u_dir = -1: a flipped axis).
uniform sampler2D u_tex;
uniform ivec2 u_origin;
uniform ivec2 u_dir;
out vec4 f_color;
void main() {
    f_color = texelFetch(u_tex, u_dir * (ivec2(gl_FragCoord.xy) - u_origin), 0);
}
