"""Read an SVG drawing as a paths.json (version 1) scene.

Contract: :func:`read_svg` parses a file and returns :func:`~path_detail.encode.paths.parse_scene`'s
:class:`LoadedScene` (UV, ``v`` up), so every paths.json check applies; :func:`svg_to_document` returns the
paths.json document (a plain dict) it validates. Strokes of ``<path d>`` and the basic shapes become paths
(cubics and arcs as quadratics within ``tolerance``, UV); ``data-profile``, ``data-depth``,
``data-material``, ``data-caps`` and ``data-profile-points`` choose the cross-section (:data:`PROFILES`,
:data:`MATERIALS`). Errors are :class:`InputError`, one line naming the file and, where one is to blame, the
element. The spec, with the exact rules, is ``docs/format.md``, "SVG"; the defaults and limits are the
``SVG_*`` entries of ``encode/tolerances.py``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from . import tolerances as tol
from .kernel.colour import srgb_to_linear
from .kernel.curves import arc_to_quads, cubic_to_quads
from .paths import FORMAT, VERSION, InputError, LoadedScene, parse_scene

SVG_NS = "http://www.w3.org/2000/svg"

#: built-in profiles ``(offset, height)``: full width 1, max |height| 0.5 (see the module docstring).
PROFILES: dict[str, list[tuple[float, float]]] = {
    "v": [(-0.5, 0.0), (0.0, -0.5), (0.5, 0.0)],
    "u": [
        (round(-0.5 * math.cos(k * math.pi / 8), 12) + 0.0, round(-0.5 * math.sin(k * math.pi / 8), 12) + 0.0)
        for k in range(9)
    ],
    "box": [(-0.5, 0.0), (-0.5, -0.5), (0.5, -0.5), (0.5, 0.0)],
    "ridge": [(-0.5, 0.0), (0.0, 0.5), (0.5, 0.0)],
    "letter": [(-0.5, 0.0), (-0.5, 0.5), (0.5, 0.5), (0.5, 0.0)],
}
#: the largest |height| of every built-in profile; ``depth = data-depth * width / PROFILE_DEPTH``.
PROFILE_DEPTH = 0.5

#: built-in materials (paths.json material objects, linear RGB); ``"default"`` means the base material.
MATERIALS: dict[str, dict[str, Any]] = {
    "steel": {"diffuse": [0.4, 0.42, 0.45], "specular": [0.6, 0.6, 0.6], "shininess": 64.0},
    "gold": {"diffuse": [0.45, 0.32, 0.09], "specular": [0.9, 0.72, 0.35], "shininess": 96.0},
    "stone": {"diffuse": [0.45, 0.43, 0.4], "specular": [0.05, 0.05, 0.05], "shininess": 8.0},
    "dark": {"diffuse": [0.05, 0.05, 0.055], "specular": [0.15, 0.15, 0.15], "shininess": 32.0},
}


_CAPS = ("both", "start", "end", "none")
_SKIP = {
    "defs",
    "clipPath",
    "mask",
    "symbol",
    "marker",
    "pattern",
    "metadata",
    "title",
    "desc",
    "style",
    "linearGradient",
    "radialGradient",
    "filter",
    "script",
    "foreignObject",
}
_WARN = {"text", "use", "image", "svg", "switch"}
_SHAPES = {"path", "line", "polyline", "polygon", "rect", "circle", "ellipse"}
_UNITS = {"": 1.0, "px": 1.0, "mm": 96 / 25.4, "cm": 96 / 2.54, "in": 96.0, "pt": 96 / 72, "pc": 16.0}
_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_LENGTH = re.compile(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(px|mm|cm|in|pt|pc|%)?\s*")
_ARGC = {"M": 2, "L": 2, "H": 1, "V": 1, "Q": 4, "T": 2, "C": 6, "S": 4, "A": 7, "Z": 0}


class _Bad(ValueError):
    """A problem in one element; turned into an :class:`InputError` naming the file and the element."""


# --- entry points ----------------------------------------------------------------------------------


def read_svg(path: str | FsPath, *, tolerance: float = tol.SVG_TOLERANCE) -> LoadedScene:
    """Read an SVG file as a validated scene (UV, ``v`` up). Raises :class:`InputError` (one line)."""
    doc, warnings, labels = _convert(FsPath(path), tolerance)
    return _validate(doc, str(path), warnings, labels)


def svg_to_document(text_or_path: str | FsPath, tolerance: float = tol.SVG_TOLERANCE) -> dict[str, Any]:
    """The paths.json document (a dict, not yet validated) of SVG text or of an SVG file.

    A :class:`pathlib.Path`, or a string without ``<``, is a file name; any other string is SVG text.
    """
    return _convert(text_or_path, tolerance)[0]


def _validate(doc: dict[str, Any], source: str, warnings: list[str], labels: list[str]) -> LoadedScene:
    def name(msg: str) -> str:
        return re.sub(r"paths\[(\d+)\]", lambda m: f"{m.group(0)} ({labels[int(m.group(1))]})", msg, count=1)

    try:
        loaded = parse_scene(doc, source=source)
    except InputError as exc:
        raise InputError(name(str(exc)), location=exc.location and name(exc.location)) from None
    loaded.warnings = warnings + [name(w) for w in loaded.warnings]
    return loaded


def _convert(src: str | FsPath, tolerance: float) -> tuple[dict[str, Any], list[str], list[str]]:
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0 (got {tolerance!r})")
    data: str | bytes
    if isinstance(src, str) and "<" in src:
        source, data = "<svg text>", src
    else:
        source = str(src)
        try:
            data = FsPath(src).read_bytes()
        except OSError as exc:
            raise InputError.at(source, f"cannot read: {exc.strerror or exc}") from None
    text = data if isinstance(data, str) else data.decode("latin-1") + data.decode("utf-16", "ignore")
    if "<!ENTITY" in text:
        raise InputError.at(source, "entity declarations (<!ENTITY) are not accepted")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise InputError.at(source, f"not well-formed XML: {exc}") from None
    ns, tag = _split(root.tag)
    if tag != "svg" or ns not in ("", SVG_NS):
        raise InputError.at(source, f"the root element is <{root.tag}>, not <svg>")
    try:
        view = _viewbox(root)
    except _Bad as exc:
        raise InputError.at(source, f"<svg>: {exc}") from None
    reader = _Reader(source, view, tolerance)
    reader.walk(root, [root], np.eye(3))
    return reader.document(), reader.warnings, reader.labels


# --- the document walk -----------------------------------------------------------------------------


class _Reader:
    def __init__(self, source: str, view: tuple[float, float, float, float], tolerance: float):
        self.source, self.view, self.tol = source, view, tolerance
        minx, miny, w, h = view
        self.to_uv = np.array([[1 / w, 0, -minx / w], [0, -1 / h, 1 + miny / h], [0, 0, 1]])
        self.paths: list[dict[str, Any]] = []
        self.labels: list[str] = []
        self.warnings: list[str] = []
        self.counts: dict[str, int] = {}
        self.profiles: set[str] = set()
        self.exact_profiles: dict[str, list[list[float]]] = {}
        self.materials: dict[str, dict[str, Any]] = {}

    def document(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"format": FORMAT, "version": VERSION}
        if self.materials:
            doc["materials"] = dict(sorted(self.materials.items()))
        doc["profiles"] = {k: {"points": [list(p) for p in PROFILES[k]]} for k in sorted(self.profiles)}
        doc["profiles"].update({k: {"points": v} for k, v in sorted(self.exact_profiles.items())})
        doc["paths"] = self.paths
        return doc

    def walk(self, el: ET.Element, chain: list[ET.Element], ctm: np.ndarray) -> None:
        for child in el:
            ns, tag = _split(child.tag) if isinstance(child.tag, str) else ("?", "")
            if ns not in ("", SVG_NS) or tag in _SKIP:
                continue
            n = self.counts[tag] = self.counts.get(tag, 0) + 1
            label = f'<{tag} id="{child.get("id")}">' if child.get("id") else f"{tag}[{n}]"
            styles = chain + [child]
            if _prop(styles[-1:], "display") == "none":
                continue
            try:
                m = ctm @ _transform(child.get("transform", ""))
                if tag in _SHAPES:
                    if _prop(styles, "visibility") not in ("hidden", "collapse"):
                        self.shape(child, tag, n, label, styles, m)
                elif tag in _WARN:
                    self.warnings.append(f"{self.source}: {label}: <{tag}> is not supported; ignored")
                else:
                    self.walk(child, styles, m)
            except _Bad as exc:
                raise InputError.at(f"{self.source}: {label}", str(exc)) from None

    def shape(self, el: ET.Element, tag: str, n: int, label: str, styles: list[ET.Element], ctm: np.ndarray) -> None:
        subpaths = _path_data(el.get("d", "")) if tag == "path" else _basic_shape(el, tag)
        if not subpaths:
            self.warnings.append(f"{self.source}: {label}: no geometry; ignored")
            return
        m = self.to_uv @ ctm
        with np.errstate(all="ignore"):
            det = abs(float(np.linalg.det(ctm[:2, :2])))
        if not (np.isfinite(m).all() and 0 < det < math.inf):
            raise _Bad("transform: the composed transform is singular or not finite")
        sw = _prop(styles, "stroke-width")
        if sw is None:
            width = tol.SVG_DEFAULT_WIDTH_FRACTION
        else:
            width = _length(sw, "stroke-width", self.view) * math.sqrt(det) / self.view[2]
            if not width > 0:
                raise _Bad(f"stroke-width: must be > 0 (got {sw!r})")
        attrs = self.attributes(styles, width, math.sqrt(det) / self.view[2])
        base = el.get("id") or f"{tag}[{n}]"
        kept = 0
        for k, (start, segs, closed) in enumerate(subpaths):
            where = label if len(subpaths) == 1 else f"{label} subpath {k + 1}"
            out = self.segments(start, segs, m, where)
            if not out:
                self.warnings.append(f"{self.source}: {where}: no segments; ignored")
                continue
            p0 = _uv(m, start)
            if closed:
                last = out[-1]["to"]
                if math.dist(last, p0) <= tol.NODE_EPS:
                    out[-1]["to"] = p0
                    if out[-1]["kind"] == "line" and len(out) > 1:
                        out.pop()
            kept += 1
            pid = base if kept == 1 else f"{base}#{kept}"
            self.paths.append({"id": pid, "start": p0, "segments": out, "closed": closed, **attrs})
            self.labels.append(where)

    def attributes(self, styles: list[ET.Element], width: float, uv_per_unit: float) -> dict[str, Any]:
        points = _prop(styles, "data-profile-points")
        if points is not None:
            out = self.exact_profile(points, uv_per_unit)
        else:
            out = self.builtin_profile(styles, width)
        caps = _prop(styles, "data-caps") or "both"
        if caps not in _CAPS:
            raise _Bad(f"data-caps: expected one of {', '.join(_CAPS)} (got {caps!r})")
        out["caps"] = caps
        material = _material(_prop(styles, "data-material"))
        if material is not None:
            self.materials[material[0]] = material[1]
            out["material"] = material[0]
        return out

    def exact_profile(self, text: str, uv_per_unit: float) -> dict[str, Any]:
        """``data-profile-points``: the profile itself, ``offset,height`` pairs in user units (heights
        negative below the base), as ``vectorize --svg`` writes it; wins over ``data-profile`` and
        ``data-depth`` and over ``stroke-width`` for the width."""
        try:
            pts = np.array([[float(v) for v in pair.split(",")] for pair in text.replace(";", " ").split()])
        except ValueError:
            raise _Bad(f"data-profile-points: expected 'offset,height' pairs (got {text[:40]!r})") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.isfinite(pts).all():
            raise _Bad("data-profile-points: expected at least two finite 'offset,height' pairs")
        pts = pts * uv_per_unit
        w = 2.0 * float(np.abs(pts[:, 0]).max())
        d = 2.0 * float(np.abs(pts[:, 1]).max())
        if not (w > 0 and d > 0):
            raise _Bad("data-profile-points: the profile has no width or no depth")
        norm = [[round(float(x) / w, 9), round(float(h) / d, 9)] for x, h in pts]
        key = "svg-" + hashlib.sha1(json.dumps(norm).encode()).hexdigest()[:10]
        self.exact_profiles[key] = norm
        return {"profile": key, "width": w, "depth": d}

    def builtin_profile(self, styles: list[ET.Element], width: float) -> dict[str, Any]:
        profile = _prop(styles, "data-profile") or tol.SVG_DEFAULT_PROFILE
        if profile not in PROFILES:
            raise _Bad(f"data-profile: unknown profile {profile!r} (built-in: {', '.join(PROFILES)})")
        raw = _prop(styles, "data-depth")
        try:
            frac = tol.SVG_DEFAULT_DEPTH if raw is None else float(raw)
        except ValueError:
            raise _Bad(f"data-depth: not a number ({raw!r})") from None
        if not (frac > 0 and math.isfinite(frac)):
            raise _Bad(f"data-depth: must be > 0 (got {raw!r})")
        self.profiles.add(profile)
        return {"profile": profile, "width": width, "depth": frac * width / PROFILE_DEPTH}

    def segments(self, start, segs, m, where: str) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        cur = _uv(m, start)
        for seg in segs:
            kind = seg[0]
            pts = [seg[-1]] if kind == "A" else seg[1:]
            if not all(abs(v) < tol.SVG_FAR for p in [start, *pts] for v in _uv(m, p)):
                raise _Bad("coordinates far outside the tile")
            if kind == "L":
                out.append({"kind": "line", "to": _uv(m, seg[1])})
            elif kind == "Q":
                out.append({"kind": "quad", "ctrl": _uv(m, seg[1]), "to": _uv(m, seg[2])})
            elif kind == "C":
                pts = [np.array(cur)] + [(m @ [*p, 1.0])[:2] for p in seg[1:]]
                quads, capped = cubic_to_quads(*pts, self.tol)
                out += [{"kind": "quad", "ctrl": _pt(c), "to": _pt(p)} for c, p in quads]
                out[-1]["to"] = _uv(m, seg[3])
                if capped:
                    self.warnings.append(f"{self.source}: {where}: a cubic needs over {tol.SVG_MAX_PIECES} quadratics")
            else:  # "A": (rx, ry, phi_deg, large, sweep, p0, p1)
                try:
                    quads, capped = arc_to_quads(seg[1:], m, self.tol)
                except ValueError as exc:
                    raise _Bad(f"d: {exc}") from None
                out += [{"kind": "quad", "ctrl": _pt(c), "to": _pt(p)} for c, p in quads]
                if quads:
                    out[-1]["to"] = _uv(m, seg[7])
                if capped:
                    self.warnings.append(f"{self.source}: {where}: an arc needs over {tol.SVG_MAX_PIECES} quadratics")
            if out:
                cur = out[-1]["to"]
        return out


# --- path data -------------------------------------------------------------------------------------


def _path_data(d: str) -> list[tuple[tuple[float, float], list[tuple], bool]]:
    """Subpaths ``(start, segments, closed)`` of a ``d`` attribute, absolute user coordinates.

    Segments: ``("L", p)``, ``("Q", c, p)``, ``("C", c1, c2, p)``,
    ``("A", rx, ry, phi_deg, large, sweep, p_from, p)``.
    """
    subpaths: list[tuple[tuple[float, float], list[tuple], bool]] = []
    cur = start = (0.0, 0.0)
    segs: list[tuple] | None = None
    prev = ""  # the previous command (uppercase), for S and T reflections
    last_ctrl = cur
    for cmd, a in _commands(d):
        up, rel = cmd.upper(), cmd.islower()
        ox, oy = cur if rel else (0.0, 0.0)
        if up == "M":
            if segs is not None:
                subpaths.append((start, segs, False))
            cur = start = (a[0] + ox, a[1] + oy)
            segs, prev = [], "M"
            continue
        if up == "Z":
            if segs is not None:
                subpaths.append((start, segs, True))
            segs, cur, prev = None, start, "Z"
            continue
        if segs is None:  # drawing after Z: a new subpath from the start point
            segs, start = [], cur
        if up == "L":
            p = (a[0] + ox, a[1] + oy)
            seg = ("L", p)
        elif up == "H":
            p = (a[0] + ox, cur[1])
            seg = ("L", p)
        elif up == "V":
            p = (cur[0], a[0] + oy)
            seg = ("L", p)
        elif up in ("Q", "T"):
            if up == "Q":
                c = (a[0] + ox, a[1] + oy)
                p = (a[2] + ox, a[3] + oy)
            else:
                c = _reflect(last_ctrl, cur) if prev in ("Q", "T") else cur
                p = (a[0] + ox, a[1] + oy)
            seg, last_ctrl = ("Q", c, p), c
        elif up in ("C", "S"):
            if up == "C":
                c1, c2, p = (a[0] + ox, a[1] + oy), (a[2] + ox, a[3] + oy), (a[4] + ox, a[5] + oy)
            else:
                c1 = _reflect(last_ctrl, cur) if prev in ("C", "S") else cur
                c2, p = (a[0] + ox, a[1] + oy), (a[2] + ox, a[3] + oy)
            seg, last_ctrl = ("C", c1, c2, p), c2
        else:  # A
            p = (a[5] + ox, a[6] + oy)
            rx, ry = abs(a[0]), abs(a[1])
            if p == cur:
                prev = "A"
                continue
            flat = min(rx, ry) == 0 or math.dist(cur, p) / min(rx, ry) < 1e-12  # sagitta < 1e-13 chord
            seg = ("L", p) if flat else ("A", rx, ry, a[2], bool(a[3]), bool(a[4]), cur, p)
        segs.append(seg)
        cur, prev = p, up
    if segs is not None:
        subpaths.append((start, segs, False))
    return subpaths


def _reflect(c: tuple[float, float], about: tuple[float, float]) -> tuple[float, float]:
    return (2 * about[0] - c[0], 2 * about[1] - c[1])


def _commands(d: str) -> list[tuple[str, list[float]]]:
    """Tokenize path data into ``(command, args)``, expanding implicit repeats (``M x y x y`` -> M, L).

    Lenient about separators: whitespace and commas may stand anywhere between tokens.
    """
    out: list[tuple[str, list[float]]] = []
    i, n, cmd = 0, len(d), ""
    while True:
        i = _skip(d, i)
        if i >= n:
            return out
        ch = d[i]
        if ch.isalpha():
            if ch.upper() not in _ARGC:
                raise _Bad(f"d: unknown command {ch!r} at character {i}")
            if not out and ch not in "Mm":
                raise _Bad("d: path data must begin with a moveto (M or m)")
            cmd, i = ch, i + 1
            if cmd in "Zz":
                out.append((cmd, []))
                continue
        elif not cmd or cmd in "Zz":
            raise _Bad(f"d: expected a command at character {i}, found {ch!r}")
        elif cmd in "Mm":
            cmd = "l" if cmd == "m" else "L"  # coordinates repeated after a moveto are linetos
        args: list[float] = []
        for k in range(_ARGC[cmd.upper()]):
            i = _skip(d, i)
            if cmd in "Aa" and k in (3, 4):
                if i >= n or d[i] not in "01":
                    raise _Bad(f"d: expected an arc flag (0 or 1) at character {i}")
                args.append(float(d[i]))
                i += 1
                continue
            mt = _NUM.match(d, i)
            if not mt:
                raise _Bad(f"d: expected a number at character {i} ({cmd} takes {_ARGC[cmd.upper()]})")
            args.append(_finite(mt.group(), "d"))
            i = mt.end()
        out.append((cmd, args))


def _skip(s: str, i: int) -> int:
    while i < len(s) and s[i] in " \t\r\n\f,":
        i += 1
    return i


def _basic_shape(el: ET.Element, tag: str) -> list[tuple[tuple[float, float], list[tuple], bool]]:
    """``<line>``, ``<polyline>``, ``<polygon>``, ``<rect>``, ``<circle>``, ``<ellipse>`` as subpaths."""

    def num(name: str, default: float | None = 0.0) -> float:
        raw = el.get(name)
        if raw is None or raw.strip() in ("", "auto"):
            if default is None:
                return math.nan
            return default
        return _length(raw, name, None)

    if tag == "line":
        return [((num("x1"), num("y1")), [("L", (num("x2"), num("y2")))], False)]
    if tag in ("polyline", "polygon"):
        vals = [_finite(v, "points") for v in _NUM.findall(el.get("points", ""))]
        pts = list(zip(vals[0::2], vals[1::2], strict=False))
        if len(pts) < 2:
            return []
        return [(pts[0], [("L", p) for p in pts[1:]], tag == "polygon")]
    if tag == "circle":
        rx = ry = num("r")
    elif tag == "ellipse":
        rx, ry = num("rx", None), num("ry", None)
        rx, ry = (ry if math.isnan(rx) else rx), (rx if math.isnan(ry) else ry)
    else:  # rect
        x, y, w, h = num("x"), num("y"), num("width"), num("height")
        if w <= 0 or h <= 0:
            return []
        rx, ry = num("rx", None), num("ry", None)
        rx, ry = (ry if math.isnan(rx) else rx), (rx if math.isnan(ry) else ry)
        rx, ry = (0.0 if math.isnan(rx) else min(abs(rx), w / 2)), (0.0 if math.isnan(ry) else min(abs(ry), h / 2))
        if rx == 0 or ry == 0:
            return [((x, y), [("L", (x + w, y)), ("L", (x + w, y + h)), ("L", (x, y + h))], True)]
        corners = [
            ((x + w - rx, y), (x + w, y + ry)),
            ((x + w, y + h - ry), (x + w - rx, y + h)),
            ((x + rx, y + h), (x, y + h - ry)),
            ((x, y + ry), (x + rx, y)),
        ]
        segs: list[tuple] = []
        cur = (x + rx, y)
        for a, b in corners:
            if a != cur:
                segs.append(("L", a))
            segs.append(("A", rx, ry, 0.0, False, True, a, b))
            cur = b
        return [((x + rx, y), segs, True)]
    if math.isnan(rx) or math.isnan(ry) or rx <= 0 or ry <= 0:
        return []
    cx, cy = num("cx"), num("cy")
    e, w_ = (cx + rx, cy), (cx - rx, cy)
    return [(e, [("A", rx, ry, 0.0, False, True, e, w_), ("A", rx, ry, 0.0, False, True, w_, e)], True)]


# --- attributes ------------------------------------------------------------------------------------


def _finite(text: str, what: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Bad(f"{what}: number out of range ({text!r})")
    return value


def _split(tag: str) -> tuple[str, str]:
    if tag.startswith("{"):
        ns, _, local = tag[1:].partition("}")
        return ns, local
    return "", tag


def _style(el: ET.Element) -> dict[str, str]:
    out = {}
    for decl in el.get("style", "").split(";"):
        key, sep, val = decl.partition(":")
        if sep:
            out[key.strip()] = val.replace("!important", "").strip()
    return out


def _prop(chain: list[ET.Element], name: str) -> str | None:
    """A property from the innermost element that sets it (inline style before the attribute)."""
    for el in reversed(chain):
        val = _style(el).get(name, el.get(name))
        if val is not None and val.strip() not in ("", "inherit"):
            return val.strip()
    return None


def _length(raw: str, name: str, view: tuple[float, float, float, float] | None) -> float:
    mt = _LENGTH.fullmatch(raw)
    if not mt:
        raise _Bad(f"{name}: not a length ({raw!r})")
    value, unit = _finite(mt.group(1), name), mt.group(2) or ""
    if unit == "%":
        if view is None:
            raise _Bad(f"{name}: percentages are not supported here ({raw!r})")
        return value / 100 * math.hypot(view[2], view[3]) / math.sqrt(2)
    return value * _UNITS[unit]


def _viewbox(root: ET.Element) -> tuple[float, float, float, float]:
    raw = root.get("viewBox")
    if raw is not None:
        vals = re.split(r"[\s,]+", raw.strip())
        try:
            minx, miny, w, h = (float(v) for v in vals)
        except ValueError:
            raise _Bad(f"viewBox: expected 'minx miny width height' (got {raw!r})") from None
        if not (w > 0 and h > 0 and all(map(math.isfinite, (minx, miny, w, h)))):
            raise _Bad(f"viewBox: width and height must be > 0 (got {raw!r})")
        return minx, miny, w, h
    if root.get("width") is None or root.get("height") is None:
        raise _Bad("no viewBox and no width and height: cannot map the drawing onto the UV tile")
    w, h = _length(root.get("width", ""), "width", None), _length(root.get("height", ""), "height", None)
    if not (w > 0 and h > 0):
        raise _Bad(f"width and height must be > 0 (got {root.get('width')!r}, {root.get('height')!r})")
    return 0.0, 0.0, w, h


_FUNC = re.compile(r"[\s,]*([A-Za-z]+)\s*\(([^)]*)\)")
_NUMS = re.compile(rf"[\s,]*(?:{_NUM.pattern}[\s,]*)*")
_FUNC_ARGC = {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3), "skewX": (1,), "skewY": (1,)}


def _transform(raw: str) -> np.ndarray:
    """The 3x3 matrix of an SVG ``transform`` list (the rightmost applies first)."""
    m = np.eye(3)
    i = 0
    while raw[i:].strip(" \t\r\n\f,"):
        mt = _FUNC.match(raw, i)
        if not mt or mt.group(1) not in _FUNC_ARGC or not _NUMS.fullmatch(mt.group(2)):
            raise _Bad(f"transform: cannot read {raw[i:].strip()!r}")
        fn, vals = mt.group(1), [_finite(v, "transform") for v in _NUM.findall(mt.group(2))]
        if len(vals) not in _FUNC_ARGC[fn]:
            raise _Bad(
                f"transform: {fn} takes {' or '.join(map(str, _FUNC_ARGC[fn]))} numbers (got {mt.group().strip()!r})"
            )
        i = mt.end()
        if fn == "matrix":
            a, b, c, d, e, f = vals
            t = np.array([[a, c, e], [b, d, f], [0, 0, 1]])
        elif fn == "translate":
            t = np.array([[1, 0, vals[0]], [0, 1, vals[1] if len(vals) > 1 else 0.0], [0, 0, 1]])
        elif fn == "scale":
            t = np.diag([vals[0], vals[-1], 1.0])
        elif fn == "rotate":
            c, s = math.cos(math.radians(vals[0])), math.sin(math.radians(vals[0]))
            cx, cy = (vals[1], vals[2]) if len(vals) == 3 else (0.0, 0.0)
            t = np.array([[c, -s, cx - c * cx + s * cy], [s, c, cy - s * cx - c * cy], [0, 0, 1]])
        else:
            k = math.tan(math.radians(vals[0]))
            t = np.array([[1, k, 0], [0, 1, 0], [0, 0, 1]] if fn == "skewX" else [[1, 0, 0], [k, 1, 0], [0, 0, 1]])
        m = m @ t
    return m


def _material(raw: str | None) -> tuple[str, dict[str, Any]] | None:
    if raw is None or raw == "default":
        return None
    if raw in MATERIALS:
        return raw, MATERIALS[raw]
    mt = re.fullmatch(r"#([0-9a-fA-F]{6}|[0-9a-fA-F]{3})", raw)
    if not mt:
        names = ", ".join(["default", *MATERIALS])
        raise _Bad(f"data-material: expected a built-in material ({names}) or #rrggbb (got {raw!r})")
    hx = mt.group(1).lower()
    if len(hx) == 3:
        hx = "".join(c * 2 for c in hx)
    srgb = [int(hx[i : i + 2], 16) / 255 for i in (0, 2, 4)]
    linear = [float(srgb_to_linear(c)) for c in srgb]  # one at a time: bit for bit the scalar power
    return f"#{hx}", {"diffuse": linear}


def _uv(m: np.ndarray, p) -> list[float]:
    return _pt((m @ [p[0], p[1], 1.0])[:2])


def _pt(p) -> list[float]:
    return [float(p[0]), float(p[1])]
