"""Materials, SVG out (read back by the encoder's SVG reader), and the overlay image."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import clean

from path_detail.encode.svg import read_svg
from path_detail.vectorize import materials, overlay, pipeline, svgout


def test_default_and_labelled_materials(write_image) -> None:
    case, h = clean("straight")
    res = pipeline.vectorize_heights(h)
    assert set(res.doc["materials"]) == {"default"}
    # labels: left half red, right half black (no label) -- at another resolution than the map
    lab = np.zeros((40, 40, 3), np.float32)
    lab[:, :20] = [1.0, 0.0, 0.0]
    codes = materials.read_labels(write_image("labels.png", lab, oiio.UINT8))
    res = pipeline.vectorize_heights(h, labels=codes)
    mats = {p["material"] for p in res.doc["paths"]}
    assert "label-ff0000" in mats and res.doc["materials"]["label-ff0000"]["diffuse"] == [1.0, 0.0, 0.0]
    for p in res.doc["paths"]:
        u = (p["start"][0] + p["segments"][-1]["to"][0]) / 2
        assert p["material"] == ("label-ff0000" if u < 0.45 else "default") or 0.45 <= u <= 0.55


def test_svg_round_trip(tmp_path) -> None:
    case, h = clean("arcs")
    res = pipeline.vectorize_heights(h)
    path = tmp_path / "a.svg"
    svgout.write(path, res)
    text = path.read_text()
    assert 'viewBox="0 0 192 192"' in text and "data-profile=" in text
    back = read_svg(path).scene
    assert len(back.paths) == len(res.doc["paths"])
    for a, b in zip(back.paths, res.doc["paths"], strict=True):
        assert np.allclose(a.start, b["start"], atol=1e-4)
        assert np.allclose(a.segments[-1].to, b["segments"][-1]["to"], atol=1e-4)
        assert [s.kind for s in a.segments] == [s["kind"] for s in b["segments"]]
        full = max(x for x, _ in back.profiles[a.profile].points) - min(x for x, _ in back.profiles[a.profile].points)
        prof = np.array(res.doc["profiles"][b["profile"]]["points"])
        assert abs(full * a.width - (prof[:, 0].max() - prof[:, 0].min()) * b["width"]) < 1e-4


def test_nearest_builtin_profile() -> None:
    assert svgout.nearest_builtin(np.array([[-1, 0], [0, -2], [1, 0]])) == "v"
    assert svgout.nearest_builtin(np.array([[-1, 0], [-1, -1], [1, -1], [1, 0]])) == "box"
    assert svgout.nearest_builtin(np.array([[-1, 0], [-0.9, 1], [0.9, 1], [1, 0]])) == "letter"


def test_overlay_image(tmp_path) -> None:
    case, h = clean("bricks")
    res = pipeline.vectorize_heights(h)
    out = tmp_path / "o.png"
    overlay.write(out, h, res, scale=2)
    img = oiio.ImageBuf(str(out))
    assert (img.spec().width, img.spec().height, img.spec().nchannels) == (384, 384, 3)
    px = img.get_pixels(oiio.UINT8)
    assert (px[..., 0] > 200).any()  # the drawn paths


def test_svg_round_trip_keeps_the_exact_profiles(tmp_path) -> None:
    # data-profile-points carries the fitted profile: read back, each path's scaled profile is the same
    case, h = clean("bricks")
    res = pipeline.vectorize_heights(h)
    path = tmp_path / "b.svg"
    svgout.write(path, res)
    back = read_svg(path).scene
    assert len(back.paths) == len(res.doc["paths"])
    for a, b in zip(back.paths, res.doc["paths"], strict=True):
        got = np.array(back.profiles[a.profile].points) * [a.width, a.depth]
        want = np.array(res.doc["profiles"][b["profile"]]["points"]) * [b["width"], b["depth"]]
        assert np.allclose(got, want, atol=2e-6), (a.id, got, want)


def test_svg_profile_points_must_be_pairs(tmp_path) -> None:
    from path_detail.encode.paths import InputError

    bad = tmp_path / "bad.svg"
    bad.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                   '<path d="M 1 5 L 9 5" stroke-width="1" data-profile-points="-0.5,0 0,x 0.5,0"/></svg>')
    with pytest.raises(InputError, match="data-profile-points"):
        read_svg(bad)
