// Ray / profile intervals of one element (Algorithm 2's projected facets), their span clips (the
// priorities of section 5.4 as docs/geometry.md defines them) and the special CSG of section 5.3:
// solid = (Base U Additions) \ Subtractions, first entry point along the ray.

// Array sizes: the scene's maximum, but at least ARRAY_FLOOR. Mesa lowers dynamically indexed *small*
// local arrays to chains of selects, which made the specialized variant (smaller arrays) 1.6x slower
// than the generic one on llvmpipe; loops are bounded by the actual counts either way.
#define ARRAY_FLOOR 16
#define HITS ((CONFIG_MAX_HITS > ARRAY_FLOOR ? CONFIG_MAX_HITS : ARRAY_FLOOR) + 2)
#if HAS_CSG
#define SEGS (CONFIG_MAX_LIST * HITS + 2)
#else
#define SEGS (HITS + 2)
#endif

uniform int u_point_limit;  // CONFIG_MAX_HITS - 1

// A scene with a sine perturbation takes the profile scale as linear along the ray (sigma_along), not
// constant: the local model is then exact for a taper, and right to second order for a sine, so point
// sampling's hits need far less probing (detail.glsl, Probe) and --aa's refinement settles sooner.
#define SIGMA_SLOPE (HAS_PERTURBATION && HAS_CURVED_PERTURBATION)

// Membership is tested this far (texture units) after a candidate entry point; subtractions are
// extended by as much before their start, so rounding never opens a gap between two abutting pieces.
const float T_EPS = 2e-6;

// A boundary of an interval has a facet: its info is the texture-space normal of the facet (any
// orientation) and the texel index of the element record it belongs to (-1: the base plane). The
// intervals carry a facet code instead (one float), and only the facets eval_cell returns are decoded
// (facet_info): on llvmpipe every write to and read from these arrays is split lane by lane, and with four
// floats a boundary point sampling took 1.2-1.4x as long on the letters and the sphere. A code is -1 (the base plane: info (0, 0, 1, -1)) or
// pos * FACET_STRIDE + kind, pos the element's position in the cell's list and kind the edge index of
// its profile (the edge from point kind to the next), or one of:
const float FACET_STRIDE = 4096.0;
const int FACET_ELEMENT_BASE = 4091;  // (0, 0, 1): the element's intervals clipped at h = 0
const int FACET_SPAN_LO = 4092;       // the element's span clip at its lower end (Span.c0)
const int FACET_SPAN_HI = 4093;       // ... at its upper end (Span.c1)
const int FACET_WEDGE_LO = 4094;      // the subtraction wedge's sides: -N
const int FACET_WEDGE_HI = 4095;      // ... and N (N: the profile plane's x axis)

float facet_code(int pos, int kind) {
    return float(pos) * FACET_STRIDE + float(kind);
}

// Intervals of one element, two slots (an element and its cap), additions (A) and subtractions (S),
// with the facet codes at their ends.
int nA[2];
int nS[2];
vec2 rA[2 * HITS];
float rA0[2 * HITS];
float rA1[2 * HITS];
vec2 rS[2 * HITS];
float rS0[2 * HITS];
float rS1[2 * HITS];

// Accumulated over the cell: additions with the facet code of their start, subtractions with that of
// their end; the span clip infos of the cell's elements, two per list position.
int gA_n;
int gS_n;
vec2 gA[SEGS];
float gA_info[SEGS];
vec2 gS[SEGS];
float gS_info[SEGS];
vec4 gSpan[2 * CONFIG_MAX_LIST];

void push_raw(int slot, bool add, vec2 iv, float i0, float i1) {
    if (iv.x >= iv.y) return;
    if (add) {
        if (nA[slot] >= HITS) return;
        int k = slot * HITS + nA[slot]++;
        rA[k] = iv; rA0[k] = i0; rA1[k] = i1;
    } else {
        if (nS[slot] >= HITS) return;
        int k = slot * HITS + nS[slot]++;
        rS[k] = iv; rS0[k] = i0; rS1[k] = i1;
    }
}

