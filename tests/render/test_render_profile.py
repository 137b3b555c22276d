"""``bench --profile``'s stage variants and the colour-only renderer: each compiles and draws, the
colour-only variant gives the full renderer's colours, the methods are timed in rounds and the targets
judged on their ratios round by round, and the CLI writes the profile."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from path_detail.cli.main import app
from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import load_scene
from path_detail.render.bench.profile import STAGES, profile_targets
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import as_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions, time_interleaved

from helpers import SAMPLES


@pytest.fixture(scope="module")
def bricks():
    scene = load_scene(SAMPLES / "bricks.paths.json").scene
    return load_mesh(SAMPLES / "plane.obj"), as_detail(encode_scene(scene).encoded, "bricks")


def _frame(ctx, mesh, detail, cam, **options):
    r = Renderer(mesh, (cam.width, cam.height), detail, RenderOptions(**options), ctx=ctx)
    f = r.render(cam, (60.0, 50.0))
    defines = r.defines
    r.release()
    return f, defines


@pytest.mark.parametrize("aa", [False, True])
def test_colour_only_gives_the_same_colours(ctx, bricks, aa):
    mesh, detail = bricks
    cam = orbit_camera(mesh.centre, mesh.radius, (20.0, 55.0, 0.55), 35.0, (40, 40))
    full, d_full = _frame(ctx, mesh, detail, cam, aa=aa)
    colour, d_colour = _frame(ctx, mesh, detail, cam, aa=aa, aovs=False)
    assert d_full["VARIANT_AOV"] == 1 and d_colour["VARIANT_AOV"] == 0
    np.testing.assert_array_equal(colour.color, full.color)
    np.testing.assert_array_equal(colour.hit[..., 3], full.hit[..., 3])  # coverage still known
    assert np.isnan(colour.normal).all() and np.isnan(colour.hit[..., 0]).all()


def test_every_stage_compiles_and_draws(ctx, bricks):
    mesh, detail = bricks
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 40.0, 1.5), 35.0, (24, 24))
    full, _ = _frame(ctx, mesh, detail, cam)
    for label, opts in STAGES:
        f, defines = _frame(ctx, mesh, detail, cam, **opts)
        assert defines.get("CONFIG_PROFILE_STAGE", 0) == opts.get("profile_stage", 0), label
        # every stage draws the pixels the mesh covers, none more
        np.testing.assert_array_equal(f.hit[..., 3] > 0, full.hit[..., 3] > 0, err_msg=label)
        assert np.isfinite(f.color).all(), label


def test_bench_profile_writes_the_table(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "prof"
    rep = tmp_path / "r.json"
    res = CliRunner().invoke(app, ["bench", "--profile", "--tiny", str(SAMPLES / "bricks.paths.json"),
                                   "-o", str(out), "--report", str(rep)])
    assert res.exit_code == 0, res.output
    data = json.loads((out / "profile.json").read_text())
    assert data == json.loads(rep.read_text())
    assert data["gl_renderer"] and data["stages"] == [s[0] for s in STAGES]
    (row,) = data["rows"]
    assert row["scene"] == "bricks" and row["view"] == "middle"
    assert set(data["stages"]) | {"point sampling", "--aa", "--aa, no shadows"} == set(row["ms"])
    assert all(v > 0 for v in row["ms"].values())
    targets = {t["target"]: t for t in data["targets"]}
    # the targets judge point sampling as render draws it (after the empty pass where the grid calls for it)
    assert targets["--aa ≤ 2× point sampling"]["met"] == (targets["--aa ≤ 2× point sampling"]["ratio"] <= 2.0)
    ratios = [a / b for a, b in zip(row["ms_rounds"]["--aa"], row["ms_rounds"]["point sampling"], strict=True)]
    assert targets["--aa ≤ 2× point sampling"]["ratio"] == round(float(np.median(ratios)), 4)
    assert targets["point sampling ≤ relief 1024²"]["met"] is None  # --tiny times no relief mapping
    md = (out / "profile.md").read_text()
    assert data["gl_renderer"] in md and "| bricks | middle |" in md
    # --aa as render --aa draws it: the row says whether the view drew the far-view pyramid's variant (†)
    assert row["aa_far"] in (0, 1)
    table_row = md.split("| bricks | middle |")[1].split("\n")[0]
    assert ("†" in table_row) == bool(row["aa_far"])
    # the bricks' grid is 40% empty cells: point sampling draws no empty pass, --aa does (‡), before the
    # pyramid's variant too (†), the stages never
    assert row["marks"]["point sampling"] == ""
    assert row["marks"]["--aa"] == (" † ‡" if row["aa_far"] else " ‡")
    assert table_row.count("‡") == 2  # --aa with and without shadows


def test_methods_are_timed_in_rounds(ctx):
    calls = []
    draws = {name: (lambda n=name: calls.append(n)) for name in ("a", "b", "c")}
    timings = time_interleaved(ctx, draws, frames=3, warmup=1)
    assert calls == ["a", "b", "c"] * 4  # a warm-up round, then three timed ones, every method once a round
    assert all(t.frames == 3 and len(t.ms_all) == 3 and t.warmup == 1 for t in timings.values())
    assert timings["a"].ms_per_frame == sorted(timings["a"].ms_all)[1]


def test_a_target_is_judged_on_the_ratio_within_each_round():
    # the machine slowed in the last two rounds: the medians alone (20 vs 21) say met, but within every
    # round point sampling took longer than relief mapping (ratios 1.2, 1.1, 1.05)
    row = {"scene": "bricks", "view": "close", "covered": 1.0,
           "ms": {"+ AOVs": 20.0, "relief 1024²": 21.0, "--aa": 50.0},
           "ms_rounds": {"+ AOVs": [12.0, 22.0, 42.0], "relief 1024²": [10.0, 20.0, 40.0], "--aa": [30.0, 50.0, 90.0]}}
    targets = {t["target"]: t for t in profile_targets({"rows": [row]})}
    t = targets["point sampling ≤ relief 1024²"]
    assert t["met"] is False and t["ratio"] == 1.1 and t["ratio_rounds"] == [1.05, 1.1, 1.2]
    assert "(1.10×; rounds 1.05–1.20×)" in t["detail"]
    assert targets["--aa ≤ 2× point sampling"]["met"] is False  # 2.5, 2.27, 2.14 within the rounds
    assert targets["--aa ≤ relief 1024² 4x FSAA"]["met"] is None
