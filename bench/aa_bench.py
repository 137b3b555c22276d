"""What ``--aa`` buys and costs (section 5.7): FLIP and PSNR against the converged reference (the
point-sampling shader at 64 stratified samples per pixel) and ms/frame, for point sampling, ``--aa`` and
plain supersampling with 1, 2, 4 and 16 samples, at close, middle, far and grazing views of the samples.

    python bench/aa_bench.py                        # the committed run: bench/results/aa.{md,json} + figure
    python bench/aa_bench.py --size 256 -o /tmp/aa  # larger (slow on llvmpipe: the sphere)

Every time is the median of several frames after a warm-up (``ctx.finish()`` around each), and every
ratio is between methods measured in the same run. FLIP is reported over the whole image and over the
interior (pixels the mesh covers in every reference sample, eroded by one), which sets the detail apart
from the mesh's outline (``--aa`` antialiases the outline by coverage, supersampling by its samples). The
figure
``docs/images/aa-far.png`` puts point sampling, ``--aa`` and the reference side by side on a far view of
the bricks (``render.compare``'s labelled composite).

    python bench/aa_bench.py --sweep                # distance and grazing sweeps: bench/results/aa-sweep.*
    python bench/aa_bench.py --sweep --quick        # the same at 64², fewer views (a smoke run)

``--sweep`` (``bench/aa_sweep.py``): views 30,35,D for D = 1, 2, 4, 8, 16 bounding radii and 30,e,2 for
e = 5, 10, 20, 40 degrees, sRGB RMSE (whole image, interior eroded by 2 px) against 64 spp for point
sampling, ``--aa`` (and ``--aa`` with MSAA off), 4 and 16 spp and relief mapping 1024², with ms/frame,
texture bytes and issue 14's Targets table; ``aa-sweep.png`` plots it. ``--report r.json`` writes what was
run and where the outputs went. Bad options print one line and exit 2.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import aa_sweep
import numpy as np
from rich.progress import Progress
from scipy.ndimage import binary_erosion

from path_detail.cli.common import atomic_output
from path_detail.encode.tolerances import BENCH_VIEWS, DEFAULT_AA_SAMPLES, DEFAULT_FOV, DEFAULT_LIGHT, REFERENCE_SAMPLES

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"

#: (name, model, detail; None: the model's sidecar)
SCENES = [
    ("bricks", "plane.obj", "bricks.paths.json"),
    ("crossing", "plane.obj", "crossing.paths.json"),
    ("curve", "plane.obj", "curve.paths.json"),
    ("letters", "plane.obj", "letters.paths.json"),
    ("rings", "cylinder.obj", None),
    ("scratches", "sphere.obj", None),
]
VIEWS = dict(BENCH_VIEWS)
LIGHT = DEFAULT_LIGHT
FIGURE_VIEW = (15.0, 60.0, 1.6)  # the bricks from afar: joints one or two pixels wide at 256²
#: (label, --aa's supersamples where CSG is needed (0: point sampling), samples per pixel)
METHODS = [("point", 0, 1), ("--aa", DEFAULT_AA_SAMPLES, 1), ("--aa --samples 16", 16, 1), ("ss1", 0, 1),
           ("ss2", 0, 2), ("ss4", 0, 4), ("ss16", 0, 16)]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line and exit 2 (argparse prints the usage too)
        fail(message)


def fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=None, help="Image side (default 128; --quick 64).")
    ap.add_argument("--frames", type=int, default=None, help="Timed frames per method (default 2).")
    ap.add_argument("--reference-samples", type=int, default=None, help=f"Default {REFERENCE_SAMPLES}.")
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "images" / "aa-far.png")
    ap.add_argument("--figure-size", type=int, default=256)
    ap.add_argument("--figure-only", action="store_true", help="Only the README figure (into the existing "
                    "aa.json / aa.md).")
    ap.add_argument("--sweep", action="store_true", help="The distance and grazing sweeps (aa-sweep.*).")
    ap.add_argument("--quick", action="store_true", help="With --sweep: 64², D 1, 4, 16, elevations 10, 40, "
                    "32 reference samples, one timed frame.")
    ap.add_argument("--scenes", default=",".join(aa_sweep.DEFAULT_SCENES),
                    help=f"With --sweep: comma-separated, of {', '.join(aa_sweep.SCENES)}.")
    ap.add_argument("--report", type=Path, default=None, help="Write a JSON report of the run.")
    args = ap.parse_args(argv)
    for name, low, high in (("size", 16, 2048), ("frames", 0, 100), ("reference_samples", 4, 1024),
                            ("figure_size", 16, 2048)):
        v = getattr(args, name)
        if v is not None and not low <= v <= high:
            fail(f"--{name.replace('_', '-')} {v}: must be within [{low}, {high}]")
    args.scene_list = tuple(s.strip() for s in args.scenes.split(",") if s.strip())
    unknown = [s for s in args.scene_list if s not in aa_sweep.SCENES]
    if unknown or not args.scene_list:
        fail(f"--scenes {args.scenes!r}: choose among {', '.join(aa_sweep.SCENES)}")
    if args.quick and not args.sweep:
        fail("--quick goes with --sweep")
    if args.sweep and args.figure_only:
        fail("--sweep and --figure-only exclude each other")
    for dest, option in ((args.output, "-o"), (args.report, "--report")):
        if dest is not None and dest.exists() and (dest.is_dir() if option == "--report" else not dest.is_dir()):
            fail(f"{option} {dest}: {'is a folder' if option == '--report' else 'is not a folder'}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        return sweep_main(args) if args.sweep else views_main(args)
    except OSError as exc:
        fail(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "))
    return 2


def sweep_main(args: argparse.Namespace) -> int:
    settings = aa_sweep.SweepSettings.quick(args.scene_list) if args.quick else \
        aa_sweep.SweepSettings(scenes=args.scene_list)
    for name in ("size", "frames", "reference_samples"):
        if getattr(args, name) is not None:
            setattr(settings, name, getattr(args, name))
    total = len(settings.scenes) * len(aa_sweep.views(settings)) + 1  # + the chart edges
    with Progress() as progress:
        task = progress.add_task("aa sweep", total=total)

        done = [0]

        def advance(what: str) -> None:  # called as each view starts
            progress.update(task, description=f"aa sweep: {what}", completed=done[0])
            done[0] += 1

        res = aa_sweep.run_sweep(settings, advance)
        progress.update(task, completed=total)
    args.output.mkdir(parents=True, exist_ok=True)
    stem = args.output / "aa-sweep"
    md = aa_sweep.markdown(res)
    with atomic_output(stem.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(res, indent=2) + "\n")
    with atomic_output(stem.with_suffix(".md")) as tmp:
        tmp.write_text(md)
    with atomic_output(stem.with_suffix(".png")) as tmp:
        aa_sweep.plot(res, tmp)
    print(md)
    if args.report is not None:
        report = {"command": "aa_bench --sweep",
                  "outputs": [str(stem.with_suffix(s)) for s in (".json", ".md", ".png")],
                  "seconds": res["seconds"], "size": res["size"], "scenes": list(res["scenes"]),
                  "targets": res["targets"]}
        with atomic_output(args.report) as tmp:
            tmp.write_text(json.dumps(report, indent=2) + "\n")
    return 0


def views_main(args: argparse.Namespace) -> int:
    args.size = args.size or 128
    args.frames = 2 if args.frames is None else args.frames
    args.reference_samples = args.reference_samples or REFERENCE_SAMPLES

    from path_detail.render.camera import orbit_camera
    from path_detail.render.compare import MethodSet, compare, flip_error, psnr, write_comparison
    from path_detail.render.context import get_context, gl_renderer
    from path_detail.render.detail import find_sidecar, load_detail
    from path_detail.render.mesh import load_mesh
    from path_detail.render.renderer import Renderer, RenderOptions

    ctx = get_context()
    size = (args.size, args.size)
    rows = []
    t0 = time.perf_counter()
    with Progress() as progress:
        task = progress.add_task("aa bench", total=0 if args.figure_only else len(SCENES) * len(VIEWS))
        for name, model, det in [] if args.figure_only else SCENES:
            mesh = load_mesh(SAMPLES / model)
            detail = load_detail(SAMPLES / det if det else find_sidecar(mesh.source))
            renderers = {n: Renderer(mesh, size, detail, RenderOptions(aa=n > 0, aa_samples=n or DEFAULT_AA_SAMPLES),
                                     ctx=ctx) for n in dict.fromkeys(n for _, n, _ in METHODS)}
            for view_name, view in VIEWS.items():
                progress.update(task, description=f"{name} {view_name}")
                cam = orbit_camera(mesh.centre, mesh.radius, view, DEFAULT_FOV, size)
                ref = renderers[0].render(cam, LIGHT, samples=args.reference_samples)
                inside = binary_erosion(ref.color[..., 3] > 0.999, iterations=1)
                point_ms = None
                for label, n, spp in METHODS:
                    r = renderers[n]
                    img = r.render(cam, LIGHT, samples=spp)
                    ms = r.time(cam, LIGHT, frames=args.frames, warmup=1, samples_per_pixel=spp).ms_per_frame
                    flip, fmap = flip_error(ref.color, img.color)
                    point_ms = point_ms or ms
                    rows.append({"scene": name, "view": view_name, "method": label, "ms": ms,
                                 "ms_ratio": ms / point_ms, "flip": flip,
                                 "flip_interior": float(fmap[inside].mean()) if inside.any() else None,
                                 "psnr": psnr(ref.color, img.color),
                                 "finite": bool(np.isfinite(img.color).all())})
                progress.advance(task)
            for r in renderers.values():
                r.release()
        # the README's side by side: a far view of the bricks
        mesh = load_mesh(SAMPLES / "plane.obj")
        detail = load_detail(SAMPLES / "bricks.paths.json")
        fsize = (args.figure_size, args.figure_size)
        methods = MethodSet(mesh, None, detail, fsize)
        cam = orbit_camera(mesh.centre, mesh.radius, FIGURE_VIEW, DEFAULT_FOV, fsize)
        comp = compare(methods, ["path", "aa", "ss4"], cam, LIGHT, reference_samples=args.reference_samples,
                       frames=args.frames)
        args.figure.parent.mkdir(parents=True, exist_ok=True)
        write_comparison(args.figure, comp)
        figure = {r.name: {"ms": r.ms, "flip": r.flip} for r in comp.results}
        figure["size"] = args.figure_size
        methods.release()

    if args.figure_only:
        out = json.loads((args.output / "aa.json").read_text())
        out["figure"] = figure
    else:
        out = {"gl_renderer": gl_renderer(ctx), "size": args.size, "reference_samples": args.reference_samples,
               "frames": args.frames, "light": list(LIGHT), "views": VIEWS,
               "seconds": round(time.perf_counter() - t0, 1),
               "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "rows": rows, "figure": figure}
    args.output.mkdir(parents=True, exist_ok=True)
    with atomic_output(args.output / "aa.json") as tmp:
        tmp.write_text(json.dumps(out, indent=2) + "\n")
    with atomic_output(args.output / "aa.md") as tmp:
        tmp.write_text(markdown(out))
    print(markdown(out))
    if args.report is not None:
        report = {"command": "aa_bench", "outputs": [str(args.output / "aa.json"), str(args.output / "aa.md"),
                                                     str(args.figure)],
                  "seconds": round(time.perf_counter() - t0, 1), "figure": figure}
        with atomic_output(args.report) as tmp:
            tmp.write_text(json.dumps(report, indent=2) + "\n")
    return 0


def markdown(res: dict) -> str:
    rows = res["rows"]
    lines = [
        "# `--aa` against point sampling and plain supersampling",
        "",
        f"`python bench/aa_bench.py` · {res['date']} · {res['size']}² · reference: point sampling at "
        f"{res['reference_samples']} spp · light {res['light'][0]:g},{res['light'][1]:g} · "
        f"GL: {res['gl_renderer']} · {res['seconds']:.0f} s",
        "",
        "ms ratio: ms/frame over point sampling's, same scene and view, same run. FLIP: mean over the image; "
        "interior: over the pixels the mesh covers fully (the detail apart from the mesh's outline).",
        "",
        "## Summary (medians over scenes and views)",
        "",
        "| method | ms ratio | FLIP | FLIP interior | PSNR dB |",
        "|---|---|---|---|---|",
    ]
    for label, _, _ in METHODS:
        sel = [r for r in rows if r["method"] == label]
        lines.append(f"| {label} | {statistics.median(r['ms_ratio'] for r in sel):.2f} | "
                     f"{statistics.median(r['flip'] for r in sel):.4f} | "
                     f"{statistics.median(r['flip_interior'] for r in sel if r['flip_interior'] is not None):.4f} | "
                     f"{statistics.median(r['psnr'] for r in sel):.1f} |")
    lines += ["", "## Where `--aa` stands per view", "",
              "| scene | view | --aa ms ratio | --aa FLIP int. | point | ss2 | ss4 | ss16 | --aa beats |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["scene"] for r in rows):
        for view in res["views"]:
            by = {r["method"]: r for r in rows if r["scene"] == name and r["view"] == view}
            if "--aa" not in by:
                continue
            a = by["--aa"]["flip_interior"]
            beats = [m for m in ("point", "ss2", "ss4", "ss16") if by[m]["flip_interior"] > a]
            lines.append(f"| {name} | {view} | {by['--aa']['ms_ratio']:.2f} | {a:.4f} | "
                         + " | ".join(f"{by[m]['flip_interior']:.4f} ({by[m]['ms_ratio']:.1f}×)"
                                      for m in ("point", "ss2", "ss4", "ss16"))
                         + f" | {', '.join(beats) or '—'} |")
    lines += ["", "## Every row", "", "| scene | view | method | ms | ms ratio | FLIP | FLIP interior | PSNR dB |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fi = "—" if r["flip_interior"] is None else f"{r['flip_interior']:.4f}"
        lines.append(f"| {r['scene']} | {r['view']} | {r['method']} | {r['ms']:.1f} | {r['ms_ratio']:.2f} | "
                     f"{r['flip']:.4f} | {fi} | {r['psnr']:.1f} |")
    if not all(r["finite"] for r in rows):
        lines += ["", "**Some image had NaN or Inf.**"]
    fig = dict(res["figure"])
    fsize = fig.pop("size", res["size"])
    lines += ["", f"## The README figure (`docs/images/aa-far.png`, bricks from afar, {fsize}², same run)", ""]
    base = next((v["ms"] for k, v in fig.items() if k.startswith("path (1")), None)
    for k, v in fig.items():
        ratio = f" ({v['ms'] / base:.2f}× point sampling)" if base else ""
        lines.append(f"- {k}: FLIP {v['flip']:.4f}, {v['ms']:.1f} ms{ratio}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
