#version 430 core
// The coverage passes of multisampled --aa (render/renderer.py, RenderOptions.msaa): the mesh drawn
// again with a fragment stage that only writes its UV at the pixel centre (interpolated there, once per
// pixel and triangle; extrapolated where the triangle does not reach the centre), into a multisampled
// UV + depth target, whose samples so hold the depth there and the UV their triangle gives the pixel
// centre, and into a per-pixel one. The detail is not evaluated here: surface.glsl shaded it once per
// pixel; shaders/resolve.glsl combines them.
#define VERTEX_TANGENT_FRAME 0
#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

layout(location = 0) out vec4 o_uv;  // (u, v, 1, 1); cleared to 0 where no surface is

void main() {
    o_uv = vec4(v_uv, 1.0, 1.0);
}

#endif
