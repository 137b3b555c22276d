"""Lines and quadratic Béziers, written once for every stage (encode, vectorize, render).

A segment is a control array ``p`` of shape ``(..., 3, 2)``: start, control, end. A line stores any
control (``encode.elements.Elements`` keeps its midpoint) and is evaluated with the ``line_*`` functions.
Parameters ``t`` lie in [0, 1]; leading axes broadcast (one curve against many points, or one curve per
row). Nothing depends on the orientation of the plane: UV with ``v`` up and pixels with ``y`` down both
work. Cubics and SVG arcs become quadratics within a tolerance (:func:`cubic_to_quads`,
:func:`arc_to_quads`).

The arithmetic of each expression is fixed: the encoder's textures are compared bit for bit
(``tests/encode/test_encode_perf_equivalence.py``, the samples' EXRs), so reorder nothing without them.
"""

from __future__ import annotations

import math

import numpy as np

from .. import tolerances as tol


def dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of ``(..., 2)`` arrays (broadcast), bit for bit numpy's 1-D ``@`` (which goes
    through BLAS ``ddot`` and may fuse the multiply-add): a stacked ``matmul`` of 1×2 by 2×1 takes the same
    path."""
    if a.shape != b.shape:
        a, b = np.broadcast_arrays(a, b)
    return np.matmul(a[..., None, :], b[..., :, None])[..., 0, 0]


def _norm(d: np.ndarray) -> np.ndarray:
    return np.hypot(d[..., 0], d[..., 1])


# --- evaluation ----------------------------------------------------------------------------------------


def quad_point(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Point(s) ``(..., 2)`` of the quadratic(s) ``p`` at ``t``."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    return (1 - t) ** 2 * p[..., 0, :] + 2 * (1 - t) * t * p[..., 1, :] + t**2 * p[..., 2, :]


def quad_derivative(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """``dB/dt`` ``(..., 2)`` at ``t``."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    return 2 * (1 - t) * (p[..., 1, :] - p[..., 0, :]) + 2 * t * (p[..., 2, :] - p[..., 1, :])


def quad_second(p: np.ndarray) -> np.ndarray:
    """``d²B/dt²`` ``(..., 2)`` (constant along the curve)."""
    return 2 * (p[..., 2, :] - 2 * p[..., 1, :] + p[..., 0, :])


def quad_tangent(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Unit tangent ``(..., 2)`` at ``t``; the chord's direction where the derivative vanishes (a control
    point on an end)."""
    d = quad_derivative(p, t)
    n = _norm(d)
    small = n <= 1e-14
    if np.any(small):
        chord = np.broadcast_to(p[..., 2, :] - p[..., 0, :], d.shape)
        d = np.where(small[..., None], chord, d)
        n = np.where(small, np.maximum(_norm(chord), 1e-300), n)
    return d / n[..., None]


def line_point(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Point(s) ``(..., 2)`` of the line(s) from ``p[..., 0]`` to ``p[..., 2]`` at ``t``."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    return p[..., 0, :] + t * (p[..., 2, :] - p[..., 0, :])


def line_direction(p: np.ndarray) -> np.ndarray:
    """Unit direction ``(..., 2)`` of each line (NaN for a zero-length one)."""
    d = p[..., 2, :] - p[..., 0, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        return d / _norm(d)[..., None]


def point(p: np.ndarray, quad: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points ``(m, 2)`` of mixed segments: rows ``p`` ``(m, 3, 2)``, ``quad`` ``(m,)`` bool, ``t`` ``(m,)``."""
    out = line_point(p, t)
    if quad.any():
        out[quad] = quad_point(p[quad], t[quad])
    return out


