"""Comparisons, turntables and the geometry baseline on tiny scenes (a few frames at 32²–64²)."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.compare import (
    InputError,
    MethodSet,
    MethodSpec,
    compare,
    comparison_report,
    composite_size,
    flip_error,
    parse_method,
    parse_methods,
    write_comparison,
)
from path_detail.render.detail import as_detail
from path_detail.render.image import read_image
from path_detail.render.mesh import load_mesh
from path_detail.render.turntable import count_frames, output_kind, turntable

from helpers import SAMPLES, line_path, scene_doc


@pytest.fixture(scope="module")
def methods(ctx):
    doc = scene_doc([line_path((0.0, 0.3), (1.0, 0.7)), line_path((0.2, 0.0), (0.6, 1.0))])
    scene = parse_scene(doc).scene
    mesh = load_mesh(SAMPLES / "plane.obj")
    ms = MethodSet(mesh, scene, as_detail(encode_scene(scene).encoded, "x"), (48, 48), map_cache=False)
    yield ms
    ms.release()


def test_parse_method():
    assert parse_method("path") == MethodSpec("path")
    assert parse_method("ss16") == MethodSpec("path", samples=16)
    assert parse_method("aa") == MethodSpec("path", aa=True)
    assert parse_method("relief") == MethodSpec("relief", resolution=512)
    assert parse_method("relief1024-fsaa") == MethodSpec("relief", resolution=1024, fsaa=True)
    assert parse_method("geometry") == MethodSpec("geometry", resolution=256)
    assert [s.kind for s in parse_methods("relief, geometry64")] == ["relief", "geometry"]
    assert parse_method("relief64-fsaa").name == "relief 64² 4x FSAA"
    for bad in ("reliefx", "ss0", "geometry1", "phong"):
        with pytest.raises(InputError):
            parse_method(bad)


def test_comparison_image_has_the_layout_size(methods, tmp_path):
    cam = orbit_camera(methods.mesh.centre, methods.mesh.radius, (30.0, 40.0, 1.5), 35.0, methods.size)
    comp = compare(methods, ["path", "ss4", "relief64", "relief64-fsaa", "aa"], cam, (60.0, 50.0),
                   reference_samples=4, frames=1, warmup=0)
    names = [r.name for r in comp.results]
    assert names == ["path (1 spp)", "path 4 spp", "relief 64²", "relief 64² 4x FSAA", "path --aa"]
    assert not comp.skipped
    for r in comp.results:
        assert r.ms is not None and r.ms > 0
        assert 0.0 <= r.flip < 1.0
        assert r.texture_bytes > 0
    assert comp.results[2].texture_bytes > comp.results[0].texture_bytes
    out = tmp_path / "cmp.png"
    w, h = write_comparison(out, comp)
    assert (w, h) == composite_size(1 + len(comp.results), 48, 48)
    img, _ = read_image(out)
    assert img.shape == (h, w, 3)
    rep = comparison_report(comp)
    assert rep["methods"][0]["flip"] == comp.results[0].flip


@pytest.mark.parametrize("name", ["spin.mp4", "spin.gif", "frames/"])
def test_turntable_writes_the_frames(methods, tmp_path, name):
    out = str(tmp_path / name)
    info = turntable(methods, out, frames=3, elevation=35.0, show_progress=False)
    assert info.frames == 3 and info.size == (48, 48)
    assert count_frames(out) == 3
    assert info.ms["path (1 spp)"] > 0
    if output_kind(out) == "frames":
        img, _ = read_image(tmp_path / "frames" / "frame_0002.png")
        assert img.shape == (48, 48, 3)


def test_turntable_with_compare_is_side_by_side(methods, tmp_path):
    out = tmp_path / "cmp.gif"
    info = turntable(methods, out, frames=2, compare=["relief64"], show_progress=False)
    assert info.size[0] == 2 * 48 and info.size[1] > 48  # a label strip above the panels
    assert info.methods == ["path (1 spp)", "relief 64²"]
    assert count_frames(out) == 2


def test_turntable_rejects_unknown_outputs(methods, tmp_path):
    from path_detail.render.turntable import InputError as TurntableError

    with pytest.raises(TurntableError):
        output_kind(tmp_path / "spin.avi")
    with pytest.raises(TurntableError):
        turntable(methods, tmp_path / "x.gif", frames=0, show_progress=False)


def test_geometry_baseline_builds_the_displaced_mesh(methods):
    from path_detail.render.baselines.geometry import displaced_mesh

    maps = methods.maps(64)
    g = displaced_mesh(methods.mesh, maps, 32)
    assert len(g.faces) >= 2 * 32 * 32 and g.normals.shape == g.points.shape and g.uvs.shape == (len(g.points), 2)
    assert g.points[:, 1].min() < -1e-3  # displaced below the plane (y up) where the grooves are
    uv_edges = np.linalg.norm(g.uvs[g.faces] - np.roll(g.uvs[g.faces], 1, axis=1), axis=2)
    assert uv_edges.max() <= 1.0001 / 32


def test_geometry_baseline_shares_the_renderers_shading(methods):
    """Drawn in this process with the path renderer's lights: the flat base matches the reference to float
    rounding, shadows bring it closer, and at a close view its FLIP falls as its resolution rises. Any
    failure here fails the test (nothing is skipped: the baseline needs no VTK)."""
    from path_detail.render.baselines.geometry import render_geometry
    from path_detail.render.renderer import RenderOptions

    cam = orbit_camera(methods.mesh.centre, methods.mesh.radius, (20.0, 55.0, 0.6), 35.0, methods.size)
    light = (60.0, 25.0)  # low: the grooves' walls cast shadows
    ref = methods.reference(cam, light, samples=4).color
    flips = {}
    for density in (32, 128):
        g = render_geometry(methods.mesh, methods.maps(density), cam, light, density, frames=1, warmup=0)
        assert g.color.shape == (48, 48, 3) and np.isfinite(g.color).all()
        assert g.triangles >= 2 * density**2 and g.nbytes > 0 and g.ms > 0 and g.renderer
        flips[density] = flip_error(ref, g.color)[0]
        assert np.median(np.abs(g.color - ref).max(-1)) < 1e-4  # the base surface: the same shading
    assert flips[128] < 0.6 * flips[32], flips
    flat = render_geometry(methods.mesh, methods.maps(128), cam, light, 128, frames=1, warmup=0,
                           options=RenderOptions(shadows=False))
    assert flip_error(ref, flat.color)[0] > flips[128] + 0.002  # the shadow map darkens what the reference does


def test_geometry_baseline_shades_a_curved_base_smooth(methods):
    """On the cylinder (48 flat sides) the base between the grooves shades as the path renderer's smooth
    base does, not as the base mesh's flat facets."""
    from path_detail.render.baselines.geometry import render_geometry

    mesh = load_mesh(SAMPLES / "cylinder.obj")
    ms = MethodSet(mesh, methods.scene, methods.detail, (48, 48), map_cache=False)
    try:
        cam = orbit_camera(mesh.centre, mesh.radius, (10.0, 10.0, 0.8), 35.0, (48, 48))  # fills the frame
        ref = ms.reference(cam, (60.0, 50.0), samples=1).color
        g = render_geometry(mesh, ms.maps(64), cam, (60.0, 50.0), 64, frames=1, warmup=0)
        diff = np.abs(g.color - ref).max(-1)
        assert np.median(diff) < 1e-4  # flat facets: 0.011
        assert (diff > 0.01).mean() < 0.05  # the grooves' pixels only (flat facets: half the image)
    finally:
        ms.release()


