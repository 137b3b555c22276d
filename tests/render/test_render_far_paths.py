"""Far views from the paths (shaders/detail_filtered.glsl far_paths, docs/geometry.md "Far views"): the
footprint's statistics the shader integrates from the paths equal the brute-force means of the exact solid's
top surface over the same footprint; walls across the u and v axes are shaded along their own axes (a
pattern turned by 45° with the view and the light gives the same far colour); the far pass draws the same
pixels as the surface program alone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from path_detail.encode import prefilter
from path_detail.encode.encoder import encode_scene, load_any
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid
from path_detail.encode.tolerances import CELL_CROSSING
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import as_detail, load_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions, footprint_cells_share

from helpers import SAMPLES, line_path, scene_doc

LIGHT = (60.0, 50.0)
#: brute-force samples per footprint side, pixels compared per scene
BRUTE_SIDE = 48
PIXELS = 24
#: the paths' statistics against the brute force, worst pixel of the 24 (shares, normal components, moments
#: and cross moment), part of it the brute force's own noise. Measured: bricks 0.0034 / 0.0035 / 0.0070
#: (without the intersected ends' stop: 0.0088 / 0.0068 / 0.0077), letters 0.0074 / 0.0074 / 0.0009 (their
#: quadratics' chords; 0.036 with 4 chords), scratches 0.0088 / 0.0053 / 0.023 (thin tapered grooves),
#: cracks 0.0029 / 0.0038 / 0.0048; the means over the pixels within MEAN_TOL (measured within 0.0009)
TOL = {"bricks": (0.006, 0.006, 0.012), "letters": (0.013, 0.013, 0.004), "scratches": (0.015, 0.01, 0.04),
       "cracks": (0.006, 0.007, 0.009)}
MEAN_TOL = 0.0015


def _frames(ctx, mesh, detail, cam, size):
    """The shader's statistics (CONFIG_FAR_STATS 1) and footprints (2) per pixel."""
    out = {}
    for k in (1, 2):
        r = Renderer(mesh, (size, size), detail, RenderOptions(aa=True, msaa=0, empty_pass=False, far_stats=k),
                     ctx=ctx)
        assert r.defines.get("CONFIG_FAR_STATS") == k
        out[k] = r.render(cam, LIGHT)
        r.release()
    return out


