"""The slope model of a perturbed profile (shaders/detail_csg.glsl, SIGMA_SLOPE): point sampling of a scene
with a sine perturbation takes the profile scale as linear along the ray, from sigma and its derivative
along the path (``perturbation_scale_slope``, shaders/detail_data.glsl). A probe shader reads every kind
of perturbation record of a real encoded scene through it, on the real GL context, against the formulas
of docs/format.md and against central differences of its own scale; and the sine-perturbed curve's hits,
which the model makes right to second order, agree with the exact CPU reference far more closely than the
shader-vs-reference tolerance asks."""

from __future__ import annotations

import shutil

import moderngl
import numpy as np
import pytest

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid
from path_detail.render.context import parking_framebuffer
from path_detail.render.detail import as_detail
from path_detail.render.program import SHADER_DIR, build_program
from path_detail.render.reference.image import reference

from helpers import line_path, scene_doc

PROBE = """#version 430 core
#if defined(VERTEX_SHADER)
void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
#elif defined(FRAGMENT_SHADER)
#define HAS_PERTURBATION 1
#include "shading.glsl"
#include "detail_data.glsl"
uniform int u_records[4];
uniform float u_length;
uniform float u_step;
out vec4 o_value;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    float s = u_length * (float(p.x) + 0.5) / 64.0;
    int k = u_records[p.y];
    vec2 v = perturbation_scale_slope(k, s);
    float diff = (perturbation_scale(k, s + u_step) - perturbation_scale(k, s - u_step)) / (2.0 * u_step);
    o_value = vec4(v, diff, perturbation_scale(k, s));
}
#endif
"""

PROFILES = {"v": {"points": [[-0.02, 0.0], [0.0, -0.014], [0.02, 0.0]]}}
LENGTH = 0.6  # every path: (0.2, y) to (0.8, y)
PERTURBATIONS = [
    {"kind": "sine", "amplitude": 0.4, "period": 0.12, "phase": 0.3},
    {"kind": "taper", "start": 1.0, "end": 0.25},
    {"kind": "sampled", "values": [1.0, 0.5, 1.5, 1.2, 0.8, 1.0]},
]


