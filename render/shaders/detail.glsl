// Path-based surface detail (Bosch & Patow, section 5): the grid walk of Algorithm 1, the cell
// evaluation of Algorithms 2-3 (detail_csg.glsl), shadows (section 5.6) and curvature tracking.
// Included by surface.glsl's fragment stage when HAS_DETAIL.

#include "detail_data.glsl"
#include "detail_geometry.glsl"
#include "detail_csg.glsl"

struct DetailHit {
    bool discard_fragment;
    vec3 color;
    float height;
    int feature;
    vec3 world;
    vec3 world_normal;
    vec3 texture_normal;
};

// probing of sine-perturbed hits (Probe) in point-sampling variants only: --aa approximates
// the pixel anyway, and its variants would compile the probing into every trace they inline
#define PROBE_PERTURBED (HAS_PERTURBATION && HAS_CURVED_PERTURBATION && !VARIANT_AA)

// passes of frame refinement for quadratic / perturbed elements (1 = frames at the hit once)
const int REFINE_PASSES = 4;
// pieces per grid cell of ray length for cells with curved / perturbed elements
const int PIECES_PER_CELL = 4;
// the steps of cell_first_hit's loop, and a bound on its evaluations (a safety net: pieces x (first
// evaluation + refinement passes + probing steps) stays below it)
const int STEP_PIECE = 0;
const int STEP_REFINE = 1;
const int STEP_PROBE = 2;
const int MAX_CELL_EVALS = 4 * PIECES_PER_CELL * (1 + 2 * REFINE_PASSES + 20);

// whether a cell lists a quadratic or a perturbed element
bool cell_needs_refine(vec4 cell) {
    int k = int(cell.r);
    int count = min(int(cell.g), CONFIG_MAX_LIST);
    for (int i = 0; i < count; ++i) {
        int flags = int(data_texel(k).r);
        if ((flags & 1) != 0 || (flags >> 12) != 0) return true;
        k += (flags & 1) != 0 ? 3 : 2;
    }
    return false;
}

#if PROBE_PERTURBED
// whether a cell lists an element whose perturbation bends along its length (a sine): the locally
// straight model, with sigma constant, is right to first order, so a taper (and a sampled perturbation,
// linear between its samples) settles on the true hit; a sine's curvature needs the probing below
bool cell_has_curved_perturbation(vec4 cell) {
    int k = int(cell.r);
    int count = min(int(cell.g), CONFIG_MAX_LIST);
    for (int i = 0; i < count; ++i) {
        int flags = int(data_texel(k).r);
        int pert = (flags >> 12) & 4095;  // as load_element
        if (pert > 0 && int(data_texel(u_sections.z + pert - 1).x) == 2) return true;
        k += record_length(k);
    }
    return false;
}
#endif

struct Trace {
    bool found;    // false: the ray left the surface (curved meshes) before reaching anything
    float t;
    vec3 pos;      // (u, v, h)
    vec4 info;     // facet normal (texture space, any orientation), element record texel (-1 base)
};

