"""SVG reader: path data, curves within tolerance, viewBox and transforms, attributes, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from path_detail.encode.paths import InputError
from path_detail.encode.svg import (
    MATERIALS,
    PROFILES,
    cubic_to_quads,
    read_svg,
    svg_to_document,
)

SVG = '<svg xmlns="http://www.w3.org/2000/svg" {root}>{body}</svg>'


def write(tmp_path, body: str, root: str = 'viewBox="0 0 100 100"', name: str = "d.svg"):
    f = tmp_path / name
    f.write_text(SVG.format(root=root, body=body), encoding="utf-8")
    return f


def doc_of(tmp_path, body: str, root: str = 'viewBox="0 0 100 100"', tolerance: float = 1e-4):
    return svg_to_document(write(tmp_path, body, root), tolerance)


def paths_of(tmp_path, d: str, root: str = 'viewBox="0 0 100 100"', tolerance: float = 1e-4):
    return doc_of(tmp_path, f'<path d="{d}"/>', root, tolerance)["paths"]


def points(path) -> list[tuple[float, float]]:
    """Every point of a path (start, control points and ends), UV."""
    out = [tuple(path["start"])]
    for s in path["segments"]:
        if s["kind"] == "quad":
            out.append(tuple(s["ctrl"]))
        out.append(tuple(s["to"]))
    return out


def kinds(path) -> list[str]:
    return [s["kind"] for s in path["segments"]]


def uv(x: float, y: float, w: float = 100, h: float = 100) -> tuple[float, float]:
    return (x / w, 1 - y / h)


def close(a, b, eps: float = 1e-12) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= eps))


def same_geometry(p, q, eps: float = 1e-12) -> bool:
    return kinds(p) == kinds(q) and close(points(p), points(q), eps) and p["closed"] == q["closed"]


def sample_chain(path, n: int = 200) -> np.ndarray:
    """Dense samples of a path's segments, (k, 2) UV."""
    t = np.linspace(0, 1, n)[:, None]
    cur = np.array(path["start"], float)
    out = []
    for s in path["segments"]:
        to = np.array(s["to"], float)
        if s["kind"] == "line":
            out.append(cur + t * (to - cur))
        else:
            c = np.array(s["ctrl"], float)
            out.append((1 - t) ** 2 * cur + 2 * t * (1 - t) * c + t * t * to)
        cur = to
    return np.concatenate(out)


def cubic_samples(p0, c1, c2, p3, n: int, t: np.ndarray | None = None) -> np.ndarray:
    t = np.linspace(0, 1, n)[:, None] if t is None else t
    p0, c1, c2, p3 = (np.asarray(v, float) for v in (p0, c1, c2, p3))
    return (1 - t) ** 3 * p0 + 3 * t * (1 - t) ** 2 * c1 + 3 * t * t * (1 - t) * c2 + t**3 * p3


