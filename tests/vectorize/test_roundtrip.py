"""The accuracy suite: synthetic maps with known truth, vectorized and compared (issue 5).

Clean maps are the reference solid's surface (``encode.solid.height_map``, supersampled), with centrelines
at sub-pixel positions; noisy maps add a tilted, uneven or two-level base, Gaussian noise (5 % of the
depth) and 8-bit quantization. Junction and end recall/precision are counted over the whole suite (a
case has only 4-20 of them, so one miss would be a large fraction of a case).

Print the table with ``pytest tests/vectorize/test_roundtrip.py -s -q`` (``-k table``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import clean, noisy

from path_detail.encode.paths import parse_scene
from path_detail.vectorize import compare, pipeline, synth

CLEAN = ["straight", "arcs", "bricks", "grid", "cracks", "letters", "ridges"]
NOISY = [("straight", "tilt"), ("arcs", "uneven"), ("bricks", "tilt"), ("bricks", "uneven"),
         ("grid", "levels"), ("letters", "tilt"), ("ridges", "uneven"), ("cracks", "tilt"),
         ("straight", "levels")]

_results: dict[str, dict] = {}


def _run(case: synth.Case, h: np.ndarray) -> dict:
    res = pipeline.vectorize_heights(h)
    parse_scene(res.doc)  # everything written validates
    m = compare.evaluate(case, res)
    sign = -1.0 if min(case.depths()) < 0 else 1.0
    depth = max(abs(d) for d in case.depths())
    # the baseline's global threshold: half the depth below (above) the nominal base
    m["baseline"] = compare.evaluate_baseline(case, h, 0.5 * depth, sign)
    m["result"] = res
    _results[case.name] = m
    return m


@pytest.mark.parametrize("name", CLEAN)
def test_clean(name: str) -> None:
    case, h = clean(name)
    m = _run(case, h)
    assert m["chamfer_px"] <= 0.25
    assert m["hausdorff_px"] <= 2.0
    assert m["width_error_max"] <= 0.10
    assert m["depth_error_max"] <= 0.10
    assert m["paths"] == m["paths_truth"]
    assert m["segments_ratio"] <= 1.5
    # quadratics where the truth is curved, lines where it is straight
    if not case.curved:
        assert m["quadratics"] == 0
    else:
        assert m["quadratics"] >= 1
    # at least as accurate as the baseline
    assert m["chamfer_px"] <= m["baseline"]["chamfer_px"] + 0.02


@pytest.mark.parametrize("name,base", NOISY)
def test_noisy(name: str, base: str) -> None:
    case, h = noisy(name, base)
    m = _run(case, h)
    if base != "levels":
        assert m["chamfer_px"] <= 0.5
        assert m["hausdorff_px"] <= 2.0
    else:  # every stroke is found as well, but a terrace's rounded edge can add a faint false ridge
        assert m["truth_to_found_px"] <= 0.25 and m["paths"] <= m["paths_truth"] + 1
    # every path within 10 % (short paths lean on the typical width and depth: profiles.shrink)
    assert m["width_error_max"] <= 0.10 and m["depth_error_max"] <= 0.10
    assert m["segments_ratio"] <= 1.5


def test_baseline_fails_on_tilt() -> None:
    """The global threshold falls apart on a tilted base (it finds the low half of the map); the
    vectorizer does not."""
    case, h = noisy("bricks", "tilt")
    ours = compare.evaluate(case, pipeline.vectorize_heights(h))
    base = compare.evaluate_baseline(case, h, 0.5 * max(abs(d) for d in case.depths()), -1.0)
    assert ours["chamfer_px"] <= 0.5
    assert base["chamfer_px"] > 4 * ours["chamfer_px"]
    assert base["hausdorff_px"] > 10.0


def test_baseline_far_less_compact() -> None:
    """On curved strokes the baseline needs many times the segments."""
    total_ours, total_base = 0, 0
    for name in ("arcs", "letters", "ridges", "cracks"):
        case, h = clean(name)
        res = pipeline.vectorize_heights(h)
        sign = -1.0 if min(case.depths()) < 0 else 1.0
        base = compare.evaluate_baseline(case, h, 0.5 * max(abs(d) for d in case.depths()), sign)
        total_ours += res.stats["segments"]
        total_base += base["segments"]
    assert total_base >= 5 * total_ours


def test_rerasterized_rmse() -> None:
    """The output scene, rasterized again, is close to the input map."""
    case, h = clean("bricks")
    res = pipeline.vectorize_heights(h)
    h2 = synth.height_map(res.doc, case.width, case.height, 2)
    depth = max(abs(d) for d in case.depths())
    assert np.sqrt(np.mean((h2 - h) ** 2)) <= 0.05 * depth


def test_junctions_and_ends_suite() -> None:
    """Recall and precision of junctions and ends (within 3 px) over every case run above."""
    if len(_results) < len(CLEAN) + len(NOISY):
        for name in CLEAN:
            _run(*clean(name))
        for name, base in NOISY:
            _run(*noisy(name, base))
    jt = sum(m["junctions_truth"] for m in _results.values())
    jm = sum(m["junctions_matched"] for m in _results.values())
    jf = sum(m["junctions_found"] for m in _results.values())
    et = sum(m["ends_truth"] for m in _results.values())
    em = sum(m["ends_matched"] for m in _results.values())
    ef = sum(m["ends_found"] for m in _results.values())
    assert jm / jt >= 0.95 and jm / jf >= 0.95
    assert em / et >= 0.95 and em / ef >= 0.95


def test_table(capsys) -> None:
    """Print the suite's figures (run with -s)."""
    if len(_results) < len(CLEAN) + len(NOISY):
        pytest.skip("run with the whole module")
    with capsys.disabled():
        print()
        print(f"{'case':22s} {'chamf':>6s} {'haus':>6s} {'J r/p':>9s} {'E r/p':>9s} {'seg':>7s} {'truth':>7s} "
              f"{'w max':>6s} {'d max':>6s} {'w med':>6s} {'d med':>6s} | "
              f"{'base ch':>7s} {'base hd':>7s} {'base seg':>8s}")
        for m in _results.values():
            b = m["baseline"]
            print(f"{m['case']:22s} {m['chamfer_px']:6.3f} {m['hausdorff_px']:6.2f} "
                  f"{m['junction_recall']:4.2f}/{m['junction_precision']:4.2f} "
                  f"{m['end_recall']:4.2f}/{m['end_precision']:4.2f} "
                  f"{m['lines']:3d}/{m['quadratics']:<3d} {m['lines_truth']:3d}/{m['quadratics_truth']:<3d} "
                  f"{m['width_error_max']:6.3f} {m['depth_error_max']:6.3f} {m['width_error_median']:6.3f} "
                  f"{m['depth_error_median']:6.3f} | {b['chamfer_px']:7.3f} "
                  f"{b['hausdorff_px']:7.2f} {b['segments']:8d}")
        tot = {k: sum(m[k] for m in _results.values()) for k in ("junctions_truth", "junctions_matched",
               "junctions_found", "ends_truth", "ends_matched", "ends_found")}
        print(f"suite: junctions recall {tot['junctions_matched']}/{tot['junctions_truth']}, precision "
              f"{tot['junctions_matched']}/{tot['junctions_found']}; ends recall {tot['ends_matched']}/"
              f"{tot['ends_truth']}, precision {tot['ends_matched']}/{tot['ends_found']}")


