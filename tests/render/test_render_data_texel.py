"""``data_texel`` (shaders/detail_data.glsl) finds texel k at (k % W, k / W) without an integer division: a
float quotient, corrected by the remainder. It must be exact for every k of any width, the widths where the
float quotient is off by one included; a probe shader reads every texel of data textures of awkward widths
through it, on the real GL context, against the array uploaded."""

from __future__ import annotations

import shutil

import moderngl
import numpy as np
import pytest

from path_detail.render.context import parking_framebuffer
from path_detail.render.program import SHADER_DIR, build_program

PROBE = """#version 430 core
#if defined(VERTEX_SHADER)
void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
#elif defined(FRAGMENT_SHADER)
#include "shading.glsl"
#include "detail_data.glsl"
uniform int u_out_width;
out vec4 o_texel;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    o_texel = data_texel(p.y * u_out_width + p.x);
}
#endif
"""


@pytest.fixture(scope="module")
def probe_program(ctx, tmp_path_factory):
    directory = tmp_path_factory.mktemp("shaders")
    for source in SHADER_DIR.glob("*.glsl"):
        shutil.copy(source, directory / source.name)
    (directory / "probe_data_texel.glsl").write_text(PROBE, encoding="utf-8")
    program = build_program(ctx, "probe_data_texel.glsl", "probe_data_texel.glsl", None, directory)
    yield program
    program.release()


# widths: one column; small primes; just below and above powers of two; the largest texture side llvmpipe
# takes, where k / W is furthest from what float32 rounds
@pytest.mark.parametrize("width, height", [(1, 37), (3, 29), (11, 10), (255, 9), (257, 9), (4093, 5),
                                          (16381, 3)])
def test_every_texel_is_read_at_its_index(ctx, probe_program, width, height):
    if width > ctx.info["GL_MAX_TEXTURE_SIZE"]:
        pytest.skip("wider than this context's textures")
    n = width * height
    values = np.arange(4 * n, dtype=np.float32).reshape(height, width, 4)  # every channel distinct
    data = ctx.texture((width, height), 4, values.tobytes(), dtype="f4")
    data.filter = (moderngl.NEAREST, moderngl.NEAREST)
    out_w = 128
    out_h = -(-n // out_w)
    target = ctx.texture((out_w, out_h), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(probe_program, [])
    try:
        probe_program["u_data"].value = 0
        probe_program["u_data_width"].value = width
        probe_program["u_out_width"].value = out_w
        data.use(0)
        fbo.use()
        vao.render(moderngl.TRIANGLES, vertices=3)
        got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)[:n]
        parking_framebuffer(ctx).use()  # (never leave a released framebuffer bound: as Renderer.release)
    finally:
        for obj in (vao, fbo, target, data):
            obj.release()
    want = values.reshape(-1, 4)
    bad = np.flatnonzero((got != want).any(axis=1))
    assert bad.size == 0, f"width {width}: texel {bad[0]} read as index {got[bad[0], 0] / 4:g}"
