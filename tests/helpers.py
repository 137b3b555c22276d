"""Builders shared by the tests (``tests`` is on ``sys.path`` through pytest's ``pythonpath``)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"


def scene_doc(paths, profiles=None, materials=None, **extra):
    """A paths.json document with a default V profile ``v`` (half-width 0.02, depth 0.015)."""
    doc = {
        "format": "path-detail/paths",
        "version": 1,
        "profiles": profiles or {"v": {"points": [[-0.02, 0.0], [0.0, -0.015], [0.02, 0.0]]}},
        "paths": paths,
    }
    if materials is not None:
        doc["materials"] = materials
    doc.update(extra)
    return doc


def line_path(*pts, **kw):
    return {"start": list(pts[0]), "segments": [{"kind": "line", "to": list(p)} for p in pts[1:]],
            "profile": kw.pop("profile", "v"), **kw}
