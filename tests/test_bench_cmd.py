"""``path-detail bench``: a seconds-long run on one scene writes the report, the JSON and the plots."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from path_detail.cli.main import app
from path_detail.render.bench.report import pareto
from path_detail.render.bench.suite import BenchConfig

from helpers import SAMPLES


def test_pareto_front():
    pts = [(1.0, 0.5), (2.0, 0.2), (3.0, 0.3), (0.5, 0.9), (4.0, 0.1)]
    assert pareto(pts) == [3, 0, 1, 4]


def test_quick_stays_small():
    q = BenchConfig.quick()
    assert max(q.resolutions) <= 512 and q.size <= 256 and q.geometry is None


def test_bench_runs_on_one_scene(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "bench"
    rep = tmp_path / "r.json"
    res = CliRunner().invoke(app, ["bench", str(SAMPLES / "bricks.paths.json"), "--tiny", "-o", str(out),
                                   "--report", str(rep)])
    assert res.exit_code == 0, res.output
    for name in ("bench.md", "bench.json", "memory.png", "grid-sweep.png", "accuracy-bricks.png"):
        assert (out / name).is_file(), name
    data = json.loads((out / "bench.json").read_text())
    assert data["gl_renderer"] and data["scenes"][0]["name"] == "bricks"
    methods = {a["method"] for a in data["accuracy"]}
    assert {"path (1 spp)", "relief 64²", "relief 64² 4x FSAA"} <= methods
    assert all(a["ms"] > 0 and 0 <= a["flip"] < 1 for a in data["accuracy"])
    assert {r["grid"] for r in data["grid_sweep"]} == {8, 32}
    assert data["variants"][0]["generic_ms"] > 0
    memory = [t for t in data["targets"] if t["target"].startswith("memory")]
    assert memory and memory[0]["met"] is True
    md = (out / "bench.md").read_text()
    assert "GL renderer" in md and "## Targets" in md
    assert json.loads(rep.read_text())["targets"] == data["targets"]
    # the exact CPU method on the same image as the shader, each view, a positive measured ratio
    cpu = data["cpu_reference"]
    assert [r["view"] for r in cpu] == list(BenchConfig.tiny().views)
    for r in cpu:
        assert r["size"] == BenchConfig.tiny().cpu_reference_size and r["pixels"] > 0
        assert r["cpu_seconds"] > 0 and r["shader_ms"] > 0
        assert r["speedup"] == pytest.approx(r["cpu_seconds"] * 1e3 / r["shader_ms"]) and r["speedup"] > 0
        assert r["paper_speedup"] == 1500 and r["agree"] > 0.9  # the two draw the same surface
    assert "## Against the exact CPU method" in md and f"{cpu[0]['speedup']:,.0f}×" in md
    assert "exact CPU method" in res.output
    assert list((tmp_path / "cache" / "relief").glob("*.npz"))  # the maps were cached


def test_bench_missing_scene_is_one_line(tmp_path):
    res = CliRunner().invoke(app, ["bench", str(tmp_path / "nope.paths.json"), "--tiny", "-o", str(tmp_path)])
    assert res.exit_code == 2
    assert "no such scene file" in res.output


def test_bench_aa_draws_what_render_aa_draws(tmp_path, monkeypatch):
    """The bench's --aa reads the far-view pyramid that ``render --aa`` builds for the same source, so
    its time and error are of the image a user gets (far views blend the pyramid in)."""
    import numpy as np

    from path_detail.render.bench.suite import load_bench_scene
    from path_detail.render.camera import orbit_camera
    from path_detail.render.context import get_context
    from path_detail.render.detail import load_detail
    from path_detail.render.renderer import Renderer, RenderOptions

    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path))
    sc = load_bench_scene(SAMPLES / "bricks.paths.json")
    cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, (30.0, 35.0, 8.0), 35.0, (40, 40))
    frames, ctx = [], get_context()
    for detail in (sc.detail(), load_detail(SAMPLES / "bricks.paths.json")):
        r = Renderer(sc.mesh, (40, 40), detail, RenderOptions(aa=True), ctx=ctx)
        assert r.defines.get("VARIANT_FAR") == 1
        frames.append(r.render(cam, (60.0, 50.0)))
        r.release()
    np.testing.assert_array_equal(frames[0].color, frames[1].color)


def _sweep_module():
    """bench/aa_sweep.py, imported from its file (bench/ is not a package)."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("aa_sweep", SAMPLES.parent / "bench" / "aa_sweep.py")
    sweep = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("aa_sweep", sweep)  # (its dataclasses look their module up)
    spec.loader.exec_module(sweep)
    return sweep


