"""The far views' error budget (docs/geometry.md "Far views"): what each part of ``--aa``'s far colour costs
on the sweep's plane (bricks, 128², view 30,35,D, light 60,50; sRGB RMSE against 64 spp over the interior).

    python bench/far_budget.py                  # bench/results/far-budget.{md,json}
    python bench/far_budget.py --distances 8 --report r.json

Rows, all in one process: ``--aa`` as shipped; the exact walk alone (no far views); the same with 16
supersamples, and ``--aa --samples 16`` (its blend starts later, ``render.renderer.far_blend_scale``); 16 spp;
the footprint's statistics alone (their blend weight forced to 1: from the paths, as shipped, within their
range); the same shading from the pyramid alone (the paths' share forced to 0) and from pyramids of 1, 0.5
and 0.25 cells a texel read by an 8×8 grid of nearest taps over the exact footprint (level 0), which
separates the shading model from the stored pyramid's resolution and filter; and the 64-spp reference
against 256 spp at the largest D. The
variants of ``render/shaders/detail_filtered.glsl`` are substituted through the shader assembler's table of
generated files (``render.program.GENERATED``), the finer pyramids built by ``prefilter.build_far`` with
their level-0 size overridden; nothing in the renderer changes. Bad options print one line and exit 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import aa_sweep
from rich.progress import Progress

from path_detail.cli.common import atomic_output
from path_detail.encode.tolerances import DEFAULT_FOV, DEFAULT_LIGHT

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
SHADER = ROOT / "render" / "shaders" / "detail_filtered.glsl"
#: the supersamples of the accurate setting's rows (`--aa --samples 16`)
ACCURATE = aa_sweep.ACCURATE_AA_SAMPLES
#: the statistics alone: far_weight's blend replaced by 1
_WEIGHT = "return smoothstep(k * FAR_BLEND_START, k * FAR_BLEND_FULL, footprint_cells(duv));"
_ALONE = "return 1.0 + 0.0 * smoothstep(k * FAR_BLEND_START, k * FAR_BLEND_FULL, footprint_cells(duv));"
#: ... from the pyramid alone: the paths' share replaced by 0
_SOURCE = "float wp = smoothstep(FAR_PATHS_END, FAR_PYRAMID_FULL, footprint_cells(duv));"
_PYRAMID = "float wp = 1.0 + 0.0 * smoothstep(FAR_PATHS_END, FAR_PYRAMID_FULL, footprint_cells(duv));"
#: the exact footprint's box: 8x8 nearest taps on level 0 in place of the shipped taps
_TAPS_START, _TAPS_END = "    // the footprint's box by hand", "    A = u_far_offset0"
_BOX = """    A = vec4(0.0);
    B = vec4(0.0);
    ivec2 sz = textureSize(u_far0, 0);
    for (int j = 0; j < 8; ++j) {
        for (int i = 0; i < 8; ++i) {
            vec2 uv = sf.uv + ((float(i) + 0.5) / 8.0 - 0.5) * duv.xy + ((float(j) + 0.5) / 8.0 - 0.5) * duv.zw;
            ivec2 t = clamp(ivec2(floor(uv * vec2(sz))), ivec2(0), sz - 1);
            A += texelFetch(u_far0, t, 0);
            B += texelFetch(u_far1, t, 0);
        }
    }
    float taps = 64.0;
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        sys.stderr.write(f"far_budget: {message}\n")
        raise SystemExit(2)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = _Parser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--distances", default="8,16", help="D values, bounding radii (default 8,16).")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--report", type=Path, default=None, help="Write a JSON report of the run.")
    args = ap.parse_args(argv)
    try:
        args.distances = tuple(float(x) for x in args.distances.split(","))
    except ValueError:
        ap.error(f"--distances {args.distances!r}: numbers separated by commas")
    if not args.distances or not all(math.isfinite(d) and d > 0 for d in args.distances):
        ap.error("--distances must be positive numbers")
    if not 16 <= args.size <= 1024:
        ap.error(f"--size {args.size}: from 16 to 1024")
    if args.output.exists() and not args.output.is_dir():
        ap.error(f"-o {args.output}: is not a folder")
    if args.report is not None and args.report.is_dir():
        ap.error(f"--report {args.report}: is a folder")
    return args


def _variant(text: str | None) -> None:
    from path_detail.render import program

    if text is None:
        program.GENERATED.pop(SHADER.name, None)
    else:
        program.GENERATED[SHADER.name] = lambda: text


