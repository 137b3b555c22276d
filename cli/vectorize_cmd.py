"""``path-detail vectorize in.png``: a displacement map -> paths.json (lines, quadratics, profiles).

Usage::

    path-detail vectorize engraving.png                      # -> engraving.paths.json
    path-detail vectorize depth.exr --invert --scale 0.02 -o depth.paths.json --report r.json
    path-detail vectorize bricks.tif --svg bricks.svg --overlay bricks-overlay.png
    path-detail vectorize armor.png --labels armor-labels.png --tolerance 0.3

Heights follow Blender/Substance: ``h = (value - mid_level) * scale`` texture units (``--invert`` flips the
sign); the image covers UV [0,1]² with v up.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from path_detail.encode.paths import parse_scene
from path_detail.vectorize import heightfield, overlay, pipeline, svgout

from .common import atomic_output, console, handles_errors, out, progress, write_json, write_report


def _default_output(src: Path) -> Path:
    return src.with_name(src.stem + ".paths.json")


@handles_errors
def vectorize(
    image: Path = typer.Argument(..., help="Height/displacement map (PNG, TIFF, EXR, ... any OpenImageIO format)."),
    output: Path | None = typer.Option(None, "-o", "--output", help="paths.json to write (default: IN.paths.json)."),
    mid_level: float = typer.Option(0.5, "--mid-level", help="Value of the base surface."),
    scale: float = typer.Option(heightfield.DEFAULT_SCALE, "--scale",
                                help="Height of a full-range value (0 -> 1) in texture units (1 = the tile)."),
    invert: bool = typer.Option(False, "--invert", help="White is deep (a depth map)."),
    alpha: str = typer.Option("ignore", "--alpha", help="ignore | mask (transparent = no features) | height."),
    tolerance: float = typer.Option(0.5, "--tolerance", help="Fitting tolerance in pixels."),
    profile_points: int = typer.Option(5, "--profile-points", help="Most points per profile polyline."),
    base_window: int = typer.Option(41, "--base-window",
                                    help="Window (px) of the base surface estimate: wider than any feature."),
    features: str = typer.Option("both", "--features", help="both | grooves | ridges."),
    labels: Path | None = typer.Option(None, "--labels", help="Label image: one material per colour."),
    svg: Path | None = typer.Option(None, "--svg", help="Also write the paths as SVG (Inkscape)."),
    overlay_png: Path | None = typer.Option(None, "--overlay", help="Also write the paths drawn over the input."),
    max_size: int = typer.Option(heightfield.DEFAULT_MAX_SIZE, "--max-size",
                                 help="Downsample images larger than this (px), with a warning."),
    report: Path | None = typer.Option(None, "--report", help="Write statistics as JSON."),
) -> None:
    """Vectorize a displacement map of grooves, cracks, engravings or ridges into paths.json."""
    opts = pipeline.Options(mid_level=mid_level, scale=scale, invert=invert, alpha=alpha, tolerance=tolerance,
                            profile_points=profile_points, base_window=base_window, features=features,
                            max_size=max_size)
    dest = output or _default_output(image)
    total = 2 + 4 * (2 if features == "both" else 1)  # heightfield, 4 stages per feature side, document
    with progress() as bar:
        task = bar.add_task(f"vectorizing {image.name}", total=total)
        result = pipeline.vectorize_file(image, opts, labels, on_stage=lambda name: bar.advance(task))
    loaded = parse_scene(result.doc, source=str(dest))  # what we write is what the encoder reads
    for w in result.warnings + loaded.warnings:
        console.print(f"[yellow]warning:[/] {w}", soft_wrap=True)
    write_json(dest, result.doc)
    if svg is not None:
        with atomic_output(svg) as tmp:
            svgout.write(tmp, result)
    if overlay_png is not None:
        with atomic_output(overlay_png) as tmp:
            base = result.field.height if result.field is not None else np.zeros((result.height, result.width))
            overlay.write(tmp, base, result)
    s = result.stats
    report_data = {"input": str(image), "output": str(dest), **s, "warnings": result.warnings,
                   "mostly_ridges": ridges_note(s, invert, features) is not None}
    write_report(report, report_data)
    if s["paths"] == 0:
        out.print(f"{image.name}: no grooves or ridges found (flat or noise only); wrote an empty scene to {dest}")
        return
    out.print(
        f"[bold]{image.name}[/] -> {dest}: {s['paths']} paths ({s['grooves']} grooves, {s['ridges']} ridges), "
        f"{s['segments']} segments ({s['lines']} lines, {s['quadratics']} quadratics), {s['profiles']} profiles, "
        f"{s['junctions']} junctions, {s['ends']} ends, {s['tapers']} tapers; "
        f"fit rms {s['fit_rms_px']:.3f} px; {s['seconds']:.2f} s"
    )
    note = ridges_note(s, invert, features)
    if note:
        out.print(note, soft_wrap=True)


def ridges_note(stats: dict, invert: bool, features: str) -> str | None:
    """The summary's line when most of what was found are ridges (raised above the mid-level): which way
    the map was read, and ``--invert`` to read it the other way (a depth map, light joints in a photo)."""
    ridges, total = int(stats.get("ridges", 0)), int(stats.get("paths", 0))
    if features != "both" or total == 0 or 2 * ridges <= total:
        return None
    if invert:
        return (f"note: most of what was found are ridges ({ridges} of {total} paths): with --invert the dark "
                "lines are read as raised; if they are grooves, run again without --invert")
    return (f"note: most of what was found are ridges ({ridges} of {total} paths): the light lines are read as "
            "raised above the mid-level; if they are grooves, cracks or joints (a depth map, or light mortar "
            "in a photo), run again with --invert")


def register(app: typer.Typer) -> None:
    app.command("vectorize")(vectorize)