def test_ornament_sample() -> None:
    """The repository's ornament: an artist-style 16-bit displacement map of spirals, a rounded border and a
    diamond (``samples/ornament.png``, rasterized from ``samples/ornament.paths.json``)."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "samples"
    if not (root / "ornament.png").exists():
        pytest.skip("samples/ornament.png is not there")
    res = pipeline.vectorize_file(root / "ornament.png", pipeline.Options(scale=0.05))
    truth = json.loads((root / "ornament.paths.json").read_text())
    w, h = res.width, res.height
    tr = [synth.sample_path_px(p, w, h, 0.25)[0] for p in truth["paths"]]
    fo = [synth.sample_path_px(p, w, h, 0.25)[0] for p in res.doc["paths"]]
    a, b = np.concatenate(fo), np.concatenate(tr)
    assert len(fo) == len(tr)
    assert compare.chamfer(a, b) <= 0.3 and compare.hausdorff(a, b) <= 2.5
    ends_t = [q for t in tr for q in (t[0], t[-1]) if np.linalg.norm(t[0] - t[-1]) > 1]
    ends_f = [q for f in fo for q in (f[0], f[-1]) if np.linalg.norm(f[0] - f[-1]) > 1]
    assert compare.match(ends_t, ends_f, 3.0)[:2] == (1.0, 1.0)
    assert res.stats["segments"] <= sum(len(p["segments"]) for p in truth["paths"])
    (prof,) = res.doc["profiles"].values()
    pts = np.array(prof["points"])
    tp = np.array(next(iter(truth["profiles"].values()))["points"])
    assert abs(np.ptp(pts[:, 0]) - np.ptp(tp[:, 0])) <= 0.1 * np.ptp(tp[:, 0])
    assert abs(pts[:, 1].min() - tp[:, 1].min()) <= 0.1 * abs(tp[:, 1].min())
