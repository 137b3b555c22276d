#version 430 core
// The outline marks of --aa's resolve (render/outline.py, render/renderer.py): a screen-space quad around
// each outline edge of the view (boundary and UV-seam edges, silhouettes), drawn into a depth buffer
// cleared to 0. The resolve, drawn over it with a depth test, runs only where a quad lies: on llvmpipe a
// depth test that fails for a whole block of fragments skips the program there.

#if defined(VERTEX_SHADER)

layout(location = 0) in vec2 in_ndc;

void main() {
    gl_Position = vec4(in_ndc, 0.999, 1.0);
}

#elif defined(FRAGMENT_SHADER)

void main() {
}

#endif
