// Far views (docs/geometry.md "Antialiasing", "Far views"): where the pixel's footprint covers more
// than a grid cell, the detail is shaded from statistics of the footprint rather than from the cells along
// the centre ray alone: up to FAR_PATHS_END cells integrated from the paths themselves over the exact
// footprint (far_paths: no texels, so no resolution limit), beyond it read from the far-view pyramid
// (encode/prefilter.py; channels in docs/format.md "The far part"), which also gives the shadow share
// at every size. Both give the same means; each pyramid texel holds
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

// The blend (docs/geometry.md "Far views"). From about a cell a pixel the exact walk's few supersamples
// (where CSG is needed) start to undersample the footprint, while the statistics, exact over it, are shaded
// by a model that needs the footprint to hold the features' walls and floors side by side; the weight
// rises from FAR_BLEND_START to FAR_BLEND_FULL cells (footprint_cells, both times k), from where the
// statistics alone shade and the walk is skipped. Continuous in the footprint, so a zoom does not pop.
// Fitted on the bricks, letters, crossing, scratches, cracks and rings, 35° and 5-10° of elevation (128²,
// sRGB RMSE against 64 spp over the interior; bench/results/far-budget.md). FAR_BLEND_START and
// FAR_BLEND_FULL are generated from encode/tolerances.py, which the renderer's choice of variants reads too.
// The statistics' source: the paths up to FAR_PATHS_END cells, the pyramid from FAR_PYRAMID_FULL on
// (between them, a mix of the two estimates of the same means). The paths' cost grows with the cells the
// footprint covers; the pyramid's error falls as its texels shrink against the footprint.
const float FAR_PATHS_END = 6.0;
const float FAR_PYRAMID_FULL = 8.0;
// Where the mean normal shades the features (no walls, or raised features): the share of the first-order
// view weighting 1 + (n_uv / n_h) . q applied; 1 would be the full projected-area weighting, which ignores
// what walls hide of one another. Fitted on the bricks at 35° elevation before the facets.
const float FAR_VIEW_WEIGHT = 0.7;
// the paths' statistics: most list entries read over a footprint (the pyramid beyond), most chords of a
// quadratic and their largest distance from it (cells), strips of a profile edge
const int FAR_PATHS_MAX_JOBS = 400;
const int FAR_PATHS_CHORDS = 8;
const float FAR_PATHS_SAG = 0.05;
const int FAR_PATHS_PERTURBED = 4;
const int FAR_PATHS_STRIPS = 2;
const int FAR_TAPS_MINOR = 2;   // taps across the footprint's shorter side
const int FAR_MAX_TAPS = 8;     // most taps along its longer side

// The footprint's size in grid cells: the geometric mean of its sides (a grazing footprint, long and
// narrow, leaves the statistics' model less to see side by side than its longer side says: on the bricks,
// letters, crossing and rings at 5-10° of elevation the longer side's blend was 1.3-4.4x the error).
float footprint_cells(vec4 duv) {
    vec2 g = vec2(u_grid_size);
    return sqrt(length(duv.xy * g) * length(duv.zw * g));
}

