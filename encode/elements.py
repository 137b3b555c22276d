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
from .paths import Line, Profile, Scene

# relation kinds and sides, as stored in the element flags (docs/format.md)
NONE, CORNER, TJUNCTION, CAP = 0, 1, 2, 3
SIDE_NONE, SIDE_LEFT, SIDE_RIGHT, SIDE_BOTH = 0, 1, 2, 3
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


# --- curve helpers ---------------------------------------------------------------------------------


def bezier(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Point(s) of the quadratic Bézier ``p`` (3, 2) at ``t``."""
    t = np.asarray(t, dtype=np.float64)[..., None]
    return (1 - t) ** 2 * p[0] + 2 * (1 - t) * t * p[1] + t**2 * p[2]


def bezier_tangent(p: np.ndarray, t: float) -> np.ndarray:
    """Unit tangent of the quadratic ``p`` at ``t``; falls back to the chord when the derivative vanishes."""
    d = 2 * (1 - t) * (p[1] - p[0]) + 2 * t * (p[2] - p[1])
    n = float(np.hypot(*d))
    if n <= 1e-14:
        d = p[2] - p[0]
        n = float(np.hypot(*d))
    return d / n


def arc_length(p: np.ndarray, quad: bool) -> float:
    if not quad:
        return float(np.hypot(*(p[2] - p[0])))
    t = np.linspace(0.0, 1.0, 65)
    pts = bezier(p, t)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def closest_on_element(p: np.ndarray, quad: bool, x: np.ndarray) -> tuple[float, float]:
    """``(t*, distance)`` of the closest point of the element to ``x`` (2,), t* clamped to [0, 1]."""
    if not quad:
        d = p[2] - p[0]
        den = float(d @ d)
        t = 0.0 if den <= 0 else float(np.clip((x - p[0]) @ d / den, 0.0, 1.0))
        return t, float(np.hypot(*(p[0] + t * d - x)))
    ts = np.linspace(0.0, 1.0, 33)
    dist = np.hypot(*(bezier(p, ts) - x).T)
    t = float(ts[int(np.argmin(dist))])
    for _ in range(8):  # Newton on (B(t) - x) . B'(t) = 0
        b = bezier(p, t)
        d1 = 2 * (1 - t) * (p[1] - p[0]) + 2 * t * (p[2] - p[1])
        d2 = 2 * (p[2] - 2 * p[1] + p[0])
        f = (b - x) @ d1
        fp = d1 @ d1 + (b - x) @ d2
        if abs(fp) < 1e-18:
            break
        t = float(np.clip(t - f / fp, 0.0, 1.0))
    return t, float(np.hypot(*(bezier(p, t) - x)))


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


def perturbation_max(pert: dict | None) -> float:
    """Largest scale the perturbation reaches (1 without one)."""
    if pert is None:
        return 1.0
    if pert["kind"] == "taper":
        return max(pert["start"], pert["end"])
    if pert["kind"] == "sine":
        return 1.0 + pert["amplitude"]
    return max(pert["values"])


# --- flattening ------------------------------------------------------------------------------------


def flatten(scene: Scene) -> Elements:
    """Turn every path segment into an element and find corners, intersected ends and caps."""
    material_ids = list(scene.materials)
    mat_index = {m: i + 1 for i, m in enumerate(material_ids)}
    prof_key: dict[tuple[str, float, float], int] = {}
    profiles: list[np.ndarray] = []
    perturbations: list[dict] = []
    rows: dict[str, list] = {k: [] for k in ("quad", "p", "path", "seg", "profile", "material", "pert", "s0", "s1")}
    path_elems: list[list[int]] = []
    warnings: list[str] = []
    stats = {"collinear_quads_as_lines": 0}

    for pi, path in enumerate(scene.paths):
        key = (path.profile, path.width, path.depth)
        if key not in prof_key:
            prof_key[key] = len(profiles)
            profiles.append(scaled_profile(scene.profiles[path.profile], path.width, path.depth))
        prof = prof_key[key]
        pert = -1
        if path.perturbation is not None:
            pert = len(perturbations)
            perturbations.append(path.perturbation.model_dump())
        segs = list(path.segments)
        cur = np.array(path.start, dtype=np.float64)
        geoms: list[tuple[bool, np.ndarray]] = []
        for s in segs:
            to = np.array(s.to, dtype=np.float64)
            if isinstance(s, Line):
                geoms.append((False, np.stack([cur, 0.5 * (cur + to), to])))
            else:
                ctrl = np.array(s.ctrl, dtype=np.float64)
                if _collinear_inside(cur, ctrl, to):
                    stats["collinear_quads_as_lines"] += 1
                    geoms.append((False, np.stack([cur, 0.5 * (cur + to), to])))
                else:
                    geoms.append((True, np.stack([cur, ctrl, to])))
            cur = to
        start = np.array(path.start, dtype=np.float64)
        if path.closed and math.dist(cur, start) > tol.ZERO_LENGTH:
            geoms.append((False, np.stack([cur, 0.5 * (cur + start), start])))
        ids = []
        s_acc = 0.0
        for si, (quad, p) in enumerate(geoms):
            length = arc_length(p, quad)
            ids.append(len(rows["quad"]))
            for k, v in zip(rows, (quad, p, pi, si, prof, mat_index.get(path.material, 0), pert, s_acc,
                                   s_acc + length), strict=True):
                rows[k].append(v)
            s_acc += length
        if pert >= 0:
            perturbations[pert]["length"] = s_acc
        path_elems.append(ids)

    n = len(rows["quad"])
    quad = np.array(rows["quad"], dtype=bool)
    p = np.array(rows["p"], dtype=np.float64).reshape(n, 3, 2)
    prof_arr = np.array(rows["profile"], dtype=np.int64)
    pert_arr = np.array(rows["pert"], dtype=np.int64)
    els = Elements(
        quad=quad, p=p,
        path=np.array(rows["path"], dtype=np.int64), seg=np.array(rows["seg"], dtype=np.int64),
        profile=prof_arr, material=np.array(rows["material"], dtype=np.int64), perturbation=pert_arr,
        s0=np.array(rows["s0"], dtype=np.float64), s1=np.array(rows["s1"], dtype=np.float64),
        extent=np.zeros(n), max_h=np.zeros(n), min_h=np.zeros(n), cap=np.zeros(n, dtype=bool),
        profiles=profiles, material_ids=material_ids, perturbations=perturbations,
        warnings=warnings, stats=stats,
    )
    _update_bounds(els)
    _find_relations(els, scene, path_elems)
    return els


def _collinear_inside(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> bool:
    d = b - a
    L = float(np.hypot(*d))
    if L <= tol.ZERO_LENGTH:
        return False
    off = abs(float(d[0] * (c - a)[1] - d[1] * (c - a)[0])) / L
    t = float((c - a) @ d) / (L * L)
    return off <= tol.COLLINEAR_EPS and 0.0 <= t <= 1.0


def _update_bounds(els: Elements) -> None:
    scale = np.array([perturbation_max(els.perturbations[k]) if k >= 0 else 1.0 for k in els.perturbation])
    if els.n == 0:
        return
    ext = np.array([np.abs(pr[:, 0]).max() for pr in els.profiles])
    hi = np.array([max(0.0, pr[:, 1].max()) for pr in els.profiles])
    lo = np.array([min(0.0, pr[:, 1].min()) for pr in els.profiles])
    els.extent = ext[els.profile] * scale
    els.max_h = hi[els.profile] * scale
    els.min_h = lo[els.profile] * scale


def _end_tangent(els: Elements, e: int, end: int) -> np.ndarray:
    """Unit tangent of element ``e`` at its start (end=0) or end (end=1), in the direction of travel."""
    p = els.p[e]
    if not els.quad[e]:
        d = p[2] - p[0]
        return d / np.hypot(*d)
    return bezier_tangent(p, float(end))


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _find_relations(els: Elements, scene: Scene, path_elems: list[list[int]]) -> None:
    rel: list[Relation] = []
    stats = els.stats
    stats.update(corners=0, butt_joins=0, t_junctions=0, caps=0, open_ends=0)
    # corners between consecutive elements of a path
    for pi, ids in enumerate(path_elems):
        pairs = list(zip(ids, ids[1:], strict=False))
        if scene.paths[pi].closed and len(ids) >= 2:
            pairs.append((ids[-1], ids[0]))
        for a, b in pairs:
            ta, tb = _end_tangent(els, a, 1), _end_tangent(els, b, 0)
            phi = math.atan2(_cross(ta, tb), float(ta @ tb))  # signed deflection
            if abs(phi) <= tol.CORNER_RAD:
                continue
            w = max(els.extent[a], els.extent[b])
            if math.cos(abs(phi) / 2) < 1.0 / tol.MITER_LIMIT:
                stats["butt_joins"] += 1
                continue
            miter = w / math.cos(abs(phi) / 2)
            side = SIDE_RIGHT if phi > 0 else SIDE_LEFT  # left turn: the outer side is the right
            at = tuple(els.p[a][2])
            rel.append(Relation(CORNER, a, 1, side, b, 0, side, at, miter))
            stats["corners"] += 1
    # path ends: intersected ends (T junctions) or caps
    ends: list[tuple[int, int, int]] = []  # (path, element, end)
    for pi, ids in enumerate(path_elems):
        if not ids or scene.paths[pi].closed:
            continue
        ends.append((pi, ids[0], 0))
        ends.append((pi, ids[-1], 1))
    free = {(e, end) for _, e, end in ends}
    end_profiles: dict[int, np.ndarray | None] = {}
    index = _CentrelineIndex(els)
    cap_rows: list[tuple[np.ndarray, int, int]] = []  # (end profile, ending element, end)
    for pi, e, end in ends:
        x = els.p[e][2 * end]
        hit = _through_element(els, index, e, x, free)
        if hit is not None:
            b, dist = hit
            t_out = _end_tangent(els, e, end) * (1 if end == 1 else -1)
            inner = x - t_out * max(els.extent[e], 1e-6)  # a point of the ending element
            _, _, side_of_b = _side_of(els, b, inner)
            far = SIDE_RIGHT if side_of_b > 0 else SIDE_LEFT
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


def _side_of(els: Elements, b: int, x: np.ndarray) -> tuple[float, float, float]:
    """``(t*, distance, signed offset)`` of ``x`` relative to element ``b`` (offset > 0: left)."""
    t, dist = closest_on_element(els.p[b], bool(els.quad[b]), x)
    tan = bezier_tangent(els.p[b], t) if els.quad[b] else (els.p[b][2] - els.p[b][0]) / np.hypot(
        *(els.p[b][2] - els.p[b][0]))
    pt = bezier(els.p[b], t) if els.quad[b] else els.p[b][0] + t * (els.p[b][2] - els.p[b][0])
    return t, dist, _cross(tan, x - pt)


class _CentrelineIndex:
    """Points sampled along every element's centreline in a k-d tree, to find elements near a point."""

    def __init__(self, els: Elements) -> None:
        n = els.n
        self.spacing = 1.0 / 1024
        if n == 0:
            self.tree, self.owner = None, np.zeros(0, dtype=np.int64)
            return
        lengths = np.array([arc_length(els.p[e], bool(els.quad[e])) for e in range(n)])
        counts = np.maximum(2, np.ceil(lengths / self.spacing).astype(np.int64) + 1)
        self.owner = np.repeat(np.arange(n), counts)
        starts = np.cumsum(counts) - counts
        t = (np.arange(counts.sum()) - np.repeat(starts, counts)) / np.repeat(counts - 1, counts)
        p = els.p[self.owner]
        q = els.quad[self.owner][:, None]
        lin = p[:, 0] + t[:, None] * (p[:, 2] - p[:, 0])
        bez = (1 - t)[:, None] ** 2 * p[:, 0] + (2 * (1 - t) * t)[:, None] * p[:, 1] + (t**2)[:, None] * p[:, 2]
        self.tree = cKDTree(np.where(q, bez, lin))
        self.max_reach = float(tol.T_JUNCTION_FRACTION * els.extent.max()) + self.spacing

    def near(self, x: np.ndarray) -> np.ndarray:
        if self.tree is None:
            return np.zeros(0, dtype=np.int64)
        return np.unique(self.owner[self.tree.query_ball_point(x, self.max_reach)])


def _through_element(
    els: Elements, index: _CentrelineIndex, e: int, x: np.ndarray, free: set[tuple[int, int]]
) -> tuple[int, float] | None:
    """The element a path end ``x`` lies on (a T junction), if any."""
    best: tuple[float, int, float] | None = None
    for b in index.near(x):
        b = int(b)
        if b == e or _adjacent(els, e, b):
            continue
        t, dist = closest_on_element(els.p[b], bool(els.quad[b]), x)
        limit = tol.T_JUNCTION_FRACTION * els.extent[b]
        if dist > limit:
            continue
        if (t <= 0.0 and (b, 0) in free) or (t >= 1.0 and (b, 1) in free):
            continue  # the end meets another path's free end: not a through element
        score = dist / max(limit, 1e-300)
        if best is None or score < best[0]:
            best = (score, b, dist)
    return None if best is None else (best[1], best[2])


def _adjacent(els: Elements, a: int, b: int) -> bool:
    return els.path[a] == els.path[b] and abs(int(els.seg[a]) - int(els.seg[b])) <= 1


def _append_caps(els: Elements, rows: list[tuple[np.ndarray, int, int]]) -> list[int]:
    """Append the perpendicular cap element of each ``(end profile, element, end)``; returns their ids."""
    if not rows:
        return []
    new: dict[str, list] = {k: [] for k in ("p", "profile", "src", "s", "extent", "max_h", "min_h")}
    stored: dict[int, int] = {}  # id(end profile) -> its index in els.profiles (end profiles are shared)
    for q, e, end in rows:
        x = els.p[e][2 * end]
        t_out = _end_tangent(els, e, end) * (1 if end == 1 else -1)
        d = np.array([t_out[1], -t_out[0]])  # beyond the end is the cap's left
        half = max(float(np.abs(els.profiles[els.profile[e]][:, 0]).max()), 1e-9)
        a, b = x - d * half, x + d * half
        if id(q) not in stored:
            els.profiles.append(q)
            stored[id(q)] = len(els.profiles) - 1
        k = els.perturbation[e]
        scale = perturbation_max(els.perturbations[k]) if k >= 0 else 1.0
        new["p"].append(np.stack([a, 0.5 * (a + b), b]))
        new["profile"].append(stored[id(q)])
        new["src"].append(e)
        new["s"].append(els.s1[e] if end == 1 else els.s0[e])
        new["extent"].append(max(half, float(np.abs(q[:, 0]).max())) * scale)
        new["max_h"].append(max(0.0, float(q[:, 1].max())) * scale)
        new["min_h"].append(min(0.0, float(q[:, 1].min())) * scale)
    src = np.array(new["src"])
    m = len(rows)
    first = els.n
    els.quad = np.concatenate([els.quad, np.zeros(m, dtype=bool)])
    els.p = np.concatenate([els.p, np.array(new["p"])])
    els.path = np.concatenate([els.path, els.path[src]])
    els.seg = np.concatenate([els.seg, -np.ones(m, dtype=np.int64)])
    els.profile = np.concatenate([els.profile, np.array(new["profile"], dtype=np.int64)])
    els.material = np.concatenate([els.material, els.material[src]])
    els.perturbation = np.concatenate([els.perturbation, els.perturbation[src]])
    s = np.array(new["s"])
    els.s0 = np.concatenate([els.s0, s])
    els.s1 = np.concatenate([els.s1, s])
    els.extent = np.concatenate([els.extent, np.array(new["extent"])])
    els.max_h = np.concatenate([els.max_h, np.array(new["max_h"])])
    els.min_h = np.concatenate([els.min_h, np.array(new["min_h"])])
    els.cap = np.concatenate([els.cap, np.ones(m, dtype=bool)])
    return list(range(first, first + m))
