"""The empty pass (``RenderOptions.empty_pass``, ``render/shaders/detail.glsl`` ``detail_empty``): the fragments
whose view ray meets the base through cells without elements, and whose light ray ends the same way, are
shaded by a small program first; the surface program then skips them by the depth test. Every pixel and AOV
stays what the surface program alone gives, bit for bit."""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

from path_detail.render.bench.suite import SAMPLES, load_bench_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import Detail
from path_detail.render.renderer import Renderer, RenderOptions, draw_front_then_back

LIGHT = (60.0, 50.0)
SIZE = (48, 48)
# a view inside the sphere (its scratches at the image's edges), one from outside, the crossing's grooves
# from the side, and the letters (protrusions: a base point's light ray is traced) from above
CASES = [("sphere.obj", (20.0, 55.0, 0.55)), ("sphere.obj", (90.0, 20.0, 1.6)),
         ("crossing.paths.json", (30.0, 25.0, 1.5)), ("letters.paths.json", (30.0, 60.0, 1.2))]
OPTIONS = {"point": {}, "point, no shadows": {"shadows": False}, "--aa": {"aa": True},
           "--aa, no shadows": {"aa": True, "shadows": False}}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


@pytest.mark.parametrize("name,view", CASES)
def test_the_empty_pass_changes_no_pixel(ctx, name, view):
    sc = load_bench_scene(SAMPLES / name)
    detail = sc.detail()
    cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, 35.0, SIZE)
    for label, opts in OPTIONS.items():
        frames = []
        for empty in (False, True):
            r = Renderer(sc.mesh, SIZE, detail, RenderOptions(**opts, empty_pass=empty), ctx=ctx)
            frames.append(r.render(cam, LIGHT))
            assert (r._empty_variant(r._near) is not None) == empty
            r.release()
        for attr in ("color", "hit", "normal", "tnormal"):
            a, b = (getattr(f, attr) for f in frames)
            assert np.array_equal(_bits(a), _bits(b)), f"{name} {view} {label}: {attr} differs"


def _empty_pass_alone(ctx, name, view, opts):
    """The share of covered pixels the empty pass shades, drawn alone."""
    sc = load_bench_scene(SAMPLES / name)
    r = Renderer(sc.mesh, SIZE, sc.detail(), RenderOptions(**opts, empty_pass=True), ctx=ctx)
    cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, 35.0, SIZE)
    covered = r.render(cam, LIGHT).color[..., 3] > 0.5
    r.shaded_fbo.use()
    ctx.enable(moderngl.DEPTH_TEST)
    r.shaded_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    Detail.bind(r._textures)
    draw_front_then_back(ctx, r._empty_variant(r._near)[1])
    raw = r.shaded_fbo.read(attachment=0, components=4, dtype="f4")
    shaded = np.frombuffer(raw, dtype=np.float32).reshape(SIZE[1], SIZE[0], 4)[::-1, :, 3] > 0.5
    r.release()
    return float((shaded & covered).sum() / covered.sum()), bool((shaded & ~covered).any())


def test_the_empty_pass_shades_the_plain_base_and_leaves_the_features():
    """It does take pixels (the sphere's plain surface), and leaves those whose rays meet elements: a
    pass that shaded nothing, or everything, would keep the pixels too."""
    from path_detail.render.context import get_context

    ctx = get_context()
    outside, _ = _empty_pass_alone(ctx, "sphere.obj", (90.0, 20.0, 1.6), {})
    grooves, stray = _empty_pass_alone(ctx, "bricks.paths.json", (20.0, 55.0, 0.55), {"aa": True})
    assert 0.5 < outside < 1.0  # most of the sphere, not its scratches
    assert 0.1 < grooves < 0.7  # the bricks' faces away from the mortar
    assert not stray


def test_the_empty_pass_follows_the_grid_and_the_variant(ctx):
    """None: drawn where enough of the grid is empty (the bricks' 40% are too few for point sampling but not
    for --aa) on a GL that masks branches (llvmpipe, where these tests run); never for bench --profile's
    stage variants, nor without detail."""
    from path_detail.render.context import masks_branches

    assert masks_branches(ctx)
    bricks = load_bench_scene(SAMPLES / "bricks.paths.json")
    sphere = load_bench_scene(SAMPLES / "sphere.obj")
    cases = [(bricks, {}, False), (bricks, {"aa": True}, True), (sphere, {}, True),
             (sphere, {"profile_stage": 4}, False), (sphere, {"empty_pass": False}, False)]
    for sc, opts, expected in cases:
        r = Renderer(sc.mesh, SIZE, sc.detail(), RenderOptions(**opts), ctx=ctx)
        assert (r._empty_variant(True) is not None) == expected, (sc.name, opts)
        r.release()
    # before the far-view pyramid's variant too (shading only where the pyramid's weight is 0)
    r = Renderer(sphere.mesh, SIZE, sphere.detail(), RenderOptions(aa=True, empty_pass=True), ctx=ctx)
    assert r.defines.get("VARIANT_FAR") and r._empty_defines(False)["VARIANT_FAR"] == 1
    assert r._empty_defines(True).get("VARIANT_FAR", 0) == 0
    r.release()
    r = Renderer(sphere.mesh, SIZE, None, RenderOptions(empty_pass=True), ctx=ctx)
    assert r._empty_variant(False) is None
    r.release()
