// Approximate antialiasing (section 5.7, docs/geometry.md "Antialiasing"): one walk of the grid along
// the pixel's centre ray carrying the pixel footprint (the parallelogram spanned by the UV derivatives
// at the mesh surface) and the part of it still to cover. Each cell the ray reaches is resolved by
//  - region sampling when it is isolated (one element, no relation): every visible facet of the
//    element's profile inside the footprint, weighted by its share of the footprint, with the lit part
//    of each found by re-projecting its delimiting points towards the light;
//  - supersampling otherwise (CSG: crossings, ends, corners, priorities): CONFIG_AA_SAMPLES parallel
//    rays at u_aa_offsets, evaluated in this cell as its elements are decoded.
// Region sampling removes its share of the footprint, supersampling the share of its samples that hit;
// what is left when the ray reaches the base is the base surface.
// Where the footprint covers more than a cell (VARIANT_FAR), the far-view pyramid is blended in by
// footprint size (detail_filtered.glsl); pixels whose footprint is all pyramid skip the walk.
// Included by detail.glsl when VARIANT_AA.

// (VARIANT_FAR: detail_filtered.glsl, included by detail.glsl before this file)

uniform vec2 u_aa_offsets[CONFIG_AA_SAMPLES];  // sub-pixel sample offsets in pixels, in (-0.5, 0.5)^2

// elements region-sampled once per pixel (an element is listed by every cell along the ray it covers)
const int AA_REGIONED = 4;

// --- the footprint across an element -----------------------------------------------------------------
// The offset of a footprint ray from the centre ray along the element's normal N2 is
// delta = a (duv.xy . N2) + b (duv.zw . N2), a, b uniform in (-1/2, 1/2): a trapezoid density. Its CDF
// weighs every visible piece by its share of the pixel (the box filter over the pixel, exactly, for a
// straight element and parallel rays).
struct Footprint {
    float lo;   // lowest offset (-s / 2)
    float s;    // total extent
    float a;    // the two uniform widths as fractions of s (a + b = 1)
    float b;
};

Footprint footprint_across(vec4 duv, vec2 N2) {
    float ex = abs(dot(duv.xy, N2));
    float ey = abs(dot(duv.zw, N2));
    Footprint f;
    f.s = max(ex + ey, 1e-9);
    float a = max(ex / f.s, 1e-3);
    float b = max(ey / f.s, 1e-3);
    f.a = a / (a + b);
    f.b = b / (a + b);
    f.lo = -0.5 * f.s;
    return f;
}

float ramp2(float z) {
    z = max(z, 0.0);
    return 0.5 * z * z;
}

// The share of the footprint's rays whose offset is below d.
float footprint_cdf(Footprint f, float d) {
    float z = clamp((d - f.lo) / f.s, 0.0, 1.0);
    float c = (ramp2(z) - ramp2(z - f.a) - ramp2(z - f.b) + ramp2(z - 1.0)) / (f.a * f.b);
    return clamp(c, 0.0, 1.0);
}

// --- the element's boundary seen along parallel lines (view rays or light rays) ------------------------
// In the element's profile plane, the boundary of its solid is the profile polyline plus the base line
// h = 0 outside the mouth (the offsets where the profile is below the base). Sheared along the ray
// direction, every ray becomes a point u on a line and the first boundary point it meets is the one of
// least key (view: the ray parameter t; light: -h). The shear is affine, so two facets cross only at
// shared vertices and the winner is constant between consecutive vertex / mouth coordinates.
// Slot 0: the view, slot 1: the light; HITS entries each.
float gE_u[2 * HITS];   // vertex coordinate
float gE_k[2 * HITS];   // vertex key
float gE_m[2 * HITS];   // mouth boundaries (sorted pairs)
float gE_base[2];       // the base line's key
int gE_n;               // profile points
int gE_nm;              // mouth boundaries

// The winning boundary piece at coordinate u: facet i (points i, i + 1), -1 the base, -2 none; its key.
int envelope_winner(int slot, float u, out float key) {
    int o = slot * HITS;
    int best = -2;
    key = BIG;
    for (int i = 0; i + 1 < gE_n; ++i) {
        float ua = gE_u[o + i];
        float ub = gE_u[o + i + 1];
        if (u < min(ua, ub) || u > max(ua, ub) || abs(ub - ua) < 1e-12) continue;
        float k = mix(gE_k[o + i], gE_k[o + i + 1], (u - ua) / (ub - ua));
        if (k < key) { key = k; best = i; }
    }
    bool in_mouth = false;
    for (int m = 0; m + 1 < gE_nm; m += 2) {
        if (u > gE_m[o + m] && u < gE_m[o + m + 1]) in_mouth = true;
    }
    if (!in_mouth && gE_base[slot] < key) { key = gE_base[slot]; best = -1; }
    return best;
}

