"""The accuracy suite: synthetic maps with known truth, vectorized and compared (issue 5).

Clean maps are the reference solid's surface (``encode.solid.height_map``, supersampled), with centrelines
at sub-pixel positions; noisy maps add a tilted, uneven or two-level base, Gaussian noise (5 % of the
depth) and 8-bit quantization. The bounds are the README's figures with a hair of margin (the constants
below); junctions and ends are counted over the whole suite, where recall and precision must both be 1.

Print the table with ``pytest tests/vectorize/test_roundtrip.py -s -q`` (``-k table``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import clean, noisy

from path_detail.encode.paths import parse_scene
from path_detail.vectorize import compare, pipeline, synth

#: ends and junctions closer together than a groove's width (issue 16): a curve end beside an X crossing,
#: a T whose stem starts inside a crossing, ends that almost meet, three grooves meeting at one point
HARD = ["cross_end", "cross_t", "near_ends", "three_way"]
CLEAN = ["straight", "arcs", "bricks", "grid", "cracks", "letters", "ridges", *HARD]
NOISY = [("straight", "tilt"), ("arcs", "uneven"), ("bricks", "tilt"), ("bricks", "uneven"),
         ("grid", "levels"), ("letters", "tilt"), ("ridges", "uneven"), ("cracks", "tilt"),
         ("straight", "levels"), *((name, "tilt") for name in HARD)]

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


# The bounds the tests hold: the README's figures (README.md "Vectorizer", vectorize/README.md "Measured"),
# each a hair above the worst case measured today (in brackets), so that a regression shows.
CLEAN_CHAMFER_PX = 0.10  # [0.096, letters]
NOISY_CHAMFER_PX = 0.17  # [0.162, cracks-tilt]
CLEAN_HAUSDORFF_PX = 1.35  # [1.30, cracks: a crack's tip]
NOISY_HAUSDORFF_PX = 1.8  # [1.76, cracks-tilt]
CLEAN_SIZE_ERROR = 0.064  # widths and depths, every path [0.062, straight: the deepest of 4 grooves]
NOISY_SIZE_ERROR = 0.098  # [0.096, bricks-uneven: a short joint's width]
NOISY_SIZE_ERROR_MEDIAN = 0.065  # [0.063, cracks-tilt]


def _check_structure(m: dict) -> None:
    """What the README claims for every case: as many paths as the truth, segment counts equal to the
    truth's, quadratics exactly where it is curved."""
    assert m["paths"] == m["paths_truth"]
    assert (m["lines"], m["quadratics"]) == (m["lines_truth"], m["quadratics_truth"])


def _check_nodes(m: dict) -> None:
    """The hard-junction cases are what the suite's junction and end counts are about: each holds them
    exactly on its own (an end beside a crossing is no junction, two ends that almost meet are not one
    path)."""
    assert m["junctions_matched"] == m["junctions_truth"] == m["junctions_found"]
    assert m["ends_matched"] == m["ends_truth"] == m["ends_found"]


@pytest.mark.parametrize("name", CLEAN)
def test_clean(name: str) -> None:
    case, h = clean(name)
    m = _run(case, h)
    assert m["chamfer_px"] <= CLEAN_CHAMFER_PX
    assert m["hausdorff_px"] <= CLEAN_HAUSDORFF_PX
    assert m["width_error_max"] <= CLEAN_SIZE_ERROR
    assert m["depth_error_max"] <= CLEAN_SIZE_ERROR
    _check_structure(m)
    assert (m["quadratics"] > 0) == case.curved
    # at least as accurate as the baseline
    assert m["chamfer_px"] <= m["baseline"]["chamfer_px"]
    if name in HARD:
        _check_nodes(m)


@pytest.mark.parametrize("name,base", NOISY)
def test_noisy(name: str, base: str) -> None:
    """Tilted, undulating and two-level ("levels") bases alike: a terrace's rounded edge could leave a faint
    false ridge (vectorize/README.md, weak spots), which the path count and Chamfer would show; today the
    weak-side rule removes it in both levels cases, so they are held to the same bounds."""
    case, h = noisy(name, base)
    m = _run(case, h)
    assert m["chamfer_px"] <= NOISY_CHAMFER_PX
    assert m["hausdorff_px"] <= NOISY_HAUSDORFF_PX
    # every path (short paths lean on the typical width and depth: profiles.shrink)
    assert m["width_error_max"] <= NOISY_SIZE_ERROR and m["depth_error_max"] <= NOISY_SIZE_ERROR
    assert m["width_error_median"] <= NOISY_SIZE_ERROR_MEDIAN
    assert m["depth_error_median"] <= NOISY_SIZE_ERROR_MEDIAN
    _check_structure(m)
    if name in HARD:
        _check_nodes(m)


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
    tot = {k: sum(m[k] for m in _results.values()) for k in ("junctions_truth", "junctions_matched",
           "junctions_found", "ends_truth", "ends_matched", "ends_found")}
    missed = [m["case"] for m in _results.values()
              if not (m["junctions_matched"] == m["junctions_truth"] == m["junctions_found"]
                      and m["ends_matched"] == m["ends_truth"] == m["ends_found"])]
    # "every junction and end found within 3 px, none false": recall and precision 1 over the suite
    assert tot["junctions_truth"] > 0 and tot["ends_truth"] > 0
    assert tot["junctions_matched"] == tot["junctions_truth"] == tot["junctions_found"], missed
    assert tot["ends_matched"] == tot["ends_truth"] == tot["ends_found"], missed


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
