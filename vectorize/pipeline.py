"""The vectorizer, end to end: a height map -> a paths.json document (version 1) and statistics.

Stages (each its own module): :mod:`.heightfield` (heights, base surface, masks), :mod:`.skeleton` (graph),
:mod:`.centerline` (sub-pixel chains, junctions, through-paths), :mod:`.fit` (lines and quadratics),
:mod:`.profiles` (cross-sections, clustering, tapers), :mod:`.materials`. Grooves (below the base) and
ridges (above it) are separate passes with separate masks.

Texture space (``docs/format.md``): the image covers UV ``[0,1]²`` with ``v`` up; pixel coordinates
``(x, y)`` (y down, pixel ``(col, row)`` centred at ``(col + 0.5, row + 0.5)``) map to
``u = x / W``, ``v = 1 - y / H``. Lengths across paths (profile offsets, widths) are converted with
``1 / W``: for non-square images, offsets are in ``u`` units.

Junctions: a chain that ends on a through chain gets its end point moved onto the through chain's fitted
curve (its closest point), so the encoder sees the T exactly; chains that end at a junction without a
through chain share the junction point exactly.

After fitting, paths too short (``min_length``), too faint (below half the mask's low threshold), too wide
to be strokes, stubs at the border, and paths of the weaker side (grooves or ridges) that hug the stronger
side's paths or are much fainter than them (``SHOULDER_FRACTION``, ``WEAK_FRACTION``) are dropped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import centerline, fit, heightfield, materials, profiles, skeleton
from .centerline import Chain
from .fit import Seg
from .heightfield import InputError


@dataclass
class Options:
    """Every knob of the vectorizer, with the CLI's defaults."""

    mid_level: float = 0.5
    scale: float = heightfield.DEFAULT_SCALE
    invert: bool = False
    alpha: str = "ignore"
    tolerance: float = 0.5
    profile_points: int = 5
    base_window: int = 41
    denoise: float = 0.8
    min_length: float = 6.0
    max_size: int = heightfield.DEFAULT_MAX_SIZE
    features: str = "both"  # both | grooves | ridges
    taper: bool = True

    def check(self) -> None:
        if not self.tolerance > 0:
            raise InputError(f"tolerance: must be > 0 px (got {self.tolerance})")
        if self.profile_points < 3:
            raise InputError(f"profile-points: at least 3 (got {self.profile_points})")
        if self.base_window < 3:
            raise InputError(f"base-window: at least 3 px (got {self.base_window})")
        if self.features not in ("both", "grooves", "ridges"):
            raise InputError(f"features: both, grooves or ridges (got {self.features!r})")


@dataclass
class FittedPath:
    """A path in pixel coordinates, before conversion to UV."""

    segs: list[Seg]
    chain: Chain
    sign: float
    measured: profiles.Measured | None = None
    profile_id: str = ""
    width: float = 1.0
    depth: float = 1.0


@dataclass
class Result:
    """``doc``: the paths.json document; ``stats``: the report; ``paths``: fitted paths (px);
    ``junctions``/``ends``: node positions (px)."""

    doc: dict[str, Any]
    stats: dict[str, Any]
    paths: list[FittedPath]
    junctions: list[np.ndarray]
    ends: list[np.ndarray]
    warnings: list[str] = field(default_factory=list)
    width: int = 0
    height: int = 0
    field: heightfield.Field | None = None


Progress = Callable[[str], None]


def vectorize_file(path: str | Path, opts: Options | None = None, labels: str | Path | None = None,
                   on_stage: Progress | None = None) -> Result:
    """Read an image (see :func:`heightfield.read_image`) and vectorize it."""
    opts = opts or Options()
    opts.check()
    t0 = time.perf_counter()
    img = heightfield.read_image(path, opts.alpha, opts.max_size)
    h = heightfield.to_heights(img.values, opts.mid_level, opts.scale, opts.invert)
    lab = materials.read_labels(labels) if labels is not None else None
    read_s = time.perf_counter() - t0
    res = vectorize_heights(h, opts, lab, on_stage)
    res.warnings = img.warnings + res.warnings
    res.stats["stages"] = {"read": round(read_s, 4), **res.stats["stages"]}
    res.stats["seconds"] = round(res.stats["seconds"] + read_s, 4)
    res.stats["downsampled"] = img.downsampled
    return res


