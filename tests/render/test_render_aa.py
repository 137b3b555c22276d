"""``--aa`` (section 5.7): region sampling of isolated features and in-walk supersampling where CSG is
needed, measured against point sampling and the converged reference (the point-sampling shader at 64
stratified samples per pixel). Errors of the detail are mean FLIP over the pixels the mesh covers fully in
every reference sample; the mesh's outline (multisampled coverage, ``RenderOptions.msaa``) is held to 16
spp by sRGB RMSE over the pixels it crosses."""

from __future__ import annotations

import moderngl
import numpy as np
import pytest
from scipy.ndimage import binary_dilation, binary_erosion

from path_detail.encode.encoder import encode_scene
from path_detail.encode.errors import UsageError
from path_detail.encode.paths import parse_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.compare import flip_error
from path_detail.render.detail import as_detail, find_sidecar, load_detail
from path_detail.render.image import linear_to_srgb
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import SAMPLES, line_path, scene_doc

PLANE = SAMPLES / "plane.obj"
LIGHT = (60.0, 50.0)


def _flip_interior(ref, img) -> float:
    fmap = flip_error(ref.color, img.color)[1]
    inside = binary_erosion(ref.color[..., 3] > 0.999, iterations=1)
    assert inside.mean() > 0.3
    return float(fmap[inside].mean())


def _encoded(doc):
    return as_detail(encode_scene(parse_scene(doc).scene).encoded)


def _render(ctx, mesh, detail, view, size=48, light=LIGHT, **opts):
    """Point sampling, --aa and the 64-sample reference of one view."""
    cam = orbit_camera(mesh.centre, mesh.radius, view, 35.0, (size, size))
    frames = {}
    for name, aa, spp in (("point", False, 1), ("aa", True, 1), ("ref", False, 64)):
        r = Renderer(mesh, (size, size), detail, RenderOptions(aa=aa, **opts), ctx=ctx)
        frames[name] = r.render(cam, light, samples=spp)
        assert r.defines["VARIANT_AA"] == int(aa)
        r.release()
    for f in frames.values():
        assert np.isfinite(f.color).all() and np.isfinite(f.hit).all()
    return frames


@pytest.fixture(scope="module")
def bricks():
    mesh = load_mesh(PLANE)
    return mesh, load_detail(find_sidecar(mesh.source))


@pytest.mark.parametrize("view", [(15.0, 90.0, 1.2), (15.0, 60.0, 1.6), (15.0, 10.0, 1.0)],
                         ids=["far-top", "far-oblique", "grazing"])
