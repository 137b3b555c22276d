// Reading the encoded textures (docs/format.md): grid cells, element records, profiles, materials,
// perturbations. Integers are exact float32 values; every read is a texelFetch (no filtering).

uniform sampler2D u_grid;      // N x M RGBA32F: (offset, count, max_height, flags); row j is v cell j
uniform sampler2D u_data;      // W x H RGBA32F, texel k at (k % W, k / W)
uniform ivec2 u_grid_size;     // (N, M)
uniform int u_data_width;      // W
uniform ivec3 u_sections;      // (profiles_start, materials_start, perturbations_start)
uniform float u_h_top;         // highest addition (>= 0): where the mesh surface is
uniform float u_h_min;         // deepest point (<= 0)

const int REF_LIMIT = 65536;  // docs/format.md: profile_ref + 65536 · material_ref (test_render_format)
const int CELL_ISOLATED = 1;
const int CELL_MULTI = 2;
const int CELL_SPECIAL = 4;

// relation kinds (docs/format.md: q = side | kind << 2 | end << 4)
const int REL_NONE = 0;
const int REL_CORNER = 1;
const int REL_TJUNCTION = 2;
const int REL_CAP = 3;
const int SIDE_BOTH = 3;

vec4 data_texel(int k) {
    return texelFetch(u_data, ivec2(k % u_data_width, k / u_data_width), 0);
}

vec4 grid_cell(ivec2 c) {
    return texelFetch(u_grid, c, 0);
}

struct Element {
    bool quad;
    bool cap;          // a cap element (claims nothing alone; intersected with its ending element)
    int q1;            // relation toward the previous list element
    int q2;            // relation toward the next list element
    int profile;       // absolute texel index of the profile record
    int material;      // absolute texel index of the material record
    int perturbation;  // absolute texel index of the perturbation record, -1 none
    float s0;          // arc length at the element's start
    float s1;          // arc length at its end
    int id;            // feature id
    vec2 p0;           // start
    vec2 p1;           // control point (a line: the midpoint)
    vec2 p2;           // end
};

int record_length(int k) {
    return (int(data_texel(k).r) & 1) != 0 ? 3 : 2;
}

Element load_element(int k) {
    vec4 a = data_texel(k);
    vec4 g = data_texel(k + 1);
    int flags = int(a.r);
    int refs = int(a.g);
    Element e;
    e.quad = (flags & 1) != 0;
    e.cap = (flags & 2) != 0;
    e.q1 = (flags >> 2) & 31;
    e.q2 = (flags >> 7) & 31;
    int pert = (flags >> 12) & 4095;
    e.perturbation = pert > 0 ? u_sections.z + pert - 1 : -1;
    e.profile = u_sections.x + refs % REF_LIMIT;
    e.material = u_sections.y + refs / REF_LIMIT;
    e.s0 = a.b;
    e.id = int(a.a);
    e.p0 = g.xy;
#if HAS_QUADRATIC
    if (e.quad) {
        vec4 g2 = data_texel(k + 2);
        e.p1 = g.zw;
        e.p2 = g2.xy;
        e.s1 = g2.z;
        return e;
    }
#endif
    e.p2 = g.xy + g.zw;
    e.p1 = 0.5 * (e.p0 + e.p2);
    e.s1 = e.s0 + length(g.zw);
    return e;
}

int rel_side(int q) { return q & 3; }
int rel_kind(int q) { return (q >> 2) & 3; }
int rel_end(int q) { return (q >> 4) & 1; }

Material load_material(int k) {
    vec4 a = data_texel(k);
    vec4 b = data_texel(k + 1);
    return Material(a.rgb, b.rgb, max(a.a, 1.0));
}

// Profile scale sigma(s) of a perturbation record (docs/format.md), >= 0.
float perturbation_scale(int k, float s) {
#if HAS_PERTURBATION
    if (k < 0) return 1.0;
    vec4 h = data_texel(k);
    int kind = int(h.x);
    if (kind == 1) {  // taper (1, L, start, end)
        float f = h.y > 0.0 ? clamp(s / h.y, 0.0, 1.0) : 0.0;
        return max(mix(h.z, h.w, f), 0.0);
    }
    if (kind == 2) {  // sine (2, amplitude, period, phase)
        return max(1.0 + h.y * sin(6.283185307179586 * s / max(h.z, 1e-12) + h.w), 0.0);
    }
    if (kind == 3) {  // sampled (3, L, n, 0), then ceil(n/4) texels of values
        int n = int(h.z);
        if (n < 2) return 1.0;
        float x = h.y > 0.0 ? clamp(s / h.y, 0.0, 1.0) * float(n - 1) : 0.0;
        int i = min(int(floor(x)), n - 2);
        float f = x - float(i);
        vec4 ta = data_texel(k + 1 + i / 4);
        vec4 tb = data_texel(k + 1 + (i + 1) / 4);
        float va = ta[i % 4];
        float vb = tb[(i + 1) % 4];
        return max(mix(va, vb, f), 0.0);
    }
    return 1.0;
#else
    return 1.0;
#endif
}

// Profile point i of the record at texel k (points two per texel after the header texel).
vec2 profile_point(int k, int i) {
    vec4 t = data_texel(k + 1 + i / 2);
    return (i % 2) == 0 ? t.xy : t.zw;
}
