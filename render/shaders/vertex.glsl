// The vertex stage every mesh program shares (surface.glsl, relief.glsl, geometry.glsl): the mesh's
// attributes passed through to the fragment stage unchanged, and the position projected. Included once in
// each stage: under VERTEX_SHADER it declares the attributes and main(); under FRAGMENT_SHADER the matching
// inputs. Which attributes a program has is set by the including file before the include:
//   VERTEX_TANGENT_FRAME  in_tangent (xyz unit dP/du, w handedness) and in_uv_scale (world length of one
//                         texture unit along u, v; render/mesh.py)
//   VERTEX_CURVATURE      in_curvature (normal curvature along T, B, 1 / world length)
//   VERTEX_BASE           in_base (the point before displacement: the geometry baseline)
#ifndef VERTEX_TANGENT_FRAME
#define VERTEX_TANGENT_FRAME 1
#endif
#ifndef VERTEX_CURVATURE
#define VERTEX_CURVATURE 0
#endif
#ifndef VERTEX_BASE
#define VERTEX_BASE 0
#endif

#if defined(VERTEX_SHADER)
#define VARYING out
#else
#define VARYING in
#endif

VARYING vec3 v_position;
#if VERTEX_BASE
VARYING vec3 v_base;
#endif
VARYING vec3 v_normal;
VARYING vec2 v_uv;
#if VERTEX_TANGENT_FRAME
VARYING vec4 v_tangent;
VARYING vec2 v_uv_scale;
#endif
#if VERTEX_CURVATURE
VARYING vec2 v_curvature;
#endif
#undef VARYING

#if defined(VERTEX_SHADER)

uniform mat4 u_view_projection;   // the camera's (the light's in the geometry baseline's depth pass)
in vec3 in_position;              // world; the mesh is drawn at h_top (the displaced point: geometry)
#if VERTEX_BASE
in vec3 in_base;
#endif
in vec3 in_normal;
in vec2 in_uv;
#if VERTEX_TANGENT_FRAME
in vec4 in_tangent;
in vec2 in_uv_scale;
#endif
#if VERTEX_CURVATURE
in vec2 in_curvature;
#endif

void main() {
    v_position = in_position;
#if VERTEX_BASE
    v_base = in_base;
#endif
    v_normal = in_normal;
    v_uv = in_uv;
#if VERTEX_TANGENT_FRAME
    v_tangent = in_tangent;
    v_uv_scale = in_uv_scale;
#endif
#if VERTEX_CURVATURE
    v_curvature = in_curvature;
#endif
    gl_Position = u_view_projection * vec4(in_position, 1.0);
}

#endif
