"""``path-detail vectorize``: outputs, report, summary, errors (exit 2, one line, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import typer
from conftest import clean
from typer.testing import CliRunner

from path_detail.cli import vectorize_cmd
from path_detail.encode.paths import load_scene
from path_detail.vectorize import synth

app = typer.Typer()
vectorize_cmd.register(app)


@app.callback()
def _root() -> None:
    """test app"""


runner = CliRunner()


def _bricks_png(write_image) -> str:
    case, h = clean("bricks")
    return write_image("bricks.png", synth.to_image(h, 0.1, 0.5), oiio.UINT16)


def test_vectorize_writes_everything(tmp_path, write_image) -> None:
    src = _bricks_png(write_image)
    r = runner.invoke(app, ["vectorize", src, "--scale", "0.1", "--report", str(tmp_path / "r.json"),
                            "--svg", str(tmp_path / "b.svg"), "--overlay", str(tmp_path / "o.png")])
    assert r.exit_code == 0, r.output
    out = tmp_path / "bricks.paths.json"
    scene = load_scene(out).scene
    assert len(scene.paths) == 10
    rep = json.loads((tmp_path / "r.json").read_text())
    for key in ("paths", "segments", "lines", "quadratics", "profiles", "junctions", "ends", "seconds",
                "fit_rms_px"):
        assert key in rep
    assert rep["paths"] == 10 and rep["junctions"] == 12
    assert (tmp_path / "b.svg").stat().st_size > 0 and (tmp_path / "o.png").stat().st_size > 0
    assert "10 paths" in r.output
    # the depth follows --scale: a full-range value is 0.1 texture units
    prof = next(iter(scene.profiles.values()))
    d = min(h for _, h in prof.points) * scene.paths[0].depth
    assert abs(d - min(synth.bricks().depths())) < 0.1 * abs(min(synth.bricks().depths()))


def test_output_option_and_invert(tmp_path, write_image) -> None:
    case, h = clean("ridges")
    src = write_image("r.exr", synth.to_image(-h, 0.1, 0.5))  # a depth map: the ridges stored dark
    r = runner.invoke(app, ["vectorize", src, "--invert", "--scale", "0.1", "-o", str(tmp_path / "x.json")])
    assert r.exit_code == 0, r.output
    scene = load_scene(tmp_path / "x.json").scene
    assert len(scene.paths) == 2
    assert all(max(h for _, h in scene.profiles[p.profile].points) > 0 for p in scene.paths)


def test_flat_image_is_empty_scene(tmp_path, write_image) -> None:
    src = write_image("flat.png", np.full((32, 32), 0.5, np.float32), oiio.UINT8)
    r = runner.invoke(app, ["vectorize", src])
    assert r.exit_code == 0
    assert "no grooves or ridges" in r.output
    assert load_scene(tmp_path / "flat.paths.json").scene.paths == []


def test_bad_inputs_exit_2_and_write_nothing(tmp_path, write_image) -> None:
    bad = tmp_path / "bad.png"
    bad.write_text("hello")
    nan = np.full((16, 16), 0.5, np.float32)
    nan[2, 3] = np.nan
    cases = [[str(bad)], [str(tmp_path / "missing.png")], [write_image("nan.exr", nan)],
             [_bricks_png(write_image), "--tolerance", "0"], [_bricks_png(write_image), "--alpha", "height"]]
    for args in cases:
        before = set(p.name for p in tmp_path.iterdir())
        r = runner.invoke(app, ["vectorize", *args, "--report", str(tmp_path / "rep.json")])
        assert r.exit_code == 2, (args, r.output)
        assert "Traceback" not in r.output and r.output.strip().count("\n") == 0, r.output
        assert set(p.name for p in tmp_path.iterdir()) == before  # nothing written, no temp files left