// Sorted breakpoints of slot's envelope strictly inside (lo, hi), with lo and hi themselves.
float gB[2 * HITS + 4];
int envelope_breaks(int slot, float lo, float hi) {
    int o = slot * HITS;
    int nb = 0;
    gB[nb++] = lo;
    for (int pass = 0; pass < 2; ++pass) {
        int count = pass == 0 ? gE_n : gE_nm;
        for (int i = 0; i < count; ++i) {
            float x = pass == 0 ? gE_u[o + i] : gE_m[o + i];
            if (x <= lo || x >= hi || nb >= 2 * HITS + 3) continue;
            int j = nb;
            while (j > 1 && gB[j - 1] > x) { gB[j] = gB[j - 1]; --j; }
            gB[j] = x;
            ++nb;
        }
    }
    gB[nb++] = hi;
    return nb;
}

// The share of the light-coordinate range [ca, cb] where piece w (a facet, or -1 the base) is what the
// light meets first, as sub-ranges mapped back linearly onto view offsets [da, db] and weighed by fp.
float lit_share(int w, float ca, float cb, float da, float db, Footprint fp) {
    if (abs(cb - ca) < 1e-9) {
        float key;
        return envelope_winner(1, 0.5 * (ca + cb), key) == w
            ? footprint_cdf(fp, db) - footprint_cdf(fp, da) : 0.0;
    }
    bool flip = cb < ca;
    float lo = flip ? cb : ca;
    float hi = flip ? ca : cb;
    // gB is the caller's too: copy what this needs first
    int nb = envelope_breaks(1, lo, hi);
    float lit = 0.0;
    for (int k = 0; k + 1 < nb; ++k) {
        float x0 = gB[k];
        float x1 = gB[k + 1];
        if (x1 - x0 <= 0.0) continue;
        float key;
        if (envelope_winner(1, 0.5 * (x0 + x1), key) != w) continue;
        float f0 = (x0 - ca) / (cb - ca);
        float f1 = (x1 - ca) / (cb - ca);
        float d0 = mix(da, db, f0);
        float d1 = mix(da, db, f1);
        lit += abs(footprint_cdf(fp, max(d0, d1)) - footprint_cdf(fp, min(d0, d1)));
    }
    return lit;
}

// The pixel's largest contribution, for the AOVs.
struct Pick {
    float w;
    vec3 pos;
    vec4 info;
};

void pick_offer(inout Pick p, float w, vec3 pos, vec4 info) {
    if (w > p.w) { p.w = w; p.pos = pos; p.info = info; }
}

// Whether an end of element e (frame f at the centre ray's base crossing) is within the footprint's
// reach: the rays' travel down to the deepest point plus the footprint along T.
// Whether an end of element e (frame f at the centre ray's base crossing) is within the footprint's
// reach — the rays' travel down to the deepest point plus the footprint along T —, or, for a quadratic,
// the footprint is not that far inside the element's span (the normal lines at its ends, by which the
// spans of docs/geometry.md clip it; a line's closest point lies inside them): a quadratic folded back on
// itself, its control point beyond its end, keeps only what lies past its end's normal line.
bool end_within_reach(Element e, Frame f, Ray r, vec4 duv) {
    float reach = 0.5 * (abs(dot(duv.xy, f.T)) + abs(dot(duv.zw, f.T)))
                + length(r.d) * max((u_h_min - r.hA) / r.hB, 0.0);
    bool near = min(distance(f.c, e.p0), distance(f.c, e.p2)) <= reach;
#if HAS_QUADRATIC
    if (e.quad) {
        // the footprint's points lie up to `size` across from f.c: their distance to a normal line
        // differs from f.c's by up to size |N . T_end|
        vec2 N2 = vec2(-f.T.y, f.T.x);
        vec4 box = perturbation_scale(e.perturbation, f.s) * profile_box(e.profile);
        float size = max(abs(box.x), abs(box.y)) + 0.5 * (abs(dot(duv.xy, N2)) + abs(dot(duv.zw, N2)));
        vec2 t0 = end_tangent(e, 0);
        vec2 t1 = end_tangent(e, 1);
        near = near || dot(f.c - e.p0, t0) <= reach + size * abs(dot(N2, t0))
                    || dot(e.p2 - f.c, t1) <= reach + size * abs(dot(N2, t1));
    }
#endif
    return near;
}

