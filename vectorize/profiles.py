"""Step 4: cross-section profiles, widths, depths and tapers.

For each fitted path the height relative to the base is sampled along its normals (every pixel along the
path, every quarter pixel across, away from junctions and end caps), signed so that the feature is
positive, and averaged (median) along the path into one cross-section. Where the path tapers (its centre
depth changes linearly along it, as a crack that closes), every sample is first divided by its local scale
``σ(s)`` -- offsets and heights alike, as ``docs/geometry.md``'s perturbation scales the profile -- so the
average is the profile at ``σ = 1``, and the path gets a ``{"kind": "taper"}`` perturbation.

A cross-section becomes a polyline of at most ``points`` points (least squares on the knot positions and
heights, ends on the base at height 0), and knots that do not change it by more than ``SIMPLIFY_FRACTION``
of its depth are removed. Similar cross-sections (RMS difference of the width- and depth-normalized curves
below ``CLUSTER_RMS``) share one profile, scaled per path by ``width`` and ``depth``.

Profile offsets follow paths.json: texture units, positive to the **left** of the path's direction in UV
(v up), which in pixel coordinates (y down) is the direction ``(t_y, -t_x)`` for a tangent ``(t_x, t_y)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .centerline import sample as sample_field
from .fit import Seg

SIMPLIFY_FRACTION = 0.03
#: a profile's end knots reached through a knot below this fraction of its peak are trimmed.
TAIL_FRACTION = 0.08
#: a measured cross-section ends where it falls below this fraction of its peak.
EDGE_FRACTION = 0.05
#: a profile with more knots is taken only when its RMS error is below the best fit's times (1 + this)
MODEL_SLACK = 0.25
CLUSTER_RMS = 0.06
#: a path is tapered when its centre depth falls by at least this fraction of its maximum along it...
TAPER_DROP = 0.5
#: ...and a line explains the depth along it this well (coefficient of determination).
TAPER_R2 = 0.8
#: a taper scale below this at a path's end is 0 (the crack closes there).
TAPER_ZERO = 0.1
#: samples of a tapered path with a smaller scale are left out of its cross-section (blur dominates them).
TAPER_MIN_SCALE = 0.6
STEP = 0.25
#: the blur (px, Gaussian standard deviation) of a measured cross-section relative to the true profile:
#: the pixel footprint (variance 1/12) and bilinear sampling (1/6) together.
BLUR_PX = 0.5


@dataclass
class Taper:
    """Linear scale along a path: ``start`` at s = 0, ``end`` at s = L (max 1)."""

    start: float
    end: float


@dataclass
class Measured:
    """One path's measured cross-section (pixels across, texture units up, feature positive)."""

    offsets: np.ndarray  # (k,) px, positive to the left (UV)
    values: np.ndarray  # (k,) texture units, > 0 into the feature
    left: float  # px, where the section leaves the base on the right/left (left < right)
    right: float
    peak: float  # texture units
    taper: Taper | None
    samples: int
    #: the blur (px at scale 1) of the averaged section: BLUR_PX, divided by the mean scale of a taper
    blur: float = 0.5


def detect_taper(s: np.ndarray, depth: np.ndarray, min_length: float) -> Taper | None:
    """A linear taper of ``depth`` along arc length ``s`` (both ``(n,)``), or ``None``."""
    ok = np.isfinite(depth)
    s, depth = s[ok], depth[ok]
    if len(s) < 8 or s[-1] - s[0] < min_length:
        return None
    a = np.polyfit(s, depth, 1)
    pred = np.polyval(a, s)
    ss_tot = float(((depth - depth.mean()) ** 2).sum())
    if ss_tot <= 0:
        return None
    r2 = 1 - float(((depth - pred) ** 2).sum()) / ss_tot
    length = float(s[-1] - s[0])
    d0, d1 = float(np.polyval(a, s[0])), float(np.polyval(a, s[-1]))
    top = max(d0, d1)
    if top <= 0 or r2 < TAPER_R2 or abs(d1 - d0) < TAPER_DROP * top or length <= 0:
        return None
    a0, a1 = max(0.0, d0 / top), max(0.0, d1 / top)
    # a crack extended to where it closes ends at 0, up to the fit's noise
    return Taper(0.0 if a0 < TAPER_ZERO else a0, 0.0 if a1 < TAPER_ZERO else a1)


