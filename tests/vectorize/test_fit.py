"""Step 3: lines and quadratics within the tolerance, corners, shared endpoints."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from path_detail.vectorize import fit


def _quad(p0, c, p2, n=120):
    t = np.linspace(0, 1, n)[:, None]
    return (1 - t) ** 2 * np.asarray(p0) + 2 * t * (1 - t) * np.asarray(c) + t**2 * np.asarray(p2)


def _resample(p: np.ndarray, step: float = 1.0) -> np.ndarray:
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = np.linspace(0, s[-1], int(s[-1] / step) + 1)
    return np.stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])], axis=1)


def test_line() -> None:
    p = np.stack([np.linspace(3, 90, 80), np.linspace(5, 40, 80)], axis=1)
    segs = fit.fit_chain(p, 0.5)
    assert [s.kind for s in segs] == ["line"]
    assert np.allclose(segs[0].p0, p[0]) and np.allclose(segs[0].p1, p[-1])


def test_quadratic_and_noise() -> None:
    rng = np.random.default_rng(1)
    p = _resample(_quad((10, 80), (50, -20), (95, 70)))
    noisy = p + rng.normal(0, 0.08, p.shape)
    noisy[0], noisy[-1] = p[0], p[-1]
    segs = fit.fit_chain(noisy, 0.5)
    assert [s.kind for s in segs] == ["quad"]
    assert fit.distances(segs, p).max() < 0.3


def test_corner_splits_into_two_lines() -> None:
    a = np.stack([np.linspace(10, 50, 41), np.full(41, 20.0)], axis=1)
    b = np.stack([np.full(40, 50.0), np.linspace(21, 60, 40)], axis=1)
    segs = fit.fit_chain(np.concatenate([a, b]), 0.5, corner_window=3)
    assert [s.kind for s in segs] == ["line", "line"]
    assert np.linalg.norm(segs[0].p1 - [50, 20]) < 0.5
    assert segs[0].p1 is segs[1].p0 or np.array_equal(segs[0].p1, segs[1].p0)


def test_closed_circle() -> None:
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    p = np.stack([50 + 30 * np.cos(t), 50 + 30 * np.sin(t)], axis=1)
    segs = fit.fit_chain(p, 0.5, closed=True)
    assert all(s.kind == "quad" for s in segs) and 4 <= len(segs) <= 10
    assert np.array_equal(segs[-1].p1, segs[0].p0)
    r = np.linalg.norm(fit.sample(segs, 0.5) - 50, axis=1)
    assert np.abs(r - 30).max() < 0.5


@st.composite
def _quads(draw):
    """A quadratic Bézier ``(p0, c, p2)``: chord 8-80 px in any direction, the control point up to 0.3 chords
    along it and 0.6 across from its middle (lines included), so that most curves bend no tighter than a
    stroke's width; the rest are left to ``assume`` in the test."""
    length = draw(st.floats(8.0, 80.0))
    angle = draw(st.floats(-np.pi, np.pi))
    along, across = draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.6, 0.6))
    mid = np.array([draw(st.floats(40.0, 60.0)), draw(st.floats(40.0, 60.0))])
    d = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-d[1], d[0]])
    return mid - 0.5 * length * d, mid + length * (along * d + across * n), mid + 0.5 * length * d


def _min_radius(p0, c, p2) -> float:
    t = np.linspace(0, 1, 200)[:, None]
    d1 = 2 * (1 - t) * (c - p0) + 2 * t * (p2 - c)
    d2 = 2 * (p0 - 2 * c + p2)
    cross = np.abs(d1[:, 0] * d2[1] - d1[:, 1] * d2[0])
    return float((np.linalg.norm(d1, axis=1) ** 3 / np.maximum(cross, 1e-12)).min())


@settings(max_examples=25, deadline=None)
@given(_quads(), st.floats(0.2, 1.0))
def test_always_within_tolerance_and_connected(quad, tol) -> None:
    p0, c, p2 = quad
    assume(_min_radius(p0, c, p2) >= 5.0)  # tighter than a stroke's width: that is a corner, not a curve
    p = _resample(_quad(p0, c, p2, 400))
    segs = fit.fit_chain(p, tol)
    assert fit.distances(segs, p, 0.02).max() <= tol + 0.05
    for a, b in zip(segs, segs[1:], strict=False):
        assert np.array_equal(a.p1, b.p0)


def test_closest_point_and_split() -> None:
    s = fit.Seg(np.array([0.0, 0.0]), np.array([10.0, 0.0]), np.array([5.0, 10.0]))
    k, t, q = fit.closest_point([s], np.array([5.0, 8.0]))
    assert k == 0 and t == pytest.approx(0.5, abs=1e-6) and np.allclose(q, [5.0, 5.0])
    a, b = fit.split([s], 0, 0.3)
    assert np.array_equal(a.p1, b.p0)
    assert np.allclose(a.at(0.5), s.at(0.15)) and np.allclose(b.at(0.5), s.at(0.65))
