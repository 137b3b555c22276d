"""Numerical robustness of the detail shader: grid-aligned and vertical rays, elements on cell borders,
degenerate quadratics, extreme profiles, duplicates, long lists, large grids, tiny view changes; --aa on
the same cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_render_detail import H_AGREE, ID_AGREE, PROFILES, SAMPLES, _assert_edge_only, _camera, _compare, quad_path

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid
from path_detail.render.detail import as_detail
from path_detail.render.image import linear_to_srgb
from path_detail.render.mesh import load_mesh
from path_detail.render.reference.image import reference
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import line_path, scene_doc

EXTRA = {
    **PROFILES,
    "thin": {"points": [[-0.001, 0.0], [0.0, -0.004], [0.001, 0.0]]},
    "deep_narrow": {"points": [[-0.01, 0.0], [0.0, -0.3], [0.01, 0.0]]},
    "box": {"points": [[-0.01, 0.0], [-0.01, -0.01], [0.01, -0.01], [0.01, 0.0]]},
}


@pytest.fixture(scope="module")
def plane():
    return load_mesh(SAMPLES / "plane.obj")


def _detail(paths, grid=None):
    scene = parse_scene(scene_doc(paths, profiles=EXTRA)).scene
    res = encode_scene(scene, grid=grid)
    return res, as_detail(res.encoded, "test")


def _frame(ctx, plane, detail, cam, **kw):
    r = Renderer(plane, (cam.width, cam.height), detail, RenderOptions(**kw), ctx=ctx)
    f = r.render(cam, (60.0, 50.0))
    r.release()
    for a in (f.color, f.hit, f.normal, f.tnormal):
        assert np.isfinite(a).all()
    return f


def _agree(ctx, plane, res, detail, cam, label, shadows=False):
    """Heights and ids against the reference over all pixels and over the feature's (as
    test_render_detail holds the catalogue), no mesh pixel dropped, edges only elsewhere."""
    f = _frame(ctx, plane, detail, cam, shadows=shadows)
    ref = reference(Solid(res.elements), cam)
    covered, feature, agree, dh = _compare(ctx, plane, f, ref, cam, label)
    for where, (h_ok, id_ok) in agree.items():
        m = feature if where == "feature" else covered
        assert h_ok >= H_AGREE, f"{label}: heights agree on {h_ok:.4f} of the {where} pixels, worst {dh[m].max():.2e}"
        assert id_ok >= ID_AGREE, f"{label}: feature ids agree on {id_ok:.4f} of the {where} pixels"
    _assert_edge_only(f.hit[..., 0], ref.h, covered & (dh >= 1e-4), label)
    return f, ref


CASES = {
    # the groove's centre line and sides on cell borders of a 20 x 20 grid, a diagonal through a corner
    "on_cell_borders": ([line_path((0.2, 0.5), (0.8, 0.5), caps="none"),
                         line_path((0.35, 0.35), (0.65, 0.65), profile="box", caps="none")], 20),
    # collinear control point beyond the end: the curve folds back on itself
    "folded_quadratic": ([quad_path((0.35, 0.5), (0.75, 0.5), (0.6, 0.5), caps="none")], None),
    # control point on the start: zero derivative at t = 0
    "cusp_quadratic": ([quad_path((0.35, 0.45), (0.35, 0.45), (0.65, 0.55), caps="none")], None),
    # nearly straight quadratic
    "nearly_straight": ([quad_path((0.3, 0.5), (0.5, 0.5 + 1e-7), (0.7, 0.5), caps="none")], None),
    "thin_profile": ([line_path((0.3, 0.5), (0.7, 0.5), profile="thin", caps="none")], None),
    "deep_profile": ([line_path((0.3, 0.5), (0.7, 0.5), profile="deep_narrow", caps="none")], None),
    "vertical_facets": ([line_path((0.3, 0.5), (0.7, 0.5), profile="box")], None),
    "duplicates": ([line_path((0.3, 0.5), (0.7, 0.5), caps="none")] * 2, None),
    "long_lists": ([line_path((0.3, 0.47 + 0.005 * k), (0.7, 0.47 + 0.005 * k), profile="thin", caps="none")
                    for k in range(12)], 8),
    "grid_512": ([line_path((0.3, 0.5), (0.7, 0.5)), line_path((0.5, 0.3), (0.5, 0.7), caps="none")], 512),
}


# field of view (degrees) for the cases whose feature is narrow
FOV = {"thin_profile": 8.0, "long_lists": 20.0, "deep_profile": 20.0}
# where to look, for the cases whose feature is not at the centre: the folded quadratic keeps only the
# part past its end's normal line (u in [0.6, 0.64]), as docs/geometry.md's end clip says; the crossing's
# centre off the pixel grid's diagonals (straight down, pixel centres on them would tie the two grooves'
# coinciding walls, where either id is right)
FOCUS = {"folded_quadratic": (0.62, 0.5), "grid_512": (0.503, 0.5)}


@pytest.mark.parametrize("view", [(0.0, 35.0, 1.5), (90.0, 20.0, 1.5), (0.0, 90.0, 1.5)])
@pytest.mark.parametrize("name", list(CASES))
def test_robust_against_reference(ctx, plane, name, view):
    paths, grid = CASES[name]
    res, detail = _detail(paths, grid)
    # odd size: the centre column's rays run exactly along v (azimuth 0) / u (azimuth 90); straight
    # down the centre pixel's ray is vertical. Thin features are looked at more closely (a narrower
    # field of view), so that every case shows on a few hundred pixels
    cam = _camera(plane, FOCUS.get(name, (0.5, 0.5)), view, size=63, fov=FOV.get(name, 35.0))
    _agree(ctx, plane, res, detail, cam, f"{name}/{view}")


def test_long_list_is_listed(ctx, plane):
    res, _ = _detail(CASES["long_lists"][0], 8)
    assert int(res.encoded.meta["max_list"]) >= 12


def test_tiny_view_change_changes_few_pixels(ctx, plane):
    paths = [line_path((0.3, 0.4), (0.6, 0.4), (0.6, 0.7)), line_path((0.3, 0.7), (0.7, 0.3), caps="none")]
    _, detail = _detail(paths)
    a = _frame(ctx, plane, detail, _camera(plane, (0.5, 0.5), (25.0, 40.0, 1.5), size=64))
    b = _frame(ctx, plane, detail, _camera(plane, (0.5, 0.5), (25.0001, 40.0001, 1.5), size=64))
    changed = (np.abs(a.color - b.color).max(-1) > 0.02).sum()
    assert changed <= 6, changed
    assert (a.hit[..., 2] != b.hit[..., 2]).sum() <= 6


def test_empty_scene_is_the_base_surface(ctx, plane):
    res, detail = _detail([])
    cam = _camera(plane, (0.5, 0.5), (25.0, 40.0, 1.5), size=32)
    f = _frame(ctx, plane, detail, cam)
    # the scene's base material (paths.json base_material, default grey) replaces the mesh's
    bare = dataclasses.replace(plane, material=detail.base_material)
    base = _frame(ctx, bare, None, cam)
    np.testing.assert_allclose(f.color, base.color, atol=1e-5)
    assert (f.hit[..., 2][f.hit[..., 3] > 0] == -1).all()


@pytest.mark.parametrize("name", list(CASES))
def test_aa_on_the_hard_cases_is_finite_and_no_worse_than_point_sampling(ctx, plane, name):
    # --aa's region sampling takes an element as straight across the footprint and its supersampling
    # evaluates the cells along the centre ray only: on the degenerate cases it stays finite, within the
    # colour range, and (sRGB RMSE against 32 samples per pixel) at most 1.15x point sampling's error in
    # every view and below it in most (a quadratic folded back on itself was region-sampled past its span,
    # 4x point sampling's error from above, until the span test of end_within_reach)
    paths, grid = CASES[name]
    _, detail = _detail(paths, grid)
    ratios = []
    for view in [(0.0, 35.0, 1.5), (90.0, 20.0, 1.5), (0.0, 90.0, 1.5)]:
        cam = _camera(plane, FOCUS.get(name, (0.5, 0.5)), view, size=40, fov=FOV.get(name, 35.0))
        frames = {}
        for key, aa, spp in (("point", False, 1), ("aa", True, 1), ("ref", False, 32)):
            r = Renderer(plane, (cam.width, cam.height), detail, RenderOptions(aa=aa), ctx=ctx)
            frames[key] = r.render(cam, (60.0, 50.0), samples=spp)
            r.release()
        f = frames["aa"]
        for a in (f.color, f.hit, f.normal, f.tnormal):
            assert np.isfinite(a).all()
        assert (f.color >= 0.0).all() and (f.color[..., 3] <= 1.0 + 1e-6).all()
        ref = linear_to_srgb(frames["ref"].color[..., :3])
        err = {k: float(np.sqrt(((linear_to_srgb(frames[k].color[..., :3]) - ref) ** 2).mean()))
               for k in ("point", "aa")}
        ratios.append(err["aa"] / max(err["point"], 1e-6))
        assert err["aa"] <= 1.15 * err["point"] + 1e-4, (name, view, err)
    assert sorted(ratios)[1] < 1.0, (name, ratios)
