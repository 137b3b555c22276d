"""Coverage: which grid cells each element's extended footprint touches (paper §4.3).

The footprint of an element is every point within ``r`` of its curve (``r`` = half-width + margin). The
paper rasterizes bounding quads with depth peeling; here the same lists come from an exact, vectorized
test of each cell rectangle against the element's chords, which is conservative for quadratics (the chord
error is added to ``r``).

Cells are indexed ``(i, j)`` with ``i`` along u and ``j`` along v (v up); the flat index is ``j * nu + i``.
"""

from __future__ import annotations

import math

import numpy as np

from . import tolerances as tol


def chords(p: np.ndarray, quad: np.ndarray, max_err: np.ndarray | float = np.inf) -> tuple[np.ndarray, ...]:
    """Split elements into chords.

    Parameters
    ----------
    p : (n, 3, 2) float, control points (lines: ``p[:, 1]`` unused).
    quad : (n,) bool.
    max_err : float or (n,) float, the largest allowed distance between a quadratic and its chords; each
        quadratic gets at least ``COVERAGE_CHORDS`` chords and as many more as that bound needs (≤ 1024).

    Returns
    -------
    a, b : (m, 2) float, chord ends; err : (m,) float, bound on the curve's distance from its chord;
    owner : (m,) int, element of each chord.
    """
    lines = np.nonzero(~quad)[0]
    quads = np.nonzero(quad)[0]
    a = [p[lines, 0]]
    b = [p[lines, 2]]
    err = [np.zeros(len(lines))]
    owner = [lines]
    if len(quads):
        q = p[quads]
        # chord error of a quadratic piece of parameter length h: |B''| h^2 / 8, with B'' = 2 (p0 - 2 p1 + p2)
        curv = np.hypot(*(q[:, 0] - 2 * q[:, 1] + q[:, 2]).T) * 2 / 8
        bound = np.broadcast_to(np.asarray(max_err, dtype=np.float64), (len(p),))[quads]
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.ceil(np.sqrt(np.where(bound > 0, curv / bound, np.inf)))
        k = np.clip(np.nan_to_num(need, nan=1.0, posinf=1024.0), tol.COVERAGE_CHORDS, 1024).astype(np.int64)
        own = np.repeat(np.arange(len(quads)), k)
        idx = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
        t0 = idx / k[own]
        t1 = (idx + 1) / k[own]

        def at(t):
            qq = q[own]
            return ((1 - t)[:, None] ** 2 * qq[:, 0] + (2 * (1 - t) * t)[:, None] * qq[:, 1]
                    + (t**2)[:, None] * qq[:, 2])

        a.append(at(t0))
        b.append(at(t1))
        err.append(curv[own] / k[own] ** 2)
        owner.append(quads[own])
    return np.concatenate(a), np.concatenate(b), np.concatenate(err), np.concatenate(owner)


