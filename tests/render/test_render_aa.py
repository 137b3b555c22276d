"""``--aa``: section 5.7's supersampling branch (4 in-shader samples), against point sampling and a
converged 64-sample reference."""

from __future__ import annotations

import flip_evaluator
import numpy as np
from test_render_detail import SAMPLES

from path_detail.render.camera import orbit_camera
from path_detail.render.detail import find_sidecar, load_detail
from path_detail.render.image import linear_to_srgb
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions


def _flip(ref, img):
    a = linear_to_srgb(ref[..., :3]).astype(np.float32)
    b = linear_to_srgb(img[..., :3]).astype(np.float32)
    return float(flip_evaluator.evaluate(a, b, "LDR")[1])


def test_aa_beats_point_sampling_on_a_far_view(ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(find_sidecar(mesh.source))  # bricks: many thin joints, aliased from afar
    size = 48
    cam = orbit_camera(mesh.centre, mesh.radius, (15.0, 90.0, 1.2), 35.0, (size, size))
    frames = {}
    for name, aa, spp in (("point", False, 1), ("aa", True, 1), ("ref", False, 64)):
        r = Renderer(mesh, (size, size), detail, RenderOptions(aa=aa), ctx=ctx)
        frames[name] = r.render(cam, (60.0, 50.0), samples=spp)
        if aa:
            assert r.defines["VARIANT_AA"] == 1
        r.release()
    for f in frames.values():
        assert np.isfinite(f.color).all()
    inside = frames["ref"].hit[..., 3] > 0
    assert inside.all()  # the view is filled by the plane: only the detail can alias
    assert _flip(frames["ref"].color, frames["aa"].color) < _flip(frames["ref"].color, frames["point"].color)
    # the AOVs stay those of the pixel centre
    np.testing.assert_array_equal(frames["aa"].hit[..., 2], frames["point"].hit[..., 2])


def test_aa_on_an_empty_scene_is_the_base_surface(ctx):
    from path_detail.encode.encoder import encode_scene
    from path_detail.encode.paths import parse_scene
    from path_detail.render.detail import as_detail

    from helpers import scene_doc

    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = as_detail(encode_scene(parse_scene(scene_doc([])).scene).encoded)
    cam = orbit_camera(mesh.centre, mesh.radius, (15.0, 60.0, 1.6), 35.0, (32, 32))
    a = Renderer(mesh, (32, 32), detail, RenderOptions(aa=True), ctx=ctx).render(cam, (60.0, 50.0))
    b = Renderer(mesh, (32, 32), detail, RenderOptions(), ctx=ctx).render(cam, (60.0, 50.0))
    np.testing.assert_allclose(a.color, b.color, atol=1e-4)