def test_aa_beats_point_sampling_on_far_and_grazing_views(ctx, bricks, view, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    mesh, detail = bricks  # many thin joints, T junctions (supersampled) and isolated runs (regions)
    f = _render(ctx, mesh, detail, view)
    point = _flip_interior(f["ref"], f["point"])
    aa = _flip_interior(f["ref"], f["aa"])
    assert aa < 0.5 * point, (aa, point)


def test_region_sampling_of_an_isolated_groove_is_near_the_reference(ctx):
    # one long straight groove, no ends on the tile: every cell is isolated (HAS_CSG = 0), so every
    # pixel is region sampled; from afar it is a couple of pixels wide
    doc = scene_doc([line_path((-0.5, 0.47), (1.5, 0.53), caps="none", width=0.5)])
    detail = _encoded(doc)
    mesh = load_mesh(PLANE)
    for light in (LIGHT, (100.0, 20.0)):  # the low light shadows part of the groove's far wall
        f = _render(ctx, mesh, detail, (15.0, 60.0, 1.6), light=light)
        r = Renderer(mesh, (8, 8), detail, RenderOptions(aa=True), ctx=ctx)
        assert r.defines["HAS_CSG"] == 0
        r.release()
        aa = _flip_interior(f["ref"], f["aa"])
        point = _flip_interior(f["ref"], f["point"])
        assert aa < 0.002, (light, aa)
        assert aa < 0.3 * point, (light, aa, point)


def test_region_sampling_of_parallel_grooves_that_share_cells(ctx):
    # two parallel grooves close enough that a third of the cells along them list both (not isolated): a
    # footprint only one of them can reach, or shadow, is region sampled all the same (HEAD before
    # footprint_single supersampled those cells: 0.0030 and 0.0040 here)
    doc = scene_doc([line_path((-0.5, 0.45), (1.5, 0.51), caps="none", width=0.5),
                     line_path((-0.5, 0.48), (1.5, 0.54), caps="none", width=0.5)])
    encoded = encode_scene(parse_scene(doc).scene).encoded
    grid = np.asarray(encoded.grid)
    occupied = grid[..., 1] >= 0.5
    assert occupied.any() and (grid[..., 1][occupied] >= 2).mean() > 0.3
    detail = as_detail(encoded)
    mesh = load_mesh(PLANE)
    for light in (LIGHT, (100.0, 20.0)):  # the low light across the grooves shadows their far walls
        f = _render(ctx, mesh, detail, (15.0, 60.0, 1.0), light=light)
        aa = _flip_interior(f["ref"], f["aa"])
        point = _flip_interior(f["ref"], f["point"])
        assert aa < 0.0025, (light, aa)
        assert aa < 0.3 * point, (light, aa, point)


def test_region_sampling_handles_protrusions_overhangs_and_one_sided_profiles(ctx):
    mesh = load_mesh(PLANE)
    for name in ("letters", "overhang", "one-sided", "curve"):
        detail = load_detail(SAMPLES / f"{name}.paths.json")
        f = _render(ctx, mesh, detail, (20.0, 50.0, 1.0), size=40)
        aa = _flip_interior(f["ref"], f["aa"])
        point = _flip_interior(f["ref"], f["point"])
        assert aa < 0.6 * point, (name, aa, point)


def test_aa_on_a_curved_mesh(ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    mesh = load_mesh(SAMPLES / "cylinder.obj")
    detail = load_detail(find_sidecar(mesh.source))
    f = _render(ctx, mesh, detail, (30.0, 25.0, 1.6), size=40)
    assert _flip_interior(f["ref"], f["aa"]) < _flip_interior(f["ref"], f["point"])


def test_aa_on_an_empty_scene_is_the_base_surface(ctx):
    mesh = load_mesh(PLANE)
    detail = _encoded(scene_doc([]))
    cam = orbit_camera(mesh.centre, mesh.radius, (15.0, 60.0, 1.6), 35.0, (32, 32))
    a = Renderer(mesh, (32, 32), detail, RenderOptions(aa=True), ctx=ctx).render(cam, LIGHT)
    b = Renderer(mesh, (32, 32), detail, RenderOptions(msaa=4), ctx=ctx).render(cam, LIGHT)  # the same outline
    np.testing.assert_allclose(a.color, b.color, atol=1e-4)


def test_aa_aovs_are_its_largest_contribution(ctx, bricks):
    mesh, detail = bricks
    cam = orbit_camera(mesh.centre, mesh.radius, (15.0, 50.0, 0.8), 35.0, (48, 48))
    a = Renderer(mesh, (48, 48), detail, RenderOptions(aa=True), ctx=ctx).render(cam, LIGHT)
    p = Renderer(mesh, (48, 48), detail, RenderOptions(), ctx=ctx).render(cam, LIGHT)
    # mostly the point sample's feature (they differ only where a pixel straddles an edge)
    same = a.hit[..., 2] == p.hit[..., 2]
    assert same.mean() > 0.85
    assert np.isfinite(a.normal).all() and np.allclose(np.linalg.norm(a.normal[..., :3], axis=-1)[same], 1.0,
                                                        atol=1e-3)


def test_aa_samples_set_the_in_shader_supersamples(ctx):
    # an X crossing is all CSG: the in-shader supersamples decide the quality there
    mesh = load_mesh(PLANE)
    detail = load_detail(SAMPLES / "crossing.paths.json")
    cam = orbit_camera(mesh.centre, mesh.radius, (20.0, 60.0, 0.9), 35.0, (40, 40))
    ref = Renderer(mesh, (40, 40), detail, RenderOptions(), ctx=ctx).render(cam, LIGHT, samples=64)
    err = {}
    for n in (1, 16):
        r = Renderer(mesh, (40, 40), detail, RenderOptions(aa=True, aa_samples=n), ctx=ctx)
        assert r.defines["CONFIG_AA_SAMPLES"] == n
        err[n] = _flip_interior(ref, r.render(cam, LIGHT))
        r.release()
    assert err[16] < err[1]


def test_aa_is_compiled_in_only_with_aa_and_adds_at_most_a_third_in_texture_memory(ctx, bricks):
    # --aa reads the grid and data textures point sampling reads, plus the far-view pyramid (VARIANT_FAR,
    # docs/geometry.md "Far views"), which point sampling neither compiles in nor uploads
    mesh, detail = bricks
    plain = Renderer(mesh, (8, 8), detail, RenderOptions(), ctx=ctx)
    aa = Renderer(mesh, (8, 8), detail, RenderOptions(aa=True), ctx=ctx)
    assert "u_aa_offsets" not in plain.program and "u_aa_offsets" in aa.program
    assert "CONFIG_AA_SAMPLES" not in plain.defines and "VARIANT_FAR" not in plain.defines
    assert "u_far0" not in plain.program and aa.defines["VARIANT_FAR"] == 1

    assert [t.dtype for t in aa._textures[2:]] == ["f1", "f1"]  # the pyramid's 8-bit channels

    def nbytes(t):  # every mipmap level of an RGBA texture
        if isinstance(t, moderngl.Buffer):
            return t.size
        w, h = t.size
        total, per = 0, t.components * int(t.dtype[1:])
        while True:
            total += w * h * per
            if (w, h) == (1, 1) or not t.filter[0] == moderngl.LINEAR_MIPMAP_LINEAR:
                return total
            w, h = max(1, w // 2), max(1, h // 2)

    # the grid and the data, as textures or as storage buffers holding the same texels (CONFIG_DATA_BUFFER)
    assert list(map(nbytes, plain._textures)) == list(map(nbytes, aa._textures[:2]))
    assert sum(map(nbytes, aa._textures[2:])) <= sum(map(nbytes, plain._textures)) / 3
    assert sum(map(nbytes, aa._textures[2:])) == detail.far_nbytes
    plain.release()
    aa.release()


def test_aa_stays_finite_at_one_degree_of_elevation(ctx, bricks):
    mesh, detail = bricks
    cam = orbit_camera(mesh.centre, mesh.radius, (37.0, 1.0, 1.0), 35.0, (32, 32))
    f = Renderer(mesh, (32, 32), detail, RenderOptions(aa=True), ctx=ctx).render(cam, (200.0, 5.0))
    assert np.isfinite(f.color).all() and (f.color[..., :3] >= 0).all()


@pytest.mark.parametrize("name", ["bricks", "letters", "crossing", "curve"])
def test_aa_specialized_and_generic_give_the_same_pixels(ctx, name):
    mesh = load_mesh(PLANE)
    detail = load_detail(SAMPLES / f"{name}.paths.json")
    a = Renderer(mesh, (48, 48), detail, RenderOptions(aa=True), ctx=ctx)
    b = Renderer(mesh, (48, 48), detail, RenderOptions(aa=True, generic=True), ctx=ctx)
    assert a.defines != b.defines and a.defines["VARIANT_FAR"] == 1
    # near (footprints within a cell: the exact walk) and far (D 8: the pyramid alone where footprints
    # pass 8 cells, its shading choices among them)
    for dist in (1.0, 8.0):
        cam = orbit_camera(mesh.centre, mesh.radius, (20.0, 50.0, dist), 35.0, (48, 48))
        fa, fb = a.render(cam, LIGHT), b.render(cam, LIGHT)
        np.testing.assert_allclose(fa.color, fb.color, atol=1e-5)
        np.testing.assert_array_equal(fa.hit[..., 2], fb.hit[..., 2])
    a.release()
    b.release()


# --- the outline: multisampled coverage (RenderOptions.msaa, on with --aa) ------------------------------------


def _outline(coverage: np.ndarray) -> np.ndarray:
    """Pixels the mesh covers in part (``coverage`` strictly between 0 and 1), grown by a pixel."""
    return binary_dilation((coverage > 0.0) & (coverage < 1.0), iterations=1)


def _srgb_rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    d = linear_to_srgb(a[..., :3]) - linear_to_srgb(b[..., :3])
    return float(np.sqrt(np.mean(d[mask] ** 2)))


def _chart_edges(mesh, cam, shape) -> np.ndarray:
    """``(H, W) bool``: pixels a UV chart edge of ``mesh`` projects to, seen or hidden (an edge whose two
    faces give its ends different UVs: the cylinder's seam)."""
    pos = np.unique(np.round(mesh.positions, 5), axis=0, return_inverse=True)[1].reshape(-1)
    first, seams = {}, []
    for f in mesh.faces:
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            (pa, a), (pb, b) = sorted(((pos[a], a), (pos[b], b)))
            o = first.setdefault((pa, pb), (a, b))
            if not (np.allclose(mesh.uvs[o[0]], mesh.uvs[a]) and np.allclose(mesh.uvs[o[1]], mesh.uvs[b])):
                seams.append((a, b))
    mask = np.zeros(shape, dtype=bool)
    t = np.linspace(0.0, 1.0, 200)[:, None]
    for a, b in seams:
        clip = np.c_[(1 - t) * mesh.positions[a] + t * mesh.positions[b], np.ones(len(t))] @ cam.view_projection.T
        x = ((clip[:, 0] / clip[:, 3] + 1) * 0.5 * shape[1]).astype(int)
        y = ((1 - clip[:, 1] / clip[:, 3]) * 0.5 * shape[0]).astype(int)
        ok = (x >= 0) & (x < shape[1]) & (y >= 0) & (y < shape[0])
        mask[y[ok], x[ok]] = True
    return mask


@pytest.mark.parametrize("model", ["plane", "cylinder"])
def test_msaa_leaves_pixels_inside_a_chart_as_they_were(ctx, model, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    mesh = load_mesh(SAMPLES / f"{model}.obj")
    detail = load_detail(find_sidecar(mesh.source))
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 2.0), 35.0, (48, 48))
    frames = {}
    for msaa in (None, 0):
        r = Renderer(mesh, (48, 48), detail, RenderOptions(aa=True, msaa=msaa), ctx=ctx)
        assert r.msaa == (4 if msaa is None else 0)
        frames[msaa] = r.render(cam, LIGHT)
        r.release()
    new, old = frames[None], frames[0]
    # the detail is shaded once per pixel either way: where the 3x3 neighbourhood is covered and crosses no
    # chart edge, bit for bit
    edges = binary_dilation(_chart_edges(mesh, cam, (48, 48)), structure=np.ones((3, 3)))
    inside = binary_erosion(old.color[..., 3] > 0.999, structure=np.ones((3, 3)), border_value=0) & ~edges
    assert inside.sum() > 300
    for a, b in zip((new.color, new.hit, new.normal, new.tnormal), (old.color, old.hit, old.normal, old.tnormal),
                    strict=True):
        np.testing.assert_array_equal(a[inside], b[inside])
    # and the outline is blended: fractional coverage, in quarters
    partial = (new.color[..., 3] > 0.0) & (new.color[..., 3] < 1.0)
    assert partial.sum() > 20
    assert set(np.unique(new.color[..., 3])) <= {0.0, 0.25, 0.5, 0.75, 1.0}
    assert set(np.unique(old.color[..., 3])) <= {0.0, 1.0}
    if model == "cylinder":  # the seam is seen: its pixels blend the two sides' centres
        seam = edges & (old.color[..., 3] > 0.999)
        assert seam.sum() > 20 and (np.abs(new.color - old.color).max(-1)[seam] > 1e-4).any()


@pytest.fixture(scope="module")
def sphere_groove():
    # one groove around the sphere: a small shader variant (fast to compile), detail up to the outline
    mesh = load_mesh(SAMPLES / "sphere.obj")
    doc = scene_doc([line_path((-0.5, 0.45), (1.5, 0.55), caps="none", width=0.5)])
    return mesh, _encoded(doc)


#: the sphere's outline under --aa against 16 spp: sRGB RMSE over the outline pixels (measured 0.029 at 48²;
#: point sampling 0.103, --aa without MSAA 0.102)
SPHERE_OUTLINE_RMSE = 0.04


def test_sphere_outline_under_aa_is_near_16_spp(ctx, sphere_groove):
    mesh, detail = sphere_groove
    size = (48, 48)
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 3.0), 35.0, size)
    plain = Renderer(mesh, size, detail, RenderOptions(), ctx=ctx)
    ss16 = plain.render(cam, LIGHT, samples=16)
    point = plain.render(cam, LIGHT)
    plain.release()
    out = {}
    for msaa in (None, 0):
        r = Renderer(mesh, size, detail, RenderOptions(aa=True, msaa=msaa), ctx=ctx)
        out[msaa] = r.render(cam, LIGHT)
        r.release()
    outline = _outline(ss16.color[..., 3])
    assert outline.sum() > 80
    err = {k: _srgb_rmse(ss16.color, f.color, outline) for k, f in (("aa", out[None]), ("aa0", out[0]),
                                                                      ("point", point))}
    assert err["aa"] < SPHERE_OUTLINE_RMSE, err
    assert err["aa"] < 0.7 * err["aa0"] and err["aa"] < 0.7 * err["point"], err
    # coverage: 4 samples against 16 (measured RMS difference 0.057; a point-sampled outline's is ~0.3)
    cov = np.sqrt(np.mean((out[None].color[..., 3] - ss16.color[..., 3])[outline] ** 2))
    assert cov < 0.08, cov


