"""``path-detail bake paths.json|drawing.svg [-o height.png|.exr] [--size W[xH]] [--supersample K]
[--normal normal.png|.exr] [--material id.png] [--mid-level M] [--scale S] [--report r.json]``

The exact solid (``docs/geometry.md``) rasterized to a height map, box filtered over ``K × K`` samples a
texel, with its normal and material maps, for engines without the shader. Usage::

    path-detail bake samples/bricks.paths.json --size 4096 -o bricks-height.exr --normal bricks-normal.png
    path-detail bake ornament.svg -o height.png --material id.png --report r.json
    path-detail vectorize height.png                   # the paths back (the flags bake prints, if any)

Heights are stored as ``value = mid_level + h / scale`` (texture units), the convention ``vectorize``
reads; by default its own mid-level and scale, or a larger scale when the heights would not fit a PNG.
"""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path

import typer

from .common import UsageError, atomic_output, check_destination, console, handles_errors, out, progress, write_report


def default_output(src: Path) -> Path:
    """``bricks.paths.json`` → ``bricks.height.png``; ``ornament.svg`` → ``ornament.height.png``."""
    name = src.name
    for suffix in (".paths.json", ".json", ".svg"):
        if name.lower().endswith(suffix):
            return src.with_name(name[: -len(suffix)] + ".height.png")
    return src.with_name(src.stem + ".height.png")


def _check_suffix(path: Path, allowed: tuple[str, ...], option: str) -> None:
    if path.suffix.lower() not in allowed:
        raise UsageError(f"{option} {path}: expected {' or '.join(allowed)} (got {path.suffix or 'no suffix'!r})")


