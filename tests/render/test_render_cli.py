from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer
from typer.testing import CliRunner

from path_detail.cli import render_cmd
from path_detail.render.image import read_image

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _app():
    app = typer.Typer()
    render_cmd.register(app)

    @app.command()
    def _other() -> None:  # a second command keeps "render" as a sub-command
        pass

    return app


def _run(*args):
    return CliRunner().invoke(_app(), ["render", *map(str, args)])


def test_render_png_exr_aovs_and_report(tmp_path):
    out = tmp_path / "plane.png"
    rep = tmp_path / "r.json"
    res = _run(SAMPLES / "plane.obj", "-o", out, "--size", "40x32", "--aov", "depth,normal,feature",
               "--report", rep, "--frames", "3", "--no-detail")
    assert res.exit_code == 0, res.output
    img, _ = read_image(out)
    assert img.shape == (32, 40, 3)
    report = json.loads(rep.read_text())
    for key in ("width", "height", "frames", "ms_per_frame", "defines", "gl_renderer"):
        assert key in report
    assert report["width"] == 40 and report["height"] == 32 and report["frames"] == 3
    assert report["defines"]["HAS_DETAIL"] == 0
    assert report["empty_pass"] is False  # no detail: nothing to skip
    depth, names = read_image(tmp_path / "plane.depth.exr")
    assert sorted(names) == ["A", "Z", "h"] and depth.shape == (32, 40, 3)  # EXR sorts channels
    h = depth[..., names.index("h")]
    alpha = depth[..., names.index("A")]
    assert np.all(h[alpha > 0] == 0.0)  # the base surface, no detail
    feature, names = read_image(tmp_path / "plane.feature.exr")
    assert names == ["id"] and set(np.unique(feature)) <= {-2.0, -1.0}
    normal, names = read_image(tmp_path / "plane.normal.exr")
    assert len(names) == 6
    exr = tmp_path / "plane.exr"
    assert _run(SAMPLES / "plane.obj", "-o", exr, "--size", "16x16", "--no-detail").exit_code == 0
    lin, names = read_image(exr)
    assert lin.shape == (16, 16, 4) and names[:4] == ["R", "G", "B", "A"]
    assert not list(tmp_path.glob(".*"))  # no temporary files left


def test_xatlas_summary(tmp_path):
    res = _run(SAMPLES / "blob_nouv.obj", "-o", tmp_path / "b.png", "--size", "16x16")
    assert res.exit_code == 0, res.output
    assert "xatlas" in res.output and "charts" in res.output


def test_bad_input_exits_2_with_one_line(tmp_path):
    cases = [
        (tmp_path / "missing.obj", "-o", tmp_path / "x.png"),
        (SAMPLES / "plane.obj", "--view", "10", "-o", tmp_path / "x.png"),
        (SAMPLES / "plane.obj", "--size", "0x3", "-o", tmp_path / "x.png"),
        (SAMPLES / "plane.obj", "--aov", "albedo", "-o", tmp_path / "x.png"),
        (SAMPLES / "plane.obj", "-o", tmp_path / "x.bmpx"),
        (SAMPLES / "plane.obj", "--detail", tmp_path / "nothing.exr", "-o", tmp_path / "x.png"),
    ]
    for args in cases:
        res = _run(*args)
        assert res.exit_code == 2, (args, res.output)
        assert "Traceback" not in res.output
        assert "error" in res.output
    assert not (tmp_path / "x.png").exists()


