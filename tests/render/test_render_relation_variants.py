"""The relation flags (``has_caps``, ``has_corner``, ``has_intersected_end``): written by the encoder from
the cells' relations, read by ``variant_defines`` into ``HAS_CAPS`` / ``HAS_CORNER`` /
``HAS_INTERSECTED_END`` (absent: 1), and a variant that compiles a kind out draws the very same pixels
and AOVs as the one that keeps it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from path_detail.encode.encoder import encode_scene
from path_detail.encode.paths import parse_scene
from path_detail.render.camera import orbit_camera
from path_detail.render.detail import Detail, as_detail, variant_defines
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import line_path, scene_doc

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
FLAGS = {"has_caps": "HAS_CAPS", "has_corner": "HAS_CORNER", "has_intersected_end": "HAS_INTERSECTED_END"}
PROFILES = {"v": {"points": [[-0.02, 0.0], [0.0, -0.015], [0.02, 0.0]]},
            "deep": {"points": [[-0.02, 0.0], [0.0, -0.045], [0.02, 0.0]]},
            "letter": {"points": [[-0.012, 0.0], [-0.012, 0.01], [0.012, 0.01], [0.012, 0.0]]}}

ISOLATED = [line_path((0.2, 0.5), (0.8, 0.5), caps="none")]
CAPPED = [line_path((0.4, 0.5), (0.6, 0.5))]
CORNER = [line_path((0.3, 0.4), (0.55, 0.4), (0.55, 0.7), caps="none")]
T_JUNCTION = [line_path((0.2, 0.5), (0.8, 0.5), caps="none"),
              line_path((0.5, 0.8), (0.5, 0.5), profile="deep", caps="none")]
CROSSING = [line_path((0.3, 0.3), (0.7, 0.7), caps="none"), line_path((0.3, 0.7), (0.7, 0.3), caps="none")]


def _encode(paths) -> Detail:
    return as_detail(encode_scene(parse_scene(scene_doc(paths, profiles=PROFILES)).scene).encoded, "test")


@pytest.mark.parametrize("paths,want", [
    (ISOLATED, (0, 0, 0)), (CAPPED, (1, 0, 0)), (CORNER, (0, 1, 0)), (T_JUNCTION, (0, 0, 1)),
    (CROSSING, (0, 0, 0)),
])
def test_encoder_records_the_relation_kinds(paths, want):
    meta = _encode(paths).meta
    assert tuple(meta[k] for k in FLAGS) == want
    defines = variant_defines(_encode(paths))
    assert tuple(defines[d] for d in FLAGS.values()) == want


def test_absent_flags_keep_the_code_and_generic_forces_it():
    detail = _encode(ISOLATED)
    assert all(variant_defines(detail)[d] == 0 for d in FLAGS.values())
    assert all(variant_defines(detail, generic=True)[d] == 1 for d in FLAGS.values())
    old = Detail(grid=detail.grid, data=detail.data, meta={k: v for k, v in detail.meta.items() if k not in FLAGS})
    assert all(variant_defines(old)[d] == 1 for d in FLAGS.values())


def _frames(ctx, mesh, detail, aa):
    size = (40, 40)
    r = Renderer(mesh, size, detail, RenderOptions(aa=aa), ctx=ctx)
    out = []
    for view in ((10.0, 90.0, 1.6), (200.0, 25.0, 1.8)):
        f = r.render(orbit_camera(mesh.centre, mesh.radius, view, 35.0, size), (60.0, 50.0))
        out.append((f.color, f.hit, f.normal, f.tnormal))
    defines = r.defines
    r.release()
    return out, defines


@pytest.mark.parametrize("aa", [False, True])
@pytest.mark.parametrize("paths,off", [(CORNER + T_JUNCTION, ("HAS_CAPS",)),
                                       (CAPPED + CROSSING, ("HAS_CORNER", "HAS_INTERSECTED_END"))])
def test_compiled_out_kinds_leave_every_buffer_bit_identical(ctx, paths, off, aa):
    mesh = load_mesh(SAMPLES / "plane.obj")
    detail = _encode(paths)
    # the same textures without the flags: an EXR from before them, every kind compiled in
    full = Detail(grid=detail.grid, data=detail.data, meta={k: v for k, v in detail.meta.items() if k not in FLAGS})
    got, d_got = _frames(ctx, mesh, detail, aa)
    want, d_want = _frames(ctx, mesh, full, aa)
    assert all(d_got[d] == 0 for d in off) and all(d_want[d] == 1 for d in FLAGS.values())
    assert any((w[1][..., 2] >= 0).any() for w in want)  # some pixel shows a feature
    for g, w in zip(got, want, strict=True):
        for a, b in zip(g, w, strict=True):
            np.testing.assert_array_equal(a, b)