// Evaluate the elements of one cell over [ta, tb] of ray r; xref: where the frames are taken. info: the
// entry's facet (the base's without an entry); without an entry, last: the facet of the subtraction
// reaching farthest, if any (has_last).
float eval_cell(vec4 cell, Ray r, float ta, float tb, vec2 xref, out vec4 info, out bool refine,
                out vec4 last, out bool has_last) {
    gA_n = 0;
    gS_n = 0;
    refine = false;
    vec2 range = vec2(ta, tb);
    // Base = { h < 0 } is solid until subtracted
    vec2 base = height_range(r, false);
    push_global(true, base, -1.0, range);
    int count = min(int(cell.g), CONFIG_MAX_LIST);
    int list[CONFIG_MAX_LIST];
    // Every listed element's frame and profile scale first, and whether it can reach the ray over the
    // range at all (profile_reaches: exact, an element that cannot has nothing to push); the jobs below
    // run for those that can. (A SIMD group that masks branches runs a loop's body as often as its
    // busiest lane needs: skipping inside the loop would save nothing.)
    Frame fr[CONFIG_MAX_LIST];
    float sg[CONFIG_MAX_LIST];
#if SIGMA_SLOPE
    float sl[CONFIG_MAX_LIST];  // d sigma / ds at the frame
#define SLOPE(i) sl[i]
#else
#define SLOPE(i) 0.0
#endif
    bool reach[CONFIG_MAX_LIST];
    int keep[CONFIG_MAX_LIST];
    int nk = 0;
    int k = int(cell.r);
    for (int i = 0; i < count; ++i) {
        list[i] = k;
        Element e = load_element(k);
        k += e.quad ? 3 : 2;
#if HAS_QUADRATIC || HAS_PERTURBATION
        if (!e.cap) refine = refine || e.quad || e.perturbation >= 0;
#endif
        fr[i] = element_frame(e, xref);
        vec2 ss = perturbation_scale_slope(e.perturbation, fr[i].s);
        sg[i] = ss.x;
#if SIGMA_SLOPE
        sl[i] = ss.y;
#endif
        // (the box at the largest scale over the range: sigma_over; a scale of 0 has nothing to push)
        reach[i] = sg[i] > 1e-9 && profile_reaches(e, fr[i], sigma_over(fr[i], sg[i], ss.y, r, range), r, range);
        // a cap element claims nothing alone: intersected with its ending element's intervals below
        if (reach[i] && !e.cap) keep[nk++] = i;
    }
#if HAS_CSG && HAS_CAPS
    // One loop over jobs: each element that reaches (its span, its intervals clipped to it), then,
    // beyond an isolated end, its cap element (the element's intervals there intersected with the
    // cap's). One copy of the interval code, run once per job.
    int j = 0;
    int end = -1;  // -1: element keep[j] itself; 0, 1: its cap at that end
    Span sp;
    for (int guard = 0; j < nk && guard < 3 * CONFIG_MAX_LIST; ++guard) {
        int i = keep[j];
        int pos = end < 0 ? i : sp.cap_pos[end];
        int rec = list[pos];
        Element e = load_element(rec);
        if (end < 0) {
            sp = element_span(e, rec, i, count, list, r);
            gSpan[2 * i] = sp.c0;
            gSpan[2 * i + 1] = sp.c1;
        }
        element_intervals(end < 0 ? 0 : 1, e, pos, fr[pos], sg[pos], SLOPE(pos), r);
        if (end < 0) {
            push_clipped(sp.range, facet_code(i, FACET_SPAN_LO), facet_code(i, FACET_SPAN_HI), range);
        } else {
            push_capped(sp.beyond[end], range);
        }
        // the next job: this element's next end with a cap that reaches, else the next element
        int next = -1;
        if (end < 0 && sp.cap_pos[0] >= 0 && sp.beyond[0].x < sp.beyond[0].y && reach[sp.cap_pos[0]]) next = 0;
        else if (end < 1 && sp.cap_pos[1] >= 0 && sp.beyond[1].x < sp.beyond[1].y && reach[sp.cap_pos[1]]) next = 1;
        end = next;
        if (end < 0) ++j;
    }
#else
    // no capped end in the scene: one job per element that reaches (its span, its intervals clipped to it)
    for (int j = 0; j < nk; ++j) {
        int i = keep[j];
        int rec = list[i];
        Element e = load_element(rec);
        Span sp = element_span(e, rec, i, count, list, r);
        gSpan[2 * i] = sp.c0;
        gSpan[2 * i + 1] = sp.c1;
        element_intervals(0, e, i, fr[i], sg[i], SLOPE(i), r);
        push_clipped(sp.range, facet_code(i, FACET_SPAN_LO), facet_code(i, FACET_SPAN_HI), range);
    }
#endif
    // one facet decoded: the entry's, or without one the farthest subtraction's (-2: none)
    float code;
    float t = first_entry(ta, code);
    if (t >= BIG) code = last_subtraction(-2.0);
    int pos = code < 0.0 ? 0 : int(code) / int(FACET_STRIDE);
    vec4 decoded = facet_info(code, list[pos], fr[pos], sg[pos]);
    info = t < BIG ? decoded : vec4(0.0, 0.0, 1.0, -1.0);
    last = decoded;
    has_last = t >= BIG && code > -1.5;
    return t;
#undef SLOPE
}

#if PROBE_PERTURBED
// a perturbed element's piece without a (solid) hit of the model: samples of the ray checked for solid,
// and bisection steps
const int PERTURBED_SAMPLES = 2;
const int PERTURBED_BISECT = 10;
const int PERTURBED_STEPS = 2 + PERTURBED_SAMPLES + PERTURBED_BISECT;

// A perturbed element's profile changes along the ray. The local model takes its scale as linear
// along the ray (SIGMA_SLOPE, detail_csg.glsl), right to second order, but a sine's curvature can still
// put the model's entry on no solid at all, or make it miss the piece's solid. Membership with every
// frame taken at the point itself is exact, so: the point just past the model's hit is checked, and a
// solid one is the hit. Otherwise (and in a piece where the model finds nothing) the piece is sampled
// uniformly from its start pa to its end pb and bisected to the first solid point found; its facet is
// the one the local model with frames there enters through, looking back by up to 1e-4. (With the scale
// constant, the verified hits were also checked for solid just before them, at four points closing in:
// with the slope model that changed no pixel of the sine tests, at twice the frame's time.) A state
// machine stepped by cell_first_hit's loop, one evaluation of the cell per step (probe_t gives the
// step's point, probe_step reads the evaluation), so the shader compiles one copy of eval_cell for the
// whole cell.
struct Probe {
    float end;     // the piece's end
    float lo;      // last point known outside the solid
    float hi;      // first point known inside
    int phase;     // 0 the hit, 1 uniform samples, 3 bisection, 4 the facet
    int k;
    int it;
    int step;
};

Probe probe_begin(float pa, float pb, float t_hit) {
    Probe p;
    p.end = pb;
    p.lo = pa;
    p.hi = BIG;
    p.phase = t_hit < BIG ? 0 : 1;
    p.k = 1;
    p.it = 0;
    p.step = 0;
    return p;
}

// the point the step evaluates at (and takes its frames at)
float probe_t(Probe p, float pa, float t_hit) {
    return p.phase == 0 ? t_hit + 4.0 * T_EPS
         : p.phase == 1 ? mix(pa, p.end, float(p.k) / float(PERTURBED_SAMPLES))
         : p.phase == 3 ? 0.5 * (p.lo + p.hi) : p.hi;
}