def run(args: argparse.Namespace, advance) -> dict:
    from path_detail.encode import prefilter
    from path_detail.encode.encoder import encode_scene, load_any
    from path_detail.render.camera import orbit_camera
    from path_detail.render.context import get_context, gl_renderer
    from path_detail.render.detail import load_detail
    from path_detail.render.mesh import load_mesh
    from path_detail.render.renderer import Renderer, RenderOptions, far_blend_scale

    ctx = get_context()
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "bricks.paths.json")
    if not detail.ensure_far():
        raise RuntimeError("the bricks got no far pyramid")
    size = (args.size, args.size)
    shipped = SHADER.read_text(encoding="utf-8")
    if any(line not in shipped for line in (_WEIGHT, _SOURCE, _TAPS_START, _TAPS_END)):
        raise RuntimeError(f"{SHADER.name} no longer has the lines the budget's variants replace")
    a, b = shipped.index(_TAPS_START), shipped.index(_TAPS_END)
    alone = shipped.replace(_WEIGHT, _ALONE)
    pyramid = alone.replace(_SOURCE, _PYRAMID)
    box = (shipped[:a] + _BOX + shipped[b:]).replace(_WEIGHT, _ALONE).replace(_SOURCE, _PYRAMID)

    def cam(d):
        return orbit_camera(mesh.centre, mesh.radius, (aa_sweep.AZIMUTH, aa_sweep.ELEVATION, d), DEFAULT_FOV, size)

    def draw(det, opts, d, samples=1):
        r = Renderer(mesh, size, det, opts, ctx=ctx)
        try:
            return r.render(cam(d), DEFAULT_LIGHT, samples=samples).color
        finally:
            r.release()

    advance("reference")
    refs = {d: draw(detail, RenderOptions(), d, 64) for d in args.distances}
    inside = {d: aa_sweep.interior_mask(refs[d][..., 3]) for d in args.distances}

    def row(label, images):
        return {"label": label,
                "rmse": {f"{d:g}": aa_sweep.srgb_rmse(refs[d], images[d], inside[d]) for d in args.distances},
                "mean": {f"{d:g}": float((images[d] - refs[d])[inside[d], :3].mean()) for d in args.distances}}

    rows = []
    advance("--aa")
    _variant(None)
    rows.append(row("`--aa` (the blend)", {d: draw(detail, RenderOptions(aa=True), d) for d in args.distances}))
    bare = dataclasses.replace(detail, far=None)
    rows.append(row("the exact walk alone (no far views)",
                    {d: draw(bare, RenderOptions(aa=True), d) for d in args.distances}))
    rows.append(row(f"the exact walk alone, {ACCURATE} supersamples",
                    {d: draw(bare, RenderOptions(aa=True, aa_samples=ACCURATE), d) for d in args.distances}))
    rows.append(row(f"`--aa --samples {ACCURATE}` (the blend {far_blend_scale(ACCURATE):g}× later)",
                    {d: draw(detail, RenderOptions(aa=True, aa_samples=ACCURATE), d) for d in args.distances}))
    rows.append(row("16 spp", {d: draw(detail, RenderOptions(), d, 16) for d in args.distances}))
    advance("statistics alone")
    _variant(alone)
    rows.append(row("the statistics alone, from the paths",
                    {d: draw(detail, RenderOptions(aa=True), d) for d in args.distances}))
    _variant(pyramid)
    cpt = detail.grid.shape[1] / detail.far.shape[1]  # grid cells per level-0 texel along u
    rows.append(row(f"the pyramid alone, as stored ({cpt:.2f} cells a texel)",
                    {d: draw(detail, RenderOptions(aa=True), d) for d in args.distances}))
    scene = load_any(SAMPLES / "bricks.paths.json").scene
    els = encode_scene(scene, far=False).elements
    m, n = detail.grid.shape[:2]
    base_size = prefilter.base_size
    _variant(box)
    try:
        for cells in (1.0, 0.5, 0.25):
            advance(f"{cells:g} cells a texel")
            prefilter.base_size = lambda nu, nv, c=cells: (round(nu / c), round(nv / c))
            level0, _ = prefilter.build_far(scene, els, n, m, samples=max(2, round(4 * cells)))
            fine = dataclasses.replace(detail, far=level0)
            unit = "cell" if cells == 1 else "cells"
            rows.append(row(f"the same shading, {cells:g} {unit} a texel, box over the exact footprint",
                            {d: draw(fine, RenderOptions(aa=True), d) for d in args.distances}))
    finally:
        prefilter.base_size = base_size
        _variant(None)
    far_d = max(args.distances)
    advance("256 spp")
    ref256 = draw(detail, RenderOptions(), far_d, 256)
    return {"gl_renderer": gl_renderer(ctx), "size": args.size, "distances": list(args.distances),
            "view": [aa_sweep.AZIMUTH, aa_sweep.ELEVATION], "light": list(DEFAULT_LIGHT), "rows": rows,
            "reference_vs_256": {"D": far_d, "rmse": aa_sweep.srgb_rmse(ref256, refs[far_d], inside[far_d])},
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def markdown(res: dict) -> str:
    ds = [f"{d:g}" for d in res["distances"]]
    out = ["# The far views' error budget", "",
           f"`python bench/far_budget.py` · {res['date']} · bricks on the plane, {res['size']}², view "
           f"{res['view'][0]:g},{res['view'][1]:g},D · light {res['light'][0]:g},{res['light'][1]:g} · "
           f"GL: {res['gl_renderer']}", "",
           "Interior sRGB RMSE against 64 spp (in brackets: the mean linear difference); docs/geometry.md "
           "\"Far views\" reads it.", "",
           "| | " + " | ".join(f"D {d}" for d in ds) + " |", "|---|" + "---:|" * len(ds)]
    for r in res["rows"]:
        out.append(f"| {r['label']} | " + " | ".join(f"{r['rmse'][d]:.4f} ({r['mean'][d]:+.4f})" for d in ds) + " |")
    ref = res["reference_vs_256"]
    out += ["", f"The 64-spp reference against 256 spp at D {ref['D']:g}: {ref['rmse']:.4f}.", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    steps = ["reference", "--aa", "statistics alone", "1 cells a texel", "0.5 cells a texel", "0.25 cells a texel",
             "256 spp"]
    with Progress(transient=True) as progress:
        task = progress.add_task("far budget", total=len(steps))

        def advance(what: str) -> None:
            progress.update(task, description=f"far budget: {what}", completed=steps.index(what))

        res = run(args, advance)
    args.output.mkdir(parents=True, exist_ok=True)
    md, js = args.output / "far-budget.md", args.output / "far-budget.json"
    with atomic_output(js) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")
    with atomic_output(md) as tmp:
        tmp.write_text(markdown(res))
    print(markdown(res))
    if args.report is not None:
        with atomic_output(args.report) as tmp:
            tmp.write_text(json.dumps({"command": "far_budget", "outputs": [str(md), str(js)]}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
