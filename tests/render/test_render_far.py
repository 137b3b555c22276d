"""Far views (VARIANT_FAR, docs/geometry.md "Far views"): a far plane of fine grooves converges to the
64-spp mean colour, so do trapezoid grooves seen low (masking and shadows; the generic variant too, and
under a light below the horizon, which lights nothing), a zoom-out turntable flickers
no more than the 64-spp one, pixels whose footprint stays below the blend's start are the exact --aa's,
and only --aa builds and uploads the pyramid."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import as_detail, load_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import SAMPLES, line_path, scene_doc

LIGHT = (60.0, 50.0)
#: the far plane's interior mean colour against the 64-spp reference's (linear RGB, each channel);
#: measured 0.0003 dark (the footprint's statistics: docs/geometry.md "Far views"; 0.0026 bright from the
#: pyramid mixed with the walk, 0.0038 dark before the facets)
MEAN_TOL = 0.004
#: frame-to-frame difference energy of --aa over the reference's (issue 14's target): measured 0.94 (0.78
#: with the pyramid mixed with the walk up to 8 cells, 1.25 with 2x2-cell texels and the blend over 2.5-5
#: cells; the exact --aa alone 1.17, point sampling 61)
FLICKER_RATIO = 1.0


@pytest.fixture(scope="module")
def grooves():
    # 40 fine V grooves along u, 0.008 wide on a 0.025 pitch: from afar several per pixel
    prof = {"v": {"points": [[-0.004, 0.0], [0.0, -0.004], [0.004, 0.0]]}}
    paths = [line_path((-0.5, 0.0125 + 0.025 * k), (1.5, 0.0125 + 0.025 * k), caps="none") for k in range(40)]
    res = encode_scene(parse_scene(scene_doc(paths, profiles=prof)).scene, far=True)
    return load_mesh(SAMPLES / "plane.obj"), as_detail(res.encoded)


def _interior(ref):
    return binary_erosion(ref.color[..., 3] > 0.999, iterations=2)


@pytest.mark.parametrize("aa_samples", [4, 16])
def test_a_far_plane_of_fine_grooves_converges_to_the_reference_mean(ctx, grooves, aa_samples):
    """Several grooves to a pixel: the footprint's statistics decide, with 4 supersamples and with 16 (whose
    blend starts later; at these footprints both are the statistics alone: RMSE 0.0073 against the exact
    walk's 0.0144 and point sampling's 0.113)."""
    mesh, detail = grooves
    size = 48
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 60.0, 4.0), 35.0, (size, size))
    opts = RenderOptions(aa=True, aa_samples=aa_samples)
    far = Renderer(mesh, (size, size), detail, opts, ctx=ctx)
    exact = Renderer(mesh, (size, size), dataclasses.replace(detail, far=None), opts, ctx=ctx)
    assert far.defines["VARIANT_FAR"] == 1 and "VARIANT_FAR" not in exact.defines
    point = Renderer(mesh, (size, size), detail, RenderOptions(), ctx=ctx)
    ref = point.render(cam, LIGHT, samples=64)
    img, img_exact, img_point = far.render(cam, LIGHT), exact.render(cam, LIGHT), point.render(cam, LIGHT)
    inside = _interior(ref)
    assert inside.sum() > 300
    # the view is far: the statistics decide (the exact walk alone is visibly off)
    assert np.abs(img.color - img_exact.color)[inside, :3].max() > 0.02
    mean_ref = ref.color[inside, :3].mean(0)
    np.testing.assert_allclose(img.color[inside, :3].mean(0), mean_ref, atol=MEAN_TOL)

    def rmse(a):
        return float(np.sqrt(((a.color - ref.color)[inside, :3] ** 2).mean()))

    assert rmse(img) < 0.5 * rmse(img_point), (rmse(img), rmse(img_point))
    assert rmse(img) < rmse(img_exact), (rmse(img), rmse(img_exact))
    for r in (far, exact, point):
        r.release()


@pytest.fixture(scope="module")
def trapezoids():
    # long grooves with a floor and walls steeper than the view (64° against 30° of elevation)
    prof = {"t": {"points": [[-0.006, 0.0], [-0.0036, -0.005], [0.0036, -0.005], [0.006, 0.0]]}}
    paths = [line_path((-0.5, 0.01 + 0.02 * k), (1.5, 0.01 + 0.02 * k), caps="none", profile="t", material="m")
             for k in range(50)]
    mats = {"m": {"diffuse": [0.8, 0.8, 0.75], "specular": [0.3, 0.3, 0.3], "shininess": 24}}
    base = {"diffuse": [0.5, 0.25, 0.2], "specular": [0.05, 0.05, 0.05], "shininess": 8}
    doc = scene_doc(paths, profiles=prof, materials=mats, base_material=base)
    detail = as_detail(encode_scene(parse_scene(doc).scene, grid=128, far=True).encoded)
    return load_mesh(SAMPLES / "plane.obj"), detail


def _trapezoid_error(ctx, trapezoids, light, options):
    """The far view's difference from the 64-spp reference over the interior (linear RGB, ``(N, 3)``)."""
    mesh, detail = trapezoids
    size = 48
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 30.0, 4.0), 35.0, (size, size))  # footprints ~8 cells
    far = Renderer(mesh, (size, size), detail, options, ctx=ctx)
    point = Renderer(mesh, (size, size), detail, RenderOptions(), ctx=ctx)
    ref, img = point.render(cam, light, samples=64), far.render(cam, light)
    inside = _interior(ref)
    assert inside.sum() > 150
    far.release()
    point.release()
    return (img.color - ref.color)[inside, :3]


