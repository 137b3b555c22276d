"""The shader's colour against the package's CPU reference (``render/reference/shading.py``: a march through
``encode.solid`` and the shading of docs/geometry.md), pixel by pixel, on the plane sample."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.render.camera import direction, orbit_camera
from path_detail.render.detail import as_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.reference.image import plane_rays
from path_detail.render.reference.shading import reference_solid, shade, shadowed, trace
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import SAMPLES, line_path, scene_doc

WIDE = {"v": {"points": [[-0.06, 0.0], [-0.02, -0.03], [0.02, -0.03], [0.06, 0.0]]},
        "ridge": {"points": [[-0.05, 0.0], [0.0, 0.03], [0.05, 0.0]]}}
SCENES = {
    "groove": [line_path((0.2, 0.5), (0.8, 0.5), caps="none")],
    "crossing_and_ridge": [line_path((0.2, 0.5), (0.8, 0.5), caps="none"),
                           line_path((0.5, 0.2), (0.5, 0.8), caps="none", profile="ridge")],
}


def _to_texture(w: np.ndarray) -> np.ndarray:
    """World direction on samples/plane.obj (x = 2u − 1, z = 1 − 2v, y = height) to texture space."""
    t = np.array([w[0], -w[2], w[1]])
    return t / np.linalg.norm(t)


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("view", [(10.0, 70.0, 1.2), (30.0, 35.0, 1.2)])
def test_colour_matches_the_reference(ctx, name, view):
    plane = load_mesh(SAMPLES / "plane.obj")
    doc = scene_doc(SCENES[name], profiles=WIDE,
                    materials={"m": {"diffuse": [0.7, 0.4, 0.3], "specular": [0.3, 0.3, 0.3], "shininess": 16}})
    for p in doc["paths"]:
        p["material"] = "m"
    scene = parse_scene(doc).scene
    res = encode_scene(scene)
    cam = orbit_camera(np.zeros(3), 0.5, view, 35.0, (40, 40))
    light = (60.0, 50.0)
    r = Renderer(plane, (40, 40), as_detail(res.encoded, "test"), RenderOptions(), ctx=ctx)
    frame = r.render(cam, light)
    r.release()

    uv, d, mask = plane_rays(cam)
    solid = reference_solid(res.elements)
    o = np.concatenate([uv[mask], np.full((int(mask.sum()), 1), solid.h_top + 1e-7)], axis=1)
    hits = trace(solid, o, d[mask])
    l_tex = _to_texture(direction(*light))
    lit = shadowed(solid, hits, l_tex)
    mats = [m.model_dump() for m in [scene.base_material, *scene.materials.values()]]
    ref = shade(hits, d[mask], l_tex, mats, lit)
    got = frame.color[..., :3][mask]
    diff = np.abs(got - ref).max(axis=1)
    assert np.isfinite(got).all()
    # feature edges and shadow boundaries land on either side of a pixel centre: allow a few pixels there
    assert (diff < 0.02).mean() >= 0.97, f"{(diff < 0.02).mean():.3f} of pixels within 0.02"
    assert np.median(diff) < 1e-3
