#version 430 core
// The surface program: one file, stages split by VERTEX_SHADER / FRAGMENT_SHADER (injected by
// render/program.py). The mesh is drawn at h_top; the fragment stage finds the visible point of the
// detail along the view ray in texture space (detail.glsl) or shades the base surface.
#include "config.glsl"

#define VERTEX_CURVATURE 1
#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

#include "shading.glsl"

uniform vec3 u_eye;             // world camera position
uniform vec3 u_base_diffuse;    // base material (paths.json base_material, else the mesh's)
uniform vec3 u_base_specular;
uniform float u_base_shininess;

layout(location = 0) out vec4 o_color;     // linear RGB, alpha 1
#if VARIANT_AOV
layout(location = 1) out vec4 o_hit;       // (hit height h [texture units], eye distance [world], feature id, 1)
layout(location = 2) out vec4 o_normal;    // world-space shading normal, 0
layout(location = 3) out vec4 o_tnormal;   // texture-space (u, v, h) facet normal, 0
#endif

Material base_material() {
    return Material(u_base_diffuse, u_base_specular, u_base_shininess);
}

#if HAS_DETAIL
#include "detail.glsl"
#endif

void main() {
    // the pixel footprint in texture space first, in uniform control flow (for VARIANT_AA)
    vec4 duv = vec4(dFdx(v_uv), dFdy(v_uv));
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;   // two-sided: open meshes show their inside
    vec3 t = normalize(v_tangent.xyz - n * dot(n, v_tangent.xyz));
    // B = dP/dv whichever side is seen (the UV mapping does not change); from the back the height axis
    // is the flipped normal, the frame turns left-handed and the curvature changes sign
    vec3 b = cross(normalize(v_normal), t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    vec2 curvature = gl_FrontFacing ? v_curvature : -v_curvature;
    vec3 view = normalize(u_eye - v_position);
    vec3 l = normalize(u_light_dir);
#if HAS_DETAIL
    DetailHit hit = detail_shade(v_uv, v_position, t, b, n, view, l, v_uv_scale, curvature, duv);
    if (hit.discard_fragment) discard;
    o_color = vec4(hit.color, 1.0);
#if VARIANT_AOV
    o_hit = vec4(hit.height, distance(u_eye, hit.world), float(hit.feature), 1.0);
    o_normal = vec4(hit.world_normal, 0.0);
    o_tnormal = vec4(hit.texture_normal, 0.0);
#endif
#else
    float lit = dot(n, l) > 0.0 ? 1.0 : 0.0;
    o_color = vec4(blinn_phong(base_material(), n, l, view, lit), 1.0);
#if VARIANT_AOV
    o_hit = vec4(0.0, distance(u_eye, v_position), -1.0, 1.0);
    o_normal = vec4(n, 0.0);
    o_tnormal = vec4(0.0, 0.0, 1.0, 0.0);
#endif
#endif
}

#endif