// Intersect [iv] (with facet codes at its ends) with a clip range (with the clip planes' codes).
void clip_interval(inout vec2 iv, inout float i0, inout float i1, vec2 range, float c0, float c1) {
    if (range.x > iv.x) { iv.x = range.x; i0 = c0; }
    if (range.y < iv.y) { iv.y = range.y; i1 = c1; }
}

// The profile scale along the ray, sigma(t) = x + y t: first order about the frame's closest point, from
// sigma and slope (d sigma / ds there); (sigma, 0) without the slope model.
vec2 sigma_along(Frame f, float sigma, float slope, Ray r) {
#if SIGMA_SLOPE
    return vec2(sigma + slope * dot(r.o - f.c, f.T), slope * dot(r.d, f.T));
#else
    return vec2(sigma, 0.0);
#endif
}

// The largest profile scale over a range of the ray (the scale itself without the slope model).
float sigma_over(Frame f, float sigma, float slope, Ray r, vec2 range) {
#if SIGMA_SLOPE
    vec2 sl = sigma_along(f, sigma, slope, r);
    vec2 t = clamp(range, -1e3, 1e3);
    return max(sigma, max(sl.x + sl.y * t.x, sl.x + sl.y * t.y));
#else
    return sigma;
#endif
}

// Whether element e, in the frame f with profile scale sigma, can give the ray an interval that reaches
// into `range`: element_intervals' intervals all lie where the ray's line, in the profile plane, is in the
// profile's box (the wedge: anywhere above its mouth, inside the box's offsets), and push_global keeps
// only those reaching into the range (subtractions from 8 T_EPS before it). So: the line's part in the
// box against the range, with margins (1e-5 texture units, in the box and in t) far above the rounding
// of either computation. An element that fails has nothing to push.
// (profile_reaches_widened: the box widened across by `widen` more, for rays moved across by up to it)
bool profile_reaches_widened(Element e, Frame f, float sigma, Ray r, vec2 range, float widen) {
    if (sigma <= 1e-9) return false;  // as element_intervals: nothing
    const float M = 1e-5;
    vec4 head = data_texel(e.profile);
    vec4 box = vec4(data_texel(e.profile + 1).xy, head.zw);  // profile_box, its header read once
    vec2 N2 = vec2(-f.T.y, f.T.x);
    vec2 bx = sigma * box.xy + vec2(-M - widen, M + widen);
    vec2 bh = sigma * box.zw + vec2(-M, M);
#if HAS_PROTRUSION
    if (u_h_top > 0.0 && (int(head.y) & 8) != 0) bh.y = BIG;  // the wedge over the mouth
#endif
    vec2 t = vec2(range.x - 8.0 * T_EPS - M, range.y + M);
    t = slab_clip(t, dot(r.o - f.c, N2), dot(r.d, N2), bx);
    t = slab_clip(t, r.hA, r.hB, bh);
    return t.x <= t.y;
}

bool profile_reaches(Element e, Frame f, float sigma, Ray r, vec2 range) {
    return profile_reaches_widened(e, f, sigma, r, range, 0.0);
}

