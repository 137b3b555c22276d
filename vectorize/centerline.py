"""Step 2b: sub-pixel centrelines, junction and end positions, and through-paths at junctions.

From the skeleton graph (:mod:`.skeleton`) to **chains**: the point sequences the fitter turns into paths.

- Every skeleton pixel is moved along its normal to the centroid of the feature's depth across it
  (the depth above ``CENTROID_LEVEL`` of its local maximum: exact for a symmetric profile, wherever the
  centreline lies between pixel centres), twice, then smoothed and resampled every pixel.
- Points within the reach of a junction (``JUNCTION_REACH`` half-widths, where the other branches pull the
  centroid) are dropped; the junction itself is placed at the least-squares intersection of its branches'
  tangent lines.
- At each junction the branches that continue straight through (direction change below
  ``THROUGH_ANGLE_DEG``) are paired greedily, best first, into one through chain; an unpaired branch
  ends on the junction. A T becomes one through chain and one chain ending on it, an X two through chains.
- An isolated end is placed where the cap of ``docs/geometry.md`` starts: the centre depth falls to half at
  ``x50`` beyond it, ``x50`` the lateral offset at which the cross-section falls to half. An end that
  runs into the image border is extended onto it and left open (no cap), as at a UV seam.

Coordinates are pixels, ``(x, y)`` with ``x = col + 0.5``, ``y = row + 0.5`` (y down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .skeleton import Graph

CENTROID_LEVEL = 0.3
JUNCTION_REACH = 1.5
THROUGH_ANGLE_DEG = 30.0
#: skeleton points refined together (memory: points x samples across)
REFINE_BATCH = 20000


@dataclass
class Chain:
    """A path to be fitted: ``points (n, 2) float`` px from its start to its end (both ends fixed).

    ``start_node``/``end_node``: graph node ids (``None`` for a closed chain); ``through``: ids of the
    junctions it passes straight through; ``open_start``/``open_end``: the end runs off the image (no
    cap); ``half_width``: the mask's median half-width along it (px).
    """

    points: np.ndarray
    start_node: int | None
    end_node: int | None
    closed: bool = False
    through: list[int] = field(default_factory=list)
    open_start: bool = False
    open_end: bool = False
    half_width: float = 1.0
    #: per point: depth at the centreline (texture units, positive into the feature)
    depth: np.ndarray | None = None
    #: per point: the cross-section's area (texture units x px); its square root is linear in a taper
    area: np.ndarray | None = None
    #: lateral offset (px) at which the cross-section falls to half its centre depth
    x50: float = float("nan")

    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


def sample(field_: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``field_ (H, W)`` at pixel coordinates ``xy (..., 2)`` (x, y); edge-clamped."""
    coords = np.stack([xy[..., 1] - 0.5, xy[..., 0] - 0.5])
    return ndimage.map_coordinates(field_, coords.reshape(2, -1), order=1, mode="nearest").reshape(xy.shape[:-1])


def _tangents(p: np.ndarray, k: int = 3, lo: np.ndarray | None = None, hi: np.ndarray | None = None) -> np.ndarray:
    """Unit tangents by central differences over ``k`` points, within each chain ``[lo, hi]`` (per point
    index bounds; the whole array when not given)."""
    if len(p) < 2:
        return np.tile([1.0, 0.0], (len(p), 1))
    idx = np.arange(len(p))
    lo = np.zeros(len(p), int) if lo is None else lo
    hi = np.full(len(p), len(p) - 1) if hi is None else hi
    a = p[np.minimum(idx + k, hi)] - p[np.maximum(idx - k, lo)]
    n = np.linalg.norm(a, axis=1, keepdims=True)
    return np.where(n > 1e-9, a / np.maximum(n, 1e-9), np.array([1.0, 0.0]))


