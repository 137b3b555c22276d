"""``path-detail render MODEL``: draw a mesh with its path-based detail, headless (EGL).

Examples::

    path-detail render samples/plane.obj -o plane.png
    path-detail render samples/sphere.obj --view 20,30,3 --light 120,40 --size 800x600 -o s.exr
    path-detail render model.glb --detail engraving.svg --aov depth,normal,feature --report r.json

Detail: ``--detail FILE`` (an encoded ``.exr``, or a ``.paths.json`` / ``.svg`` encoded on the fly and
cached), else a sidecar next to the model (``model.exr``, ``model.paths.json``, ``model.svg``), else
none (the base surface). ``--aov`` writes ``OUT.<name>.exr`` beside the output.

The image is drawn once: the summary and ``--report`` give the time from the command's start to the
written image (start: imports; load, GL context, compile, draw, write). ``--time`` (or ``--frames N`` / ``--warmup N``)
then also times that many more frames for ms/frame. ``--compare`` times each method (its label is a
measured ratio): the median of ``COMPARE_FRAMES`` frames after the image it shows. ``--turntable`` draws
each frame once and reports the medians of those draws.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from path_detail.encode.tolerances import DEFAULT_AA_SAMPLES, DEFAULT_FOV

from .common import Timer, UsageError, atomic_output, handles_errors, out, write_report

AOV_NAMES = ("depth", "normal", "feature")
TIME_FRAMES = 5  # --time: timed frames; each is drawn after the image, which is their warm-up
COMPARE_FRAMES = 3  # --compare: timed frames per method (a measured ratio), after the image it shows


def _aov_list(text: str | None) -> list[str]:
    if not text:
        return []
    names = [a.strip().lower() for a in text.split(",") if a.strip()]
    bad = [a for a in names if a not in AOV_NAMES]
    if bad:
        raise UsageError(f"--aov: unknown buffer(s) {', '.join(bad)} (choose from {', '.join(AOV_NAMES)})")
    return list(dict.fromkeys(names))


@handles_errors
def render(
    model: Annotated[Path, typer.Argument(help="Mesh file (OBJ, PLY, glTF, GLB).")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Image: .png / .tif / .jpg (8-bit "
                                                 "sRGB) or .exr (linear float). Default: MODEL_STEM.png here.")] = None,
    detail: Annotated[Path | None, typer.Option("--detail", help="Encoded .exr, or .paths.json / .svg.")] = None,
    no_detail: Annotated[bool, typer.Option("--no-detail", help="Ignore any sidecar detail.")] = False,
    size: Annotated[str, typer.Option("--size", help="WxH pixels.")] = "512x512",
    view: Annotated[str | None, typer.Option("--view", help="AZIMUTH,ELEVATION[,DISTANCE]: degrees around "
                                              "the model's centre, distance in bounding radii (2.5).")] = None,
    fov: Annotated[float, typer.Option("--fov", help="Vertical field of view, degrees.")] = DEFAULT_FOV,
    light: Annotated[str | None, typer.Option("--light", help="AZIMUTH,ELEVATION of the light, degrees.")] = None,
    no_shadows: Annotated[bool, typer.Option("--no-shadows", help="Do not trace shadows (section 5.6).")] = False,
    generic: Annotated[bool, typer.Option("--generic", help="Force the all-on shader variant.")] = False,
    aa: Annotated[bool, typer.Option("--aa", help="Approximate antialiasing (section 5.7): region sampling of "
                                      "isolated features, supersampling where CSG is needed.")] = False,
    samples: Annotated[int | None, typer.Option("--samples", min=1, max=1024, help="Samples per pixel: "
                                                "stratified supersampling (64 makes a converged reference); "
                                                f"with --aa, its supersamples where CSG is needed (default "
                                                f"{DEFAULT_AA_SAMPLES}; 16: finer junctions and ends, near and "
                                                "far, at about twice the time).")] = None,
    flat: Annotated[bool, typer.Option("--flat", help="Do not track the mesh's curvature along the ray.")] = False,
    aov: Annotated[str | None, typer.Option("--aov", help="Extra EXR buffers: depth,normal,feature.")] = None,
    time_it: Annotated[bool, typer.Option("--time", help="Also measure ms/frame after writing the image "
                                           f"(median of {TIME_FRAMES} frames unless --frames).")] = False,
    frames: Annotated[int | None, typer.Option("--frames", min=1, help="Timed frames, median reported (implies "
                                                f"--time; --compare: {COMPARE_FRAMES} by default).")] = None,
    warmup: Annotated[int | None, typer.Option("--warmup", min=0, help="Untimed frames before the timed ones "
                                                "(implies --time; default 0: the image itself is drawn "
                                                "first).")] = None,
    compare: Annotated[str | None, typer.Option("--compare", help="Side by side with baselines, e.g. "
                                                 "ss4,relief1024,relief1024-fsaa (see render/compare.py); "
                                                 "-o gets the labelled composite.")] = None,
    turntable: Annotated[int | None, typer.Option("--turntable", min=1, max=3600,
                                                  help="An orbit of N frames; -o spin.mp4|spin.gif|frames/.")] = None,
    elevation: Annotated[float, typer.Option("--elevation", help="Turntable elevation, degrees.")] = 30.0,
    report: Annotated[Path | None, typer.Option("--report", help="Write a JSON report here.")] = None,
) -> None:
    """Render MODEL with its path-based surface detail into an image (or a turntable)."""
    t_start = time.perf_counter()
    from path_detail.render import camera as cam
    from path_detail.render.context import get_context
    from path_detail.render.detail import load_detail
    from path_detail.render.image import DISPLAY_SUFFIXES, LINEAR_SUFFIXES
    from path_detail.render.mesh import load_mesh
    from path_detail.render.output import aov_path, write_aov, write_color
    from path_detail.render.renderer import Renderer, RenderOptions

    from .material_detail import model_detail

    aovs = _aov_list(aov)
    output = output or Path(f"{model.stem}.png" if turntable is None else f"{model.stem}-spin.gif")
    if turntable is None and output.suffix.lower() not in (*DISPLAY_SUFFIXES, *LINEAR_SUFFIXES):
        raise UsageError(f"-o {output}: unknown image format (use .png, .tif, .jpg or .exr)")
    width, height = cam.parse_size(size)
    view_t = cam.parse_view(view)
    light_t = cam.parse_light(light)
    t_started = time.perf_counter() - t_start  # imports and arguments

    with Timer() as t_load:
        mesh = load_mesh(model)
        source, from_material = model_detail(model, detail, no_detail)
        scene = load_detail(source) if source is not None else None
    camera = cam.orbit_camera(mesh.centre, mesh.radius, view_t, fov, (width, height))
    if turntable is not None:
        _turntable(mesh, source, scene, turntable, elevation, view_t, fov, light_t, (width, height), output,
                   report, compare, shadows=not no_shadows, generic=generic, aa=aa, samples=samples,
                   t_start=t_start)
        return
    if compare:
        _compare(mesh, source, scene, compare, camera, light_t, (width, height), output, report,
                 shadows=not no_shadows, generic=generic, frames=COMPARE_FRAMES if frames is None else frames,
                 warmup=warmup or 0, t_start=t_start)
        return
    timed = time_it or frames is not None or warmup is not None
    # --aa: one draw whose shader supersamples (where CSG is needed); else `passes` stratified draws
    aa_samples = samples or DEFAULT_AA_SAMPLES
    passes = 1 if aa else (samples or 1)
    options = RenderOptions(shadows=not no_shadows, generic=generic, aa=aa, aa_samples=aa_samples,
                            curved=False if flat else None, aovs=bool(aovs))  # the colour alone unless asked
    with Timer() as t_context:
        ctx = get_context()
    with Timer() as t_compile:
        renderer = Renderer(mesh, (width, height), scene, options, ctx=ctx)
        renderer.set_scene(camera, light_t)  # compiles the variant the view is drawn with
    with Timer() as t_draw:
        frame = renderer.render(camera, light_t, samples=passes)  # the read-back waits for the draw
    _check_gl(renderer)

    written = [str(output)]
    with Timer() as t_write:
        with atomic_output(output) as tmp:
            write_color(tmp, frame, output.suffix)
        for name in aovs:
            dest = aov_path(output, name)
            with atomic_output(dest) as tmp:
                write_aov(tmp, frame, name)
            written.append(f"{dest} ({name})")
    seconds = {"start": t_started, "load": t_load.seconds, "context": t_context.seconds, "compile": t_compile.seconds,
               "draw": t_draw.seconds, "write": t_write.seconds, "to_image": time.perf_counter() - t_start}
    timing = None
    if timed:
        timing = renderer.time(camera, light_t, frames=TIME_FRAMES if frames is None else frames,
                               warmup=warmup or 0, samples_per_pixel=passes)
        _check_gl(renderer)

    detail_text = "none (base surface)"
    if scene is not None:
        detail_text = scene.source if scene.encoded_from is None else f"{scene.encoded_from} (encoded, cached)"
    if from_material is not None:
        detail_text = from_material
    uv_text = "from the file" if mesh.uv_source == "file" else f"xatlas, {mesh.charts} charts"
    defines = renderer.drawn_defines  # the variant the view was drawn with (--aa: the pyramid only if needed)
    table = Table(show_header=False, box=None, pad_edge=False)
    table.add_row("mesh", f"{model} · {len(mesh.faces)} triangles · UVs {uv_text}")
    table.add_row("detail", detail_text)
    empty = " · after the empty pass" if renderer.empty_pass_drawn else ""  # (the plain base shaded first)
    far = " · after the far pass" if renderer.far_pass_drawn else ""  # (the far views' statistics alone first)
    table.add_row("variant", " ".join(f"{k}={v}" for k, v in defines.items()) + empty + far)
    table.add_row("image", f"{width}×{height} · view {view_t[0]:g},{view_t[1]:g},{view_t[2]:g} · "
                  f"light {light_t[0]:g},{light_t[1]:g}")
    sampling = f"--aa, {aa_samples} supersamples where CSG is needed" if aa else f"{passes} spp"
    table.add_row("time", f"{seconds['to_image']:.2f} s to the written image (start {seconds['start']:.2f} · "
                  f"load {seconds['load']:.2f} · "
                  f"GL context {seconds['context']:.2f} · compile {seconds['compile']:.2f} · draw "
                  f"{seconds['draw']:.2f} · write {seconds['write']:.2f}; {sampling}"
                  f"{', one draw' if passes == 1 else ''})")
    if timing is not None:
        table.add_row("", f"{timing.ms_per_frame:.2f} ms/frame (median of {timing.frames} more frames after "
                      f"{timing.warmup} warm-up) on {renderer.gl_renderer}")
    else:
        table.add_row("", f"on {renderer.gl_renderer}; --time measures ms/frame")
    table.add_row("wrote", "\n".join(written))
    out.print(table)
    write_report(report, {
        "command": "render",
        "model": str(model),
        "triangles": int(len(mesh.faces)),
        "uv_source": mesh.uv_source,
        "charts": mesh.charts,
        "detail": None if scene is None else scene.source,
        "encoded_from": None if scene is None else scene.encoded_from,
        "detail_from_material": from_material,
        "output": str(output),
        "aovs": aovs,
        "width": width,
        "height": height,
        "view": list(view_t),
        "fov": fov,
        "light": list(light_t),
        "aa": aa,
        "empty_pass": renderer.empty_pass_drawn,
        "far_pass": renderer.far_pass_drawn,
        "samples": aa_samples if aa else passes,
        "seconds": seconds,  # from the command's start to the written image, and its parts
        "timed": timing is not None,
        "frames": 0 if timing is None else timing.frames,
        "warmup": 0 if timing is None else timing.warmup,
        "ms_per_frame": None if timing is None else timing.ms_per_frame,
        "ms_all": [] if timing is None else timing.ms_all,
        "defines": defines,
        "gl_renderer": renderer.gl_renderer,
        "load_seconds": t_load.seconds,
    })
    renderer.release()


def _check_gl(renderer) -> None:
    error = renderer.ctx.error
    if error != "GL_NO_ERROR":
        raise UsageError(f"OpenGL reported {error} while rendering")


def _compare(mesh, source, scene, methods_text, camera, light, size, output, report, *, shadows, generic,
             frames, warmup, t_start) -> None:
    """``--compare``: the reference, the path shader and the named baselines in one labelled image; each
    method's ms/frame is the median of ``frames`` draws after ``warmup`` more and the image it shows."""
    from path_detail.render.compare import MethodSet, comparison_report, parse_methods, write_comparison
    from path_detail.render.compare import compare as run_compare

    if scene is None:
        raise UsageError("--compare needs detail (a sidecar or --detail)")
    specs = parse_methods(methods_text)
    paths_scene = None
    if source is not None and not str(source).lower().endswith(".exr"):
        from path_detail.encode.encoder import load_any

        paths_scene = load_any(source).scene
    if paths_scene is None and any(sp.kind in ("relief", "geometry") for sp in specs):
        raise UsageError("--compare relief/geometry rasterize the paths: give the .paths.json / .svg, "
                         "not an encoded .exr")
    methods = MethodSet(mesh, paths_scene, scene, size, shadows=shadows, generic=generic)
    try:
        comp = run_compare(methods, specs, camera, light, frames=frames, warmup=warmup)
        with atomic_output(output) as tmp:
            w, h = write_comparison(tmp, comp, format_suffix=output.suffix)
    finally:
        methods.release()
    table = Table(show_header=True, box=None, pad_edge=False)
    for col in ("method", "ms/frame", "FLIP", "texture KiB"):
        table.add_column(col)
    for r in comp.results:
        table.add_row(r.name, "–" if r.ms is None else f"{r.ms:.1f}", f"{r.flip:.4f}",
                      f"{r.texture_bytes / 1024:.1f}" if r.texture_bytes else "–")
    out.print(table)
    for line in comp.skipped:
        out.print(f"skipped: {line}")
    seconds = time.perf_counter() - t_start
    out.print(f"wrote {output} ({w}×{h}) {seconds:.1f} s after the start, reference: {comp.reference.name}; "
              f"ms/frame: median of {frames} frames after {warmup} warm-up and the image shown")
    write_report(report, {"command": "render", "compare": comparison_report(comp), "output": str(output),
                          "width": size[0], "height": size[1], "frames": frames, "warmup": warmup,
                          "seconds": {"to_image": seconds}})