// All ray / profile intervals of element e (at position pos in the cell's list) in slot `slot`, in the
// frame f, with the profile scale sigma (perturbation_scale at f.s; slope: its derivative, used by the
// slope model only).
void element_intervals(int slot, Element e, int pos, Frame f, float sigma, float slope, Ray r) {
    nA[slot] = 0;
    nS[slot] = 0;
    if (sigma <= 1e-9) return;
    vec2 N2 = vec2(-f.T.y, f.T.x);
    float d0 = dot(r.o - f.c, N2);
    float dd = dot(r.d, N2);
    // the ray in the profile plane: P0 + t D; its normal nrm gives every vertex's side (the 1D position
    // of the vertex projected onto the base along the ray, relative to the ray's, scaled by hB)
    vec2 P0 = vec2(d0, r.hA);
    vec2 D = vec2(dd, r.hB);
    vec2 nrm = vec2(r.hB, -dd);
    float inv = 1.0 / max(dot(D, D), 1e-30);
    float t_base = abs(r.hB) > 1e-20 ? -r.hA / r.hB : BIG;
    float base_info = facet_code(pos, FACET_ELEMENT_BASE);
    // the vertices' scale, and the point the sides are taken from
    float vs = sigma;
    vec2 Q0 = P0;
    float mouth = 1.0;  // the mouth crossings' scale (below)
#if SIGMA_SLOPE
    // With sigma(t) = sl.x + sl.y t the ray's points in the unscaled profile's plane, P(t) / sigma(t),
    // lie on a line: through U1 = P(t1) / sigma(t1) (t1: the ray's nearest approach to the frame's
    // point), along W = sl.x D - sl.y P0. The sides and crossings are taken there against the unscaled
    // profile; a crossing X is at the t where P0 + t D = sigma(t) X, where sigma(t) > 0. Along the
    // part of the line where sigma > 0 the ray comes from outside the profile (from infinity, as sigma
    // falls to 0) where sl.y > 0, and goes out to it where sl.y < 0; it ends (t -> +-infinity) at
    // D / sl.y, inside the profile where the scale grows along the ray faster than the ray crosses it.
    // (an element without a slope keeps the constant scale's numbers exactly, as in every other variant)
    bool sloped = slope != 0.0;
    vec2 sl = sigma_along(f, sigma, slope, r);
    if (sloped) {
        float t1 = dot(f.c - r.o, r.d) / max(dot(r.d, r.d), 1e-30);
        float s1 = sl.x + sl.y * t1;
        if (s1 <= 1e-9) return;
        vs = 1.0;
        mouth = s1;  // the wedge keeps the scale at t1: it only cuts additions, which the probing checks
        Q0 = (P0 + t1 * D) / s1;
        vec2 W = sl.x * D - sl.y * P0;
        nrm = vec2(W.y, -W.x);
    }
#endif

    // the bound is a uniform (u_point_limit = CONFIG_MAX_HITS - 1, set by the renderer) rather than the
    // constant: with a small constant bound the compiler unrolls the facet loops (llvmpipe: 1.6x slower)
    int n = min(int(data_texel(e.profile).x), u_point_limit);
    float ct[HITS];
    float cn[HITS];  // the crossing's facet code
    int nc = 0;
#if HAS_PROTRUSION
    // the mouth's crossings (where the profile's open polyline crosses h = 0), for the wedge below
    float ox[HITS];
    int no = 0;
#endif
    // two points a texel (profile_point), each texel read once: point i + 1 is its texel's second when
    // i + 1 is odd
    vec4 pair = data_texel(e.profile + 2);
    vec2 first = vs * pair.xy;
    vec2 p = first;
    float sp = dot(p - Q0, nrm);
    for (int i = 0; i < n; ++i) {
        bool closing = i == n - 1;
        bool second = ((i + 1) & 1) != 0;
        if (!second && !closing) pair = data_texel(e.profile + 2 + ((i + 1) >> 1));
        vec2 q = closing ? first : vs * (second ? pair.zw : pair.xy);
#if HAS_PROTRUSION
        if (!closing && (p.y < 0.0) != (q.y < 0.0) && no < HITS) {
            float x = p.x + (q.x - p.x) * (-p.y) / (q.y - p.y);
            int j = no;
            while (j > 0 && ox[j - 1] > x) { ox[j] = ox[j - 1]; --j; }
            ox[j] = x;
            ++no;
        }
#endif
        float sq = dot(q - Q0, nrm);
        bool crosses = (sp >= 0.0) != (sq >= 0.0);
        vec2 X = p + (q - p) * (sp / (sp - sq));
        float t = closing && t_base < BIG ? t_base : dot(X - P0, D) * inv;
#if SIGMA_SLOPE
        if (sloped) {
            vec2 DX = D - sl.y * X;
            t = closing && t_base < BIG ? t_base : dot(sl.x * X - P0, DX) / max(dot(DX, DX), 1e-30);
            crosses = crosses && sl.x + sl.y * t > 0.0;
        }
#endif
        if (crosses && nc < HITS) {
            float n2 = facet_code(pos, i);  // (facet_info: the edge's normal)
            // insertion sort by t
            int j = nc;
            while (j > 0 && ct[j - 1] > t) { ct[j] = ct[j - 1]; cn[j] = cn[j - 1]; --j; }
            ct[j] = t;
            cn[j] = n2;
            ++nc;
        }
        p = q;
        sp = sq;
    }
#if SIGMA_SLOPE
    // an odd count: the line's end inside the profile (see above), the interval open towards it
    if (sloped && (nc & 1) != 0 && nc < HITS) {
        if (sl.y > 0.0) {
            ct[nc] = BIG;
            cn[nc] = base_info;
        } else {
            for (int j = nc; j > 0; --j) { ct[j] = ct[j - 1]; cn[j] = cn[j - 1]; }
            ct[0] = -BIG;
            cn[0] = base_info;
        }
        ++nc;
    }
#endif
    vec2 above = height_range(r, true);
    vec2 below = height_range(r, false);
    for (int k = 0; k + 1 < nc; k += 2) {
        vec2 iv = vec2(ct[k], ct[k + 1]);
        float i0 = cn[k];
        float i1 = cn[k + 1];
#if HAS_PROTRUSION
        if (u_h_top > 0.0) {  // (the generic variant on a scene without additions: nothing to add)
            vec2 a = iv; float a0 = i0; float a1 = i1;
            clip_interval(a, a0, a1, above, base_info, base_info);
            push_raw(slot, true, a, a0, a1);
        }
#endif
        vec2 s = iv; float s0 = i0; float s1 = i1;
        clip_interval(s, s0, s1, below, base_info, base_info);
        push_raw(slot, false, s, s0, s1);
    }
#if HAS_PROTRUSION
    // the subtraction wedge: above the base, over the groove's mouth O = { x : inside(x, 0-) }; it only
    // removes additions, so a scene without any (h_top = 0, the generic variant) skips it
    if (u_h_top <= 0.0) return;
    for (int k = 0; k + 1 < no; k += 2) {
        vec2 iv;
        float i0 = facet_code(pos, FACET_WEDGE_LO);
        float i1 = facet_code(pos, FACET_WEDGE_HI);
        if (abs(dd) < 1e-12) {
            iv = (d0 >= mouth * ox[k] && d0 <= mouth * ox[k + 1]) ? vec2(-BIG, BIG) : vec2(BIG, -BIG);
        } else {
            float ta = (mouth * ox[k] - d0) / dd;
            float tb = (mouth * ox[k + 1] - d0) / dd;
            iv = vec2(min(ta, tb), max(ta, tb));
        }
        clip_interval(iv, i0, i1, above, base_info, base_info);  // h >= 0
        push_raw(slot, false, iv, i0, i1);
    }
#endif
}

