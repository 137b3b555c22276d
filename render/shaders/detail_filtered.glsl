// Far views (docs/geometry.md "Antialiasing", "Far views"): where the pixel's footprint covers more
// than a grid cell, the detail is shaded from the far-view pyramid (encode/prefilter.py; channels in
// docs/format.md "The far part") rather than from the cells along the centre ray alone. Each texel holds
// means over its area of the top surface seen straight down: the shares of the two palette materials'
// features, their unit normals and the second moments n_u^2 / n_h, n_v^2 / n_h (premultiplied by the
// feature indicator), and the share in a cast shadow under a 45° light. The
// levels are box reductions of one another, stored as 8-bit channels by an affine map (u_far_offset,
// u_far_scale), so the mean of trilinear taps (textureLod) over the footprint, decoded, is the mean over
// the footprint.
// Blended in by footprint size (far_weight): none below FAR_BLEND_START cells.
// Included by detail_aa.glsl when VARIANT_FAR.

uniform sampler2D u_far0;        // (share.1, share.2, shadow45, n.h)
uniform sampler2D u_far1;        // (n.u, n.v, m2.u, m2.v)
uniform ivec2 u_far_materials;   // material texels of the two palette materials
uniform vec4 u_far_offset0;      // the 8-bit channels hold (value - offset) / scale (encode/prefilter.py)
uniform vec4 u_far_scale0;
uniform vec4 u_far_offset1;
uniform vec4 u_far_scale1;

// The blend (docs/geometry.md "Far views"). Between 1 and a few cells a pixel the exact walk's few
// supersamples (where CSG is needed) undersample the footprint and the pyramid (level 0: sqrt 2 cells a
// texel) blurs and models: their errors are of different kinds, so a mix is closer than either (bricks,
// 128², sRGB RMSE against 64 spp). The weight rises from FAR_BLEND_START to FAR_MIX cells (both times k,
// far_weight), holds FAR_MIX_WEIGHT (the
// exact colour keeps the rest) and reaches 1 at FAR_BLEND_END, from where the pyramid alone shades and
// the walk is skipped. Continuous in the footprint, so a zoom does not pop.
// FAR_BLEND_START (generated from encode/tolerances.py, which the renderer's choice of variant reads too):
// the footprint (its longer side, in cells) where the pyramid starts
const float FAR_MIX = 3.0;          // ... where it has FAR_MIX_WEIGHT
const float FAR_MIX_WEIGHT = 0.75;
const float FAR_BLEND_END = 8.0;    // ... and where it is all there is
// Where the mean normal shades the features (no walls, or raised features): the share of the first-order
// view weighting 1 + (n_uv / n_h) . q applied; 1 would be the full projected-area weighting, which ignores
// what walls hide of one another. Fitted on the bricks at 35° elevation before the facets.
const float FAR_VIEW_WEIGHT = 0.7;
const int FAR_TAPS_MINOR = 2;   // taps across the footprint's shorter side
const int FAR_MAX_TAPS = 8;     // most taps along its longer side

// The pyramid's weight for a footprint duv = (dFdx(uv), dFdy(uv)). The thresholds are those of the
// default 4 supersamples; the exact walk's error grows with its supersamples' spacing (the footprint over
// sqrt N), so with N of them the blend starts k = sqrt(N) / 2 times later, up to twice (16 and more;
// far_blend_scale, which the renderer's choice of variant reads, is the same), and reaches its mix
// (1 + k) / 2 times later; the pyramid alone still shades from FAR_BLEND_END on. Fitted with 16 on the
// bricks (the walk alone below 16 spp's error where 4 needed the pyramid) and on fine grooves several to
// a pixel (where the pyramid stays better from 4 cells on): bench/results/far-budget.md.
float far_weight(vec4 duv) {
    vec2 g = vec2(u_grid_size);
    float cells = max(length(duv.xy * g), length(duv.zw * g));
    float k = clamp(0.5 * sqrt(float(CONFIG_AA_SAMPLES)), 1.0, 2.0);  // (1 for 4: the same numbers)
    float mix_at = (0.5 + 0.5 * k) * FAR_MIX;
    return smoothstep(k * FAR_BLEND_START, mix_at, cells)
         * mix(FAR_MIX_WEIGHT, 1.0, smoothstep(mix_at, FAR_BLEND_END, cells));
}

