"""Step 3: lines and quadratic Béziers through a chain's points, within a tolerance in pixels.

A chain ``(n, 2)`` (pixels, its first and last points fixed) is first split at corners (a turn of more
than ``CORNER_DEG`` over a window of about one half-width, the corner placed at the intersection of the
two sides' tangent lines). Each piece is then covered greedily from its start by the longest segment
that stays within ``tolerance`` of every point it covers: a line when one does, else a quadratic whose
control point is the least-squares solution for fixed endpoints (with a few reparametrizations by
closest-point projection). Growing each segment as far as it goes (exponential then binary search)
gives near-minimal segment counts; consecutive segments share their endpoints exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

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

    def at(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[..., None]
        if self.ctrl is None:
            return self.p0 + t * (self.p1 - self.p0)
        return (1 - t) ** 2 * self.p0 + 2 * t * (1 - t) * self.ctrl + t**2 * self.p1

    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.at(np.linspace(0, 1, 33)), axis=0), axis=1).sum())


def _line_error(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    ll = float(d @ d)
    if ll < 1e-18:
        return float(np.max(np.linalg.norm(p - a, axis=1)))
    t = np.clip((p - a) @ d / ll, 0.0, 1.0)
    return float(np.max(np.linalg.norm(p - (a + t[:, None] * d), axis=1)))


def _project_quad(p: np.ndarray, p0: np.ndarray, c: np.ndarray, p2: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Two Newton steps of closest-point projection of ``p`` onto the quadratic, from parameters ``t``."""
    a = p0 - 2 * c + p2
    b = 2 * (c - p0)
    for _ in range(2):
        q = (1 - t)[:, None] ** 2 * p0 + (2 * t * (1 - t))[:, None] * c + (t**2)[:, None] * p2
        d1 = 2 * a * t[:, None] + b
        diff = q - p
        num = np.einsum("ij,ij->i", diff, d1)
        den = np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,j->i", diff, 2 * a)
        t = np.clip(t - num / np.where(np.abs(den) > 1e-12, den, 1e-12), 0.0, 1.0)
    return t


def fit_quad(p: np.ndarray, iterations: int = 3) -> tuple[np.ndarray, float]:
    """Control point of the quadratic through ``p[0]`` and ``p[-1]`` closest to ``p`` (orthogonal
    distances); returns ``(ctrl, max distance)``.

    Starts from the linear least-squares solution for chord-length parameters, then Gauss-Newton on the
    tangent distances (each point's parameter re-projected on a dense sampling plus a Newton step)."""
    p0, p2 = p[0], p[-1]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = s / s[-1] if s[-1] > 0 else np.linspace(0, 1, len(p))
    bw = 2 * t * (1 - t)
    den = float(bw @ bw)
    if den < 1e-12:
        return 0.5 * (p0 + p2), float("inf")
    c = (bw @ (p - (1 - t)[:, None] ** 2 * p0 - (t**2)[:, None] * p2)) / den
    grid = np.linspace(0.0, 1.0, 65)
    gb = np.stack([(1 - grid) ** 2, 2 * grid * (1 - grid), grid**2], axis=1)
    for it in range(iterations):
        if it == 0:  # a global look-up once; afterwards the control point moves little: Newton suffices
            curve = gb @ np.stack([p0, c, p2])
            d2 = ((p[:, None, :] - curve[None, :, :]) ** 2).sum(axis=2)
            t = grid[np.argmin(d2, axis=1)]
        t = _project_quad(p, p0, c, p2, t)
        q = (1 - t)[:, None] ** 2 * p0 + (2 * t * (1 - t))[:, None] * c + (t**2)[:, None] * p2
        tan = 2 * (1 - t)[:, None] * (c - p0) + 2 * t[:, None] * (p2 - c)
        tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
        nrm = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
        e = np.einsum("ij,ij->i", q - p, nrm)
        jac = (2 * t * (1 - t))[:, None] * nrm
        m = jac.T @ jac + 1e-9 * np.eye(2)
        step = -np.linalg.solve(m, jac.T @ e)
        c = c + step
        if float(np.linalg.norm(step)) < 1e-4:
            break
    curve = gb @ np.stack([p0, c, p2])
    d2 = ((p[:, None, :] - curve[None, :, :]) ** 2).sum(axis=2)
    t = _project_quad(p, p0, c, p2, grid[np.argmin(d2, axis=1)])
    q = (1 - t)[:, None] ** 2 * p0 + (2 * t * (1 - t))[:, None] * c + (t**2)[:, None] * p2
    return c, float(np.max(np.linalg.norm(q - p, axis=1)))