// The element's span along the ray: the clips at its two ends (docs/geometry.md), with the infos of
// the clip planes (their normals are horizontal). Returns (lo, hi); c0, c1 the infos at lo, hi.
// `beyond` gets, per end with a cap, the range past that end's normal line (else empty).
struct Span {
    vec2 range;
    vec4 c0;
    vec4 c1;
    vec2 beyond[2];
    int cap_rec[2];  // texel index of the cap element's record per end, -1 none
    int cap_pos[2];  // its position in the cell's list
};

void span_add(inout Span sp, vec2 hp, vec4 info_lo, vec4 info_hi) {
    if (hp.x > sp.range.x) { sp.range.x = hp.x; sp.c0 = info_lo; }
    if (hp.y < sp.range.y) { sp.range.y = hp.y; sp.c1 = info_hi; }
}

// keep dot(X - P, m) <= 0
void span_keep(inout Span sp, Ray r, vec2 P, vec2 m, int rec) {
    vec4 info = vec4(m, 0.0, float(rec));
    span_add(sp, halfplane(r, P, m), info, info);
}

Span element_span(Element e, int rec, int i, int count, int list[CONFIG_MAX_LIST], Ray r) {
    Span sp;
    sp.range = vec2(-BIG, BIG);
    sp.c0 = vec4(0.0, 0.0, 1.0, float(rec));
    sp.c1 = sp.c0;
    sp.beyond[0] = vec2(BIG, -BIG);
    sp.beyond[1] = vec2(BIG, -BIG);
    sp.cap_rec[0] = -1;
    sp.cap_rec[1] = -1;
    sp.cap_pos[0] = -1;
    sp.cap_pos[1] = -1;
    bool done[2] = bool[2](false, false);
#if HAS_CSG && (HAS_CORNER || HAS_INTERSECTED_END || HAS_CAPS)
    for (int w = 0; w < 2; ++w) {
        int q = w == 0 ? e.q1 : e.q2;
        int kind = rel_kind(q);
        if (kind == REL_NONE || count < 2) continue;
        int end = rel_end(q);
        int nb_pos = w == 0 ? (i == 0 ? count - 1 : i - 1) : (i + 1 == count ? 0 : i + 1);  // (no division)
        int nb = list[nb_pos];
        Element o = load_element(nb);
        vec2 E = end_point(e, end);
        // one branch per relation kind, each compiled only where the scene has it (the chain's shape
        // as before: an else-if chain compiles to faster code on llvmpipe than separate ifs)
        if (false) {
#if HAS_CORNER
        } else if (kind == REL_CORNER && !done[end]) {
            // miter: the line through the joint perpendicular to T_in + T_out; each keeps its side
            vec2 t_self = end_tangent(e, end);
            vec2 t_other = end_tangent(o, 1 - end);
            vec2 m = safe_normalize(t_self + t_other, t_self);
            span_keep(sp, r, E, end == 1 ? m : -m, rec);
            done[end] = true;
#endif
#if HAS_INTERSECTED_END
        } else if (kind == REL_TJUNCTION && rel_side(q) == SIDE_BOTH && !done[end]) {
            // intersected end: stop at the through element's centre line, keeping the body's side
            Frame fo = element_frame(o, E);
            vec2 No = vec2(-fo.T.y, fo.T.x);
#if HAS_QUADRATIC
            vec2 body = e.quad ? bezier(e, 0.5) : 0.5 * (e.p0 + e.p2);
#else
            vec2 body = 0.5 * (e.p0 + e.p2);
#endif
            float side = dot(body - fo.c, No);
            span_keep(sp, r, fo.c, side >= 0.0 ? -No : No, rec);
            done[end] = true;
#endif
#if HAS_CAPS
        } else if (kind == REL_CAP && rel_side(q) == SIDE_BOTH && !done[end] && o.cap) {
            vec2 out_t = end == 1 ? end_tangent(e, 1) : -end_tangent(e, 0);
            span_keep(sp, r, E, out_t, rec);
            sp.beyond[end] = halfplane(r, E, -out_t);
            sp.cap_rec[end] = nb;
            sp.cap_pos[end] = nb_pos;
            done[end] = true;
#endif
        }
    }
#endif
    // ends without a relation: the normal line at the end
    if (!done[0]) span_keep(sp, r, e.p0, -end_tangent(e, 0), rec);
    if (!done[1]) span_keep(sp, r, e.p2, end_tangent(e, 1), rec);
    return sp;
}

