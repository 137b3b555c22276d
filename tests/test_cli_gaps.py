"""What the command line does right that no other test held: atomic writes under a write that fails
half-way, a plain ``encode`` and its ``--report``, the render flags (``--light``, ``--no-shadows``,
``--generic``, ``--flat``, ``--fov``) and turntable frames, all at 32².

The render flags run in this process through :func:`path_detail.cli.main.run` (the parser and the command
the ``path-detail`` entry point runs); the failing writes run the real command line in a subprocess whose
file-size limit (``RLIMIT_FSIZE``) makes the operating system refuse the output part-way through.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from path_detail.cli.common import atomic_output
from path_detail.cli.main import run
from path_detail.encode.exr import read_encoded
from path_detail.render.image import read_image

from helpers import SAMPLES

TINY = ("--size", "32x32", "--frames", "1", "--warmup", "0")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path / "cache"))


def _tree(root: Path) -> dict[str, bytes | None]:
    """Every file under ``root`` with its bytes, and every folder (None)."""
    return {str(p.relative_to(root)): None if p.is_dir() else p.read_bytes() for p in sorted(root.rglob("*"))}


# --- atomic_output: a writer that fails half-way -------------------------------------------------------

PAYLOAD = bytes(range(256)) * 64


def _write_half_then_fail(tmp: Path, exc: BaseException) -> None:
    with open(tmp, "wb") as f:
        f.write(PAYLOAD[: len(PAYLOAD) // 2])
    assert tmp.stat().st_size == len(PAYLOAD) // 2  # the half is really on disk when the writer fails
    raise exc


@pytest.mark.parametrize("exc", [RuntimeError("the encoder broke"), KeyboardInterrupt(),
                                 OSError(errno.ENOSPC, "No space left on device")])
def test_a_write_failing_half_way_leaves_nothing_behind(tmp_path, exc):
    dest = tmp_path / "new" / "deeper" / "x.bin"
    with pytest.raises(type(exc)), atomic_output(dest) as tmp:
        assert tmp.parent == dest.parent and tmp.suffix == ".bin" and tmp != dest
        _write_half_then_fail(tmp, exc)
    assert _tree(tmp_path) == {}  # neither the temporary file nor the folders made for it


def test_a_failing_write_leaves_the_existing_destination_intact(tmp_path):
    dest = tmp_path / "x.bin"
    dest.write_bytes(b"the previous result")
    (tmp_path / "other").mkdir()
    before = _tree(tmp_path)
    with pytest.raises(OSError) as info, atomic_output(dest) as tmp:
        _write_half_then_fail(tmp, OSError(errno.ENOSPC, "No space left on device", str(tmp)))
    assert _tree(tmp_path) == before
    assert isinstance(info.value, OSError) and info.value.errno == errno.ENOSPC
    assert info.value.filename == str(dest)  # the error names the output, not the temporary name


def test_only_the_folders_it_made_are_removed(tmp_path):
    (tmp_path / "a").mkdir()
    dest = tmp_path / "a" / "b" / "c" / "x.bin"
    with pytest.raises(RuntimeError), atomic_output(dest) as tmp:
        (tmp_path / "a" / "b" / "someone-else.txt").write_text("written meanwhile")
        _write_half_then_fail(tmp, RuntimeError("boom"))
    assert _tree(tmp_path) == {"a": None, "a/b": None, "a/b/someone-else.txt": b"written meanwhile"}


def test_a_complete_write_replaces_the_destination_with_the_usual_permissions(tmp_path):
    dest = tmp_path / "x.bin"
    dest.write_bytes(b"old")
    with atomic_output(dest) as tmp:
        tmp.write_bytes(PAYLOAD)
    assert _tree(tmp_path) == {"x.bin": PAYLOAD}
    umask = os.umask(0)
    os.umask(umask)
    assert dest.stat().st_mode & 0o777 == 0o666 & ~umask


# --- real commands whose output the operating system refuses part-way ----------------------------------

_LIMITED = ("import resource, runpy, sys; n = int(sys.argv[1]); resource.setrlimit(resource.RLIMIT_FSIZE, (n, n)); "
            "sys.argv = ['path-detail', *sys.argv[2:]]; runpy.run_module('path_detail.cli.main', run_name='__main__')")
PLANE = str(SAMPLES / "plane.obj")


@pytest.mark.parametrize("limit, name, args", [
    # each limit is far below the size of what the command writes (hundreds of bytes at the least; a PNG's
    # signature and header alone are 33), so the write starts and then fails
    (200, "e.exr", ["encode", str(SAMPLES / "bricks.paths.json")]),
    (48, "r.png", ["render", PLANE, "--no-detail", *TINY]),
    (200, "r.exr", ["render", PLANE, "--no-detail", *TINY]),
    (48, "t.gif", ["render", PLANE, "--no-detail", "--size", "32x32", "--turntable", "2"]),
    (48, "t.mp4", ["render", PLANE, "--no-detail", "--size", "32x32", "--turntable", "2"]),
    (16, "v.paths.json", ["vectorize", "{flat}"]),
], ids=["encode-exr", "render-png", "render-exr", "turntable-gif", "turntable-mp4", "vectorize-json"])
def test_a_command_whose_write_fails_half_way_leaves_the_folder_as_it_was(tmp_path, limit, name, args):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_bytes(b"the previous result")
    (out / "keep.txt").write_text("from before")
    flat = tmp_path / "flat.png"
    _flat_png(flat)
    before = _tree(out)
    argv = [a.format(flat=flat) for a in args] + ["-o", str(out / name)]
    res = subprocess.run([sys.executable, "-c", _LIMITED, str(limit), *argv], capture_output=True, text=True,
                         cwd=tmp_path, timeout=120, env={**os.environ, "PATH_DETAIL_CACHE": str(tmp_path / "cache")})
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    last = res.stderr.splitlines()[-1]
    assert last.startswith(f"error: {out / name}: "), res.stderr  # the output, not its temporary name
    assert _tree(out) == before


def _flat_png(path: Path) -> None:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(oiio.ImageSpec(16, 16, 1, "uint8"))
    oiio.ImageBufAlgo.fill(buf, (0.5,))
    assert buf.write(str(path)), oiio.geterror()


# --- encode ------------------------------------------------------------------------------------------

REPORT_KEYS = {"grid", "data", "bytes", "kb", "grid_bytes", "data_bytes", "elements", "paths", "cap_elements",
               "corners", "t_junctions", "caps", "cells_nonempty", "special_cells", "crossing_cells",
               "unresolved_relations", "capabilities", "warnings", "seconds", "output"}


def test_encode_writes_the_textures_and_a_report_that_describes_them(tmp_path, capsys):
    src = tmp_path / "bricks.paths.json"
    src.write_bytes((SAMPLES / "bricks.paths.json").read_bytes())
    assert run(["encode", str(src), "--report", str(tmp_path / "r.json")]) == 0
    dest = tmp_path / "bricks.exr"  # the default: beside the input
    assert {p.name for p in tmp_path.iterdir()} - {"cache"} == {"bricks.exr", "bricks.paths.json", "r.json"}
    rep = json.loads((tmp_path / "r.json").read_text())
    assert REPORT_KEYS <= set(rep), REPORT_KEYS - set(rep)
    enc = read_encoded(dest)
    (gh, gw), (dh, dw) = enc.grid.shape[:2], enc.data.shape[:2]
    assert rep["grid"] == f"{gw}x{gh}" and rep["data"] == f"{dw}x{dh}"
    assert rep["grid_bytes"] == enc.grid.nbytes and rep["data_bytes"] == enc.data.nbytes
    assert rep["bytes"] == enc.nbytes and rep["kb"] == pytest.approx(enc.nbytes / 1024, abs=0.05)
    doc = json.loads(src.read_text())
    assert rep["paths"] == len(doc["paths"]) and rep["elements"] >= rep["paths"]
    assert 0 < rep["special_cells"] <= rep["cells_nonempty"] <= gw * gh
    assert rep["t_junctions"] > 0 and rep["warnings"] == [] and rep["unresolved_relations"] == 0
    assert rep["output"] == str(dest) and rep["seconds"] > 0
    assert rep["capabilities"]["has_quadratic"] == 0  # bricks are straight joints
    text = " ".join(capsys.readouterr().out.split())
    assert f"{rep['paths']} paths, {rep['elements']} elements" in text and f"{rep['t_junctions']} T junctions" in text


# --- render flags ------------------------------------------------------------------------------------

def _render(tmp_path: Path, model: str, *flags: str) -> tuple[np.ndarray, dict]:
    """Render ``model`` at 32² as linear RGBA (alpha: coverage) and return it with the report."""
    out, rep = tmp_path / "r.exr", tmp_path / "r.json"
    assert run(["render", str(SAMPLES / f"{model}.obj"), *TINY, "-o", str(out), "--report", str(rep), *flags]) == 0
    return read_image(out)[0], json.loads(rep.read_text())


@pytest.fixture
def plane(tmp_path):
    return _render(tmp_path, "plane")


def _mean(img: np.ndarray) -> float:
    return float(img[..., :3][img[..., 3] > 0].mean())


def test_light_lower_in_the_sky_darkens_the_plane(tmp_path, plane):
    base, rep_base = plane
    low, rep = _render(tmp_path, "plane", "--light", "60,15")
    assert rep_base["light"] == [60.0, 50.0] and rep["light"] == [60.0, 15.0]
    # Lambert on a plane facing up goes as sin(elevation): sin 15° / sin 50° = 0.34, plus ambient
    assert _mean(low) < 0.6 * _mean(base)


def test_no_shadows_only_brightens(tmp_path):
    lit, rep_lit = _render(tmp_path, "plane", "--light", "60,15")
    bare, rep = _render(tmp_path, "plane", "--light", "60,15", "--no-shadows")
    assert rep_lit["defines"]["VARIANT_SHADOWS"] == 1 and rep["defines"]["VARIANT_SHADOWS"] == 0
    assert np.all(bare[..., :3] >= lit[..., :3] - 1e-6)  # a shadow only takes light away
    assert np.count_nonzero(np.any(bare[..., :3] > lit[..., :3] + 1e-3, axis=-1)) >= 10  # the groove walls


def test_generic_turns_every_capability_on_and_gives_the_same_pixels(tmp_path, plane):
    base, rep_base = plane
    gen, rep = _render(tmp_path, "plane", "--generic")
    has = [k for k in rep["defines"] if k.startswith("HAS_")]
    assert len(has) >= 4 and all(rep["defines"][k] == 1 for k in has)
    assert any(rep_base["defines"][k] == 0 for k in has)  # the plane's bricks need less than all of it
    np.testing.assert_array_equal(gen, base)


def test_fov_frames_more_or_less_of_the_plane(tmp_path, plane):
    base, _ = plane
    narrow, rep_narrow = _render(tmp_path, "plane", "--fov", "20")
    wide, rep_wide = _render(tmp_path, "plane", "--fov", "70")
    assert rep_narrow["fov"] == 20.0 and rep_wide["fov"] == 70.0
    coverage = [float(img[..., 3].mean()) for img in (narrow, base, wide)]
    assert coverage[0] > coverage[1] > coverage[2] > 0, coverage


def test_flat_stops_tracking_the_curvature(tmp_path):
    view = ("--view", "0,10,1.2")  # close and low over the cylinder's rings, where curvature shows
    curved, rep_curved = _render(tmp_path, "cylinder", *view)
    flat, rep = _render(tmp_path, "cylinder", *view, "--flat")
    assert rep_curved["defines"]["VARIANT_CURVED"] == 1 and rep["defines"]["VARIANT_CURVED"] == 0
    np.testing.assert_array_equal(flat[..., 3], curved[..., 3])  # the same mesh covers the same pixels
    assert np.count_nonzero(np.any(np.abs(flat - curved) > 1e-3, axis=-1)) >= 5


# --- turntable ---------------------------------------------------------------------------------------

def test_turntable_frames_differ_and_each_is_the_still_at_its_azimuth(tmp_path):
    frames_dir = tmp_path / "frames"
    assert run(["render", PLANE, "--size", "32x32", "--turntable", "4", "--elevation", "30", "--view", "0,30,2.5",
                "-o", f"{frames_dir}/"]) == 0
    frames = [read_image(frames_dir / f"frame_{i:04d}.png")[0] for i in range(4)]
    assert len(list(frames_dir.iterdir())) == 4
    for i in range(4):
        for j in range(i + 1, 4):
            assert np.count_nonzero(np.any(frames[i] != frames[j], axis=-1)) > 20, (i, j)
    for i in (0, 1):
        still = tmp_path / f"still{i}.png"
        assert run(["render", PLANE, *TINY, "--view", f"{90 * i},30,2.5", "-o", str(still)]) == 0
        np.testing.assert_array_equal(read_image(still)[0], frames[i])