def vectorize_heights(h: np.ndarray, opts: Options | None = None, labels: np.ndarray | None = None,
                      on_stage: Progress | None = None) -> Result:
    """Vectorize a height field ``(H, W)`` in texture units (row 0 at the top, v = 1)."""
    opts = opts or Options()
    opts.check()
    h = np.asarray(h, dtype=np.float32)
    if h.ndim != 2 or min(h.shape) < 2:
        raise InputError(f"the height map must be a 2D image of at least 2x2 pixels (got shape {h.shape})")
    if not np.isfinite(h).all():
        raise InputError("the height map has NaN or infinite values")
    height, width = h.shape
    stages: dict[str, float] = {}
    t_all = time.perf_counter()

    def stage(name: str, t0: float) -> float:
        stages[name] = stages.get(name, 0.0) + time.perf_counter() - t0
        if on_stage is not None:
            on_stage(name)
        return time.perf_counter()

    t = time.perf_counter()
    fld = heightfield.measure(h, opts.base_window, opts.denoise)
    t = stage("heightfield", t)
    passes = []
    if opts.features in ("both", "grooves"):
        passes.append((-1.0, fld.grooves))
    if opts.features in ("both", "ridges"):
        passes.append((1.0, fld.ridges))
    fitted: list[FittedPath] = []
    junctions: list[np.ndarray] = []
    skel_px: list[np.ndarray] = []
    node_hw: dict[tuple[float, int], float] = {}
    for sign, mask in passes:
        depth = (sign * fld.residual_smooth).astype(np.float32)
        g = skeleton.skeleton_graph(mask, opts.min_length, depth)
        t = stage("skeleton", t)
        chains = centerline.build_chains(g, depth, (height, width))
        jn = {n for n in g.nodes if g.degree(n) >= 3}
        for n in jn:
            node_hw[(sign, n)] = g.node_half_width(n)
        junctions += [g.nodes[n].xy.copy() for n in jn]
        skel_px += [np.stack([e.pixels[:, 1] + 0.5, e.pixels[:, 0] + 0.5], axis=1) for e in g.edges.values()
                    if len(e.pixels)]
        if opts.taper:
            for ch in chains:
                _extend_taper(ch, jn, depth, fld.sigma)
        t = stage("centerline", t)
        start = len(fitted)
        for ch in chains:
            segs = fit.fit_chain(ch.points, opts.tolerance, ch.closed, max(2, int(round(ch.half_width))))
            if segs:
                fitted.append(FittedPath(segs, ch, sign))
        _snap_junctions(fitted[start:], g)
        t = stage("fit", t)
        for fp in fitted[start:]:
            avoid = _avoid(fp, g, jn)
            fp.measured = profiles.measure(fp.segs, fld.residual, sign, fp.chain.half_width, avoid, opts.taper)
        t = stage("profiles", t)
    # drop what is too short or too faint to be a feature
    keep = []
    for fp in fitted:
        m = fp.measured
        length = sum(s.length() for s in fp.segs)
        low = fld.thresholds["grooves" if fp.sign < 0 else "ridges"][0]
        if m is None or length < opts.min_length or m.peak < 0.5 * low or m.right - m.left <= 0.5:
            continue
        if m.right - m.left > 6.0 * fp.chain.half_width + 6.0:  # not a stroke: a blob or a base step
            continue
        if (fp.chain.open_start or fp.chain.open_end) and length < 4.0 * fp.chain.half_width + 4.0:
            continue  # a stub at the border: the base estimate's edge effect, or a stroke barely in view
        keep.append(fp)
    fitted = _drop_shoulders(keep)
    doc, n_profiles = _document(fitted, width, height, opts, labels)
    t = stage("document", t)
    seconds = time.perf_counter() - t_all
    ends = [p for fp in fitted if not fp.chain.closed for p, node in
            ((fp.segs[0].p0, fp.chain.start_node), (fp.segs[-1].p1, fp.chain.end_node))
            if not _is_junction_end(fp, node, node_hw)]
    used_j = _used_junctions(fitted, junctions)
    rms = _fit_rms(fitted)
    skel_rms = _skeleton_rms(fitted, skel_px)
    lines = sum(s.ctrl is None for fp in fitted for s in fp.segs)
    quads = sum(s.ctrl is not None for fp in fitted for s in fp.segs)
    warnings: list[str] = []
    if not fitted:
        warnings.append("no grooves or ridges found (the map is flat, or only noise)")
    stats = {
        "paths": len(fitted),
        "grooves": sum(fp.sign < 0 for fp in fitted),
        "ridges": sum(fp.sign > 0 for fp in fitted),
        "segments": lines + quads,
        "lines": lines,
        "quadratics": quads,
        "profiles": n_profiles,
        "materials": len(doc["materials"]),
        "junctions": len(used_j),
        "ends": len(ends),
        "tapers": sum(1 for p in doc["paths"] if "perturbation" in p),
        "seconds": round(seconds, 4),
        "fit_rms_px": round(rms, 4),
        "skeleton_rms_px": round(skel_rms, 4),
        "noise_sigma": fld.sigma,
        "size": [width, height],
        "stages": {k: round(v, 4) for k, v in stages.items()},
    }
    return Result(doc, stats, fitted, used_j, ends, warnings, width, height, fld)


