// Element geometry in texture space: closest point on a line or quadratic Bezier, frames, end tangents,
// half-planes along a ray. docs/geometry.md "Elements" is the contract.

const float BIG = 1e30;

// A ray within one cell: uv(t) = o + t d, height h(t) = hA + hB t (texture units; t is the 3D
// texture-space ray parameter, so for a flat mesh hA, hB are the ray's own; a curved mesh uses the
// chord of the curved height over the cell).
struct Ray {
    vec2 o;
    vec2 d;
    float hA;
    float hB;
};

// The element's frame at a point: closest point c, unit tangent T, arc length s of c from the path start.
struct Frame {
    vec2 c;
    vec2 T;
    float s;
};

vec2 safe_normalize(vec2 v, vec2 fallback) {
    float l = length(v);
    return l > 1e-20 ? v / l : fallback;
}

#if HAS_QUADRATIC
vec2 bezier(Element e, float t) {
    float u = 1.0 - t;
    return u * u * e.p0 + 2.0 * u * t * e.p1 + t * t * e.p2;
}

vec2 bezier_d(Element e, float t) {
    return 2.0 * (1.0 - t) * (e.p1 - e.p0) + 2.0 * t * (e.p2 - e.p1);
}

vec2 bezier_tangent(Element e, float t) {
    return safe_normalize(bezier_d(e, t), safe_normalize(e.p2 - e.p0, vec2(1.0, 0.0)));
}

// Parameter of the closest point of the quadratic to x, in [0, 1]. Safeguarded Newton on
// g(t) = (B(t) - x) . B'(t) from three seeds (0, 1/2, 1) keeps the global minimum when x is near the
// evolute (several local minima); for a nearly straight curve g is nearly linear and one step suffices.
// The seeds' iterations (up to 8 each) run in one loop, so a SIMD group that masks branches runs as
// many steps as its slowest lane needs in all, not the slowest lane's count for every seed.
float bezier_closest(Element e, vec2 x) {
    vec2 dd = 2.0 * (e.p0 - 2.0 * e.p1 + e.p2);
    float best_t = 0.0;
    float best_d = BIG;
    int seed = 0;
    int it = 0;
    float t = 0.0;
    for (int step = 0; step < 24 && seed < 3; ++step) {
        vec2 b = bezier(e, t) - x;
        vec2 d1 = bezier_d(e, t);
        float g = dot(b, d1);
        float gp = dot(d1, d1) + dot(b, dd);
        float dt = gp > 1e-24 ? g / gp : sign(g) * 0.125;
        float tn = clamp(t - dt, 0.0, 1.0);
        bool settled = abs(tn - t) < 1e-7;
        t = tn;
        if (settled || ++it == 8) {
            vec2 r = bezier(e, t) - x;
            float d = dot(r, r);
            if (d < best_d) { best_d = d; best_t = t; }
            ++seed;
            it = 0;
            t = 0.5 * float(seed);
        }
    }
    return best_t;
}

// Arc length of the quadratic from 0 to t (5-point Gauss-Legendre on |B'|).
float bezier_length(Element e, float t) {
    const float xs[5] = float[5](-0.9061798459, -0.5384693101, 0.0, 0.5384693101, 0.9061798459);
    const float ws[5] = float[5](0.2369268851, 0.4786286705, 0.5688888889, 0.4786286705, 0.2369268851);
    float acc = 0.0;
    for (int i = 0; i < 5; ++i) acc += ws[i] * length(bezier_d(e, 0.5 * t * (xs[i] + 1.0)));
    return 0.5 * t * acc;
}
#endif

Frame element_frame(Element e, vec2 x) {
    Frame f;
#if HAS_QUADRATIC
    if (e.quad) {
        float t = bezier_closest(e, x);
        f.c = bezier(e, t);
        f.T = bezier_tangent(e, t);
#if HAS_PERTURBATION
        f.s = e.s0 + bezier_length(e, t);
#else
        f.s = e.s0;
#endif
        return f;
    }
#endif
    vec2 d = e.p2 - e.p0;
    float l2 = dot(d, d);
    float t = l2 > 0.0 ? clamp(dot(x - e.p0, d) / l2, 0.0, 1.0) : 0.0;
    f.c = e.p0 + t * d;
    f.T = l2 > 0.0 ? d * inversesqrt(l2) : vec2(1.0, 0.0);
    f.s = e.s0 + t * sqrt(l2);
    return f;
}

// Unit tangent (direction of travel) at the element's start (end = 0) or end (end = 1).
vec2 end_tangent(Element e, int end) {
    vec2 chord = safe_normalize(e.p2 - e.p0, vec2(1.0, 0.0));
#if HAS_QUADRATIC
    if (e.quad) return end == 0 ? safe_normalize(e.p1 - e.p0, chord) : safe_normalize(e.p2 - e.p1, chord);
#endif
    return chord;
}

vec2 end_point(Element e, int end) {
    return end == 0 ? e.p0 : e.p2;
}

// The ray parameters where the ray keeps dot(X - P, m) <= 0: an interval (lo, hi); empty when lo > hi.
vec2 halfplane(Ray r, vec2 P, vec2 m) {
    float f0 = dot(r.o - P, m);
    float f1 = dot(r.d, m);
    if (abs(f1) < 1e-12) return f0 <= 0.0 ? vec2(-BIG, BIG) : vec2(BIG, -BIG);
    float t = -f0 / f1;
    return f1 > 0.0 ? vec2(-BIG, t) : vec2(t, BIG);
}

// The ray parameters where the height is > 0 (above = true) or < 0 (above = false).
vec2 height_range(Ray r, bool above) {
    if (abs(r.hB) < 1e-20) return (above ? r.hA > 0.0 : r.hA < 0.0) ? vec2(-BIG, BIG) : vec2(BIG, -BIG);
    float t0 = -r.hA / r.hB;
    bool rising = r.hB > 0.0;
    return (above == rising) ? vec2(t0, BIG) : vec2(-BIG, t0);
}

// t narrowed to where lim.x <= a + b t <= lim.y (empty when t.x > t.y).
vec2 slab_clip(vec2 t, float a, float b, vec2 lim) {
    if (abs(b) < 1e-20) return (a >= lim.x && a <= lim.y) ? t : vec2(BIG, -BIG);
    float t0 = (lim.x - a) / b;
    float t1 = (lim.y - a) / b;
    return vec2(max(t.x, min(t0, t1)), min(t.y, max(t0, t1)));
}

// The ray parameters where lo <= h(t) <= hi.
vec2 height_band(Ray r, float lo, float hi) {
    if (abs(r.hB) < 1e-20) return (r.hA >= lo && r.hA <= hi) ? vec2(-BIG, BIG) : vec2(BIG, -BIG);
    float ta = (lo - r.hA) / r.hB;
    float tb = (hi - r.hA) / r.hB;
    return vec2(min(ta, tb), max(ta, tb));
}