// Region sampling (section 5.7) of the isolated element at texel rec, for the part of the footprint the
// centre ray's cell can resolve. Adds the weighted colours to acc (acc0: the same where another feature
// shadows the footprint's centre) and returns the share of the footprint resolved; -1 when region
// sampling does not apply here (the caller supersamples): a rising chord on a curved mesh, or an element
// end within the footprint's reach. ext: the visible point of the footprint's centre and the margin
// for its light ray (traced in detail_aa's job loop; margin < 0: none to trace, acc holds).
float region_sample(SurfaceFrame sf, int rec, CellRay cr, vec4 duv, inout vec3 acc, inout vec3 acc0,
                    inout Pick pick, out vec4 ext, out vec2 beyond) {
    ext = vec4(0.0, 0.0, 0.0, -1.0);
    beyond = vec2(0.0);
    Ray r = cr.r;
    if (r.hB > -1e-9) return -1.0;
    Element e = load_element(rec);
    float t_base = -r.hA / r.hB;
    vec2 xref = r.o + clamp(t_base, cr.t_in, min(cr.t_out, 0.5 * BIG)) * r.d;
    // the frame at the centre ray's base crossing, then (curved / perturbed elements) again at the
    // centre ray's visible point, as point sampling refines it
    float hl = max(sf.lt.z, 1e-9);
    Frame f;
    float sigma;
    vec2 N2;
    float d0;
    float dd;
    Footprint fp;
    float dl;
    float half_width;
    vec2 pts[HITS];
    int passes = 1;
#if HAS_QUADRATIC || HAS_PERTURBATION
    if (e.quad || e.perturbation >= 0) passes = 3;
#endif
    for (int pass = 0; pass < passes; ++pass) {
        f = element_frame(e, xref);
        if (pass == 0 && end_within_reach(e, f, r, duv)) return -1.0;
        sigma = perturbation_scale(e.perturbation, f.s);
        N2 = vec2(-f.T.y, f.T.x);
        d0 = dot(r.o - f.c, N2);
        dd = dot(r.d, N2);
        fp = footprint_across(duv, N2);
        // the light in the profile plane (travelling up towards it): dl across, hl up
        dl = dot(sf.lt.xy, N2);

        gE_n = sigma > 1e-9 ? min(int(data_texel(e.profile).x), u_point_limit + 1) : 0;
        half_width = 0.0;
        vec4 pair;
        for (int i = 0; i < gE_n; ++i) {
            if ((i & 1) == 0) pair = data_texel(e.profile + 2 + (i >> 1));  // profile_point, a texel once
            vec2 P = sigma * ((i & 1) == 0 ? pair.xy : pair.zw);
            pts[i] = P;
            half_width = max(half_width, abs(P.x));
            float t = (P.y - r.hA) / r.hB;
            gE_u[i] = P.x - d0 - dd * t;
            gE_k[i] = t;
            gE_u[HITS + i] = P.x - dl * P.y / hl;
            gE_k[HITS + i] = -P.y;
        }
        // the mouth: offsets where the profile dips below the base
        gE_nm = 0;
        for (int i = 0; i + 1 < gE_n; ++i) {
            vec2 p = pts[i];
            vec2 q = pts[i + 1];
            if ((p.y < 0.0) != (q.y < 0.0) && gE_nm < HITS) {
                float x = p.x + (q.x - p.x) * (-p.y) / (q.y - p.y);
                int j = gE_nm;
                while (j > 0 && gE_m[j - 1] > x) {
                    gE_m[j] = gE_m[j - 1];
                    gE_m[HITS + j] = gE_m[HITS + j - 1];
                    --j;
                }
                gE_m[j] = x;
                gE_m[HITS + j] = x;
                ++gE_nm;
            }
        }
        for (int m = 0; m < gE_nm; ++m) gE_m[m] -= d0 + dd * t_base;  // view coordinate of a base point
        gE_base[0] = t_base;
        gE_base[1] = 0.0;
        if (pass + 1 < passes) {
            float key;
            if (envelope_winner(0, 0.0, key) < 0) break;  // the centre sees the base: its frame stands
            vec2 x2 = r.o + key * r.d;
            if (distance(x2, xref) < 1e-7) break;
            xref = x2;
        }
    }

    float lo = fp.lo;
    float hi = fp.lo + fp.s;
    // shadows other features cast (its own are found in the profile plane below): the visible point of
    // the footprint's centre traced towards the light, once for the whole footprint. None can fall where
    // nothing rises above the base and the surface does not bend up towards the light: the solid is then
    // the base less subtractions, and a light ray that leaves the element's profile upwards meets nothing
#if VARIANT_SHADOWS
    if (u_h_top > 0.0 || sf.kappa_l < 0.0) {
        float key;
        int w = envelope_winner(0, 0.0, key);
        if (w != -2 && key <= cr.t_out + 1e-6) {
            ext = vec4(r.o + key * r.d, r.hA + r.hB * key, fp.s + 0.1 * half_width);
        }
    }
#endif
    Material m_el = load_material(e.material);
    Material m_base = base_material();
    vec3 Nx = vec3(N2, 0.0);
    float resolved = 0.0;
    int nb = envelope_breaks(0, lo, hi);
    float br[2 * HITS + 4];
    for (int k = 0; k < nb; ++k) br[k] = gB[k];
    for (int k = 0; k + 1 < nb; ++k) {
        float a = br[k];
        float b = br[k + 1];
        if (b - a <= 0.0) continue;
        float key;
        int w = envelope_winner(0, 0.5 * (a + b), key);
        if (w == -2) continue;
        if (w == -1 && key > cr.t_out + 1e-6) {
            // the base beyond this cell: not resolved here, but the element's own shadow on it is known:
            // its share of the footprint and the part of that the light meets first (the base event's)
#if VARIANT_SHADOWS && HAS_PROTRUSION
            // (only an element that rises above the base can shadow it; a scene without one skips this)
            float sb = u_h_top > 0.0 ? footprint_cdf(fp, b) - footprint_cdf(fp, a) : 0.0;
            if (sb > 0.0) {
                float ca = d0 + a + dd * t_base;
                float cb = d0 + b + dd * t_base;
                beyond += vec2(sb, sf.lt.z > 0.0 ? lit_share(-1, ca, cb, a, b, fp) : 0.0);
            }
#endif
            continue;
        }
        float share = footprint_cdf(fp, b) - footprint_cdf(fp, a);
        if (share <= 0.0) continue;
        vec3 nt = vec3(0.0, 0.0, 1.0);
        Material mat = m_base;
        // the piece's ends on the boundary, in the profile plane (x across, h)
        float ka;
        float kb;
        if (w >= 0) {
            vec2 ed = pts[w + 1] - pts[w];
            nt = normalize(-ed.y * Nx + vec3(0.0, 0.0, ed.x));
            if (dot(nt, sf.dir) > 0.0) nt = -nt;
            mat = m_el;
            float ua = gE_u[w];
            float ub = gE_u[w + 1];
            ka = mix(gE_k[w], gE_k[w + 1], (a - ua) / (ub - ua));
            kb = mix(gE_k[w], gE_k[w + 1], (b - ua) / (ub - ua));
        } else {
            ka = t_base;
            kb = t_base;
        }
        vec2 Xa = vec2(d0 + a + dd * ka, r.hA + r.hB * ka);
        vec2 Xb = vec2(d0 + b + dd * kb, r.hA + r.hB * kb);
        float lit_part = share;
        float lit0 = share;  // in another feature's shadow
#if VARIANT_SHADOWS
        if (sf.lt.z <= 0.0) {
            lit_part = 0.0;
            lit0 = 0.0;
        } else {
            // the delimiting points re-projected towards the light: the part of the piece the light meets
            // first, in the element's own profile plane
            float ca = Xa.x - dl * Xa.y / hl;
            float cb = Xb.x - dl * Xb.y / hl;
            lit_part = lit_share(w, ca, cb, a, b, fp);
            lit0 = lit_part * 0.0;
        }
#endif
        vec3 nw = world_normal(sf, nt);
        vec3 c_lit = blinn_phong(mat, nw, sf.l, sf.view, 1.0);
        vec3 c_dark = blinn_phong(mat, nw, sf.l, sf.view, 0.0);
        acc += lit_part * c_lit + (share - min(lit_part, share)) * c_dark;
        acc0 += lit0 * c_lit + (share - min(lit0, share)) * c_dark;
        resolved += share;
        float km = 0.5 * (ka + kb);
        vec3 pos = vec3(r.o + 0.5 * (a + b) * N2 + km * r.d, r.hA + r.hB * km);
        pick_offer(pick, share, pos, vec4(nt, w >= 0 ? float(rec) : -1.0));
    }
    return resolved;
}

