"""Relief mapping baseline: maps, shader, and agreement with the path shader on a simple case."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.render.baselines.relief import (
    ReliefMaps,
    ReliefOptions,
    ReliefRenderer,
    material_map,
    mip_chain_texels,
    normals_from_height,
    relief_maps,
)
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import as_detail
from path_detail.render.mesh import Material, load_mesh
from path_detail.render.program import ShaderError
from path_detail.render.renderer import Renderer

from helpers import SAMPLES, line_path, scene_doc

WIDE_U = {"u": {"points": [[-0.12, 0.0], [-0.1, -0.02], [0.1, -0.02], [0.12, 0.0]]}}


def _groove_scene(**extra):
    doc = scene_doc([line_path((0.0, 0.5), (1.0, 0.5), profile="u", material="m", caps="none")],
                    profiles=WIDE_U, materials={"m": {"diffuse": [0.2, 0.5, 0.8], "specular": [0.0, 0.0, 0.0],
                                                      "shininess": 8}}, **extra)
    return parse_scene(doc).scene


@pytest.fixture(scope="module")
def plane():
    return load_mesh(SAMPLES / "plane.obj")


def test_mip_chain_and_bytes():
    assert mip_chain_texels(4) == 16 + 4 + 1
    assert mip_chain_texels(1) == 1
    z = np.zeros((4, 4), np.float32)
    maps = ReliefMaps(z, normals_from_height(z), z.astype(np.uint8), [Material()], 0.0, 1)
    assert maps.nbytes == 21 * 8 + 16


def test_normals_from_height_of_a_ramp():
    r = 16
    u = (np.arange(r) + 0.5) / r
    v = 1.0 - (np.arange(r) + 0.5) / r
    h = (0.1 * u[None, :] + 0.05 * v[:, None]).astype(np.float32)  # row 0 is v = 1
    n = normals_from_height(h)
    expect = np.array([-0.1, -0.05, 1.0]) / np.linalg.norm([-0.1, -0.05, 1.0])
    np.testing.assert_allclose(n[r // 2, r // 2], expect, atol=1e-5)


def test_material_map_marks_the_groove():
    sc = _groove_scene()
    mat = material_map(sc, 16)
    assert mat[8, 8] == 1  # row 8 ~ v = 0.47: inside the groove (|v - 0.5| < 0.1)
    assert mat[0, 0] == 0 and mat[15, 3] == 0


def test_maps_are_cached_on_disk(tmp_path):
    sc = _groove_scene()
    a = relief_maps(sc, 16, supersample=1, root=tmp_path)
    assert a.cache is not None and a.seconds > 0
    b = relief_maps(sc, 16, supersample=1, root=tmp_path)
    assert b.cache == a.cache and b.seconds == 0.0
    np.testing.assert_array_equal(a.height, b.height)
    np.testing.assert_array_equal(a.material, b.material)
    assert a.height.min() == pytest.approx(-0.02, abs=1e-6)


def test_flat_height_map_equals_the_base_surface(ctx, plane):
    size = (32, 32)
    z = np.zeros((8, 8), np.float32)
    base = plane.material or Material()
    maps = ReliefMaps(z, normals_from_height(z), z.astype(np.uint8), [base], 0.0, 1)
    cam = orbit_camera(plane.centre, plane.radius, (30.0, 40.0, 2.0), 35.0, size)
    rel = ReliefRenderer(plane, size, maps)
    ref = Renderer(plane, size, None)
    a, b = rel.render(cam, (60.0, 50.0)), ref.render(cam, (60.0, 50.0))
    np.testing.assert_allclose(a.color, b.color, atol=2e-5)
    np.testing.assert_allclose(a.hit[..., 0], 0.0, atol=1e-7)
    np.testing.assert_allclose(a.normal[..., :3], b.normal[..., :3], atol=1e-5)
    rel.release()
    ref.release()


def test_wide_groove_from_above_agrees_with_the_path_shader(ctx, plane):
    size = (48, 48)
    sc = _groove_scene()
    maps = relief_maps(sc, 128, supersample=2, cache=False)
    detail = as_detail(encode_scene(sc).encoded, "groove")
    cam = orbit_camera(plane.centre, plane.radius, (0.0, 90.0, 1.2), 35.0, size)
    light = (0.0, 90.0)  # from above: no shadows, so only the geometry and the shading are compared
    rel = ReliefRenderer(plane, size, maps)
    path = Renderer(plane, size, detail)
    a, b = rel.render(cam, light), path.render(cam, light)
    valid = (a.hit[..., 3] > 0) & (b.hit[..., 3] > 0)
    assert valid.mean() > 0.9
    dh = np.abs(a.hit[..., 0] - b.hit[..., 0])[valid]
    assert np.median(dh) < 1e-4
    assert (dh < 2e-3).mean() > 0.95  # the walls are sloped: a texel off there
    floor = valid & (np.abs(b.hit[..., 0] + 0.02) < 1e-5)
    assert floor.sum() > 50
    # the groove's material; the floor's normal is exact except within a texel or two of the walls, where
    # central differences of the height map tilt it
    err = np.abs(a.color[floor, :3] - b.color[floor, :3]).max(-1)
    assert (err < 2e-3).mean() > 0.8
    assert np.median(err) < 1e-3
    # elsewhere the colours agree but on the 45° walls (~10% of the pixels), where the map's normals are
    # central differences over a texel that straddles the wall's edges
    dc = np.abs(a.color[..., :3] - b.color[..., :3]).max(-1)[valid]
    assert (dc < 0.02).mean() > 0.85
    assert abs(float(a.color[valid, :3].mean() - b.color[valid, :3].mean())) < 0.03
    rel.release()
    path.release()


def test_shadows_and_fsaa_options(ctx, plane):
    size = (32, 32)
    sc = _groove_scene()
    maps = relief_maps(sc, 32, supersample=1, cache=False)
    cam = orbit_camera(plane.centre, plane.radius, (0.0, 60.0, 1.2), 35.0, size)
    low_light = (0.0, 15.0)  # across the groove: its floor is partly in shadow
    lit = ReliefRenderer(plane, size, maps, ReliefOptions(shadows=False)).render(cam, low_light)
    shadowed = ReliefRenderer(plane, size, maps, ReliefOptions(shadows=True)).render(cam, low_light)
    assert (shadowed.color[..., :3].sum(-1) < lit.color[..., :3].sum(-1) - 1e-3).sum() > 10
    fsaa = ReliefRenderer(plane, size, maps, ReliefOptions(supersample=2))
    assert fsaa.render_size == (64, 64)
    f = fsaa.render(cam, low_light)
    assert f.color.shape == (32, 32, 4) and np.isfinite(f.color).all()
    steps = ReliefRenderer(plane, size, maps, ReliefOptions(linear_steps=16, binary_steps=6))
    assert steps.defines["RELIEF_LINEAR_STEPS"] == 16 and steps.defines["RELIEF_BINARY_STEPS"] == 6
    assert steps.time(cam, low_light, frames=2, warmup=0).ms_per_frame > 0
    with pytest.raises(ValueError):
        ReliefRenderer(plane, size, maps, ReliefOptions(linear_steps=0))
    for r in (fsaa, steps):
        r.release()


def test_undeclared_define_is_refused(ctx):
    from path_detail.render.program import assemble

    with pytest.raises(ShaderError):
        assemble("relief.glsl", {"RELIEF_LINEAR_STEP": 3})
