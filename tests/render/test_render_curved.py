"""Detail on curved meshes (cylinder, sphere, an xatlas-parametrized blob) with curvature tracking."""

from __future__ import annotations

import numpy as np
import pytest
from test_render_detail import SAMPLES

from path_detail.render.camera import orbit_camera
from path_detail.render.detail import find_sidecar, load_detail
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions


def _render(ctx, model, view, size=48, **kw):
    mesh = load_mesh(SAMPLES / f"{model}.obj")
    detail = load_detail(find_sidecar(mesh.source))
    cam = orbit_camera(mesh.centre, mesh.radius, view, 35.0, (size, size))
    r = Renderer(mesh, (size, size), detail, RenderOptions(**kw), ctx=ctx)
    frame = r.render(cam, (60.0, 40.0))
    defines = r.defines
    r.release()
    return frame, defines


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("PATH_DETAIL_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.mark.parametrize("model,view", [("cylinder", (20.0, 10.0, 2.5)), ("sphere", (200.0, 20.0, 2.5)),
                                        ("sphere", (0.0, 89.0, 2.5)), ("cylinder", (0.0, 90.0, 2.5)),
                                        ("blob_nouv", (30.0, 30.0, 2.5))])
def test_curved_meshes_render_their_detail(ctx, model, view):
    frame, defines = _render(ctx, model, view)
    assert defines["VARIANT_CURVED"] == 1 and defines["HAS_DETAIL"] == 1
    for a in (frame.color, frame.hit, frame.normal, frame.tnormal):
        assert np.isfinite(a).all()
    covered = frame.hit[..., 3] > 0
    assert covered.sum() > 0.2 * covered.size
    assert (frame.hit[..., 2][covered] >= 0).any(), "no feature visible"
    n = frame.normal[..., :3][covered]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-4)


def test_curvature_tracking_matters_only_away_from_the_centre(ctx):
    """Facing the cylinder, rays near its axis barely feel the curvature; flat and curved agree there."""
    curved, _ = _render(ctx, "cylinder", (0.0, 0.0, 2.2), size=64)
    flat, d = _render(ctx, "cylinder", (0.0, 0.0, 2.2), size=64, curved=False)
    assert d["VARIANT_CURVED"] == 0
    both = (curved.hit[..., 3] > 0) & (flat.hit[..., 3] > 0)
    centre = np.zeros_like(both)
    centre[:, 24:40] = True
    same = curved.hit[..., 2][both & centre] == flat.hit[..., 2][both & centre]
    assert same.mean() > 0.97
    dh = np.abs(curved.hit[..., 0] - flat.hit[..., 0])[both & centre]
    assert np.median(dh) < 1e-4
