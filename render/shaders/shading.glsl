// Blinn-Phong shading, linear RGB.

struct Material {
    vec3 diffuse;
    vec3 specular;
    float shininess;
};

uniform vec3 u_light_dir;      // world, unit, towards the light
uniform vec3 u_light_color;    // linear RGB radiance of the directional light
uniform vec3 u_ambient;        // linear RGB ambient term (multiplies the diffuse colour)

// n, l, v unit vectors (any common frame); lit = 0 in shadow, 1 lit.
vec3 blinn_phong(Material m, vec3 n, vec3 l, vec3 v, float lit) {
    float ndl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float spec = ndl > 0.0 ? pow(max(dot(n, h), 0.0), m.shininess) : 0.0;
    return u_ambient * m.diffuse + lit * u_light_color * (m.diffuse * ndl + m.specular * spec);
}
