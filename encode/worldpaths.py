"""World-space paths: polylines drawn in 3D on a mesh, carried into texture space (paper §4.1).

Contract: :func:`load_world_scene` / :func:`parse_world_scene` take a paths.json document whose
``world_paths`` (points on the mesh's surface, ``width`` / ``depth`` in world units) and a mesh (a file
through :func:`load_surface`, or any object with ``positions`` (n, 3), ``faces`` (m, 3) and ``uvs`` (n, 2),
such as the renderer's ``MeshData``), and return the validated texture-space scene: each world path
projected onto the surface, sampled along it, split at UV seams into open-ended pieces, refit by lines and
quadratics within ``fit_tol`` (UV) and scaled by the UV scale under it. Errors are :class:`InputError`
naming the path and point. The spec is ``docs/format.md``, "World-space paths"; the tolerances are the
``WORLD_*`` entries of ``encode/tolerances.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from pydantic import Field, TypeAdapter, ValidationError
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from . import tolerances as tol
from .kernel import curves, perturb
from .kernel.fit import fit_quad, greedy_cover, line_error
from .kernel.meshes import face_uv_scale, weld, xatlas_uv
from .meshfile import file_uv, read_trimesh
from .paths import (
    FORMAT,
    VERSION,
    Finite,
    InputError,
    LoadedScene,
    PathStyle,
    format_loc,
    parse_scene,
    read_json,
)

WORLD_KEY = "world_paths"


# --- the document's world part ---------------------------------------------------------------------


Point3 = tuple[Finite, Finite, Finite]


class WorldPath(PathStyle):
    """One path given in 3D on the mesh: a polyline of surface points; width and depth in world units."""

    points3d: list[Point3] = Field(min_length=2)


_WORLD_LIST = TypeAdapter(list[WorldPath])


# --- the mesh ----------------------------------------------------------------------------------------


class SurfaceMesh:
    """A triangle mesh with per-vertex UVs, prepared for projection and chart lookups.

    ``positions`` (n, 3) float64, ``faces`` (m, 3) int64, ``uvs`` (n, 2) float64. Derived:
    ``chart`` (m,) int, the UV chart of each face (faces joined across edges whose UVs agree);
    ``scale`` (m,) float64, world length per texture unit ``sqrt(|dP/du| |dP/dv|)`` (NaN where the UV
    triangle is degenerate); ``diagonal`` the bounding-box diagonal; ``step`` the sampling step.
    """

    def __init__(self, positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray, source: str = "<mesh>") -> None:
        self.positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        self.uvs = np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
        self.source = source
        if len(self.faces) == 0:
            raise InputError.at(source, "the mesh has no triangles")
        if len(self.uvs) != len(self.positions) or not np.isfinite(self.uvs).all():
            raise InputError.at(source, "the mesh needs one finite UV per vertex")
        if not np.isfinite(self.positions).all():
            raise InputError.at(source, "the mesh has non-finite vertex positions")
        self.tm = trimesh.Trimesh(self.positions, self.faces, process=False, validate=False)
        lo, hi = self.positions.min(0), self.positions.max(0)
        self.diagonal = float(np.linalg.norm(hi - lo)) or 1.0
        self.rep = weld(self.positions, self.diagonal * tol.WORLD_WELD_REL)
        self.chart, self.charts = _charts(self.faces, self.rep, self.uvs)
        self.scale = face_uv_scale(self.positions, self.faces, self.uvs)
        e = self.positions[self.faces] - self.positions[np.roll(self.faces, -1, axis=1)]
        lengths = np.linalg.norm(e, axis=2).ravel()
        lengths = lengths[lengths > 0]
        self.step = tol.WORLD_SAMPLE_STEP_EDGES * (float(np.median(lengths)) if len(lengths) else self.diagonal)
        self._uv_mesh: trimesh.Trimesh | None = None

    @property
    def uv_mesh(self) -> trimesh.Trimesh:
        """The UV layout as a flat mesh (z = 0), for point location in texture space."""
        if self._uv_mesh is None:
            v = np.column_stack([self.uvs, np.zeros(len(self.uvs))])
            self._uv_mesh = trimesh.Trimesh(v, self.faces, process=False, validate=False)
        return self._uv_mesh

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Closest surface points of ``pts`` (k, 3): ``(points (k, 3), distance (k,), face (k,), uv (k, 2))``."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        closest, dist, face = trimesh.proximity.closest_point(self.tm, pts)
        face = np.asarray(face, dtype=np.int64)
        return closest, np.asarray(dist), face, self.uv_at(closest, face)

    def uv_at(self, pts: np.ndarray, face: np.ndarray) -> np.ndarray:
        """UV (k, 2) of points ``pts`` (k, 3) on faces ``face`` (k,), barycentric weights clamped to the face."""
        tri = self.positions[self.faces[face]]
        bary = np.nan_to_num(trimesh.triangles.points_to_barycentric(tri, pts), nan=1.0 / 3.0)
        bary = np.clip(bary, 0.0, None)
        bary /= np.where(bary.sum(1, keepdims=True) > 0, bary.sum(1, keepdims=True), 1.0)
        return np.einsum("ki,kij->kj", bary, self.uvs[self.faces[face]])


def _charts(faces: np.ndarray, rep: np.ndarray, uvs: np.ndarray) -> tuple[np.ndarray, int]:
    """UV chart of every face: connected components over shared edges whose UVs agree on both faces."""
    m = len(faces)
    a = faces.ravel()
    b = np.roll(faces, -1, axis=1).ravel()
    owner = np.repeat(np.arange(m), 3)
    wa, wb = rep[a], rep[b]
    lo, hi = np.minimum(wa, wb), np.maximum(wa, wb)
    keep = lo != hi
    a, b, owner, lo, hi, wa = a[keep], b[keep], owner[keep], lo[keep], hi[keep], wa[keep]
    # the UV of the edge's welded ends (lo, hi) as seen from the owning face
    uv_lo = np.where((wa == lo)[:, None], uvs[a], uvs[b])
    uv_hi = np.where((wa == lo)[:, None], uvs[b], uvs[a])
    order = np.lexsort((hi, lo))
    lo, hi, owner, uv_lo, uv_hi = lo[order], hi[order], owner[order], uv_lo[order], uv_hi[order]
    same_edge = (lo[1:] == lo[:-1]) & (hi[1:] == hi[:-1])
    agree = (np.abs(uv_lo[1:] - uv_lo[:-1]).max(1) <= tol.WORLD_SEAM_UV_EPS) & (
        np.abs(uv_hi[1:] - uv_hi[:-1]).max(1) <= tol.WORLD_SEAM_UV_EPS)
    join = same_edge & agree
    i, j = owner[:-1][join], owner[1:][join]
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(m, m))
    count, label = connected_components(g, directed=False)
    return label.astype(np.int64), int(count)


def load_surface(path: str | Path) -> SurfaceMesh:
    """Load a mesh file as a :class:`SurfaceMesh` (UVs from the file; xatlas, as the renderer, if none)."""
    mesh = read_trimesh(path)
    positions = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    uv = file_uv(mesh)
    if uv is None:
        vmapping, faces, uv, _ = xatlas_uv(positions, faces)
        positions = positions[vmapping]
    return SurfaceMesh(positions, faces, uv, source=str(path))


def as_surface(mesh: Any) -> SurfaceMesh:
    """A :class:`SurfaceMesh` from a path, a SurfaceMesh, or an object with positions/faces/uvs."""
    if isinstance(mesh, SurfaceMesh):
        return mesh
    if isinstance(mesh, str | Path):
        return load_surface(mesh)
    return SurfaceMesh(mesh.positions, mesh.faces, mesh.uvs, source=str(getattr(mesh, "source", "") or "<mesh>"))


def json_schema() -> dict[str, Any]:
    """JSON Schema of a paths.json document with ``world_paths`` (the v1 schema plus that key)."""
    from .paths import json_schema as v1_schema

    schema = v1_schema()
    world = _WORLD_LIST.json_schema(ref_template="#/$defs/{model}")
    defs = schema.setdefault("$defs", {})
    for k, v in world.pop("$defs", {}).items():
        defs.setdefault(k, v)
    world["description"] = "Paths given in 3D on the mesh (encode --mesh): docs/format.md, World-space paths."
    schema["properties"][WORLD_KEY] = world
    schema["title"] = "path-detail paths.json, version 1, with world-space paths"
    return schema


# --- loading -----------------------------------------------------------------------------------------


def load_world_scene(path_json: str | Path, mesh: Any, fit_tol: float = tol.WORLD_FIT_TOL,
                     stats: dict | None = None, extend_seams: bool = True) -> LoadedScene:
    """Read a paths.json that may carry ``world_paths``, carry them onto ``mesh``'s UVs, validate.

    ``mesh`` is a mesh file, a :class:`SurfaceMesh` or an object with ``positions``/``faces``/``uvs``
    (it may be None when the document has no world paths). ``stats``, when given, receives counts
    (``world_paths``, ``pieces``, ``seam_splits``, ``seam_extensions``, ``samples``). ``extend_seams``:
    see :func:`convert_path`. Raises :class:`InputError` (one line, naming the file and the JSON
    location).
    """
    path = Path(path_json)
    doc = read_json(path)
    return parse_world_scene(doc, mesh, source=str(path), fit_tol=fit_tol, stats=stats, extend_seams=extend_seams)


def parse_world_scene(doc: Any, mesh: Any, source: str = "<dict>", fit_tol: float = tol.WORLD_FIT_TOL,
                      stats: dict | None = None, extend_seams: bool = True) -> LoadedScene:
    """:func:`load_world_scene` for a decoded JSON document."""
    if not isinstance(doc, dict):
        raise InputError.at(source, "the document must be a JSON object")
    if not (fit_tol > 0 and math.isfinite(fit_tol)):
        raise InputError(f"fit tolerance must be > 0 (got {fit_tol})")
    world_raw = doc.get(WORLD_KEY, [])
    rest = {k: v for k, v in doc.items() if k != WORLD_KEY}
    base = parse_scene(rest, source=source)  # the texture-space part, with its own error locations
    try:
        world = _WORLD_LIST.validate_python(world_raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        msg = err["msg"].removeprefix("Value error, ")
        got = err.get("input")
        extra = "" if isinstance(got, dict | list) or got is None else f" (got {got!r})"
        raise InputError.at(f"{source}: {format_loc((WORLD_KEY, *err['loc']))}", f"{msg}{extra}") from None
    for i, wp in enumerate(world):
        if wp.profile not in base.scene.profiles:
            raise InputError.at(f"{source}: {WORLD_KEY}[{i}].profile", f"unknown profile id {wp.profile!r}")
        if wp.material is not None and wp.material not in base.scene.materials:
            raise InputError.at(f"{source}: {WORLD_KEY}[{i}].material", f"unknown material id {wp.material!r}")
    counts = {"world_paths": len(world), "pieces": 0, "seam_splits": 0, "seam_extensions": 0, "samples": 0}
    if not world:
        if stats is not None:
            stats.update(counts)
        return LoadedScene(scene=base.scene, warnings=base.warnings, source=source)
    if mesh is None:
        raise InputError.at(source, f"{WORLD_KEY}: world-space paths need the mesh they lie on (--mesh model.obj)")
    surf = as_surface(mesh)
    warnings: list[str] = []
    out_paths = list(rest.get("paths", []))
    for i, wp in enumerate(world):
        extent = max(abs(x) for x, _ in base.scene.profiles[wp.profile].points)
        conv = convert_path(wp, surf, fit_tol, where=f"{source}: {WORLD_KEY}[{i}]", index=i, extent=extent,
                            extend_seams=extend_seams)
        out_paths += conv.paths
        warnings += conv.warnings
        counts["pieces"] += len(conv.paths)
        counts["seam_splits"] += conv.crossings
        counts["samples"] += conv.samples
        counts["seam_extensions"] += conv.extended
    rest["paths"] = out_paths
    rest.setdefault("format", FORMAT)
    rest.setdefault("version", VERSION)
    loaded = parse_scene(rest, source=source)
    loaded.warnings = warnings + loaded.warnings
    if stats is not None:
        stats.update(counts)
    return loaded


# --- one path ----------------------------------------------------------------------------------------


@dataclass
class Conversion:
    """The texture-space paths (v1 dicts) one world path became, and what was noticed on the way."""

    paths: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    crossings: int = 0
    samples: int = 0
    extended: int = 0  # open ends carried past an oblique seam crossing


@dataclass
class _Piece:
    uv: list[np.ndarray] = field(default_factory=list)
    xyz: list[np.ndarray] = field(default_factory=list)
    scale: list[float] = field(default_factory=list)
    open_start: bool = False
    open_end: bool = False
    start_edge: tuple | None = None  # the seam edge an open start lies on (see _seam_point)
    end_edge: tuple | None = None


def convert_path(wp: WorldPath, surf: SurfaceMesh, fit_tol: float = tol.WORLD_FIT_TOL, where: str = "world path",
                 index: int = 0, extent: float = 0.0, extend_seams: bool = True) -> Conversion:
    """Carry one world path onto ``surf``'s UV space: a list of v1 path dicts, split at seams.

    ``extent`` is the largest ``|offset|`` of the path's profile (profile units); with ``extend_seams``
    an open end where the path crosses a seam obliquely is carried past the seam (see
    :func:`_seam_extension`) so that the groove covers its chart right up to the seam."""
    name = f"{where} ({wp.id!r})" if wp.id else where
    C, dist, F, _ = surf.project(np.asarray(wp.points3d, dtype=np.float64))
    limit = tol.WORLD_OFF_SURFACE_REL * surf.diagonal
    far = np.nonzero(dist > limit)[0]
    if len(far):
        j = int(far[0])
        raise InputError(
            f"{name}.points3d[{j}]: the point is {dist[j]:.4g} from the surface of {surf.source} "
            f"(at most {limit:.4g}, {tol.WORLD_OFF_SURFACE_REL:g} of the mesh's bounding-box diagonal)")
    # dense samples on the surface between the given points: midpoint subdivision, each new midpoint of
    # two neighbouring surface points projected onto the surface (geodesic-ish: the points projected stay
    # close to the surface, where the closest point is well defined)
    if wp.closed:
        C, F = np.vstack([C, C[:1]]), np.concatenate([F, F[:1]])
    step = max(surf.step, float(np.linalg.norm(np.diff(C, axis=0), axis=1).sum()) / tol.WORLD_MAX_SAMPLES)
    C, F = _subdivide(surf, C, F, step)
    UV = surf.uv_at(C, F)
    conv = Conversion(samples=len(C))
    crossings = _locate_crossings(surf, C, F)
    conv.crossings = sum(len(v) for v in crossings.values())

    # walk the samples, cutting a new piece at every crossing
    pieces = [_Piece()]
    for k in range(len(C)):
        cur = pieces[-1]
        cur.uv.append(UV[k])
        cur.xyz.append(C[k])
        cur.scale.append(float(surf.scale[F[k]]))
        for q, uv_a, uv_b, fa, fb, edge_a, edge_b in crossings.get(k, []):
            cur.uv.append(uv_a)
            cur.xyz.append(q)
            cur.scale.append(float(surf.scale[fa]))
            cur.open_end, cur.end_edge = True, edge_a
            cur = _Piece(uv=[uv_b], xyz=[q], scale=[float(surf.scale[fb])], open_start=True, start_edge=edge_b)
            pieces.append(cur)
    if wp.closed and len(pieces) > 1:
        # the first and last pieces meet at the path's start: one piece, seam to seam
        last, first = pieces.pop(), pieces[0]
        pieces[0] = _Piece(uv=last.uv + first.uv[1:], xyz=last.xyz + first.xyz[1:],
                           scale=last.scale + first.scale[1:], open_start=True, open_end=True,
                           start_edge=last.start_edge, end_edge=first.end_edge)
    closed = wp.closed and conv.crossings == 0

    # arc lengths (world) for perturbations and scale averages
    total_world = 0.0
    spans = []
    for pc in pieces:
        xyz = np.array(pc.xyz)
        ell = np.linalg.norm(np.diff(xyz, axis=0), axis=1) if len(xyz) > 1 else np.zeros(0)
        spans.append((total_world, total_world + float(ell.sum()), ell))
        total_world += float(ell.sum())
    all_scale = np.array([s for pc in pieces for s in pc.scale])
    valid = all_scale[np.isfinite(all_scale)]
    if len(valid) == 0:
        raise InputError.at(name, "the mesh's UV mapping is degenerate under the path (zero UV area)")
    if valid.max() > tol.WORLD_SCALE_WARN_RATIO * valid.min():
        conv.warnings.append(
            f"{name}: the UV scale varies by a factor of {valid.max() / valid.min():.3g} along the path "
            f"(more than {tol.WORLD_SCALE_WARN_RATIO:g}); its width and depth are only right on average")
    fallback = float(np.mean(valid))
    # a path that starts, ends or turns exactly on a seam leaves pieces of no length there: dropped
    kept = [(pc, span) for pc, span in zip(pieces, spans, strict=True) if _uv_length(pc.uv) > tol.ZERO_LENGTH]
    if not kept:
        conv.warnings.append(f"{name}: the path has no length on the surface; dropped")
    base_id = wp.id or f"world_paths[{index}]"
    for n_piece, (pc, (s_a, s_b, ell)) in enumerate(kept):
        scale = _mean_scale(np.array(pc.scale), ell, fallback)
        uv = np.array(pc.uv)
        segments = fit_polyline(uv, fit_tol)
        start = [float(uv[0, 0]), float(uv[0, 1])]
        length_tex = _curve_length(start, segments)
        width_tex = wp.width / scale
        r = extent * width_tex * perturb.max_scale(wp.perturbation and wp.perturbation.model_dump())
        ext = [0.0, 0.0]  # extensions past the seam at the start, the end (texture units)
        if extend_seams and pc.open_end:
            t = _end_tangent(start, segments, at_end=True)
            ext[1] = _seam_extension(surf, uv[-1], t, pc.end_edge, r)
            if ext[1] > 0:
                segments.append(_line(uv[-1] + ext[1] * t))
        if extend_seams and pc.open_start:
            t = _end_tangent(start, segments, at_end=False)
            ext[0] = _seam_extension(surf, uv[0], t, pc.start_edge, r)
            if ext[0] > 0:
                segments.insert(0, _line(uv[0]))
                start = [float(x) for x in uv[0] + ext[0] * t]
        conv.extended += (ext[0] > 0) + (ext[1] > 0)
        cap_start = not pc.open_start and wp.caps in ("both", "start")
        cap_end = not pc.open_end and wp.caps in ("both", "end")
        caps = {(True, True): "both", (True, False): "start", (False, True): "end", (False, False): "none"}
        d: dict[str, Any] = {
            "id": base_id if len(kept) == 1 else f"{base_id}/{n_piece}",
            "start": start,
            "segments": segments,
            "closed": closed,
            "profile": wp.profile,
            "width": width_tex,
            "depth": wp.depth / scale,
            "caps": caps[(cap_start, cap_end)],
        }
        if wp.material is not None:
            d["material"] = wp.material
        if wp.perturbation is not None:
            # the extensions continue the path: world length per texture unit along this piece
            k = (s_b - s_a) / max(length_tex, 1e-300)
            d["perturbation"] = perturb.restrict(wp.perturbation.model_dump(), s_a - k * ext[0],
                                                 s_b + k * ext[1], total_world, length_tex + sum(ext))
        conv.paths.append(d)
    return conv


def _end_tangent(start: list[float], segments: list[dict], at_end: bool) -> np.ndarray:
    """Unit tangent (2,) pointing out of the curve at its end (``at_end``) or its start."""
    if at_end:
        s = segments[-1]
        prev = np.asarray(segments[-2]["to"] if len(segments) > 1 else start)
        d = np.asarray(s["to"]) - (np.asarray(s["ctrl"]) if s["kind"] == "quad" else prev)
    else:
        s = segments[0]
        d = np.asarray(start) - np.asarray(s["ctrl"] if s["kind"] == "quad" else s["to"])
    n = float(np.linalg.norm(d))
    return d / n if n > 0 else np.array([1.0, 0.0])


def _seam_extension(surf: SurfaceMesh, E: np.ndarray, t: np.ndarray, edge: tuple | None, r: float) -> float:
    """How far (UV) to carry an open end at ``E`` (outward unit tangent ``t``, half-extent ``r``) past the
    seam ``edge`` (``(uv0, uv1, uv inside, face)``) so that its end — the normal line at the new end —
    clears the seam across the whole width: ``r |tan a|``, ``a`` the angle between the path and the seam's
    normal, at most ``tol.WORLD_SEAM_EXTEND_MAX * r``. 0 where the crossing is square, and where the extended
    footprint would reach UV space of another chart (it must fall on no face, or on faces of the end's own
    chart)."""
    if edge is None or r <= 0:
        return 0.0
    e0, e1, inside, face = edge
    sv = np.asarray(e1, dtype=np.float64) - e0
    ls = float(np.linalg.norm(sv))
    if ls <= 0:
        return 0.0
    sv /= ls
    n_out = np.array([-sv[1], sv[0]])
    if (inside - e0) @ n_out > 0:
        n_out = -n_out
    c = float(t @ n_out)
    if c <= 0:
        return 0.0
    ext = min(r * abs(float(t @ sv)) / max(c, 1e-12), tol.WORLD_SEAM_EXTEND_MAX * r)
    if ext <= 1e-3 * r:
        return 0.0
    n = np.array([-t[1], t[0]])
    a = np.linspace(0.0, ext, 5)[1:]
    b = np.linspace(-r, r, 9)
    pts = (E + a[:, None, None] * t + b[None, :, None] * n).reshape(-1, 2)
    _, dist, fid = trimesh.proximity.closest_point(surf.uv_mesh, np.column_stack([pts, np.zeros(len(pts))]))
    ok = (np.asarray(dist) > 1e-9) | (surf.chart[np.asarray(fid, dtype=np.int64)] == surf.chart[face])
    return ext if ok.all() else 0.0


def _subdivide(surf: SurfaceMesh, C: np.ndarray, F: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Insert projected midpoints between surface points ``C`` (k, 3) (faces ``F``) until neighbours are at
    most ``step`` apart (or ``tol.WORLD_SUBDIVIDE_LEVELS`` rounds have passed, or ``tol.WORLD_MAX_SAMPLES``
    is reached)."""
    for _ in range(tol.WORLD_SUBDIVIDE_LEVELS):
        need = np.nonzero(np.linalg.norm(np.diff(C, axis=0), axis=1) > step)[0]
        if len(need) == 0 or len(C) + len(need) > tol.WORLD_MAX_SAMPLES:
            break
        mc, _, mf, _ = surf.project(0.5 * (C[need] + C[need + 1]))
        C = np.insert(C, need + 1, mc, axis=0)
        F = np.insert(F, need + 1, mf)
    return C, F