def test_msaa_aovs_are_one_pixel_centres_never_averaged(ctx, sphere_groove):
    mesh, detail = sphere_groove
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 3.0), 35.0, (40, 40))
    r = Renderer(mesh, (40, 40), detail, RenderOptions(aa=True), ctx=ctx)
    f = r.render(cam, LIGHT)
    r.release()
    cov = f.color[..., 3]
    np.testing.assert_array_equal(f.hit[..., 3], cov)
    ids = f.hit[..., 2]
    assert np.array_equal(ids, np.round(ids))  # ids picked, not blended
    assert (ids[cov > 0] >= -1).all() and (ids[cov == 0] == -2).all()
    n = np.linalg.norm(f.normal[..., :3], axis=-1)[cov > 0]
    np.testing.assert_allclose(n, 1.0, atol=1e-3)
    assert ((cov > 0) & (cov < 1)).sum() > 20


def test_msaa_colour_alone_is_the_same_colour(ctx, bricks):
    mesh, detail = bricks
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 2.0), 35.0, (40, 40))
    frames = []
    for aovs in (True, False):
        r = Renderer(mesh, (40, 40), detail, RenderOptions(aa=True, aovs=aovs), ctx=ctx)
        frames.append(r.render(cam, LIGHT))
        r.release()
    np.testing.assert_array_equal(frames[0].color, frames[1].color)