// A cell of several elements (or relations) can still hold a single feature for this footprint: the
// record of its one (non-cap) element whose profile box the footprint's rays can reach, -1 when none can
// (the footprint meets the base plane here, if anything), -2 when several can (the cell is supersampled).
// The rays are tested from the cell's entry down to the deepest point (region sampling takes facets at
// any depth), against profile_reaches' box widened by the footprint's half extent across the element,
// the frame taken where region sampling takes it. A quadratic's box is widened by as much more as the
// curve can leave its tangent there over the rays' travel (half its greatest curvature times the travel
// squared), and a perturbed element, whose width changes along it, always counts as reaching.
int footprint_single(SurfaceFrame sf, vec4 c, CellRay cr, vec4 duv) {
    Ray r = cr.r;
    if (r.hB > -1e-9) return -2;  // a rising chord (curved mesh): region sampling would refuse it
    float t_base = -r.hA / r.hB;
    vec2 xref = r.o + clamp(t_base, cr.t_in, min(cr.t_out, 0.5 * BIG)) * r.d;
    vec2 range = vec2(cr.t_in, max(cr.t_out, (u_h_min - r.hA) / r.hB));
    int count = min(int(c.g), CONFIG_MAX_LIST);
    int k = int(c.r);
    int one = -1;
    int n = 0;
    for (int i = 0; i < count && n < 2; ++i) {
        Element e = load_element(k);
        if (!e.cap) {
            bool reach = e.perturbation >= 0;
            Frame f = element_frame(e, xref);
            if (!reach) {
                vec2 N2 = vec2(-f.T.y, f.T.x);
                float wide = 0.5 * (abs(dot(duv.xy, N2)) + abs(dot(duv.zw, N2)));
#if HAS_QUADRATIC
                if (e.quad) {
                    // greatest curvature |a x (b - a)| / (2 |v|^3) where the speed |v| = |B'/2| is least
                    vec2 a = e.p1 - e.p0;
                    vec2 ba = e.p2 - e.p1 - a;
                    float tv = dot(ba, ba) > 1e-20 ? clamp(-dot(a, ba) / dot(ba, ba), 0.0, 1.0) : 0.0;
                    float lv = length(a + tv * ba);
                    float kappa = abs(a.x * ba.y - a.y * ba.x) / max(2.0 * lv * lv * lv, 1e-30);
                    float travel = length(r.d) * (range.y - range.x)
                                 + 0.5 * (abs(dot(duv.xy, f.T)) + abs(dot(duv.zw, f.T)));
                    wide += 0.5 * kappa * travel * travel;
                }
#endif
                // the footprint's rays, in the profile plane, are the centre ray's moved by up to `wide`
                // across: the box widened by as much on both sides, tested against the centre ray
                float sigma = perturbation_scale(e.perturbation, f.s);
                reach = profile_reaches_widened(e, f, sigma, r, range, wide);
#if VARIANT_SHADOWS
                // nor may it shadow the footprint: the light rays from the centre ray's part in range,
                // seen along the light in the profile plane (u = x - dl h / hl, region_sample's map),
                // against its box's. A profile below the base casts none (a light ray that leaves the
                // footprint's element upwards stays above h = 0), unless its wedge cuts a protrusion
                vec4 box = sigma * profile_box(e.profile);
#if HAS_PROTRUSION
                if (u_h_top > 0.0 && (int(data_texel(e.profile).y) & 8) != 0) reach = true;
#endif
                if (!reach && sf.lt.z > 0.0 && box.w > 0.0) {
                    float dl = dot(sf.lt.xy, N2) / sf.lt.z;
                    // the box's corners seen along the light: (min_x, max_x) less dl times its heights
                    vec2 ub = vec2(box.x - max(dl * box.z, dl * box.w), box.y - min(dl * box.z, dl * box.w));
                    float d_in = dot(r.o + range.x * r.d - f.c, N2);
                    float d_out = dot(r.o + range.y * r.d - f.c, N2);
                    float u_in = d_in - dl * (r.hA + r.hB * range.x);
                    float u_out = d_out - dl * (r.hA + r.hB * range.y);
                    reach = max(u_in, u_out) + wide + 1e-5 >= ub.x && min(u_in, u_out) - wide - 1e-5 <= ub.y;
                }
#endif
            }
            if (reach) {
                // (region sampling would refuse an element with an end within reach)
                one = n == 0 && !end_within_reach(e, f, r, duv) ? k : -2;
                ++n;
            }
        }
        k += e.quad ? 3 : 2;
    }
    return one;
}

