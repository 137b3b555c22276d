"""``path-detail render --turntable N``: files of the right size and frame count (tiny: 48², a few frames)."""

from __future__ import annotations

import json
import subprocess
import sys

import av
import pytest
from PIL import Image

from helpers import SAMPLES


def _run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "path_detail.cli.main", "render", str(SAMPLES / "plane.obj"),
                           "--size", "48x48", *args], cwd=cwd, capture_output=True, text=True)


def test_gif_and_report(tmp_path):
    res = _run("--turntable", "4", "-o", str(tmp_path / "spin.gif"), "--report", str(tmp_path / "r.json"),
               cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    im = Image.open(tmp_path / "spin.gif")
    assert im.size == (48, 48) and im.n_frames == 4
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["frames"] == 4 and rep["kind"] == "gif" and rep["ms_per_frame"]


def test_mp4(tmp_path):
    res = _run("--turntable", "3", "--elevation", "20", "-o", str(tmp_path / "spin.mp4"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    with av.open(str(tmp_path / "spin.mp4")) as f:
        frames = list(f.decode(video=0))
    assert len(frames) == 3 and (frames[0].width, frames[0].height) == (48, 48)


def test_frames_folder_with_compare(tmp_path):
    res = _run("--turntable", "2", "--compare", "relief256", "-o", str(tmp_path / "frames") + "/", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    files = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert len(files) == 2
    w, h = Image.open(files[0]).size
    assert w >= 2 * 48 and h >= 48  # the path shader and relief mapping side by side


@pytest.mark.parametrize("bad", ["0", "-3"])
def test_bad_frame_count(tmp_path, bad):
    res = _run("--turntable", bad, "-o", str(tmp_path / "x.gif"), cwd=tmp_path)
    assert res.returncode == 2 and not (tmp_path / "x.gif").exists()