// the step's range of evaluation: just past its point, or (the facet) looking back from the hit
vec2 probe_range(Probe p, float pa, float pb, float t) {
    return p.phase == 4 ? vec2(max(pa, p.hi - 1e-4), pb) : vec2(t, t + 1e-4);
}

// After the cell's evaluation at the step's point t (intervals in gA / gS, facet info2): true when the
// probing is done, with the entry point in t_res (BIG: none) and its facet in info.
bool probe_step(inout Probe p, float t, float t_hit, vec4 info2, inout vec4 info, out float t_res) {
    t_res = BIG;
    if (p.phase == 4) {
        info = info2;
        t_res = p.hi;
        return true;
    }
    bool solid = in_solid(t);
    if (p.phase == 0) {
        if (solid) {
            t_res = t_hit;  // the model's hit, and its facet
            return true;
        }
        p.phase = 1;
    } else if (p.phase == 3) {
        if (solid) p.hi = t; else p.lo = t;
        if (++p.it == PERTURBED_BISECT) p.phase = 4;
    } else if (solid) {
        p.hi = t;
        p.phase = 3;
    } else {
        p.lo = t;
        if (++p.k > PERTURBED_SAMPLES) return true;
    }
    if (++p.step == PERTURBED_STEPS) return true;
    return false;
}
#endif

// Height of the ray above the (curved) base surface at parameter t.
float ray_height(float h0, vec3 dir, float kappa_dir, float t) {
    return h0 + dir.z * t + 0.5 * kappa_dir * t * t;
}

// The grid walk of Algorithm 1 (a 2D DDA over the projected ray), shared by the point-sampling trace
// and the antialiased walk (detail_aa.glsl). uv0, h0: entry point; dir: unit texture-space direction
// (dir.z < 0); kappa_dir: curvature along the ray's projected direction (texture units, 0 when flat).
struct Walk {
    vec2 uv0;
    float h0;
    vec3 dir;
    float kappa;
    ivec2 cell;
    ivec2 step;
    vec2 tdelta;
    vec2 tmax;
    float t_in;
};

Walk walk_begin(vec2 uv0, float h0, vec3 dir, float kappa_dir) {
    Walk w;
    w.uv0 = uv0;
    w.h0 = h0;
    w.dir = dir;
    w.kappa = kappa_dir;
    vec2 n = vec2(u_grid_size);
    w.cell = ivec2(floor(uv0 * n));
    w.step = ivec2(sign(dir.xy));
    vec2 inv = vec2(abs(dir.x) > 1e-20 ? 1.0 / dir.x : BIG, abs(dir.y) > 1e-20 ? 1.0 / dir.y : BIG);
    w.tdelta = abs(inv) / n;
    w.tmax.x = w.step.x > 0 ? ((float(w.cell.x) + 1.0) / n.x - uv0.x) * inv.x
             : (w.step.x < 0 ? (float(w.cell.x) / n.x - uv0.x) * inv.x : BIG);
    w.tmax.y = w.step.y > 0 ? ((float(w.cell.y) + 1.0) / n.y - uv0.y) * inv.y
             : (w.step.y < 0 ? (float(w.cell.y) / n.y - uv0.y) * inv.y : BIG);
    w.tmax = max(w.tmax, vec2(0.0));
    w.t_in = 0.0;
    return w;
}

// The current cell of a walk: its ray range [t_in, t_out], heights there and the ray (for a curved
// mesh, the chord of the curved height over the cell).
struct CellRay {
    bool inside;   // the cell is in the grid
    bool left;     // curved mesh: the ray left the surface (nothing to hit any more)
    float t_in;
    float t_out;
    float h_in;
    float h_out;
    Ray r;
};

CellRay walk_cell(Walk w) {
    CellRay cr;
    cr.inside = all(greaterThanEqual(w.cell, ivec2(0))) && all(lessThan(w.cell, u_grid_size));
    cr.left = false;
    cr.t_in = w.t_in;
    cr.t_out = cr.inside ? min(w.tmax.x, w.tmax.y) : BIG;
    cr.h_in = ray_height(w.h0, w.dir, w.kappa, w.t_in);
    cr.r.o = w.uv0;
    cr.r.d = w.dir.xy;
#if VARIANT_CURVED
    if (cr.t_out < BIG) {
        cr.h_out = ray_height(w.h0, w.dir, w.kappa, cr.t_out);
        cr.r.hB = cr.t_out > cr.t_in ? (cr.h_out - cr.h_in) / (cr.t_out - cr.t_in) : w.dir.z + w.kappa * cr.t_in;
    } else {
        cr.r.hB = w.dir.z + w.kappa * cr.t_in;  // beyond the grid: continue along the tangent
        cr.h_out = cr.r.hB < 0.0 ? -BIG : cr.h_in;
    }
    cr.r.hA = cr.h_in - cr.r.hB * cr.t_in;
    cr.left = cr.h_in > u_h_top + 1e-6 && cr.r.hB >= 0.0;
#else
    cr.r.hA = w.h0;
    cr.r.hB = w.dir.z;
    cr.h_out = cr.t_out < BIG ? ray_height(w.h0, w.dir, 0.0, cr.t_out) : -BIG;
#endif
    return cr;
}