@handles_errors
def bake(
    source: Path = typer.Argument(..., help="paths.json (format path-detail/paths v1) or an SVG drawing."),
    output: Path | None = typer.Option(None, "-o", "--output",
                                       help="Height map: .png (16-bit) or .exr (float) (default: NAME.height.png)."),
    size: str = typer.Option("1024", "--size", help="Texels W or WxH (the map covers UV [0,1]²)."),
    supersample: int | None = typer.Option(
        None, "--supersample", min=1, max=16,
        help="Samples per texel along each axis, averaged (box filter) (default: 4, or fewer so that "
             "K × the larger side stays within 8192)."),
    normal: Path | None = typer.Option(None, "--normal",
                                       help="Also write the tangent-space normal map (.png 16-bit or .exr)."),
    material: Path | None = typer.Option(None, "--material", help="Also write the material index map (.png)."),
    mid_level: float | None = typer.Option(None, "--mid-level",
                                           help="Stored value of the base surface (default: vectorize's)."),
    scale: float | None = typer.Option(
        None, "--scale", help="Height of a full-range value in texture units (default: vectorize's, or the "
                              "smallest that fits the heights in a PNG)."),
    report: Path | None = typer.Option(None, "--report", help="Write the figures as JSON."),
) -> None:
    """Rasterize the exact solid into height, normal and material maps (box filtered) for other engines."""
    from path_detail.encode import bake as bk
    from path_detail.encode.elements import flatten
    from path_detail.encode.encoder import load_any
    from path_detail.render.camera import parse_size

    t0 = time.perf_counter()
    dest = output or default_output(source)
    _check_suffix(dest, bk.HEIGHT_SUFFIXES, "-o")
    check_destination(dest, "-o")  # before the work: the default beside the input too
    if normal is not None:
        _check_suffix(normal, bk.NORMAL_SUFFIXES, "--normal")
        check_destination(normal, "--normal")
    if material is not None:
        _check_suffix(material, bk.MATERIAL_SUFFIXES, "--material")
        check_destination(material, "--material")
    named = [p.resolve() for p in (dest, normal, material, report) if p is not None]
    if len(set(named)) < len(named):
        raise UsageError("-o, --normal, --material and --report must name different files")
    width, height = parse_size(size)
    k = supersample or default_supersample(width, height)
    vec_mid, vec_scale = vectorize_defaults()
    mid_level = vec_mid if mid_level is None else mid_level
    if not math.isfinite(mid_level):
        raise UsageError(f"--mid-level: must be a number (got {mid_level!r})")
    if scale is not None and not (math.isfinite(scale) and scale > 0):
        raise UsageError(f"--scale: must be a positive number (got {scale!r})")

    loaded = load_any(source)
    els = flatten(loaded.scene)
    h_min = float(els.min_h.min()) if els.n else 0.0
    h_top = float(els.max_h.max()) if els.n else 0.0
    h_min, h_top = min(h_min, 0.0), max(h_top, 0.0)
    png = dest.suffix.lower() == ".png"
    if png and (not 0.0 <= mid_level <= 1.0 or (h_min < 0.0 and mid_level <= 0.0)
                or (h_top > 0.0 and mid_level >= 1.0)):
        # the base (h = 0) is stored as the mid-level itself: no --scale moves it into the PNG's [0, 1]
        side = ("within [0, 1] (the base is stored as it)" if not 0.0 <= mid_level <= 1.0 else
                "above 0 (the paths go below the base)" if h_min < 0.0 and mid_level <= 0.0 else
                "below 1 (the paths rise above the base)")
        raise UsageError(f"--mid-level {mid_level:g}: a PNG holds [0, 1], so the mid-level must be {side}; "
                         "no --scale can fit it (or write .exr)")
    if scale is None:
        scale = bk.fitting_scale(h_min, h_top, mid_level, vec_scale) if png else vec_scale
    if png:
        bk.check_fits(h_min, h_top, mid_level, scale)
    for w in loaded.warnings:
        console.print(f"[yellow]warning:[/] {w}", soft_wrap=True)

    with progress() as bar:
        task = bar.add_task(f"baking {source.name} at {width}x{height}, {k}x{k} samples a texel", total=None)

        def on_tile(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        baked = bk.bake(els, width, height, supersample=k, materials=material is not None, on_tile=on_tile)
    t_bake = time.perf_counter() - t0
    meta = {"pathdetail:source": source.name, "pathdetail:supersample": str(k)}
    with contextlib.ExitStack() as stack:  # every file written to its temporary name before any is renamed
        bk.write_height(stack.enter_context(atomic_output(dest)), baked.height, mid_level, scale, meta)
        if normal is not None:
            bk.write_normal(stack.enter_context(atomic_output(normal)), baked.height, meta)
        if baked.material is not None:
            bk.write_material(stack.enter_context(atomic_output(material)), baked.material,
                              1 + len(baked.material_ids), meta)
    seconds = time.perf_counter() - t0

    widest_px = 2.0 * (float(els.extent.max()) if els.n else 0.0) * max(width, height)
    flags = vectorize_flags(mid_level, scale, widest_px)
    ids = ["(base)", *baked.material_ids]
    rep = {
        "input": str(source), "output": str(dest), "normal": str(normal) if normal else None,
        "material": str(material) if material else None, "width": width, "height": height,
        "supersample": k, "samples_per_texel": k * k, "format": "png16" if png else "exr-float",
        "mid_level": mid_level, "scale": scale, "units": "texture units (1 = the tile)",
        "h_min": h_min, "h_top": h_top,
        "baked_min": float(baked.height.min()), "baked_max": float(baked.height.max()),
        "materials": {str(i): name for i, name in enumerate(ids)},
        "tiles": baked.tiles, "tiles_empty": baked.tiles_empty,
        "seconds": round(seconds, 3), "seconds_bake": round(t_bake, 3),
        "widest_feature_px": round(widest_px, 2), "vectorize": f"path-detail vectorize {dest}{flags}",
        "warnings": list(loaded.warnings),
    }
    write_report(report, rep)
    extra = [p.name for p in (normal, material) if p is not None]
    out.print(
        f"[bold]{source.name}[/] -> {dest}{' + ' + ', '.join(extra) if extra else ''}: {width}x{height}, "
        f"{k}x{k} samples a texel; heights {rep['baked_min']:.6g} .. {rep['baked_max']:.6g} texture units "
        f"stored as {mid_level:g} + h / {scale:g} ({'16-bit PNG' if png else 'float EXR'}); {seconds:.1f} s",
        soft_wrap=True)
    if material is not None:
        out.print("materials: " + ", ".join(f"{i} {name}" for i, name in enumerate(ids)), soft_wrap=True)
    out.print(f"read back with: path-detail vectorize {dest}{flags}", soft_wrap=True)


def default_supersample(width: int, height: int) -> int:
    """4 samples a texel along each axis, fewer where ``k × max(W, H)`` would pass 8192 (at least 1)."""
    return max(1, min(4, 8192 // max(width, height)))


def _vectorize_default(name: str) -> float:
    """The default of ``path-detail vectorize``'s option ``name`` (what it assumes when not told)."""
    import inspect

    from .vectorize_cmd import vectorize

    return inspect.signature(vectorize).parameters[name].default.default


def vectorize_defaults() -> tuple[float, float]:
    """``(mid_level, scale)`` that ``path-detail vectorize`` assumes when not told."""
    return float(_vectorize_default("mid_level")), float(_vectorize_default("scale"))


def vectorize_flags(mid_level: float, scale: float, widest_px: float = 0.0) -> str:
    """The ``vectorize`` options that read back a map stored with this mid-level and scale whose widest
    feature is ``widest_px`` pixels wide ('' for its defaults): its base estimate's window must hold more
    base than feature around a feature's centre line, more than twice the widest feature."""
    vec_mid, vec_scale = vectorize_defaults()
    flags = ""
    if mid_level != vec_mid:
        flags += f" --mid-level {mid_level:.12g}"
    if scale != vec_scale:
        flags += f" --scale {scale:.12g}"
    window = 2 * math.ceil(widest_px) + 1
    if window > int(_vectorize_default("base_window")):
        flags += f" --base-window {window}"
    return flags


def register(app: typer.Typer) -> None:
    app.command("bake")(bake)
