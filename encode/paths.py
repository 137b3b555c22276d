"""The paths.json model (format ``path-detail/paths``, version 1), validated with pydantic v2.

Coordinates are texture space: ``u`` right, ``v`` up, one tile is UV [0,1]^2. Profile points are
``(offset, height)`` in texture units: ``offset`` is lateral, positive to the *left* of the path's
direction of travel; ``height`` is relative to the base surface, negative below (grooves), positive above
(protrusions). ``docs/format.md`` documents every field; ``docs/geometry.md`` the solid they denote.

Use :func:`load_scene` (a file) or :func:`parse_scene` (a dict); both raise :class:`InputError` with the
JSON location of the first problem, and return the warnings of things they repaired (zero-length segments
dropped).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from . import tolerances as tol
from .errors import InputError

FORMAT = "path-detail/paths"
VERSION = 1

Finite = Annotated[float, Field(allow_inf_nan=False)]
Coord = Annotated[float, Field(allow_inf_nan=False, ge=tol.UV_MIN, le=tol.UV_MAX)]
ProfileCoord = Annotated[float, Field(allow_inf_nan=False, ge=-tol.PROFILE_MAX, le=tol.PROFILE_MAX)]
Point2 = tuple[Coord, Coord]
Unit = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]
RGB = tuple[Unit, Unit, Unit]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0.0)]
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0.0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- profiles and materials ------------------------------------------------------------------------


class Profile(_Model):
    """A cross-section: a polyline of ``(offset, height)`` points whose two ends lie on the base surface."""

    points: list[tuple[ProfileCoord, ProfileCoord]] = Field(min_length=2, max_length=tol.PROFILE_POINT_LIMIT)

    @field_validator("points")
    @classmethod
    def _check(cls, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        for where, (_, h) in (("first", pts[0]), ("last", pts[-1])):
            if abs(h) > tol.BASE_EPS:
                raise ValueError(f"the {where} point must lie on the base surface (height 0, got {h:g})")
        if all(abs(h) <= tol.BASE_EPS for _, h in pts):
            raise ValueError("the profile is flat: every point has height 0")
        bad = _self_intersection(pts)
        if bad is not None:
            raise ValueError(f"the profile intersects itself (facets {bad[0]} and {bad[1]})")
        return pts

    @property
    def one_sided(self) -> bool:
        xs = [x for x, _ in self.points]
        return min(xs) >= 0.0 or max(xs) <= 0.0

    @property
    def height_field(self) -> bool:
        """True when the offsets are monotone (no overhangs)."""
        xs = [x for x, _ in self.points]
        d = [b - a for a, b in zip(xs, xs[1:], strict=False)]
        return all(v >= 0 for v in d) or all(v <= 0 for v in d)


class Material(_Model):
    """Blinn-Phong material: linear RGB diffuse and specular colours in [0,1], shininess exponent."""

    diffuse: RGB = (0.8, 0.8, 0.8)
    specular: RGB = (0.2, 0.2, 0.2)
    shininess: Positive = 32.0


# --- segments and perturbations --------------------------------------------------------------------


class Line(_Model):
    kind: Literal["line"]
    to: Point2


class Quad(_Model):
    """Quadratic Bezier from the previous point through control point ``ctrl`` to ``to``."""

    kind: Literal["quad"]
    ctrl: Point2
    to: Point2


Segment = Annotated[Line | Quad, Field(discriminator="kind")]


class Taper(_Model):
    """Linear scale along the path: ``start`` at its beginning, ``end`` at its end (cracks: 1 -> 0)."""

    kind: Literal["taper"]
    start: NonNegative = 1.0
    end: NonNegative = 0.0


class Sine(_Model):
    """Scale ``1 + amplitude * sin(2 pi s / period + phase)``, ``s`` the arc length in texture units."""

    kind: Literal["sine"]
    amplitude: Annotated[float, Field(allow_inf_nan=False, ge=0.0, lt=1.0)]
    period: Positive
    phase: Finite = 0.0


class Sampled(_Model):
    """Scale sampled at evenly spaced arc lengths from the path's start to its end, linearly interpolated."""

    kind: Literal["sampled"]
    values: list[NonNegative] = Field(min_length=2, max_length=256)


Perturbation = Annotated[Taper | Sine | Sampled, Field(discriminator="kind")]


class PathStyle(_Model):
    """What every path has beside its geometry: its profile and how it is swept (paths.json's paths and
    world paths on a mesh, ``encode/worldpaths.py``, share it)."""

    id: str | None = None
    closed: bool = False
    profile: str
    material: str | None = None
    width: Positive = 1.0
    depth: Positive = 1.0
    caps: Literal["both", "start", "end", "none"] = "both"
    perturbation: Perturbation | None = None


class PathModel(PathStyle):
    """One path: a start point and line/quadratic segments, swept by a profile."""

    start: Point2
    segments: list[Segment] = Field(min_length=1)


class Scene(_Model):
    """A whole paths.json document."""

    format: Literal["path-detail/paths"]
    version: Literal[1]
    base_material: Material = Material()
    materials: dict[str, Material] = Field(default_factory=dict)
    profiles: dict[str, Profile] = Field(default_factory=dict)
    paths: list[PathModel] = Field(default_factory=list)


