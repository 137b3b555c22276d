"""Step 2b: sub-pixel centrelines, junction placement, through pairing."""

from __future__ import annotations

import numpy as np

from path_detail.vectorize import centerline as cl
from path_detail.vectorize import heightfield as hf
from path_detail.vectorize import skeleton as sk


def _v(n: int, d: np.ndarray, hw: float = 3.0) -> np.ndarray:
    return np.clip(1 - np.abs(d) / hw, 0, 1)


def test_refine_finds_subpixel_centre() -> None:
    n = 64
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    for y0 in (30.0, 30.3, 30.5, 30.85):
        depth = _v(n, yy - y0)
        pts = np.stack([np.arange(10, 50) + 0.5, np.full(40, 30.5)], axis=1)
        p, cd, x50, area = cl.refine(pts, depth, np.full(40, 3.0))
        assert np.abs(p[:, 1] - y0).max() < 0.02
        # a V of half-width 3 falls to half at 1.5 (more when bilinear sampling blunts its tip)
        assert np.all((x50 > 1.4) & (x50 < 1.8))
        assert np.allclose(area, 3.0, atol=0.1)  # and its cross-section's area is 3


def _chains(h: np.ndarray) -> tuple[list[cl.Chain], sk.Graph]:
    f = hf.measure(h.astype(np.float32))
    g = sk.skeleton_graph(f.grooves)
    return cl.build_chains(g, -f.residual_smooth, h.shape), g


def test_t_gives_one_through_chain_and_one_ending() -> None:
    n = 96
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    through = _v(n, yy - 30.4) * ((xx > 10) & (xx < 86))
    stem = _v(n, xx - 48.3) * ((yy > 30.4) & (yy < 85))
    chains, g = _chains(-0.01 * np.maximum(through, stem))
    assert len(chains) == 2
    thr = next(c for c in chains if c.through)
    end = next(c for c in chains if not c.through)
    j = thr.through[0]
    assert j in (end.start_node, end.end_node)
    assert np.linalg.norm(g.nodes[j].xy - [48.3, 30.4]) < 0.3
    assert abs(thr.points[:, 1] - 30.4).max() < 0.3


def test_x_gives_two_through_chains() -> None:
    n = 96
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    a = _v(n, yy - 48.2) * ((xx > 10) & (xx < 86))
    b = _v(n, (xx - 48.7) - 0.2 * (yy - 48.2)) * ((yy > 10) & (yy < 86))
    chains, g = _chains(-0.01 * np.maximum(a, b))
    assert len(chains) == 2
    assert all(len(c.through) == 1 for c in chains)
    assert chains[0].through == chains[1].through


def test_end_on_the_border_is_open() -> None:
    n = 64
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    chains, _ = _chains(-0.01 * _v(n, yy - 30.3) * (xx > 20))
    assert len(chains) == 1
    c = chains[0]
    assert c.open_start != c.open_end
    right = c.points[-1] if c.open_end else c.points[0]
    assert right[0] == n