// Whether the centre ray crosses the base plane h = 0 within the cell, and where (pos).
bool base_crossing(SurfaceFrame sf, CellRay cr, out vec3 pos) {
    vec2 bt = height_range(cr.r, false);
    float tb = max(bt.x, cr.t_in);
    pos = vec3(sf.uv + tb * sf.dir.xy, cr.r.hA + cr.r.hB * tb);
    return bt.x < cr.t_out && bt.y > cr.t_in;
}

// --- the contributions, their light rays traced after the walk ------------------------------------------
// The walk records each contribution to the colour (an event: its weight, and a region's two colours or
// a supersampled cell's samples) and the light rays they need (queries); a flush traces every query (in
// detail_aa's job loop, the one copy of the cell evaluation: a group's lanes trace their queries side by
// side), then aa_sum adds the events up in the walk's order (the sums of a colour computed in place). The
// walk pauses for a flush when the next cell might not fit.
const int AA_EVENTS = CONFIG_AA_SAMPLES + 4;
const int AA_QUERIES = 2 * CONFIG_AA_SAMPLES + 4;
float gEv_w[AA_EVENTS];     // weight
vec3 gEv_c1[AA_EVENTS];     // region: colour lit (or with no query)
vec3 gEv_c0[AA_EVENTS];     // region: colour in another feature's shadow
int gEv_q0[AA_EVENTS];      // first query
int gEv_q1[AA_EVENTS];      // region: -1; samples: one past the last query
int gEv_n;
vec3 gQ_pos[AA_QUERIES];    // visible point
vec4 gQ_info[AA_QUERIES];   // its facet info (a region: (0, 0, 0, record))
float gQ_margin[AA_QUERIES]; // a region's margin; -1 a sample (shadow_lit's test)
float gQ_lit[AA_QUERIES];
int gQ_n;

void aa_query(vec3 pos, vec4 info, float margin) {
    gQ_pos[gQ_n] = pos;
    gQ_info[gQ_n] = info;
    gQ_margin[gQ_n] = margin;
    ++gQ_n;
}

