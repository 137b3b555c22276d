"""Step 3: lines and quadratic Béziers through a chain's points, within a tolerance in pixels.

A chain ``(n, 2)`` (pixels, its first and last points fixed) is first split at corners (a turn of more
than ``CORNER_DEG`` over a window of about one half-width, the corner placed at the intersection of the
two sides' tangent lines). Each piece is then covered greedily from its start by the longest segment
that stays within ``tolerance`` of every point it covers: a line when one does, else a quadratic whose
control point is the least-squares solution for fixed endpoints (with a few reparametrizations by
closest-point projection). Growing each segment as far as it goes (exponential then binary search)
gives near-minimal segment counts; consecutive segments share their endpoints exactly. The fitter and the
cover are ``encode.kernel.fit``'s (shared with world-space paths); the acceptance tests are here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from path_detail.encode.kernel import curves
from path_detail.encode.kernel.fit import fit_quad, greedy_cover, line_error

CORNER_DEG = 35.0
#: a quadratic whose control point lies within this fraction of the tolerance of its chord is a line.
STRAIGHT_FRACTION = 0.25


@dataclass
class Seg:
    """A line ``p0 -> p1`` or a quadratic ``p0, ctrl, p1`` in pixels (x, y; y down)."""

    p0: np.ndarray
    p1: np.ndarray
    ctrl: np.ndarray | None = None

    @property
    def kind(self) -> str:
        return "line" if self.ctrl is None else "quad"

    @property
    def control(self) -> np.ndarray:
        """The control array ``(3, 2)`` of ``encode.kernel.curves`` (a line's control is its start)."""
        return np.stack([self.p0, self.p0 if self.ctrl is None else self.ctrl, self.p1])

    def at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return (curves.line_point if self.ctrl is None else curves.quad_point)(self.control, t)

    def length(self) -> float:
        if self.ctrl is None:
            return float(np.linalg.norm(self.p1 - self.p0))
        return float(curves.quad_length(self.control, 33))


def _fits(p: np.ndarray, i: int, j: int, tol: float) -> Seg | None:
    pts = p[i : j + 1]
    a, b = p[i], p[j]
    if line_error(pts, a, b) <= tol:
        return Seg(a.copy(), b.copy())
    if len(pts) < 4:
        return None
    c, err = fit_quad(pts)
    chord = float(np.linalg.norm(b - a))
    # a control point far off the chord is a hairpin or a degenerate fit, never a stroke
    if err > tol or not np.isfinite(c).all() or np.linalg.norm(c - 0.5 * (a + b)) > 1.5 * max(chord, 1e-9):
        return None
    return _maybe_line(Seg(a.copy(), b.copy(), c), tol)


def _maybe_line(seg: Seg, tol: float) -> Seg:
    if seg.ctrl is None:
        return seg
    ll, off, t = (float(v) for v in curves.control_offset(seg.control))
    if ll < 1e-12:
        return seg
    # the curve's deviation from its chord is half the control point's
    if 0.5 * off <= STRAIGHT_FRACTION * tol and 0.0 <= t <= 1.0:
        return Seg(seg.p0, seg.p1)
    return seg


def greedy(p: np.ndarray, tol: float) -> list[Seg]:
    """Cover ``p`` (its ends fixed) with as few segments as the tolerance allows, greedily."""
    segs = greedy_cover(len(p), lambda i, j: _fits(p, i, j, tol), first_step=8, whole_first=True)
    for a, b in zip(segs, segs[1:], strict=False):  # shared endpoints, exactly
        b.p0 = a.p1
    return segs


def corners(p: np.ndarray, window: int) -> list[int]:
    """Indices of corners: local maxima of the turn over ``window`` samples above ``CORNER_DEG``."""
    k = max(2, int(window))
    n = len(p)
    if n < 2 * k + 3:
        return []
    a = p[k:-k] - p[: n - 2 * k]
    b = p[2 * k :] - p[k:-k]
    ang = np.degrees(np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b))))
    turn = np.zeros(n)
    turn[k:-k] = ang
    out = []
    i = k
    while i < n - k:
        if turn[i] > CORNER_DEG:
            j = i + int(np.argmax(turn[i : i + 2 * k + 1]))
            if turn[j] >= turn[max(0, j - k) : j + k + 1].max():
                out.append(j)
                i = j + k
                continue
        i += 1
    return out


def _corner_point(p: np.ndarray, i: int, k: int) -> np.ndarray:
    before, after = p[max(0, i - 4 * k) : max(1, i - k)], p[i + k : i + 4 * k + 1]
    if len(before) < 3 or len(after) < 3:
        return p[i]
    ca, da = _pca(before)
    cb, db = _pca(after)
    m = np.stack([da, -db], axis=1)
    if abs(np.linalg.det(m)) < 0.2:
        return p[i]
    ta = np.linalg.solve(m, cb - ca)
    x = ca + ta[0] * da
    return x if np.linalg.norm(x - p[i]) <= 2.5 * k else p[i]


