from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from path_detail.render.mesh import InputError, from_trimesh, load_mesh

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _frames(m):
    t = m.tangents[:, :3].astype(np.float64)
    n = m.normals.astype(np.float64)
    b = np.cross(n, t) * m.tangents[:, 3:4]
    return t, b, n


@pytest.mark.parametrize("name", ["plane", "cylinder", "sphere", "blob_nouv"])
def test_frames_orthonormal(name):
    m = load_mesh(SAMPLES / f"{name}.obj")
    t, b, n = _frames(m)
    for v in (t, b, n):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)
    assert np.abs((t * n).sum(1)).max() < 1e-5
    assert np.abs((b * n).sum(1)).max() < 1e-5
    assert set(np.unique(m.tangents[:, 3])) <= {-1.0, 1.0}
    assert np.isfinite(m.interleaved()).all()


@pytest.mark.parametrize("name", ["plane", "cylinder", "sphere", "blob_nouv"])
def test_frames_follow_the_uvs(name):
    """Per triangle, T and B agree with dP/du and dP/dv (the UV derivatives), up to smoothing."""
    m = load_mesh(SAMPLES / f"{name}.obj")
    t, b, n = _frames(m)
    p, uv, f = m.positions.astype(np.float64), m.uvs.astype(np.float64), m.faces.astype(np.int64)
    e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-10
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2])[ok] / det[ok, None]
    dpdv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1])[ok] / det[ok, None]
    corner = f[ok, 0]
    cos_t = (t[corner] * dpdu).sum(1) / np.linalg.norm(dpdu, axis=1)
    cos_b = (b[corner] * dpdv).sum(1) / np.linalg.norm(dpdv, axis=1)
    # the median triangle agrees closely; none points backwards (handedness right everywhere)
    assert np.median(cos_t) > 0.99 and np.median(cos_b) > 0.99
    assert cos_t.min() > 0.0 and cos_b.min() > 0.0


def test_plane_frame_and_scale_exact():
    m = load_mesh(SAMPLES / "plane.obj")
    np.testing.assert_allclose(m.tangents, np.tile([1, 0, 0, 1], (len(m.tangents), 1)), atol=1e-6)
    t, b, n = _frames(m)
    np.testing.assert_allclose(b, np.tile([0, 0, -1], (len(b), 1)), atol=1e-6)  # v up = -Z
    np.testing.assert_allclose(m.uv_scale, 2.0, rtol=1e-5)  # 2 world units per texture unit
    np.testing.assert_allclose(m.curvature, 0.0, atol=1e-6)


def test_curvature_sphere_and_cylinder():
    s = load_mesh(SAMPLES / "sphere.obj")
    lat = np.abs(s.positions[:, 1]) < 0.4  # away from the poles
    np.testing.assert_allclose(np.median(s.curvature[lat], axis=0), [2.0, 2.0], rtol=0.03)
    c = load_mesh(SAMPLES / "cylinder.obj")
    inner = np.abs(c.positions[:, 1]) < 0.9
    np.testing.assert_allclose(np.median(c.curvature[inner, 0]), 1 / 0.35, rtol=0.03)
    assert np.abs(np.median(c.curvature[inner, 1])) < 0.05
    np.testing.assert_allclose(np.median(c.uv_scale[inner], axis=0), [2 * np.pi * 0.35] * 2, rtol=0.02)


def test_xatlas_for_a_mesh_without_uvs():
    m = load_mesh(SAMPLES / "blob_nouv.obj")
    assert m.uv_source == "xatlas"
    assert m.charts is not None and m.charts >= 1
    assert m.uvs.min() >= 0.0 and m.uvs.max() <= 1.0
    assert len(m.positions) >= 642  # the atlas splits seams, never drops vertices
    box = from_trimesh(trimesh.creation.box())
    assert box.uv_source == "xatlas" and box.charts >= 1


def test_material_from_mtl():
    m = load_mesh(SAMPLES / "plane.obj")
    assert m.material is not None
    np.testing.assert_allclose(m.material.diffuse, (0.7, 0.68, 0.64))
    assert m.material.shininess == 24.0


def test_bad_mesh_is_input_error(tmp_path):
    with pytest.raises(InputError, match="no such"):
        load_mesh(tmp_path / "missing.obj")
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(InputError):
        load_mesh(empty)
