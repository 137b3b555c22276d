"""``path-detail encode paths.json|drawing.svg [-o OUT.exr] [--grid N|WxH] [--margin CELLS] [--mesh model.obj]
[--far] [--report r.json]``"""

from __future__ import annotations

import contextlib
from pathlib import Path

import typer
from rich.table import Table

from path_detail.encode import tolerances as tol

from .common import (
    UsageError,
    check_destination,
    console,
    distinct_destinations,
    handles_errors,
    out,
    write_report,
)


def default_output(src: Path) -> Path:
    """``bricks.paths.json`` → ``bricks.exr``; ``ornament.svg`` → ``ornament.exr``."""
    name = src.name
    for suffix in (".paths.json", ".json", ".svg"):
        if name.lower().endswith(suffix):
            return src.with_name(name[: -len(suffix)] + ".exr")
    return src.with_suffix(".exr")


@handles_errors
def encode(
    source: Path = typer.Argument(..., help="paths.json (format path-detail/paths v1) or an SVG drawing."),
    output: Path | None = typer.Option(None, "-o", "--output", help="Encoded EXR (default: beside the input)."),
    grid: str | None = typer.Option(None, "--grid", help="Grid N or WxH (default: cell ≈ mean feature width)."),
    margin: float = typer.Option(tol.AA_MARGIN_CELLS, "--margin", help="AA margin added to footprints, in cells."),
    mesh: Path | None = typer.Option(
        None, "--mesh", help="Mesh the document's world_paths (3D points) lie on; they are carried into its UVs."),
    far: bool = typer.Option(
        False, "--far", help="Also write the far-view pyramid (part 'far'), which render --aa reads from afar."),
    report: Path | None = typer.Option(None, "--report", help="Write the figures as JSON."),
) -> None:
    """Encode texture-space paths into the grid and data textures (one OpenEXR file)."""
    from path_detail.encode.encoder import encode_file
    from path_detail.encode.exr import write_encoded

    dest = output or default_output(source)
    if dest.suffix.lower() != ".exr":
        raise UsageError(f"-o {dest}: the encoding is an OpenEXR file (.exr)")
    check_destination(dest, "-o")  # before the work: the default beside the input too
    if report is not None:
        distinct_destinations({"-o": dest, "--report": report})
    world: dict = {}
    if mesh is None or source.suffix.lower() == ".svg":
        try:
            with console.status("encoding, then the far-view pyramid (brute force over the solid)") if far \
                    else contextlib.nullcontext():
                res = encode_file(source, grid=grid, margin_cells=margin, far=far)
        except ValueError as exc:
            if "world_paths: Extra inputs" in str(exc):  # 3D paths, but no mesh to carry them onto
                raise UsageError(f"{source}: world_paths: world-space paths need --mesh model.obj") from None
            raise
    else:
        res = _encode_world(source, mesh, grid, margin, world, far)
    write_encoded(dest, res.encoded)
    for w in res.warnings:
        console.print(f"[yellow]warning:[/] {w}", soft_wrap=True)
    rep = res.report()
    rep["output"] = str(dest)
    if world:
        rep["world"] = {**world, "mesh": str(mesh)}
        out.print(f"{world['world_paths']} world paths on {mesh.name} → {world['pieces']} texture paths "
                  f"({world['seam_splits']} seam crossings)")
    table = Table(title=f"{source.name} → {dest.name}", show_header=True, header_style="bold")
    for col in ("texture", "resolution", "KB"):
        table.add_column(col, justify="right" if col != "texture" else "left")
    table.add_row("grid", rep["grid"], f"{rep['grid_bytes'] / 1024:.1f}")
    table.add_row("data", rep["data"], f"{rep['data_bytes'] / 1024:.1f}")
    if rep["far_bytes"]:
        table.add_row("far (every level)", str(res.encoded.meta.get("far_size", "")), f"{rep['far_bytes'] / 1024:.1f}")
    table.add_row("total", "", f"{rep['kb']:.1f}")
    out.print(table)
    out.print(
        f"{rep['paths']} paths, {rep['elements']} elements ({rep['cap_elements']} caps), "
        f"{rep['cells_nonempty']} non-empty cells, {rep['special_cells']} special "
        f"({rep['corners']} corners, {rep['t_junctions']} T junctions, {rep['caps']} caps, "
        f"{rep['crossing_cells']} crossing cells) in {rep['seconds'] * 1000:.0f} ms"
    )
    if rep["unresolved_relations"]:
        console.print(f"[yellow]warning:[/] {rep['unresolved_relations']} relations did not fit the cell lists "
                      "(more than two per element in a cell); those joints render as plain overlaps")
    write_report(report, rep)


def _encode_world(source: Path, mesh: Path, grid: str | None, margin: float, world: dict, far: bool = False):
    """Load ``source`` with its world paths carried onto ``mesh``, then encode as :func:`encode_file` does."""
    import time

    from path_detail.encode.encoder import encode_scene
    from path_detail.encode.worldpaths import load_world_scene

    t0 = time.perf_counter()
    loaded = load_world_scene(source, mesh, stats=world)
    res = encode_scene(loaded.scene, grid=grid, margin_cells=margin, source=str(source), far=far)
    res.warnings = loaded.warnings + res.warnings
    res.seconds = time.perf_counter() - t0
    return res


def register(app: typer.Typer) -> None:
    app.command("encode")(encode)
