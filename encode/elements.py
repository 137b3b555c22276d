"""Flatten a validated scene into feature elements, and find the special geometries between them.

An *element* is one line or quadratic segment of a path with its scaled profile (paper §4.2: "each
feature element is considered as an independent feature"). Elements are stored as a struct of arrays
(:class:`Elements`) so coverage can be computed for 100k of them at once. The relations of
``docs/geometry.md`` (corner, intersected end, cap) are found here; cap elements are appended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from . import tolerances as tol
from .kernel import curves
from .kernel.perturb import max_scale
from .paths import Line, Profile, Scene

# relation kinds and sides, as stored in the element flags (docs/format.md; values in encode/tolerances.py)
NONE, CORNER, TJUNCTION, CAP = tol.REL_NONE, tol.REL_CORNER, tol.REL_TJUNCTION, tol.REL_CAP
SIDE_NONE, SIDE_LEFT, SIDE_RIGHT, SIDE_BOTH = tol.SIDE_NONE, tol.SIDE_LEFT, tol.SIDE_RIGHT, tol.SIDE_BOTH
KIND_NAMES = {NONE: "none", CORNER: "corner", TJUNCTION: "intersected-end", CAP: "cap"}
SIDE_NAMES = {SIDE_NONE: "none", SIDE_LEFT: "left", SIDE_RIGHT: "right", SIDE_BOTH: "both"}


@dataclass(frozen=True)
class Relation:
    """A special geometry between two elements at point ``at`` (UV).

    ``a`` is the element whose end is concerned (``a_end``: 0 start, 1 end); ``b`` the other element
    (``b_end`` likewise; 0 for a through element or a cap). ``reach`` bounds where it matters: the encoder
    lists both elements in every cell within ``reach`` of ``at``.
    """

    kind: int
    a: int
    a_end: int
    a_side: int
    b: int
    b_end: int
    b_side: int
    at: tuple[float, float]
    reach: float


@dataclass
class Elements:
    """The flattened scene. ``n`` elements; arrays are indexed by element id (= feature id).

    - ``quad``: (n,) bool; ``p``: (n, 3, 2) float64 control points (a line has ``p[1]`` at its midpoint);
    - ``path``: (n,) int, index of the source path (-1 for nothing); ``seg``: (n,) int segment index;
    - ``profile``: (n,) int index into ``profiles`` (scaled point arrays); ``material``: (n,) int
      (0 = base material, k = k-th entry of ``material_ids`` plus one);
    - ``perturbation``: (n,) int index into ``perturbations`` (-1 none);
    - ``s0``, ``s1``: (n,) arc length from the path start to the element's ends;
    - ``extent``: (n,) largest |offset| of the profile times the largest perturbation scale;
    - ``max_h``, ``min_h``: (n,) highest / lowest profile point times the largest perturbation scale;
    - ``cap``: (n,) bool, cap elements.
    """

    quad: np.ndarray
    p: np.ndarray
    path: np.ndarray
    seg: np.ndarray
    profile: np.ndarray
    material: np.ndarray
    perturbation: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    extent: np.ndarray
    max_h: np.ndarray
    min_h: np.ndarray
    cap: np.ndarray
    profiles: list[np.ndarray]
    material_ids: list[str]
    perturbations: list[dict]
    relations: list[Relation] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    stats: dict[str, int] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.quad.shape[0])


# --- profiles --------------------------------------------------------------------------------------


def scaled_profile(profile: Profile, width: float, depth: float) -> np.ndarray:
    pts = np.asarray(profile.points, dtype=np.float64)
    return pts * np.array([width, depth])


def end_profile(pts: np.ndarray) -> np.ndarray | None:
    """The cap's end profile ``Q`` of ``docs/geometry.md`` (offsets from the centre), or None if degenerate."""
    if pts[0, 0] > pts[-1, 0]:
        pts = pts[::-1]
    xc = 0.5 * (pts[:, 0].min() + pts[:, 0].max())
    for i in range(len(pts) - 1):
        (x0, h0), (x1, h1) = pts[i], pts[i + 1]
        if (x0 - xc) * (x1 - xc) <= 0 and x1 != x0 and x1 >= xc:
            hc = h0 + (h1 - h0) * (xc - x0) / (x1 - x0)
            rest = pts[i + 1 :]
            break
    else:
        return None
    q = [(0.0, 0.0), (0.0, float(hc))] + [(float(x - xc), float(h)) for x, h in rest]
    out: list[tuple[float, float]] = []
    for pt in q:
        if not out or math.dist(out[-1], pt) > 1e-12:
            out.append(pt)
    q_arr = np.asarray(out)
    try:
        Profile(points=[tuple(map(float, r)) for r in q_arr])
    except ValueError:
        return None
    return q_arr