@pytest.mark.parametrize("generic", [False, True])
def test_trapezoid_grooves_seen_low_keep_their_mean_colour(ctx, trapezoids, generic):
    # the walls turned away from the view hide part of the floors, and those turned away from the light
    # shadow part of them; the far views' facets (docs/geometry.md "Far views") carry both (measured: mean
    # within 0.0006, RMSE 0.0084; 0.0005, 0.011 from the pyramid; the mean normal with its fitted view
    # weighting before them: 0.039 bright, 0.049). The generic variant, built for protrusions, tells at run
    # time that these grooves have none and shades the same facets (measured with the base-shadow /
    # mean-normal model instead: 0.054 bright, 0.056)
    d = _trapezoid_error(ctx, trapezoids, LIGHT, RenderOptions(aa=True, generic=generic))
    np.testing.assert_allclose(d.mean(0), 0.0, atol=MEAN_TOL)
    assert float(np.sqrt((d**2).mean())) < 0.02


def test_a_light_below_the_horizon_lights_no_far_facet(ctx, trapezoids):
    # the exact walk and the reference light nothing (ambient alone); the facets, walls facing the light
    # included, neither (measured: mean within 0.0001, RMSE 0.0008; lit walls before: 0.017 bright, 0.026)
    d = _trapezoid_error(ctx, trapezoids, (0.0, -5.0), RenderOptions(aa=True))
    np.testing.assert_allclose(d.mean(0), 0.0, atol=0.001)
    assert float(np.sqrt((d**2).mean())) < 0.004


