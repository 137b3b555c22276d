"""The detail shader against the CPU reference solid (``encode.solid``), per pixel, on a catalogue of
scenes from docs/geometry.md, at views from straight down to grazing; plus variant equivalence,
shadows and numerical robustness."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import binary_dilation

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid
from path_detail.render.camera import direction, orbit_camera
from path_detail.render.detail import as_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.reference.image import reference, shadowed
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import line_path, scene_doc

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
W, D = 0.02, 0.015
H_TOL = 1e-4  # texture units: hit heights agree this closely...
H_AGREE = 0.995  # ...on at least this fraction of the feature pixels (and of all pixels)
ID_AGREE = 0.995  # feature ids, likewise
SIZE = 64  # pixels a side
MIN_FEATURE_PX = 200  # every case x view shows the feature on at least this many pixels

PROFILES = {
    "v": {"points": [[-W, 0.0], [0.0, -D], [W, 0.0]]},
    "deep": {"points": [[-W, 0.0], [0.0, -3 * D], [W, 0.0]]},
    "letter": {"points": [[-0.012, 0.0], [-0.012, 0.01], [0.012, 0.01], [0.012, 0.0]]},
    "lips": {"points": [[-0.03, 0.0], [-0.02, 0.004], [-0.01, 0.0], [0.0, -0.012], [0.01, 0.0],
                        [0.02, 0.004], [0.03, 0.0]]},
    "overhang": {"points": [[-0.01, 0.0], [-0.022, -0.012], [0.022, -0.012], [0.01, 0.0]]},
    "onesided": {"points": [[0.0, 0.0], [0.0, -0.014], [0.024, 0.0]]},
}


def quad_path(start, ctrl, to, **kw):
    return {"start": list(start), "segments": [{"kind": "quad", "ctrl": list(ctrl), "to": list(to)}],
            "profile": kw.pop("profile", "v"), **kw}


CATALOGUE = {
    "isolated": ([line_path((0.2, 0.5), (0.8, 0.5), caps="none")], (0.5, 0.5)),
    "curved": ([quad_path((0.3, 0.4), (0.5, 0.75), (0.7, 0.4), caps="none")], (0.5, 0.55)),
    "parallel": ([line_path((0.2, 0.5), (0.8, 0.5), caps="none"),
                  line_path((0.2, 0.545), (0.8, 0.545), caps="none")], (0.5, 0.52)),
    "x_crossing": ([line_path((0.3, 0.3), (0.7, 0.7), caps="none"),
                    line_path((0.3, 0.7), (0.7, 0.3), caps="none")], (0.5, 0.5)),
    "t_junction": ([line_path((0.2, 0.5), (0.8, 0.5), caps="none"),
                    line_path((0.5, 0.8), (0.5, 0.5), profile="deep", caps="none")], (0.5, 0.55)),
    "isolated_ends": ([line_path((0.4, 0.5), (0.6, 0.5))], (0.5, 0.5)),
    "l_corner": ([line_path((0.3, 0.4), (0.55, 0.4), (0.55, 0.7), caps="none")], (0.52, 0.45)),
    "acute_corner": ([line_path((0.3, 0.4), (0.6, 0.4), (0.4, 0.55), caps="none")], (0.5, 0.45)),
    "letters": ([line_path((0.4, 0.4), (0.4, 0.6), (0.55, 0.6), profile="letter")], (0.43, 0.57)),
    "groove_through_letter": ([line_path((0.5, 0.35), (0.5, 0.65), profile="letter", caps="none"),
                               line_path((0.35, 0.5), (0.65, 0.5), caps="none")], (0.5, 0.5)),
    "lips": ([line_path((0.3, 0.5), (0.7, 0.5), profile="lips")], (0.55, 0.5)),
    "overhang": ([line_path((0.2, 0.5), (0.8, 0.5), profile="overhang", caps="none")], (0.5, 0.5)),
    # (the focus is off the corner's bisector: straight down, pixel centres exactly on it would tie the
    # two elements' coinciding facets, where either id is right)
    "one_sided": ([line_path((0.35, 0.35), (0.65, 0.35), (0.65, 0.65), profile="onesided", caps="none")],
                  (0.6, 0.41)),
    "crack": ([line_path((0.3, 0.45), (0.5, 0.55), (0.7, 0.48), caps="start",
                         perturbation={"kind": "taper", "start": 1.0, "end": 0.0})], (0.5, 0.5)),
    "sine_curve": ([quad_path((0.3, 0.5), (0.5, 0.7), (0.7, 0.5), caps="none",
                              perturbation={"kind": "sine", "amplitude": 0.3, "period": 0.15})], (0.5, 0.57)),
}

VIEWS = {"down": (10.0, 90.0, 1.5), "oblique": (25.0, 40.0, 1.5), "low": (200.0, 12.0, 1.5),
         "grazing": (70.0, 1.0, 1.5)}
# field of view (degrees): the grazing view zooms in, or the feature would cover a few dozen pixels
FOV = {"down": 35.0, "oblique": 35.0, "low": 35.0, "grazing": 6.0}


@pytest.fixture(scope="module")
def plane():
    return load_mesh(SAMPLES / "plane.obj")


def _encode(paths):
    scene = parse_scene(scene_doc(paths, profiles=PROFILES)).scene
    res = encode_scene(scene)
    return res, as_detail(res.encoded, "test")


def _camera(plane, focus, view, size=SIZE, fov=35.0):
    centre = np.array([2 * focus[0] - 1, 0.0, 1 - 2 * focus[1]])
    return orbit_camera(centre, 0.25, view, fov, (size, size))


def _render(ctx, plane, detail, cam, light=(60.0, 50.0), **options):
    r = Renderer(plane, (cam.width, cam.height), detail, RenderOptions(**options), ctx=ctx)
    frame = r.render(cam, light)
    defines = r.defines
    r.release()
    return frame, defines


def _compare(ctx, plane, frame, ref, cam, label):
    """Agreement of the shader's frame with the reference: over every pixel the bare mesh covers (none
    may be dropped) and over the feature pixels (the reference's or the shader's feature id >= 0, grown
    by one pixel), of which there must be at least MIN_FEATURE_PX."""
    bare, _ = _render(ctx, plane, None, cam, shadows=False)
    mesh = bare.hit[..., 3] > 0
    drawn = frame.hit[..., 3] > 0
    assert (drawn == mesh).all(), f"{label}: {int((mesh & ~drawn).sum())} pixel(s) of the mesh dropped, " \
                                  f"{int((drawn & ~mesh).sum())} drawn off it"
    covered = mesh & ref.hit  # (the reference's plane also goes on past the far clipping plane)
    assert covered.sum() > 0.5 * covered.size
    ids = frame.hit[..., 2].astype(np.int64)
    feature = binary_dilation((ref.feature >= 0) | (ids >= 0), np.ones((3, 3), dtype=bool)) & covered
    assert feature.sum() >= MIN_FEATURE_PX, f"{label}: the feature shows on {int(feature.sum())} pixels"
    dh = np.abs(frame.hit[..., 0] - ref.h)
    agree = {}
    for name, m in (("all", covered), ("feature", feature)):
        agree[name] = ((dh[m] < H_TOL).mean(), (ids[m] == ref.feature[m]).mean())
    return covered, feature, agree, dh


def _assert_edge_only(h_shader, h_ref, bad, label):
    from scipy.ndimage import maximum_filter, minimum_filter

    lo = minimum_filter(h_ref, size=3, mode="nearest")
    hi = maximum_filter(h_ref, size=3, mode="nearest")
    off = bad & ((h_shader < lo - 2 * H_TOL) | (h_shader > hi + 2 * H_TOL))
    assert not off.any(), f"{label}: {int(off.sum())} pixel(s) off the reference away from its edges"


@pytest.mark.parametrize("view", list(VIEWS))
@pytest.mark.parametrize("name", list(CATALOGUE))
def test_shader_matches_reference(ctx, plane, name, view):
    paths, focus = CATALOGUE[name]
    res, detail = _encode(paths)
    cam = _camera(plane, focus, VIEWS[view], fov=FOV[view])
    frame, _ = _render(ctx, plane, detail, cam, shadows=False)
    for arr in (frame.color, frame.hit, frame.normal, frame.tnormal):
        assert np.isfinite(arr).all()
    ref = reference(Solid(res.elements), cam)
    label = f"{name}/{view}"
    covered, feature, agree, dh = _compare(ctx, plane, frame, ref, cam, label)
    for where, (h_ok, id_ok) in agree.items():
        worst = dh[feature if where == "feature" else covered].max()
        assert h_ok >= H_AGREE, f"{label}: heights agree on {h_ok:.4f} of the {where} pixels, worst {worst:.2e}"
        assert id_ok >= ID_AGREE, f"{label}: feature ids agree on {id_ok:.4f} of the {where} pixels"
    # elsewhere (the few pixels left), the shader sits on an edge the reference also has within a pixel:
    # its height is one of the reference's 3x3 neighbourhood (an edge moved by under a pixel, not a wrong
    # surface)
    _assert_edge_only(frame.hit[..., 0], ref.h, covered & (dh >= H_TOL), label)


def test_isolated_groove_straight_down_is_the_profile(ctx, plane):
    res, detail = _encode(CATALOGUE["isolated"][0])
    cam = _camera(plane, (0.5, 0.5), (0.0, 90.0, 1.2), size=64)
    frame, _ = _render(ctx, plane, detail, cam, shadows=False)
    ref = reference(Solid(res.elements), cam)
    # across the groove, the hit height is the V profile of the lateral offset
    v = ref.uv[..., 1]
    expected = np.where(np.abs(v - 0.5) < W, -D * (1 - np.abs(v - 0.5) / W), 0.0)
    m = ref.hit
    np.testing.assert_allclose(frame.hit[..., 0][m], expected[m], atol=2e-6)
    assert set(np.unique(frame.hit[..., 2][m])) == {-1.0, 0.0}


@pytest.mark.parametrize("name", ["isolated", "t_junction", "letters", "sine_curve"])
def test_specialized_and_generic_give_the_same_pixels(ctx, plane, name):
    paths, focus = CATALOGUE[name]
    _, detail = _encode(paths)
    cam = _camera(plane, focus, VIEWS["oblique"], size=40)
    a, da = _render(ctx, plane, detail, cam)
    b, db = _render(ctx, plane, detail, cam, generic=True)
    assert da != db
    np.testing.assert_allclose(a.color, b.color, atol=1e-5)
    np.testing.assert_array_equal(a.hit[..., 2], b.hit[..., 2])
    np.testing.assert_allclose(a.hit[..., 0], b.hit[..., 0], atol=1e-6)


def test_variant_defines_follow_the_scene(ctx, plane):
    _, detail = _encode(CATALOGUE["isolated"][0])
    _, defines = _render(ctx, plane, detail, _camera(plane, (0.5, 0.5), VIEWS["down"], 8), shadows=False)
    assert defines["HAS_DETAIL"] == 1
    assert defines["HAS_QUADRATIC"] == 0 and defines["HAS_CSG"] == 0
    assert defines["HAS_PROTRUSION"] == 0 and defines["HAS_PERTURBATION"] == 0
    assert defines["VARIANT_SHADOWS"] == 0 and defines["CONFIG_MAX_HITS"] == 4
    _, detail = _encode(CATALOGUE["sine_curve"][0] + CATALOGUE["letters"][0])
    _, defines = _render(ctx, plane, detail, _camera(plane, (0.5, 0.5), VIEWS["down"], 8))
    assert defines["HAS_QUADRATIC"] == 1 and defines["HAS_PERTURBATION"] == 1
    assert defines["HAS_PROTRUSION"] == 1 and defines["HAS_CSG"] == 1


def _shadow_masks(ctx, plane, res, detail, cam, light):
    lit, _ = _render(ctx, plane, detail, cam, light, shadows=False)
    sh, _ = _render(ctx, plane, detail, cam, light, shadows=True)
    ref = reference(Solid(res.elements), cam)
    l_world = direction(*light)
    l_tex = np.array([l_world[0], -l_world[2], l_world[1]]) / 2.0
    l_tex /= np.linalg.norm(l_tex)
    m = ref.hit & (lit.hit[..., 3] > 0)
    ref_shadow = np.zeros(m.shape, dtype=bool)
    ref_shadow[m] = shadowed(Solid(res.elements), ref.uv[m], ref.h[m], l_tex)
    diff = lit.color[..., :3].sum(-1) - sh.color[..., :3].sum(-1)
    facing = (lit.normal[..., :3] @ l_world) > 1e-3  # facets turned away get no direct light anyway
    return m & facing, diff > 1e-4, ref_shadow, diff


@pytest.mark.parametrize("name,light", [("isolated", (0.0, 35.0)), ("x_crossing", (120.0, 25.0)),
                                        ("letters", (250.0, 30.0)), ("t_junction", (30.0, 20.0)),
                                        ("sine_curve", (120.0, 25.0))])
def test_shadows_match_the_reference(ctx, plane, name, light):
    paths, focus = CATALOGUE[name]
    res, detail = _encode(paths)
    cam = _camera(plane, focus, VIEWS["oblique"], size=40)
    m, shader_shadow, ref_shadow, diff = _shadow_masks(ctx, plane, res, detail, cam, light)
    assert ref_shadow[m].any(), "the light casts no shadow in this view"
    agree = (shader_shadow[m] == ref_shadow[m]).mean()
    assert agree >= 0.99, f"{name}: shadows agree on {agree:.4f}"
    assert (diff >= -1e-6).all()  # a shadow never brightens


def test_shadows_leave_the_open_base_lit(ctx, plane):
    _, detail = _encode([line_path((0.2, 0.5), (0.8, 0.5), profile="deep", caps="none")])
    cam = _camera(plane, (0.5, 0.5), (0.0, 90.0, 1.2), size=48)
    lit, _ = _render(ctx, plane, detail, cam, (0.0, 35.0), shadows=False)
    sh, _ = _render(ctx, plane, detail, cam, (0.0, 35.0), shadows=True)
    base = lit.hit[..., 2] == -1
    np.testing.assert_allclose(sh.color[base], lit.color[base], atol=1e-6)
    darker = (sh.color[..., :3].sum(-1) < lit.color[..., :3].sum(-1) - 1e-3) & ~base
    assert 0 < darker.sum() < (~base).sum()  # part of the groove is shadowed, not all of it


def test_materials_and_blinn_phong_per_feature(ctx, plane):
    """Colours are Blinn-Phong of each hit's own material and facet normal (AOVs), light and view."""
    mats = {"red": {"diffuse": [0.8, 0.1, 0.05], "specular": [0.3, 0.3, 0.3], "shininess": 40}}
    paths = [line_path((0.2, 0.5), (0.8, 0.5), caps="none", material="red")]
    base = {"diffuse": [0.2, 0.5, 0.3], "specular": [0.05, 0.05, 0.05], "shininess": 12}
    scene = parse_scene(scene_doc(paths, profiles=PROFILES, materials=mats, base_material=base)).scene
    res = encode_scene(scene)
    detail = as_detail(res.encoded, "test")
    cam = _camera(plane, (0.5, 0.5), (15.0, 60.0, 1.2), size=40)
    light = (40.0, 55.0)
    options = RenderOptions(shadows=False)
    r = Renderer(plane, (40, 40), detail, options, ctx=ctx)
    frame = r.render(cam, light)
    r.release()
    l = direction(*light)
    ids = frame.hit[..., 2]
    assert (ids == 0).any() and (ids == -1).any()
    for py in range(40):
        for px in range(40):
            if frame.hit[py, px, 3] <= 0:
                continue
            m = mats["red"] if ids[py, px] == 0 else base
            n = frame.normal[py, px, :3].astype(np.float64)
            _, d = cam.ray(px + 0.5, py + 0.5)
            v = -d
            h = (l + v) / np.linalg.norm(l + v)
            ndl = max(n @ l, 0.0)
            spec = max(n @ h, 0.0) ** m["shininess"] if ndl > 0 else 0.0
            want = (np.array(options.ambient) * m["diffuse"]
                    + np.array(m["diffuse"]) * ndl + np.array(m["specular"]) * spec)
            np.testing.assert_allclose(frame.color[py, px, :3], want, atol=3e-3)
