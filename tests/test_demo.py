"""``path-detail demo`` runs the whole pipeline and writes every file it announces (tiny sizes)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from PIL import Image


def test_demo_writes_every_file(tmp_path):
    res = subprocess.run([sys.executable, "-m", "path_detail.cli.main", "demo", "-o", str(tmp_path / "out"),
                          "--size", "64", "--frames", "2", "--report", str(tmp_path / "r.json")],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    files = rep["files"]
    assert set(files) == {"paths", "overlay", "textures", "still", "turntable", "comparison"}
    for path in files.values():
        assert Path(path).is_file() and Path(path).stat().st_size > 0
    assert Image.open(files["still"]).size == (64, 64)
    assert Image.open(files["turntable"]).n_frames == 2
    doc = json.loads(open(files["paths"]).read())
    assert len(doc["paths"]) >= 5  # border, four spirals, the diamond
    assert rep["vectorize"]["quadratics"] > rep["vectorize"]["lines"]  # the ornament is mostly curves
    assert rep["compare"]["methods"]