// Below everything without a hit (only by rounding at the previous cell's exit): the base.
bool walk_below(CellRay cr) {
    return cr.h_in < u_h_min - 2e-4 && cr.r.hB <= 0.0;
}

// Whether the cell's contents can be met by the ray over the cell (it gets below the cell's maximum
// height, or an empty cell's base plane).
bool walk_reaches(CellRay cr, vec4 c) {
    return min(cr.h_in, cr.h_out) < c.b || (c.g < 0.5 && cr.h_out < 0.0);
}

void walk_next(inout Walk w, CellRay cr) {
    w.t_in = cr.t_out;
    if (w.tmax.x < w.tmax.y) { w.cell.x += w.step.x; w.tmax.x += w.tdelta.x; }
    else { w.cell.y += w.step.y; w.tmax.y += w.tdelta.y; }
}

// The first hit of ray r in cell c over [t_in, t_out] (BIG if none) and its info. last_sub: the facet
// of the subtraction the ray was last inside (the exit facet when a later piece or cell, with its own
// straight approximation, finds the ray already out of it: a base "entry" below h = 0).
// probe: whether a sine-perturbed element's hit is probed (Probe); --aa's supersamples skip it.
float cell_first_hit(vec4 c, Ray r, float t_in, float t_out, vec3 dir, bool probe, inout vec4 last_sub,
                     out vec4 info) {
    float t_hit = BIG;
    info = vec4(0.0, 0.0, 1.0, -1.0);
    if (c.g < 0.5) {
        // empty cell: the base plane
        vec2 b = height_range(r, false);
        if (b.x < t_out && b.y > t_in) t_hit = max(b.x, t_in);
        if (t_hit < BIG && r.hA + r.hB * t_hit < -1e-6 && last_sub.w >= 0.0) info = last_sub;
        return t_hit;
    }
    // curved / perturbed elements: the local straight approximation of section 5.2 is taken per piece
    // of the cell's ray (at most a quarter cell long), then refined at the hit. Only the part of the
    // cell's ray between the cell's maximum height and the deepest point can meet anything (below
    // h_min the base is solid and nothing subtracts)
    vec2 band = height_band(r, u_h_min - 1e-4, c.b + 1e-6);
    float ba = max(t_in, band.x);
    float bb = min(t_out, band.y);
    int pieces = ba < bb ? 1 : 0;
#if HAS_QUADRATIC || HAS_PERTURBATION
    if (pieces > 0 && cell_needs_refine(c)) {
        float len = (bb - ba) * length(dir.xy) * float(max(u_grid_size.x, u_grid_size.y));
        // twice as many below about 6 degrees of elevation, where a piece's ray runs far along the curve
        int per_cell = abs(dir.z) < 0.1 ? 2 * PIECES_PER_CELL : PIECES_PER_CELL;
        pieces = clamp(int(ceil(len * float(per_cell))), 1, 2 * per_cell);
    }
    int passes = abs(dir.z) < 0.1 ? 2 * REFINE_PASSES : REFINE_PASSES;  // grazing: the frames move more
#endif
#if PROBE_PERTURBED
    bool perturbed = probe && pieces > 0 && cell_has_curved_perturbation(c);
    Probe pr;
#endif
    // One loop, one evaluation of the cell per iteration, whichever step it is: a piece's first
    // evaluation (frames at the ray's base crossing in the piece), a refinement pass, a probing step.
    // The shader compiles one copy of eval_cell here, and a SIMD group that masks branches instead of
    // taking them (llvmpipe) runs it once per step of its slowest lane, not once per step kind.
    int pc = 0;
    int step = STEP_PIECE;
    int pass = 0;
    float t_ref2 = 0.0;
    bool refine = false;
    bool going = pieces > 0;
    for (int guard = 0; going && guard < MAX_CELL_EVALS; ++guard) {
        float pa = mix(ba, bb, float(pc) / float(pieces));
        float pb = pc + 1 == pieces ? bb : mix(ba, bb, float(pc + 1) / float(pieces));
        vec2 er = vec2(pa, pb);
        float tx;
        if (step == STEP_PIECE) {
            float t0 = abs(r.hB) > 1e-20 ? -r.hA / r.hB : pa;
            tx = clamp(t0, pa, pb);
        } else if (step == STEP_REFINE) {
            // frames of curved / perturbed elements again, at the hit, until it settles (damped: the
            // next frames are taken halfway to the new hit, so a hit that flips between two facets
            // settles instead of oscillating)
            t_ref2 = pass == 0 ? t_hit : 0.5 * (t_ref2 + t_hit);
            tx = t_ref2;
        } else {
#if PROBE_PERTURBED
            tx = probe_t(pr, pa, t_hit);
            er = probe_range(pr, pa, pb, tx);
#else
            tx = pa;
#endif
        }
        vec4 info2;
        bool refine2;
        vec4 last2;
        bool has_last2;
        float t2 = eval_cell(c, r, er.x, er.y, r.o + tx * r.d, info2, refine2, last2, has_last2);
        bool piece_done = true;
        if (step == STEP_PIECE) {
            t_hit = t2;
            info = info2;
            refine = refine2;
            if (t_hit >= BIG && has_last2) last_sub = last2;
#if HAS_QUADRATIC || HAS_PERTURBATION
            step = STEP_REFINE;
            pass = 0;
            // (a hit at the very point the frames were taken at is settled: a pass would take them there
            // again and find it again, as the base plane's entry where the ray crosses h = 0)
            piece_done = !(refine && t_hit < BIG) || t_hit == tx;
#endif
        } else if (step == STEP_REFINE) {
#if HAS_QUADRATIC || HAS_PERTURBATION
            if (t2 >= BIG) {
                // with the frames at its hit the element no longer reaches this piece: the hit
                // belongs to a later one
                t_hit = BIG;
            } else {
                bool settled = abs(t2 - t_hit) < 1e-5;
                t_hit = t2;
                info = info2;
                piece_done = settled || ++pass >= passes;
            }
#endif
        } else {
#if PROBE_PERTURBED
            float t_res;
            piece_done = probe_step(pr, tx, t_hit, info2, info, t_res);
            if (piece_done) t_hit = t_res;
#endif
        }
#if PROBE_PERTURBED
        // a hit found with the frames taken within 1e-5 of it is verified already: the model with frames
        // that close is exact to second order at the hit, and it found the hit solid (first_entry)
        bool verified = t2 < BIG && t_hit == t2 && abs(t2 - tx) < 1e-5;
        if (piece_done && perturbed && step != STEP_PROBE && !verified) {
            step = STEP_PROBE;
            pr = probe_begin(pa, pb, t_hit);
            piece_done = false;
        }
#endif
        if (piece_done) {
            if (t_hit < BIG || ++pc >= pieces) going = false;
            step = STEP_PIECE;
        }
    }
    if (t_hit < BIG && info.w < 0.0 && r.hA + r.hB * t_hit < -1e-6 && last_sub.w >= 0.0) info = last_sub;
    return t_hit;
}

