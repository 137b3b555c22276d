#version 430 core
// The geometry baseline (render/geometry_baseline.py): the relief height map tessellated into a displaced
// mesh, drawn as real triangles and shaded with the path renderer's Blinn-Phong (shading.glsl: the same
// light, light colour and ambient uniforms), so a comparison measures the geometry, not the lights.
// One file, stages split by VERTEX_SHADER / FRAGMENT_SHADER (render/program.py). GEOMETRY_DEPTH_PASS
// builds the depth-only program of the shadow map (an orthographic view from the light).
//
// Shading per fragment: the flat normal of its triangle (from the screen derivatives of the world
// position), turned by the rotation from the undisplaced triangle's flat normal to the base mesh's
// smooth normal (so the base shades smooth, as in the path renderer, and only the displacement facets), the material of the texel it lies on
// (the relief maps' material index, nearest), lit when the light is above the base surface, above the
// facet and not blocked in the shadow map (the path shader's rule of section 5.6, with real occluders).

#ifndef GEOMETRY_DEPTH_PASS
#define GEOMETRY_DEPTH_PASS 0     // 1: the shadow map's depth-only program
#endif
#ifndef GEOMETRY_SHADOWS
#define GEOMETRY_SHADOWS 1        // test the shadow map
#endif
#ifndef GEOMETRY_MATERIALS
#define GEOMETRY_MATERIALS 1      // entries of the material table (0 = the base material)
#endif

#define VERTEX_TANGENT_FRAME 0
#define VERTEX_BASE 1
#include "vertex.glsl"

#if defined(FRAGMENT_SHADER)

#if GEOMETRY_DEPTH_PASS

void main() {}

#else

#include "shading.glsl"

uniform vec3 u_eye;
uniform sampler2D u_material;     // R8 material index (nearest), row 0 at v = 0
uniform sampler2D u_shadow;       // the light's depth map
uniform mat4 u_light_matrix;      // world -> the shadow map's clip space
uniform float u_shadow_offset;    // world distance a point is moved along its normal before the test
uniform vec3 u_mat_diffuse[GEOMETRY_MATERIALS];
uniform vec3 u_mat_specular[GEOMETRY_MATERIALS];
uniform float u_mat_shininess[GEOMETRY_MATERIALS];

layout(location = 0) out vec4 o_color;     // linear RGB, alpha 1
layout(location = 1) out vec4 o_hit;       // (0, eye distance [world], material index, 1)
layout(location = 2) out vec4 o_normal;    // world-space shading normal, 0
layout(location = 3) out vec4 o_tnormal;   // unused (0, 0, 1, 0)

float shadow_lit(vec3 p, vec3 n) {
#if GEOMETRY_SHADOWS
    vec4 c = u_light_matrix * vec4(p + n * u_shadow_offset, 1.0);
    vec3 s = c.xyz / c.w * 0.5 + 0.5;
    if (any(lessThan(s.xy, vec2(0.0))) || any(greaterThan(s.xy, vec2(1.0)))) return 1.0;
    return s.z <= texture(u_shadow, s.xy).r ? 1.0 : 0.0;
#else
    return 1.0;
#endif
}

// The unit normal of the plane spanned by a position's screen derivatives, on the side of `side`.
vec3 facet_normal(vec3 p, vec3 side) {
    vec3 n = cross(dFdx(p), dFdy(p));
    n = length(n) > 0.0 ? normalize(n) : side;
    return dot(n, side) < 0.0 ? -n : n;
}

// v turned by the rotation that takes unit a to unit b (Rodrigues; a = -b cannot occur here).
vec3 turn(vec3 v, vec3 a, vec3 b) {
    vec3 k = cross(a, b);
    return v + cross(k, v) + cross(k, cross(k, v)) / max(1.0 + dot(a, b), 1e-6);
}

void main() {
    vec3 base = normalize(v_normal);
    // the displaced triangle's facet, turned as the smooth base normal is turned from the base
    // triangle's facet: the base mesh shades smooth, as in the path renderer; the displacement's facets
    // tilt it
    vec3 n = normalize(turn(facet_normal(v_position, base), facet_normal(v_base, base), base));
    if (!gl_FrontFacing) {  // two-sided, as surface.glsl: open meshes show their inside
        n = -n;
        base = -base;
    }
    vec3 view = normalize(u_eye - v_position);
    vec3 l = normalize(u_light_dir);
    int id = 0;
    if (all(greaterThanEqual(v_uv, vec2(0.0))) && all(lessThanEqual(v_uv, vec2(1.0)))) {
        id = int(round(texture(u_material, v_uv).r * 255.0));
    }
    id = clamp(id, 0, GEOMETRY_MATERIALS - 1);
    Material m = Material(u_mat_diffuse[id], u_mat_specular[id], max(u_mat_shininess[id], 1.0));
    float lit = (dot(base, l) > 0.0 && dot(n, l) > 0.0) ? shadow_lit(v_position, n) : 0.0;
    o_color = vec4(blinn_phong(m, n, l, view, lit), 1.0);
    o_hit = vec4(0.0, distance(u_eye, v_position), float(id), 1.0);
    o_normal = vec4(n, 0.0);
    o_tnormal = vec4(0.0, 0.0, 1.0, 0.0);
}

#endif
#endif
