"""Renderer benchmark: ms/frame of the specialized shader variant against the generic (all-on) one and
against a trivial shader that only samples one texture per fragment (the floor of this machine).

    python -m path_detail.render.bench.variants --size 512 --frames 3 --report bench.json

Times are medians of ``frames`` draws after a warm-up, ``ctx.finish()`` around each draw, all measured
in one run on one context, so ratios are comparable; on a CPU rasterizer (llvmpipe) report ratios, not
frame rates. Scenes: a synthetic one of isolated straight grooves (the paper's simplest case, where the
specialized variant gains most) and the samples with a sidecar detail.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import moderngl
import numpy as np

from path_detail.encode.tolerances import DEFAULT_FOV, DEFAULT_LIGHT

from ..camera import orbit_camera
from ..context import get_context, gl_renderer
from ..detail import Detail, as_detail, find_sidecar, load_detail
from ..mesh import MeshData, load_mesh
from ..renderer import Renderer, RenderOptions, time_frames

SAMPLES = Path(__file__).resolve().parents[2] / "samples"

_TRIVIAL_VS = """#version 430 core
in vec3 in_position;
in vec2 in_uv;
uniform mat4 u_view_projection;
out vec2 v_uv;
void main() { v_uv = in_uv; gl_Position = u_view_projection * vec4(in_position, 1.0); }
"""
_TRIVIAL_FS = """#version 430 core
in vec2 v_uv;
uniform sampler2D u_tex;
out vec4 o_color;
void main() { o_color = texture(u_tex, v_uv); }
"""


def isolated_grooves_scene(n: int = 8) -> dict:
    """A paths.json document: ``n`` parallel straight V grooves across the tile, open ends, far apart."""
    paths = [{"start": [0.0, (k + 0.5) / n], "segments": [{"kind": "line", "to": [1.0, (k + 0.5) / n]}],
              "profile": "v", "caps": "none"} for k in range(n)]
    return {"format": "path-detail/paths", "version": 1,
            "profiles": {"v": {"points": [[-0.012, 0.0], [0.0, -0.01], [0.012, 0.0]]}}, "paths": paths}


def trivial_ms(ctx: moderngl.Context, mesh: MeshData, camera, size: tuple[int, int], frames: int,
               warmup: int) -> float:
    """ms/frame of drawing ``mesh`` with a shader that samples one RGBA8 texture per fragment."""
    prog = ctx.program(vertex_shader=_TRIVIAL_VS, fragment_shader=_TRIVIAL_FS)
    data = mesh.interleaved()
    vbo = ctx.buffer(np.ascontiguousarray(data[:, [0, 1, 2, 6, 7]]).tobytes())
    ibo = ctx.buffer(mesh.faces.astype(np.uint32).tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 2f", "in_position", "in_uv")], index_buffer=ibo,
                           index_element_size=4)
    tex = ctx.texture((256, 256), 4, np.random.default_rng(0).integers(0, 255, 256 * 256 * 4, np.uint8).tobytes())
    color = ctx.texture(size, 4, dtype="f4")
    depth = ctx.depth_renderbuffer(size)
    fbo = ctx.framebuffer([color], depth)
    prog["u_view_projection"].write(camera.view_projection.astype(np.float32).T.copy().tobytes())

    def draw() -> None:
        fbo.use()
        fbo.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        tex.use(0)
        vao.render(moderngl.TRIANGLES)

    ms = time_frames(ctx, draw, draw, frames, warmup).ms_per_frame
    for obj in (vao, vbo, ibo, tex, fbo, color, depth, prog):
        obj.release()
    return ms


@dataclass
class Row:
    scene: str
    model: str
    specialized_ms: float
    generic_ms: float
    trivial_ms: float
    specialized_defines: dict
    generic_defines: dict

    @property
    def speedup(self) -> float:
        return self.generic_ms / self.specialized_ms


def bench_scene(name: str, mesh: MeshData, detail: Detail, size: int, frames: int, warmup: int,
                view: tuple[float, float, float] = (30.0, 45.0, 2.2)) -> Row:
    ctx = get_context()
    cam = orbit_camera(mesh.centre, mesh.radius, view, DEFAULT_FOV, (size, size))
    light = DEFAULT_LIGHT
    out = {}
    defines = {}
    for generic in (False, True):
        r = Renderer(mesh, (size, size), detail, RenderOptions(generic=generic), ctx=ctx)
        timing = r.time(cam, light, frames=frames, warmup=warmup)
        out[generic] = timing.ms_per_frame
        defines[generic] = r.defines
        r.release()
    floor = trivial_ms(ctx, mesh, cam, (size, size), frames, warmup)
    return Row(name, Path(mesh.source).name, out[False], out[True], floor, defines[False], defines[True])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--frames", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--models", default="plane,cylinder,sphere")
    parser.add_argument("--report", type=Path)
    args = parser.parse_args(argv)

    from path_detail.encode.encoder import encode_scene
    from path_detail.encode.paths import parse_scene

    rows = []
    plane = load_mesh(SAMPLES / "plane.obj")
    res = encode_scene(parse_scene(isolated_grooves_scene()).scene)
    rows.append(bench_scene("isolated straight grooves", plane, as_detail(res.encoded, "isolated"),
                            args.size, args.frames, args.warmup))
    for model in [m for m in args.models.split(",") if m]:
        mesh = load_mesh(SAMPLES / f"{model}.obj")
        side = find_sidecar(mesh.source)
        if side is None:
            continue
        rows.append(bench_scene(side.name, mesh, load_detail(side), args.size, args.frames, args.warmup))
    renderer = gl_renderer(get_context())
    print(f"GL_RENDERER: {renderer}; {args.size}x{args.size}, median of {args.frames} after {args.warmup}")
    print("| scene | model | specialized ms | generic ms | generic / specialized | trivial ms |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.scene} | {r.model} | {r.specialized_ms:.1f} | {r.generic_ms:.1f} | {r.speedup:.2f}x "
              f"| {r.trivial_ms:.2f} |")
    if args.report:
        args.report.write_text(json.dumps({
            "gl_renderer": renderer, "size": args.size, "frames": args.frames, "warmup": args.warmup,
            "rows": [{**r.__dict__, "speedup": r.speedup} for r in rows]}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