def _fits(p: np.ndarray, i: int, j: int, tol: float) -> Seg | None:
    pts = p[i : j + 1]
    a, b = p[i], p[j]
    if _line_error(pts, a, b) <= tol:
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
    d = seg.p1 - seg.p0
    ll = float(np.linalg.norm(d))
    if ll < 1e-12:
        return seg
    e = seg.ctrl - seg.p0
    off = abs(float(d[0] * e[1] - d[1] * e[0])) / ll
    t = float((seg.ctrl - seg.p0) @ d) / (ll * ll)
    # the curve's deviation from its chord is half the control point's
    if 0.5 * off <= STRAIGHT_FRACTION * tol and 0.0 <= t <= 1.0:
        return Seg(seg.p0, seg.p1)
    return seg


def greedy(p: np.ndarray, tol: float) -> list[Seg]:
    """Cover ``p`` (its ends fixed) with as few segments as the tolerance allows, greedily."""
    segs: list[Seg] = []
    i, n = 0, len(p)
    while i < n - 1:
        best_j, best = i + 1, Seg(p[i].copy(), p[i + 1].copy())
        step = 8
        lo = i + 1
        hi = None
        whole = _fits(p, i, n - 1, tol) if n - 1 - i > step else None
        if whole is not None:
            segs.append(whole)
            break
        j = min(n - 1, i + step)
        while True:
            s = _fits(p, i, j, tol)
            if s is None:
                hi = j
                break
            best_j, best, lo = j, s, j
            if j == n - 1:
                break
            step *= 2
            j = min(n - 1, i + step)
        if hi is not None:
            while hi - lo > 1:
                mid = (lo + hi) // 2
                s = _fits(p, i, mid, tol)
                if s is None:
                    hi = mid
                else:
                    best_j, best, lo = mid, s, mid
        segs.append(best)
        i = best_j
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
        a, b = q[j], q[j + 1]
        d = b - a
        ll = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
        t = np.clip(np.einsum("ij,ij->i", pts - a, d) / ll, 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * d), axis=1))
    return best


def closest_point(segs: list[Seg], x: np.ndarray) -> tuple[int, float, np.ndarray]:
    """``(segment index, t, point)`` of the point of ``segs`` closest to ``x``."""
    best = (0, 0.0, segs[0].p0, np.inf)
    for k, s in enumerate(segs):
        if s.ctrl is None:
            d = s.p1 - s.p0
            ll = float(d @ d)
            t = float(np.clip((x - s.p0) @ d / ll, 0, 1)) if ll > 0 else 0.0
        else:
            ts = np.linspace(0, 1, 65)
            q = s.at(ts)
            t0 = float(ts[np.argmin(np.linalg.norm(q - x, axis=1))])
            t = float(_project_quad(x[None, :], s.p0, s.ctrl, s.p1, np.array([t0]))[0])
            t = float(_project_quad(x[None, :], s.p0, s.ctrl, s.p1, np.array([t]))[0])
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
    m = s.at(np.array(t))
    if s.ctrl is None:
        a, b = Seg(s.p0, m), Seg(m, s.p1)
    else:
        c1 = s.p0 + t * (s.ctrl - s.p0)
        c2 = s.ctrl + t * (s.p1 - s.ctrl)
        a, b = Seg(s.p0, m, c1), Seg(m, s.p1, c2)
    return segs[:k] + [a, b] + segs[k + 1 :]
