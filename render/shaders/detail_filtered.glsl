// Far views (docs/geometry.md "Antialiasing", "Far views"): where the pixel's footprint covers more
// than a grid cell, the detail is shaded from the far-view pyramid (encode/prefilter.py; channels in
// docs/format.md "The far part") rather than from the cells along the centre ray alone. Each texel holds
// means over its area of the top surface seen straight down: the shares of the two palette materials'
// features, their unit normals and the second moments n_u^2 / n_h, n_v^2 / n_h (premultiplied by the
// feature indicator), and the share in a cast shadow under a 45° light. The
// levels are box reductions of one another, stored as 8-bit channels by an affine map (u_far_offset,
// u_far_scale), so the GPU's trilinear filtering over the footprint (textureGrad with the UV
// derivatives, taps along its longer side) decoded is the mean over the footprint.
// Blended in by footprint size (far_weight): none below FAR_BLEND_START cells.
// Included by detail_aa.glsl when VARIANT_FAR.

uniform sampler2D u_far0;        // (share.1, share.2, shadow45, n.h)
uniform sampler2D u_far1;        // (n.u, n.v, m2.u, m2.v)
uniform ivec2 u_far_materials;   // material texels of the two palette materials
uniform vec4 u_far_offset0;      // the 8-bit channels hold (value - offset) / scale (encode/prefilter.py)
uniform vec4 u_far_scale0;
uniform vec4 u_far_offset1;
uniform vec4 u_far_scale1;

// The blend (docs/geometry.md "Far views"). Between 1 and a few cells a pixel the exact region sampling
// misses what lies beside the centre ray and the pyramid (level 0: sqrt 2 cells a texel) blurs and
// models: their errors are of different kinds, so a mix is closer than either (bricks, 128², sRGB RMSE
// against 64 spp). The weight rises from FAR_BLEND_START to FAR_MIX cells, holds FAR_MIX_WEIGHT (the
// exact colour keeps the rest) and reaches 1 at FAR_BLEND_END, from where the pyramid alone shades and
// the walk is skipped. Continuous in the footprint, so a zoom does not pop.
const float FAR_BLEND_START = 1.5;  // footprint (its longer side, in cells) where the pyramid starts
const float FAR_MIX = 3.0;          // ... where it has FAR_MIX_WEIGHT
const float FAR_MIX_WEIGHT = 0.75;
const float FAR_BLEND_END = 8.0;    // ... and where it is all there is
// The share of the first-order view weighting 1 + (n_uv / n_h) . q applied: 1 would be the full
// projected-area weighting, which ignores what walls hide of one another. Fitted on the bricks at
// 35° elevation (interior mean colour within 0.002 of 64 spp's at D 16; 0.5 left it 0.004 dark).
const float FAR_VIEW_WEIGHT = 0.7;
const float FAR_GRADIENT_SCALE = 0.5;  // each tap's filter width over its share of the footprint
const int FAR_MAX_TAPS = 8;             // most taps along the footprint's longer side

// The pyramid's weight for a footprint duv = (dFdx(uv), dFdy(uv)).
float far_weight(vec4 duv) {
    vec2 g = vec2(u_grid_size);
    float cells = max(length(duv.xy * g), length(duv.zw * g));
    return smoothstep(FAR_BLEND_START, FAR_MIX, cells)
         * mix(FAR_MIX_WEIGHT, 1.0, smoothstep(FAR_MIX, FAR_BLEND_END, cells));
}