// Intervals are clipped to the cell's range; subtractions reach a little before it, so a subtraction
// that ends exactly on the cell's entry boundary still names the facet the ray enters the solid through.
void push_global(bool add, vec2 iv, float info, vec2 cell) {
    iv.x = max(iv.x, add ? cell.x : cell.x - 8.0 * T_EPS);
    iv.y = min(iv.y, cell.y);
    if (iv.x >= iv.y) return;
    if (add) {
        if (gA_n < SEGS) { gA[gA_n] = iv; gA_info[gA_n] = info; ++gA_n; }
    } else {
        if (gS_n < SEGS) { gS[gS_n] = iv; gS_info[gS_n] = info; ++gS_n; }
    }
}

// Push slot 0's intervals clipped to `range` (codes c0 / c1 at clipped ends).
void push_clipped(vec2 range, float c0, float c1, vec2 cell) {
    for (int k = 0; k < nA[0]; ++k) {
        vec2 iv = rA[k]; float i0 = rA0[k]; float i1 = rA1[k];
        clip_interval(iv, i0, i1, range, c0, c1);
        push_global(true, iv, i0, cell);
    }
    for (int k = 0; k < nS[0]; ++k) {
        vec2 iv = rS[k]; float i0 = rS0[k]; float i1 = rS1[k];
        clip_interval(iv, i0, i1, range, c0, c1);
        push_global(false, iv, i1, cell);
    }
}

