"""Benchmark of ``path-detail vectorize``: a dense engraving map, time per stage.

    python bench/vectorize_bench.py                 # 2048² (the issue's target: under 10 s on 2 cores)
    python -m path_detail.vectorize.bench           # the same
    python bench/vectorize_bench.py --size 1024 --json bench.json

The map is :func:`path_detail.vectorize.synth.dense_engraving` (strokes of three widths, a third of them
straight, the rest quadratic arcs), rasterized with the vectorizer's own fast rasterizer (the reference
solid is too slow at this size) and stored as a 16-bit PNG; the timed run reads that file, as the command
does. Reports seconds per stage and the accuracy against the known strokes.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from path_detail.vectorize import compare, fit, pipeline, synth

SCALE = 0.05


def make_map(size: int, path: Path) -> synth.Case:
    case = synth.dense_engraving(size)
    h = synth.rasterize(case.doc, size, size, 2)
    img = synth.to_image(h, SCALE, 0.5)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(size, size, 1, oiio.UINT16))
    out.write_image(np.ascontiguousarray(img[:, :, None]))
    out.close()
    return case


def main() -> int | None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "dense.png"
        t0 = time.perf_counter()
        case = make_map(args.size, src)
        t_make = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        res = pipeline.vectorize_file(src, pipeline.Options(scale=SCALE))
        total, cpu = time.perf_counter() - t0, time.process_time() - c0
    found = np.concatenate([fit.sample(fp.segs, 0.5) for fp in res.paths])
    truth = np.concatenate(case.polylines(0.5))
    report = {
        "size": args.size,
        "truth_paths": len(case.doc["paths"]),
        "truth_segments": sum(case.segments),
        "paths": res.stats["paths"],
        "segments": res.stats["segments"],
        "lines": res.stats["lines"],
        "quadratics": res.stats["quadratics"],
        "profiles": res.stats["profiles"],
        "chamfer_px": round(compare.chamfer(found, truth), 4),
        "fit_rms_px": res.stats["fit_rms_px"],
        "seconds_total": round(total, 3),
        "cpu_seconds": round(cpu, 3),
        "stages": res.stats["stages"],
        "seconds_make_map": round(t_make, 2),
    }
    width = max(len(k) for k in report["stages"])
    print(f"dense engraving {args.size}² ({report['truth_paths']} strokes, {report['truth_segments']} segments)")
    for k, v in report["stages"].items():
        print(f"  {k:{width}s} {v:7.3f} s")
    print(f"  {'total':{width}s} {total:7.3f} s   (process CPU time {cpu:.2f} s; wall time depends on the load)")
    print(f"  {report['paths']} paths, {report['segments']} segments ({report['lines']} lines, "
          f"{report['quadratics']} quadratics), {report['profiles']} profiles; chamfer {report['chamfer_px']} px")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