// The footprint's mean colour from the pyramid; the AOVs: the base plane where the centre ray meets it,
// with the footprint's mean normal, feature id -1.
DetailHit detail_far(SurfaceFrame sf, vec4 duv) {
    // anisotropic filtering by hand: taps along the footprint's longer side, each trilinear over its
    // share of the footprint
    bool x_major = dot(duv.xy, duv.xy) >= dot(duv.zw, duv.zw);
    vec2 major = x_major ? duv.xy : duv.zw;
    vec2 minor = x_major ? duv.zw : duv.xy;
    int taps = int(clamp(ceil(length(major) / max(length(minor), 1e-12)), 1.0, float(FAR_MAX_TAPS)));
    vec2 gmaj = FAR_GRADIENT_SCALE * major / float(taps);
    vec2 gmin = FAR_GRADIENT_SCALE * minor;
    vec4 A = vec4(0.0);
    vec4 B = vec4(0.0);
    for (int i = 0; i < taps; ++i) {
        vec2 uv = sf.uv + ((float(i) + 0.5) / float(taps) - 0.5) * major;
        A += textureGrad(u_far0, uv, gmaj, gmin);
        B += textureGrad(u_far1, uv, gmaj, gmin);
    }
    A = u_far_offset0 + u_far_scale0 * (A / float(taps));
    B = u_far_offset1 + u_far_scale1 * (B / float(taps));
    float af = clamp(A.x + A.y, 0.0, 1.0);
    float ab = 1.0 - af;
    // the shares in shadow: the 45° share scaled by the light's cotangent (a groove wall's shadow is
    // linear in it), taken from what lies below h_top: the features where nothing protrudes, else the
    // base first (the tops of protrusions are at h_top and lit)
    float lit_b = ab;
    float lit_f = af;
#if VARIANT_SHADOWS
    if (sf.lt.z <= 0.0) {
        lit_b = 0.0;
        lit_f = 0.0;
    } else {
        float S = max(A.z, 0.0) * length(sf.lt.xy) / sf.lt.z;
#if HAS_PROTRUSION
        float Sb = min(S, ab);
        lit_b = ab - Sb;
        lit_f = af - min(S - Sb, af);
#else
        lit_f = af - min(S, af);
#endif
    }
#endif
    Material mb = base_material();
    vec3 nb = world_normal(sf, vec3(0.0, 0.0, 1.0));
    vec3 cb0 = blinn_phong(mb, nb, sf.l, sf.view, 0.0);
    vec3 color = ab * cb0 + lit_b * (blinn_phong(mb, nb, sf.l, sf.view, 1.0) - cb0);
    if (af > 1e-5) {
        Material p1 = load_material(u_far_materials.x);
        Material p2 = load_material(u_far_materials.y);
        float w1 = clamp(A.x, 0.0, af) / af;
        vec3 kd = mix(p2.diffuse, p1.diffuse, w1);
        vec3 ks = mix(p2.specular, p1.specular, w1);
        // the features' mean unit normal as seen from the view: each facet weighted by its area seen along
        // v over its area seen from above, (n.v) / (n_h v_h) = 1 + (n_uv / n_h) . q, q = v_uv / v_h (the
        // unclamped weight: what a near wall hides of the floor it takes back itself, to first order)
        vec3 m = vec3(B.xy, A.w) / af;
        vec2 mom = max(B.zw / af, vec2(0.0));
        vec2 q = FAR_VIEW_WEIGHT * sf.dir.xy / min(sf.dir.z, -1e-6);
        float mz = max(m.z, 0.05);
        vec3 mv = vec3(m.xy + mom * q, m.z + dot(m.xy, q)) / max(1.0 + dot(m.xy, q) / mz, 0.1);
        mv.z = max(mv.z, 0.05);
        float len = clamp(length(mv), 1e-4, 1.0);   // shorter where the normals spread
        vec3 nw = world_normal(sf, mv / length(mv));
        float ndl = len * max(dot(nw, sf.l), 0.0);
        // Toksvig: the spread of the normals widens the highlight (and lowers its peak)
        float s = mix(p2.shininess, p1.shininess, w1);
        float sp = max(s * len / (len + s * (1.0 - len)), 1.0);
        vec3 hv = normalize(sf.l + sf.view);
        float spec = ndl > 0.0 ? (1.0 + sp) / (1.0 + s) * pow(max(dot(nw, hv), 0.0), sp) : 0.0;
        color += af * u_ambient * kd + lit_f * u_light_color * (kd * ndl + ks * spec);
    }
    DetailHit hit;
    hit.discard_fragment = false;
    hit.color = color;
    float t0 = -u_h_top / min(sf.dir.z, -1e-6);
    vec3 pos = vec3(sf.uv + t0 * sf.dir.xy, 0.0);
    vec3 nt = normalize(vec3(B.xy, ab + A.w));
    hit.height = 0.0;
    hit.feature = -1;
    hit.world = world_point(sf, pos);
    hit.world_normal = world_normal(sf, nt);
    hit.texture_normal = nt;
    return hit;
}