def refine(points: np.ndarray, depth: np.ndarray, half: np.ndarray, iterations: int = 2,
           bounds: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, ...]:
    """Move each point ``(n, 2)`` px to the depth centroid across the feature.

    ``depth`` ``(H, W)``: positive into the feature; ``half``: per point half-width estimate (px);
    ``bounds``: per point, the first and last index of its chain, when ``points`` holds several chains.
    Returns ``(points, centre_depth, x50, area)``: refined points, the depth at each, the half-depth
    lateral offset of the cross-section (px, NaN where it was not found), and the cross-section's area
    (depth x px; blur does not change it, and its square root is linear in a taper's scale).
    """
    p = points.astype(float).copy()
    if len(p) == 0:
        return p, np.zeros(0), np.zeros(0), np.zeros(0)
    reach = 0.5 * math.ceil(2.0 * float(np.clip(np.max(half) * 1.6 + 2.0, 3.0, 40.0)))
    offs = np.linspace(-reach, reach, int(round(4 * reach)) + 1)
    centre = len(offs) // 2
    lim = half[:, None] * 1.6 + 2.0
    lo, hi = bounds if bounds is not None else (None, None)
    for _ in range(iterations):
        t = _tangents(p, 3, lo, hi)
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        xy = p[:, None, :] + offs[None, :, None] * n[:, None, :]
        d = sample(depth, xy)
        d = np.where(np.abs(offs)[None, :] <= lim, d, 0.0)
        shift = _centroid(d, offs, centre)
        p = p + np.clip(shift, -lim[:, 0] * 0.6, lim[:, 0] * 0.6)[:, None] * n
    t = _tangents(p, 3, lo, hi)
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    xy = p[:, None, :] + offs[None, :, None] * n[:, None, :]
    d = np.where(np.abs(offs)[None, :] <= lim, sample(depth, xy), 0.0)
    cdep = d[:, centre]
    x50 = _half_offset(d, offs, centre)
    area = np.maximum(d, 0.0).sum(axis=1) * (offs[1] - offs[0])
    return p, cdep, x50, area


def _run(d: np.ndarray, centre: int, level: np.ndarray) -> np.ndarray:
    """Mask of the contiguous run of ``d > level`` that contains the centre sample (per row)."""
    above = d > level[:, None]
    n = d.shape[1]
    left = np.cumprod(above[:, centre::-1], axis=1)[:, ::-1]
    right = np.cumprod(above[:, centre:], axis=1)
    out = np.zeros_like(above)
    out[:, : centre + 1] = left
    out[:, centre:] |= right.astype(bool)
    return out[:, :n].astype(bool)


def _centroid(d: np.ndarray, offs: np.ndarray, centre: int) -> np.ndarray:
    # the run is seeded at the best sample near the centre, so a point half a pixel off still finds its peak
    near = np.abs(offs) <= 1.5
    seed = np.where(near)[0][np.argmax(d[:, near], axis=1)]
    peak = d[np.arange(len(d)), seed]
    rolled = _shift_rows(d, seed - centre)
    level = CENTROID_LEVEL * np.maximum(peak, 1e-30)
    run = _run(rolled, centre, level)
    w = np.where(run, rolled - level[:, None], 0.0)
    local = offs[None, :]
    s = w.sum(axis=1)
    c = np.where(s > 0, (w * local).sum(axis=1) / np.maximum(s, 1e-30), 0.0)
    return c + offs[seed]