def test_a_zoom_out_turntable_flickers_no_more_than_the_reference(ctx, grooves):
    mesh, detail = grooves
    size = 48
    far = Renderer(mesh, (size, size), detail, RenderOptions(aa=True), ctx=ctx)
    point = Renderer(mesh, (size, size), detail, RenderOptions(), ctx=ctx)
    frames = {"far": [], "ref": [], "point": []}
    for k in range(6):  # from footprints within the exact region sampling's reach to all-pyramid ones
        cam = orbit_camera(mesh.centre, mesh.radius, (30.0 + 2.0 * k, 60.0, 1.5 * 1.3**k), 35.0, (size, size))
        frames["far"].append(far.render(cam, LIGHT))
        frames["ref"].append(point.render(cam, LIGHT, samples=64))
        frames["point"].append(point.render(cam, LIGHT))

    def energy(name):  # mean squared frame-to-frame difference over the pixels covered in both frames
        fs, rs = frames[name], frames["ref"]
        out = []
        for a, b, ra, rb in zip(fs, fs[1:], rs, rs[1:], strict=False):
            both = _interior(ra) & _interior(rb)
            assert both.sum() > 50
            out.append(((a.color - b.color)[both, :3] ** 2).mean())
        return float(np.mean(out))

    e_far, e_ref, e_point = energy("far"), energy("ref"), energy("point")
    assert e_far <= FLICKER_RATIO * e_ref, (e_far, e_ref)
    assert e_point > 1.5 * e_ref  # point sampling flickers: the measure can tell
    far.release()
    point.release()


def test_pixels_below_the_blend_start_are_the_exact_aa(ctx):
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "bricks.paths.json")
    assert detail.ensure_far()
    # footprints of at most 0.6 cells (measured; the blend starts at 0.9)
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 60.0, 1.0), 35.0, (64, 64))
    a = Renderer(mesh, (64, 64), detail, RenderOptions(aa=True), ctx=ctx)
    a._near_defines = None  # the program with the pyramid's code, whatever the view (not the near variant)
    b = Renderer(mesh, (64, 64), dataclasses.replace(detail, far=None), RenderOptions(aa=True), ctx=ctx)
    assert a.defines["VARIANT_FAR"] == 1 and "VARIANT_FAR" not in b.defines
    np.testing.assert_array_equal(a.render(cam, LIGHT).color, b.render(cam, LIGHT).color)
    assert a.drawn_defines["VARIANT_FAR"] == 1
    a.release()
    b.release()


def test_more_supersamples_start_the_blend_later_and_the_renderer_knows_it(ctx):
    """With 16 supersamples the blend starts at twice the footprint (far_blend_scale): a view whose
    footprints stay below 1.8 cells (bound 1.52) is drawn without the far views' code by the renderer, and
    is what the program with it draws, bit for bit (weight 0); with 4, that view needs them."""
    from path_detail.render.renderer import far_blend_scale

    assert [far_blend_scale(n) for n in (1, 4, 9, 16, 64)] == [1.0, 1.0, 1.5, 2.0, 2.0]
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "bricks.paths.json")
    assert detail.ensure_far()
    size = (48, 48)
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 60.0, 2.2), 35.0, size)
    auto = Renderer(mesh, size, detail, RenderOptions(aa=True, aa_samples=16), ctx=ctx)
    always = Renderer(mesh, size, detail, RenderOptions(aa=True, aa_samples=16), ctx=ctx)
    always._near_defines = None
    four = Renderer(mesh, size, detail, RenderOptions(aa=True), ctx=ctx)
    a, b = auto.render(cam, LIGHT), always.render(cam, LIGHT)
    four.render(cam, LIGHT)
    assert auto.drawn_defines["VARIANT_FAR"] == 0 and always.drawn_defines["VARIANT_FAR"] == 1
    assert four.drawn_defines["VARIANT_FAR"] == 1
    for name in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for r in (auto, always, four):
        r.release()