# --- element frames (rows of Elements) -----------------------------------------------------------


def _end_tangents(els: Elements, e: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Unit tangents ``(k, 2)`` of elements ``e`` at their start (``end`` 0) or end (1), in the direction of
    travel."""
    return curves.tangent(els.p[e], els.quad[e], end.astype(np.float64))


# --- flattening ------------------------------------------------------------------------------------


def flatten(scene: Scene) -> Elements:
    """Turn every path segment into an element and find corners, intersected ends and caps."""
    material_ids = list(scene.materials)
    mat_index = {m: i + 1 for i, m in enumerate(material_ids)}
    prof_key: dict[tuple[str, float, float], int] = {}
    profiles: list[np.ndarray] = []
    perturbations: list[dict] = []
    path_elems: list[list[int]] = []
    warnings: list[str] = []
    stats = {"collinear_quads_as_lines": 0}
    # per element: start, control (the start again for lines), end, quad candidate; per path: its attributes
    pa: list[tuple[float, float]] = []
    pc: list[tuple[float, float]] = []
    pb: list[tuple[float, float]] = []
    isq: list[bool] = []
    seg_no: list[int] = []
    path_rows: list[tuple[int, int, int, int]] = []  # (count, profile, material, perturbation)

    for path in scene.paths:
        key = (path.profile, path.width, path.depth)
        if key not in prof_key:
            prof_key[key] = len(profiles)
            profiles.append(scaled_profile(scene.profiles[path.profile], path.width, path.depth))
        pert = -1
        if path.perturbation is not None:
            pert = len(perturbations)
            perturbations.append(path.perturbation.model_dump())
        first = len(pa)
        cur = tuple(map(float, path.start))
        for s in path.segments:
            to = tuple(map(float, s.to))
            pa.append(cur)
            pb.append(to)
            if isinstance(s, Line):
                pc.append(cur)
                isq.append(False)
            else:
                pc.append(tuple(map(float, s.ctrl)))
                isq.append(True)
            cur = to
        start = tuple(map(float, path.start))
        if path.closed and math.dist(cur, start) > tol.ZERO_LENGTH:
            pa.append(cur)
            pb.append(start)
            pc.append(cur)
            isq.append(False)
        k = len(pa) - first
        seg_no.extend(range(k))
        path_elems.append(list(range(first, first + k)))
        path_rows.append((k, prof_key[key], mat_index.get(path.material, 0), pert))

    n = len(pa)
    A = np.array(pa, dtype=np.float64).reshape(n, 2)
    C = np.array(pc, dtype=np.float64).reshape(n, 2)
    B = np.array(pb, dtype=np.float64).reshape(n, 2)
    quad = np.array(isq, dtype=bool)
    qi = np.flatnonzero(quad)
    if len(qi):
        flat = _collinear_rows(A[qi], C[qi], B[qi])
        stats["collinear_quads_as_lines"] = int(flat.sum())
        quad[qi[flat]] = False
    p = np.stack([A, np.where(quad[:, None], C, 0.5 * (A + B)), B], axis=1)
    lengths = curves.lengths(p, quad).tolist()
    s0 = np.empty(n)
    s1 = np.empty(n)
    i = 0
    for (k, _, _, pert) in path_rows:
        s_acc = 0.0
        for j in range(i, i + k):
            s0[j] = s_acc
            s1[j] = s_acc + lengths[j]
            s_acc += lengths[j]
        if pert >= 0:
            perturbations[pert]["length"] = s_acc
        i += k
    rows = np.array(path_rows, dtype=np.int64).reshape(-1, 4)
    cnt = rows[:, 0]
    els = Elements(
        quad=quad, p=p,
        path=np.repeat(np.arange(len(path_rows), dtype=np.int64), cnt), seg=np.array(seg_no, dtype=np.int64),
        profile=np.repeat(rows[:, 1], cnt), material=np.repeat(rows[:, 2], cnt),
        perturbation=np.repeat(rows[:, 3], cnt),
        s0=s0, s1=s1,
        extent=np.zeros(n), max_h=np.zeros(n), min_h=np.zeros(n), cap=np.zeros(n, dtype=bool),
        profiles=profiles, material_ids=material_ids, perturbations=perturbations,
        warnings=warnings, stats=stats,
    )
    _update_bounds(els)
    _find_relations(els, scene, path_elems)
    return els


def _collinear_rows(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows whose control point ``c`` lies within ``COLLINEAR_EPS`` of the chord ``a``–``b`` and between its
    ends (a quadratic stored as a line)."""
    L, off, t = curves.control_offset(np.stack([a, c, b], axis=1))
    return (L > tol.ZERO_LENGTH) & (off <= tol.COLLINEAR_EPS) & (0.0 <= t) & (t <= 1.0)


def _pert_scales(els: Elements) -> np.ndarray:
    """Largest perturbation scale of every element (1 without one)."""
    pm = np.array([max_scale(pt) for pt in els.perturbations] + [1.0], dtype=np.float64)
    return pm[els.perturbation]  # index -1 (none) is the trailing 1.0


def _update_bounds(els: Elements) -> None:
    scale = _pert_scales(els)
    if els.n == 0:
        return
    ext = np.array([np.abs(pr[:, 0]).max() for pr in els.profiles])
    hi = np.array([max(0.0, pr[:, 1].max()) for pr in els.profiles])
    lo = np.array([min(0.0, pr[:, 1].min()) for pr in els.profiles])
    els.extent = ext[els.profile] * scale
    els.max_h = hi[els.profile] * scale
    els.min_h = lo[els.profile] * scale


def _find_relations(els: Elements, scene: Scene, path_elems: list[list[int]]) -> None:
    rel: list[Relation] = []
    stats = els.stats
    stats.update(corners=0, butt_joins=0, t_junctions=0, caps=0, open_ends=0)
    # corners between consecutive elements of a path
    pairs: list[tuple[int, int]] = []
    for pi, ids in enumerate(path_elems):
        pairs.extend(zip(ids, ids[1:], strict=False))
        if scene.paths[pi].closed and len(ids) >= 2:
            pairs.append((ids[-1], ids[0]))
    if pairs:
        pa = np.array(pairs, dtype=np.int64)
        ta = _end_tangents(els, pa[:, 0], np.ones(len(pa), dtype=np.int64))
        tb = _end_tangents(els, pa[:, 1], np.zeros(len(pa), dtype=np.int64))
        cross = (ta[:, 0] * tb[:, 1] - ta[:, 1] * tb[:, 0]).tolist()
        dot = curves.dot_rows(ta, tb).tolist()
        ext = els.extent
        pend = els.p[:, 2]
        for (a, b), c, d in zip(pairs, cross, dot, strict=True):
            phi = math.atan2(c, d)  # signed deflection
            if abs(phi) <= tol.CORNER_RAD:
                continue
            w = max(ext[a], ext[b])
            if math.cos(abs(phi) / 2) < 1.0 / tol.MITER_LIMIT:
                stats["butt_joins"] += 1
                continue
            miter = w / math.cos(abs(phi) / 2)
            side = SIDE_RIGHT if phi > 0 else SIDE_LEFT  # left turn: the outer side is the right
            rel.append(Relation(CORNER, a, 1, side, b, 0, side, tuple(pend[a]), miter))
            stats["corners"] += 1
    # path ends: intersected ends (T junctions) or caps
    ends: list[tuple[int, int, int]] = []  # (path, element, end)
    for pi, ids in enumerate(path_elems):
        if not ids or scene.paths[pi].closed:
            continue
        ends.append((pi, ids[0], 0))
        ends.append((pi, ids[-1], 1))
    end_profiles: dict[int, np.ndarray | None] = {}
    index = _CentrelineIndex(els)
    hits = _through_elements(els, index, ends)
    cap_rows: list[tuple[np.ndarray, int, int]] = []  # (end profile, ending element, end)
    tj = [i for i, h in enumerate(hits) if h is not None]
    if tj:
        e_t = np.array([ends[i][1] for i in tj], dtype=np.int64)
        end_t = np.array([ends[i][2] for i in tj], dtype=np.int64)
        b_t = np.array([hits[i][0] for i in tj], dtype=np.int64)
        x_t = els.p[e_t, 2 * end_t]
        t_out = _end_tangents(els, e_t, end_t) * np.where(end_t == 1, 1, -1)[:, None]
        inner = x_t - t_out * np.maximum(els.extent[e_t], 1e-6)[:, None]  # a point of the ending element
        side_of_b = _side_rows(els, b_t, inner).tolist()
    tj_at = {i: k for k, i in enumerate(tj)}
    for i, (pi, e, end) in enumerate(ends):
        x = els.p[e][2 * end]
        hit = hits[i]
        if hit is not None:
            b, dist = hit
            far = SIDE_RIGHT if side_of_b[tj_at[i]] > 0 else SIDE_LEFT
            reach = dist + els.extent[e]
            rel.append(Relation(TJUNCTION, e, end, SIDE_BOTH, b, 0, far, tuple(x), reach))
            stats["t_junctions"] += 1
            continue
        caps = scene.paths[pi].caps
        if caps == "none" or (caps == "start" and end == 1) or (caps == "end" and end == 0):
            stats["open_ends"] += 1
            continue
        k = int(els.profile[e])
        if k not in end_profiles:
            end_profiles[k] = end_profile(els.profiles[k])
        q = end_profiles[k]
        if q is None:
            els.warnings.append(f"paths[{pi}]: its profile has no usable end profile; the end is left open")
            stats["open_ends"] += 1
            continue
        cap_rows.append((q, e, end))
    for c, (e, end) in zip(_append_caps(els, cap_rows), [(e, end) for _, e, end in cap_rows], strict=True):
        x = els.p[e][2 * end]
        rel.append(Relation(CAP, e, end, SIDE_BOTH, c, 0, SIDE_LEFT, tuple(x), float(els.extent[e])))
        stats["caps"] += 1
    els.relations = rel


def _side_rows(els: Elements, b: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Signed offset of each point ``x[i]`` from element ``b[i]`` at its closest point (> 0: left)."""
    p, q = els.p[b], els.quad[b]
    t, _ = curves.nearest(p, q, x)
    tan = curves.tangent(p, q, t)
    r = x - curves.point(p, q, t)
    return tan[:, 0] * r[:, 1] - tan[:, 1] * r[:, 0]


class _CentrelineIndex:
    """Points sampled along every element's centreline in a k-d tree, to find elements near a point."""

    def __init__(self, els: Elements) -> None:
        n = els.n
        self.spacing = 1.0 / 1024
        if n == 0:
            self.tree, self.owner = None, np.zeros(0, dtype=np.int64)
            return
        lengths = curves.lengths(els.p, els.quad)
        counts = np.maximum(2, np.ceil(lengths / self.spacing).astype(np.int64) + 1)
        self.owner = np.repeat(np.arange(n), counts)
        starts = np.cumsum(counts) - counts
        t = (np.arange(counts.sum()) - np.repeat(starts, counts)) / np.repeat(counts - 1, counts)
        p = els.p[self.owner]
        q = els.quad[self.owner][:, None]
        self.tree = cKDTree(np.where(q, curves.quad_point(p, t), curves.line_point(p, t)))
        self.max_reach = float(tol.T_JUNCTION_FRACTION * els.extent.max()) + self.spacing

    def near_many(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The elements whose centreline passes within ``max_reach`` of each row of ``x`` (m, 2): ``(row, element)``
        pairs sorted by row then element."""
        if self.tree is None or len(x) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        found = self.tree.query_ball_point(x, self.max_reach)
        sizes = np.fromiter((len(f) for f in found), dtype=np.int64, count=len(found))
        if sizes.sum() == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        pts = np.fromiter((i for f in found for i in f), dtype=np.int64, count=int(sizes.sum()))
        n = len(self.owner)
        key = np.unique(np.repeat(np.arange(len(x), dtype=np.int64), sizes) * n + self.owner[pts])
        return key // n, key % n


def _through_elements(
    els: Elements, index: _CentrelineIndex, ends: list[tuple[int, int, int]]
) -> list[tuple[int, float] | None]:
    """For every ``(path, element, end)`` of ``ends`` (the free ends): the element that end lies on (a T
    junction: within ``T_JUNCTION_FRACTION`` of its half-width, not a neighbour on its own path, not at another
    free end) and the distance to it, or None."""
    out: list[tuple[int, float] | None] = [None] * len(ends)
    if not ends:
        return out
    arr = np.array(ends, dtype=np.int64)
    e_all, end_all = arr[:, 1], arr[:, 2]
    free0 = np.zeros(els.n, dtype=bool)
    free1 = np.zeros(els.n, dtype=bool)
    free0[e_all[end_all == 0]] = True
    free1[e_all[end_all == 1]] = True
    x_all = els.p[e_all, 2 * end_all]
    row, b = index.near_many(x_all)
    e = e_all[row]
    keep = (b != e) & ~((els.path[e] == els.path[b]) & (np.abs(els.seg[e] - els.seg[b]) <= 1))
    row, b = row[keep], b[keep]
    if len(row) == 0:
        return out
    t, dist = curves.nearest(els.p[b], els.quad[b], x_all[row])
    limit = tol.T_JUNCTION_FRACTION * els.extent[b]
    keep = ~(dist > limit) & ~(((t <= 0.0) & free0[b]) | ((t >= 1.0) & free1[b]))
    row, b, dist, limit = row[keep], b[keep], dist[keep], limit[keep]
    if len(row) == 0:
        return out
    score = dist / np.maximum(limit, 1e-300)
    order = np.lexsort((b, score, row))  # per end: the lowest score, the first element on a tie
    row, b, dist = row[order], b[order], dist[order]
    first = np.flatnonzero(np.concatenate([[True], row[1:] != row[:-1]]))
    for r, bb, d in zip(row[first].tolist(), b[first].tolist(), dist[first].tolist(), strict=True):
        out[r] = (bb, d)
    return out


def _append_caps(els: Elements, rows: list[tuple[np.ndarray, int, int]]) -> list[int]:
    """Append the perpendicular cap element of each ``(end profile, element, end)``; returns their ids."""
    if not rows:
        return []
    stored: dict[int, int] = {}  # id(end profile) -> its index in els.profiles (end profiles are shared)
    qinfo: dict[int, tuple[float, float, float]] = {}  # id -> (|offset| max, max h, min h) of the end profile
    prof_of: list[int] = []
    for q, _, _ in rows:
        if id(q) not in stored:
            els.profiles.append(q)
            stored[id(q)] = len(els.profiles) - 1
            qinfo[id(q)] = (float(np.abs(q[:, 0]).max()), max(0.0, float(q[:, 1].max())),
                            min(0.0, float(q[:, 1].min())))
        prof_of.append(id(q))
    src = np.array([e for _, e, _ in rows], dtype=np.int64)
    end = np.array([x for _, _, x in rows], dtype=np.int64)
    x = els.p[src, 2 * end]
    t_out = _end_tangents(els, src, end) * np.where(end == 1, 1, -1)[:, None]
    d = np.stack([t_out[:, 1], -t_out[:, 0]], axis=1)  # beyond the end is the cap's left
    half_of = {k: max(float(np.abs(pr[:, 0]).max()), 1e-9) for k in np.unique(els.profile[src]).tolist()
               for pr in (els.profiles[k],)}
    half = np.array([half_of[k] for k in els.profile[src].tolist()])
    a, b = x - d * half[:, None], x + d * half[:, None]
    scale = _pert_scales(els)[src].tolist()
    ext, mx, mn = [], [], []
    for qid, h, s in zip(prof_of, half.tolist(), scale, strict=True):
        qe, qh, ql = qinfo[qid]
        ext.append(max(h, qe) * s)
        mx.append(qh * s)
        mn.append(ql * s)
    m = len(rows)
    first = els.n
    els.quad = np.concatenate([els.quad, np.zeros(m, dtype=bool)])
    els.p = np.concatenate([els.p, np.stack([a, 0.5 * (a + b), b], axis=1)])
    els.path = np.concatenate([els.path, els.path[src]])
    els.seg = np.concatenate([els.seg, -np.ones(m, dtype=np.int64)])
    els.profile = np.concatenate([els.profile, np.array([stored[q] for q in prof_of], dtype=np.int64)])
    els.material = np.concatenate([els.material, els.material[src]])
    els.perturbation = np.concatenate([els.perturbation, els.perturbation[src]])
    s = np.where(end == 1, els.s1[src], els.s0[src])
    els.s0 = np.concatenate([els.s0, s])
    els.s1 = np.concatenate([els.s1, s])
    els.extent = np.concatenate([els.extent, np.array(ext)])
    els.max_h = np.concatenate([els.max_h, np.array(mx)])
    els.min_h = np.concatenate([els.min_h, np.array(mn)])
    els.cap = np.concatenate([els.cap, np.ones(m, dtype=bool)])
    return list(range(first, first + m))
