// Path-based detail (Bosch & Patow, section 5): placeholder until the walk lands — base plane only.

struct DetailHit {
    bool discard_fragment;
    vec3 color;
    float height;
    int feature;
    vec3 world;
    vec3 world_normal;
    vec3 texture_normal;
};

DetailHit detail_shade(vec2 uv, vec3 p, vec3 t, vec3 b, vec3 n, vec3 view, vec3 l) {
    DetailHit hit;
    hit.discard_fragment = false;
    hit.color = blinn_phong(base_material(), n, l, view, 1.0);
    hit.height = 0.0;
    hit.feature = -1;
    hit.world = p;
    hit.world_normal = n;
    hit.texture_normal = vec3(0.0, 0.0, 1.0);
    return hit;
}
