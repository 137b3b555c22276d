"""Accuracy measures for the round-trip suite and the benchmark, and the obvious baseline.

Curves are compared as point sets sampled by arc length (pixels): mean Chamfer (the mean of both directed
mean distances), symmetric Hausdorff (optionally away from given points, e.g. junctions). Junctions and
ends are matched one to one within a radius (greedy, closest first) for recall and precision.

The baseline is what one would do first: a global threshold of the heights (below ``mid - t`` for
grooves), :func:`skimage.morphology.skeletonize`, pixel chains traced between nodes, and Douglas-Peucker
(:func:`skimage.measure.approximate_polygon`) at 0.5 px. It yields polylines in pixel coordinates.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from skimage.measure import approximate_polygon

from . import skeleton


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Mean Chamfer distance (px) between point sets ``a (n, 2)`` and ``b (m, 2)``."""
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return 0.5 * (float(da.mean()) + float(db.mean()))


def hausdorff(a: np.ndarray, b: np.ndarray, away: list | None = None, radius: float = 0.0) -> float:
    """Symmetric Hausdorff distance (px), ignoring points within ``radius`` of any point of ``away``."""
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    if away:
        t = cKDTree(np.asarray(away, dtype=float))
        da = da[t.query(a)[0] > radius]
        db = db[t.query(b)[0] > radius]
    return max(float(da.max()) if len(da) else 0.0, float(db.max()) if len(db) else 0.0)


def match(truth: list, found: list, radius: float = 3.0) -> tuple[float, float, float]:
    """``(recall, precision, mean error px)`` of a one-to-one matching within ``radius``."""
    truth = [np.asarray(p, float) for p in truth]
    found = [np.asarray(p, float) for p in found]
    if not truth and not found:
        return 1.0, 1.0, 0.0
    if not truth or not found:
        return (0.0 if truth else 1.0), (0.0 if found else 1.0), float("nan")
    pairs = sorted((float(np.linalg.norm(t - f)), i, j) for i, t in enumerate(truth) for j, f in enumerate(found))
    ut, uf, errs = set(), set(), []
    for d, i, j in pairs:
        if d > radius:
            break
        if i in ut or j in uf:
            continue
        ut.add(i)
        uf.add(j)
        errs.append(d)
    return len(ut) / len(truth), len(uf) / len(found), float(np.mean(errs)) if errs else float("nan")


def polyline_samples(lines: list[np.ndarray], spacing: float = 0.25) -> np.ndarray:
    """Points every ~``spacing`` px along polylines."""
    out = []
    for p in lines:
        for a, b in zip(p[:-1], p[1:], strict=True):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
            out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
        if len(p):
            out.append(p[-1:])
    return np.concatenate(out) if out else np.zeros((0, 2))


def baseline(h: np.ndarray, threshold: float, sign: float = -1.0, epsilon: float = 0.5) -> list[np.ndarray]:
    """Global threshold (``sign * h > threshold``), skeleton, pixel chains, Douglas-Peucker at ``epsilon``.
    Returns polylines ``(n, 2)`` in pixels (x, y; pixel centres at +0.5)."""
    mask = sign * np.asarray(h) > threshold
    g = skeleton._trace(skeleton.skeletonize(mask), np.zeros(mask.shape, np.float32))
    out = []
    for e in g.edges.values():
        a, b = g.nodes[e.a].centroid(), g.nodes[e.b].centroid()
        px = e.pixels
        chain = np.stack([px[:, 1] + 0.5, px[:, 0] + 0.5], axis=1) if len(px) else np.zeros((0, 2))
        pts = np.concatenate([a[None], chain, b[None]])
        if len(pts) >= 2:
            out.append(approximate_polygon(pts, epsilon))
    return out


def evaluate(case, result, spacing: float = 0.25) -> dict:
    """Metrics of a vectorization ``result`` (:class:`~.pipeline.Result`) against a synthetic ``case``
    (:class:`~.synth.Case`): Chamfer, Hausdorff away from junctions (within 2 half-widths + 2 px of
    one), junction and end recall/precision within 3 px, segment counts, and per truth path the relative
    width and depth errors of the output path closest to it."""
    from . import fit

    found = [fit.sample(fp.segs, spacing) for fp in result.paths]
    truth = case.polylines(spacing)
    a = np.concatenate(found) if found else np.zeros((0, 2))
    b = np.concatenate(truth)
    hw = max(case.half_widths())
    jr, jp, je = match(case.junctions, result.junctions, 3.0)
    er, ep, ee = match(case.ends, result.ends, 3.0)
    lines, quads = case.segments
    width_err, depth_err = [], []
    for t, thw, tdep in zip(truth, case.half_widths(), case.depths(), strict=True):
        if not found:
            break
        k = int(np.argmin([chamfer(f, t) for f in found]))
        p = result.doc["paths"][k]
        prof = np.asarray(result.doc["profiles"][p["profile"]]["points"], dtype=float)
        w = (prof[:, 0].max() - prof[:, 0].min()) * p["width"] * case.width
        hh = prof[:, 1] * p["depth"]
        d = hh[np.argmax(np.abs(hh))]
        width_err.append(abs(w - 2 * thw) / (2 * thw))
        depth_err.append(abs(d - tdep) / abs(tdep))
    to_found = float(cKDTree(a).query(b)[0].mean()) if len(a) else float("inf")
    return {
        "case": case.name,
        "chamfer_px": chamfer(a, b),
        "truth_to_found_px": to_found,
        "hausdorff_px": hausdorff(a, b, case.junctions or None, 2 * hw + 2),
        "junction_recall": jr, "junction_precision": jp, "junction_error_px": je,
        "end_recall": er, "end_precision": ep, "end_error_px": ee,
        "junctions_truth": len(case.junctions), "ends_truth": len(case.ends),
        "junctions_matched": round(jr * len(case.junctions)), "junctions_found": len(result.junctions),
        "ends_matched": round(er * len(case.ends)), "ends_found": len(result.ends),
        "lines": result.stats["lines"], "quadratics": result.stats["quadratics"],
        "lines_truth": lines, "quadratics_truth": quads,
        "segments_ratio": (result.stats["segments"] / max(1, lines + quads)),
        "width_error_max": max(width_err) if width_err else float("inf"),
        "depth_error_max": max(depth_err) if depth_err else float("inf"),
        "width_error_median": float(np.median(width_err)) if width_err else float("inf"),
        "depth_error_median": float(np.median(depth_err)) if depth_err else float("inf"),
        "paths": result.stats["paths"], "paths_truth": len(case.doc["paths"]),
    }


def evaluate_baseline(case, heights: np.ndarray, threshold: float, sign: float = -1.0,
                      spacing: float = 0.25) -> dict:
    """Chamfer, Hausdorff and segment count of :func:`baseline` on ``heights`` against ``case``."""
    lines = baseline(heights, threshold, sign)
    a = polyline_samples(lines, spacing)
    b = np.concatenate(case.polylines(spacing))
    hw = max(case.half_widths())
    return {
        "chamfer_px": chamfer(a, b),
        "hausdorff_px": hausdorff(a, b, case.junctions or None, 2 * hw + 2),
        "segments": int(sum(max(0, len(p) - 1) for p in lines)),
        "polylines": len(lines),
    }