def dist_to_polyline(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) to a polyline (m, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(((pts[:, None, :] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0, 1)
    proj = a + t[..., None] * ab
    return np.linalg.norm(pts[:, None, :] - proj, axis=-1).min(axis=1)


# --- path commands ---------------------------------------------------------------------------------


def test_move_line_absolute_and_relative(tmp_path):
    (p,) = paths_of(tmp_path, "M 10 10 L 30 10 L 30 40")
    assert p["start"] == list(uv(10, 10))
    assert kinds(p) == ["line", "line"] and not p["closed"]
    assert close(points(p), [uv(10, 10), uv(30, 10), uv(30, 40)])
    (q,) = paths_of(tmp_path, "m 10 10 l 20 0 l 0 30")
    assert same_geometry(p, q)


def test_horizontal_and_vertical(tmp_path):
    (p,) = paths_of(tmp_path, "M 10 10 H 50 V 60 h -20 v -30")
    assert close(points(p), [uv(10, 10), uv(50, 10), uv(50, 60), uv(30, 60), uv(30, 30)])


def test_implicit_repeats(tmp_path):
    (a,) = paths_of(tmp_path, "M 10 10 20 10 20 20 L 30 30 40 30")
    (b,) = paths_of(tmp_path, "M 10 10 L 20 10 L 20 20 L 30 30 L 40 30")
    assert same_geometry(a, b)
    (c,) = paths_of(tmp_path, "m 10 10 10 0 0 10 l 10 10 10 0")  # after m, pairs are relative linetos
    assert same_geometry(a, c)
    (q1,) = paths_of(tmp_path, "M 0 0 Q 10 20 20 0 30 -20 40 0")
    (q2,) = paths_of(tmp_path, "M 0 0 Q 10 20 20 0 Q 30 -20 40 0")
    assert same_geometry(q1, q2)


def test_number_formats(tmp_path):
    (a,) = paths_of(tmp_path, "M1e1,1E1L-.5.5l5e-1-1,,20,0")
    assert close(points(a), [uv(10, 10), uv(-0.5, 0.5), uv(0, -0.5), uv(20, -0.5)], 1e-12)


def test_quadratic_and_smooth_quadratic(tmp_path):
    (p,) = paths_of(tmp_path, "M 10 50 Q 30 10 50 50 T 90 50")
    assert kinds(p) == ["quad", "quad"]
    assert close(points(p), [uv(10, 50), uv(30, 10), uv(50, 50), uv(70, 90), uv(90, 50)])
    (r,) = paths_of(tmp_path, "m 10 50 q 20 -40 40 0 t 40 0")
    assert same_geometry(p, r)
    (t,) = paths_of(tmp_path, "M 10 50 L 20 50 T 40 50")  # T after a non-quadratic: control = current point
    assert t["segments"][1]["ctrl"] == list(uv(20, 50))


def test_cubic_and_smooth_cubic(tmp_path):
    (a,) = paths_of(tmp_path, "M 10 50 C 20 10 40 10 50 50 S 80 90 90 50")
    (b,) = paths_of(tmp_path, "M 10 50 C 20 10 40 10 50 50 C 60 90 80 90 90 50")
    (c,) = paths_of(tmp_path, "m 10 50 c 10 -40 30 -40 40 0 s 30 40 40 0")
    assert set(kinds(a)) == {"quad"} and len(kinds(a)) >= 2
    assert same_geometry(a, b)
    assert same_geometry(a, c, 1e-12)
    assert a["segments"][-1]["to"] == list(uv(90, 50))


def test_close_path(tmp_path):
    (p,) = paths_of(tmp_path, "M 10 10 L 50 10 L 50 50 L 10 10 Z")  # the final line returns to the start
    assert p["closed"] and kinds(p) == ["line", "line"]
    (q,) = paths_of(tmp_path, "M 10 10 L 50 10 L 50 50 Z")
    assert same_geometry(p, q)
    (r,) = paths_of(tmp_path, "M 10 10 L 50 10 Q 50 50 10 10 z")  # a curve back to the start is kept
    assert r["closed"] and kinds(r) == ["line", "quad"]


def test_subpaths_and_drawing_after_close(tmp_path):
    doc = doc_of(tmp_path, '<path id="g" d="M 10 10 L 50 10 Z l 0 30 M 60 60 h 10"/>')
    a, b, c = doc["paths"]
    assert a["closed"] and not b["closed"] and not c["closed"]
    assert b["start"] == list(uv(10, 10)) and b["segments"][0]["to"] == list(uv(10, 40))
    assert [p["id"] for p in doc["paths"]] == ["g", "g#2", "g#3"]


def test_arc_is_split_within_tolerance(tmp_path):
    tol = 1e-5
    (p,) = paths_of(tmp_path, "M 10 50 A 40 40 0 0 1 90 50", tolerance=tol)  # upper half circle
    pts = sample_chain(p)
    r = np.linalg.norm(pts - [0.5, 0.5], axis=1)
    assert np.abs(r - 0.4).max() <= tol
    assert (pts[:, 1] >= 0.5 - 1e-12).all()  # sweep 1 (clockwise on screen) goes over the top: v up
    assert p["segments"][-1]["to"] == list(uv(90, 50))
    (q,) = paths_of(tmp_path, "M 50 10 A 40 40 0 1 0 90 50", tolerance=tol)  # three quarters, the long way
    pts = sample_chain(q)
    assert np.abs(np.linalg.norm(pts - [0.5, 0.5], axis=1) - 0.4).max() <= tol
    assert pts[:, 0].min() < 0.11 and pts[:, 1].min() < 0.11  # passes the left and the bottom
    (e,) = paths_of(tmp_path, "M 10 50 a 40 20 0 0 0 80 0", tolerance=tol)  # ellipse, relative, lower half
    x, y = sample_chain(e).T
    assert np.abs(((x - 0.5) / 0.4) ** 2 + ((y - 0.5) / 0.2) ** 2 - 1).max() < 3 * tol / 0.2
    assert (y <= 0.5 + 1e-12).all()


def test_transformed_ellipse_within_tolerance(tmp_path):
    tol = 1e-5
    g = '<g transform="translate(50 50) scale(1.5, 0.7) rotate(25)"><ellipse cx="0" cy="0" rx="25" ry="10"/></g>'
    (p,) = doc_of(tmp_path, g, tolerance=tol)["paths"]
    th = np.linspace(0, 2 * np.pi, 20001)
    c, s = math.cos(math.radians(25)), math.sin(math.radians(25))
    x, y = 25 * np.cos(th), 10 * np.sin(th)
    x, y = 50 + 1.5 * (c * x - s * y), 50 + 0.7 * (s * x + c * y)
    exact = np.stack([x / 100, 1 - y / 100], axis=1)
    chain = sample_chain(p, 33)
    assert dist_to_polyline(chain[::3], exact).max() <= tol * 1.01
    assert dist_to_polyline(exact[::20], chain).max() <= tol * 1.01


def test_arc_radii_scaled_up_and_flags_without_separators(tmp_path):
    (p,) = paths_of(tmp_path, "M10 50a1 1 0 0180 0")  # radii too small: scaled to a half circle
    pts = sample_chain(p)
    assert np.abs(np.linalg.norm(pts - [0.5, 0.5], axis=1) - 0.4).max() <= 1e-4


# --- cubics to quadratics --------------------------------------------------------------------------


@pytest.mark.parametrize("tol", [1e-3, 1e-4, 1e-5])
def test_cubic_to_quadratics_error_bound(tmp_path, tol):
    """Each quadratic stays within ``tol`` of the cubic over its parameter range (equal steps in t),
    which bounds the Hausdorff distance too; the Hausdorff distance is also measured directly."""
    rng = np.random.default_rng(7)
    s = np.linspace(0, 1, 65)[:, None]
    for k in range(20):
        c = rng.uniform(0, 100, size=(4, 2))
        d = "M {} {} C {} {} {} {} {} {}".format(*c.ravel())
        (p,) = paths_of(tmp_path, d, tolerance=tol)
        assert set(kinds(p)) == {"quad"}
        cubic = [np.array(uv(*q)) for q in c]
        n = len(p["segments"])
        chain = sample_chain(p, len(s)).reshape(n, len(s), 2)
        for i in range(n):
            exact = cubic_samples(*cubic, n=0, t=(i + s) / n)
            assert np.linalg.norm(chain[i] - exact, axis=1).max() <= tol * (1 + 1e-9)
        if k < 3:
            dense = cubic_samples(*cubic, n=4000)
            flat = chain.reshape(-1, 2)
            assert dist_to_polyline(flat[:: max(1, n // 8)], dense).max() <= tol * 1.05
            assert dist_to_polyline(dense[::8], flat).max() <= tol * 1.05


def test_cubic_to_quadratics_is_minimal_and_exact_for_quadratics():
    p0, c1, c2, p3 = np.array([[0, 0], [0.1, 0.9], [0.9, -0.6], [1, 0.3]])
    tol = 1e-4
    quads, capped = cubic_to_quads(p0, c1, c2, p3, tol)
    bound = math.sqrt(3) / 36 * np.linalg.norm(p3 - 3 * c2 + 3 * c1 - p0)
    n = len(quads)
    assert not capped and bound / n**3 <= tol < bound / (n - 1) ** 3
    assert np.allclose(quads[-1][1], p3)
    q = np.array([0.5, 1.0])  # a quadratic written as a cubic: one piece, its own control point
    (piece,), _ = cubic_to_quads(p0, p0 / 3 + 2 * q / 3, 2 * q / 3 + p3 / 3, p3, tol)
    assert np.allclose(piece[0], q)


# --- coordinates -----------------------------------------------------------------------------------


def test_viewbox_maps_onto_the_tile_with_v_up(tmp_path):
    (p,) = paths_of(tmp_path, "M 0 0 L 100 100", root='viewBox="0 0 100 100"')
    assert points(p) == [(0.0, 1.0), (1.0, 0.0)]
    (q,) = paths_of(tmp_path, "M -20 10 L 20 50", root='viewBox="-20,10 40 40"')
    assert close(points(q), [(0, 1), (1, 0)])


def test_non_square_viewbox_stretches_and_measures_widths_by_w(tmp_path):
    doc = doc_of(tmp_path, '<path d="M 0 0 L 200 50" stroke-width="4"/>', root='viewBox="0 0 200 50"')
    (p,) = doc["paths"]
    assert close(points(p), [(0, 1), (1, 0)])
    assert p["width"] == pytest.approx(4 / 200)


def test_size_without_viewbox(tmp_path):
    root = 'width="200mm" height="100mm"'
    w, h = 200 * 96 / 25.4, 100 * 96 / 25.4
    doc = doc_of(tmp_path, f'<path d="M 0 0 L {w} {h}" stroke-width="{w / 10}"/>', root=root)
    (p,) = doc["paths"]
    assert close(points(p), [(0, 1), (1, 0)], 1e-12)
    assert p["width"] == pytest.approx(0.1)
    (q,) = paths_of(tmp_path, "M 0 0 L 50 25", root='width="100px" height="50"')
    assert close(points(q), [(0, 1), (0.5, 0.5)])


def test_transforms(tmp_path):
    def first(body):
        return points(doc_of(tmp_path, body)["paths"][0])

    assert close(first('<path transform="translate(10, 20)" d="M 0 0 L 10 0"/>'), [uv(10, 20), uv(20, 20)])
    assert close(first('<path transform="translate(10)" d="M 0 0 L 10 0"/>'), [uv(10, 0), uv(20, 0)])
    assert close(first('<path transform="scale(2)" d="M 5 5 L 10 5"/>'), [uv(10, 10), uv(20, 10)])
    assert close(first('<path transform="scale(2 3)" d="M 5 5 L 10 5"/>'), [uv(10, 15), uv(20, 15)])
    # rotate 90° (clockwise on screen, y down) about (50, 50): (60, 50) -> (50, 60)
    assert close(first('<path transform="rotate(90 50 50)" d="M 50 50 L 60 50"/>'), [uv(50, 50), uv(50, 60)])
    assert close(first('<path transform="matrix(1 0 0 1 5 6)" d="M 0 0 L 1 0"/>'), [uv(5, 6), uv(6, 6)])
    assert close(first('<path transform="skewX(45)" d="M 0 10 L 0 20"/>'), [uv(10, 10), uv(20, 20)])
    # a list applies right to left, and a parent's transform applies after the child's
    assert close(first('<path transform="translate(10,0) scale(2)" d="M 5 5 L 6 5"/>'), [uv(20, 10), uv(22, 10)])
    nested = '<g transform="translate(10,0)"><g transform="scale(2)"><path d="M 5 5 L 6 5"/></g></g>'
    assert close(first(nested), [uv(20, 10), uv(22, 10)])
    curve = '<g transform="rotate(30) translate(20 10)"><path d="M 0 0 C 10 30 30 30 40 0"/></g>'
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    end = (c * 60 - s * 10, s * 60 + c * 10)
    assert close(first(curve)[-1], uv(*end), 1e-12)


def test_transform_scales_stroke_width_by_sqrt_det(tmp_path):
    body = '<g transform="scale(2, 8)"><path d="M 1 1 L 2 1" stroke-width="1"/></g>'
    assert doc_of(tmp_path, body)["paths"][0]["width"] == pytest.approx(4 / 100)
    body = '<path transform="rotate(33) scale(3)" d="M 1 1 L 2 1" style="stroke-width:2px"/>'
    assert doc_of(tmp_path, body)["paths"][0]["width"] == pytest.approx(6 / 100)


# --- attributes ------------------------------------------------------------------------------------


def test_defaults(tmp_path):
    doc = doc_of(tmp_path, '<path d="M 10 10 L 50 10"/>')
    (p,) = doc["paths"]
    assert p["profile"] == "v" and "material" not in p and p["caps"] == "both"
    assert p["width"] == pytest.approx(0.01)
    assert doc["profiles"] == {"v": {"points": [list(q) for q in PROFILES["v"]]}}
    assert "materials" not in doc


def test_width_depth_profile_material_caps(tmp_path):
    body = (
        '<path d="M 10 10 L 50 10" stroke-width="3" style="stroke-width:4;fill:none" data-profile="box"'
        ' data-depth="0.25" data-material="steel" data-caps="start"/>'
        '<path d="M 10 20 L 50 20" stroke-width="2" data-profile="letter" data-material="#808080"/>'
        '<path d="M 10 30 L 50 30" data-material="default" data-profile="u"/>'
    )
    doc = doc_of(tmp_path, body)
    a, b, c = doc["paths"]
    assert a["width"] == pytest.approx(0.04)  # inline style wins over the attribute
    assert a["profile"] == "box" and a["caps"] == "start" and a["material"] == "steel"
    heights = [abs(h) for _, h in PROFILES["box"]]
    assert max(heights) * a["depth"] == pytest.approx(0.25 * a["width"])  # actual depth = data-depth * width
    offsets = [x for x, _ in PROFILES["box"]]
    assert (max(offsets) - min(offsets)) * a["width"] == pytest.approx(a["width"])
    assert b["depth"] == pytest.approx(2 * 0.5 * b["width"])
    assert b["material"] == "#808080"
    assert doc["materials"]["#808080"]["diffuse"] == pytest.approx([0.2158605] * 3, abs=1e-6)
    assert doc["materials"]["steel"] == MATERIALS["steel"]
    assert "material" not in c
    assert set(doc["profiles"]) == {"box", "letter", "u"}


def test_attributes_inherit_from_groups(tmp_path):
    body = (
        '<g style="stroke-width:5" data-profile="ridge" data-material="gold">'
        '<path d="M 10 10 L 50 10"/><path d="M 10 20 L 50 20" data-profile="v" stroke-width="1"/></g>'
    )
    a, b = doc_of(tmp_path, body)["paths"]
    assert (a["profile"], a["material"], a["width"]) == ("ridge", "gold", pytest.approx(0.05))
    assert (b["profile"], b["material"], b["width"]) == ("v", "gold", pytest.approx(0.01))
    (c,) = doc_of(tmp_path, '<path d="M 1 1 L 2 1"/>', root='viewBox="0 0 100 100" data-profile="box"')["paths"]
    assert c["profile"] == "box"


def test_svg_text_is_accepted():
    doc = svg_to_document(INKSCAPE)
    assert [p["id"] for p in doc["paths"]] == ["path111", "rect222"]


def test_builtin_profiles_are_valid_and_normalized(tmp_path):
    body = "".join(
        f'<path d="M 10 {10 + 10 * i} L 50 {10 + 10 * i}" data-profile="{k}"/>' for i, k in enumerate(PROFILES)
    )
    body += "".join(
        f'<path d="M 60 {10 + 10 * i} L 90 {10 + 10 * i}" data-material="{k}"/>' for i, k in enumerate(MATERIALS)
    )
    loaded = read_svg(write(tmp_path, body))
    assert len(loaded.scene.paths) == len(PROFILES) + len(MATERIALS)
    for k, pts in PROFILES.items():
        xs, hs = zip(*pts, strict=True)
        assert (min(xs), max(xs)) == (-0.5, 0.5) and max(map(abs, hs)) == pytest.approx(0.5), k
    assert all(h >= 0 for _, h in PROFILES["ridge"] + PROFILES["letter"])
    assert all(h <= 0 for _, h in PROFILES["v"] + PROFILES["u"] + PROFILES["box"])
    assert len(PROFILES["u"]) == 9


def test_basic_shapes(tmp_path):
    body = (
        '<rect x="10" y="10" width="30" height="20"/><rect x="10" y="50" width="30" height="20" rx="5"/>'
        '<circle cx="70" cy="70" r="20"/><ellipse cx="70" cy="20" rx="20" ry="10"/>'
        '<line x1="0" y1="0" x2="10" y2="10"/><polyline points="0,90 10,95 20,90"/>'
        '<polygon points="80 80, 90 80, 90 90"/>'
    )
    loaded = read_svg(write(tmp_path, body), tolerance=1e-5)
    doc = svg_to_document(write(tmp_path, body), 1e-5)
    rect, rounded, circle, ellipse, line, polyline, polygon = doc["paths"]
    assert rect["closed"] and close(points(rect), [uv(10, 10), uv(40, 10), uv(40, 30), uv(10, 30)])
    assert rounded["closed"] and kinds(rounded).count("line") == 4
    r = np.linalg.norm(sample_chain(circle) - uv(70, 70), axis=1)
    assert circle["closed"] and np.abs(r - 0.2).max() <= 1e-5
    assert ellipse["closed"] and not line["closed"] and not polyline["closed"] and polygon["closed"]
    assert [p.id for p in loaded.scene.paths] == [
        "rect[1]",
        "rect[2]",
        "circle[1]",
        "ellipse[1]",
        "line[1]",
        "polyline[1]",
        "polygon[1]",
    ]


INKSCAPE = """<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!-- Created with Inkscape (http://www.inkscape.org/) -->
<svg width="210mm" height="297mm" viewBox="0 0 210 297" version="1.1" id="svg5"
   inkscape:version="1.2.2 (b0a8486541, 2022-12-01)" sodipodi:docname="drawing.svg"
   xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
   xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
   xmlns="http://www.w3.org/2000/svg" xmlns:svg="http://www.w3.org/2000/svg"
   xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:dc="http://purl.org/dc/elements/1.1/">
  <sodipodi:namedview id="namedview7" pagecolor="#ffffff" bordercolor="#666666" inkscape:document-units="mm"/>
  <defs id="defs2"><path id="hidden-def" d="M 0 0 L 500 500"/></defs>
  <metadata><rdf:RDF><dc:title>groove</dc:title></rdf:RDF></metadata>
  <g inkscape:label="Layer 1" inkscape:groupmode="layer" id="layer1" transform="translate(-10.5,3.25)">
    <path style="fill:none;stroke:#000000;stroke-width:0.264583px;stroke-linecap:butt;stroke-opacity:1"
       d="m 40.5,60.25 c 20.1,-10 40.3,10.5 60,0 l 30,30" id="path111" sodipodi:nodetypes="ccc"/>
    <path style="fill:#ff0000;stroke:none" d="M 60,150 H 120 V 200 H 60 Z" id="rect222"/>
    <text x="20" y="20" style="font-size:10px">Hello</text>
  </g>
  <g inkscape:label="Hidden" inkscape:groupmode="layer" id="layer2" style="display:none">
    <path d="M 0,0 L 1000,1000" id="far-away"/>
  </g>
</svg>
"""


def test_inkscape_file(tmp_path):
    f = tmp_path / "drawing.svg"
    f.write_text(INKSCAPE, encoding="utf-8")
    loaded = read_svg(f)
    ids = [p.id for p in loaded.scene.paths]
    assert ids == ["path111", "rect222"]  # defs and the hidden layer are skipped; fill-only kept
    a, b = loaded.scene.paths
    assert a.width == pytest.approx(0.264583 / 210) and a.profile == "v" and a.material is None
    assert a.start == pytest.approx(((40.5 - 10.5) / 210, 1 - (60.25 + 3.25) / 297))
    assert b.closed and len(b.segments) == 3
    assert any("<text" in w for w in loaded.warnings)
    assert loaded.source == str(f)


# --- bad input -------------------------------------------------------------------------------------


def one_line_error(f, match: str) -> str:
    with pytest.raises(InputError) as info:
        read_svg(f)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(f)), msg
    assert match in msg, msg
    return msg


def test_not_xml(tmp_path):
    f = tmp_path / "bad.svg"
    f.write_text("<svg><path></svg", encoding="utf-8")
    one_line_error(f, "not well-formed XML")
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    one_line_error(f, "not well-formed XML")


def test_not_svg_and_unreadable(tmp_path):
    f = tmp_path / "x.svg"
    f.write_text("<html><body/></html>", encoding="utf-8")
    one_line_error(f, "not <svg>")
    one_line_error(tmp_path / "missing.svg", "cannot read")


def test_entities_refused(tmp_path):
    f = tmp_path / "bomb.svg"
    f.write_text('<!DOCTYPE svg [<!ENTITY a "aaaa">]><svg viewBox="0 0 1 1">&a;</svg>', encoding="utf-8")
    one_line_error(f, "ENTITY")


def test_no_viewbox_and_no_size(tmp_path):
    one_line_error(write(tmp_path, '<path d="M 0 0 L 1 1"/>', root=""), "no viewBox")
    one_line_error(write(tmp_path, '<path d="M 0 0 L 1 1"/>', root='viewBox="0 0 0 10"'), "viewBox")
    one_line_error(write(tmp_path, '<path d="M 0 0 L 1 1"/>', root='width="100%" height="100%"'), "percent")


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('<path id="p1" d="M 0 0 L 1 1" data-profile="w"/>', "<path id=\"p1\">: data-profile: unknown profile 'w'"),
        ('<path d="M 0 0 L 1 1"/><path d="M 0 0 L 1 1" data-material="chrome"/>', "path[2]: data-material"),
        ('<path d="M 0 0 L 1 1" data-depth="-1"/>', "data-depth"),
        ('<path d="M 0 0 L 1 1" data-caps="left"/>', "data-caps"),
        ('<path d="M 0 0 L 1 1" stroke-width="0"/>', "stroke-width"),
        ('<path d="M 0 0 L 1 x"/>', "d: expected a number at character 10"),
        ('<path d="L 0 0"/>', "moveto"),
        ('<path d="M 0 0 K 1 1"/>', "unknown command 'K'"),
        ('<path d="M 0 0 A 1 1 0 2 0 1 1"/>', "arc flag"),
        ('<path d="M 0 0 L 1 1" transform="shear(2)"/>', "transform"),
        ('<path d="M 0 0 L 1 1" transform="scale(1,2,3)"/>', "scale takes"),
        ('<g><path id="far" d="M 0 0 L 500 0"/></g>', 'paths[0] (<path id="far">).segments[0].to'),
    ],
)
def test_bad_elements(tmp_path, body, match):
    one_line_error(write(tmp_path, body), match)


def test_empty_and_degenerate_geometry_warns(tmp_path):
    loaded = read_svg(write(tmp_path, '<path d=""/><path d="M 5 5"/><path d="M 1 1 L 1 1"/><path d="M 0 0 h 1"/>'))
    assert [p.id for p in loaded.scene.paths] == ["path[4]"]
    assert [w.split(": ", 1)[1] for w in loaded.warnings] == [
        "path[1]: no geometry; ignored",
        "path[2]: no segments; ignored",
        "paths[0] (path[3]).segments[0]: zero-length segment dropped",
        "paths[0] (path[3]): every segment has zero length; path dropped",
    ]