def zero_crossing(s: np.ndarray, depth: np.ndarray) -> tuple[float, float] | None:
    """Arc lengths at which a line fitted to ``depth(s)`` reaches 0 beyond each end (NaN where it does
    not), for extending a tapering crack to where it closes. The line is fitted with weights growing
    linearly toward the vanishing end, where the extrapolation is shortest."""
    ok = np.isfinite(depth)
    if ok.sum() < 8:
        return None
    s, depth = s[ok], depth[ok]
    a = np.polyfit(s, depth, 1)
    if abs(a[0]) < 1e-15:
        return None
    u = (s - s[0]) / max(s[-1] - s[0], 1e-9)
    b = np.polyfit(s, depth, 1, w=np.sqrt(u if a[0] < 0 else 1.0 - u) + 1e-3)
    if b[0] * a[0] > 0:
        a = b
    z = -a[1] / a[0]
    return (z, float("nan")) if a[0] > 0 else (float("nan"), z)


def path_samples(segs: list[Seg], spacing: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, unit tangents (both ``(n, 2)`` px) and arc lengths ``(n,)`` along fitted segments."""
    pts, tans, ss = [], [], []
    s0 = 0.0
    for seg in segs:
        length = seg.length()
        n = max(2, int(math.ceil(length / spacing)) + 1)
        t = np.linspace(0, 1, n)
        p = seg.at(t)
        if seg.ctrl is None:
            d = np.tile(seg.p1 - seg.p0, (n, 1))
        else:
            d = 2 * (1 - t)[:, None] * (seg.ctrl - seg.p0) + 2 * t[:, None] * (seg.p1 - seg.ctrl)
        d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        pts.append(p[:-1])
        tans.append(d[:-1])
        ss.append(s0 + cum[:-1])
        s0 += float(cum[-1])
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    last = segs[-1]
    end_t = (last.p1 - (last.ctrl if last.ctrl is not None else last.p0))
    end_t = end_t / max(np.linalg.norm(end_t), 1e-12)
    return (np.concatenate(pts + [last.p1[None]]), np.concatenate(tans + [end_t[None]]),
            np.concatenate(ss + [np.array([s0])]))


def measure(segs: list[Seg], residual: np.ndarray, sign: float, half_width: float,
            avoid: list[tuple[np.ndarray, float]], taper: bool = True) -> Measured | None:
    """Average cross-section of a path.

    ``residual (H, W)``: height minus base (texture units); ``sign``: -1 for grooves, +1 for ridges;
    ``half_width``: the mask's half-width (px); ``avoid``: ``(point, radius)`` discs (junctions, isolated
    ends) whose samples are left out.
    """
    p, t, s = path_samples(segs)
    if len(p) < 2:
        return None
    keep = np.ones(len(p), bool)
    for c, r in avoid:
        keep &= np.linalg.norm(p - c, axis=1) > r
    if keep.sum() < 3:  # a short path: take what there is
        keep[:] = True
    reach = STEP * math.ceil((2.5 * half_width + 3.0) / STEP)
    offs = np.linspace(-reach, reach, int(round(2 * reach / STEP)) + 1)
    n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    xy = p[:, None, :] + offs[None, :, None] * n[:, None, :]
    v = sign * sample_field(residual, xy)
    centre = np.abs(offs) <= max(1.0, 0.3 * half_width)
    # the square root of the cross-section's area is linear in the scale, and blur does not change it
    lin = np.sqrt(np.maximum(v, 0.0).sum(axis=1) * STEP)
    tp = detect_taper(s[keep], lin[keep], 6 * half_width) if taper else None
    sig = np.ones(len(p))
    if tp is not None:
        length = float(s[-1]) if s[-1] > 0 else 1.0
        sig = tp.start + (tp.end - tp.start) * s / length
        keep &= sig >= TAPER_MIN_SCALE
        if keep.sum() < 3:
            tp, sig, keep = None, np.ones(len(p)), np.ones(len(p), bool)
    rows = v[keep]
    sg = sig[keep]
    if tp is not None:  # rescale each sample to sigma = 1
        rows = np.stack([np.interp(offs * g, offs, r, left=0.0, right=0.0) / g for r, g in zip(rows, sg, strict=True)])
    prof = np.median(rows, axis=0)
    prof = prof - local_base(offs, prof, half_width)
    i0 = int(np.argmax(np.where(centre, prof, -np.inf)))
    peak = float(prof[i0])
    if not peak > 0:
        return None
    left, right = _extent(offs, prof, i0, EDGE_FRACTION * peak)
    blur = BLUR_PX / float(np.mean(sg)) if tp is not None else BLUR_PX
    return Measured(offs, prof, left, right, peak, tp, int(keep.sum()), blur)


def local_base(offs: np.ndarray, prof: np.ndarray, half_width: float) -> np.ndarray:
    """What is left of the base surface in a cross-section: the line through the medians of its two
    tails (beyond 1.6 half-widths + 1 px either side), zero where a tail is too short. The map-wide base
    estimate follows an uneven base only over its window; this takes out the rest at each path."""
    edge = 1.6 * half_width + 1.0
    left = offs < -edge
    right = offs > edge
    if left.sum() < 2 or right.sum() < 2:
        return np.zeros_like(prof)
    xl, yl = float(np.median(offs[left])), float(np.median(prof[left]))
    xr, yr = float(np.median(offs[right])), float(np.median(prof[right]))
    return yl + (yr - yl) * (offs - xl) / (xr - xl)


def _extent(offs: np.ndarray, prof: np.ndarray, i0: int, eps: float) -> tuple[float, float]:
    """Where the section around its peak ``i0`` falls to ``eps`` on either side (interpolated)."""
    lo = i0
    while lo > 0 and prof[lo - 1] > eps:
        lo -= 1
    hi = i0
    while hi < len(offs) - 1 and prof[hi + 1] > eps:
        hi += 1
    return _crossing(offs, prof, lo, -1, eps), _crossing(offs, prof, hi, +1, eps)


def _crossing(offs: np.ndarray, prof: np.ndarray, i: int, side: int, eps: float) -> float:
    j = i + side
    if j < 0 or j >= len(offs):
        return float(offs[i])
    a, b = prof[i], prof[j]
    f = (a - eps) / (a - b) if a != b else 0.0
    return float(offs[i] + f * (offs[j] - offs[i]))


def fit_polyline(x: np.ndarray, y: np.ndarray, left: float, right: float, points: int,
                 blur: float = 0.0) -> np.ndarray:
    """A polyline ``(k, 2)`` of at most ``points`` knots approximating ``y(x)`` (least squares), its ends
    at height 0 near ``left`` and ``right``; knots that change it little are removed.

    ``blur``: the standard deviation (units of ``x``) of the Gaussian the data were blurred with -- the
    pixel footprint and the bilinear sampling, about ``BLUR_PX`` px -- so the polyline fitted is the one
    that, blurred, matches the data: sharp V tips and walls come out sharp."""
    points = max(3, int(points))
    span = max(right - left, 1e-6)
    sel = (x >= left - 0.25 * span) & (x <= right + 0.25 * span)
    xs, ys = x[sel], y[sel]
    k = points - 2
    kx = left + span * (np.arange(1, k + 1) / (k + 1))
    kh = np.interp(kx, x, y)
    inc0 = np.diff(np.concatenate([[left], kx, [right]]))

    def unpack(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x0 = q[0]
        incs = np.exp(q[1 : k + 2])
        px = x0 + np.concatenate([[0.0], np.cumsum(incs)])
        ph = np.concatenate([[0.0], q[k + 2 :], [0.0]])
        return px, ph

    if blur > 0:
        step = min(blur / 3.0, span / 60.0)
        half = int(np.ceil(4 * blur / step))
        kern = np.exp(-0.5 * (np.arange(-half, half + 1) * step / blur) ** 2)
        kern /= kern.sum()
        fine = np.arange(xs.min() - (half + 2) * step, xs.max() + (half + 2) * step, step)

    def model(q: np.ndarray) -> np.ndarray:
        px, ph = unpack(q)
        if blur <= 0:
            return np.interp(xs, px, ph, left=0.0, right=0.0)
        return np.interp(xs, fine, np.convolve(np.interp(fine, px, ph, left=0.0, right=0.0), kern, mode="same"))

    def resid(q: np.ndarray) -> np.ndarray:
        return model(q) - ys

    if blur > 0:  # the blurred data's extent is wider than the polyline's by about a standard deviation
        inner = max(0.6 * span, span - 2 * blur)
        left, kx = left + 0.5 * (span - inner), left + 0.5 * (span - inner) + inner * (np.arange(1, k + 1) / (k + 1))
        inc0 = np.diff(np.concatenate([[left], kx, [left + inner]]))
        kh = np.interp(kx, x, y) * 1.05
    q0 = np.concatenate([[left], np.log(np.maximum(inc0, 1e-3 * span)), kh])
    ymax = max(float(np.max(np.abs(ys))), 1e-30)
    lo_b = np.concatenate([[left - span], np.full(k + 1, np.log(1e-4 * span)), np.full(k, -2 * ymax)])
    hi_b = np.concatenate([[right], np.full(k + 1, np.log(2 * span)), np.full(k, 2 * ymax)])
    q0 = np.clip(q0, lo_b + 1e-12 * np.abs(lo_b), hi_b - 1e-12 * np.abs(hi_b))
    try:
        sol = least_squares(resid, q0, bounds=(lo_b, hi_b), method="trf", max_nfev=40 * len(q0), x_scale="jac",
                            ftol=1e-6, xtol=1e-6)
        px, ph = unpack(sol.x)
    except ValueError:
        px, ph = unpack(q0)
    px = np.clip(px, x.min(), x.max())
    pts = np.stack([px, ph], axis=1)
    pts = pts[np.concatenate([[True], np.diff(px) > 1e-9])] if len(pts) > 2 else pts
    if len(pts) < 3 or not np.any(np.abs(pts[:, 1]) > 0):
        return np.array([[left, 0.0], [0.5 * (left + right), float(np.max(y))], [right, 0.0]])
    pts[0, 1] = pts[-1, 1] = 0.0
    pts = trim_tails(pts, TAIL_FRACTION)
    return simplify(pts, SIMPLIFY_FRACTION * float(np.max(np.abs(pts[:, 1]))))


def trim_tails(pts: np.ndarray, fraction: float) -> np.ndarray:
    """Drop end knots reached through a knot lower than ``fraction`` of the peak: a near-flat tail is
    the base estimate's error beside the feature, not its profile; the new end goes on the base."""
    pts = pts.copy()
    peak = float(np.max(np.abs(pts[:, 1])))
    while len(pts) > 3 and abs(pts[1, 1]) < fraction * peak:
        pts = pts[1:]
        pts[0, 1] = 0.0
    while len(pts) > 3 and abs(pts[-2, 1]) < fraction * peak:
        pts = pts[:-1]
        pts[-1, 1] = 0.0
    return pts