def _pca(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = q.mean(axis=0)
    _, _, vt = np.linalg.svd(q - c)
    return c, vt[0]


def _start_at_corner(p: np.ndarray, k: int) -> np.ndarray:
    """A closed loop ``p (n, 2)`` (without its repeated start) rotated to start at its sharpest corner,
    placed at the intersection of the two sides' tangent lines, and closed; unchanged (closed) when it has
    no corner."""
    n = len(p)
    if n < 8 * k:
        return np.concatenate([p, p[:1]])
    ext = np.concatenate([p[-4 * k :], p, p[: 4 * k]])
    cs = [i - 4 * k for i in corners(ext, k) if 4 * k <= i < 4 * k + n]
    if not cs:
        return np.concatenate([p, p[:1]])
    a = ext[np.array(cs) + 4 * k - k] - ext[np.array(cs) + 4 * k - 2 * k]
    b = ext[np.array(cs) + 4 * k + 2 * k] - ext[np.array(cs) + 4 * k + k]
    turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
    i = cs[int(np.argmax(turn))]
    q = np.roll(p, -i, axis=0)
    ring = np.concatenate([q[-4 * k :], q[: 4 * k + 1]])
    cp = _corner_point(ring, 4 * k, k)
    h = max(1, k // 2)
    body = q[h + 1 : n - h]
    return np.concatenate([cp[None], body, cp[None]])


def fit_chain(points: np.ndarray, tol: float = 0.5, closed: bool = False, corner_window: int = 3) -> list[Seg]:
    """Segments through ``points (n, 2)`` px: starts at ``points[0]``, ends at ``points[-1]`` (closed: back
    at the start), within ``tol`` px of every point, split at corners."""
    p = np.asarray(points, dtype=float)
    k = max(2, int(corner_window))
    h = max(1, k // 2)
    if closed:
        p = _start_at_corner(p[:-1] if np.linalg.norm(p[0] - p[-1]) <= 1e-9 else p, k)
    if len(p) < 2:
        return []
    pieces, prev_i, prev_cp = [], 0, p[0]
    for i in corners(p, k):
        if i - prev_i <= 2 * h or len(p) - 1 - i <= 2 * h:
            continue
        cp = _corner_point(p, i, k)
        start = prev_i + h + 1 if pieces else 0
        pieces.append(np.concatenate([prev_cp[None], p[max(start, 1) : i - h], cp[None]]))
        prev_i, prev_cp = i, cp
    start = prev_i + h + 1 if pieces else 1
    pieces.append(np.concatenate([prev_cp[None], p[start:]]))
    segs: list[Seg] = []
    for piece in pieces:
        if len(piece) >= 2:
            segs += greedy(piece, tol)
    for a, b in zip(segs, segs[1:], strict=False):
        b.p0 = a.p1
    segs = [s for s in segs if np.linalg.norm(s.p1 - s.p0) > 1e-9 or s.ctrl is not None]
    # the points left out beside a corner must be within the tolerance too; a tight smooth bend is not a
    # corner: fit it without splitting
    if len(pieces) > 1 and distances(segs, p, 0.02).max() > 3.0 * max(tol, 0.5):
        return greedy(p, tol)
    return segs


def sample(segs: list[Seg], spacing: float = 0.25) -> np.ndarray:
    """Points along the segments every ~``spacing`` px, ``(m, 2)``."""
    out = []
    for s in segs:
        n = max(2, int(math.ceil(s.length() / spacing)) + 1)
        out.append(s.at(np.linspace(0, 1, n)))
    return np.concatenate(out) if out else np.zeros((0, 2))


def distances(segs: list[Seg], pts: np.ndarray, spacing: float = 0.25) -> np.ndarray:
    """Distance (px) of each of ``pts (n, 2)`` to the curve made of ``segs``: to the chords of a
    sampling every ``spacing`` px around the nearest sample (chord error ``spacing² / 8R``)."""
    if not segs or len(pts) == 0:
        return np.full(len(pts), np.inf)
    q = sample(segs, spacing)
    if len(q) < 2:
        return np.linalg.norm(pts - q[0], axis=1)
    _, i = cKDTree(q).query(pts)
    best = np.full(len(pts), np.inf)
    for j in (i - 1, i):
        j = np.clip(j, 0, len(q) - 2)
        best = np.minimum(best, curves.segment_distance(pts, q[j], q[j + 1]))
    return best


def closest_point(segs: list[Seg], x: np.ndarray) -> tuple[int, float, np.ndarray]:
    """``(segment index, t, point)`` of the point of ``segs`` closest to ``x``."""
    best = (0, 0.0, segs[0].p0, np.inf)
    for k, s in enumerate(segs):
        if s.ctrl is None:
            t = float(curves.line_nearest(s.control, x)[0])
        else:
            t = float(curves.quad_nearest(s.control, x, samples=65, steps=4)[0])
        q = s.at(np.array(t))
        dist = float(np.linalg.norm(q - x))
        if dist < best[3]:
            best = (k, t, q, dist)
    return best[0], best[1], best[2]


def split(segs: list[Seg], k: int, t: float) -> list[Seg]:
    """Split segment ``k`` at parameter ``t`` (de Casteljau); the split point is shared exactly."""
    s = segs[k]
    if t <= 1e-9 or t >= 1 - 1e-9:
        return segs
    if s.ctrl is None:
        m = s.at(np.array(t))
        a, b = Seg(s.p0, m), Seg(m, s.p1)
    else:
        (_, c1, m), (_, c2, _) = curves.quad_split(s.control, t)
        a, b = Seg(s.p0, m, c1), Seg(m, s.p1, c2)
    return segs[:k] + [a, b] + segs[k + 1 :]
