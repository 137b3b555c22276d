"""``--aa``'s resolve runs only where the view's outline edges are (``render/outline.py``): boundary and
UV-seam edges in index space and silhouettes, marked in a depth buffer; elsewhere the shaded pixels are
copied. The edges, their quads, and the frames against the resolve run over every pixel."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.render.camera import orbit_camera
from path_detail.render.mesh import load_mesh
from path_detail.render.outline import MARK_RADIUS, edge_quads, mesh_edges, outline_edges, section_quads
from path_detail.render.renderer import Renderer, RenderOptions

from helpers import SAMPLES

LIGHT = (60.0, 50.0)


def test_mesh_edges_of_two_triangles():
    # a square of two triangles: four boundary edges and the shared diagonal
    e = mesh_edges(np.array([[0, 1, 2], [0, 2, 3]]))
    pairs = {tuple(p): tuple(f) for p, f in zip(e.pairs.tolist(), e.faces.tolist(), strict=True)}
    assert set(pairs) == {(0, 1), (1, 2), (2, 3), (0, 3), (0, 2)}
    assert sorted(pairs[(0, 2)]) == [0, 1] and all(f[1] == -1 for p, f in pairs.items() if p != (0, 2))
    assert not e.many.any()
    assert mesh_edges(np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])).many.sum() == 1  # a fin: three faces


def test_outline_edges_are_silhouettes_and_boundaries():
    # a closed tetrahedron seen from far along +z: its silhouette, never an edge between two faces that
    # both face the eye or both face away
    p = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, -0.5], [-0.5, 0.9, -0.5], [-0.5, -0.9, -0.5]])
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    e = mesh_edges(f)
    out = {tuple(x) for x in outline_edges(p, f, e, np.array([0.0, 0.0, 10.0])).tolist()}
    assert out == {(1, 2), (2, 3), (1, 3)}  # the rim around the apex's three faces
    # an open square: its four borders whatever the view
    sq = np.array([[0, 1, 2], [0, 2, 3]])
    q = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    assert len(outline_edges(q, sq, mesh_edges(sq), np.array([0.3, 0.2, 5.0]))) == 4


def test_edge_quads_widen_the_edge_and_clip_at_the_near_plane():
    size = (100, 80)
    vp = np.eye(4)  # clip = world: NDC x, y in [-1, 1], w = 1
    quads = edge_quads(np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]), np.array([[0, 1]]), vp, size)
    assert quads.shape == (6, 2)
    px = (quads + 1.0) * 0.5 * np.array(size)
    # widened by MARK_RADIUS pixels across and along the edge's 50 pixels
    assert np.isclose(px[:, 1].min(), 40 - MARK_RADIUS) and np.isclose(px[:, 1].max(), 40 + MARK_RADIUS)
    assert np.isclose(px[:, 0].min(), 25 - MARK_RADIUS) and np.isclose(px[:, 0].max(), 75 + MARK_RADIUS)
    # an edge with an end behind the near plane (z < -w) keeps its part in front, finitely
    persp = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, -1.0, -0.2], [0, 0, -1.0, 0]])  # near 0.1
    q = edge_quads(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 5.0]]), np.array([[0, 1]]), persp, size)
    assert q.shape == (6, 2) and np.isfinite(q).all()
    behind = edge_quads(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 5.0]]), np.array([[0, 1]]), persp, size)
    assert behind.shape == (0, 2)


def test_section_quads_follow_where_the_far_plane_cuts_the_mesh():
    # one triangle straddling the far plane of a perspective (near 0.1, far 1): the cut is one segment
    near, far = 0.1, 1.0
    persp = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0],
                      [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)], [0, 0, -1.0, 0]])
    tri = np.array([[-0.2, 0.0, -0.5], [0.2, 0.0, -0.5], [0.0, 0.3, -2.0]])
    q = section_quads(tri, np.array([[0, 1, 2]]), persp, (64, 64))
    assert q.shape == (6, 2) and np.isfinite(q).all()
    # the cut's ends lie on the far plane (eye depth 1): y = 0.3 * (1 - 0.5) / 1.5 = 0.1, x = +-0.2 * 2/3
    y = (q[:, 1].min() + q[:, 1].max()) / 2
    assert np.isclose(y, 0.1, atol=1e-6)
    inside = np.array([[-0.2, 0.0, -0.5], [0.2, 0.0, -0.5], [0.0, 0.3, -0.8]])
    assert section_quads(inside, np.array([[0, 1, 2]]), persp, (64, 64)).shape == (0, 2)


def _frames(ctx, mesh, view, size=(48, 48), camera=None):
    """The frame, and the same with the resolve run over every pixel (a mark over the whole window)."""
    cam = camera or orbit_camera(mesh.centre, mesh.radius, view, 35.0, size)
    r = Renderer(mesh, size, None, RenderOptions(aa=True), ctx=ctx)
    marked = r.render(cam, LIGHT)
    outline_pixels = r._mark_vertices
    scene = r.set_scene

    def everywhere(*args, **kwargs):
        scene(*args, **kwargs)
        whole = np.array([[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]], dtype="f4")
        r._mark_vbo.write(whole.tobytes())
        r._mark_vertices = 6

    r.set_scene = everywhere
    full = r.render(cam, LIGHT)
    r.release()
    return marked, full, outline_pixels


@pytest.mark.parametrize("model,view", [("plane", (30.0, 35.0, 2.0)), ("sphere", (30.0, 35.0, 3.0)),
                                        ("cylinder", (100.0, 20.0, 2.0)), ("rounded_box", (30.0, 40.0, 3.0))])
def test_the_resolve_over_the_outline_gives_the_full_resolve(ctx, model, view):
    """Bit for bit on these views (the plane's borders, the sphere's silhouette and seam, the cylinder's
    seam and rims, the box's chart edges): every pixel the resolve changes lies on an outline edge."""
    mesh = load_mesh(SAMPLES / f"{model}.obj")
    marked, full, vertices = _frames(ctx, mesh, view)
    assert vertices > 0
    for name in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(marked, name), getattr(full, name), err_msg=name)
    partial = (marked.color[..., 3] > 0) & (marked.color[..., 3] < 1)
    assert partial.sum() > 20  # the outline is resolved


