"""``path-detail view --export``: the manifest, the binary and the GLB hold what the renderer uploads, the
variants carry ``render``'s defines, and one GLSL source assembles for both targets — desktop 430 for
moderngl and ES 3.00 for WebGL2 — each compiling (the ES one in Mesa's ES 3.00 front end here, in the
browser in test_web_viewer.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from path_detail.cli.main import run
from path_detail.render.detail import load_detail, variant_defines
from path_detail.render.mesh import load_mesh
from path_detail.render.program import assemble, build_program

from helpers import SAMPLES


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("site")
    report = folder / "r.json"
    assert run(["view", str(SAMPLES / "plane.obj"), "--export", str(folder / "site"), "--relief-size", "16",
                "--report", str(report)]) == 0
    return folder / "site", json.loads(report.read_text())


def _array(blob: bytes, desc: dict) -> np.ndarray:
    raw = blob[desc["offset"]:desc["offset"] + desc["length"]]
    assert desc["offset"] % 16 == 0
    return np.frombuffer(raw, dtype=np.dtype(desc["dtype"]).newbyteorder("<")).reshape(desc["shape"])


def test_export_writes_the_page_and_the_report_names_it(exported):
    site, report = exported
    names = {"index.html", "viewer.js", "path-detail-material.js", "three.module.min.js", "three.LICENSE",
             "scene.json", "scene.bin", "model.glb"}
    assert {p.name for p in site.iterdir()} == names == set(report["files"])
    assert report["export"] == str(site) and report["url"] is None
    assert "export class PathDetailMaterial" in (site / "path-detail-material.js").read_text()
    assert "MIT License" in (site / "three.LICENSE").read_text()


def test_manifest_textures_are_the_encoded_ones(exported):
    site, _ = exported
    manifest = json.loads((site / "scene.json").read_text())
    blob = (site / "scene.bin").read_bytes()
    detail = load_detail(SAMPLES / "plane.paths.json")
    tex = manifest["detail"]["textures"]
    np.testing.assert_array_equal(_array(blob, tex["grid"]), detail.grid)
    np.testing.assert_array_equal(_array(blob, tex["data"]), detail.data)
    m, n = detail.grid.shape[:2]
    assert manifest["detail"]["uniforms"]["u_grid_size"] == [n, m]
    levels = manifest["relief"]["levels"]
    assert [lv["shape"][:2] for lv in levels] == [[16 >> k, 16 >> k] for k in range(5)]
    top = _array(blob, levels[0]).astype(np.float32)
    assert np.isfinite(top).all() and np.allclose(np.linalg.norm(top[..., :3], axis=-1), 1, atol=2e-3)
    np.testing.assert_allclose(_array(blob, levels[1]).astype(np.float32),
                               top.reshape(8, 2, 8, 2, 4).mean(axis=(1, 3)), atol=2e-3)


def test_variants_carry_renders_defines(exported):
    site, report = exported
    manifest = json.loads((site / "scene.json").read_text())
    detail = load_detail(SAMPLES / "plane.paths.json")
    assert len(manifest["variants"]) == 16
    for v in manifest["variants"]:
        assert v["defines"] == variant_defines(detail, aa=bool(v["aa"]), shadows=bool(v["shadows"]),
                                               curved=bool(v["curved"]), aovs=bool(v["aov"]))
        assert v["uniforms"]["u_point_limit"] == v["defines"]["CONFIG_MAX_HITS"] - 1
        assert ("u_aa_offsets" in v["uniforms"]) == bool(v["aa"])
    assert report["defines"] == variant_defines(detail, aovs=False)


def test_glb_holds_the_renderers_vertex_layout(exported):
    site, _ = exported
    mesh = load_mesh(SAMPLES / "plane.obj")
    scene = trimesh.load(site / "model.glb", process=False)
    tm = next(iter(scene.geometry.values())) if isinstance(scene, trimesh.Scene) else scene
    np.testing.assert_array_equal(np.asarray(tm.vertices, dtype=np.float32), mesh.positions)
    np.testing.assert_array_equal(np.asarray(tm.faces), mesh.faces)
    attrs = tm.vertex_attributes
    for key, array in (("_UV", mesh.uvs), ("_TANGENT", mesh.tangents), ("_UV_SCALE", mesh.uv_scale),
                       ("_CURVATURE", mesh.curvature)):
        np.testing.assert_array_equal(np.asarray(attrs[key], dtype=np.float32), array, err_msg=key)


def test_one_source_compiles_for_desktop_gl_and_for_gles_300(exported):
    from path_detail.render.context import get_context

    site, _ = exported
    manifest = json.loads((site / "scene.json").read_text())
    detail = load_detail(SAMPLES / "plane.paths.json")
    defines = variant_defines(detail, aa=True, shadows=True)
    ctx = get_context()
    build_program(ctx, "surface.glsl", "surface.glsl", defines).release()  # desktop, #version 430 core
    es = {stage: assemble("surface.glsl", defines, extra={f"{stage}_SHADER": 1}, target="es")
          for stage in ("VERTEX", "FRAGMENT")}
    assert all(a.text.startswith("#version 300 es\n") for a in es.values())
    assert "precision highp float;" in es["FRAGMENT"].text
    desktop = assemble("surface.glsl", defines, extra={"FRAGMENT_SHADER": 1})
    assert desktop.text.startswith("#version 430 core\n")
    # the same lines past the header: only the version line and the precisions differ
    strip = [ln for ln in es["FRAGMENT"].text.splitlines()[1:] if not ln.startswith("precision ")]
    assert strip == desktop.text.splitlines()[1:]
    ctx.program(vertex_shader=es["VERTEX"].text, fragment_shader=es["FRAGMENT"].text).release()
    # and what the page compiles is that source with the defines three.js writes after the #version line
    page = manifest["shaders"]["surface"]["fragment"]
    assert page == assemble("surface.glsl", None, extra={"FRAGMENT_SHADER": 1}, target="es").text


def test_an_export_that_cannot_finish_leaves_the_folder_as_it_was(tmp_path, capsys):
    """A folder standing where the page puts a file: exit 2 naming it, before any file of the page is moved
    in (the old page stays whole); into a new folder, the page arrives whole or not at all."""
    site = tmp_path / "site"
    (site / "model.glb").mkdir(parents=True)
    (site / "index.html").write_text("the old page\n")
    code = run(["view", str(SAMPLES / "plane.obj"), "--relief-size", "0", "--export", str(site)])
    assert code == 2
    err = capsys.readouterr().err
    assert "model.glb" in err and "is a folder" in err
    assert (site / "index.html").read_text() == "the old page\n"
    assert sorted(p.name for p in site.iterdir()) == ["index.html", "model.glb"]
    assert [p.name for p in tmp_path.iterdir()] == ["site"]  # no temporary folder left beside it
    fresh = tmp_path / "deep" / "fresh"
    assert run(["view", str(SAMPLES / "plane.obj"), "--relief-size", "0", "--export", str(fresh)]) == 0
    assert {"index.html", "scene.json", "scene.bin", "model.glb"} <= {p.name for p in fresh.iterdir()}