# --- helpers --------------------------------------------------------------------------------------------


#: a tapering chain is extended to where its depth reaches 0 when that lies within this many times its
#: measured length beyond its end (a crack whose thin end fell below the mask's threshold).
TAPER_REACH = 2.5


def _extend_taper(ch: Chain, junctions: set[int], depth: np.ndarray, sigma: float) -> None:
    """A chain whose depth falls linearly toward an isolated end is extended to where it reaches 0, if
    the data along the extension still lie below the base (``depth`` positive into the feature)."""
    if ch.closed or ch.area is None or len(ch.points) < 8:
        return
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ch.points, axis=0), axis=1))])
    d = np.sqrt(np.maximum(ch.area, 0.0))
    tp = profiles.detect_taper(s[1:-1], d[1:-1], 6 * ch.half_width)
    if tp is None:
        return
    z = profiles.zero_crossing(s[1:-1], d[1:-1])
    if z is None:
        return
    z_start, z_end = z
    length = float(s[-1])
    lim = length * (1.0 + TAPER_REACH)

    def plausible(extra: np.ndarray) -> bool:
        first = extra[: max(2, len(extra) // 2)]
        t = np.gradient(first, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        offs = np.linspace(-2.0, 2.0, 9)
        d = centerline.sample(depth, first[:, None, :] + offs[None, :, None] * n[:, None, :]).max(axis=1)
        return bool(np.median(d) > max(2.0 * sigma, 0.0))

    if np.isfinite(z_end) and ch.end_node not in junctions and not ch.open_end and length < z_end < lim:
        extra = _extrapolate(ch.points[:-1], z_end - s[-2], ch.half_width)
        if not plausible(extra):
            return
        ch.points = np.concatenate([ch.points[:-1], extra])
        ch.depth = np.concatenate([ch.depth[:-1], np.full(len(extra), np.nan)])
        ch.area = np.concatenate([ch.area[:-1], np.full(len(extra), np.nan)])
    if np.isfinite(z_start) and ch.start_node not in junctions and not ch.open_start and length - lim < z_start < 0:
        extra = _extrapolate(ch.points[:0:-1], s[1] - z_start, ch.half_width)[::-1]
        if not plausible(extra):
            return
        ch.points = np.concatenate([extra, ch.points[1:]])
        ch.depth = np.concatenate([np.full(len(extra), np.nan), ch.depth[1:]])
        ch.area = np.concatenate([np.full(len(extra), np.nan), ch.area[1:]])


def _extrapolate(p: np.ndarray, extra: float, hw: float) -> np.ndarray:
    """Points continuing the end of ``p (n, 2)`` by ``extra`` px along a parabola fitted to its last
    stretch (so a curved crack keeps curving), every px; the last is the new end."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p[::-1], axis=0), axis=1))])
    tail = p[::-1][s <= max(24.0, 12.0 * hw, 0.5 * s[-1])][::-1]
    if len(tail) < 4:
        tail = p[-4:]
    c = tail[-1]
    d = tail[-1] - tail[0]
    d = d / max(np.linalg.norm(d), 1e-9)
    n = np.array([-d[1], d[0]])
    x, y = (tail - c) @ d, (tail - c) @ n
    a = np.array([0.0, *np.polyfit(x, y, 1)])
    if len(tail) >= 8:  # bend only where the tail clearly bends (the curvature's t-statistic)
        q, cov = np.polyfit(x, y, 2, cov=True)
        if abs(q[0]) > 3.0 * np.sqrt(max(cov[0, 0], 1e-30)):
            a = q
    xs = np.linspace(0.0, extra * 1.2, max(2, int(extra * 1.2 * 4)))
    ys = np.polyval(a, xs) - np.polyval(a, 0.0)
    pts = c + xs[:, None] * d + ys[:, None] * n
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    k = max(1, int(np.searchsorted(arc, extra)))
    out = pts[1 : k + 1]
    step = max(1, int(round(len(out) / max(1.0, extra))))
    return np.concatenate([out[:-1:step], out[-1:]]) if len(out) > 1 else out


#: a path of one side that runs within reach of a path of the other side for this fraction of its length
#: is that path's shoulder (a lip, or the base estimate's error beside it), and is dropped.
SHOULDER_FRACTION = 0.6
#: a path of the weaker side whose height is below this fraction of the stronger side's typical one is
#: dropped too: the rounded edges of a terrace between base levels, not a feature.
WEAK_FRACTION = 0.35


def _drop_shoulders(paths: list[FittedPath]) -> list[FittedPath]:
    """Drop ridges that hug a groove (and grooves that hug a ridge), keeping the stronger side, and
    paths of the weaker side much fainter than the stronger side's."""
    from scipy.spatial import cKDTree

    sides = {sg: [fp for fp in paths if fp.sign == sg] for sg in (-1.0, 1.0)}
    if not sides[-1.0] or not sides[1.0]:
        return paths
    amp = {sg: float(np.median([fp.measured.peak for fp in fs])) for sg, fs in sides.items()}
    strong = -1.0 if amp[-1.0] >= amp[1.0] else 1.0
    pts = [fit.sample(fp.segs, 1.0) for fp in sides[strong]]
    reach = np.concatenate([np.full(len(p), fp.measured.right - fp.measured.left) for p, fp in
                            zip(pts, sides[strong], strict=True)])
    tree = cKDTree(np.concatenate(pts))
    out = list(sides[strong])
    for fp in sides[-strong]:
        q = fit.sample(fp.segs, 1.0)
        d, i = tree.query(q)
        near = d <= reach[i] + (fp.measured.right - fp.measured.left) * 0.5 + 2.0
        if near.mean() < SHOULDER_FRACTION and fp.measured.peak >= WEAK_FRACTION * amp[strong]:
            out.append(fp)
    order = {id(fp): k for k, fp in enumerate(paths)}
    return sorted(out, key=lambda fp: order[id(fp)])


def _snap_junctions(paths: list[FittedPath], g: skeleton.Graph) -> None:
    """Move ends at a junction onto the through path's curve (exactly on it), through paths first."""
    through: dict[int, FittedPath] = {}
    for fp in paths:
        for n in fp.chain.through:
            through.setdefault(n, fp)
    for _ in range(3):
        for fp in paths:
            for at_start, node in ((True, fp.chain.start_node), (False, fp.chain.end_node)):
                if node is None or node not in through or through[node] is fp:
                    continue
                tp = through[node]
                j = g.nodes[node].xy
                k, tt, q = fit.closest_point(tp.segs, j)
                if at_start:
                    fp.segs[0].p0 = q.copy()
                else:
                    fp.segs[-1].p1 = q.copy()


def _avoid(fp: FittedPath, g: skeleton.Graph, junctions: set[int]) -> list[tuple[np.ndarray, float]]:
    out = []
    hw = fp.chain.half_width
    for n in list(fp.chain.through) + [fp.chain.start_node, fp.chain.end_node]:
        if n is not None and n in junctions:
            out.append((g.nodes[n].xy, 1.8 * max(g.node_half_width(n), hw) + 2.0))
    if not fp.chain.closed:
        for p, node, is_open in ((fp.segs[0].p0, fp.chain.start_node, fp.chain.open_start),
                                 (fp.segs[-1].p1, fp.chain.end_node, fp.chain.open_end)):
            if node not in junctions:
                out.append((p, 1.5 * hw + 1.0 if not is_open else 0.5))
    return out


def _is_junction_end(fp: FittedPath, node: int | None, junction_nodes: dict[tuple[float, int], float]) -> bool:
    """Whether the path ends on a junction of its pass's graph (not merely near one: a curve may stop
    beside a crossing)."""
    return node is not None and (fp.sign, node) in junction_nodes


def _used_junctions(paths: list[FittedPath], junctions: list[np.ndarray]) -> list[np.ndarray]:
    """Junctions where at least three path branches still meet."""
    out = []
    for j in junctions:
        branches = 0
        for fp in paths:
            r = 2.0 * fp.chain.half_width + 2.0
            if not fp.chain.closed:
                branches += int(np.linalg.norm(fp.segs[0].p0 - j) <= r) + int(np.linalg.norm(fp.segs[-1].p1 - j) <= r)
            d = fit.distances(fp.segs, j[None, :], 0.25)[0]
            near_end = not fp.chain.closed and min(np.linalg.norm(fp.segs[0].p0 - j),
                                                   np.linalg.norm(fp.segs[-1].p1 - j)) <= r
            if d <= r and not near_end:
                branches += 2
        if branches >= 3:
            out.append(j)
    return out


def _fit_rms(paths: list[FittedPath]) -> float:
    """RMS distance (px) of the sub-pixel centreline points each path was fitted to, to its curve."""
    sq, n = 0.0, 0
    for fp in paths:
        p = fp.chain.points
        if len(p):
            d = fit.distances(fp.segs, p)
            sq += float((d**2).sum())
            n += len(d)
    return float(np.sqrt(sq / n)) if n else 0.0


def _skeleton_rms(paths: list[FittedPath], skel: list[np.ndarray]) -> float:
    """RMS distance (px) of the skeleton's pixel centres to the nearest fitted curve."""
    if not paths or not skel:
        return 0.0
    from scipy.spatial import cKDTree

    allp = np.concatenate([fit.sample(fp.segs, 0.25) for fp in paths])
    d, _ = cKDTree(allp).query(np.concatenate(skel))
    return float(np.sqrt(np.mean(np.maximum(d - 0.125, 0.0) ** 2)))


def _uv(p: np.ndarray, w: int, h: int) -> list[float]:
    return [round(float(p[0]) / w, 9), round(1.0 - float(p[1]) / h, 9)]


def _document(paths: list[FittedPath], width: int, height: int, opts: Options,
              labels: np.ndarray | None) -> tuple[dict[str, Any], int]:
    shapes, signs, widths, peaks = [], [], [], []
    for fp in paths:
        c, w, pk = profiles.normalized(fp.measured)
        shapes.append(c)
        signs.append(fp.sign)
        widths.append(w)
        peaks.append(pk)
    samples = [fp.measured.samples for fp in paths]
    widths = profiles.shrink(widths, samples, signs)
    peaks = profiles.shrink(peaks, samples, signs)
    clusters = profiles.cluster(shapes, signs)
    prof_doc: dict[str, Any] = {}
    for k, cl in enumerate(clusters):
        wc = float(np.median([widths[i] for i in cl.members]))
        blur = float(np.median([paths[i].measured.blur for i in cl.members]))
        poly = profiles.cluster_profile(cl, opts.profile_points, blur / wc)
        dc = float(np.median([peaks[i] for i in cl.members]))
        name = ("groove" if cl.sign < 0 else "ridge") + f"-{k + 1}"
        pts = [[round(float(x) * wc / width, 9), round(float(cl.sign * hh * dc), 9)] for x, hh in poly]
        pts[0][1] = 0.0
        pts[-1][1] = 0.0
        prof_doc[name] = {"points": pts}
        for i in cl.members:
            paths[i].profile_id = name
            paths[i].width = widths[i] / wc
            paths[i].depth = peaks[i] / dc
    uv_samples = [np.array([_uv(p, width, height) for p in fit.sample(fp.segs, 2.0)]) for fp in paths]
    mats, mat_ids = materials.assign(uv_samples, labels)
    out_paths = []
    for k, fp in enumerate(paths):
        segs = []
        for s in fp.segs:
            if s.ctrl is None:
                segs.append({"kind": "line", "to": _uv(s.p1, width, height)})
            else:
                segs.append({"kind": "quad", "ctrl": _uv(s.ctrl, width, height), "to": _uv(s.p1, width, height)})
        caps = {(False, False): "both", (True, False): "end", (False, True): "start", (True, True): "none"}[
            (fp.chain.open_start, fp.chain.open_end)]
        entry: dict[str, Any] = {
            "id": ("g" if fp.sign < 0 else "r") + str(k + 1),
            "start": _uv(fp.segs[0].p0, width, height),
            "segments": segs,
            "profile": fp.profile_id,
            "material": mat_ids[k],
            "width": round(max(fp.width, 1e-6), 6),
            "depth": round(max(fp.depth, 1e-6), 6),
            "caps": caps if not fp.chain.closed else "both",
        }
        if fp.chain.closed:
            entry["closed"] = True
        tp = fp.measured.taper if fp.measured is not None else None
        if tp is not None:
            entry["perturbation"] = {"kind": "taper", "start": round(tp.start, 4), "end": round(tp.end, 4)}
        out_paths.append(entry)
    doc = {
        "format": "path-detail/paths",
        "version": 1,
        "materials": mats,
        "profiles": prof_doc,
        "paths": out_paths,
    }
    return doc, len(prof_doc)