def simplify(pts: np.ndarray, tol: float) -> np.ndarray:
    """Remove interior knots whose removal moves the polyline by at most ``tol`` (vertically)."""
    pts = pts.copy()
    changed = True
    while changed and len(pts) > 3:
        changed = False
        best, best_i = None, -1
        for i in range(1, len(pts) - 1):
            a, b, c = pts[i - 1], pts[i], pts[i + 1]
            if c[0] - a[0] <= 1e-12:
                dev = abs(b[1] - a[1])
            else:
                dev = abs(b[1] - (a[1] + (b[0] - a[0]) / (c[0] - a[0]) * (c[1] - a[1])))
            if best is None or dev < best:
                best, best_i = dev, i
        if best is not None and best <= tol:
            pts = np.delete(pts, best_i, axis=0)
            changed = True
    return pts


@dataclass
class Cluster:
    """Paths sharing one profile: ``shape`` is the mean normalized curve on ``GRID``."""

    members: list[int]
    shape: np.ndarray
    sign: float


GRID = np.linspace(-2.0, 2.0, 161)


#: shrinkage of a path's width and depth toward its sign's typical value: a path measured on n samples
#: (px along it) moves by SHRINK_SAMPLES / (n + SHRINK_SAMPLES) of the way, if within SHRINK_GATE of it
SHRINK_SAMPLES = 48
SHRINK_GATE = 0.15


