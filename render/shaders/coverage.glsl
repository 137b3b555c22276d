#version 430 core
// The coverage passes of multisampled --aa (render/renderer.py, RenderOptions.msaa): the mesh drawn
// again with a fragment stage that only writes the UV at each sample (gl_SampleID makes it run per
// sample; in a one-sample framebuffer that is the pixel centre), into a multisampled UV + depth target
// and a per-pixel one. The detail is not evaluated here: surface.glsl shaded it once per pixel;
// shaders/resolve.glsl combines them.
#define VERTEX_TANGENT_FRAME 0
#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

layout(location = 0) out vec4 o_uv;  // (u, v, 1, 1); cleared to 0 where no surface is

void main() {
    o_uv = vec4(interpolateAtSample(v_uv, gl_SampleID), 1.0, 1.0);
}

#endif
