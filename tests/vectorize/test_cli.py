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


def _colour_mask(px: np.ndarray, rgb: tuple[int, int, int], tol: float = 60.0) -> np.ndarray:
    return np.linalg.norm(px[..., :3].astype(np.float64) - rgb, axis=-1) < tol


def test_mostly_ridges_says_so_and_names_invert(tmp_path, write_image) -> None:
    case, h = clean("ridges")
    src = write_image("ridges.png", synth.to_image(h, 0.1, 0.5), oiio.UINT16)  # light is high: ridges
    r = runner.invoke(app, ["vectorize", src, "--scale", "0.1", "--report", str(tmp_path / "r.json")])
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "most of what was found are ridges (2 of 2 paths)" in text and "run again with --invert" in text
    assert json.loads((tmp_path / "r.json").read_text())["mostly_ridges"] is True
    # with --invert the same file reads as grooves: no note
    r = runner.invoke(app, ["vectorize", src, "--scale", "0.1", "--invert", "-o", str(tmp_path / "i.json")])
    assert r.exit_code == 0 and "most of what was found" not in r.output
    # grooves (the bricks): no note either
    r = runner.invoke(app, ["vectorize", _bricks_png(write_image), "--scale", "0.1", "--report",
                            str(tmp_path / "b.json")])
    assert r.exit_code == 0 and "--invert" not in r.output
    assert json.loads((tmp_path / "b.json").read_text())["mostly_ridges"] is False


def test_overlay_colours_ridges_and_grooves_apart_with_a_legend(tmp_path, write_image) -> None:
    from path_detail.vectorize.overlay import GROOVE, RIDGE

    _, ridges = clean("ridges")
    _, grooves = clean("straight")
    assert ridges.shape == grooves.shape
    h = np.hstack([ridges, grooves])  # ridges on the left half, grooves on the right
    src = write_image("mixed.exr", synth.to_image(h, 0.1, 0.5))
    out = tmp_path / "o.png"
    r = runner.invoke(app, ["vectorize", src, "--scale", "0.1", "--overlay", str(out), "-o", str(tmp_path / "m.json")])
    assert r.exit_code == 0, r.output
    px = oiio.ImageBuf(str(out)).get_pixels(oiio.UINT8)
    H, W = px.shape[:2]
    assert (H, W) == (h.shape[0] * 3, h.shape[1] * 3)  # scaled to about 1024 px, nothing added around it
    # the legend: its text (235 grey, lighter than any height shown), and inside its box a swatch of each colour
    text = (px[..., :3] == 235).all(-1)
    ys, xs = np.nonzero(text)
    assert len(ys) > 50
    box = np.zeros((H, W), bool)
    box[ys.min() - 12 : ys.max() + 12, max(xs.min() - 40, 0) : xs.max() + 8] = True
    assert box.mean() < 0.1  # a corner, not the picture
    g, rdg = _colour_mask(px, GROOVE), _colour_mask(px, RIDGE)
    assert (g & box).sum() > 5 and (rdg & box).sum() > 5
    # outside it, ridges drawn only on the left half and grooves only on the right
    left = np.zeros((H, W), bool)
    left[:, : W // 2] = True
    assert (rdg & left & ~box).sum() > 200 and (g & left & ~box).sum() == 0
    assert (g & ~left & ~box).sum() > 200 and (rdg & ~left & ~box).sum() == 0
