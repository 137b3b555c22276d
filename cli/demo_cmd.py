"""``path-detail demo [-o out/]``: the whole pipeline on the bundled ornament, in about a minute.

1. vectorize ``samples/ornament.png`` (an artist's 16-bit displacement map) → ``ornament.paths.json`` and an
   overlay of the fitted paths, junctions and ends;
2. encode it → ``ornament.exr`` (grid + data textures);
3. render a still on ``samples/plane.obj`` with ``--aa`` → ``ornament.png``;
4. a short turntable → ``ornament-spin.gif``;
5. a comparison with relief mapping → ``ornament-compare.png``;

and prints where each file went (``--report`` writes the figures as JSON).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import typer
from rich.table import Table

from .common import UsageError, atomic_output, console, handles_errors, out, write_json, write_report

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


@handles_errors
def demo(
    output: Path = typer.Option(Path("out"), "-o", "--output", help="Folder for everything the demo writes."),
    size: int = typer.Option(320, "--size", min=32, max=2048, help="Still image size (square)."),
    frames: int = typer.Option(16, "--frames", min=1, max=360, help="Turntable frames."),
    report: Path | None = typer.Option(None, "--report", help="Write the figures as JSON."),
) -> None:
    """Vectorize, encode and render the bundled ornament: a still, a turntable and a relief comparison."""
    from path_detail.encode.encoder import encode_file
    from path_detail.encode.exr import write_encoded
    from path_detail.encode.paths import parse_scene
    from path_detail.render import camera as cam
    from path_detail.render.compare import MethodSet, compare, comparison_report, write_comparison
    from path_detail.render.detail import load_detail
    from path_detail.render.mesh import load_mesh
    from path_detail.render.output import write_color
    from path_detail.render.renderer import Renderer, RenderOptions
    from path_detail.render.turntable import turntable
    from path_detail.vectorize import overlay, pipeline

    image, model = SAMPLES / "ornament.png", SAMPLES / "plane.obj"
    if not image.is_file() or not model.is_file():
        raise UsageError(f"the bundled samples are missing ({SAMPLES}); run the demo from a checkout")
    output.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    files: list[tuple[str, Path]] = []
    figures: dict = {}

    def step(name: str):
        console.print(f"[bold]›[/] {name}")
        return time.perf_counter()

    t0 = step("vectorize samples/ornament.png")
    res = pipeline.vectorize_file(image)
    paths_json = output / "ornament.paths.json"
    write_json(paths_json, res.doc)
    over = output / "ornament-overlay.png"
    with atomic_output(over) as tmp:
        overlay.write(tmp, res.field.height if res.field is not None else np.zeros((res.height, res.width)), res)
    files += [("paths", paths_json), ("overlay", over)]
    figures["vectorize"] = {k: res.stats.get(k) for k in ("paths", "segments", "lines", "quadratics", "profiles",
                                                         "junctions", "ends", "fit_rms_px")}
    figures["vectorize"]["seconds"] = round(time.perf_counter() - t0, 3)

    t0 = step("encode")
    enc = encode_file(paths_json)
    exr = output / "ornament.exr"
    write_encoded(exr, enc.encoded)
    files.append(("textures", exr))
    rep = enc.report()
    figures["encode"] = {k: rep[k] for k in ("grid", "data", "kb", "elements", "special_cells")}
    figures["encode"]["seconds"] = round(time.perf_counter() - t0, 3)

    t0 = step("render a still with --aa")
    mesh = load_mesh(model)
    detail = load_detail(exr)
    view, light = (25.0, 55.0, 1.5), (60.0, 45.0)
    camera = cam.orbit_camera(mesh.centre, mesh.radius, view, cam.DEFAULT_FOV, (size, size))
    renderer = Renderer(mesh, (size, size), detail, RenderOptions(aa=True))
    frame = renderer.render(camera, light)
    still = output / "ornament.png"
    with atomic_output(still) as tmp:
        write_color(tmp, frame, ".png")
    renderer.release()
    files.append(("still", still))
    figures["still_seconds"] = round(time.perf_counter() - t0, 3)

    t0 = step(f"turntable of {frames} frames")
    scene = parse_scene(json.loads(paths_json.read_text())).scene
    small = max(32, size * 3 // 5)
    methods = MethodSet(mesh, scene, detail, (small, small))
    spin = output / "ornament-spin.gif"
    with atomic_output(spin) as tmp:
        info = turntable(methods, spin, frames=frames, elevation=40.0, distance=1.8, format_path=tmp)
    files.append(("turntable", spin))
    figures["turntable"] = {"frames": info.frames, "size": list(info.size), "ms_per_frame": info.ms,
                            "seconds": round(time.perf_counter() - t0, 3)}

    t0 = step("compare with relief mapping")
    cam_c = cam.orbit_camera(mesh.centre, mesh.radius, (25.0, 35.0, 1.2), cam.DEFAULT_FOV, (small, small))
    # ms/frame labels are a measured ratio: 3 timed frames each, after the image shown (no extra warm-up)
    comp = compare(methods, ["path", "relief256"], cam_c, light, reference_samples=16, frames=3, warmup=0)
    cmp_png = output / "ornament-compare.png"
    with atomic_output(cmp_png) as tmp:
        write_comparison(tmp, comp, format_suffix=".png")
    methods.release()
    files.append(("comparison", cmp_png))
    figures["compare"] = comparison_report(comp)
    figures["compare"]["seconds"] = round(time.perf_counter() - t0, 3)
    figures["seconds"] = round(time.perf_counter() - t_all, 3)

    table = Table(show_header=False, box=None, pad_edge=False)
    for what, path in files:
        table.add_row(what, str(path))
    out.print(table)
    v, e = figures["vectorize"], figures["encode"]
    out.print(f"{v['paths']} paths ({v['lines']} lines, {v['quadratics']} quadratics) · grid {e['grid']} · "
              f"{e['kb']:.1f} KB · {figures['seconds']:.1f} s in all")
    write_report(report, {"command": "demo", "files": {w: str(p) for w, p in files}, **figures})


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)