def test_sidecar_detail_for_every_sample(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    for model in ("plane", "cylinder", "sphere"):
        rep = tmp_path / f"{model}.json"
        res = _run(SAMPLES / f"{model}.obj", "-o", tmp_path / f"{model}.png", "--size", "24x24",
                   "--frames", "1", "--warmup", "0", "--report", rep)
        assert res.exit_code == 0, res.output
        report = json.loads(rep.read_text())
        assert report["defines"]["HAS_DETAIL"] == 1
        assert report["encoded_from"].endswith(f"{model}.paths.json")
        # the plain base is shaded first where the grid is mostly empty cells (not the plane's bricks)
        assert report["empty_pass"] is (model != "plane") and ("empty pass" in res.output) is (model != "plane")
        assert report["far_pass"] is False  # point sampling has no far views
    assert list((tmp_path / "cache").glob("*.exr"))  # encoded once, cached


def test_aa_from_afar_draws_the_far_pass_and_says_so(tmp_path, monkeypatch):
    # the bricks from 16 bounding radii: every footprint is the far views' statistics alone (render/renderer.py)
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    reports = {}
    for view in ("30,35,16", "30,35,1"):
        rep = tmp_path / f"{view}.json"
        res = _run(SAMPLES / "plane.obj", "-o", tmp_path / "p.png", "--size", "32x32", "--aa", "--view", view,
                   "--report", rep)
        assert res.exit_code == 0, res.output
        reports[view] = (json.loads(rep.read_text())["far_pass"], "after the far pass" in res.output)
    assert reports == {"30,35,16": (True, True), "30,35,1": (False, False)}


def test_detail_from_an_encoded_exr_and_a_paths_json(tmp_path, monkeypatch):
    from path_detail.encode.encoder import encode_file
    from path_detail.encode.exr import write_encoded

    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    exr = tmp_path / "crossing.exr"
    write_encoded(exr, encode_file(SAMPLES / "crossing.paths.json").encoded)
    outs = []
    for detail in (exr, SAMPLES / "crossing.paths.json"):
        out = tmp_path / f"{detail.suffix.strip('.')}.exr"
        res = _run(SAMPLES / "plane.obj", "--detail", detail, "-o", out, "--size", "32x32", "--frames", "1",
                   "--aov", "feature")
        assert res.exit_code == 0, res.output
        outs.append(read_image(out)[0])
    np.testing.assert_array_equal(outs[0], outs[1])  # the same textures either way
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    res = _run(SAMPLES / "plane.obj", "--detail", bad, "-o", tmp_path / "x.png")
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_compare_writes_a_labelled_composite(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "cmp.png"
    rep = tmp_path / "cmp.json"
    res = _run(SAMPLES / "plane.obj", "--compare", "ss4,relief64", "--size", "32x32", "--frames", "1",
               "--warmup", "0", "-o", out, "--report", rep)
    assert res.exit_code == 0, res.output
    img, _ = read_image(out)
    assert img.shape[1] == 3 * 32  # reference + two methods
    data = json.loads(rep.read_text())
    names = [m["name"] for m in data["compare"]["methods"]]
    assert len(names) == 2
    assert data["frames"] == 1 and data["warmup"] == 0 and data["seconds"]["to_image"] > 0
    res = _run(SAMPLES / "plane.obj", "--compare", "nonsense", "-o", tmp_path / "x.png")
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_render_aa_samples_set_the_shader_and_plain_samples_the_passes(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    for extra, aa, samples in ((["--aa"], True, 4), (["--aa", "--samples", "2"], True, 2),
                               (["--samples", "4"], False, 4)):
        rep = tmp_path / "r.json"
        res = _run(SAMPLES / "plane.obj", "-o", tmp_path / "p.png", "--size", "24x24", "--frames", "1",
                   "--warmup", "0", "--report", rep, *extra)
        assert res.exit_code == 0, res.output
        report = json.loads(rep.read_text())
        assert report["aa"] is aa and report["samples"] == samples
        assert report["defines"]["VARIANT_AA"] == int(aa)
        assert report["defines"].get("CONFIG_AA_SAMPLES") == (samples if aa else None)


def test_a_still_is_drawn_once_and_timed_only_on_request(tmp_path):
    rep = tmp_path / "r.json"
    res = _run(SAMPLES / "plane.obj", "-o", tmp_path / "p.png", "--size", "24x24", "--no-detail", "--report", rep)
    assert res.exit_code == 0, res.output
    report = json.loads(rep.read_text())
    assert report["timed"] is False and report["frames"] == 0 and report["ms_per_frame"] is None
    secs = report["seconds"]
    parts = ("start", "load", "context", "compile", "draw", "write")
    assert all(secs[k] > 0 for k in parts)
    assert secs["to_image"] >= sum(secs[k] for k in parts)
    assert "s to the written image" in res.output and "--time" in res.output
    for extra, frames, warmup in ((["--time"], render_cmd.TIME_FRAMES, 0), (["--frames", "2"], 2, 0),
                                  (["--warmup", "1"], render_cmd.TIME_FRAMES, 1)):
        res = _run(SAMPLES / "plane.obj", "-o", tmp_path / "p.png", "--size", "24x24", "--no-detail",
                   "--report", rep, *extra)
        assert res.exit_code == 0, res.output
        report = json.loads(rep.read_text())
        assert report["timed"] is True and report["frames"] == frames and report["warmup"] == warmup
        assert report["ms_per_frame"] > 0 and len(report["ms_all"]) == frames
        assert "ms/frame" in res.output
