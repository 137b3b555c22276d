"""Encoder benchmark: time against element count and grid size (issue: linear in elements; 10k elements
on a 256² grid in under 1 s on one core).

    OMP_NUM_THREADS=1 python bench/encode_bench.py [--quick] [-o bench/results]
    OMP_NUM_THREADS=1 python -m path_detail.encode.bench      # the same

Scenes are random engravings: short polylines of lines and quadratics (fixed seed), ~20% of paths
ending on another (T junctions), every other path capped. Times are medians of 3 runs (1 with --quick);
the machine's CPU is named in the header.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene

WIDTHS = (0.5, 0.75, 1.0, 1.25, 1.5, 2.0)  # engravings use a few tool widths


def random_scene(n_elements: int, seed: int = 1, feature_scale: float = 1.0) -> dict:
    rng = np.random.default_rng(seed)
    paths = []
    count = 0
    while count < n_elements:
        k = int(rng.integers(2, 8))
        p = rng.uniform(0.05, 0.95, 2)
        heading = rng.uniform(0, 2 * np.pi)
        segs = []
        for _ in range(k):
            heading += rng.normal(0, 0.6)
            step = rng.uniform(0.005, 0.03) * feature_scale
            q = np.clip(p + step * np.array([np.cos(heading), np.sin(heading)]), 0.0, 1.0)
            if rng.random() < 0.4:
                c = 0.5 * (p + q) + rng.normal(0, step * 0.3, 2)
                segs.append({"kind": "quad", "ctrl": c.round(6).tolist(), "to": q.round(6).tolist()})
            else:
                segs.append({"kind": "line", "to": q.round(6).tolist()})
            p = q
        count += k
        paths.append({"start": None, "segments": segs, "profile": "v",
                      "caps": "both" if rng.random() < 0.5 else "none", "width": float(rng.choice(WIDTHS))})
    # starts: recompute so the first segment begins where the walk began
    rng = np.random.default_rng(seed + 1)
    out = []
    for path in paths:
        first = np.array(path["segments"][0]["to"])
        start = np.clip(first - rng.uniform(0.005, 0.02, 2) * feature_scale, 0.0, 1.0)
        if np.hypot(*(start - first)) < 1e-6:
            start = first + 0.001
        path["start"] = start.round(6).tolist()
        out.append(path)
    return {"format": "path-detail/paths", "version": 1,
            "profiles": {"v": {"points": [[-0.0015 * feature_scale, 0.0], [0.0, -0.001 * feature_scale],
                                          [0.0015 * feature_scale, 0.0]]}},
            "paths": out}


def time_encode(doc: dict, grid: int, repeats: int) -> tuple[float, dict]:
    scene = parse_scene(doc).scene
    times = []
    rep = {}
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = encode_scene(scene, grid=grid)
        times.append(time.perf_counter() - t0)
        rep = res.report()
    return statistics.median(times), rep


def main() -> int | None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("-o", "--out", default="bench/results")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    repeats = 1 if args.quick else 3
    counts = [1_000, 10_000] if args.quick else [1_000, 10_000, 100_000]
    grids = [64, 256] if args.quick else [64, 256, 1024]
    rows = []
    for n in counts:
        doc = random_scene(n)
        for g in grids:
            sec, rep = time_encode(doc, g, repeats)
            rows.append({"elements_requested": n, "elements": rep["elements"], "grid": g, "seconds": sec,
                         "cells_nonempty": rep["cells_nonempty"], "kb": rep["kb"],
                         "us_per_element": 1e6 * sec / rep["elements"]})
            print(f"{n:>7} elements  grid {g:>4}²  {sec:7.3f} s  ({rows[-1]['us_per_element']:.1f} µs/element, "
                  f"{rep['kb']:.0f} KB)", flush=True)
    # constant density: features shrink and the grid grows with the element count, so each cell holds
    # the same amount of detail; this is the series that shows the cost is linear in elements
    dense = []
    for n in counts:
        f = (10_000 / n) ** 0.5
        g = int(round(256 / f))
        sec, rep = time_encode(random_scene(n, feature_scale=f), g, repeats)
        dense.append({"elements": rep["elements"], "grid": g, "seconds": sec,
                      "us_per_element": 1e6 * sec / rep["elements"], "cells_nonempty": rep["cells_nonempty"],
                      "kb": rep["kb"]})
        print(f"constant density: {rep['elements']:>7} elements  grid {g:>4}²  {sec:7.3f} s  "
              f"({dense[-1]['us_per_element']:.1f} µs/element)", flush=True)
    cpu = platform.processor() or platform.machine()
    header = (f"Encoder benchmark — {platform.node()} ({cpu}, {os.cpu_count()} cores, "
              f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}), median of {repeats}")
    md = [f"# {header}", "", "| elements | grid | seconds | µs / element | non-empty cells | KB |",
          "|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        md.append(f"| {r['elements']} | {r['grid']}² | {r['seconds']:.3f} | {r['us_per_element']:.1f} | "
                  f"{r['cells_nonempty']} | {r['kb']:.0f} |")
    md += ["", "Constant density (features shrink as 1/√n, the grid grows as √n, so cells hold the same detail):",
           "", "| elements | grid | seconds | µs / element | non-empty cells | KB |", "|---:|---:|---:|---:|---:|---:|"]
    for r in dense:
        md.append(f"| {r['elements']} | {r['grid']}² | {r['seconds']:.3f} | {r['us_per_element']:.1f} | "
                  f"{r['cells_nonempty']} | {r['kb']:.0f} |")
    if len(dense) >= 2:
        growth = dense[-1]["us_per_element"] / dense[0]["us_per_element"]
        span = dense[-1]["elements"] / dense[0]["elements"]
        md += ["", f"On one tile of fixed size (first table) more elements also mean longer lists and more crossings "
                   f"per cell, so the time per element grows with density. At constant density the time per element "
                   f"changes {growth:.2f}× over a {span:.0f}× range of element counts "
                   f"({'close to linear' if growth < 2 else 'NOT linear'})."]
    target = next((r for r in rows if r["elements_requested"] == 10_000 and r["grid"] == 256), None)
    if target:
        verdict = "met" if target["seconds"] < 1.0 else "MISSED"
        md += ["", f"Target (10k elements on 256² in under 1 s on one core): **{verdict}** "
                   f"({target['seconds']:.3f} s)."]
    (out / "encode.md").write_text("\n".join(md) + "\n")
    (out / "encode.json").write_text(json.dumps({"header": header, "rows": rows, "constant_density": dense},
                                                indent=2) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