def _expected(pert: dict, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if pert["kind"] == "sine":
        w = 2 * np.pi / pert["period"]
        a = w * s + pert.get("phase", 0.0)
        return 1 + pert["amplitude"] * np.sin(a), pert["amplitude"] * w * np.cos(a)
    if pert["kind"] == "taper":
        rise = pert["end"] - pert["start"]
        return pert["start"] + rise * s / LENGTH, np.full_like(s, rise / LENGTH)
    v = np.asarray(pert["values"])
    x = s / LENGTH * (len(v) - 1)
    i = np.minimum(np.floor(x).astype(int), len(v) - 2)
    return v[i] + (v[i + 1] - v[i]) * (x - i), (v[i + 1] - v[i]) * (len(v) - 1) / LENGTH


@pytest.fixture(scope="module")
def probe_program(ctx, tmp_path_factory):
    directory = tmp_path_factory.mktemp("shaders")
    for source in SHADER_DIR.glob("*.glsl"):
        shutil.copy(source, directory / source.name)
    (directory / "probe_sigma_slope.glsl").write_text(PROBE, encoding="utf-8")
    program = build_program(ctx, "probe_sigma_slope.glsl", "probe_sigma_slope.glsl", None, directory)
    yield program
    program.release()


def _records(detail) -> list[int]:
    """Texel index of each perturbation record, walking the section (docs/format.md)."""
    flat = detail.data.reshape(-1, 4)
    k = detail.header[3]
    out = []
    while len(out) < len(PERTURBATIONS):
        out.append(k)
        kind, _, n, _ = flat[k]
        k += 1 + (-(-int(n) // 4) if int(kind) == 3 else 0)
    return out


def test_scale_and_slope_of_every_kind(ctx, probe_program):
    paths = [line_path((0.2, 0.2 + 0.3 * i), (0.8, 0.2 + 0.3 * i), caps="none", perturbation=p)
             for i, p in enumerate(PERTURBATIONS)]
    detail = as_detail(encode_scene(parse_scene(scene_doc(paths, profiles=PROFILES)).scene).encoded, "slope")
    records = _records(detail)
    kinds = [int(detail.data.reshape(-1, 4)[k][0]) for k in records]
    assert sorted(kinds) == [1, 2, 3]
    textures = detail.upload(ctx)
    target = ctx.texture((64, len(records)), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(probe_program, [])
    step = 1e-3
    try:
        detail.bind_samplers(probe_program)
        def setter(name, value):
            if name in probe_program:
                probe_program[name].value = value

        detail.set_uniforms(setter)
        probe_program["u_records"].value = records + [records[0]] * (4 - len(records))
        probe_program["u_length"].value = LENGTH
        probe_program["u_step"].value = step
        for unit, tex in enumerate(textures):
            tex.use(unit)
        fbo.use()
        vao.render(moderngl.TRIANGLES, vertices=3)
        got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(len(records), 64, 4)
        parking_framebuffer(ctx).use()  # (never leave a released framebuffer bound: as Renderer.release)
    finally:
        for obj in (vao, fbo, target, *textures):
            obj.release()
    s = LENGTH * (np.arange(64) + 0.5) / 64
    by_kind = {1: "taper", 2: "sine", 3: "sampled"}
    for row, kind in enumerate(kinds):
        pert = next(p for p in PERTURBATIONS if p["kind"] == by_kind[kind])
        scale, slope = _expected(pert, s)
        np.testing.assert_allclose(got[row, :, 0], scale, atol=2e-5, err_msg=f"{pert['kind']}: sigma")
        np.testing.assert_allclose(got[row, :, 3], scale, atol=2e-5, err_msg=f"{pert['kind']}: perturbation_scale")
        # the slope: the formulas' derivative, and the central difference of the shader's own scale
        # wherever no sample of the sampled kind's values lies within the step
        np.testing.assert_allclose(got[row, :, 1], slope, rtol=1e-4, atol=1e-3, err_msg=f"{pert['kind']}: slope")
        smooth = np.ones(64, dtype=bool)
        if pert["kind"] == "sampled":
            knots = LENGTH * np.arange(len(pert["values"])) / (len(pert["values"]) - 1)
            smooth = np.abs(s[:, None] - knots[None, :]).min(axis=1) > 2 * step
        scale_tol = 1e-2 * np.abs(slope).max()  # central differences of float32 scales
        np.testing.assert_allclose(got[row, smooth, 1], got[row, smooth, 2], atol=scale_tol,
                                   err_msg=f"{pert['kind']}: slope against differences")


@pytest.mark.parametrize("view", ["down", "oblique", "low", "grazing"])
def test_sine_curve_hits_are_right_to_second_order(ctx, view):
    """With the scale constant along the ray the sine-perturbed curve's hits were off by 0.4-1.1e-6 texture
    units on average on its feature pixels in three of these views (the probing's bisection ending within
    its bracket); with the slope model the mean is 0.2-0.5e-7."""
    from test_render_detail import CATALOGUE, FOV, VIEWS, _camera, _compare, _encode, _render

    from path_detail.render.bench.suite import SAMPLES
    from path_detail.render.mesh import load_mesh

    plane = load_mesh(SAMPLES / "plane.obj")
    paths, focus = CATALOGUE["sine_curve"]
    res, detail = _encode(paths)
    cam = _camera(plane, focus, VIEWS[view], fov=FOV[view])
    frame, defines = _render(ctx, plane, detail, cam, shadows=False)
    assert defines["HAS_CURVED_PERTURBATION"] == 1  # the slope model's variants
    ref = reference(Solid(res.elements), cam)
    _, feature, _, dh = _compare(ctx, plane, frame, ref, cam, f"sine_curve/{view}")
    assert dh[feature].max() < 1e-5, f"{view}: worst {dh[feature].max():.2e}"
    assert dh[feature].mean() < 2e-7, f"{view}: mean {dh[feature].mean():.2e}"