# --- loading ---------------------------------------------------------------------------------------

_TAGS = {"line", "quad", "taper", "sine", "sampled"}


def format_loc(loc: tuple[Any, ...]) -> str:
    """``('paths', 2, 'segments', 0, 'line', 'to')`` -> ``paths[2].segments[0].to``."""
    out = ""
    prev: Any = None
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in _TAGS and (isinstance(prev, int) or prev == "perturbation"):
            pass  # pydantic's discriminator tag, not a JSON key
        else:
            out += ("." if out else "") + str(part)
        prev = part
    return out or "(document)"


@dataclass
class LoadedScene:
    scene: Scene
    warnings: list[str] = field(default_factory=list)
    source: str = "<dict>"


def load_scene(path: str | FsPath) -> LoadedScene:
    """Read and validate a paths.json file. Raises :class:`InputError` (one line) on any problem."""
    return parse_scene(read_json(path), source=str(path))


def read_json(path: str | FsPath) -> Any:
    """Decode a JSON file strictly (NaN and Infinity rejected). Raises :class:`InputError` (one line)."""
    path = FsPath(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(path, f"cannot read: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise InputError.at(path, f"malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except _ConstantError as exc:
        raise InputError.at(path, str(exc)) from None
    return doc


class _ConstantError(ValueError):
    pass


def _reject_constant(name: str) -> float:
    raise _ConstantError(f"{name} is not a number JSON allows (NaN and Infinity are rejected)")


def parse_scene(doc: Any, source: str = "<dict>") -> LoadedScene:
    """Validate a decoded JSON document; see :func:`load_scene`."""
    if not isinstance(doc, dict):
        raise InputError.at(source, "the document must be a JSON object")
    if doc.get("format") != FORMAT:
        raise InputError.at(source, f"format: expected {FORMAT!r} (got {doc.get('format')!r})")
    if doc.get("version") != VERSION:
        raise InputError.at(source, f"version: this reader understands version {VERSION} (got {doc.get('version')!r})")
    try:
        scene = Scene.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        msg = err["msg"].removeprefix("Value error, ")
        got = err.get("input")
        extra = "" if isinstance(got, dict | list) or got is None else f" (got {got!r})"
        raise InputError.at(f"{source}: {format_loc(tuple(err['loc']))}", f"{msg}{extra}") from None
    for i, p in enumerate(scene.paths):
        if p.profile not in scene.profiles:
            raise InputError.at(f"{source}: paths[{i}].profile", f"unknown profile id {p.profile!r}")
        if p.material is not None and p.material not in scene.materials:
            raise InputError.at(f"{source}: paths[{i}].material", f"unknown material id {p.material!r}")
    scene, warnings = _drop_zero_length(scene, source)
    return LoadedScene(scene=scene, warnings=warnings, source=source)


def _drop_zero_length(scene: Scene, source: str) -> tuple[Scene, list[str]]:
    warnings: list[str] = []
    paths: list[PathModel] = []
    for i, p in enumerate(scene.paths):
        keep: list[Line | Quad] = []
        cur = p.start
        for j, s in enumerate(p.segments):
            pts = [cur, s.to] if isinstance(s, Line) else [cur, s.ctrl, s.to]
            if max(math.dist(pts[0], q) for q in pts[1:]) <= tol.ZERO_LENGTH:
                warnings.append(f"{source}: paths[{i}].segments[{j}]: zero-length segment dropped")
                continue
            keep.append(s)
            cur = s.to
        if not keep:
            warnings.append(f"{source}: paths[{i}]: every segment has zero length; path dropped")
            continue
        paths.append(p if len(keep) == len(p.segments) else p.model_copy(update={"segments": keep}))
    if len(paths) != len(scene.paths) or warnings:
        scene = scene.model_copy(update={"paths": paths})
    return scene, warnings


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of paths.json, generated from the models."""
    schema = Scene.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "path-detail paths.json, version 1"
    return schema


# --- geometry helpers ------------------------------------------------------------------------------


def _self_intersection(pts: list[tuple[float, float]]) -> tuple[int, int] | None:
    """Indices of the first two non-adjacent facets of a polyline that touch or cross, else None."""
    n = len(pts) - 1
    for i in range(n):
        for j in range(i + 2, n):
            if _segments_touch(pts[i], pts[i + 1], pts[j], pts[j + 1]):
                return i, j
    # adjacent facets that fold back onto each other overlap too
    for i in range(n - 1):
        a, b, c = pts[i], pts[i + 1], pts[i + 2]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])
        if abs(cross) <= 1e-15 and dot < 0:
            return i, i + 1
    return None


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a, b, p) -> bool:
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _segments_touch(a, b, c, d) -> bool:
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > 0) != (o2 > 0)) and ((o3 > 0) != (o4 > 0)) and o1 and o2 and o3 and o4:
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


SCHEMA_FILE = FsPath(__file__).with_name("paths.schema.json")


def write_schema(dest: str | FsPath = SCHEMA_FILE) -> None:
    """Regenerate ``encode/paths.schema.json``: ``python -m path_detail.encode.paths``."""
    FsPath(dest).write_text(json.dumps(json_schema(), indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_schema()
