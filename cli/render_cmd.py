"""``path-detail render MODEL``: draw a mesh with its path-based detail, headless (EGL).

Examples::

    path-detail render samples/plane.obj -o plane.png
    path-detail render samples/sphere.obj --view 20,30,3 --light 120,40 --size 800x600 -o s.exr
    path-detail render model.glb --detail engraving.svg --aov depth,normal,feature --report r.json

Detail: ``--detail FILE`` (an encoded ``.exr``, or a ``.paths.json`` / ``.svg`` encoded on the fly and
cached), else a sidecar next to the model (``model.exr``, ``model.paths.json``, ``model.svg``), else
none (the base surface). ``--aov`` writes ``OUT.<name>.exr`` beside the output.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from .common import Timer, UsageError, atomic_output, handles_errors, out, write_report

AOV_NAMES = ("depth", "normal", "feature")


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
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Image: .png (8-bit sRGB) or .exr "
                                                 "(linear float). Default: MODEL_STEM.png here.")] = None,
    detail: Annotated[Path | None, typer.Option("--detail", help="Encoded .exr, or .paths.json / .svg.")] = None,
    no_detail: Annotated[bool, typer.Option("--no-detail", help="Ignore any sidecar detail.")] = False,
    size: Annotated[str, typer.Option("--size", help="WxH pixels.")] = "512x512",
    view: Annotated[str | None, typer.Option("--view", help="AZIMUTH,ELEVATION[,DISTANCE]: degrees around "
                                              "the model's centre, distance in bounding radii (2.5).")] = None,
    fov: Annotated[float, typer.Option("--fov", help="Vertical field of view, degrees.")] = 35.0,
    light: Annotated[str | None, typer.Option("--light", help="AZIMUTH,ELEVATION of the light, degrees.")] = None,
    no_shadows: Annotated[bool, typer.Option("--no-shadows", help="Do not trace shadows (section 5.6).")] = False,
    generic: Annotated[bool, typer.Option("--generic", help="Force the all-on shader variant.")] = False,
    aa: Annotated[bool, typer.Option("--aa", help="Approximate antialiasing (section 5.7): region sampling of "
                                      "isolated features, supersampling where CSG is needed.")] = False,
    samples: Annotated[int | None, typer.Option("--samples", min=1, max=1024, help="Samples per pixel: "
                                                "stratified supersampling (64 makes a converged reference); "
                                                "with --aa, its supersamples (default 4).")] = None,
    flat: Annotated[bool, typer.Option("--flat", help="Do not track the mesh's curvature along the ray.")] = False,
    aov: Annotated[str | None, typer.Option("--aov", help="Extra EXR buffers: depth,normal,feature.")] = None,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Timed frames (median reported).")] = 5,
    warmup: Annotated[int, typer.Option("--warmup", min=0, help="Untimed frames before timing.")] = 2,
    compare: Annotated[str | None, typer.Option("--compare", help="Side by side with baselines, e.g. "
                                                 "ss4,relief1024,relief1024-fsaa (see render/compare.py); "
                                                 "-o gets the labelled composite.")] = None,
    turntable: Annotated[int | None, typer.Option("--turntable", min=1, max=3600,
                                                  help="An orbit of N frames; -o spin.mp4|spin.gif|frames/.")] = None,
    elevation: Annotated[float, typer.Option("--elevation", help="Turntable elevation, degrees.")] = 30.0,
    report: Annotated[Path | None, typer.Option("--report", help="Write a JSON report here.")] = None,
) -> None:
    """Render MODEL with its path-based surface detail into an image (or a turntable)."""
    from path_detail.render import camera as cam
    from path_detail.render.detail import find_sidecar, load_detail
    from path_detail.render.image import DISPLAY_SUFFIXES, LINEAR_SUFFIXES
    from path_detail.render.mesh import load_mesh
    from path_detail.render.output import aov_path, write_aov, write_color
    from path_detail.render.renderer import Renderer, RenderOptions

    aovs = _aov_list(aov)
    output = output or Path(f"{model.stem}.png" if turntable is None else f"{model.stem}-spin.gif")
    if turntable is None and output.suffix.lower() not in (*DISPLAY_SUFFIXES, *LINEAR_SUFFIXES):
        raise UsageError(f"-o {output}: unknown image format (use .png, .tif, .jpg or .exr)")
    width, height = cam.parse_size(size)
    view_t = cam.parse_view(view)
    light_t = cam.parse_light(light)

    with Timer() as t_load:
        mesh = load_mesh(model)
        source = None if no_detail else (detail or find_sidecar(model))
        from_material = None
        if source is None and not no_detail:
            from .material_detail import find_displacement, vectorized_detail

            ref = find_displacement(model)
            if ref is not None:
                source, reused = vectorized_detail(model, ref)
                from_material = (f"{ref.where}: {ref.keyword} {ref.path.name} "
                                 f"(vectorized{', cached' if reused else ''} → {source.name})")
        scene = load_detail(source) if source is not None else None
    camera = cam.orbit_camera(mesh.centre, mesh.radius, view_t, fov, (width, height))
    if turntable is not None:
        _turntable(mesh, source, scene, turntable, elevation, view_t, fov, light_t, (width, height), output,
                   report, compare, shadows=not no_shadows, generic=generic, aa=aa, samples=samples)
        return
    if compare:
        _compare(mesh, source, scene, compare, camera, light_t, (width, height), output, report,
                 shadows=not no_shadows, generic=generic, frames=frames, warmup=warmup)
        return
    # --aa: one draw whose shader supersamples (where CSG is needed); else `passes` stratified draws
    aa_samples = samples or 4
    passes = 1 if aa else (samples or 1)
    options = RenderOptions(shadows=not no_shadows, generic=generic, aa=aa, aa_samples=aa_samples,
                            curved=False if flat else None)
    renderer = Renderer(mesh, (width, height), scene, options)
    frame = renderer.render(camera, light_t, samples=passes)
    timing = renderer.time(camera, light_t, frames=frames, warmup=warmup, samples_per_pixel=passes)
    error = renderer.ctx.error
    if error != "GL_NO_ERROR":
        raise UsageError(f"OpenGL reported {error} while rendering")

    written = [str(output)]
    with atomic_output(output) as tmp:
        write_color(tmp, frame, output.suffix)
    for name in aovs:
        dest = aov_path(output, name)
        with atomic_output(dest) as tmp:
            write_aov(tmp, frame, name)
        written.append(f"{dest} ({name})")

    detail_text = "none (base surface)"
    if scene is not None:
        detail_text = scene.source if scene.encoded_from is None else f"{scene.encoded_from} (encoded, cached)"
    if from_material is not None:
        detail_text = from_material
    uv_text = "from the file" if mesh.uv_source == "file" else f"xatlas, {mesh.charts} charts"
    defines = renderer.defines
    table = Table(show_header=False, box=None, pad_edge=False)
    table.add_row("mesh", f"{model} · {len(mesh.faces)} triangles · UVs {uv_text}")
    table.add_row("detail", detail_text)
    table.add_row("variant", " ".join(f"{k}={v}" for k, v in defines.items()))
    table.add_row("image", f"{width}×{height} · view {view_t[0]:g},{view_t[1]:g},{view_t[2]:g} · "
                  f"light {light_t[0]:g},{light_t[1]:g}")
    sampling = f"--aa, {aa_samples} supersamples where CSG is needed" if aa else f"{passes} spp"
    table.add_row("time", f"{timing.ms_per_frame:.2f} ms/frame ({sampling}; median of {timing.frames}, "
                  f"{timing.warmup} warm-up) on {renderer.gl_renderer}")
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
        "samples": aa_samples if aa else passes,
        "frames": timing.frames,
        "warmup": timing.warmup,
        "ms_per_frame": timing.ms_per_frame,
        "ms_all": timing.ms_all,
        "defines": defines,
        "gl_renderer": renderer.gl_renderer,
        "load_seconds": t_load.seconds,
    })
    renderer.release()


def _compare(mesh, source, scene, methods_text, camera, light, size, output, report, *, shadows, generic,
             frames, warmup) -> None:
    """``--compare``: the reference, the path shader and the named baselines in one labelled image."""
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
    out.print(f"wrote {output} ({w}×{h}), reference: {comp.reference.name}")
    write_report(report, {"command": "render", "compare": comparison_report(comp), "output": str(output),
                          "width": size[0], "height": size[1], "frames": frames})


def _turntable(mesh, source, scene, frames, elevation, view, fov, light, size, output, report, compare, *,
               shadows, generic, aa=False, samples=None) -> None:
    """``--turntable N``: an orbit of N frames (``--compare`` puts the named methods beside each frame)."""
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
    primary = MethodSpec("path", aa=aa, samples=(samples or (4 if aa else 1)))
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
    ms = ", ".join(f"{k} {v:.1f} ms/frame" for k, v in info.ms.items())
    out.print(f"wrote {output} ({info.kind}, {info.frames} frames of {info.size[0]}×{info.size[1]}; {ms})")
    write_report(report, {"command": "render", "turntable": info.frames, "kind": info.kind, "output": str(output),
                          "width": info.size[0], "height": info.size[1], "frames": info.frames,
                          "ms_per_frame": info.ms, "methods": info.methods, "elevation": elevation})


def register(app: typer.Typer) -> None:
    app.command("render")(render)