// The statistics' weight for a footprint duv = (dFdx(uv), dFdy(uv)). The thresholds are those of the
// default 4 supersamples; the exact walk's error grows with its supersamples' spacing (the footprint over
// sqrt N), so with N of them the blend comes k = sqrt(N) / 2 times later, up to twice (16 and more;
// far_blend_scale, which the renderer's choice of variant reads, is the same).
float far_weight(vec4 duv) {
    float k = clamp(0.5 * sqrt(float(CONFIG_AA_SAMPLES)), 1.0, 2.0);  // (1 for 4: the same numbers)
    return smoothstep(k * FAR_BLEND_START, k * FAR_BLEND_FULL, footprint_cells(duv));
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
bool far_facets(SurfaceFrame sf, Material mat, vec3 m, vec3 mom, float sh, out vec3 color) {
    color = vec3(0.0);
    // the walls' axes: the principal axes of the moments' tensor [[mom.x, mom.z], [mom.z, mom.y]] (u and v
    // where the cross moment mom.z is 0, as from the pyramid), the mean normal and the view and light
    // directions taken along them
    float phi = mom.z != 0.0 ? 0.5 * atan(2.0 * mom.z, mom.x - mom.y) : 0.0;
    vec2 e1 = vec2(cos(phi), sin(phi));
    vec2 e2 = vec2(-e1.y, e1.x);
    vec2 lam = vec2(dot(e1, vec2(mom.x * e1.x + mom.z * e1.y, mom.z * e1.x + mom.y * e1.y)),
                    dot(e2, vec2(mom.x * e2.x + mom.z * e2.y, mom.z * e2.x + mom.y * e2.y)));
    mom.xy = max(lam, vec2(0.0));
    m.xy = vec2(dot(m.xy, e1), dot(m.xy, e2));
    float mt = mom.x + mom.y;
    float flat_part = 1.0 - m.z;
    if (mt < 1e-4 || flat_part < 1e-4) return false;
    float c = clamp(flat_part / max(mt - flat_part, 1e-4), 0.05, 0.999);  // the ratio is (1 + c) / c
    float aw = min(flat_part / (1.0 - c), 1.0);
    float sa = sqrt(1.0 - c * c);
    float ta = sa / c;
    vec2 q = sf.dir.xy / min(sf.dir.z, -1e-6);
    vec2 p = sf.lt.xy / max(sf.lt.z, 1e-6);
    q = vec2(dot(q, e1), dot(q, e2));
    p = vec2(dot(p, e1), dot(p, e2));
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
        vec3 e = vec3(k == 0 ? e1 : e2, 0.0);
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

// --- the footprint's statistics -------------------------------------------------------------------------
// Both sources return the means over the footprint F = { uv + a duv.xy + b duv.zw : a, b in [-1/2, 1/2] }
// of the pyramid's channels, decoded: A = (share.1, share.2, shadow45, n.h), B = (n.u, n.v, m2.u, m2.v).

// From the pyramid: a grid of trilinear taps over F.
void far_pyramid(SurfaceFrame sf, vec4 duv, out vec4 A, out vec4 B) {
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
    A = vec4(0.0);
    B = vec4(0.0);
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
}

// Clip [t0, t1] to lo <= f0 + t df < hi.
void far_slab(float f0, float df, float lo, float hi, inout float t0, inout float t1) {
    if (abs(df) < 1e-20) {
        if (f0 < lo || f0 >= hi) t1 = -1.0;  // (half-open: a line on a cell border counts once)
        return;
    }
    float ta = (lo - f0) / df;
    float tb = (hi - f0) / df;
    t0 = max(t0, min(ta, tb));
    t1 = min(t1, max(ta, tb));
}

// From the paths: F's mean of the top surface's quantities, integrated over the elements of the cells F
// covers. Each element (a quadratic as chords) is taken as straight bands, one per profile edge off the
// base (h != 0) split into FAR_PATHS_STRIPS strips, each of the edge's facet normal:
// a strip's area within F and a cell is its width times the length of its middle line there (exact for a
// straight band whose width holds no corner of F or the cell), clipped to the cell so that an element
// listed in several cells counts once. The profile is scaled by the perturbation at the chord's middle. A
// cap element counts as a band of its end profile Q (beyond the end, over the ending profile's width:
// its facets where those of the ending profile would show, as at the sides of a V groove's pyramidal
// end); an intersected end stops short of the through element's centre line by its own extent (the two
// bands then tile the junction when their profiles are alike); crossing bands both count. Returns false
// where F has more list entries than FAR_PATHS_MAX_JOBS, or no area (the caller takes the pyramid). The
// shadow share is not integrated (A.z = 0). X: the cross moment n_u n_v / n_h.
bool far_paths(SurfaceFrame sf, vec4 duv, out vec4 A, out vec4 B, out float X) {
    X = 0.0;
    A = vec4(0.0);
    B = vec4(0.0);
    vec2 g = vec2(u_grid_size);
    vec2 ex = 0.5 * abs(duv.xy) + 0.5 * abs(duv.zw);
    ivec2 lo = clamp(ivec2(floor((sf.uv - ex) * g)), ivec2(0), u_grid_size - 1);
    ivec2 hi = clamp(ivec2(floor((sf.uv + ex) * g)), ivec2(0), u_grid_size - 1);
    float det = duv.x * duv.w - duv.y * duv.z;
    if (!(abs(det) > 0.0)) return false;  // a footprint of no area (edge on): the pyramid's taps
    mat2 inv = mat2(duv.w, -duv.y, -duv.z, duv.x) / det;  // columns: uv -> (a, b)
    ivec2 c = ivec2(lo.x - 1, lo.y);
    int left = 0;
    int k = 0;
    bool done = false;
    for (int job = 0; job < FAR_PATHS_MAX_JOBS; ++job) {
        while (left == 0) {
            ++c.x;
            if (c.x > hi.x) {
                c.x = lo.x;
                ++c.y;
            }
            if (c.y > hi.y) break;
            // a cell of F's box that F misses (a corner of a turned footprint's box) is skipped: its corners
            // in F's coordinates all beyond one of F's sides
            vec2 q00 = inv * (vec2(c) / g - sf.uv);
            vec2 qa = inv * vec2(1.0 / g.x, 0.0);
            vec2 qb = inv * vec2(0.0, 1.0 / g.y);
            vec2 qlo = q00 + min(qa, 0.0) + min(qb, 0.0);
            vec2 qhi = q00 + max(qa, 0.0) + max(qb, 0.0);
            if (any(greaterThan(qlo, vec2(0.5))) || any(lessThan(qhi, vec2(-0.5)))) continue;
            vec4 gc = grid_cell(c);
            left = int(gc.g);
            k = int(gc.r);
        }
        if (left == 0) {
            done = true;
            break;
        }
        Element el = load_element(k);
        k += el.quad ? 3 : 2;
        --left;
        vec4 box = profile_box(el.profile);
        int np = int(data_texel(el.profile).x);
        float ext = max(-box.x, box.y);
        // an intersected end stops at the through element's centre line: its band's half there is the
        // through element's (taken as this element's extent)
        float trim0 = 0.0;
        float trim1 = 0.0;
        if (rel_kind(el.q1) == REL_TJUNCTION && rel_side(el.q1) == 3) {
            if (rel_end(el.q1) == 0) trim0 = ext; else trim1 = ext;
        }
        if (rel_kind(el.q2) == REL_TJUNCTION && rel_side(el.q2) == 3) {
            if (rel_end(el.q2) == 0) trim0 = ext; else trim1 = ext;
        }
        // the palette slot (encode/prefilter.py palette): the second's own material, the first's, else the
        // one of nearer diffuse colour (the first on a tie)
        bool second = el.material == u_far_materials.y;
        if (!second && el.material != u_far_materials.x) {
            vec3 kd = load_material(el.material).diffuse;
            second = distance(kd, load_material(u_far_materials.y).diffuse)
                   < distance(kd, load_material(u_far_materials.x).diffuse);
        }
        vec2 cmin = vec2(c) / g;
        vec2 cmax = vec2(c + 1) / g;
        // the chords: as many as keep each within FAR_PATHS_SAG cells of a quadratic (a chord of 1/n of
        // the parameter strays |p0 - 2 p1 + p2| / (4 n^2) from it), at least FAR_PATHS_PERTURBED where the
        // profile's scale varies along the element (taken at each chord's middle), at most FAR_PATHS_CHORDS;
        // a line (p1 its midpoint) is its own chord
        float bend = length(el.p0 - 2.0 * el.p1 + el.p2) * 0.25 * max(g.x, g.y);
        float want = max(sqrt(bend / FAR_PATHS_SAG), el.perturbation >= 0 ? float(FAR_PATHS_PERTURBED) : 1.0);
        int pieces = int(clamp(ceil(want), 1.0, float(FAR_PATHS_CHORDS)));
        float len_all = max(el.s1 - el.s0, 1e-12);
        for (int p = 0; p < FAR_PATHS_CHORDS; ++p) {
            if (p >= pieces) break;
            float ta = float(p) / float(pieces);
            float tb = float(p + 1) / float(pieces);
            vec2 P0 = mix(mix(el.p0, el.p1, ta), mix(el.p1, el.p2, ta), ta);
            vec2 P1 = mix(mix(el.p0, el.p1, tb), mix(el.p1, el.p2, tb), tb);
            vec2 d = P1 - P0;
            float len = length(d);
            if (len < 1e-12) continue;
            float s = el.s0 + 0.5 * (ta + tb) * len_all;
            float sg = perturbation_scale(el.perturbation, s);
            vec2 T = d / len;
            vec2 N = vec2(-T.y, T.x);
            float u0 = p == 0 ? min(trim0 / len, 1.0) : 0.0;
            float u1 = p == pieces - 1 ? 1.0 - min(trim1 / len, 1.0) : 1.0;
            vec2 pa = profile_point(el.profile, 0);
            for (int i = 1; i < CONFIG_MAX_HITS; ++i) {
                if (i >= np) break;
                vec2 pb = profile_point(el.profile, i);
                float dx = pb.x - pa.x;
                float dh = pb.y - pa.y;
                if (dx > 0.0 && (pa.y != 0.0 || pb.y != 0.0)) {
                    float L = sqrt(dx * dx + dh * dh);
                    vec4 w = vec4(1.0, -dh / L, dx / L, dh * dh / (L * dx));
                    for (int st = 0; st < FAR_PATHS_STRIPS; ++st) {
                        float x = (pa.x + (float(st) + 0.5) / float(FAR_PATHS_STRIPS) * dx) * sg;
                        vec2 Q0 = P0 + x * N;
                        float t0 = u0;
                        float t1 = u1;
                        far_slab(Q0.x, d.x, cmin.x, cmax.x, t0, t1);
                        far_slab(Q0.y, d.y, cmin.y, cmax.y, t0, t1);
                        vec2 q0 = inv * (Q0 - sf.uv);
                        vec2 dq = inv * d;
                        far_slab(q0.x, dq.x, -0.5, 0.5, t0, t1);
                        far_slab(q0.y, dq.y, -0.5, 0.5, t0, t1);
                        if (t1 <= t0) continue;
                        float l = len * (t1 - t0) * dx * sg / float(FAR_PATHS_STRIPS);
                        if (second) A.y += l; else A.x += l;
                        A.w += l * w.z;
                        B.xy += l * w.y * N;
                        B.zw += l * w.w * N * N;
                        X += l * w.w * N.x * N.y;
                    }
                }
                pa = pb;
            }
        }
    }
    float area = max(abs(det), 1e-20);
    A /= area;
    B /= area;
    X /= area;
    return done;
}

#if CONFIG_FAR_STATS
// The tests' hook (tests/render/test_render_far_paths.py): the footprint's statistics from the paths written
// as they are in place of the colour and the AOVs. 1: colour (share.1, share.2, n.h), hit height n.u,
// normal (n.v, m2.u, m2.v), texture normal (uv, the cross moment n_u n_v / n_h); 2: colour duv.xyz, hit
// height duv.w, normal (1 where the paths' job list held the footprint, else 0, 0, 0).
DetailHit far_stats_hit(SurfaceFrame sf, vec4 duv) {
    vec4 A;
    vec4 B;
    float X;
    bool done = far_paths(sf, duv, A, B, X);
    DetailHit hit;
    hit.discard_fragment = false;
    hit.feature = -1;
    hit.world = sf.p;
#if CONFIG_FAR_STATS == 1
    hit.color = vec3(A.x, A.y, A.w);
    hit.height = B.x;
    hit.world_normal = B.yzw;
    hit.texture_normal = vec3(sf.uv, X);
#else
    hit.color = duv.xyz;
    hit.height = duv.w;
    hit.world_normal = vec3(done ? 1.0 : 0.0, 0.0, 0.0);
    hit.texture_normal = vec3(sf.uv, 0.0);
#endif
    return hit;
}
#endif

// The footprint's mean colour from its statistics; the AOVs: the base plane where the centre ray meets it,
// with the footprint's mean normal, feature id -1.
DetailHit detail_far(SurfaceFrame sf, vec4 duv) {
    // the paths' statistics, the pyramid's mixed in from FAR_PATHS_END cells (alone from FAR_PYRAMID_FULL,
    // or where the paths' job list would overflow); the pyramid's shadow share at every size
    float wp = smoothstep(FAR_PATHS_END, FAR_PYRAMID_FULL, footprint_cells(duv));
    vec4 A = vec4(0.0);
    vec4 B = vec4(0.0);
    float X = 0.0;  // the cross moment n_u n_v / n_h (the pyramid has none: 0)
    if (wp < 1.0 && !far_paths(sf, duv, A, B, X)) wp = 1.0;
    vec4 Ap;
    vec4 Bp;
    far_pyramid(sf, duv, Ap, Bp);
    A = vec4(mix(A.xy, Ap.xy, wp), Ap.z, mix(A.w, Ap.w, wp));
    B = mix(B, Bp, wp);
    X *= 1.0 - wp;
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
        vec3 mom = vec3(max(B.zw / af, vec2(0.0)), X / af);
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
            // (the moments' tensor times q)
            vec2 mq = vec2(mom.x * q.x + mom.z * q.y, mom.z * q.x + mom.y * q.y);
            vec3 mv = vec3(m.xy + mq, m.z + dot(m.xy, q)) / max(1.0 + dot(m.xy, q) / mz, 0.1);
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

#if VARIANT_FAR_PASS
// The far pass (render/renderer.py): drawn before the surface program where some footprint of the view can
// reach FAR_BLEND_FULL, it shades the fragments that the statistics alone shade there (detail_aa's
// detail_far, the same call) and discards the rest; the surface program's fragments then fail the depth
// test where it wrote. On llvmpipe a fragment pays for its whole program, the exact walk included, where
// only the far colour is used; a whole block of fragments failing the depth test skips it.
DetailHit detail_far_pass(SurfaceFrame sf, vec4 duv) {
    if (far_weight(duv) < 1.0) {
        DetailHit hit;
        hit.discard_fragment = true;
        return hit;
    }
    return detail_far(sf, duv);
}
#endif