def test_compare_runs_the_geometry_baseline(methods):
    cam = orbit_camera(methods.mesh.centre, methods.mesh.radius, (30.0, 40.0, 1.5), 35.0, methods.size)
    comp = compare(methods, ["geometry64"], cam, (60.0, 50.0), reference_samples=1, frames=1, warmup=0)
    assert not comp.skipped and [r.name for r in comp.results] == ["geometry 64²"]
    assert comp.results[0].extra["triangles"] >= 2 * 64 * 64


def test_aa_counts_the_far_pyramid_in_its_bytes(ctx):
    """--aa reads the far-view pyramid as well as the grid and data textures: its panel's bytes are all three,
    as uploaded (two RGBA8 textures with their whole mip chains); point sampling's the two."""
    doc = scene_doc([line_path((0.0, 0.3), (1.0, 0.7)), line_path((0.2, 0.0), (0.6, 1.0))])
    scene = parse_scene(doc).scene
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = as_detail(encode_scene(scene, far=True).encoded, "x")
    assert detail.far is not None
    ms = MethodSet(mesh, scene, detail, (32, 32), map_cache=False)
    try:
        cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 40.0, 2.0), 35.0, (32, 32))
        point = ms.run(MethodSpec("path"), cam, (60.0, 50.0), frames=0)
        aa = ms.run(MethodSpec("path", aa=True), cam, (60.0, 50.0), frames=0)
        far_textures = ms.path_renderer(True)._textures[2:]
        assert len(far_textures) == 2
        uploaded = 0
        for tex in far_textures:
            w, h = tex.size
            while True:
                uploaded += w * h * tex.components * int(tex.dtype[1:])  # bytes a component
                if (w, h) == (1, 1):
                    break
                w, h = max(w // 2, 1), max(h // 2, 1)
        assert point.texture_bytes == ms.detail_bytes
        assert aa.texture_bytes == ms.detail_bytes + uploaded > ms.detail_bytes
    finally:
        ms.release()
