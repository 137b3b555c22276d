"""Step 2a: the skeleton graph: ends, junctions, spur pruning, junction clusters, gaps, loops."""

from __future__ import annotations

import cv2
import numpy as np

from path_detail.vectorize import skeleton as sk


def _mask(draw, n: int = 96) -> np.ndarray:
    img = np.zeros((n, n), np.uint8)
    draw(img)
    return img > 0


def _kinds(g: sk.Graph) -> dict[str, int]:
    out: dict[str, int] = {}
    for n in g.nodes:
        out[g.kind(n)] = out.get(g.kind(n), 0) + 1
    return out


def test_t_junction() -> None:
    m = _mask(lambda im: (cv2.line(im, (10, 30), (85, 30), 255, 7), cv2.line(im, (48, 30), (48, 85), 255, 7)))
    g = sk.skeleton_graph(m)
    assert _kinds(g) == {"junction": 1, "end": 3}
    assert len(g.edges) == 3


def test_x_crossing_is_one_node() -> None:
    m = _mask(lambda im: (cv2.line(im, (10, 48), (85, 48), 255, 9), cv2.line(im, (48, 10), (48, 85), 255, 9)))
    g = sk.skeleton_graph(m)
    assert _kinds(g) == {"junction": 1, "end": 4}
    j = next(n for n in g.nodes if g.kind(n) == "junction")
    assert np.linalg.norm(g.nodes[j].xy - [48.5, 48.5]) < 2.0


def test_square_ends_leave_no_spurs() -> None:
    m = _mask(lambda im: cv2.rectangle(im, (10, 40), (85, 50), 255, -1))
    g = sk.skeleton_graph(m)
    assert _kinds(g) == {"end": 2} and len(g.edges) == 1


def test_gap_is_bridged() -> None:
    m = _mask(lambda im: (cv2.line(im, (10, 40), (44, 40), 255, 5), cv2.line(im, (50, 40), (85, 40), 255, 5)))
    g = sk.skeleton_graph(m)
    assert _kinds(g) == {"end": 2} and len(g.edges) == 1


def test_far_gap_is_not_bridged_and_specks_dropped() -> None:
    def draw(im):
        cv2.line(im, (10, 40), (35, 40), 255, 5)
        cv2.line(im, (60, 40), (85, 40), 255, 5)
        cv2.circle(im, (50, 80), 1, 255, -1)

    g = sk.skeleton_graph(_mask(draw))
    assert _kinds(g) == {"end": 4} and len(g.edges) == 2


def test_ring_is_a_loop() -> None:
    g = sk.skeleton_graph(_mask(lambda im: cv2.circle(im, (48, 48), 30, 255, 5)))
    assert len(g.edges) == 1
    e = next(iter(g.edges.values()))
    assert e.a == e.b and e.length() > 150


# --- necks and gaps, told apart by the depth (issue 16) -------------------------------------------------


def _capsules(segs, n: int = 96, hw: float = 3.0, blur: float = 0.8) -> np.ndarray:
    """Depth of V grooves with round caps (the deeper one wins), lightly blurred: ``segs`` are
    ``((x0, y0), (x1, y1), depth)`` in pixels."""
    from scipy import ndimage

    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    out = np.zeros((n, n))
    for p0, p1, d in segs:
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        v = p1 - p0
        t = np.clip(((xx - p0[0]) * v[0] + (yy - p0[1]) * v[1]) / (v @ v), 0.0, 1.0)
        dist = np.hypot(xx - p0[0] - t * v[0], yy - p0[1] - t * v[1])
        out = np.maximum(out, d * np.clip(1.0 - dist / hw, 0.0, 1.0))
    return ndimage.gaussian_filter(out, blur)


def test_cap_beside_a_groove_is_cut_off_it() -> None:
    # a groove whose cap's tip stops at the edge of another: the masks merge, the strokes are two
    depth = _capsules([((48.4, 10.0), (48.4, 86.0), 1.0), ((10.0, 40.3), (42.4, 40.3), 1.0)])
    mask = depth > 0.1
    assert _kinds(sk.skeleton_graph(mask)) == {"junction": 1, "end": 3}  # the mask alone: a T
    g = sk.skeleton_graph(mask, depth=depth)
    assert _kinds(g) == {"end": 4} and len(g.edges) == 2


def test_t_and_shallow_stem_are_no_necks() -> None:
    # a stem whose end point lies on the other's centre line is a T, however shallow the stem
    for stem in (1.0, 0.3):
        depth = _capsules([((10.0, 30.4), (86.0, 30.4), 1.0), ((48.3, 30.4), (48.3, 85.0), stem)])
        g = sk.skeleton_graph(depth > 0.05, depth=depth)
        assert _kinds(g) == {"junction": 1, "end": 3}, stem


def test_lighter_stretch_of_a_stroke_is_not_cut() -> None:
    yy, xx = np.mgrid[0:96, 0:96] + 0.5
    depth = _capsules([((10.0, 48.2), (86.0, 48.2), 1.0)]) * (1.0 - 0.6 * np.exp(-(((xx - 48.0) / 6.0) ** 2)))
    g = sk.skeleton_graph(depth > 0.1, depth=depth)
    assert _kinds(g) == {"end": 2} and len(g.edges) == 1


def test_gap_between_two_caps_stays_open() -> None:
    # two collinear grooves whose caps stop 1.5 px apart: facing ends within bridging distance
    depth = _capsules([((10.0, 40.3), (44.2, 40.3), 1.0), ((51.7, 40.3), (86.0, 40.3), 1.0)])
    mask = depth > 0.1
    assert len(sk.skeleton_graph(mask).edges) == 1  # the mask alone: bridged
    g = sk.skeleton_graph(mask, depth=depth)
    assert _kinds(g) == {"end": 4} and len(g.edges) == 2


def test_gap_where_the_depth_holds_is_bridged() -> None:
    # one groove whose mask broke (noise) while its depth did not
    depth = _capsules([((10.0, 40.3), (86.0, 40.3), 1.0)])
    mask = depth > 0.1
    mask[:, 46:50] = False
    g = sk.skeleton_graph(mask, depth=depth)
    assert _kinds(g) == {"end": 2} and len(g.edges) == 1