#if CONFIG_PROFILE_STAGE > 0 && CONFIG_PROFILE_STAGE < 4
// bench --profile's early stages: the walk stops at the first cell whose contents the ray reaches
// (where the full trace starts evaluating), having decoded (stage 2) and framed (stage 3) its elements;
// what they computed goes into the height by a negligible amount, so no compiler drops it.
Trace profile_stop(Trace tr, CellRay cr, vec4 c, vec2 uv0, vec3 dir) {
    float acc = 0.0;
#if CONFIG_PROFILE_STAGE >= 2
    int count = min(int(c.g), CONFIG_MAX_LIST);
    int k = int(c.r);
    vec2 xref = uv0 + cr.t_in * dir.xy;
    for (int i = 0; i < count; ++i) {
        Element e = load_element(k);
        acc += e.p0.x + e.p2.y + float(e.profile);
#if CONFIG_PROFILE_STAGE >= 3
        Frame f = element_frame(e, xref);
        acc += f.c.x + f.T.y + f.s;
#endif
        k += record_length(k);
    }
#endif
    tr.found = true;
    tr.t = cr.t_in;
    tr.pos = vec3(uv0 + cr.t_in * dir.xy, cr.h_in + 1e-30 * acc);
    return tr;
}
#endif

// Algorithm 1: walk every grid cell the projected ray crosses, none skipped; a cell is evaluated only
// where the ray gets below its maximum height; hits outside the current cell are ignored.
// A trace is a state stepped by tracer_step, two nested loops ("while-while"): the inner one walks on,
// cheaply, to the next cell with elements that the ray reaches (an empty cell's base plane is tested on
// the way), then the cell is evaluated. A SIMD machine that masks branches instead of taking them
// (llvmpipe) runs a loop body for all its lanes until every lane is done: with one loop, every cell
// walked cost a whole cell evaluation. detail_sample steps the view ray and then the light ray in one
// loop (one copy of the trace in the shader); --aa's job loop steps its light rays with tracer_walk and
// tracer_hit around its one cell evaluation, which its supersamples share.
struct Tracer {
    Walk w;
    vec4 last_sub;
    int it;        // cells walked
    bool done;
    Trace tr;      // the result once done
};

// A trace that goes on with walk w, it cells already walked (--aa's supersamples start in its walk's cell).
Tracer tracer_on(Walk w, int it) {
    Tracer t;
    t.tr.found = false;
    t.tr.t = w.t_in;
    t.tr.pos = vec3(w.uv0, w.h0);
    t.tr.info = vec4(0.0, 0.0, 1.0, -1.0);
    t.w = w;
    t.last_sub = vec4(0.0, 0.0, 1.0, -1.0);
    t.it = it;
    t.done = false;
    return t;
}

Tracer tracer_begin(vec2 uv0, float h0, vec3 dir, float kappa_dir) {
    return tracer_on(walk_begin(uv0, h0, dir, kappa_dir), 0);
}

