"""``data_texel`` (shaders/detail_data.glsl) finds texel k at (k % W, k / W) without an integer division: a
float quotient, corrected by the remainder. It must be exact for every k of any width, the widths where the
float quotient is off by one included; a probe shader reads every texel of data textures of awkward widths
through it, on the real GL context, against the array uploaded. With ``CONFIG_DATA_BUFFER`` (the renderer's
default on desktop GL: the grid, and for point sampling the data too) the same texels come from storage
buffers: read back likewise, with the grid's cells and the clamping of indices outside the buffers; and the
renderer's frames are the textures' bit for bit."""

from __future__ import annotations

import shutil

import moderngl
import numpy as np
import pytest

from path_detail.render.bench.suite import SAMPLES, load_bench_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.context import parking_framebuffer
from path_detail.render.detail import as_detail
from path_detail.render.program import SHADER_DIR, build_program
from path_detail.render.renderer import Renderer, RenderOptions

PROBE = """#version 430 core
#if defined(VERTEX_SHADER)
void main() {
    vec2 corner = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
#elif defined(FRAGMENT_SHADER)
#include "config.glsl"
#include "shading.glsl"
#include "detail_data.glsl"
uniform int u_out_width;
uniform int u_read_grid;
out vec4 o_texel;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int k = p.y * u_out_width + p.x;
    // the grid: cell (k % N, k / N), from one row before the grid to one after it
    o_texel = u_read_grid != 0 ? grid_cell(ivec2(k % u_grid_size.x, k / u_grid_size.x - 1)) : data_texel(k - 2);
}
#endif
"""


@pytest.fixture(scope="module")
def probe_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("shaders")
    for source in SHADER_DIR.glob("*.glsl"):
        shutil.copy(source, directory / source.name)
    (directory / "probe_data_texel.glsl").write_text(PROBE, encoding="utf-8")
    return directory


@pytest.fixture(scope="module")
def probe_program(ctx, probe_dir):
    program = build_program(ctx, "probe_data_texel.glsl", "probe_data_texel.glsl", None, probe_dir)
    yield program
    program.release()


def _read(ctx, program, n, bind):
    """Draw the probe over n texels of output with `bind` binding its inputs; the texels read."""
    out_w = 128
    out_h = -(-n // out_w)
    target = ctx.texture((out_w, out_h), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(program, [])
    try:
        program["u_out_width"].value = out_w
        bind()
        fbo.use()
        vao.render(moderngl.TRIANGLES, vertices=3)
        got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)[:n]
        parking_framebuffer(ctx).use()  # (never leave a released framebuffer bound: as Renderer.release)
    finally:
        for obj in (vao, fbo, target):
            obj.release()
    return got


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

    def bind():
        probe_program["u_data"].value = 0
        probe_program["u_data_width"].value = width
        probe_program["u_read_grid"].value = 0
        data.use(0)

    try:
        got = _read(ctx, probe_program, n + 2, bind)[2:]  # (the probe reads from k - 2)
    finally:
        data.release()
    want = values.reshape(-1, 4)
    bad = np.flatnonzero((got != want).any(axis=1))
    assert bad.size == 0, f"width {width}: texel {bad[0]} read as index {got[bad[0], 0] / 4:g}"


def test_storage_buffers_hold_the_texels_in_order(ctx, probe_dir):
    program = build_program(ctx, "probe_data_texel.glsl", "probe_data_texel.glsl", {"CONFIG_DATA_BUFFER": 2},
                            probe_dir)
    n, (gn, gm) = 1000, (7, 5)
    data = np.arange(4 * n, dtype=np.float32).reshape(n, 4)
    grid = -1.0 - np.arange(4 * gn * gm, dtype=np.float32).reshape(gm, gn, 4)  # row j: v cell j
    buffers = [ctx.buffer(grid.tobytes()), ctx.buffer(data.tobytes())]

    def bind(read_grid):
        def go():
            program["u_grid_size"].value = (gn, gm)
            program["u_read_grid"].value = read_grid
            for k, b in enumerate(buffers):  # as Detail.bind: grid on binding 0, data on 1
                b.bind_to_storage_buffer(k)
        return go

    try:
        texels = _read(ctx, program, n + 4, bind(0))
        cells = _read(ctx, program, gn * (gm + 2), bind(1))
    finally:
        program.release()
        for b in buffers:
            b.release()
    # texel k at k; indices before and past the buffer clamped to its ends (reads k - 2 for k = 0 .. n + 3)
    np.testing.assert_array_equal(texels[2:n + 2], data)
    np.testing.assert_array_equal(texels[:2], data[[0, 0]])
    np.testing.assert_array_equal(texels[n + 2:], data[[n - 1, n - 1]])
    # cell (i, j) at j N + i; rows -1 and M clamped to rows 0 and M - 1
    rows = cells.reshape(gm + 2, gn, 4)
    np.testing.assert_array_equal(rows[1:-1], grid)
    np.testing.assert_array_equal(rows[0], grid[0])
    np.testing.assert_array_equal(rows[-1], grid[-1])


@pytest.mark.parametrize("name, options", [("letters.paths.json", {}), ("curve.paths.json", {}),
                                           ("sphere.obj", {"aa": True})])
def test_the_renderer_draws_the_same_pixels_from_buffers_and_textures(ctx, name, options):
    scene = load_bench_scene(SAMPLES / name)
    detail = as_detail(scene.encoded.encoded, scene.name)
    cam = orbit_camera(scene.mesh.centre, scene.mesh.radius, (20.0, 40.0, 1.2), 35.0, (48, 48))
    frames = {}
    for buffers in (True, False):
        r = Renderer(scene.mesh, (48, 48), detail, RenderOptions(data_buffers=buffers, **options), ctx=ctx)
        level = (1 if options.get("aa") else 2) if buffers else 0  # --aa: the grid alone
        assert r.defines.get("CONFIG_DATA_BUFFER", 0) == level
        assert ("u_grid" in r.program) == (level < 1) and ("u_data" in r.program) == (level < 2)
        frames[buffers] = r.render(cam, (60.0, 50.0))
        r.release()
    for arr in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(frames[True], arr), getattr(frames[False], arr), err_msg=arr)