def shrink(values: list[float], samples: list[int], signs: list[float]) -> list[float]:
    """Widths (or depths) of short paths, pulled toward the sample-weighted median of the paths of the
    same sign. A short brick joint between two junctions keeps few cross-sections, and its own stretch of
    a noisy, uneven base biases them (the spread of the sections does not show a bias, so the weight is
    by length, a prior worth ``SHRINK_SAMPLES`` px of path). Values further than ``SHRINK_GATE`` from the
    median are real differences and stay; within it, short paths' real differences are flattened too (a
    48 px path keeps half of its difference)."""
    out = list(values)
    for sign in set(signs):
        idx = [i for i, s in enumerate(signs) if s == sign]
        if len(idx) < 3:
            continue
        v = np.array([values[i] for i in idx])
        n = np.array([max(samples[i], 1) for i in idx], dtype=float)
        order = np.argsort(v)
        cum = np.cumsum(n[order])
        ref = float(v[order][np.searchsorted(cum, 0.5 * cum[-1])])
        for i in idx:
            if ref > 0 and abs(values[i] / ref - 1.0) < SHRINK_GATE:
                k = SHRINK_SAMPLES / (max(samples[i], 1) + SHRINK_SAMPLES)
                out[i] = values[i] + k * (ref - values[i])
    return out