// The base event's lit share where it follows a region-sampled protruding element: that element's own
// shadow on the base beyond its cell, over the footprint (1: none known)
float gBaseLit;

// Whether query q's answer is known without tracing (then in lit).
bool aa_known(SurfaceFrame sf, int q, out float lit) {
#if HAS_PROTRUSION
    if (gQ_margin[q] < -2.5) {
        bool known = shadow_known(sf, gQ_pos[q], gQ_info[q], lit);
        lit *= gBaseLit;
        return known;
    }
#endif
    if (gQ_margin[q] < 0.0) return shadow_known(sf, gQ_pos[q], gQ_info[q], lit);
    lit = 1.0;
    if (sf.lt.z <= 0.0) {
        lit = 0.0;
        return true;
    }
    return top_sees_light(sf, gQ_pos[q]);
}

// Query q's answer from the trace sh of its light ray: a sample as shadow_lit; a region's centre is
// outside another feature's shadow unless the light meets another element first (a hit within the
// margin of the point is the point's own surface: its position comes from the element's straight
// approximation, the trace's from the refined curve).
float aa_verdict(Trace sh, int q) {
    vec3 pos = gQ_pos[q];
#if HAS_PROTRUSION
    if (gQ_margin[q] < -2.5) {
        // the base after a region: lit, or shadowed by that region's element, is its share; shadowed by
        // another element, none
        int region = int(-3.0 - gQ_margin[q] + 0.5);
        bool other = shadow_verdict(sh, pos, gQ_info[q]) < 0.5 && int(sh.info.w) != region;
        return other ? 0.0 : gBaseLit;
    }
#endif
    if (gQ_margin[q] < 0.0) return shadow_verdict(sh, pos, gQ_info[q]);
    float tol = 2e-5 + 2e-3 / float(max(u_grid_size.x, u_grid_size.y));
    int other = int(sh.info.w);
    int rec = int(gQ_info[q].w);
    return (sh.found && other >= 0 && other != rec && distance(sh.pos, pos) > tol + gQ_margin[q]) ? 0.0 : 1.0;
}

// Add the events to acc in order (their queries answered in gQ_lit), and empty both lists.
void aa_sum(SurfaceFrame sf, inout vec3 acc) {
    for (int e = 0; e < gEv_n; ++e) {
        vec3 part = gEv_c1[e];
        if (gEv_q1[e] < 0) {
            if (gEv_q0[e] >= 0 && gQ_lit[gEv_q0[e]] < 0.5) part = gEv_c0[e];
        } else {
            part = vec3(0.0);
            for (int q = gEv_q0[e]; q < gEv_q1[e]; ++q) part += shade_point(sf, gQ_pos[q], gQ_info[q], gQ_lit[q]).color;
        }
        acc += gEv_w[e] * part;
    }
    gEv_n = 0;
    gQ_n = 0;
}

