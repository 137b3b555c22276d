"""Lines and quadratic Béziers through points: the one fitter of the vectorizer and of world-space paths.

Points are ``(n, 2)`` in any units (pixels for ``vectorize``, UV for ``encode --mesh``); a segment's ends
are its run's first and last points, fixed. :func:`fit_quad` finds a quadratic's control point by
orthogonal distance; :func:`greedy_cover` covers a run of points with as few segments as a caller's test
accepts, growing each segment as far as it goes (exponential then binary search), which gives near-minimal
segment counts. What a caller accepts (its tolerance, hairpins, a margin) stays with the caller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from .curves import quad_derivative, quad_nearest, quad_point, quad_refine, segment_distance

S = TypeVar("S")


def line_error(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from the points ``p`` ``(k, 2)`` to the segment ``a``–``b`` (0 for no points)."""
    if len(p) == 0:
        return 0.0
    return float(np.max(segment_distance(p, a, b)))


def fit_quad(p: np.ndarray, iterations: int = 3) -> tuple[np.ndarray, float]:
    """Control point of the quadratic through ``p[0]`` and ``p[-1]`` closest to the points ``p`` ``(n, 2)``
    (orthogonal distances); returns ``(ctrl (2,), max distance)`` (``inf`` when the points give no
    curve: all at one place).

    Starts from the linear least-squares solution for chord-length parameters, then Gauss-Newton on the
    normal distances (each point's parameter found on a dense sampling once, then by Newton steps)."""
    p0, p2 = p[0], p[-1]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = s / s[-1] if s[-1] > 0 else np.linspace(0, 1, len(p))
    bw = 2 * t * (1 - t)
    den = float(bw @ bw)
    if den < 1e-12:
        return 0.5 * (p0 + p2), float("inf")
    c = (bw @ (p - (1 - t)[:, None] ** 2 * p0 - (t**2)[:, None] * p2)) / den
    for it in range(iterations):
        q = np.stack([p0, c, p2])
        # a global look-up once; afterwards the control point moves little: Newton suffices
        t = quad_nearest(q, p, samples=65, steps=2)[0] if it == 0 else quad_refine(q, p, t, steps=2)
        tan = quad_derivative(q, t)
        tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
        nrm = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
        e = np.einsum("ij,ij->i", quad_point(q, t) - p, nrm)
        jac = (2 * t * (1 - t))[:, None] * nrm
        m = jac.T @ jac + 1e-9 * np.eye(2)
        step = -np.linalg.solve(m, jac.T @ e)
        c = c + step
        if float(np.linalg.norm(step)) < 1e-4:
            break
    _, dist = quad_nearest(np.stack([p0, c, p2]), p, samples=65, steps=2)
    return c, float(np.max(dist))


def greedy_cover(n: int, fits: Callable[[int, int], S | None], first_step: int = 2,
                 whole_first: bool = False) -> list[S]:
    """Segments covering points ``0 .. n-1``: from each start ``i`` the segment ``fits(i, j)`` with the
    largest ``j`` found by trying ``i + first_step``, doubling while it fits, then bisecting; ``fits(i, j)``
    returns a segment through points ``i..j`` or None, and must accept two points (``j = i + 1``).
    ``whole_first``: try all the remaining points first when more than ``first_step`` are left."""
    segs: list[S] = []
    i = 0
    while i < n - 1:
        if whole_first and n - 1 - i > first_step:
            whole = fits(i, n - 1)
            if whole is not None:
                segs.append(whole)
                break
        best_j, best, bad = i + 1, None, None
        step = first_step
        while True:
            j = min(n - 1, i + step)
            if j == best_j:
                break
            s = fits(i, j)
            if s is None:
                bad = j
                break
            best_j, best = j, s
            if j == n - 1:
                break
            step *= 2
        if bad is not None:
            lo, hi = best_j, bad
            while hi - lo > 1:
                mid = (lo + hi) // 2
                s = fits(i, mid)
                if s is None:
                    hi = mid
                else:
                    lo, best_j, best = mid, mid, s
        if best is None:
            best = fits(i, i + 1)
            if best is None:
                raise ValueError("greedy_cover: fits(i, i + 1) must accept two points")
        segs.append(best)
        i = best_j
    return segs
