"""Regenerate the paths.json samples: ``python samples/make_paths.py`` (writes next to this file).

Each scene exercises a special geometry of the paper (§5.3–5.5, Figures 7–8):
bricks (T junctions), crossing (X), square (corners and isolated ends), one-sided (a closed square with a
one-sided profile), curve (a curved groove with a sinusoidal profile variation), letters (protrusions
with a groove cut through them), cracks (tapering perturbations).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
HEADER = {"format": "path-detail/paths", "version": 1}


def line(u, v):
    return {"kind": "line", "to": [round(u, 6), round(v, 6)]}


def quad(cu, cv, u, v):
    return {"kind": "quad", "ctrl": [round(cu, 6), round(cv, 6)], "to": [round(u, 6), round(v, 6)]}


def v_groove(w, d):
    return {"points": [[-w, 0.0], [0.0, -d], [w, 0.0]]}


def joint(w, d):
    return {"points": [[-w, 0.0], [-0.6 * w, -d], [0.6 * w, -d], [w, 0.0]]}


def bricks():
    rows, cols, w = 6, 3, 0.012
    paths = []
    for r in range(rows + 1):
        v = r / rows
        if 0 < r < rows:
            paths.append({"start": [0.0, v], "segments": [line(1.0, v)], "profile": "joint", "caps": "none"})
    for r in range(rows):
        v0, v1 = r / rows, (r + 1) / rows
        shift = 0.5 / cols if r % 2 else 0.0
        for c in range(cols):
            u = c / cols + shift
            if u <= 0.0 or u >= 1.0:
                continue
            segs = [line(u, v1)]
            paths.append({"start": [u, v0], "segments": segs, "profile": "joint",
                          "caps": "none" if r in (0, rows - 1) else "both"})
    # the outer rows' vertical joints run to the tile edge there (open ends on the border)
    for p in paths:
        if p["start"][1] == 0.0 or p["segments"][0]["to"][1] == 1.0:
            p["caps"] = "none"
    return {**HEADER, "base_material": {"diffuse": [0.62, 0.33, 0.24], "specular": [0.05, 0.05, 0.05],
                                        "shininess": 8},
            "materials": {"mortar": {"diffuse": [0.7, 0.68, 0.62], "specular": [0.02, 0.02, 0.02],
                                     "shininess": 4}},
            "profiles": {"joint": joint(w, 0.008)},
            "paths": [{**p, "material": "mortar"} for p in paths]}


def crossing():
    return {**HEADER,
            "profiles": {"v": v_groove(0.02, 0.015), "u": {"points": [[-0.015, 0.0], [-0.01, -0.008],
                                                                      [0.0, -0.011], [0.01, -0.008],
                                                                      [0.015, 0.0]]}},
            "paths": [
                {"start": [0.1, 0.1], "segments": [line(0.9, 0.9)], "profile": "v"},
                {"start": [0.1, 0.9], "segments": [line(0.9, 0.1)], "profile": "v"},
                {"start": [0.05, 0.5], "segments": [line(0.95, 0.5)], "profile": "u", "width": 0.8},
            ]}


def square():
    a, b = 0.25, 0.75
    return {**HEADER, "profiles": {"v": v_groove(0.025, 0.02)},
            "materials": {"steel": {"diffuse": [0.45, 0.47, 0.5], "specular": [0.5, 0.5, 0.5], "shininess": 48}},
            "paths": [{"start": [a, 0.35], "segments": [line(a, a), line(b, a), line(b, b), line(0.4, b)],
                       "profile": "v", "material": "steel"},
                      {"start": [0.45, 0.45], "segments": [line(0.55, 0.45), line(0.48, 0.6)],
                       "profile": "v", "width": 0.5, "depth": 0.5}]}


def one_sided():
    a, b, w, d = 0.2, 0.8, 0.12, 0.02
    # offsets >= 0 are to the left: a counter-clockwise square lowers its inside
    return {**HEADER, "profiles": {"step": {"points": [[0.0, 0.0], [0.0, -d], [w, -d], [w + 0.03, 0.0]]}},
            "paths": [{"start": [a, a], "segments": [line(b, a), line(b, b), line(a, b)], "closed": True,
                       "profile": "step"}]}


def curve():
    return {**HEADER, "profiles": {"v": v_groove(0.02, 0.014)},
            "paths": [{"start": [0.1, 0.3],
                       "segments": [quad(0.3, 0.9, 0.5, 0.5), quad(0.7, 0.1, 0.9, 0.7)],
                       "profile": "v",
                       "perturbation": {"kind": "sine", "amplitude": 0.4, "period": 0.12}}]}


def letters():
    h, w = 0.01, 0.018
    stroke = {"points": [[-w, 0.0], [-w, h], [w, h], [w, 0.0]]}
    paths = [
        # P
        {"start": [0.2, 0.25], "segments": [line(0.2, 0.75), line(0.32, 0.75), quad(0.45, 0.75, 0.45, 0.625),
                                             quad(0.45, 0.5, 0.32, 0.5), line(0.2, 0.5)], "profile": "stroke"},
        # D
        {"start": [0.58, 0.25], "segments": [line(0.58, 0.75), quad(0.86, 0.75, 0.86, 0.5),
                                              quad(0.86, 0.25, 0.58, 0.25)], "profile": "stroke",
         "closed": True},
        # a groove cut through both letters
        {"start": [0.05, 0.4], "segments": [line(0.95, 0.4)], "profile": "cut"},
    ]
    return {**HEADER, "profiles": {"stroke": stroke, "cut": v_groove(0.012, 0.012)},
            "materials": {"gold": {"diffuse": [0.75, 0.55, 0.2], "specular": [0.8, 0.7, 0.4], "shininess": 64}},
            "paths": [{**p, "material": "gold"} if p["profile"] == "stroke" else p for p in paths]}


def cracks():
    paths = []
    pts = [(0.15, 0.8), (0.3, 0.65), (0.38, 0.62), (0.55, 0.45), (0.7, 0.4), (0.85, 0.2)]
    paths.append({"start": list(pts[0]), "segments": [line(*p) for p in pts[1:]], "profile": "crack",
                  "perturbation": {"kind": "taper", "start": 1.0, "end": 0.0}})
    branch = [(0.55, 0.45), (0.6, 0.6), (0.72, 0.7)]
    paths.append({"start": list(branch[0]), "segments": [line(*p) for p in branch[1:]], "profile": "crack",
                  "width": 0.7, "perturbation": {"kind": "taper", "start": 1.0, "end": 0.0}})
    ang = [(0.2 + 0.05 * math.cos(t), 0.25 + 0.05 * math.sin(t)) for t in (0.0, 1.0, 2.0)]
    paths.append({"start": list(ang[0]), "segments": [line(*p) for p in ang[1:]], "profile": "crack",
                  "width": 0.5, "perturbation": {"kind": "sampled", "values": [0.2, 1.0, 0.6, 0.0]}})
    return {**HEADER, "profiles": {"crack": {"points": [[-0.012, 0.0], [-0.002, -0.02], [0.003, -0.018],
                                                         [0.012, 0.0]]}},
            "paths": paths}


def overhang():
    # a dovetail groove: wider below the surface than at its mouth (not a height field)
    under = {"points": [[-0.012, 0.0], [-0.022, -0.016], [0.022, -0.016], [0.012, 0.0]]}
    return {**HEADER, "profiles": {"dovetail": under, "v": v_groove(0.015, 0.012)},
            "paths": [{"start": [0.1, 0.35], "segments": [line(0.9, 0.35)], "profile": "dovetail", "caps": "none"},
                      {"start": [0.1, 0.65], "segments": [quad(0.5, 0.95, 0.9, 0.65)], "profile": "dovetail"},
                      {"start": [0.5, 0.1], "segments": [line(0.5, 0.9)], "profile": "v"}]}


def scratches():
    # scratches with a complex profile (raised lips beside a W-shaped cut), for the sphere
    prof = {"points": [[-0.012, 0.0], [-0.009, 0.0025], [-0.006, 0.0], [-0.003, -0.006], [0.0, -0.003],
                       [0.003, -0.007], [0.006, 0.0], [0.009, 0.002], [0.012, 0.0]]}
    paths = []
    import random

    rnd = random.Random(7)
    for _ in range(9):
        u0, v0 = rnd.uniform(0.05, 0.8), rnd.uniform(0.3, 0.7)
        du, dv = rnd.uniform(0.1, 0.2), rnd.uniform(-0.12, 0.12)
        paths.append({"start": [u0, v0], "segments": [quad(u0 + du / 2, v0 + dv / 2 + rnd.uniform(-0.03, 0.03),
                                                             u0 + du, v0 + dv)],
                      "profile": "scratch", "width": rnd.uniform(0.6, 1.2),
                      "perturbation": {"kind": "sampled", "values": [0.0, 0.8, 1.0, 0.9, 0.0]}})
    return {**HEADER, "base_material": {"diffuse": [0.55, 0.56, 0.6], "specular": [0.6, 0.6, 0.6], "shininess": 80},
            "profiles": {"scratch": prof}, "paths": paths}


def rings():
    # grooves around a cylinder (u wraps: open ends on the seam) and flutes along it
    paths = [{"start": [0.0, v], "segments": [line(1.0, v)], "profile": "v", "caps": "none"}
             for v in (0.2, 0.5, 0.8)]
    paths += [{"start": [u, 0.25], "segments": [line(u, 0.45)], "profile": "v", "width": 0.7}
              for u in (0.125, 0.375, 0.625, 0.875)]
    return {**HEADER, "profiles": {"v": v_groove(0.012, 0.009)}, "paths": paths}


def ornament():
    """An engraved ornament (spirals, arcs, a border): the truth behind samples/ornament.png."""
    paths = []
    # border (a closed square with rounded corners made of quadratics)
    a, b, r = 0.08, 0.92, 0.06
    paths.append({"start": [a + r, a], "closed": True, "profile": "engrave", "segments": [
        line(b - r, a), quad(b, a, b, a + r), line(b, b - r), quad(b, b, b - r, b), line(a + r, b),
        quad(a, b, a, b - r), line(a, a + r), quad(a, a, a + r, a)]})
    # four spirals of quadratics
    for cx, cy, sgn in ((0.3, 0.3, 1), (0.7, 0.3, -1), (0.3, 0.7, -1), (0.7, 0.7, 1)):
        def spiral(k, cx=cx, cy=cy, sgn=sgn):
            t = k / 12 * 2.2 * math.pi
            rr = 0.025 + 0.13 * k / 12
            return cx + rr * math.cos(sgn * t), cy + rr * math.sin(sgn * t)

        segs = []
        for k in range(12):
            p0, pm, p2 = spiral(k), spiral(k + 0.5), spiral(k + 1)
            # the control point that makes the quadratic pass through the spiral's midpoint
            ctrl = (2 * pm[0] - 0.5 * (p0[0] + p2[0]), 2 * pm[1] - 0.5 * (p0[1] + p2[1]))
            segs.append(quad(*ctrl, *p2))
        paths.append({"start": list(spiral(0)), "segments": segs, "profile": "engrave"})
    # a central diamond joining the spirals' ends
    paths.append({"start": [0.5, 0.38], "closed": True, "profile": "engrave", "width": 0.8,
                  "segments": [line(0.62, 0.5), line(0.5, 0.62), line(0.38, 0.5)]})
    return {**HEADER, "profiles": {"engrave": v_groove(0.008, 0.008)}, "paths": paths}


def _on_box(d, exponent: float = 8.0, half: float = 0.5):
    """The point of samples/rounded_box.obj's surface (``|x|^p + |y|^p + |z|^p = 1``, half-size 0.5) in
    direction ``d``."""
    r = sum(abs(c) ** exponent for c in d) ** (1.0 / exponent)
    return [round(half * c / r, 6) for c in d]


def rounded_box_world():
    """Detail authored on the rounded box in 3D (``world_paths``, carried onto its six face charts by
    ``encode --mesh``): two grooves around its sides and one over its top and bottom, crossing them on
    the front and back faces (X crossings), every one continuous across the charts' seams and round the
    rounded edges, and a ring engraved on the top face."""
    n = 96

    def ring(fn):
        return [_on_box(fn(2 * math.pi * k / n)) for k in range(n)]

    band = {"profile": "v", "material": "steel", "closed": True, "width": 0.045, "depth": 0.03}
    world = [
        {"id": "upper", "points3d": ring(lambda a: (math.cos(a), 0.32, math.sin(a))), **band},
        {"id": "lower", "points3d": ring(lambda a: (math.cos(a), -0.32, math.sin(a))), **band},
        {"id": "meridian", "points3d": ring(lambda a: (0.0, math.cos(a), math.sin(a))), **band},
        {"id": "top-ring", "closed": True, "profile": "v", "width": 0.03, "depth": 0.02,
         "points3d": [[round(0.22 * math.cos(2 * math.pi * k / 48), 6), 0.5,
                       round(0.22 * math.sin(2 * math.pi * k / 48), 6)] for k in range(48)]},
    ]
    return {**HEADER, "profiles": {"v": v_groove(0.5, 0.5)},
            "materials": {"steel": {"diffuse": [0.45, 0.47, 0.5], "specular": [0.5, 0.5, 0.5], "shininess": 48}},
            "paths": [], "world_paths": world}


def carried_onto(doc: dict, mesh_file: Path) -> dict:
    """``doc`` with its ``world_paths`` carried onto ``mesh_file``'s UVs as ``encode --mesh`` carries them
    (``encode/worldpaths.py``): a texture-space paths.json any renderer of that mesh reads as a sidecar."""
    from path_detail.encode.worldpaths import WorldPath, convert_path, load_surface

    surface = load_surface(mesh_file)
    paths = list(doc["paths"])
    for i, raw in enumerate(doc["world_paths"]):
        wp = WorldPath.model_validate(raw)
        extent = max(abs(x) for x, _ in doc["profiles"][wp.profile]["points"])
        paths += convert_path(wp, surface, where=f"world_paths[{i}]", index=i, extent=extent).paths
    return {k: v for k, v in doc.items() if k != "world_paths"} | {"paths": paths}


SCENES = {"bricks": bricks, "crossing": crossing, "square": square, "one-sided": one_sided,
          "curve": curve, "letters": letters, "cracks": cracks, "overhang": overhang, "scratches": scratches,
          "rings": rings, "ornament": ornament}
#: sidecars: ``<model>.paths.json`` next to ``<model>.obj`` is what ``path-detail render <model>.obj`` draws
SIDECARS = {"plane": "bricks", "cylinder": "rings", "sphere": "scratches", "blob_nouv": "cracks"}
#: detail authored in 3D on a model: ``<model>.world.json`` (``world_paths``, the input of ``encode --mesh``)
#: and its sidecar ``<model>.paths.json``, the same paths carried onto the model's UVs
WORLD = {"rounded_box": rounded_box_world}


def _rounded(x):
    if isinstance(x, float):
        return round(x, 6)
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items()}
    return x


def write_ornament_map(size: int = 512) -> None:
    """The ornament as an artist's displacement map: 16-bit PNG, mid-level 0.5, 0.05 texture units per
    full range (the vectorizer's defaults), rasterized exactly from docs/geometry.md."""
    import numpy as np
    import OpenImageIO as oiio

    from path_detail.encode.paths import parse_scene
    from path_detail.encode.solid import height_map

    scene = parse_scene(_rounded(ornament())).scene
    hm = height_map(scene, size, size, supersample=3)
    value = np.clip(0.5 + hm / 0.05, 0.0, 1.0)
    out = oiio.ImageOutput.create(str(HERE / "ornament.png"))
    spec = oiio.ImageSpec(size, size, 1, oiio.UINT16)
    out.open(str(HERE / "ornament.png"), spec)
    out.write_image(np.round(value * 65535).astype(np.uint16)[..., None])
    out.close()


def main() -> None:
    for name, fn in SCENES.items():
        (HERE / f"{name}.paths.json").write_text(json.dumps(_rounded(fn()), indent=1) + "\n")
    for model, scene in SIDECARS.items():
        (HERE / f"{model}.paths.json").write_text(json.dumps(_rounded(SCENES[scene]()), indent=1) + "\n")
    for model, fn in WORLD.items():
        doc = _rounded(fn())
        (HERE / f"{model}.world.json").write_text(json.dumps(doc, indent=1) + "\n")
        sidecar = _rounded(carried_onto(doc, HERE / f"{model}.obj"))
        (HERE / f"{model}.paths.json").write_text(json.dumps(sidecar, indent=1) + "\n")
    write_ornament_map()


if __name__ == "__main__":
    main()