// The antialiased colour of the fragment from the walk; the AOVs are those of its largest contribution.
DetailHit detail_aa_exact(SurfaceFrame sf, vec4 duv) {
    Walk w = walk_begin(sf.uv, u_h_top, sf.dir, sf.kappa_dir);
    float remain = 1.0;       // the share of the footprint still to cover
    vec3 acc = vec3(0.0);
    Pick pick;
    pick.w = -1.0;
    pick.pos = vec3(sf.uv, u_h_top);
    pick.info = vec4(0.0, 0.0, 1.0, -1.0);
    int regioned[AA_REGIONED] = int[AA_REGIONED](-1, -1, -1, -1);
    int n_regioned = 0;
    bool reached = false;     // the centre ray reached the base: what is left is the base surface
    vec3 end_pos = vec3(sf.uv, 0.0);
#if VARIANT_SHADOWS
    gEv_n = 0;
    gQ_n = 0;
#endif
    // The walk resolves the cells its centre ray meets by region sampling; at the first cell that needs
    // CSG it stops, and CONFIG_AA_SAMPLES rays spread over the footprint carry what is left, each traced
    // on from that cell through the walk's cells as point sampling traces. Then the job loop traces those
    // rays and every query's light ray, one cell evaluation a step: the shader's one copy of the cell
    // evaluation (cell_first_hit), which on llvmpipe (a SIMD machine that masks branches) costs its frame
    // wherever it sits in a loop, even where no lane runs it. The walk's loops are nested as the
    // point-sampling trace's: the inner one walks on, cheaply, to the next cell whose element has to be
    // resolved (an empty or already resolved cell's base plane is tested on the way); the outer one
    // resolves it. The walk pauses for the job loop when its lists are full (once, normally; without
    // shadows the colours are added in place and it never pauses).
    int it = 0;  // cells walked
    bool sample_cell = false;
    int base_region = -1;  // the last region-sampled protruding element with base beyond its cell
#if VARIANT_SHADOWS
    gBaseLit = 1.0;
#endif
    for (int round = 0; round <= CONFIG_MAX_STEPS + 1; ++round) {
        bool full = false;
        while (!sample_cell && it < CONFIG_MAX_STEPS && remain > 1e-4) {
#if VARIANT_SHADOWS
            // room for this cell's event and the base's (or the samples')
            if (gEv_n + 2 > AA_EVENTS || gQ_n + CONFIG_AA_SAMPLES + 1 > AA_QUERIES) {
                full = true;
                break;
            }
#endif
            CellRay cr;
            vec4 c;
            bool resolve = false;
            bool isolated = false;
            int rec = -1;
            for (; it < CONFIG_MAX_STEPS; ++it) {
                cr = walk_cell(w);
                if (cr.left) break;
                if (walk_below(cr)) {
                    // below everything: what is left met the base plane (on the cell's chord)
                    float tb = abs(cr.r.hB) > 1e-20 ? -cr.r.hA / cr.r.hB : cr.t_in;
                    reached = true;
                    end_pos = vec3(sf.uv + tb * sf.dir.xy, 0.0);
                    break;
                }
                c = cr.inside ? grid_cell(w.cell) : vec4(0.0);
                if (walk_reaches(cr, c)) {
                    isolated = c.g >= 0.5 && (int(c.a) & CELL_ISOLATED) != 0;
                    rec = int(c.r);
                    bool seen = false;
                    for (int q = 0; isolated && q < n_regioned; ++q) seen = seen || regioned[q] == rec;
                    if (c.g >= 0.5 && !seen) {
                        resolve = true;
                        break;
                    }
                    // an empty cell, or one whose element was resolved where it was first met: the rest
                    // of the footprint meets the base plane here, if the ray does
                    vec3 pos;
                    if (base_crossing(sf, cr, pos)) {
                        reached = true;
                        end_pos = pos;
                        break;
                    }
                }
                if (!cr.inside) break;
                walk_next(w, cr);
            }
            if (!resolve) break;
            if (!isolated) {
                // a cell of several elements may hold one feature for this footprint: region-sampled
                // as an isolated cell; none: the base plane, as an empty cell
                int one = footprint_single(sf, c, cr, duv);
                if (one != -2) {
                    bool seen = one == -1;
                    for (int q = 0; q < n_regioned; ++q) seen = seen || regioned[q] == one;
                    if (seen) {
                        vec3 pos;
                        if (base_crossing(sf, cr, pos)) {
                            reached = true;
                            end_pos = pos;
                            break;
                        }
                        walk_next(w, cr);
                        ++it;
                        continue;
                    }
                    isolated = true;
                    rec = one;
                }
            }
            float got = -1.0;
            // (an element region-sampled once per pixel: with the list of them full, supersampled)
            if (isolated && n_regioned < AA_REGIONED) {
                vec3 part = vec3(0.0);
                vec3 part0 = vec3(0.0);
                vec4 ext;
                vec2 beyond;
                got = region_sample(sf, rec, cr, duv, part, part0, pick, ext, beyond);
#if VARIANT_SHADOWS && HAS_PROTRUSION
                if (got >= 0.0 && beyond.x > 1e-9) {
                    gBaseLit = clamp(beyond.y / beyond.x, 0.0, 1.0);
                    base_region = rec;
                }
#endif
                if (got >= 0.0) {
#if VARIANT_SHADOWS
                    gEv_w[gEv_n] = remain;
                    gEv_c1[gEv_n] = part;
                    gEv_c0[gEv_n] = part0;
                    gEv_q0[gEv_n] = ext.w >= 0.0 ? gQ_n : -1;
                    gEv_q1[gEv_n] = -1;
                    ++gEv_n;
                    if (ext.w >= 0.0) aa_query(ext.xyz, vec4(0.0, 0.0, 0.0, float(rec)), ext.w);
#else
                    acc += remain * part;  // (no shadows: nothing to trace, added in place)
#endif
                    remain *= max(1.0 - got, 0.0);
                    regioned[n_regioned++] = rec;
                }
            }
            if (got < 0.0) {
                sample_cell = true;  // (the walk stays at this cell: the samples start in it)
                break;
            }
            walk_next(w, cr);  // (a cell with elements is inside the grid)
            ++it;
        }
        bool over = !full;
        if (over && !sample_cell && reached && remain > 1e-4) {
            // the base surface takes what is left
            vec4 base = vec4(0.0, 0.0, 1.0, -1.0);
#if VARIANT_SHADOWS
            gEv_w[gEv_n] = remain;
            gEv_q0[gEv_n] = gQ_n;
            gEv_q1[gEv_n] = gQ_n + 1;
            ++gEv_n;
            aa_query(end_pos, base, base_region >= 0 ? -3.0 - float(base_region) : -1.0);
#else
            acc += remain * shade_point(sf, end_pos, base, 1.0).color;
#endif
            pick_offer(pick, remain, end_pos, base);
            remain = 0.0;
        }
        // The jobs, one cell evaluation a step: the samples' rays (sample k: the walk's ray moved by its
        // offset, walked from the walk's cell on), then every query's light ray (the queries whose answer
        // is known answered on the way). Each step evaluates the cell a trace stopped at, then walks on:
        // that trace to its next cell, or, where it is over, the next jobs' until one stops at a cell.
        // A trace that ends in its walk takes no step of its own (on llvmpipe a step runs the whole
        // masked cell evaluation for any lane that only walks).
        int k = 0;
        int hits = 0;
        int q0 = gQ_n;
        float share = remain / float(CONFIG_AA_SAMPLES);
        vec3 part = vec3(0.0);
        int q = 0;
        bool tracing = false;
        int steps = 0;
        Tracer t;
        bool pending = false;  // t stopped at a cell to evaluate (tcr, tc)
        CellRay tcr;
        vec4 tc;
        for (int job = 0; job < (CONFIG_AA_SAMPLES + AA_QUERIES) * (CONFIG_MAX_STEPS + 2); ++job) {
            if (pending) {
                vec4 info;
                float th = cell_first_hit(tc, tcr.r, tcr.t_in, tcr.t_out, t.w.dir, false, t.last_sub, info);
                tracer_hit(t, tcr, th, info);
                ++steps;
                pending = false;
            }
            for (int leg = 0; leg <= CONFIG_AA_SAMPLES + AA_QUERIES; ++leg) {
                if (tracing && !t.done && steps <= CONFIG_MAX_STEPS && tracer_walk(t, tcr, tc)) {
                    pending = true;
                    break;
                }
                if (tracing) {
                    // the trace is over
                    if (sample_cell && k < CONFIG_AA_SAMPLES) {
                        if (t.tr.found) {
#if VARIANT_SHADOWS
                            aa_query(t.tr.pos, t.tr.info, -1.0);
#else
                            part += shade_point(sf, t.tr.pos, t.tr.info, 1.0).color;
#endif
                            ++hits;
                            pick_offer(pick, share, t.tr.pos, t.tr.info);
                        }
                        ++k;
                    }
#if VARIANT_SHADOWS
                    else {
                        gQ_lit[q] = aa_verdict(t.tr, q);
                        ++q;
                    }
#endif
                    tracing = false;
                }
                // the next job
                if (sample_cell && k < CONFIG_AA_SAMPLES) {
                    vec2 o = u_aa_offsets[k];
                    Walk wk = w;
                    wk.uv0 += o.x * duv.xy + o.y * duv.zw;
                    t = tracer_on(wk, it);
                    tracing = true;
                    steps = 0;
                } else {
#if VARIANT_SHADOWS
                    while (!tracing && q < gQ_n) {
                        float lit;
                        if (aa_known(sf, q, lit)) {
                            gQ_lit[q++] = lit;
                        } else {
                            t = tracer_begin(shadow_start(sf, gQ_pos[q]), u_h_top, -sf.lt, sf.kappa_l);
                            tracing = true;
                            steps = 0;
                        }
                    }
#endif
                    if (!tracing) break;
                }
            }
            if (!pending) break;
        }
        if (sample_cell && hits > 0) {
#if VARIANT_SHADOWS
            gEv_w[gEv_n] = share;
            gEv_q0[gEv_n] = q0;
            gEv_q1[gEv_n] = q0 + hits;
            ++gEv_n;
#else
            acc += share * part;
#endif
            remain *= float(CONFIG_AA_SAMPLES - hits) / float(CONFIG_AA_SAMPLES);
        }
#if VARIANT_SHADOWS
        aa_sum(sf, acc);
#endif
        if (over) break;
    }
    DetailHit hit;
    hit.discard_fragment = false;
    if (pick.w < 0.0) {
        hit.discard_fragment = true;  // curved mesh: the ray left the surface before meeting anything
        return hit;
    }
    hit = shade_point(sf, pick.pos, pick.info, 1.0);
    hit.color = acc / max(1.0 - remain, 1e-6);
    return hit;
}

// The antialiased colour of the fragment: the walk's, and where the footprint is wide the far-view
// pyramid's blended in (all of it from far_weight 1 on, where the walk is skipped). detail_far has one
// call: on llvmpipe a second inlined copy costs its time even where no lane runs it.
DetailHit detail_aa(SurfaceFrame sf, vec4 duv) {
#if VARIANT_FAR
#if CONFIG_FAR_STATS
    return far_stats_hit(sf, duv);
#endif
    float far_w = far_weight(duv);
    DetailHit hit;
    if (far_w < 1.0) {
        hit = detail_aa_exact(sf, duv);
        if (hit.discard_fragment) return hit;
    }
    if (far_w > 0.0) {
        DetailHit far = detail_far(sf, duv);
        if (far_w >= 1.0) hit = far;
        else hit.color = mix(hit.color, far.color, far_w);
    }
    return hit;
#else
    return detail_aa_exact(sf, duv);
#endif
}