def tangent(p: np.ndarray, quad: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Unit tangents ``(m, 2)`` of mixed segments (see :func:`point`)."""
    out = line_direction(p)
    if quad.any():
        out[quad] = quad_tangent(p[quad], t[quad])
    return out


def control_offset(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far each quadratic is from a line: ``(chord length, distance of the control point from the
    chord's line, the control point's parameter along the chord)``, each ``(...)``. The curve strays from
    its chord by half the control point's distance."""
    d = p[..., 2, :] - p[..., 0, :]
    L = _norm(d)
    ca = p[..., 1, :] - p[..., 0, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.abs(d[..., 0] * ca[..., 1] - d[..., 1] * ca[..., 0]) / L
        t = dot_rows(ca, d) / (L * L)
    return L, off, t


# --- nearest points ------------------------------------------------------------------------------------


def line_nearest(p: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t*, distance)`` of the point of each line ``p`` closest to ``x`` ``(..., 2)``, t* in [0, 1]."""
    d = p[..., 2, :] - p[..., 0, :]
    den = dot_rows(d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(den <= 0, 0.0, np.clip(dot_rows(x - p[..., 0, :], d) / den, 0.0, 1.0))
    r = p[..., 0, :] + t[..., None] * d - x
    return t, _norm(r)


def quad_refine(p: np.ndarray, x: np.ndarray, t: np.ndarray, steps: int = 8) -> np.ndarray:
    """Newton on ``(B(t) - x) · B'(t) = 0`` from ``t``, clamped to [0, 1]; a row stops for good where the
    second derivative of the squared distance vanishes."""
    t = np.asarray(t, dtype=np.float64)
    d2 = quad_second(p)
    live = np.ones(t.shape, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(steps):
            e = quad_point(p, t) - x
            d1 = quad_derivative(p, t)
            f = dot_rows(e, d1)
            fp = dot_rows(d1, d1) + dot_rows(e, d2)
            live &= ~(np.abs(fp) < 1e-18)
            if not live.any():
                break
            t = np.where(live, np.clip(t - f / fp, 0.0, 1.0), t)
    return t


def quad_nearest(p: np.ndarray, x: np.ndarray, samples: int = 33, steps: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """``(t*, distance)`` of the point of each quadratic ``p`` closest to ``x`` ``(..., 2)``: the nearest of
    ``samples`` evenly spaced parameters, refined by ``steps`` Newton steps (:func:`quad_refine`)."""
    p = np.asarray(p, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    ts = np.linspace(0.0, 1.0, samples)
    r = quad_point(p[..., None, :, :], ts) - x[..., None, :]
    t = ts[np.argmin(_norm(r), axis=-1)]
    t = quad_refine(p, x, t, steps)
    return t, _norm(quad_point(p, t) - x)


def nearest(p: np.ndarray, quad: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t*, distance)`` ``(m,)`` of mixed segments (rows ``p`` ``(m, 3, 2)``, ``quad`` ``(m,)``) to ``x``
    ``(m, 2)``: :func:`line_nearest` or :func:`quad_nearest` per row."""
    m = len(p)
    t = np.zeros(m)
    dist = np.zeros(m)
    li = np.flatnonzero(~quad)
    if len(li):
        t[li], dist[li] = line_nearest(p[li], x[li])
    qi = np.flatnonzero(quad)
    if len(qi):
        t[qi], dist[qi] = quad_nearest(p[qi], x[qi])
    return t, dist


def segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance ``(...)`` from points ``x`` to the segments ``a``–``b`` (``(..., 2)``, broadcast); a segment
    shorter than 1e-9 is its start point."""
    d = b - a
    ll = np.einsum("...i,...i->...", d, d)
    t = np.clip(np.einsum("...i,...i->...", x - a, d) / np.maximum(ll, 1e-18), 0.0, 1.0)
    t = np.where(ll < 1e-18, 0.0, t)
    return np.linalg.norm(x - (a + t[..., None] * d), axis=-1)


def polyline_distance(x: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance ``(k,)`` from points ``x`` ``(k, 2)`` to the polyline ``poly`` ``(n, 2)``."""
    if len(x) == 0:
        return np.zeros(0)
    if len(poly) < 2:
        return np.linalg.norm(x - poly[0], axis=1)
    return segment_distance(x[:, None, :], poly[None, :-1], poly[None, 1:]).min(1)


# --- length and splitting ------------------------------------------------------------------------------


def quad_length(p: np.ndarray, samples: int = 65) -> np.ndarray:
    """Arc length ``(...)`` of each quadratic as the polyline through ``samples`` evenly spaced parameters."""
    pts = quad_point(p[..., None, :, :], np.linspace(0.0, 1.0, samples))
    dd = np.diff(pts, axis=-2)
    return np.sum(np.hypot(dd[..., 0], dd[..., 1]), axis=-1)  # pairwise per row, as 1-D


def lengths(p: np.ndarray, quad: np.ndarray, samples: int = 65) -> np.ndarray:
    """Arc lengths ``(m,)`` of mixed segments (rows ``p`` ``(m, 3, 2)``, ``quad`` ``(m,)``): a line's chord, a
    quadratic's :func:`quad_length`."""
    d = p[:, 2] - p[:, 0]
    out = np.hypot(d[:, 0], d[:, 1])
    qi = np.flatnonzero(quad)
    for s in range(0, len(qi), 8192):  # bounded memory
        out[qi[s : s + 8192]] = quad_length(p[qi[s : s + 8192]], samples)
    return out


def quad_length_to(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Arc length ``(n,)`` of one quadratic ``p`` ``(3, 2)`` from its start to each parameter ``t`` ``(n,)``
    (Gauss-Legendre, 8 nodes)."""
    xg, wg = np.polynomial.legendre.leggauss(8)
    tau = 0.5 * (xg[None, :] + 1) * t[:, None]
    d1 = quad_derivative(p, tau)
    return 0.5 * t * (np.hypot(d1[..., 0], d1[..., 1]) * wg).sum(1)


def quad_split(p: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The two halves ``(3, 2)`` of the quadratic ``p`` ``(3, 2)`` at ``t`` (de Casteljau); they share the
    split point exactly."""
    m = quad_point(p, t)
    c1 = p[0] + t * (p[1] - p[0])
    c2 = p[1] + t * (p[2] - p[1])
    return np.stack([p[0], c1, m]), np.stack([m, c2, p[2]])


# --- other curves as quadratics ------------------------------------------------------------------------


def cubic_to_quads(p0, c1, c2, p3, tolerance: float,
                   max_pieces: int = tol.SVG_MAX_PIECES) -> tuple[list[tuple[np.ndarray, np.ndarray]], bool]:
    """Quadratics ``[(ctrl, to), …]`` within ``tolerance`` of the cubic ``p0 c1 c2 p3`` (each ``(2,)``).

    The cubic is cut into ``n`` equal parameter steps and each piece replaced by its midpoint quadratic;
    the parametric distance is at most ``sqrt(3)/36 |p3 - 3c2 + 3c1 - p0| / n^3``. Returns the pieces
    and whether ``n`` was capped at ``max_pieces`` (the bound then exceeds ``tolerance``).
    """
    p = [np.asarray(v, dtype=float) for v in (p0, c1, c2, p3)]
    err = math.sqrt(3) / 36 * float(np.linalg.norm(p[3] - 3 * p[2] + 3 * p[1] - p[0]))
    n = max(1, math.ceil((err / tolerance) ** (1 / 3) - 1e-9))
    while err / n**3 > tolerance:
        n += 1
    capped = n > max_pieces
    n = min(n, max_pieces)
    out = []
    for i in range(n):
        a, b = i / n, (i + 1) / n
        q0, q1, q2, q3 = (_blossom(p, *ts) for ts in ((a, a, a), (a, a, b), (a, b, b), (b, b, b)))
        out.append(((3 * (q1 + q2) - q0 - q3) / 4, q3))
    return out, capped


def _blossom(p: list[np.ndarray], t1: float, t2: float, t3: float) -> np.ndarray:
    a = [(1 - t1) * p[i] + t1 * p[i + 1] for i in range(3)]
    b = [(1 - t2) * a[i] + t2 * a[i + 1] for i in range(2)]
    return (1 - t3) * b[0] + t3 * b[1]


def arc_to_quads(arc, m: np.ndarray, tolerance: float, max_pieces: int = tol.SVG_MAX_PIECES,
                 far: float = tol.SVG_FAR) -> tuple[list[tuple[np.ndarray, np.ndarray]], bool]:
    """An SVG endpoint arc ``(rx, ry, phi_deg, large, sweep, p_from, p_to)`` (user space) as quadratics
    ``[(ctrl, to), …]`` in the space ``m`` (3×3, affine) maps it to, within ``tolerance`` there. Returns the
    pieces and whether their number was capped at ``max_pieces``. Raises ``ValueError`` when the ellipse
    stretches ``far`` or more into that space."""
    rx, ry, phi, large, sweep, (x1, y1), (x2, y2) = arc
    cphi, sphi = math.cos(math.radians(phi)), math.sin(math.radians(phi))
    dx, dy = (x1 - x2) / 2, (y1 - y2) / 2
    xp, yp = cphi * dx + sphi * dy, -sphi * dx + cphi * dy
    lam = math.hypot(xp / rx, yp / ry) ** 2 if min(rx, ry) > 1e-150 else math.inf
    if lam >= 1:  # radii too small: scaled up until the ellipse just fits (overflow-safe form)
        rx, ry = math.hypot(xp, yp * (rx / ry)), math.hypot(xp * (ry / rx), yp)
        coef = 0.0
    else:
        coef = math.sqrt((1 - lam) / lam)
    if large == sweep:
        coef = -coef
    cxp, cyp = coef * rx * yp / ry, -coef * ry * xp / rx
    center = np.array([cphi * cxp - sphi * cyp + (x1 + x2) / 2, sphi * cxp + cphi * cyp + (y1 + y2) / 2])
    th1 = math.atan2((yp - cyp) / ry, (xp - cxp) / rx)
    dth = math.atan2((-yp - cyp) / ry, (-xp - cxp) / rx) - th1
    if sweep and dth < 0:
        dth += 2 * math.pi
    elif not sweep and dth > 0:
        dth -= 2 * math.pi
    ell = np.array([[cphi, -sphi], [sphi, cphi]]) @ np.diag([rx, ry])  # unit circle -> user space
    sigma = float(np.linalg.norm(m[:2, :2] @ ell, 2))  # its largest stretch into the target space
    if not sigma < far:
        raise ValueError("arc radii far too large for the tile")
    n = max(1, math.ceil(abs(dth) / (math.pi / 2)))
    while n <= max_pieces and sigma * _arc_error(abs(dth) / (2 * n)) > tolerance:
        n = max(n + 1, int(n * 1.2))
    capped = n > max_pieces
    n = min(n, max_pieces)
    half = dth / (2 * n)
    out = []
    for i in range(1, n + 1):
        mid, end = th1 + (2 * i - 1) * half, th1 + 2 * i * half
        ctrl = center + ell @ (np.array([math.cos(mid), math.sin(mid)]) / math.cos(half))
        to = center + ell @ np.array([math.cos(end), math.sin(end)])
        out.append(((m @ [*ctrl, 1.0])[:2], (m @ [*to, 1.0])[:2]))
    return out, capped


def _arc_error(a: float) -> float:
    """Radial error of the quadratic through a unit circular arc of half-angle ``a`` (at ``t = 0.5``)."""
    return (math.cos(a) + 1 / math.cos(a)) / 2 - 1
