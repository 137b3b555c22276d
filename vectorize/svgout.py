"""``--svg out.svg``: the vectorized paths as an SVG for editing in Inkscape.

Follows ``docs/format.md``'s SVG section, so ``path_detail.encode.svg.read_svg`` reads it back:
``viewBox="0 0 W H"`` in the input's pixels, y down; one ``<path>`` per path with ``d`` made of ``M``,
``L`` and ``Q`` (``Z`` for closed paths), ``stroke-width`` its full width in pixels, ``data-profile`` the
nearest built-in profile (``v``, ``u``, ``box`` for grooves; ``ridge``, ``letter`` for protrusions, chosen
by the RMS difference of the normalized shapes), ``data-depth`` its depth as a fraction of the full width,
``data-material`` the material's diffuse colour as ``#rrggbb`` (or ``default``) and ``data-caps``.
The exact fitted profile rides along in ``data-profile-points`` (``offset,height`` pairs in pixels, feature
heights negative below the base); the reader takes the profile, width and depth from it, so a round trip
through Inkscape keeps the exact profiles (delete the attribute to fall back on ``data-profile``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from path_detail.encode.kernel.colour import linear_to_srgb

from .pipeline import Result

#: the built-in profiles of ``encode/svg.py`` (full width 1, max |height| 0.5).
BUILTIN = {
    "v": [(-0.5, 0.0), (0.0, -0.5), (0.5, 0.0)],
    "u": [(0.5 * np.cos(a), -0.5 * np.sin(a)) for a in np.linspace(np.pi, 0.0, 9)],
    "box": [(-0.5, 0.0), (-0.5, -0.5), (0.5, -0.5), (0.5, 0.0)],
    "ridge": [(-0.5, 0.0), (0.0, 0.5), (0.5, 0.0)],
    "letter": [(-0.5, 0.0), (-0.5, 0.5), (0.5, 0.5), (0.5, 0.0)],
}
_GRID = np.linspace(-0.5, 0.5, 41)


def _curve(pts: list[tuple[float, float]] | np.ndarray) -> np.ndarray:
    p = np.asarray(pts, dtype=float)
    x = p[:, 0] + np.arange(len(p)) * 1e-9  # vertical walls: keep np.interp's x increasing
    return np.interp(_GRID, x, p[:, 1], left=0.0, right=0.0)


def nearest_builtin(points: np.ndarray) -> str:
    """The built-in profile closest in shape to ``points (k, 2)`` (offset, height)."""
    p = np.asarray(points, dtype=float)
    xs = p[:, 0]
    width = max(xs.max() - xs.min(), 1e-12)
    h = p[:, 1]
    peak = h[np.argmax(np.abs(h))]
    norm = np.stack([(xs - 0.5 * (xs.max() + xs.min())) / width, 0.5 * np.abs(h) / max(abs(peak), 1e-12)], axis=1)
    c = _curve(norm)
    names = ("v", "u", "box") if peak < 0 else ("ridge", "letter")
    return min(names, key=lambda n: float(np.mean((np.abs(_curve(BUILTIN[n])) - c) ** 2)))


def _srgb(c: float) -> int:
    return int(round(float(linear_to_srgb(c)) * 255))


def _num(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) >= 1e-4 else "0"


def to_svg(result: Result) -> str:
    """The SVG document as text."""
    w, h = result.width, result.height
    doc = result.doc
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">',
        "  <!-- path-detail vectorize: stroke-width is the full width in px; data-* per docs/format.md -->",
        '  <g fill="none" stroke-linecap="butt" stroke-linejoin="miter">',
    ]
    for p in doc["paths"]:
        lines.append("    " + _path_element(p, doc, w, h))
    lines += ["  </g>", "</svg>", ""]
    return "\n".join(lines)


def _xy(uv: Any, w: int, h: int) -> str:
    return f"{_num(uv[0] * w)} {_num((1.0 - uv[1]) * h)}"


def _path_element(p: dict[str, Any], doc: dict[str, Any], w: int, h: int) -> str:
    d = [f"M {_xy(p['start'], w, h)}"]
    for s in p["segments"]:
        if s["kind"] == "line":
            d.append(f"L {_xy(s['to'], w, h)}")
        else:
            d.append(f"Q {_xy(s['ctrl'], w, h)} {_xy(s['to'], w, h)}")
    if p.get("closed"):
        d.append("Z")
    prof = np.asarray(doc["profiles"][p["profile"]]["points"], dtype=float)
    xs = prof[:, 0] * p.get("width", 1.0) * w
    hs = prof[:, 1] * p.get("depth", 1.0) * w
    full = float(xs.max() - xs.min())
    depth = float(np.abs(hs).max())
    mat_id = p.get("material")
    if mat_id and mat_id != "default":
        diff = doc["materials"][mat_id]["diffuse"]
        colour = "#" + "".join(f"{_srgb(c):02x}" for c in diff)
    else:
        colour = "default"
    stroke = "#202020" if colour == "default" else colour
    attrs = {
        "id": p.get("id", ""),
        "d": " ".join(d),
        "stroke": stroke,
        "stroke-width": _num(full),
        "data-profile": nearest_builtin(prof),
        "data-depth": _num(depth / max(full, 1e-12)),
        "data-material": colour,
        "data-caps": p.get("caps", "both"),
        "data-profile-points": " ".join(f"{_num(x)},{_num(y)}" for x, y in zip(xs, hs, strict=True)),
    }
    return "<path " + " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items()) + "/>"


def write(path: str | Path, result: Result) -> None:
    """Write :func:`to_svg` to ``path``."""
    Path(path).write_text(to_svg(result), encoding="utf-8")