// The features' colour per unit of their share, from facets the moments imply (docs/geometry.md "Far
// views"): walls of one slope tan(alpha) across the u and v axes and a floor, recovered from the means per
// unit feature share m (n.u, n.v, n.h) and mom (n_u^2 / n_h, n_v^2 / n_h): with a_w walls and 1 - a_w
// floor, 1 - m.h = a_w (1 - cos alpha) and mom.u + mom.v = a_w sin^2(alpha) / cos(alpha); each axis takes
// mom's share of the walls, split between its two faces by the mean normal's component (m.u, m.v). Each
// facet is seen with the weight 1 + (n_uv / n_h) . q (its area along the view over its area from above,
// q = v_uv / v_h); a wall turned away from the view (weight < 0) is not seen and hides that much of
// what lies in front of it, the floor first, then the facing wall. The wall of an axis turned away from the
// light shadows what lies in front of it likewise (sh < 0; else sh is the shadowed share of the features);
// the shadow falls on the visible floor first, less the part the view does not see (the same wall hides
// and shadows where the view and the light are on one side of it), then on the walls. Each facet
// is shaded with its own normal (its own highlight and clamped diffuse); with shadows, a light below the
// horizon lights no facet (as the exact walk). Returns false where the moments imply no walls: the caller
// shades the mean normal.
bool far_facets(SurfaceFrame sf, Material mat, vec3 m, vec2 mom, float sh, out vec3 color) {
    color = vec3(0.0);
    float mt = mom.x + mom.y;
    float flat_part = 1.0 - m.z;
    if (mt < 1e-4 || flat_part < 1e-4) return false;
    float c = clamp(flat_part / max(mt - flat_part, 1e-4), 0.05, 0.999);  // the ratio is (1 + c) / c
    float aw = min(flat_part / (1.0 - c), 1.0);
    float sa = sqrt(1.0 - c * c);
    float ta = sa / c;
    vec2 q = sf.dir.xy / min(sf.dir.z, -1e-6);
    vec2 p = sf.lt.xy / max(sf.lt.z, 1e-6);
    float a_floor = 1.0 - aw;
    // facets: 0 the floor; 1 + 2k + j the wall of axis k facing +e_k (j = 0) or -e_k (j = 1)
    float share[5];
    float weight[5];
    vec3 normal[5];
    share[0] = a_floor;
    weight[0] = 1.0;
    normal[0] = vec3(0.0, 0.0, 1.0);
    float hidden_floor = 0.0;
    float hidden_lit_side = 0.0;  // hidden floor on the side the light also shadows
    float shadow_geo = 0.0;       // the cast shadows of those walls under the light
    for (int k = 0; k < 2; ++k) {
        vec3 e = k == 0 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
        float qa = k == 0 ? q.x : q.y;
        float pa = k == 0 ? p.x : p.y;
        float both = aw * (k == 0 ? mom.x : mom.y) / mt;
        float skew = 0.5 * (k == 0 ? m.x : m.y) / sa;
        for (int j = 0; j < 2; ++j) {
            float sg = j == 0 ? 1.0 : -1.0;
            int f = 1 + 2 * k + j;
            share[f] = max(0.5 * both + sg * skew, 0.0);
            normal[f] = sg * sa * e + vec3(0.0, 0.0, c);
            weight[f] = 1.0 + sg * ta * qa;
        }
        // the wall turned away from the view hides what lies in front of it
        int away = qa >= 0.0 ? 2 + 2 * k : 1 + 2 * k;
        int facing = qa >= 0.0 ? 1 + 2 * k : 2 + 2 * k;
        float hide = share[away] * max(-weight[away], 0.0);
        float from_floor = min(hide, a_floor);
        hidden_floor += from_floor;
        weight[facing] -= (hide - from_floor) / max(share[facing], 1e-6);
        // the wall turned away from the light shadows what lies in front of it, as it hides from the view
        int dark = pa >= 0.0 ? 2 + 2 * k : 1 + 2 * k;
        float casts = min(share[dark] * max(ta * abs(pa) - 1.0, 0.0), a_floor + share[3 - dark + 4 * k]);
        shadow_geo += casts;
        if (dark == away) hidden_lit_side += min(from_floor, casts);
    }
    weight[0] = 1.0 - hidden_floor / max(a_floor, 1e-6);
    float total = 0.0;
    for (int f = 0; f < 5; ++f) {
        weight[f] = share[f] * max(weight[f], 0.0);
        total += weight[f];
    }
    if (total < 1e-6) return false;
    // the shadowed share: what of it the view sees, on the visible floor first, then on the walls
    if (sh < 0.0) sh = min(shadow_geo, 1.0);
    float shade = max(sh - min(hidden_lit_side, sh), 0.0);
    float on_floor = min(shade, weight[0]);
    float on_walls = (total - weight[0]) > 1e-6 ? (shade - on_floor) / (total - weight[0]) : 0.0;
    bool below = false;
#if VARIANT_SHADOWS
    below = sf.lt.z <= 0.0;
#endif
    for (int f = 0; f < 5; ++f) {
        if (weight[f] <= 0.0) continue;
        float lit = below ? 0.0 : f == 0 ? 1.0 - on_floor / weight[0] : 1.0 - on_walls;
        color += weight[f] * blinn_phong(mat, world_normal(sf, normalize(normal[f])), sf.l, sf.view,
                                         clamp(lit, 0.0, 1.0));
    }
    color /= total;
    return true;
}