// Walk on to the next cell with elements that the ray reaches: true with that cell (cr, c) when it is to
// be evaluated (cell_first_hit, then tracer_hit), false when the trace ended on the way (t.done).
bool tracer_walk(inout Tracer t, out CellRay cr, out vec4 c) {
    vec2 uv0 = t.w.uv0;
    vec3 dir = t.w.dir;
    for (; t.it < CONFIG_MAX_STEPS; ++t.it) {
        cr = walk_cell(t.w);
        if (cr.left) {
            t.done = true;
            break;
        }
        if (walk_below(cr)) {
            t.tr.found = true;
            t.tr.t = cr.t_in;
            t.tr.pos = vec3(uv0 + cr.t_in * dir.xy, cr.h_in);
            t.done = true;
            break;
        }
        c = cr.inside ? grid_cell(t.w.cell) : vec4(0.0);
        if (walk_reaches(cr, c)) {
#if CONFIG_PROFILE_STAGE > 0 && CONFIG_PROFILE_STAGE < 4
            t.tr = profile_stop(t.tr, cr, c, uv0, dir);
            t.done = true;
            break;
#endif
            if (c.g >= 0.5) break;
            // empty cell: the base plane (as cell_first_hit)
            vec2 b = height_range(cr.r, false);
            if (b.x < cr.t_out && b.y > cr.t_in) {
                float t_hit = max(b.x, cr.t_in);
                t.tr.found = true;
                t.tr.t = t_hit;
                t.tr.pos = vec3(uv0 + t_hit * dir.xy, cr.r.hA + cr.r.hB * t_hit);
                if (cr.r.hA + cr.r.hB * t_hit < -1e-6 && t.last_sub.w >= 0.0) t.tr.info = t.last_sub;
                t.done = true;
                break;
            }
        }
        if (!cr.inside) {
            t.done = true;
            break;
        }
        walk_next(t.w, cr);
    }
    if (t.done) return false;
    if (t.it >= CONFIG_MAX_STEPS) {
        // the step bound ran out (never on a grid the bound was sized for): take the base plane
        float tb = abs(dir.z) > 1e-20 ? max(-t.w.h0 / dir.z, t.w.t_in) : t.w.t_in;
        t.tr.found = true;
        t.tr.t = tb;
        t.tr.pos = vec3(uv0 + tb * dir.xy, 0.0);
        t.done = true;
        return false;
    }
#if CONFIG_PROFILE_STAGE > 0 && CONFIG_PROFILE_STAGE < 4
    t.done = true;  // (the early profile stages stop in the walk above: no cell evaluation compiled)
    return false;
#else
    return true;
#endif
}

// The evaluation of the cell tracer_walk stopped at (cr): its first hit t_hit (BIG: none) and facet info.
void tracer_hit(inout Tracer t, CellRay cr, float t_hit, vec4 info) {
    if (t_hit < BIG) {
        t.tr.found = true;
        t.tr.t = t_hit;
        t.tr.pos = vec3(t.w.uv0 + t_hit * t.w.dir.xy, cr.r.hA + cr.r.hB * t_hit);
        t.tr.info = info;
        t.done = true;
        return;
    }
    walk_next(t.w, cr);  // (a cell with elements is inside the grid)
    ++t.it;
}

// Walk on to the next cell with elements that the ray reaches and evaluate it (or end the trace).
void tracer_step(inout Tracer t) {
    CellRay cr;
    vec4 c;
    if (!tracer_walk(t, cr, c)) return;
#if !(CONFIG_PROFILE_STAGE > 0 && CONFIG_PROFILE_STAGE < 4)
    vec4 info;
    float t_hit = cell_first_hit(c, cr.r, cr.t_in, cr.t_out, t.w.dir, true, t.last_sub, info);
    tracer_hit(t, cr, t_hit, info);
#endif
}

// The visible point along a ray from (uv0, h0) (the light ray's, for --aa's shadows).
Trace trace_detail(vec2 uv0, float h0, vec3 dir, float kappa_dir) {
    Tracer t = tracer_begin(uv0, h0, dir, kappa_dir);
    for (int guard = 0; !t.done && guard <= CONFIG_MAX_STEPS; ++guard) tracer_step(t);
    return t.tr;
}

// texture-space direction of a world direction w in the frame (t, b, n) with scales (su, sv, sh)
vec3 to_texture(vec3 w, vec3 t, vec3 b, vec3 n, vec3 scale) {
    return vec3(dot(w, t) / scale.x, dot(w, b) / scale.y, dot(w, n) / scale.z);
}

// What shading a point of the detail needs from the fragment: the mesh frame and the texture-space
// view and light directions.
struct SurfaceFrame {
    vec2 uv;        // the fragment's mesh point (at h_top)
    vec3 p;
    vec3 t;
    vec3 b;
    vec3 n;
    vec3 view;      // world, towards the eye
    vec3 l;         // world, towards the light
    vec3 scale;     // world length of one texture unit along u, v, h
    vec3 dir;       // texture-space view ray (unit, dir.z < 0)
    float kappa_dir;
    vec3 lt;        // texture-space direction towards the light (unit; lt.z <= 0: the light is below)
    float kappa_l;
};