def rect_segment_distance(
    x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """Exact distance between axis-aligned rectangles ``[x0,x1]×[y0,y1]`` and segments ``a→b`` (all (k,...))."""

    def pt_rect(px, py):
        dx = np.maximum(np.maximum(x0 - px, 0.0), px - x1)
        dy = np.maximum(np.maximum(y0 - py, 0.0), py - y1)
        return np.hypot(dx, dy)

    def pt_seg(px, py):
        d = b - a
        den = np.maximum((d * d).sum(-1), 1e-300)
        t = np.clip(((px - a[:, 0]) * d[:, 0] + (py - a[:, 1]) * d[:, 1]) / den, 0.0, 1.0)
        return np.hypot(a[:, 0] + t * d[:, 0] - px, a[:, 1] + t * d[:, 1] - py)

    dist = np.minimum(pt_rect(a[:, 0], a[:, 1]), pt_rect(b[:, 0], b[:, 1]))
    for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        dist = np.minimum(dist, pt_seg(cx, cy))
    # separating axes: x, y and the segment's normal; all overlapping means they intersect
    ox = (np.minimum(a[:, 0], b[:, 0]) <= x1) & (np.maximum(a[:, 0], b[:, 0]) >= x0)
    oy = (np.minimum(a[:, 1], b[:, 1]) <= y1) & (np.maximum(a[:, 1], b[:, 1]) >= y0)
    nx, ny = -(b[:, 1] - a[:, 1]), b[:, 0] - a[:, 0]
    c = nx * a[:, 0] + ny * a[:, 1]
    pr = np.stack([nx * x0 + ny * y0, nx * x1 + ny * y0, nx * x0 + ny * y1, nx * x1 + ny * y1])
    on = (pr.min(0) <= c) & (pr.max(0) >= c)
    return np.where(ox & oy & on, 0.0, dist)


def _within(
    x0: np.ndarray, y0: np.ndarray, cu: float, cv: float, rep: np.ndarray, piece: tuple[np.ndarray, ...],
    a: np.ndarray, b: np.ndarray, radius: np.ndarray,
) -> np.ndarray:
    """``rect_segment_distance(x0, y0, x0 + cu, y0 + cv, a[rep], b[rep]) <= radius[rep]``, decided by cheap
    bounds where they are clear and by that function only in a thin band around the radius (the bounds
    err by ~1e-15; the band is 1e-9). ``piece`` holds ``a``'s coordinates, ``b - a`` and ``|b - a|²``.

    Upper bound: the distance from the cell to the segment's point closest to the cell's centre.
    Lower bound: the larger of the distances from the cell to the segment's line and to its box.
    """
    band = 1e-9
    pax, pay, pdx, pdy, pden = piece
    ax, ay, dx, dy, den = pax[rep], pay[rep], pdx[rep], pdy[rep], pden[rep]
    rb = radius[rep] - band
    cx, cy = x0 + 0.5 * cu, y0 + 0.5 * cv
    t = ((cx - ax) * dx + (cy - ay) * dy) / np.maximum(den, 1e-300)
    np.clip(t, 0.0, 1.0, out=t)
    ux = np.abs(ax + t * dx - cx) - 0.5 * cu
    uy = np.abs(ay + t * dy - cy) - 0.5 * cv
    np.maximum(ux, 0.0, out=ux)
    np.maximum(uy, 0.0, out=uy)
    keep = (ux * ux + uy * uy <= rb * np.abs(rb)) & (rb >= 0)
    rest = np.flatnonzero(~keep)
    if len(rest) == 0:
        return keep
    ax, ay, dx, dy, den = ax[rest], ay[rest], dx[rest], dy[rest], den[rest]
    bx, by = ax + dx, ay + dy
    rx0, ry0 = x0[rest], y0[rest]
    rx1, ry1 = rx0 + cu, ry0 + cv
    gx = np.maximum(np.maximum(np.minimum(ax, bx) - rx1, rx0 - np.maximum(ax, bx)), 0.0)
    gy = np.maximum(np.maximum(np.minimum(ay, by) - ry1, ry0 - np.maximum(ay, by)), 0.0)
    lb = np.hypot(gx, gy)
    L = np.sqrt(den)
    with np.errstate(divide="ignore", invalid="ignore"):
        line = (np.abs((rx0 + 0.5 * cu - ax) * dy - (ry0 + 0.5 * cv - ay) * dx)
                - 0.5 * (np.abs(dy) * cu + np.abs(dx) * cv)) / L
    lb = np.where(L > 0, np.maximum(lb, np.nan_to_num(line, nan=0.0, posinf=0.0, neginf=0.0)), lb)
    unsure = rest[lb <= radius[rep[rest]] + band]
    if len(unsure):
        x, y, k = x0[unsure], y0[unsure], rep[unsure]
        d = rect_segment_distance(x, y, x + cu, y + cv, a[k], b[k])
        keep[unsure] = d <= radius[k]
    return keep


def cover(
    a: np.ndarray, b: np.ndarray, radius: np.ndarray, owner: np.ndarray, nu: int, nv: int
) -> tuple[np.ndarray, np.ndarray]:
    """All ``(cell, owner)`` pairs whose cell lies within ``radius`` of segment ``a→b``.

    Segments may have zero length (disks). Returns two (k,) int arrays, unique pairs, sorted by cell
    then owner. UV outside [0,1]^2 is clipped to the grid (cells outside do not exist).
    """
    if len(a) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    cu, cv = 1.0 / nu, 1.0 / nv
    # split long segments so each bounding box stays small
    length = np.hypot(*(b - a).T)
    pieces = np.maximum(1, np.ceil(length / (2.0 * max(cu, cv))).astype(np.int64))
    idx = np.repeat(np.arange(len(a)), pieces)
    k = np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t0 = (k / pieces[idx])[:, None]
    t1 = ((k + 1) / pieces[idx])[:, None]
    sa = a[idx] + t0 * (b[idx] - a[idx])
    sb = a[idx] + t1 * (b[idx] - a[idx])
    r = radius[idx]
    own = owner[idx]
    lo = np.minimum(sa, sb) - r[:, None]
    hi = np.maximum(sa, sb) + r[:, None]
    i0 = np.clip(np.floor(lo[:, 0] / cu).astype(np.int64), 0, nu - 1)
    i1 = np.clip(np.floor(hi[:, 0] / cu).astype(np.int64), 0, nu - 1)
    j0 = np.clip(np.floor(lo[:, 1] / cv).astype(np.int64), 0, nv - 1)
    j1 = np.clip(np.floor(hi[:, 1] / cv).astype(np.int64), 0, nv - 1)
    outside = (hi[:, 0] < 0) | (lo[:, 0] > 1) | (hi[:, 1] < 0) | (lo[:, 1] > 1)
    wi = np.where(outside, 0, i1 - i0 + 1)
    wj = np.where(outside, 0, j1 - j0 + 1)
    cnt = wi * wj
    total = int(cnt.sum())
    out_cells: list[np.ndarray] = []
    out_owner: list[np.ndarray] = []
    dxy = sb - sa
    piece = (sa[:, 0].copy(), sa[:, 1].copy(), dxy[:, 0].copy(), dxy[:, 1].copy(),
             dxy[:, 0] * dxy[:, 0] + dxy[:, 1] * dxy[:, 1])
    # process in batches to bound memory
    order = np.arange(len(cnt))
    starts = np.cumsum(cnt) - cnt
    batch = 2_000_000
    s = 0
    while s < len(order):
        e = int(np.searchsorted(starts, starts[s] + batch, side="left"))
        e = max(e, s + 1)
        sel = order[s:e]
        c = cnt[sel]
        if c.sum() == 0:
            s = e
            continue
        rep = np.repeat(sel, c)
        local = np.arange(c.sum()) - np.repeat(np.cumsum(c) - c, c)
        w = wi[rep]
        row = local // w
        ii = i0[rep] + (local - row * w)
        jj = j0[rep] + row
        keep = _within(ii * cu, jj * cv, cu, cv, rep, piece, sa, sb, r)
        out_cells.append((jj * nu + ii)[keep])
        out_owner.append(own[rep[keep]])
        s = e
    del total
    cells = np.concatenate(out_cells) if out_cells else np.zeros(0, dtype=np.int64)
    owners = np.concatenate(out_owner) if out_owner else np.zeros(0, dtype=np.int64)
    if not len(cells):  # candidate cells, none of them within reach (a piece that only grazes the tile)
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    m = int(owner.max()) + 1
    key = cells * m + owners
    key.sort()
    key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return key // m, key % m


def auto_resolution(extent: np.ndarray, lengths: np.ndarray) -> int:
    """Grid size so a cell is about the average feature width (paper §4.2, §7), in [2, 1024].

    The average is weighted by element length so long features count more than tiny pieces.
    """
    if len(extent) == 0 or float(lengths.sum()) <= 0:
        return 2
    width = float(np.average(2.0 * extent, weights=np.maximum(lengths, 1e-12)))
    return int(min(1024, max(2, math.ceil(1.0 / max(width, 1e-9)))))