// The footprint's mean colour from the pyramid; the AOVs: the base plane where the centre ray meets it,
// with the footprint's mean normal, feature id -1.
DetailHit detail_far(SurfaceFrame sf, vec4 duv) {
    // the footprint's box by hand: a grid of trilinear taps over the parallelogram uv + a duv.xy + b duv.zw
    // (a, b in [-1/2, 1/2]), FAR_TAPS_MINOR across its shorter side and as many more along its longer one as
    // its elongation asks (at most FAR_MAX_TAPS), each read at the level where the taps are a texel apart
    // (the GPU's own filter is a tent over two texels: wider than the pixel at the blend's start). Past the
    // cap the taps along the longer side are further apart; the level from their spacing measured worse
    // (bricks, 128², elevation 3-8°, D 4-16: sRGB RMSE against 256 spp over the pixels it changes up by
    // 0.0002-0.0028 in each of 7 views)
    bool x_major = dot(duv.xy, duv.xy) >= dot(duv.zw, duv.zw);
    vec2 major = x_major ? duv.xy : duv.zw;
    vec2 minor = x_major ? duv.zw : duv.xy;
    int n_min = FAR_TAPS_MINOR;
    int n_maj = int(clamp(ceil(float(n_min) * length(major) / max(length(minor), 1e-12)), float(n_min),
                          float(FAR_MAX_TAPS)));
    vec2 size = vec2(textureSize(u_far0, 0));
    float spacing = min(length(major * size) / float(n_maj), length(minor * size) / float(n_min));
    float lod = max(log2(max(spacing, 1e-6)), 0.0);
    vec4 A = vec4(0.0);
    vec4 B = vec4(0.0);
    for (int j = 0; j < n_min; ++j) {
        for (int i = 0; i < n_maj; ++i) {
            vec2 uv = sf.uv + ((float(i) + 0.5) / float(n_maj) - 0.5) * major
                    + ((float(j) + 0.5) / float(n_min) - 0.5) * minor;
            A += textureLod(u_far0, uv, lod);
            B += textureLod(u_far1, uv, lod);
        }
    }
    float taps = float(n_min * n_maj);
    A = u_far_offset0 + u_far_scale0 * (A / taps);
    B = u_far_offset1 + u_far_scale1 * (B / taps);
    float af = clamp(A.x + A.y, 0.0, 1.0);
    float ab = 1.0 - af;
    // the shares in shadow: the 45° share scaled by the light's cotangent (a groove wall's shadow is
    // linear in it), taken from what lies below h_top: the features where nothing protrudes, else the
    // base first (the tops of protrusions are at h_top and lit)
    float lit_b = ab;
    float lit_f = af;
#if HAS_PROTRUSION
    bool raised = u_h_top > 0.0;  // at run time: the generic variant has HAS_PROTRUSION on every scene
#endif
#if VARIANT_SHADOWS
    if (sf.lt.z <= 0.0) {
        lit_b = 0.0;
        lit_f = 0.0;
    } else {
        float S = max(A.z, 0.0) * length(sf.lt.xy) / sf.lt.z;
#if HAS_PROTRUSION
        float Sb = raised ? min(S, ab) : 0.0;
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
        float s = mix(p2.shininess, p1.shininess, w1);
        vec3 m = vec3(B.xy, A.w) / af;
        vec2 mom = max(B.zw / af, vec2(0.0));
        // the features' shadowed share for the facets: their own walls' cast shadows under this light
        // (sh < 0), none without shadows (below the horizon far_facets lights nothing)
        float sh = 0.0;
#if VARIANT_SHADOWS
        sh = -1.0;
#endif
        vec3 fc;
#if HAS_PROTRUSION
        // raised features: the moments cannot tell a ridge from a groove, so the facets' floor (hidden,
        // shadowed) would be the tops; the mean normal shades them
        bool facets = !raised && far_facets(sf, Material(kd, ks, s), m, mom, sh, fc);
#else
        bool facets = far_facets(sf, Material(kd, ks, s), m, mom, sh, fc);
#endif
        if (facets) {
            color += af * fc;
        } else {
            // no walls to speak of: the mean normal, as seen from the view (each facet weighted by its
            // area seen along v over its area seen from above, 1 + (n_uv / n_h) . q), its length shortening
            // the diffuse term and widening the highlight (Toksvig)
            vec2 q = FAR_VIEW_WEIGHT * sf.dir.xy / min(sf.dir.z, -1e-6);
            float mz = max(m.z, 0.05);
            vec3 mv = vec3(m.xy + mom * q, m.z + dot(m.xy, q)) / max(1.0 + dot(m.xy, q) / mz, 0.1);
            mv.z = max(mv.z, 0.05);
            float len = clamp(length(mv), 1e-4, 1.0);
            vec3 nw = world_normal(sf, mv / length(mv));
            float ndl = len * max(dot(nw, sf.l), 0.0);
            float sp = max(s * len / (len + s * (1.0 - len)), 1.0);
            vec3 hv = normalize(sf.l + sf.view);
            float spec = ndl > 0.0 ? (1.0 + sp) / (1.0 + s) * pow(max(dot(nw, hv), 0.0), sp) : 0.0;
            color += af * u_ambient * kd + lit_f * u_light_color * (kd * ndl + ks * spec);
        }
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