def test_sweep_counts_the_bytes_of_buffers_and_textures():
    """bench/aa_sweep.py's memory column: on desktop GL the renderer's grid is a storage buffer
    (CONFIG_DATA_BUFFER; --aa keeps the data a texture), the far-view pyramid mipmapped textures; all count,
    the chain in full."""
    import moderngl

    from path_detail.encode.encoder import encode_scene
    from path_detail.render.bench.suite import load_bench_scene
    from path_detail.render.context import get_context
    from path_detail.render.detail import as_detail
    from path_detail.render.renderer import Renderer, RenderOptions

    sweep = _sweep_module()
    scene = load_bench_scene(SAMPLES / "bricks.paths.json")
    detail = as_detail(encode_scene(scene.scene, far=True).encoded, scene.name)
    ctx = get_context()
    r = Renderer(scene.mesh, (8, 8), detail, RenderOptions(aa=True), ctx=ctx)
    try:
        kinds = [type(t) for t in r._textures]
        assert kinds == [moderngl.Buffer] + [moderngl.Texture] * 3
        assert sweep.gl_texture_bytes(r._textures[:2]) == detail.grid.nbytes + detail.data.nbytes
        assert sweep.gl_texture_bytes(r._textures[2:]) == detail.far_nbytes
    finally:
        r.release()



def test_sweep_targets_judge_the_default_and_the_accurate_setting_each_on_its_own_rows():
    """The sweep's Targets: issue 14's accuracy targets for --aa and for `--aa --samples 16` from their own
    rows (below 16 spp from D 8 on: met for the one that is, missed for the other), the time target for both."""
    sweep = _sweep_module()
    accurate = f"--aa --samples {sweep.ACCURATE_AA_SAMPLES}"
    interior = {"--aa": (0.003, 0.010, 0.008), accurate: (0.0013, 0.0044, 0.0056), "16 spp": (0.0026, 0.0058, 0.0082),
                "4 spp": (0.007, 0.017, 0.022)}
    whole = {"--aa": 0.005, accurate: 0.004, "16 spp": 0.002, "4 spp": 0.008}
    times = {"--aa": 3.0, accurate: 6.0, "16 spp": 16.0, "4 spp": 4.0}
    rows = [{"scene": "plane", "sweep": "distance", "x": d, "method": m, "rmse": whole[m], "rmse_interior": e,
             "ms_ratio": times[m]}
            for m, es in interior.items() for d, e in zip((1.0, 8.0, 16.0), es, strict=True)]
    info = {"texture_growth": 0.27, "texture_bytes": {"--aa": 127, "grid+data": 100}}
    got = {t: m for t, m, _ in sweep.scene_targets(rows, "plane", info)}
    assert got["--aa interior RMSE below 16 spp's from D 8 on"] is False
    assert got[f"{accurate} interior RMSE below 16 spp's from D 8 on"] is True
    assert got["--aa whole-image RMSE ≤ 4 spp's at every D"] is True
    assert got[f"{accurate} interior RMSE at D 16 ≤ 1.5× D 1"] is False
    assert got["--aa time ≤ 2× point sampling (every view of both sweeps)"] is False
    assert got[f"{accurate} time ≤ 2× point sampling (every view of both sweeps)"] is False
    assert got["texture memory growth ≤ 1/3"] is True
    # a sweep without the accurate setting's rows judges --aa alone
    plain = {t for t, _, _ in sweep.scene_targets([r for r in rows if r["method"] != accurate], "plane", info)}
    assert not any(accurate in t for t in plain)