def _shift_rows(d: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Row ``i`` of the result is row ``i`` of ``d`` shifted left by ``k[i]`` (zero fill)."""
    n = d.shape[1]
    idx = np.arange(n)[None, :] + k[:, None]
    ok = (idx >= 0) & (idx < n)
    return np.where(ok, np.take_along_axis(d, np.clip(idx, 0, n - 1), axis=1), 0.0)


def _half_offset(d: np.ndarray, offs: np.ndarray, centre: int) -> np.ndarray:
    """Mean |offset| at which each row falls to half its centre value (linear interpolation)."""
    half = 0.5 * d[:, centre]
    out = np.full(len(d), np.nan)
    res = []
    for side in (1, -1):
        seq = d[:, centre::side] if side == 1 else d[:, centre::-1]
        o = np.abs(offs[centre::1]) if side == 1 else np.abs(offs[centre::-1])
        below = seq < half[:, None]
        first = np.argmax(below, axis=1)
        found = below[np.arange(len(d)), first] & (first > 0)
        i1 = np.maximum(first, 1)
        a, b = seq[np.arange(len(d)), i1 - 1], seq[np.arange(len(d)), i1]
        frac = np.where(a - b > 0, (a - half) / np.maximum(a - b, 1e-30), 0.0)
        res.append(np.where(found, o[i1 - 1] + frac * (o[i1] - o[i1 - 1]), np.nan))
    both = np.stack(res)
    ok = np.isfinite(both).all(axis=0)
    out[ok] = both[:, ok].mean(axis=0)
    return out


def _smooth_resample(p: np.ndarray, sigma: float = 1.5, step: float = 1.0, closed: bool = False) -> np.ndarray:
    if len(p) >= 3:
        mode = "wrap" if closed else "nearest"
        p = np.stack([ndimage.gaussian_filter1d(p[:, k], sigma, mode=mode) for k in range(2)], axis=1)
    if len(p) < 2:
        return p
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if s[-1] <= step:
        return p[[0, -1]]
    n = max(2, int(round(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])], axis=1)


def _line_fit(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = pts.mean(axis=0)
    if len(pts) < 2:
        return c, np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(pts - c)
    return c, vt[0]


def build_chains(g: Graph, depth: np.ndarray, shape: tuple[int, int]) -> list[Chain]:
    """Refine the graph's edges and join them into chains (see the module docstring).

    ``depth`` ``(H, W)``: the smoothed residual signed so that the features are positive.
    """
    hwf = g.half_width
    junctions = {n for n in g.nodes if g.degree(n) >= 3}
    node_hw = {n: max(1.0, g.node_half_width(n)) for n in g.nodes}
    # --- refine every edge's points ---------------------------------------------------------------
    ref: dict[int, np.ndarray] = {}
    refined_depth: dict[int, np.ndarray] = {}
    refined_area: dict[int, np.ndarray] = {}
    x50s: dict[int, np.ndarray] = {}
    hw_edge: dict[int, float] = {}
    edges = list(g.edges.values())
    xys, hws = [], []
    for e in edges:
        px = e.pixels.astype(float)
        xys.append(np.stack([px[:, 1] + 0.5, px[:, 0] + 0.5], axis=1) if len(px) else np.zeros((0, 2)))
        hws.append(hwf[e.pixels[:, 0], e.pixels[:, 1]] if len(px) else np.zeros(0))
    # all edges at once (bounded batches keep the samples' memory small)
    parts: list[tuple[np.ndarray, ...]] = []
    i = 0
    while i < len(edges):
        j, n = i, 0
        while j < len(edges) and (n == 0 or n + len(xys[j]) <= REFINE_BATCH):
            n += len(xys[j])
            j += 1
        lo, hi, start = [], [], 0
        for xy in xys[i:j]:
            lo.append(np.full(len(xy), start))
            hi.append(np.full(len(xy), start + len(xy) - 1))
            start += len(xy)
        parts.append(refine(np.concatenate(xys[i:j]), depth, np.maximum(np.concatenate(hws[i:j]), 1.0),
                            bounds=(np.concatenate(lo).astype(int), np.concatenate(hi).astype(int))))
        i = j
    allp, allc, allx, alla = (np.concatenate([q[k] for q in parts]) if parts else np.zeros((0, 2) if k == 0
                              else 0) for k in range(4))
    start = 0
    for e, xy, hw in zip(edges, xys, hws, strict=True):
        sl = slice(start, start + len(xy))
        start += len(xy)
        p, cd, x50, ar = allp[sl], allc[sl], allx[sl], alla[sl]
        hw_edge[e.id] = float(np.median(hw)) if len(hw) else 1.0
        keep = np.ones(len(xy), bool)
        for nid in (e.a, e.b):
            if nid in junctions and len(xy):
                r = JUNCTION_REACH * node_hw[nid] + 1.5
                keep &= np.linalg.norm(xy - g.nodes[nid].xy, axis=1) > r
        p, cd, x50, ar = p[keep], cd[keep], x50[keep], ar[keep]
        closed = e.a == e.b and e.a not in junctions
        ps = _smooth_resample(p, closed=closed) if len(p) >= 2 else p
        ref[e.id] = ps
        refined_depth[e.id] = np.interp(np.linspace(0, 1, len(ps)), np.linspace(0, 1, max(len(cd), 1)),
                                        cd if len(cd) else np.zeros(1))
        refined_area[e.id] = np.interp(np.linspace(0, 1, len(ps)), np.linspace(0, 1, max(len(ar), 1)),
                                       ar if len(ar) else np.zeros(1))
        x50s[e.id] = x50
    # --- junction positions -------------------------------------------------------------------------
    branch_dir: dict[tuple[int, int], np.ndarray] = {}  # (edge, side) -> direction away from the node
    for nid in junctions:
        lines = []
        for eid in g.incident(nid):
            e = g.edges[eid]
            for side, end in ((0, e.a), (1, e.b)):
                if end != nid:
                    continue
                pts = ref[eid] if side == 0 else ref[eid][::-1]
                if len(pts) == 0:
                    continue
                s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
                seg = pts[s <= max(4.0, 3.0 * node_hw[nid])]
                c, d = _line_fit(seg if len(seg) >= 2 else pts[:2])
                if d @ (pts[min(len(pts) - 1, len(seg))] - g.nodes[nid].xy) < 0:
                    d = -d
                if len(pts) == 1:
                    d = pts[0] - g.nodes[nid].xy
                    d = d / max(np.linalg.norm(d), 1e-9)
                branch_dir[(eid, side)] = d
                lines.append((c, d))
        if len(lines) >= 2:
            m = np.zeros((2, 2))
            v = np.zeros(2)
            for c, d in lines:
                q = np.eye(2) - np.outer(d, d)
                m += q
                v += q @ c
            if np.linalg.eigvalsh(m)[0] > 0.05 * len(lines):
                j = np.linalg.solve(m, v)
                if np.linalg.norm(j - g.nodes[nid].xy) <= 2.0 * node_hw[nid] + 2.0:
                    g.nodes[nid].xy = j
    # --- through pairing ---------------------------------------------------------------------------
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    cos_max = math.cos(math.radians(THROUGH_ANGLE_DEG))
    by_node: dict[int, list[tuple[int, int]]] = {}
    for key in branch_dir:
        e = g.edges[key[0]]
        by_node.setdefault(e.a if key[1] == 0 else e.b, []).append(key)
    for nid in junctions:
        ends = by_node.get(nid, [])
        cand = []
        for i, a in enumerate(ends):
            for b in ends[i + 1 :]:
                c = float(-branch_dir[a] @ branch_dir[b])
                if c >= cos_max and a[0] != b[0]:
                    cand.append((-c, a, b))
        for _, a, b in sorted(cand):
            if a not in partner and b not in partner:
                partner[a], partner[b] = b, a
    # --- chains --------------------------------------------------------------------------------------
    used: set[int] = set()
    chains: list[Chain] = []

    def follow(eid: int, side: int) -> Chain:
        pts, deps, nodes, hws, xs, ars = [], [], [], [], [], []
        start = g.edges[eid].a if side == 0 else g.edges[eid].b
        first = start
        closed = False
        while True:
            used.add(eid)
            e = g.edges[eid]
            p = ref[eid] if side == 0 else ref[eid][::-1]
            dd = refined_depth[eid] if side == 0 else refined_depth[eid][::-1]
            pts.append(p)
            deps.append(dd)
            ars.append(refined_area[eid] if side == 0 else refined_area[eid][::-1])
            hws.append(hw_edge[eid])
            xs.append(x50s[eid])
            other = e.b if side == 0 else e.a
            nxt = partner.get((eid, 1 - side))
            if nxt is None or nxt[0] in used:
                closed = nxt is not None and other == first and nxt[0] in used
                end = other
                break
            nodes.append(other)
            pts.append(g.nodes[other].xy[None, :])
            deps.append(np.full(1, np.nan))
            ars.append(np.full(1, np.nan))
            eid, side = nxt
        allp = np.concatenate([q for q in pts if len(q)]) if any(len(q) for q in pts) else np.zeros((0, 2))
        alld = np.concatenate([q for q in deps if len(q)]) if allp.size else np.zeros(0)
        alla = np.concatenate([q for q in ars if len(q)]) if allp.size else np.zeros(0)
        xv = np.concatenate(xs)
        xv = xv[np.isfinite(xv)]
        x50 = float(np.median(xv)) if len(xv) else float("nan")
        if closed:
            return Chain(allp, None, None, True, nodes + [first], half_width=float(np.median(hws)), depth=alld,
                         x50=x50, area=alla)
        sp, ep = g.nodes[first].xy, g.nodes[end].xy
        if first not in junctions:
            sp = allp[0] if len(allp) else sp
        if end not in junctions:
            ep = allp[-1] if len(allp) else ep
        allp = np.concatenate([sp[None], allp, ep[None]])
        alld = np.concatenate([[np.nan], alld, [np.nan]])
        alla = np.concatenate([[np.nan], alla, [np.nan]])
        return Chain(allp, first, end, False, nodes, half_width=float(np.median(hws)), depth=alld, x50=x50,
                     area=alla)

    for eid, e in g.edges.items():
        for side, nid in ((0, e.a), (1, e.b)):
            if eid in used or (eid, side) in partner:
                continue
            if nid in junctions or g.degree(nid) == 1:
                chains.append(follow(eid, side))
    for eid, e in g.edges.items():
        if eid in used:
            continue
        if e.a == e.b and e.a not in junctions:  # an isolated loop
            p = ref[eid]
            if len(p) >= 4:
                chains.append(Chain(p, None, None, True, half_width=hw_edge[eid], depth=refined_depth[eid],
                                    area=refined_area[eid]))
            used.add(eid)
        else:  # a cycle of through pairings
            chains.append(follow(eid, 0))
    for ch in chains:
        _place_ends(ch, depth, shape, junctions)
        _dedupe(ch)
    return [c for c in chains if len(c.points) >= 2 and c.length() > 1e-6]


def _dedupe(ch: Chain) -> None:
    if len(ch.points) < 2:
        return
    d = np.linalg.norm(np.diff(ch.points, axis=0), axis=1)
    keep = np.concatenate([[True], d > 0.2])
    if not ch.closed:
        keep[-1] = True
        if len(keep) > 2 and d[-1] <= 0.2:
            keep[-2] = False
    ch.points = ch.points[keep]
    if ch.depth is not None and len(ch.depth) == len(keep):
        ch.depth = ch.depth[keep]
    if ch.area is not None and len(ch.area) == len(keep):
        ch.area = ch.area[keep]


def _place_ends(ch: Chain, depth: np.ndarray, shape: tuple[int, int], junctions: set[int]) -> None:
    """Move isolated ends to where their cap starts; extend ends at the image border onto it."""
    if ch.closed or len(ch.points) < 3:
        return
    h, w = shape
    for at_start in (True, False):
        node = ch.start_node if at_start else ch.end_node
        if node in junctions:
            continue
        if not at_start:
            ch.points, ch.depth, ch.area = ch.points[::-1], ch.depth[::-1], ch.area[::-1]
        # the skeleton's last half-width curls toward the corners of the end: drop it
        p, dep = ch.points, ch.depth
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        cut = int(np.searchsorted(s, ch.half_width + 1.0))
        cut = max(1, min(cut, len(p) - 3))
        p = np.concatenate([p[:1], p[cut:]])
        dep = np.concatenate([dep[:1], dep[cut:]])
        ar = np.concatenate([ch.area[:1], ch.area[cut:]])
        s2 = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p[1:], axis=0), axis=1))])
        inner = p[1:][s2 <= 3.0 * ch.half_width + 4.0]
        if len(inner) < 2:
            inner = p[1:3]
        c, d = _line_fit(inner)
        if d @ (inner[0] - inner[-1]) < 0:
            d = -d
        last = p[1]
        ref_d = np.nanmedian(dep[1 : 1 + max(2, int(2 * ch.half_width))])
        # follow the stroke's own bend beyond the last point (a spiral's inner end curls)
        ray = continuation(inner[::-1], 4.0 * ch.half_width + 6.0)
        ts = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ray, axis=0), axis=1))])
        along = sample(depth, ray)
        new = p[0]
        if np.isfinite(ref_d) and ref_d > 0:
            below = np.nonzero(along < 0.5 * ref_d)[0]
            if len(below) and below[0] > 0:
                i = below[0]
                a, b = along[i - 1], along[i]
                t50 = ts[i - 1] + (a - 0.5 * ref_d) / max(a - b, 1e-30) * 0.25
                x50 = ch.x50 if np.isfinite(ch.x50) else 0.5 * ch.half_width
                k = int(np.clip(np.searchsorted(ts, max(0.0, t50 - x50)), 0, len(ray) - 1))
                new = ray[k]
        # the image border: an end that reaches it runs on (an open end)
        reach = ch.half_width * 1.6 + 3.0
        outside = not (0.0 <= new[0] <= w and 0.0 <= new[1] <= h)
        border = _border_hit(last, d, w, h, np.inf) if outside else _border_hit(new, d, w, h, reach)
        if border is not None:
            new = border
            ch.open_start, ch.open_end = (True, ch.open_end) if at_start else (ch.open_start, True)
        p[0] = new
        if at_start:
            ch.points, ch.depth, ch.area = p, dep, ar
        else:
            ch.points, ch.depth, ch.area = p[::-1], dep[::-1], ar[::-1]


def continuation(tail: np.ndarray, length: float, step: float = 0.25) -> np.ndarray:
    """Points every ``step`` px (arc length) continuing ``tail (n, 2)`` beyond its last point for
    ``length`` px, along a parabola fitted to it in the frame of its chord -- a line unless the tail
    clearly bends (the curvature's t-statistic above 3). The first point is ``tail[-1]``."""
    c = tail[-1]
    d = tail[-1] - tail[0]
    if len(tail) < 2 or np.linalg.norm(d) < 1e-9:
        return c[None, :].copy()
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    x, y = (tail - c) @ d, (tail - c) @ n
    a = np.array([0.0, 0.0, 0.0])
    if len(tail) >= 3:
        a = np.array([0.0, *np.polyfit(x, y, 1)])
    if len(tail) >= 8:
        q, cov = np.polyfit(x, y, 2, cov=True)
        if abs(q[0]) > 3.0 * np.sqrt(max(cov[0, 0], 1e-30)):
            a = q
    xs = np.arange(0.0, length * 1.5 + step, step / 4)
    ys = np.polyval(a, xs) - np.polyval(a, 0.0)
    pts = c + xs[:, None] * d + ys[:, None] * n
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    keep = np.searchsorted(arc, np.arange(0.0, length + 1e-9, step))
    return pts[np.clip(keep, 0, len(pts) - 1)]


def _border_hit(p: np.ndarray, d: np.ndarray, w: int, h: int, reach: float) -> np.ndarray | None:
    """Where the ray ``p + t d`` leaves the image ``[0,w]x[0,h]``, when that is within ``reach``."""
    ts = []
    for k, size in ((0, w), (1, h)):
        if d[k] > 1e-9:
            ts.append((size - p[k]) / d[k])
        elif d[k] < -1e-9:
            ts.append(-p[k] / d[k])
    if not ts:
        return None
    t = min(ts)
    if 0 <= t <= reach:
        q = p + t * d
        return np.clip(q, [0.0, 0.0], [float(w), float(h)])
    return None