@pytest.mark.parametrize("msaa", [1, 3, 64])
def test_msaa_refuses_sample_counts_the_gl_does_not_take(ctx, msaa):
    mesh = load_mesh(PLANE)
    with pytest.raises(UsageError, match="msaa"):
        Renderer(mesh, (8, 8), None, RenderOptions(msaa=msaa), ctx=ctx)


@pytest.mark.parametrize("view", [(30.0, 35.0, 8.0), (200.0, 20.0, 3.0)])
def test_msaa_resolve_over_the_mesh_box_gives_the_whole_window_pixels(ctx, bricks, view):
    """The resolve runs over the mesh's box on screen only; outside it the frame is background, as the
    full-window resolve makes it, bit for bit."""
    mesh, detail = bricks
    size = (48, 40)
    cam = orbit_camera(mesh.centre, mesh.radius, view, 35.0, size)
    r = Renderer(mesh, size, detail, RenderOptions(aa=True), ctx=ctx)
    boxed = r.render(cam, LIGHT)
    x, y, w, h = r._resolve_box
    assert 0 < w * h < 0.6 * size[0] * size[1]  # a box smaller than the window
    covered = np.argwhere(boxed.color[..., 3] > 0.0)  # rows top first; the box's y is GL's, bottom up
    assert covered.size and (covered[:, 1] >= x).all() and (covered[:, 1] < x + w).all()
    assert ((size[1] - 1 - covered[:, 0]) >= y).all() and ((size[1] - 1 - covered[:, 0]) < y + h).all()
    full_scene = r.set_scene

    def whole_window(*args, **kwargs):
        full_scene(*args, **kwargs)
        r._resolve_box = (0, 0, *size)

    r.set_scene = whole_window
    full = r.render(cam, LIGHT)
    r.release()
    for name in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(boxed, name), getattr(full, name))


