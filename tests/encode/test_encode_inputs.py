"""Bad input: one clear line naming the JSON location, exit code 2, nothing written."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from path_detail.encode.paths import InputError, load_scene, parse_scene

from helpers import line_path, scene_doc

GOOD = scene_doc([line_path((0.1, 0.5), (0.9, 0.5))])


def _doc(**changes):
    doc = json.loads(json.dumps(GOOD))
    for path, value in changes.items():
        target = doc
        keys = path.split("/")
        for k in keys[:-1]:
            target = target[int(k)] if k.isdigit() else target[k]
        last = keys[-1]
        target[int(last) if last.isdigit() else last] = value
    return doc


BAD = {
    "wrong version": (_doc(version=2), "version"),
    "wrong format": (_doc(format="svg"), "format"),
    "zero width": (_doc(**{"paths/0/width": 0}), "paths[0].width"),
    "negative width": (_doc(**{"paths/0/width": -1.5}), "paths[0].width"),
    "negative depth": (_doc(**{"paths/0/depth": -1}), "paths[0].depth"),
    "unknown profile": (_doc(**{"paths/0/profile": "nope"}), "paths[0].profile"),
    "unknown material": (_doc(**{"paths/0/material": "gold"}), "paths[0].material"),
    "profile end off base": (_doc(profiles={"v": {"points": [[-0.02, 0], [0, -0.01], [0.02, -0.001]]}}),
                             "profiles.v.points"),
    "self-intersecting profile": (
        _doc(profiles={"v": {"points": [[-0.02, 0], [0.02, -0.02], [-0.02, -0.02], [0.02, 0]]}}),
        "profiles.v.points"),
    "flat profile": (_doc(profiles={"v": {"points": [[-0.02, 0], [0.02, 0]]}}), "profiles.v.points"),
    # (the shader names a facet by its profile edge, below PROFILE_POINT_LIMIT)
    "too many profile points": (
        _doc(profiles={"v": {"points": [[-0.02, 0]] + [[-0.02 + 0.04 * i / 4100, -0.01] for i in range(1, 4100)]
                                  + [[0.02, 0]]}}),
        "profiles.v.points"),
    "far outside": (_doc(**{"paths/0/start": [1e6, 0.5]}), "paths[0].start"),
    "bad segment kind": (_doc(**{"paths/0/segments/0": {"kind": "arc", "to": [0.5, 0.5]}}), "paths[0].segments[0]"),
    "unknown field": (_doc(**{"paths/0/colour": "red"}), "paths[0].colour"),
    "no segments": (_doc(**{"paths/0/segments": []}), "paths[0].segments"),
    "sine amplitude": (_doc(**{"paths/0/perturbation": {"kind": "sine", "amplitude": 1.5, "period": 0.1}}),
                       "paths[0].perturbation.amplitude"),
    "not an object": ([1, 2, 3], "JSON object"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_documents_name_their_location(name):
    doc, where = BAD[name]
    with pytest.raises(InputError) as exc:
        parse_scene(doc, source="t.json")
    msg = str(exc.value)
    assert "\n" not in msg
    assert where in msg, msg


def test_nan_and_infinity_rejected(tmp_path):
    for literal in ("NaN", "Infinity", "-Infinity"):
        p = tmp_path / "nan.json"
        p.write_text(json.dumps(GOOD).replace('"width": 1.0', "").replace("0.9", literal))
        with pytest.raises(InputError, match=literal.lstrip("-")):
            load_scene(p)


def test_malformed_json(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"format": "path-detail/paths", "version": 1,')
    with pytest.raises(InputError, match=r"malformed JSON at line 1"):
        load_scene(p)


def test_zero_length_segments_dropped_with_warning():
    doc = scene_doc([line_path((0.1, 0.5), (0.1, 0.5), (0.9, 0.5)), line_path((0.3, 0.3), (0.3, 0.3))])
    loaded = parse_scene(doc)
    assert len(loaded.scene.paths) == 1
    assert len(loaded.scene.paths[0].segments) == 1
    assert any("paths[0].segments[0]: zero-length" in w for w in loaded.warnings)
    assert any("paths[1]: every segment has zero length" in w for w in loaded.warnings)


def test_empty_path_list_is_valid():
    assert parse_scene(scene_doc([])).scene.paths == []


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "path_detail.cli.main", *args], cwd=cwd,
                          capture_output=True, text=True)


@pytest.mark.parametrize("name", ["zero width", "unknown profile", "self-intersecting profile", "wrong version"])
def test_cli_bad_input_exit_2_and_no_output(tmp_path, name):
    src = tmp_path / "in.paths.json"
    src.write_text(json.dumps(BAD[name][0]))
    res = _cli("encode", str(src), "-o", str(tmp_path / "out.exr"), "--report", str(tmp_path / "r.json"),
               cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert BAD[name][1] in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.paths.json"]


def test_cli_malformed_and_missing(tmp_path):
    src = tmp_path / "in.paths.json"
    src.write_text("{nope")
    for arg in (str(src), str(tmp_path / "missing.json")):
        res = _cli("encode", arg, cwd=tmp_path)
        assert res.returncode == 2 and "Traceback" not in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.paths.json"]


def test_cli_bad_grid(tmp_path):
    src = tmp_path / "in.paths.json"
    src.write_text(json.dumps(GOOD))
    res = _cli("encode", str(src), "--grid", "0x4", cwd=tmp_path)
    assert res.returncode == 2 and "--grid" in res.stderr
    assert not (tmp_path / "in.exr").exists()
