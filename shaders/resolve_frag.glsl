// MSAA resolve: the mean of the samples (what glBlitFramebuffer does, but
// ~3x faster than llvmpipe's blit path).
uniform sampler2DMS u_image;
uniform int u_samples;
out vec4 f_color;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 acc = vec4(0.0);
    for (int i = 0; i < u_samples; ++i) acc += texelFetch(u_image, p, i);
    f_color = acc / float(u_samples);
}