@pytest.mark.parametrize("name", ["bricks", "letters", "scratches", "cracks"])
def test_the_paths_statistics_equal_the_brute_force_ones(ctx, name):
    """Lines and T junctions (bricks), quadratics, caps and corners (letters), tapered and sampled
    perturbations (scratches, cracks): the shader's means over each footprint (shares of the palette
    materials, the facet normal, the moments n_u²/n_h, n_v²/n_h and the cross moment n_u n_v / n_h) against
    prefilter.point_quantities sampled over the same parallelogram."""
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / f"{name}.paths.json")
    assert detail.ensure_far()
    size = 48
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 6.0), 35.0, (size, size))
    fr = _frames(ctx, mesh, detail, cam, size)
    stats = np.concatenate([fr[1].color[..., :3], fr[1].hit[..., :1], fr[1].normal[..., :3],
                            fr[1].tnormal[..., 2:3]], -1)        # share.1 share.2 n.h n.u n.v m2.u m2.v cross
    uv = fr[1].tnormal[..., :2]
    duv = np.concatenate([fr[2].color[..., :3], fr[2].hit[..., :1]], -1)
    held = fr[2].normal[..., 0] > 0.5  # the job list held the footprint
    covered = fr[1].color[..., 3] > 0.999
    assert held[covered].all()
    cells = np.sqrt(np.hypot(duv[..., 0], duv[..., 1]) * np.hypot(duv[..., 2], duv[..., 3])) * detail.grid.shape[1]
    assert 1.5 < cells[covered].min() and cells[covered].max() < 6.0  # the paths' range
    m, n = detail.grid.shape[:2]
    scene = load_any(SAMPLES / f"{name}.paths.json").scene
    els = encode_scene(scene, far=False).elements
    solid = Solid(els)
    slot = prefilter.far_palette_slots(scene, els, detail.meta)
    # footprints away from crossings (where two crossing bands both count: docs/geometry.md "Far views")
    crossing = (detail.grid[..., 3].astype(np.int64) & CELL_CROSSING) != 0
    lo = np.floor((uv - 0.5 * (np.abs(duv[..., :2]) + np.abs(duv[..., 2:]))) * (n, m)).astype(int)
    hi = np.floor((uv + 0.5 * (np.abs(duv[..., :2]) + np.abs(duv[..., 2:]))) * (n, m)).astype(int)
    away = np.zeros_like(covered)
    for y, x in np.argwhere(covered):
        (u0, v0), (u1, v1) = np.clip(lo[y, x], 0, (n - 1, m - 1)), np.clip(hi[y, x], 0, (n - 1, m - 1))
        away[y, x] = not crossing[v0:v1 + 1, u0:u1 + 1].any()
    rng = np.random.default_rng(0)
    where = np.argwhere(away)
    assert len(where) > 2 * PIXELS
    pick = where[rng.choice(len(where), PIXELS, replace=False)]
    a = (np.arange(BRUTE_SIDE) + 0.5) / BRUTE_SIDE - 0.5
    A, B = (x.ravel()[:, None] for x in np.meshgrid(a, a))
    err = []
    for y, x in pick:
        d = duv[y, x]
        X = uv[y, x] + A * d[None, :2] + B * d[None, 2:]
        vals, _ = prefilter.point_quantities(solid, slot, X, np.zeros(len(X), dtype=bool))
        cross = np.where(vals[:, 3] > 0, vals[:, 4] * vals[:, 5] / np.maximum(vals[:, 3], 1e-3), 0.0)
        m = vals.mean(0)
        brute = np.array([m[0], m[1], m[3], m[4], m[5], m[6], m[7], cross.mean()])
        err.append(stats[y, x] - brute)
    err = np.array(err)
    assert stats[covered][:, :2].sum(1).max() > 0.05  # features are there
    share, normal, moment = TOL[name]
    assert np.abs(err[:, 0:2]).max() < share, err[:, 0:2]
    assert np.abs(err[:, 2:5]).max() < normal, err[:, 2:5]
    assert np.abs(err[:, 5:8]).max() < moment, err[:, 5:8]
    assert np.abs(err.mean(0)).max() < MEAN_TOL, err.mean(0)


@pytest.fixture(scope="module")
def turned():
    """Trapezoid grooves (walls steeper than the view) along u, and the same grooves along the diagonal
    u = v: one pattern, turned by 45°."""
    prof = {"t": {"points": [[-0.006, 0.0], [-0.0036, -0.005], [0.0036, -0.005], [0.006, 0.0]]}}
    mats = {"m": {"diffuse": [0.8, 0.8, 0.75], "specular": [0.3, 0.3, 0.3], "shininess": 24}}
    base = {"diffuse": [0.5, 0.25, 0.2], "specular": [0.05, 0.05, 0.05], "shininess": 8}
    pitch = 0.03
    along = [line_path((-0.5, pitch * (k + 0.5)), (1.5, pitch * (k + 0.5)), caps="none", profile="t",
                       material="m") for k in range(34)]
    step = pitch * np.sqrt(2.0)
    diag = [line_path((float(max(-0.5, -0.5 + c)), float(max(-0.5, -0.5 - c))),
                      (float(min(1.5, 1.5 + c)), float(min(1.5, 1.5 - c))), caps="none", profile="t", material="m")
            for c in np.arange(-1.9, 1.9, step)]

    def detail(paths):
        doc = scene_doc(paths, profiles=prof, materials=mats, base_material=base)
        return as_detail(encode_scene(parse_scene(doc).scene, grid=48, far=True).encoded)

    return load_mesh(SAMPLES / "plane.obj"), detail(along), detail(diag)