SurfaceFrame surface_frame(vec2 uv, vec3 p, vec3 t, vec3 b, vec3 n, vec3 view, vec3 l, vec2 uv_scale,
                           vec2 curvature) {
    SurfaceFrame sf;
    sf.uv = uv;
    sf.p = p;
    sf.t = t;
    sf.b = b;
    sf.n = n;
    sf.view = view;
    sf.l = l;
    sf.scale = vec3(uv_scale, sqrt(uv_scale.x * uv_scale.y));
    vec3 dir = to_texture(-view, t, b, n, sf.scale);
    dir.z = min(dir.z, -1e-6 * length(dir.xy));
    sf.dir = normalize(dir);
    vec3 lt = to_texture(l, t, b, n, sf.scale);
    sf.lt = lt.z <= 1e-6 * length(lt.xy) ? vec3(0.0, 0.0, -1.0) : normalize(lt);
    sf.kappa_dir = 0.0;
    sf.kappa_l = 0.0;
#if VARIANT_CURVED
    vec2 kappa = curvature * uv_scale * uv_scale / sf.scale.z;  // texture units
    sf.kappa_dir = kappa.x * sf.dir.x * sf.dir.x + kappa.y * sf.dir.y * sf.dir.y;
    sf.kappa_l = kappa.x * sf.lt.x * sf.lt.x + kappa.y * sf.lt.y * sf.lt.y;
#endif
    return sf;
}

// Nothing rises above h_top: a point at h_top sees the light (when its facet faces it, which shading
// decides) wherever the surface does not bend up towards the light ray (flat or convex along it: the
// ray's height above the surface only grows), so its light ray need not be traced — the base plane of
// a scene without protrusions, the tops of letters.
bool top_sees_light(SurfaceFrame sf, vec3 pos) {
    return sf.kappa_l >= 0.0 && pos.z >= u_h_top - 1e-7;
}

// The world-space normal of a texture-space facet normal.
vec3 world_normal(SurfaceFrame sf, vec3 nt) {
    return normalize(nt.x / sf.scale.x * sf.t + nt.y / sf.scale.y * sf.b + nt.z / sf.scale.z * sf.n);
}

// A facet info's texture-space normal, turned towards the viewer.
vec3 facing_normal(SurfaceFrame sf, vec4 info) {
    vec3 nt = normalize(info.xyz);
    return dot(nt, sf.dir) > 0.0 ? -nt : nt;
}

// Section 5.6: re-project the visible point pos (u, v, h) with facet info onto the object surface along
// the light and trace it again; shadowed (0) where the light reaches a different facet first: the same
// element's facet (same record, same facet normal) or the same point means lit (1).
// shadow_known: whether the answer is known without the trace (then in lit).
bool shadow_known(SurfaceFrame sf, vec3 pos, vec4 info, out float lit) {
    lit = 1.0;
#if VARIANT_SHADOWS
    if (sf.lt.z <= 0.0) {
        lit = 0.0;
        return true;
    }
    if (top_sees_light(sf, pos)) return true;
    // a facet turned away from the light gets no direct light from shading whether lit or not
    // (blinn_phong's terms are both 0): no trace (the same normal as shade_point's)
    return dot(world_normal(sf, facing_normal(sf, info)), sf.l) <= 0.0;
#else
    return true;
#endif
}

// where the light ray through pos enters the detail (at h_top)
vec2 shadow_start(SurfaceFrame sf, vec3 pos) {
    float back = (u_h_top - pos.z) / sf.lt.z;
    return pos.xy + back * sf.lt.xy;
}

// lit (1) or shadowed (0), from the trace sh of the light ray towards pos
float shadow_verdict(Trace sh, vec3 pos, vec4 info) {
    float tol = 2e-5 + 2e-3 / float(max(u_grid_size.x, u_grid_size.y));
    bool same_facet = int(sh.info.w) == int(info.w)
        && abs(dot(normalize(sh.info.xyz), normalize(info.xyz))) > 0.999;
    return (sh.found && !same_facet && distance(sh.pos, pos) > tol) ? 0.0 : 1.0;
}

float shadow_lit(SurfaceFrame sf, vec3 pos, vec4 info) {
    float lit;
    if (shadow_known(sf, pos, info, lit)) return lit;
    return shadow_verdict(trace_detail(shadow_start(sf, pos), u_h_top, -sf.lt, sf.kappa_l), pos, info);
}

// The world position of a texture-space point (u, v, h) near the fragment's.
vec3 world_point(SurfaceFrame sf, vec3 pos) {
    vec2 duv = pos.xy - sf.uv;
    return sf.p + sf.t * (duv.x * sf.scale.x) + sf.b * (duv.y * sf.scale.y) + sf.n * ((pos.z - u_h_top) * sf.scale.z);
}

// The material of a facet info's element (the base's for info.w < 0) and its feature id.
Material info_material(vec4 info, out int feature) {
    int rec = int(info.w);
    feature = -1;
    if (rec < 0) return base_material();
    Element e = load_element(rec);
    feature = e.id;
    return load_material(e.material);
}

// A visible point pos with facet info, shaded (lit: 1 lit, 0 in shadow), with its AOVs.
DetailHit shade_point(SurfaceFrame sf, vec3 pos, vec4 info, float lit) {
    DetailHit hit;
    hit.discard_fragment = false;
    vec3 nt = facing_normal(sf, info);
    vec3 nw = world_normal(sf, nt);
    Material m = info_material(info, hit.feature);
#if CONFIG_PROFILE_STAGE > 0
    hit.color = vec3(0.5 * lit) + 1e-30 * m.diffuse;  // bench --profile: stages before shading
#else
    hit.color = blinn_phong(m, nw, sf.l, sf.view, lit);
#endif
    hit.height = pos.z;
    hit.world = world_point(sf, pos);
    hit.world_normal = nw;
    hit.texture_normal = nt;
    return hit;
}