def _exact_footprint_cells(cam, size, cells) -> float:
    """The largest footprint (far_weight's: the longer UV change per pixel along x or y, in cells) over the
    plane's pixels, from each pixel centre's ray met with the plane y = 0 (u = (x + 1) / 2, v = (1 - z) / 2)."""
    w, h = size
    inv = np.linalg.inv(cam.view_projection)
    px, py = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    ndc = np.stack([px / w * 2 - 1, 1 - py / h * 2], -1)
    near = np.c_[ndc.reshape(-1, 2), -np.ones(w * h), np.ones(w * h)] @ inv.T
    far = np.c_[ndc.reshape(-1, 2), np.ones(w * h), np.ones(w * h)] @ inv.T
    a, b = near[:, :3] / near[:, 3:], far[:, :3] / far[:, 3:]
    t = a[:, 1] / (a[:, 1] - b[:, 1])
    p = a + t[:, None] * (b - a)
    on = ((t > 0) & (np.abs(p[:, 0]) <= 1) & (np.abs(p[:, 2]) <= 1)).reshape(h, w)
    uv = np.stack([(p[:, 0] + 1) / 2, (1 - p[:, 2]) / 2], -1).reshape(h, w, 2) * np.asarray(cells)
    dx = np.linalg.norm(uv[:, 1:] - uv[:, :-1], axis=-1)[:-1]
    dy = np.linalg.norm(uv[1:] - uv[:-1], axis=-1)[:, :-1]
    both = on[:-1, :-1] & on[:-1, 1:] & on[1:, :-1]
    return float(np.maximum(dx, dy)[both].max())


@pytest.mark.parametrize("view", [(30.0, 35.0, 4.0), (10.0, 20.0, 1.0), (30.0, 60.0, 0.6), (200.0, 50.0, 2.0)])
def test_the_footprint_bound_holds_the_plane_and_stays_close(view):
    """footprint_cells_bound (the renderer's choice of the variant without the pyramid) is at least the
    largest footprint any pixel has, and not much more (the plane's part off the screen is clipped away)."""
    from path_detail.render.renderer import footprint_cells_bound

    mesh = load_mesh(SAMPLES / "plane.obj")
    size, cells = (96, 64), (42, 42)
    cam = orbit_camera(mesh.centre, mesh.radius, view, 35.0, size)
    exact = _exact_footprint_cells(cam, size, cells)
    bound = footprint_cells_bound(mesh.positions, mesh.faces, mesh.uvs, cam.view_projection, size, cells)
    assert exact <= bound <= 1.4 * exact, (exact, bound)


def test_views_whose_footprints_stay_below_the_blend_draw_without_the_pyramid_and_the_same_pixels(ctx):
    """--aa compiles the pyramid's code in only for views whose footprints reach the blend's start: a zoom
    out from the plane switches variant where the bound passes it, and every frame is the one the program
    with the pyramid draws, bit for bit."""
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "bricks.paths.json")
    assert detail.ensure_far()
    size = (48, 48)
    auto = Renderer(mesh, size, detail, RenderOptions(aa=True), ctx=ctx)
    always = Renderer(mesh, size, detail, RenderOptions(aa=True), ctx=ctx)
    always._near_defines = None
    chosen = []
    for dist in (0.6, 1.4, 2.4, 3.0):  # footprints of at most 0.40, 0.93, 1.53, 1.78 cells
        cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 60.0, dist), 35.0, size)
        a, b = auto.render(cam, LIGHT), always.render(cam, LIGHT)
        chosen.append(auto.drawn_defines["VARIANT_FAR"])
        for name in ("color", "hit", "normal", "tnormal"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert chosen[0] == 0 and chosen[-1] == 1 and chosen == sorted(chosen), chosen
    assert auto.defines["VARIANT_FAR"] == 1  # what the renderer can draw
    auto.release()
    always.release()


def test_only_aa_builds_and_uploads_the_pyramid(ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = load_detail(SAMPLES / "crossing.paths.json")
    assert detail.far is None and len(list(tmp_path.glob("*.exr"))) == 1  # the plain encoding alone
    plain = Renderer(mesh, (8, 8), detail, RenderOptions(), ctx=ctx)
    assert detail.far is None and len(plain._textures) == 2 and "u_far0" not in plain.program
    aa = Renderer(mesh, (8, 8), detail, RenderOptions(aa=True), ctx=ctx)
    assert detail.far is not None and len(aa._textures) == 4 and len(list(tmp_path.glob("*.exr"))) == 2
    again = load_detail(SAMPLES / "crossing.paths.json", far=True)  # the cached far encoding, read back
    np.testing.assert_array_equal(again.far, detail.far)
    plain.release()
    aa.release()
