#version 430 core
// The coverage pass of multisampled --aa (render/renderer.py, RenderOptions.msaa): the mesh drawn again
// into a multisampled depth buffer alone, with a fragment stage that does nothing, so each sample holds
// the depth of the nearest mesh surface there (1.0 where none). The detail is not evaluated here: it was
// shaded once per pixel by surface.glsl; shaders/resolve.glsl combines the two.
#define VERTEX_TANGENT_FRAME 0
#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

void main() {
}

#endif
