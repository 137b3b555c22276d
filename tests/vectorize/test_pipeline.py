"""The pipeline: the document it writes, junction exactness, empty and noisy maps, the report."""

from __future__ import annotations

import numpy as np
from conftest import clean

from path_detail.encode.paths import parse_scene
from path_detail.vectorize import fit, pipeline


def test_document_validates_and_report_fields() -> None:
    case, h = clean("bricks")
    res = pipeline.vectorize_heights(h)
    loaded = parse_scene(res.doc)
    assert len(loaded.scene.paths) == 10 and not loaded.warnings
    for key in ("paths", "segments", "lines", "quadratics", "profiles", "junctions", "ends", "seconds",
                "fit_rms_px"):
        assert key in res.stats
    assert res.stats["fit_rms_px"] < 0.25
    assert res.stats["junctions"] == 12 and res.stats["ends"] == 8
    assert set(res.stats["stages"]) >= {"heightfield", "skeleton", "centerline", "fit", "profiles"}


def test_t_junction_ends_lie_exactly_on_the_through_path() -> None:
    case, h = clean("bricks")
    res = pipeline.vectorize_heights(h)
    through = [fp for fp in res.paths if fp.chain.through]
    ending = [fp for fp in res.paths if not fp.chain.through]
    assert len(through) == 4 and len(ending) == 6
    for fp in ending:
        for p in (fp.segs[0].p0, fp.segs[-1].p1):
            d = min(fit.distances(t.segs, p[None], 0.01)[0] for t in through)
            _, _, q = min((fit.closest_point(t.segs, p) for t in through), key=lambda r: np.linalg.norm(r[2] - p))
            assert d < 0.01 and np.linalg.norm(q - p) < 1e-9
    # and so in UV, as written: each vertical joint's ends lie on a horizontal line's centre line
    lines = [(np.array(p["start"]), np.array(p["segments"][0]["to"])) for p in res.doc["paths"]
             if len(p["segments"]) == 1 and abs(p["segments"][0]["to"][0] - p["start"][0]) > 0.5]
    assert len(lines) == 4

    def off_line(x):
        return min(abs((b - a)[0] * (x - a)[1] - (b - a)[1] * (x - a)[0]) / np.linalg.norm(b - a) for a, b in lines)

    for p in res.doc["paths"]:
        a, b = np.array(p["start"]), np.array(p["segments"][-1]["to"])
        if abs(a[0] - b[0]) < 0.05:  # a vertical joint
            assert off_line(a) < 1e-8 and off_line(b) < 1e-8


def test_x_crossing_paths_share_nothing_but_cross() -> None:
    case, h = clean("grid")
    res = pipeline.vectorize_heights(h)
    assert len(res.paths) == 6 and all(len(fp.chain.through) == 3 for fp in res.paths)
    assert res.stats["junctions"] == 9


def test_flat_and_noise_only() -> None:
    res = pipeline.vectorize_heights(np.zeros((64, 64), np.float32))
    assert res.stats["paths"] == 0 and res.doc["paths"] == [] and res.warnings
    parse_scene(res.doc)
    rng = np.random.default_rng(11)
    res = pipeline.vectorize_heights(rng.normal(0, 0.002, (160, 160)).astype(np.float32))
    assert res.stats["paths"] <= 2
    parse_scene(res.doc)


def test_tapers_become_perturbations() -> None:
    case, h = clean("cracks")
    res = pipeline.vectorize_heights(h)
    perts = [p.get("perturbation") for p in res.doc["paths"]]
    assert all(p is not None and p["kind"] == "taper" for p in perts)
    assert all({p["start"], p["end"]} == {1.0, 0.0} for p in perts)


def test_border_ends_are_open() -> None:
    n = 96
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    h = -0.01 * np.clip(1 - np.abs(yy - 40.2) / 3, 0, 1) * (xx > 30)
    res = pipeline.vectorize_heights(h.astype(np.float32))
    assert len(res.doc["paths"]) == 1
    p = res.doc["paths"][0]
    ends = [p["start"], p["segments"][-1]["to"]]
    at_border = [abs(e[0] - 1.0) < 1e-9 for e in ends]
    assert sum(at_border) == 1
    assert p["caps"] == ("start" if at_border[1] else "end")
