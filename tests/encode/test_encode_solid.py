"""The CPU reference solid follows docs/geometry.md case by case (point membership and top heights)."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid, height_map

from helpers import line_path, scene_doc

W, D = 0.02, 0.015  # the default V profile of helpers.scene_doc


def _solid(paths, **kw):
    return Solid.from_scene(parse_scene(scene_doc(paths, **kw)).scene)


def _top(solid, *pts):
    return solid.top(np.array(pts, dtype=np.float64))


def test_isolated_v_groove_depth():
    s = _solid([line_path((0.2, 0.5), (0.8, 0.5), caps="none")])
    got = _top(s, (0.5, 0.5), (0.5, 0.5 + W / 2), (0.5, 0.5 - W / 2), (0.5, 0.5 + 2 * W))
    np.testing.assert_allclose(got, [-D, -D / 2, -D / 2, 0.0], atol=1e-8)


def test_open_end_stops_on_its_normal_line():
    s = _solid([line_path((0.2, 0.5), (0.8, 0.5), caps="none")])
    np.testing.assert_allclose(_top(s, (0.8 - 1e-6, 0.5), (0.8 + 1e-6, 0.5)), [-D, 0.0], atol=1e-7)


def test_isolated_end_cap_is_pyramidal():
    s = _solid([line_path((0.2, 0.5), (0.8, 0.5))])
    # beyond the end, depth falls with the outer half of the profile: D (1 - l / W), and never deeper than
    # the groove's own cross-section
    for ell in (0.0, W / 4, W / 2, 3 * W / 4):
        assert _top(s, (0.8 + ell, 0.5))[0] == pytest.approx(-D * (1 - ell / W), abs=1e-8)
    assert _top(s, (0.8 + W / 2, 0.5 + W / 2))[0] == pytest.approx(-D / 2, abs=1e-8)
    assert _top(s, (0.8 + W / 2, 0.5 + 3 * W / 4))[0] == pytest.approx(-D / 4, abs=1e-8)
    assert _top(s, (0.8 + 1.01 * W, 0.5))[0] == 0.0


def test_corner_is_a_miter():
    s = _solid([line_path((0.2, 0.5), (0.6, 0.5), (0.6, 0.9), caps="none")])  # east, then north
    # outside the turn (south-east of the joint), on the miter line and either side of it
    for a in (W / 4, W / 2, 0.9 * W):
        assert _top(s, (0.6 + a, 0.5 - a))[0] == pytest.approx(-D * (1 - a / W), abs=1e-8)
    # on the first element's side of the miter the first element's cross-section rules
    assert _top(s, (0.6 + W / 4, 0.5 - W / 2))[0] == pytest.approx(-D / 2, abs=1e-8)
    # no groove continues east past the joint, nor south of it
    assert _top(s, (0.6 + 1.2 * W, 0.5))[0] == 0.0
    assert _top(s, (0.6, 0.5 - 1.2 * W))[0] == 0.0


def test_t_junction_ends_at_the_through_centre_line():
    deep = {"v": {"points": [[-W, 0.0], [0.0, -D], [W, 0.0]]},
            "deep": {"points": [[-W, 0.0], [0.0, -3 * D], [W, 0.0]]}}
    through = line_path((0.1, 0.5), (0.9, 0.5), caps="none")
    ending = line_path((0.5, 0.1), (0.5, 0.5), caps="none", profile="deep")
    s = _solid([through, ending], profiles=deep)
    assert _top(s, (0.5, 0.5 - 1e-5))[0] == pytest.approx(-3 * D, abs=1e-7)  # the deep ending groove
    assert _top(s, (0.5, 0.5 + 1e-5))[0] == pytest.approx(-D * (1 - 1e-5 / W), abs=1e-9)  # beyond: the through one
    assert _top(s, (0.5, 0.5 + 1.5 * W))[0] == 0.0


def test_x_crossing_is_the_union():
    s = _solid([line_path((0.1, 0.5), (0.9, 0.5), caps="none"), line_path((0.5, 0.1), (0.5, 0.9), caps="none")])
    assert _top(s, (0.5 + W / 2, 0.5))[0] == pytest.approx(-D, abs=1e-8)
    assert _top(s, (0.5 + W / 2, 0.5 + W / 4))[0] == pytest.approx(-D * 0.75, abs=1e-8)


def test_protrusion_and_the_subtraction_wedge():
    prof = {"stroke": {"points": [[-W, 0.0], [-W, 0.01], [W, 0.01], [W, 0.0]]},
            "v": {"points": [[-W / 2, 0.0], [0.0, -D], [W / 2, 0.0]]}}
    letter = line_path((0.5, 0.2), (0.5, 0.8), caps="none", profile="stroke")
    groove = line_path((0.2, 0.5), (0.8, 0.5), caps="none", profile="v")
    s = _solid([letter, groove], profiles=prof)
    assert _top(s, (0.5, 0.6))[0] == pytest.approx(0.01, abs=1e-8)  # on the letter
    assert _top(s, (0.5, 0.5))[0] == pytest.approx(-D, abs=1e-8)    # the groove cuts through it
    # inside the groove's mouth the letter is gone from top to bottom (the wedge), outside it stays
    assert not s.contains(np.array([[0.5, 0.5 + W / 4]]), np.array([0.005]))[0]
    assert s.contains(np.array([[0.5, 0.5 + W]]), np.array([0.005]))[0]


def test_taper_closes_a_crack():
    paths = [line_path((0.1, 0.5), (0.9, 0.5), caps="none", perturbation={"kind": "taper", "start": 1, "end": 0})]
    s = _solid(paths)
    np.testing.assert_allclose(_top(s, (0.1 + 1e-9, 0.5), (0.5, 0.5), (0.9 - 1e-9, 0.5)), [-D, -D / 2, 0.0],
                               atol=1e-7)


def test_sine_perturbation():
    paths = [line_path((0.1, 0.5), (0.9, 0.5), caps="none",
                       perturbation={"kind": "sine", "amplitude": 0.5, "period": 0.4})]
    s = _solid(paths)
    # s = 0.1 from the start: sin(2 pi 0.1 / 0.4) = 1 → scale 1.5
    assert _top(s, (0.2, 0.5))[0] == pytest.approx(-1.5 * D, abs=1e-7)


def test_non_height_field_overhang():
    prof = {"under": {"points": [[-0.01, 0.0], [-0.02, -0.01], [0.02, -0.01], [0.01, 0.0]]}}
    s = _solid([line_path((0.2, 0.5), (0.8, 0.5), caps="none", profile="under")], profiles=prof)
    X = np.array([[0.5, 0.5 + 0.015]] * 3)
    # under the overhang: air below a solid lip
    assert s.contains(X, np.array([-0.002, -0.008, -0.012])).tolist() == [True, False, True]
    assert _top(s, (0.5, 0.5 + 0.015))[0] == 0.0
    assert _top(s, (0.5, 0.5))[0] == pytest.approx(-0.01, abs=1e-8)


def test_one_sided_profile_on_a_closed_square():
    prof = {"step": {"points": [[0.0, 0.0], [0.0, -0.01], [0.05, -0.01], [0.06, 0.0]]}}
    sq = line_path((0.2, 0.2), (0.8, 0.2), (0.8, 0.8), (0.2, 0.8), closed=True, profile="step")
    s = _solid([sq], profiles=prof)
    # inside the square near its edge: lowered; outside: untouched; far inside: untouched
    np.testing.assert_allclose(_top(s, (0.5, 0.22), (0.5, 0.18), (0.5, 0.5), (0.22, 0.22)), [-0.01, 0, 0, -0.01],
                               atol=1e-8)


def test_height_map_orientation_and_empty_scene():
    scene = parse_scene(scene_doc([line_path((0.0, 0.75), (1.0, 0.75), caps="none")])).scene
    hm = height_map(scene, 16, 16, supersample=1)
    rows = np.nonzero(hm.min(axis=1) < 0)[0]
    assert set(rows.tolist()) <= {3, 4}  # v = 0.75 is a quarter down from the top row
    assert not height_map(parse_scene(scene_doc([])).scene, 8, 8).any()