def _far_and_reference(ctx, mesh, detail, azimuth, light_azimuth):
    size = 48
    cam = orbit_camera(mesh.centre, mesh.radius, (azimuth, 30.0, 4.0), 35.0, (size, size))
    light = (light_azimuth, 50.0)
    far = Renderer(mesh, (size, size), detail, RenderOptions(aa=True), ctx=ctx)
    point = Renderer(mesh, (size, size), detail, RenderOptions(), ctx=ctx)
    img, ref = far.render(cam, light), point.render(cam, light, samples=64)
    far.release()
    point.release()
    inside = binary_erosion(ref.color[..., 3] > 0.999, iterations=2)
    assert inside.sum() > 150
    return img.color[inside, :3], ref.color[inside, :3]


def test_walls_across_the_axes_keep_their_far_colour(ctx, turned):
    """The facets follow the principal axes of the moments' tensor, the cross moment included: the
    diagonal grooves seen and lit from 45° further round are the grooves along u (the same far colour, and
    each within the 64-spp reference's; measured: the two 0.0001 apart, each within 0.0003 of its
    reference; with the walls split along u and v, 0.13 off)."""
    mesh, along, diag = turned
    a, ref_a = _far_and_reference(ctx, mesh, along, 30.0, 60.0)
    d, ref_d = _far_and_reference(ctx, mesh, diag, 75.0, 105.0)
    np.testing.assert_allclose(ref_a.mean(0), ref_d.mean(0), atol=0.003)  # the two views show one thing
    np.testing.assert_allclose(a.mean(0), ref_a.mean(0), atol=0.003)
    np.testing.assert_allclose(d.mean(0), ref_d.mean(0), atol=0.003)
    np.testing.assert_allclose(d.mean(0), a.mean(0), atol=0.003)


@pytest.mark.parametrize("model,paths,view", [
    ("plane.obj", "bricks.paths.json", (30.0, 35.0, 8.0)),
    ("plane.obj", "scratches.paths.json", (30.0, 35.0, 4.0)),
    ("sphere.obj", None, (30.0, 35.0, 16.0)),
])
def test_the_far_pass_draws_the_same_pixels(ctx, model, paths, view):
    """Where the far pass is drawn (enough of the view's footprints reach the statistics alone), colour and
    AOVs are bit for bit the surface program's alone."""
    mesh = load_mesh(SAMPLES / model)
    detail = load_detail(SAMPLES / paths) if paths else load_detail(SAMPLES / model.replace(".obj", ".paths.json"))
    size = 64
    cam = orbit_camera(mesh.centre, mesh.radius, view, 35.0, (size, size))
    with_pass = Renderer(mesh, (size, size), detail, RenderOptions(aa=True, far_pass=True), ctx=ctx)
    without = Renderer(mesh, (size, size), detail, RenderOptions(aa=True, far_pass=False), ctx=ctx)
    a, b = with_pass.render(cam, LIGHT), without.render(cam, LIGHT)
    assert with_pass.far_pass_drawn and not without.far_pass_drawn
    for name in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # the pass took much of the view (the renderer's estimate)
    m, n = detail.grid.shape[:2]
    assert footprint_cells_share(mesh.positions, mesh.faces, mesh.uvs, cam.view_projection, (size, size), (n, m),
                                 1.5) > 0.5
    with_pass.release()
    without.release()


def test_the_far_pass_is_left_out_where_few_footprints_reach_it(ctx):
    """The renderer's rule: not drawn where the footprints stay below the statistics' full weight (a close
    view), nor where the estimate finds too few reaching it."""
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "bricks.paths.json")
    size = 64
    r = Renderer(mesh, (size, size), detail, RenderOptions(aa=True), ctx=ctx)
    shares = []
    for dist in (1.0, 2.0, 8.0):
        cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, dist), 35.0, (size, size))
        r.set_scene(cam, LIGHT)
        m, n = detail.grid.shape[:2]
        shares.append((footprint_cells_share(mesh.positions, mesh.faces, mesh.uvs, cam.view_projection,
                                             (size, size), (n, m), 1.5), r.far_pass_drawn))
    assert [drawn for _, drawn in shares] == [False, False, True], shares
    assert shares[1][0] < 0.5 <= shares[2][0]
    r.release()