def test_without_the_marks_the_outline_is_not_resolved(ctx):
    """The marks are what lets the resolve run: with none, the outline keeps point-sampled coverage."""
    mesh = load_mesh(SAMPLES / "sphere.obj")
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 3.0), 35.0, (48, 48))
    r = Renderer(mesh, (48, 48), None, RenderOptions(aa=True), ctx=ctx)
    scene = r.set_scene

    def unmarked(*args, **kwargs):
        scene(*args, **kwargs)
        r._mark_vertices = 0

    r.set_scene = unmarked
    f = r.render(cam, LIGHT)
    r.release()
    assert set(np.unique(f.color[..., 3])) <= {0.0, 1.0}


def test_a_camera_plane_cutting_the_mesh_is_an_outline_too(ctx):
    """A far plane that cuts the plane mesh draws its outline across faces, on no edge: marked as well."""
    from path_detail.render.camera import Camera

    mesh = load_mesh(SAMPLES / "plane.obj")
    orbit = orbit_camera(mesh.centre, mesh.radius, (90.0, 20.0, 1.5), 35.0, (48, 48))
    # the far plane just beyond the point looked at: it cuts the plane across the middle of the image
    far = 1.2 * float(np.linalg.norm(orbit.eye - orbit.target))  # (a cut that falls between pixel rows)
    cam = Camera(orbit.eye, orbit.target, orbit.fov, 48, 48, orbit.near, far)
    marked, full, _ = _frames(ctx, mesh, None, camera=cam)
    partial = (full.color[..., 3] > 0) & (full.color[..., 3] < 1)
    assert partial.sum() > 20
    for name in ("color", "hit", "normal", "tnormal"):
        np.testing.assert_array_equal(getattr(marked, name), getattr(full, name), err_msg=name)


def test_the_marks_buffer_grows_with_the_view(ctx):
    """A view with more outline quads than the marks' buffer holds grows it: the same frame."""
    mesh = load_mesh(SAMPLES / "sphere.obj")
    cam = orbit_camera(mesh.centre, mesh.radius, (30.0, 35.0, 3.0), 35.0, (48, 48))
    r = Renderer(mesh, (48, 48), None, RenderOptions(aa=True), ctx=ctx)
    first = r.render(cam, LIGHT)
    r._mark_vbo.orphan(48)  # room for one quad's first vertex pair
    again = r.render(cam, LIGHT)
    assert r._mark_vbo.size >= 6 * 8 * (r._mark_vertices // 6)
    r.release()
    np.testing.assert_array_equal(first.color, again.color)