#if HAS_CSG
// Beyond an isolated end: the element's (slot 0) intervals past the end, intersected with the cap
// element's (slot 1) of the same kind (addition with addition, subtraction with subtraction).
void push_capped(vec2 beyond, vec2 cell) {
    for (int pass = 0; pass < 2; ++pass) {
        bool add = pass == 0;
        int na = add ? nA[0] : nS[0];
        int nb = add ? nA[1] : nS[1];
        for (int a = 0; a < na; ++a) {
            vec2 ia = add ? rA[a] : rS[a];
            float a0 = add ? rA0[a] : rS0[a];
            float a1 = add ? rA1[a] : rS1[a];
            clip_interval(ia, a0, a1, beyond, a0, a1);
            if (ia.x >= ia.y) continue;
            for (int b = 0; b < nb; ++b) {
                int kb = HITS + b;
                vec2 ib = add ? rA[kb] : rS[kb];
                float b0 = add ? rA0[kb] : rS0[kb];
                float b1 = add ? rA1[kb] : rS1[kb];
                vec2 iv = ia; float i0 = a0; float i1 = a1;
                clip_interval(iv, i0, i1, ib, b0, b1);
                push_global(add, iv, add ? i0 : i1, cell);
            }
        }
    }
}
#endif

bool in_solid(float x) {
    bool inside = false;
    for (int k = 0; k < gA_n; ++k) {
        if (gA[k].x <= x && x < gA[k].y) { inside = true; break; }
    }
    if (!inside) return false;
    for (int k = 0; k < gS_n; ++k) {
        if (gS[k].x - T_EPS <= x && x < gS[k].y) return false;
    }
    return true;
}

// The first entry into the solid among the accumulated intervals: t (BIG if none) and its facet code.
float first_entry(float cell_start, out float info) {
    float best = BIG;
    info = -1.0;
    for (int k = 0; k < gA_n; ++k) {
        float c = gA[k].x;
        if (c < best && in_solid(c + T_EPS)) { best = c; info = gA_info[k]; }
    }
    for (int k = 0; k < gS_n; ++k) {
        float c = gS[k].y;  // ties: the subtraction's exit facet is the surface (an addition's start
                            // at the same point is a clipped piece)
        if (c <= best && in_solid(c + T_EPS)) { best = c; info = gS_info[k]; }
    }
    return best < BIG ? max(best, cell_start) : best;
}

// The facet code of the accumulated subtraction reaching farthest along the ray (or `keep` if none).
float last_subtraction(float keep) {
    float far = -BIG;
    for (int k = 0; k < gS_n; ++k) {
        if (gS[k].y > far) { far = gS[k].y; keep = gS_info[k]; }
    }
    return keep;
}

// The info of facet code `code` of the cell's evaluation, given the record, frame and profile scale of
// the element at the code's list position (as element_intervals had them): the same numbers
// element_intervals and element_span gave the boundary (the span clips' kept in gSpan).
vec4 facet_info(float code, int rec, Frame f, float sigma) {
    if (code < 0.0) return vec4(0.0, 0.0, 1.0, -1.0);
    int c = int(code);
    int pos = c / int(FACET_STRIDE);
    int kind = c - pos * int(FACET_STRIDE);
    vec3 Nx = vec3(-f.T.y, f.T.x, 0.0);  // the profile plane's x axis in texture space
    if (kind == FACET_ELEMENT_BASE) return vec4(0.0, 0.0, 1.0, float(rec));
    if (kind == FACET_SPAN_LO || kind == FACET_SPAN_HI) return gSpan[2 * pos + kind - FACET_SPAN_LO];
    if (kind == FACET_WEDGE_LO) return vec4(-Nx, float(rec));
    if (kind == FACET_WEDGE_HI) return vec4(Nx, float(rec));
    // a profile edge: its normal in the profile plane, as element_intervals (points as it read them)
    int profile = u_sections.x + int(data_texel(rec).g) % REF_LIMIT;  // load_element's e.profile
    int n = min(int(data_texel(profile).x), u_point_limit);
    vec2 p = sigma * profile_point(profile, kind);
    vec2 q = sigma * profile_point(profile, kind == n - 1 ? 0 : kind + 1);
    vec2 ed = q - p;
    vec2 n2 = vec2(-ed.y, ed.x);
    return vec4(normalize(n2.x * Nx + vec3(0.0, 0.0, n2.y)), float(rec));
}
