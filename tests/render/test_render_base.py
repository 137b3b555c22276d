"""The base-surface path: a plane rendered by the shader equals analytic Blinn-Phong."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from path_detail.render.camera import direction, orbit_camera, parse_view
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _analytic_plane(cam, light, mat, options, w, h):
    """Blinn-Phong of the plane y = 0 (normal +Y) per pixel centre; NaN where the ray misses it."""
    out = np.full((h, w, 3), np.nan)
    dist = np.full((h, w), np.nan)
    l = direction(*light)
    n = np.array([0.0, 1.0, 0.0])
    for py in range(h):
        for px in range(w):
            o, d = cam.ray(px + 0.5, py + 0.5)
            if d[1] >= 0:
                continue
            t = -o[1] / d[1]
            p = o + t * d
            if abs(p[0]) > 1 or abs(p[2]) > 1:
                continue
            v = -d
            hv = (l + v) / np.linalg.norm(l + v)
            ndl = max(n @ l, 0.0)
            spec = max(n @ hv, 0.0) ** mat.shininess if ndl > 0 else 0.0
            out[py, px] = (np.array(options.ambient) * mat.diffuse
                           + np.array(options.light_color) * (np.array(mat.diffuse) * ndl
                                                              + np.array(mat.specular) * spec))
            dist[py, px] = t
    return out, dist


def test_plane_matches_analytic_blinn_phong(ctx):
    mesh = load_mesh(SAMPLES / "plane.obj")
    w, h = 48, 40
    cam = orbit_camera(mesh.centre, mesh.radius, parse_view("25,40,2.2"), 35.0, (w, h))
    light = (70.0, 35.0)
    options = RenderOptions()
    r = Renderer(mesh, (w, h), None, options, ctx=ctx)
    frame = r.render(cam, light)
    expected, dist = _analytic_plane(cam, light, mesh.material, options, w, h)
    covered = frame.color[..., 3] > 0
    inside = np.isfinite(expected[..., 0])
    # edges of the plane may differ by the rasterizer's coverage rule; compare the interior
    interior = inside & covered
    assert interior.sum() > 0.3 * w * h
    np.testing.assert_allclose(frame.color[interior, :3], expected[interior], atol=2e-3)
    np.testing.assert_allclose(frame.hit[interior, 1], dist[interior], rtol=1e-4)
    assert (covered != inside).sum() <= 0.02 * w * h
    assert np.isfinite(frame.color).all() and np.isfinite(frame.hit).all()
    np.testing.assert_array_equal(frame.hit[interior, 2], -1.0)
    np.testing.assert_array_equal(frame.hit[~covered, 2], -2.0)
    np.testing.assert_allclose(frame.normal[interior, :3], [[0, 1, 0]] * interior.sum(), atol=1e-6)
    r.release()


def test_every_sample_renders_without_nan(ctx):
    for name in ("plane", "cylinder", "sphere", "blob_nouv"):
        mesh = load_mesh(SAMPLES / f"{name}.obj")
        cam = orbit_camera(mesh.centre, mesh.radius, (40.0, 20.0, 2.5), 35.0, (32, 32))
        r = Renderer(mesh, (32, 32), None, RenderOptions(), ctx=ctx)
        frame = r.render(cam, (60.0, 50.0))
        for arr in (frame.color, frame.hit, frame.normal, frame.tnormal):
            assert np.isfinite(arr).all()
        assert (frame.color[..., 3] > 0).sum() > 100, name
        timing = r.time(cam, (60.0, 50.0), frames=3, warmup=1)
        assert timing.frames == 3 and timing.ms_per_frame > 0
        r.release()


def test_straight_down_view_is_defined(ctx):
    mesh = load_mesh(SAMPLES / "plane.obj")
    cam = orbit_camera(mesh.centre, mesh.radius, (0.0, 90.0, 2.0), 35.0, (32, 32))
    frame = Renderer(mesh, (32, 32), None, RenderOptions(), ctx=ctx).render(cam, (0.0, 90.0))
    assert np.isfinite(frame.color).all()
    assert (frame.color[..., 3] > 0).all()