def equivalent_width(m: Measured) -> float:
    """The section's area over its peak (px): proportional to the width among sections of one shape, and
    robust to noise and blur, unlike the extent (a V's is half its width, a box's its width)."""
    inside = (m.offsets >= m.left - 1.0) & (m.offsets <= m.right + 1.0)
    area = float(np.maximum(m.values[inside], 0.0).sum()) * float(m.offsets[1] - m.offsets[0])
    return max(area / m.peak, 1e-6)


def normalized(m: Measured) -> tuple[np.ndarray, float, float]:
    """``(curve on GRID, width px, peak)``: offsets divided by the :func:`equivalent_width`, values by
    the peak."""
    width = equivalent_width(m)
    return np.interp(GRID * width, m.offsets, m.values, left=0.0, right=0.0) / m.peak, width, m.peak


def cluster(shapes: list[np.ndarray], signs: list[float], threshold: float = CLUSTER_RMS) -> list[Cluster]:
    """Leader clustering of normalized curves (same sign only), in order of input."""
    out: list[Cluster] = []
    for i, (c, sg) in enumerate(zip(shapes, signs, strict=True)):
        best, best_d = None, threshold
        for cl in out:
            if cl.sign != sg:
                continue
            support = (np.abs(cl.shape) > 0.01) | (np.abs(c) > 0.01)
            d = float(np.sqrt(np.mean((cl.shape - c)[support] ** 2))) if support.any() else 0.0
            if d <= best_d:
                best, best_d = cl, d
        if best is None:
            out.append(Cluster([i], c.copy(), sg))
        else:
            best.members.append(i)
            best.shape = np.mean([shapes[j] for j in best.members], axis=0)
    return out


def cluster_profile(cl: Cluster, points: int, blur: float = 0.0) -> np.ndarray:
    """The shared profile of a cluster in normalized units (offset / width, height / peak), feature
    positive: a polyline with ends at 0, of the fewest points (3 up to ``points``) whose fit is within
    ``MODEL_SLACK`` of the best (extra knots only where the shape needs them, not for noise in the tails)."""
    y = cl.shape
    left, right = _extent(GRID, y, int(np.argmax(y)), EDGE_FRACTION)
    fits = [fit_polyline(GRID, y, left, right, n, blur) for n in range(3, max(3, int(points)) + 1)]
    errs = [polyline_rms(f, GRID, y, blur) for f in fits]
    best = min(errs)
    return next(f for f, e in zip(fits, errs, strict=True) if e <= best * (1 + MODEL_SLACK) + 0.004)


def polyline_rms(pts: np.ndarray, x: np.ndarray, y: np.ndarray, blur: float = 0.0) -> float:
    """RMS difference between the (blurred) polyline and ``y(x)`` where either is non-zero."""
    model = np.interp(x, pts[:, 0], pts[:, 1], left=0.0, right=0.0)
    if blur > 0:
        step = float(x[1] - x[0])
        half = int(np.ceil(4 * blur / step))
        kern = np.exp(-0.5 * (np.arange(-half, half + 1) * step / blur) ** 2)
        model = np.convolve(model, kern / kern.sum(), mode="same")
    support = (np.abs(model) > 0.01) | (np.abs(y) > 0.01)
    return float(np.sqrt(np.mean((model - y)[support] ** 2))) if support.any() else 0.0
