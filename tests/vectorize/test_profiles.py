"""Step 4: polyline profiles, simplification, clustering, tapers."""

from __future__ import annotations

import numpy as np

from path_detail.vectorize import profiles as pr
from path_detail.vectorize.fit import Seg


def test_polyline_recovers_v_and_trapezoid() -> None:
    x = np.linspace(-8, 8, 161)
    v = np.clip(1 - np.abs(x) / 4, 0, 1)
    pts = pr.fit_polyline(x, v, -4, 4, 5)
    assert len(pts) == 3 and np.allclose(pts, [[-4, 0], [0, 1], [4, 0]], atol=0.02)
    trap = np.clip((4 - np.abs(x)) / 2, 0, 1)
    pts = pr.fit_polyline(x, trap, -4, 4, 5)
    assert len(pts) == 4 and np.allclose(pts, [[-4, 0], [-2, 1], [2, 1], [4, 0]], atol=0.03)


def test_polyline_undoes_the_blur() -> None:
    x = np.linspace(-8, 8, 321)
    v = np.clip(1 - np.abs(x) / 4, 0, 1)
    k = np.exp(-0.5 * (np.arange(-40, 41) * 0.05 / 0.5) ** 2)
    blurred = np.convolve(v, k / k.sum(), mode="same")
    pts = pr.fit_polyline(x, blurred, -4.6, 4.6, 3, blur=0.5)
    assert np.allclose(pts, [[-4, 0], [0, 1], [4, 0]], atol=0.05)


def test_detect_taper() -> None:
    s = np.linspace(0, 100, 101)
    assert pr.detect_taper(s, 1.0 - s / 100.0, 10) == pr.Taper(1.0, 0.0)
    t = pr.detect_taper(s[::-1], 1.0 - s[::-1] / 200.0, 10)
    assert t is None  # a 50 % drop at the limit... and not below it
    assert pr.detect_taper(s, np.ones_like(s), 10) is None
    z = pr.zero_crossing(s, 2.0 - s / 60.0)
    assert np.isnan(z[0]) and abs(z[1] - 120.0) < 1e-6


def test_cluster_shares_similar_shapes() -> None:
    grid = pr.GRID
    v = np.clip(1 - np.abs(grid), 0, 1)
    box = (np.abs(grid) < 0.5).astype(float)
    cls = pr.cluster([v, v * 1.0 + 0.01, box, v], [-1.0, -1.0, -1.0, 1.0])
    assert sorted(len(c.members) for c in cls) == [1, 1, 2]


def test_measure_a_straight_groove() -> None:
    n = 80
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    res = -0.01 * np.clip(1 - np.abs(yy - 40.3) / 3.0, 0, 1)
    seg = Seg(np.array([10.0, 40.3]), np.array([70.0, 40.3]))
    m = pr.measure([seg], res.astype(np.float32), -1.0, 3.0, [])
    assert abs(m.peak - 0.01) < 1e-3 and m.taper is None  # sampling blunts the tip; the polyline fit undoes it
    assert abs(m.right - m.left - 6.0) < 0.8


def test_local_base_takes_out_a_tilted_offset_beside_the_feature() -> None:
    offs = np.linspace(-12, 12, 97)
    v = np.where(np.abs(offs) < 3, 1.0 - np.abs(offs) / 3, 0.0)
    tilted = v + 0.2 + 0.01 * offs
    assert np.allclose(tilted - pr.local_base(offs, tilted, 3.0), v, atol=1e-9)
    # a section too narrow for tails on both sides is left alone
    assert not pr.local_base(offs[:10], tilted[:10], 3.0).any()


def test_shrink_moves_short_paths_toward_the_typical_value_and_keeps_real_differences() -> None:
    values = [6.0, 6.0, 6.0, 5.2, 3.0]
    samples = [160, 160, 160, 40, 40]
    out = pr.shrink(values, samples, [-1.0] * 5)
    assert out[:3] == values[:3]
    assert 5.2 < out[3] < 6.0 and abs(out[3] - (5.2 + 48 / 88 * 0.8)) < 1e-9
    assert out[4] == 3.0  # 50 % off: a different feature, not noise
    # a long path moves little; another sign is its own pool
    assert pr.shrink([6.0, 6.0, 6.0, 5.4], [160, 160, 160, 480], [-1.0] * 4)[3] < 5.5
    assert pr.shrink([6.0, 5.4], [160, 40], [-1.0, 1.0]) == [6.0, 5.4]
