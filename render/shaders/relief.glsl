#version 430 core
// Relief mapping (Policarpo, Oliveira & Comba [3]): the baseline the paper compares against.
// One file, stages split by VERTEX_SHADER / FRAGMENT_SHADER (render/program.py). The mesh is drawn at
// h_top, like the path renderer (surface.glsl); the fragment stage walks the view ray in texture space
// through a mip-mapped height field: a linear search for the first sample below the surface, then a
// binary refinement between the last sample above and the first below. Shadows trace the visible point
// again toward the light (re-projected onto the top of the slab), as section 5.6 does for paths.
//
// Texture space is the path renderer's: (u, v, h) with T = dP/du, B = dP/dv (OpenGL green-up), one
// texture unit of height = sqrt(su * sv) world units (render/mesh.py). Shading: shading.glsl.

#ifndef RELIEF_LINEAR_STEPS
#define RELIEF_LINEAR_STEPS 24    // linear-search samples from h_top down to h_min (published: 16-32)
#endif
#ifndef RELIEF_BINARY_STEPS
#define RELIEF_BINARY_STEPS 8     // bisections after the linear search (published: 6-8)
#endif
#ifndef RELIEF_SHADOWS
#define RELIEF_SHADOWS 1          // trace the visible point toward the light
#endif
#ifndef RELIEF_MATERIALS
#define RELIEF_MATERIALS 1        // entries of the material table (0 = the base material)
#endif

#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

#include "shading.glsl"

uniform vec3 u_eye;
uniform sampler2D u_relief;     // RGBA16F (n.u, n.v, n.h, h): texture-space normal and height; row 0 at v = 0
uniform sampler2D u_material;   // R8 material index (nearest, no mip-maps)
uniform float u_h_top;          // where the mesh surface is (>= 0)
uniform float u_h_min;          // deepest height of the map (<= 0)
uniform vec3 u_mat_diffuse[RELIEF_MATERIALS];
uniform vec3 u_mat_specular[RELIEF_MATERIALS];
uniform float u_mat_shininess[RELIEF_MATERIALS];

layout(location = 0) out vec4 o_color;     // linear RGB, alpha 1
layout(location = 1) out vec4 o_hit;       // (hit height h, eye distance, material index, 1)
layout(location = 2) out vec4 o_normal;    // world-space shading normal
layout(location = 3) out vec4 o_tnormal;   // texture-space (u, v, h) normal

// the map outside the tile is the flat base (as the path renderer's grid walk treats it)
vec4 relief_at(vec2 uv, vec2 dx, vec2 dy) {
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return vec4(0.0, 0.0, 1.0, 0.0);
    return textureGrad(u_relief, uv, dx, dy);
}

// First t >= 0 where the ray (uv0, h0) + t dir (dir.z < 0) meets the height field; the ray ends at h_min.
float trace_relief(vec2 uv0, float h0, vec3 dir, vec2 dx, vec2 dy) {
    float t_end = max((u_h_min - 1e-7 - h0) / dir.z, 0.0);
    float dt = t_end / float(RELIEF_LINEAR_STEPS);
    float lo = 0.0;
    float hi = t_end;
    for (int i = 1; i <= RELIEF_LINEAR_STEPS; ++i) {
        float t = dt * float(i);
        if (h0 + t * dir.z <= relief_at(uv0 + t * dir.xy, dx, dy).a) {
            hi = t;
            break;
        }
        lo = t;
    }
    for (int k = 0; k < RELIEF_BINARY_STEPS; ++k) {
        float mid = 0.5 * (lo + hi);
        if (h0 + mid * dir.z <= relief_at(uv0 + mid * dir.xy, dx, dy).a) hi = mid;
        else lo = mid;
    }
    return hi;
}

vec3 to_texture(vec3 w, vec3 t, vec3 b, vec3 n, vec3 scale) {
    return vec3(dot(w, t) / scale.x, dot(w, b) / scale.y, dot(w, n) / scale.z);
}

void main() {
    // derivatives before any non-uniform control flow: the mip level of the whole walk
    vec2 dx = dFdx(v_uv);
    vec2 dy = dFdy(v_uv);
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 t = normalize(v_tangent.xyz - n * dot(n, v_tangent.xyz));
    vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    if (!gl_FrontFacing) b = -b;
    vec3 view = normalize(u_eye - v_position);
    vec3 l = normalize(u_light_dir);
    vec3 scale = vec3(v_uv_scale, sqrt(v_uv_scale.x * v_uv_scale.y));

    vec3 dir = to_texture(-view, t, b, n, scale);
    dir.z = min(dir.z, -1e-6 * length(dir.xy));
    dir = normalize(dir);
    float th = trace_relief(v_uv, u_h_top, dir, dx, dy);
    vec3 pos = vec3(v_uv + th * dir.xy, u_h_top + th * dir.z);
    vec4 texel = relief_at(pos.xy, dx, dy);
    pos.z = min(pos.z, texel.a);
    vec3 nt = normalize(texel.xyz);
    vec3 nw = normalize(nt.x / scale.x * t + nt.y / scale.y * b + nt.z / scale.z * n);

    int id = 0;
    if (all(greaterThanEqual(pos.xy, vec2(0.0))) && all(lessThanEqual(pos.xy, vec2(1.0)))) {
        id = int(round(texture(u_material, pos.xy).r * 255.0));
    }
    id = clamp(id, 0, RELIEF_MATERIALS - 1);
    Material m = Material(u_mat_diffuse[id], u_mat_specular[id], max(u_mat_shininess[id], 1.0));

    float lit = 1.0;
#if RELIEF_SHADOWS
    vec3 lt = to_texture(l, t, b, n, scale);
    if (lt.z <= 1e-6 * length(lt.xy)) {
        lit = 0.0;
    } else if (u_h_top > u_h_min) {
        lt = normalize(lt);
        float back = (u_h_top - pos.z) / lt.z;  // from the top of the slab down to the visible point
        vec2 start = pos.xy + back * lt.xy;
        float ts = trace_relief(start, u_h_top, -lt, dx, dy);
        // blocked where the light ray meets the height field clearly before the visible point
        float tol = 1e-3 * (u_h_top - u_h_min) / lt.z + 2e-3 * back;
        if (ts < back - tol) lit = 0.0;
    }
#endif
    o_color = vec4(blinn_phong(m, nw, l, view, lit), 1.0);
    vec2 duv = pos.xy - v_uv;
    vec3 world = v_position + t * (duv.x * scale.x) + b * (duv.y * scale.y) + n * ((pos.z - u_h_top) * scale.z);
    o_hit = vec4(pos.z, distance(u_eye, world), float(id), 1.0);
    o_normal = vec4(nw, 0.0);
    o_tnormal = vec4(nt, 0.0);
}

#endif