def test_screen_box_is_the_window_for_a_vertex_behind_the_camera():
    from path_detail.render.renderer import screen_box

    vp = np.eye(4)
    vp[3] = (0.0, 0.0, 1.0, 0.0)  # w = z
    inside = np.array([[0.0, 0.0, 1.0], [0.5, 0.25, 1.0]])
    assert screen_box(inside, vp, (40, 20)) == (19, 9, 12, 5)  # x 20..30, y 10..12.5 px, a pixel wider
    behind = np.vstack([inside, [[0.0, 0.0, -1.0]]])
    assert screen_box(behind, vp, (40, 20)) == (0, 0, 40, 20)


def test_a_protrusions_shadow_on_the_base_beyond_its_cell_is_antialiased(ctx):
    """A region-sampled protruding element shadows the base beyond its cell too: the base that the rest of
    the footprint meets there takes the element's own shadow over the footprint (its share the light meets
    first, in the element's profile plane), not one light ray's verdict for the whole footprint. On the
    letters (48², middle distance) --aa's interior error is then well below 4 spp's (measured 0.0092 against
    0.0138; 0.0171 with the one ray)."""
    mesh = load_mesh(PLANE)
    detail = load_detail(SAMPLES / "letters.paths.json")
    size = (48, 48)
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 40.0, 1.5), 35.0, size)
    point = Renderer(mesh, size, detail, RenderOptions(), ctx=ctx)
    aa = Renderer(mesh, size, detail, RenderOptions(aa=True), ctx=ctx)
    ref = point.render(cam, LIGHT, samples=64).color
    inside = binary_erosion(ref[..., 3] > 0.999, iterations=2)
    assert inside.sum() > 1000
    err_aa = _srgb_rmse(aa.render(cam, LIGHT).color, ref, inside)
    err_4 = _srgb_rmse(point.render(cam, LIGHT, samples=4).color, ref, inside)
    assert err_aa < 0.8 * err_4, (err_aa, err_4)
    point.release()
    aa.release()
