"""``path-detail bench [SCENES…] [--quick] [-o DIR]``: accuracy against time and memory, against relief mapping.

Examples::

    path-detail bench --quick -o bench-quick/                  # one scene, small, under 2 minutes
    path-detail bench samples/bricks.paths.json samples/crossing.paths.json --size 256 -o bench/results/
    path-detail bench samples/sphere.obj --report r.json       # a model with its sidecar paths
    path-detail bench --profile -o bench/results/              # where a frame's time goes, stage by stage

Writes ``DIR/bench.md``, ``DIR/bench.json`` and the plots (``accuracy-*.png``, ``memory.png``,
``grid-sweep.png``) and one labelled comparison image per scene (see ``render/bench/suite.py``); with
``--profile``, ``DIR/profile.md`` and ``DIR/profile.json`` instead (see ``render/bench/profile.py``).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from .common import UsageError, console, handles_errors, out, progress, write_report

QUICK_SCENE = "bricks.paths.json"


def _vectorize_timer():
    """A timer of ``path_detail.vectorize.pipeline.vectorize_heights``, or ``(None, why)``."""
    try:
        from path_detail.vectorize.pipeline import vectorize_heights
    except Exception as exc:  # being written by someone else: report, never fail the bench
        return None, f"path_detail.vectorize.pipeline not importable ({' '.join(str(exc).split())[:120]})"

    def timer(height) -> dict:
        t0 = time.perf_counter()
        res = vectorize_heights(height)
        seconds = time.perf_counter() - t0
        return {"seconds": round(seconds, 3), "paths": len(res.doc.get("paths", []))}

    return timer, ""


@handles_errors
def bench(
    scenes: Annotated[list[Path] | None, typer.Argument(help=".paths.json / .svg (on samples/plane.obj) or a mesh "
                                                        "with a sidecar; default: the bundled scenes.")] = None,
    quick: Annotated[bool, typer.Option("--quick", help="Small sizes, two views, R ≤ 512, 16-spp reference, "
                                        "one scene unless given: under 2 minutes on 2 cores.")] = False,
    tiny: Annotated[bool, typer.Option("--tiny", hidden=True, help="Seconds-long run for tests.")] = False,
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder for bench.md, bench.json, plots.")] = Path(
        "bench-out"),
    size: Annotated[int | None, typer.Option("--size", min=16, max=4096, help="Image side in pixels.")] = None,
    resolutions: Annotated[str | None, typer.Option("--resolutions",
                                                    help="Relief map sizes, e.g. 256,512,1024.")] = None,
    reference_samples: Annotated[int | None, typer.Option("--reference-samples", min=1, max=1024,
                                                          help="Samples per pixel of the reference.")] = None,
    frames: Annotated[int | None, typer.Option("--frames", min=1, help="Timed frames (median).")] = None,
    geometry: Annotated[int | None, typer.Option("--geometry", min=0, help="Density of the geometry baseline "
                                                 "(0: skip).")] = None,
    cpu_reference: Annotated[int | None, typer.Option("--cpu-reference", min=0, max=1024,
                                                      help="Image side for timing the exact CPU method against "
                                                      "the shader (0: skip; default 128, --quick 64).")] = None,
    profile: Annotated[bool, typer.Option("--profile", help="Time each stage of the shader (walk, decoding, "
                                          "frames, hit, shadows, shading, AOVs) per scene and view instead; "
                                          "writes profile.md and profile.json.")] = False,
    report: Annotated[Path | None, typer.Option("--report", help="Also write the results JSON here.")] = None,
) -> None:
    """Benchmark the path shader against relief mapping (and geometry): time, error, memory."""
    from path_detail.render.bench import suite as bs

    if profile:
        _profile(scenes, quick, tiny, output, size, frames, report)
        return

    cfg = bs.BenchConfig.tiny() if tiny else bs.BenchConfig.quick() if quick else bs.BenchConfig()
    if size is not None:
        cfg.size = size
    if resolutions:
        try:
            cfg.resolutions = tuple(int(r) for r in resolutions.split(",") if r.strip())
        except ValueError:
            raise UsageError(f"--resolutions {resolutions!r}: expected numbers like 256,512,1024") from None
        if not cfg.resolutions or not all(8 <= r <= 8192 for r in cfg.resolutions):
            raise UsageError(f"--resolutions {resolutions!r}: each between 8 and 8192")
    if reference_samples is not None:
        cfg.reference_samples = reference_samples
    if frames is not None:
        cfg.frames = frames
    if geometry is not None:
        cfg.geometry = geometry or None
    if cpu_reference is not None:
        cfg.cpu_reference_size = cpu_reference or None
    paths = list(scenes or [])
    if not paths and (quick or tiny):
        paths = [bs.SAMPLES / QUICK_SCENE]
    timer, why = _vectorize_timer()
    if tiny:
        timer, why = None, "skipped in --tiny"

    t0 = time.perf_counter()
    results = _run_into(output, "bench", lambda tmp, step: bs.run_bench(
        paths, cfg, tmp, progress=step, vectorize_timer=timer, vectorize_note=why))

    table = Table(title=f"bench ({cfg.preset}) → {output}/bench.md", show_header=True, header_style="bold")
    for col in ("scene", "view", "target", "result", "numbers"):
        table.add_column(col)
    for t in results["targets"]:
        met = "not measured" if t["met"] is None else ("met" if t["met"] else "MISSED")
        table.add_row(t["scene"], t["view"], t["target"], met, t["detail"])
    out.print(table)
    from path_detail.render.bench.report import cpu_speedups

    ups = cpu_speedups(results)
    if ups is not None:
        n = results["cpu_reference"][0]["size"]
        out.print(f"exact CPU method: the shader is {ups} faster on the same {n}² images "
                  f"(paper: over {bs.PAPER_CPU_SPEEDUP:,.0f}×)")
    for note in results["notes"]:
        console.print(f"[yellow]note:[/] {note}", soft_wrap=True)
    for skip in results["skipped"]:
        console.print(f"[yellow]skipped:[/] {skip}", soft_wrap=True)
    out.print(f"{len(results['scenes'])} scene(s), {len(results['accuracy'])} measurements in "
              f"{time.perf_counter() - t0:.0f} s on {results['gl_renderer']}")
    write_report(report, results)


def _run_into(output: Path, label: str, run):
    """``run(tmp_dir, progress_step)`` writing into a temporary folder beside ``output``, its files moved
    into ``output`` only when it succeeds (nothing half-written on failure); its result."""
    tmp = Path(tempfile.mkdtemp(prefix=".bench-", dir=output.parent if output.parent.exists() else None))
    try:
        with progress() as bar:
            task = bar.add_task(label, total=None)

            def step(text: str, total: int) -> None:
                bar.update(task, description=text, total=total, advance=1)

            results = run(tmp, step)
        output.mkdir(parents=True, exist_ok=True)
        for f in tmp.iterdir():
            shutil.move(str(f), output / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return results


def _profile(scenes, quick: bool, tiny: bool, output: Path, size: int | None, frames: int | None,
             report: Path | None) -> None:
    from path_detail.render.bench import profile as pr

    cfg = pr.ProfileConfig.tiny() if tiny else pr.ProfileConfig.quick() if quick else pr.ProfileConfig()
    if size is not None:
        cfg.size = size
    if frames is not None:
        cfg.frames = frames
    paths = list(scenes or [])
    t0 = time.perf_counter()
    results = _run_into(output, "profile", lambda tmp, step: pr.run_profile(paths, cfg, tmp, progress=step))
    table = Table(title=f"profile → {output}/profile.md (ms/frame)", show_header=True, header_style="bold")
    keys = list(results["rows"][0]["ms"]) if results["rows"] else []
    for col in ("scene", "view", *keys):
        table.add_column(col)
    for row in results["rows"]:
        table.add_row(row["scene"], row["view"], *(f"{row['ms'][k]:.1f}" for k in keys))
    out.print(table)
    out.print(f"{len(results['rows'])} scene × view rows in {time.perf_counter() - t0:.0f} s on "
              f"{results['gl_renderer']}")
    write_report(report, results)


def register(app: typer.Typer) -> None:
    app.command("bench")(bench)