def _turntable(mesh, source, scene, frames, elevation, view, fov, light, size, output, report, compare, *,
               shadows, generic, aa=False, samples=None, t_start) -> None:
    """``--turntable N``: an orbit of N frames, each drawn once (``--compare`` puts the named methods beside
    each frame); ms/frame are the medians of those draws."""
    from path_detail.render.compare import MethodSet, MethodSpec, parse_methods
    from path_detail.render.turntable import output_kind
    from path_detail.render.turntable import turntable as run_turntable

    kind = output_kind(output)
    specs = parse_methods(compare) if compare else []
    paths_scene = None
    if specs and any(sp.kind in ("relief", "geometry") for sp in specs):
        if source is None or str(source).lower().endswith(".exr"):
            raise UsageError("--compare relief/geometry rasterize the paths: give the .paths.json / .svg")
        from path_detail.encode.encoder import load_any

        paths_scene = load_any(source).scene
    methods = MethodSet(mesh, paths_scene, scene, size, shadows=shadows, generic=generic)
    primary = MethodSpec("path", aa=aa, samples=(samples or (DEFAULT_AA_SAMPLES if aa else 1)))
    try:
        if kind == "frames":
            info = run_turntable(methods, output, frames=frames, elevation=elevation, distance=view[2],
                                 start_azimuth=view[0], fov=fov, light=light, compare=specs, primary=primary)
        else:
            with atomic_output(output) as tmp:
                info = run_turntable(methods, output, frames=frames, elevation=elevation, distance=view[2],
                                     start_azimuth=view[0], fov=fov, light=light, compare=specs, format_path=tmp,
                                     primary=primary)
    finally:
        methods.release()
    seconds = time.perf_counter() - t_start
    ms = ", ".join(f"{k} {v:.1f} ms/frame" for k, v in info.ms.items())
    out.print(f"wrote {output} ({info.kind}, {info.frames} frames of {info.size[0]}×{info.size[1]}; {ms}) "
              f"{seconds:.1f} s after the start")
    write_report(report, {"command": "render", "turntable": info.frames, "kind": info.kind, "output": str(output),
                          "width": info.size[0], "height": info.size[1], "frames": info.frames,
                          "ms_per_frame": info.ms, "methods": info.methods, "elevation": elevation,
                          "seconds": {"to_image": seconds}})


def register(app: typer.Typer) -> None:
    app.command("render")(render)