def _uv_length(uv: list[np.ndarray]) -> float:
    a = np.array(uv)
    return float(np.linalg.norm(np.diff(a, axis=0), axis=1).sum()) if len(a) > 1 else 0.0


def _mean_scale(scale: np.ndarray, ell: np.ndarray, fallback: float) -> float:
    """Average of per-sample scales weighted by the world length of the sample intervals."""
    s = np.where(np.isfinite(scale), scale, np.nan)
    if len(s) < 2 or ell.sum() <= 0:
        v = s[np.isfinite(s)]
        return float(v.mean()) if len(v) else fallback
    mid = 0.5 * (s[:-1] + s[1:])
    mid = np.where(np.isfinite(mid), mid, np.where(np.isfinite(s[:-1]), s[:-1], s[1:]))
    ok = np.isfinite(mid)
    if not ok.any() or ell[ok].sum() <= 0:
        return fallback
    return float((mid[ok] * ell[ok]).sum() / ell[ok].sum())


def _relation(surf: SurfaceMesh, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """How faces ``fa`` (k,) and ``fb`` (k,) meet in UV space: 0 continuous (the same face, or faces whose
    shared vertices carry the same UVs on both), 1 a seam edge between them (they share an edge whose
    UVs differ), 2 unknown (no shared vertex, or a seam through a shared vertex only)."""
    va, vb = surf.faces[fa], surf.faces[fb]
    shared = surf.rep[va][:, :, None] == surf.rep[vb][:, None, :]  # (k, 3, 3)
    uv_eq = np.abs(surf.uvs[va][:, :, None, :] - surf.uvs[vb][:, None, :, :]).max(-1) <= tol.WORLD_SEAM_UV_EPS
    n_shared = shared.any(2).sum(1)
    agree = np.all(~shared | uv_eq, axis=(1, 2))
    out = np.full(len(fa), 2, dtype=np.int64)
    out[(n_shared >= 1) & agree] = 0
    out[(n_shared >= 2) & ~agree] = 1
    out[fa == fb] = 0
    return out


def _locate_crossings(surf: SurfaceMesh, C: np.ndarray, F: np.ndarray) -> dict[int, list]:
    """Seam crossings between consecutive samples (surface points ``C`` (k, 3) on faces ``F`` (k,)):
    ``{k: [(point, uv_before, uv_after, face_before, face_after, edge_before, edge_after), …]}`` (edges as
    :func:`_seam_point` gives them) for the interval from sample
    ``k`` to ``k + 1``, in order along it. Intervals whose faces are not UV-continuous are halved (the
    midpoint projected) until every discontinuity lies between two faces sharing a seam edge."""
    out: dict[int, list] = {}
    status = _relation(surf, F[:-1], F[1:])
    for k in np.nonzero(status != 0)[0]:
        found: list = []
        stack = [(C[k], C[k + 1], int(F[k]), int(F[k + 1]), int(status[k]), 0)]
        while stack:  # depth first, the first half first: crossings come out in order
            ya, yb, fa, fb, st, depth = stack.pop()
            if st == 0:
                continue
            if st == 1 or depth >= tol.WORLD_SEAM_BISECT_STEPS:
                q, uv_a, uv_b, edge_a, edge_b = _seam_point(surf, ya, yb, fa, fb)
                found.append((q, uv_a, uv_b, fa, fb, edge_a, edge_b))
                continue
            ym, _, fm, _ = surf.project((0.5 * (ya + yb))[None])
            ym, fm = ym[0], int(fm[0])
            st1, st2 = _relation(surf, np.array([fa, fm]), np.array([fm, fb]))
            stack.append((ym, yb, fm, fb, int(st2), depth + 1))
            stack.append((ya, ym, fa, fm, int(st1), depth + 1))
        if found:
            out[int(k)] = found
    return out


def _seam_point(surf: SurfaceMesh, ya: np.ndarray, yb: np.ndarray, fa: int, fb: int):
    """Where the path from surface point ``ya`` (face ``fa``) to ``yb`` (face ``fb``) crosses the seam,
    and its UV on each side: on the faces' shared edge (the closest point of that edge's line to the
    segment ``ya``–``yb``) when they share one, on their shared vertex when they share only a vertex and
    the crossing is on it, else halfway, with clamped barycentric UVs. Returns ``(point, uv_a, uv_b,
    edge_a, edge_b)``, ``edge_x`` the seam edge on that side as ``(uv0, uv1, uv inside the face, face)``
    (None without a shared edge)."""
    rep = surf.rep
    va, vb = surf.faces[fa], surf.faces[fb]
    common = [int(x) for x in va if rep[x] in set(rep[vb].tolist())]
    if len(common) >= 2:
        e0a, e1a = common[0], common[1]
        e0b = int(vb[np.nonzero(rep[vb] == rep[e0a])[0][0]])
        e1b = int(vb[np.nonzero(rep[vb] == rep[e1a])[0][0]])
        p0, d = surf.positions[e0a], surf.positions[e1a] - surf.positions[e0a]
        w = yb - ya
        # closest points of the lines p0 + s d and ya + r w
        a11, a12, a22 = float(d @ d), float(d @ w), float(w @ w)
        b1, b2 = float(d @ (ya - p0)), float(w @ (ya - p0))
        det = a11 * a22 - a12 * a12
        if det > 1e-18 * max(a11 * a22, 1e-300):
            s = (b1 * a22 - a12 * b2) / det
        else:
            s = float(d @ (0.5 * (ya + yb) - p0)) / max(a11, 1e-300)
        s = float(np.clip(s, 0.0, 1.0))
        q = p0 + s * d
        uv_a = (1 - s) * surf.uvs[e0a] + s * surf.uvs[e1a]
        uv_b = (1 - s) * surf.uvs[e0b] + s * surf.uvs[e1b]
        edge_a = (surf.uvs[e0a], surf.uvs[e1a], surf.uvs[va].mean(0), fa)
        edge_b = (surf.uvs[e0b], surf.uvs[e1b], surf.uvs[vb].mean(0), fb)
        return q, uv_a, uv_b, edge_a, edge_b
    q = 0.5 * (ya + yb)
    if len(common) == 1:  # through a shared vertex: snap onto it when the crossing is that close
        v = common[0]
        # (the projection of a path running inside the surface jumps across the vertex: ya to yb)
        if np.linalg.norm(q - surf.positions[v]) <= np.linalg.norm(yb - ya) + 1e-6 * surf.diagonal:
            vb_copy = int(vb[np.nonzero(rep[vb] == rep[v])[0][0]])
            return surf.positions[v].copy(), surf.uvs[v].copy(), surf.uvs[vb_copy].copy(), None, None
    uv = surf.uv_at(np.array([q, q]), np.array([fa, fb]))
    return q, uv[0], uv[1], None, None


def _curve_length(start: list[float], segments: list[dict]) -> float:
    cur = np.asarray(start)
    total = 0.0
    for s in segments:
        to = np.asarray(s["to"])
        if s["kind"] == "line":
            total += float(np.linalg.norm(to - cur))
        else:
            total += float(curves.quad_length(np.stack([cur, np.asarray(s["ctrl"]), to]), 33))
        cur = to
    return total


# --- refitting: lines and quadratics within a tolerance -----------------------------------------------


def fit_polyline(pts: np.ndarray, tol_uv: float = tol.WORLD_FIT_TOL) -> list[dict]:
    """Lines and quadratic Béziers (v1 segment dicts) that follow the polyline ``pts`` (N, 2) within
    ``tol_uv`` both ways. Greedy: each segment is the longest run of points (exponential then binary
    search) that one line, or one quadratic with the run's ends fixed (``encode.kernel.fit``), still fits."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    out = [pts[0]]
    for p in pts[1:]:  # drop points that repeat the previous kept one
        if np.linalg.norm(p - out[-1]) > 10 * tol.ZERO_LENGTH:
            out.append(p)
    if np.any(out[-1] != pts[-1]):  # the real end point is kept
        if len(out) > 1:
            out[-1] = pts[-1]
        else:
            out.append(pts[-1])
    pts = np.array(out)
    return greedy_cover(len(pts), lambda i, j: _try_fit(pts[i : j + 1], tol_uv), first_step=2)


def _line(to: np.ndarray) -> dict:
    return {"kind": "line", "to": [float(to[0]), float(to[1])]}


def _try_fit(P: np.ndarray, tol_uv: float) -> dict | None:
    """A line, or a quadratic (at most ``WORLD_QUAD_MAX_POINTS`` points), from ``P[0]`` to ``P[-1]`` within
    ``tol_uv`` of the points both ways, its control point inside the UV range; None if neither fits."""
    if line_error(P[1:-1], P[0], P[-1]) <= tol_uv:
        return _line(P[-1])
    if len(P) < 3 or len(P) > tol.WORLD_QUAD_MAX_POINTS:
        return None
    c, err = fit_quad(P)
    if not np.isfinite(err) or not np.isfinite(c).all():
        return None
    curve = curves.quad_point(np.stack([P[0], c, P[-1]]), np.linspace(0.0, 1.0, 65))
    err = max(curves.polyline_distance(P, curve).max(), curves.polyline_distance(curve, P).max())
    if err > tol_uv or not np.all((c >= tol.UV_MIN) & (c <= tol.UV_MAX)):
        return None
    return {"kind": "quad", "ctrl": [float(c[0]), float(c[1])], "to": [float(P[-1, 0]), float(P[-1, 1])]}
