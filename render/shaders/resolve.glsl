#version 430 core
// The resolve of multisampled --aa (render/renderer.py, RenderOptions.msaa), one full-screen triangle.
// Inputs: the surface program's per-pixel attachments (the detail shaded once, at the pixel centre, with
// its depth) and the coverage passes' (shaders/coverage.glsl): per sample its depth and the UV its
// triangle gives the pixel centre, and per pixel the UV at the centre. Each covered sample takes the colour
// of the pixel centre on its surface: the pixel's own when its centre is covered and the sample continues
// it in depth and in UV (each within twice the change between neighbouring centres on the continuous
// side), so that neither an outline nor a UV chart edge runs between them; else the centre of the 3x3
// neighbourhood nearest to the sample in depth and UV (in units of those changes). A covered sample with
// no covered centre around it, and an uncovered sample, are background.
//
//   colour   mean over the samples (so the mesh's outline is box-filtered); alpha = covered share
//   AOVs     those of the centre that colours the most samples (the pixel's own on a tie), never
//            averaged; the hit's w is the covered share, as the colour's alpha
// A pixel whose 3x3 neighbourhood is covered by one continuous surface keeps its colour and AOVs exactly.
#ifndef RESOLVE_SAMPLES
#define RESOLVE_SAMPLES 4     // samples per pixel of the coverage pass
#endif
#ifndef RESOLVE_AOVS
#define RESOLVE_AOVS 1        // hit, normal and texture-normal attachments beside the colour
#endif

#if defined(VERTEX_SHADER)

void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}

#elif defined(FRAGMENT_SHADER)

uniform sampler2D u_color;          // per pixel: linear RGB, alpha 1 where the centre hit the surface
uniform sampler2D u_depth;          // per pixel: window depth of the mesh at the centre
uniform sampler2DMS u_sample_depth; // per sample: window depth of the nearest mesh surface (1: none)
uniform sampler2D u_uv;             // per pixel: the mesh's UV at the centre (coverage.glsl)
uniform sampler2DMS u_sample_uv;    // per sample: the UV its triangle gives the pixel centre
uniform vec2 u_near_far;            // the camera's clip planes (world units)
uniform vec3 u_background;
layout(location = 0) out vec4 o_color;
#if RESOLVE_AOVS
uniform sampler2D u_hit;
uniform sampler2D u_normal;
uniform sampler2D u_tnormal;
layout(location = 1) out vec4 o_hit;
layout(location = 2) out vec4 o_normal;
layout(location = 3) out vec4 o_tnormal;
#endif

const ivec2 NEIGHBOURS[9] = ivec2[9](ivec2(0, 0), ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1),
                                     ivec2(1, 1), ivec2(-1, 1), ivec2(1, -1), ivec2(-1, -1));

float eye_depth(float z) {
    float n = u_near_far.x, f = u_near_far.y;
    return 2.0 * n * f / (f + n - (2.0 * z - 1.0) * (f - n));
}

// the depth change per pixel on the continuous side: the smaller one-sided difference of covered centres
float slope(bool c0, float z0, bool ca, float za, bool cb, float zb) {
    if (!c0) return 0.0;
    float s = 1e30;
    if (ca) s = min(s, abs(za - z0));
    if (cb) s = min(s, abs(zb - z0));
    return s < 1e30 ? s : 0.0;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    // a pixel none of whose samples the mesh covers is background, as the full resolve below would make
    // it: decided from the sample depths alone (a far view's mesh covers few of the screen's pixels)
    bool any_covered = false;
    for (int s = 0; s < RESOLVE_SAMPLES; ++s) any_covered = any_covered || texelFetch(u_sample_depth, p, s).r < 1.0;
    if (!any_covered) {
        o_color = vec4(u_background, 0.0);
#if RESOLVE_AOVS
        o_hit = vec4(0.0);
        o_normal = vec4(0.0);
        o_tnormal = vec4(0.0);
#endif
        return;
    }
    ivec2 size = textureSize(u_color, 0);
    bool covered[9];
    float depth[9];
    vec2 uv[9];
    for (int k = 0; k < 9; ++k) {
        ivec2 q = p + NEIGHBOURS[k];
        bool inside = all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, size));
        covered[k] = inside && texelFetch(u_color, q, 0).a > 0.0;
        depth[k] = covered[k] ? eye_depth(texelFetch(u_depth, q, 0).r) : 0.0;
        uv[k] = covered[k] ? texelFetch(u_uv, q, 0).xy : vec2(0.0);
    }
    float tol = 2.0 * (slope(covered[0], depth[0], covered[1], depth[1], covered[2], depth[2])
                       + slope(covered[0], depth[0], covered[3], depth[3], covered[4], depth[4]))
                + 2e-4 * depth[0];
    float tol_uv = 0.0;
    for (int axis = 0; axis < 2; ++axis) {
        for (int c = 0; c < 2; ++c) {  // per UV component, the change to the neighbours along x, then y
            tol_uv += slope(covered[0], uv[0][c], covered[1 + 2 * axis], uv[1 + 2 * axis][c],
                            covered[2 + 2 * axis], uv[2 + 2 * axis][c]);
        }
    }
    tol_uv = 2.0 * tol_uv + 1e-6;
    int count[9] = int[9](0, 0, 0, 0, 0, 0, 0, 0, 0);
    int background = 0;
    for (int s = 0; s < RESOLVE_SAMPLES; ++s) {
        float zs = texelFetch(u_sample_depth, p, s).r;
        if (zs >= 1.0) {
            background += 1;
            continue;
        }
        float ls = eye_depth(zs);
        vec2 us = texelFetch(u_sample_uv, p, s).xy;
        int source = -1;
        vec2 d0 = abs(us - uv[0]);
        if (covered[0] && abs(ls - depth[0]) <= tol && d0.x + d0.y <= tol_uv) {
            source = 0;
        } else {
            // the pixel's centre is off the mesh: no changes to measure by, the nearest centre in depth
            float scale_z = covered[0] ? tol : 1.0;
            float scale_uv = covered[0] ? tol_uv : 1e30;
            float best = 1e30;
            for (int k = 0; k < 9; ++k) {
                vec2 du = abs(us - uv[k]);
                float distance = abs(ls - depth[k]) / scale_z + (du.x + du.y) / scale_uv;
                if (covered[k] && distance < best) {
                    best = distance;
                    source = k;
                }
            }
        }
        if (source < 0) background += 1;
        else count[source] += 1;
    }
    vec3 sum = float(background) * u_background;
    int main_source = 0;
    for (int k = 0; k < 9; ++k) {
        if (count[k] == 0) continue;
        sum += float(count[k]) * texelFetch(u_color, p + NEIGHBOURS[k], 0).rgb;
        if (count[k] > count[main_source]) main_source = k;
    }
    float coverage = float(RESOLVE_SAMPLES - background) / float(RESOLVE_SAMPLES);
    o_color = vec4(sum / float(RESOLVE_SAMPLES), coverage);
#if RESOLVE_AOVS
    if (count[main_source] == 0) {
        o_hit = vec4(0.0);
        o_normal = vec4(0.0);
        o_tnormal = vec4(0.0);
    } else {
        ivec2 q = p + NEIGHBOURS[main_source];
        o_hit = vec4(texelFetch(u_hit, q, 0).xyz, coverage);
        o_normal = texelFetch(u_normal, q, 0);
        o_tnormal = texelFetch(u_tnormal, q, 0);
    }
#endif
}

#endif