// One point sample: the visible point along the view ray through the mesh point, shaded.
// The view ray and then the light ray are stepped by one loop (shadow_lit's steps, inline).
DetailHit detail_sample(SurfaceFrame sf) {
    Tracer t = tracer_begin(sf.uv, u_h_top, sf.dir, sf.kappa_dir);
    Trace view = t.tr;
    bool shadow = false;
    float lit = 1.0;
    for (int guard = 0; guard <= 2 * CONFIG_MAX_STEPS + 1; ++guard) {
        tracer_step(t);
        if (!t.done) continue;
        if (shadow) {
            lit = shadow_verdict(t.tr, view.pos, view.info);
            break;
        }
        view = t.tr;
        if (!view.found || shadow_known(sf, view.pos, view.info, lit)) break;
        t = tracer_begin(shadow_start(sf, view.pos), u_h_top, -sf.lt, sf.kappa_l);
        shadow = true;
#if VARIANT_SHADOWS
        // the light ray's first walk in this iteration: where it ends on the way (nothing to evaluate)
        // the sample is over without another iteration. (A SIMD group that masks branches, llvmpipe,
        // runs all of a loop's body for each iteration its busiest lane needs: an iteration that only
        // walks costs a whole masked cell evaluation.) The next tracer_step walks from the cell this
        // walk stopped at, and stops there again.
        CellRay cr;
        vec4 c;
        if (!tracer_walk(t, cr, c)) {
            lit = shadow_verdict(t.tr, view.pos, view.info);
            break;
        }
#endif
    }
    if (!view.found) {
        DetailHit hit;
        hit.discard_fragment = true;
        return hit;
    }
    return shade_point(sf, view.pos, view.info, lit);
}

// the far-view pyramid (detail_aa.glsl's far views; far_weight for the empty pass too)
#if VARIANT_FAR
#include "detail_filtered.glsl"
#endif

#if VARIANT_EMPTY
// The empty pass (render/renderer.py): drawn before the surface program, it shades a fragment whose view
// ray meets the base plane through cells without elements (or cells it stays above), and whose light ray,
// where one is traced, ends the same way, as point sampling and --aa shade it there (the base, lit or
// shadowed as that light ray decides: the same steps and numbers); every other fragment is discarded and
// left to the surface program, which the depth test then skips where this pass wrote. On llvmpipe a
// fragment pays for all of its program's code whatever it needs (a SIMD machine that masks branches), and
// a depth test failing over a whole block of fragments is the one thing that skips it: the many pixels of
// plain base between features cost this small program instead of the full one. Before --aa's far-view
// pyramid variant, only where the pyramid's weight is 0 (there that variant's pixels are the exact walk's).
DetailHit detail_empty(SurfaceFrame sf, vec4 duv) {
    DetailHit hit;
    hit.discard_fragment = true;
#if VARIANT_FAR
    if (far_weight(duv) > 0.0) return hit;
#endif
    // the view ray: as --aa's walk and point sampling's trace take an empty cell's base plane
    Walk w = walk_begin(sf.uv, u_h_top, sf.dir, sf.kappa_dir);
    bool found = false;
    vec3 pos = vec3(0.0);
    for (int it = 0; it < CONFIG_MAX_STEPS; ++it) {
        CellRay cr = walk_cell(w);
        if (cr.left || walk_below(cr)) break;
        vec4 c = cr.inside ? grid_cell(w.cell) : vec4(0.0);
        if (walk_reaches(cr, c)) {
            if (c.g >= 0.5) break;
            vec2 b = height_range(cr.r, false);
            if (b.x < cr.t_out && b.y > cr.t_in) {
                float tb = max(b.x, cr.t_in);
                pos = vec3(sf.uv + tb * sf.dir.xy, cr.r.hA + cr.r.hB * tb);
                found = true;
                break;
            }
        }
        if (!cr.inside) break;
        walk_next(w, cr);
    }
    if (!found) return hit;
    vec4 base = vec4(0.0, 0.0, 1.0, -1.0);
    float lit;
    if (!shadow_known(sf, pos, base, lit)) {
        // the light ray: its trace's walk, to its end or to the first cell it would evaluate
        Tracer t = tracer_begin(shadow_start(sf, pos), u_h_top, -sf.lt, sf.kappa_l);
        CellRay cr;
        vec4 c;
        if (tracer_walk(t, cr, c)) return hit;
        lit = shadow_verdict(t.tr, pos, base);
    }
    return shade_point(sf, pos, base, lit);
}
#endif

#if VARIANT_AA
#include "detail_aa.glsl"
#endif

// The fragment's colour and AOVs. duv = (dFdx(uv), dFdy(uv)): the pixel footprint in texture space
// (taken in uniform control flow by the caller).
DetailHit detail_shade(vec2 uv, vec3 p, vec3 t, vec3 b, vec3 n, vec3 view, vec3 l, vec2 uv_scale,
                       vec2 curvature, vec4 duv) {
    SurfaceFrame sf = surface_frame(uv, p, t, b, n, view, l, uv_scale, curvature);
#if VARIANT_EMPTY
    return detail_empty(sf, duv);
#elif VARIANT_FAR_PASS
    return detail_far_pass(sf, duv);
#elif VARIANT_AA
    return detail_aa(sf, duv);
#else
    return detail_sample(sf);
#endif
}
