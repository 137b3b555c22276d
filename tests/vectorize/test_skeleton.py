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
