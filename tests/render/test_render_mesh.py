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


@pytest.mark.parametrize("name", ["sphere", "cylinder"])
def test_the_files_normals_are_kept_across_uv_seams(name):
    """The OBJ's own normals, not ones recomputed from the faces: split along the UV seam, those tilt each
    side's copy of a seam vertex towards its own faces, which creases the shading down the seam."""
    m = load_mesh(SAMPLES / f"{name}.obj")
    p, n = m.positions.astype(np.float64), m.normals.astype(np.float64)
    exact = p * [1.0, 0.0, 1.0] if name == "cylinder" else p
    side = np.abs(p[:, 1]) < (0.9 if name == "cylinder" else 0.45)  # (the cylinder's caps and rims apart)
    expect = exact[side] / np.linalg.norm(exact[side], axis=1, keepdims=True)
    np.testing.assert_allclose(n[side], expect, atol=2e-6)
    # the copies of every seam vertex (the same position, other UVs) share one normal
    key = np.round(p, 5)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    seam = (counts[inverse] > 1) & side
    assert seam.sum() >= 10
    for v in np.flatnonzero(seam):
        twins = np.flatnonzero(inverse == inverse[v])
        np.testing.assert_allclose(n[twins], np.repeat(n[v:v + 1], len(twins), 0), atol=1e-6)


def test_a_scene_nodes_transform_turns_the_files_normals_and_bad_ones_fall_back(tmp_path):
    """A glTF node's rotation reaches the normals as it does the positions; a normal of no length in the
    file is replaced by the faces' own."""
    sphere = trimesh.load(SAMPLES / "sphere.obj", process=False)
    normals = np.asarray(sphere.vertex_normals).copy()
    turn = trimesh.transformations.rotation_matrix(0.6, [0.0, 0.0, 1.0])
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.Trimesh(sphere.vertices, sphere.faces, vertex_normals=normals,
                                       visual=sphere.visual, process=False), transform=turn)
    path = tmp_path / "turned.glb"
    scene.export(path)
    m = load_mesh(path)
    np.testing.assert_allclose(m.normals, normals @ turn[:3, :3].T, atol=1e-5)
    bad = normals.copy()
    bad[5] = 0.0
    flat = from_trimesh(trimesh.Trimesh(sphere.vertices, sphere.faces, vertex_normals=bad, process=False),
                        uv=np.asarray(sphere.visual.uv))
    assert np.isfinite(flat.normals).all()
    assert float(flat.normals[5] @ normals[5]) > 0.98  # the faces' normal there, close to the file's true one
    np.testing.assert_allclose(np.delete(flat.normals, 5, 0), np.delete(normals, 5, 0), atol=1e-6)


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


# --- any surface file trimesh or pyvista reads ------------------------------------------------------------


def _plane_polydata(uv_name: str | None = "Texture Coordinates", active: bool = True):
    """samples/plane.obj as a pyvista PolyData: the same points, triangles, normals and (optionally) UVs."""
    import pyvista as pv

    tm = trimesh.load_mesh(SAMPLES / "plane.obj", process=False)
    faces = np.hstack([np.full((len(tm.faces), 1), 3), tm.faces]).ravel()
    poly = pv.PolyData(np.asarray(tm.vertices, dtype=np.float64), faces)
    poly.point_data["Normals"] = np.asarray(tm.vertex_normals, dtype=np.float64)
    poly.point_data.active_normals_name = "Normals"
    if uv_name is not None:
        uv = np.asarray(tm.visual.uv, dtype=np.float64)
        if active:
            poly.active_texture_coordinates = uv
            poly.point_data.active_texture_coordinates_name = uv_name
        else:
            poly.point_data[uv_name] = uv
    return poly


@pytest.mark.parametrize(("name", "uv_name", "active"), [
    ("plane.vtk", "Texture Coordinates", True),   # legacy VTK, active texture coordinates (globe.vtk's layout)
    ("plane.vtp", "Texture Coordinates", False),  # XML PolyData, only a point array named so
    ("plane_uv.vtp", "UV", False),
])
def test_vtk_files_keep_their_texture_coordinates(tmp_path, name, uv_name, active):
    import pyvista as pv

    path = tmp_path / name
    _plane_polydata(uv_name, active).save(path)
    if not active:
        assert pv.read(path).active_texture_coordinates is None  # found by its name, not as the active array
    ref, got = load_mesh(SAMPLES / "plane.obj"), load_mesh(path)
    assert got.uv_source == "file" and got.charts is None and got.material is None
    np.testing.assert_array_equal(got.faces, ref.faces)
    np.testing.assert_allclose(got.positions, ref.positions, atol=1e-6)
    np.testing.assert_allclose(got.uvs, ref.uvs, atol=1e-6)
    np.testing.assert_allclose(got.normals, ref.normals, atol=1e-6)
    np.testing.assert_allclose(got.tangents, ref.tangents, atol=1e-5)


@pytest.mark.parametrize("name", ["sphere.stl", "sphere.vtp", "quads.vtk"])
def test_files_without_uvs_get_xatlas_and_polygons_are_triangulated(tmp_path, name):
    import pyvista as pv

    mesh = pv.Sphere(theta_resolution=12, phi_resolution=8)
    if name == "quads.vtk":
        plane = pv.Plane(i_resolution=3, j_resolution=2)  # 6 quads
        mesh = pv.PolyData(plane.points, plane.faces)  # without its texture coordinates
    mesh.save(tmp_path / name)
    m = load_mesh(tmp_path / name)
    assert m.uv_source == "xatlas" and m.charts >= 1
    assert m.uvs.min() >= 0.0 and m.uvs.max() <= 1.0
    if name == "quads.vtk":
        assert len(m.faces) == 12
    else:
        assert len(m.faces) == mesh.n_cells


def _non_surfaces(tmp_path):
    import pyvista as pv

    grid = pv.ImageData(dimensions=(3, 3, 3))
    grid.cast_to_unstructured_grid().save(tmp_path / "volume.vtu")
    grid.save(tmp_path / "volume.vti")
    pv.PolyData(np.random.default_rng(1).random((20, 3))).save(tmp_path / "cloud.vtp")
    trimesh.PointCloud(np.random.default_rng(2).random((20, 3))).export(tmp_path / "cloud.ply")
    pv.MultipleLines(points=[[0, 0, 0], [1, 0, 0], [1, 1, 0]]).save(tmp_path / "lines.vtk")
    (tmp_path / "garbage.vtk").write_bytes(np.random.default_rng(3).bytes(400))
    return {"volume.vtu": "volume mesh", "volume.vti": "volume mesh", "cloud.vtp": "point cloud",
            "cloud.ply": "point cloud", "lines.vtk": "only lines", "garbage.vtk": "cannot read mesh"}


def test_volumes_point_clouds_and_lines_are_refused_in_one_line(tmp_path):
    for name, says in _non_surfaces(tmp_path).items():
        with pytest.raises(InputError, match=says) as err:
            load_mesh(tmp_path / name)
        assert "\n" not in str(err.value) and name in str(err.value)


@pytest.mark.parametrize("name", ["volume.vtu", "cloud.vtp", "lines.vtk"])
def test_render_refuses_them_with_exit_2_and_one_line(tmp_path, name):
    import subprocess
    import sys

    says = _non_surfaces(tmp_path)[name]
    out = tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "path_detail.cli.main", "render", str(tmp_path / name),
                           "-o", str(out), "--size", "16x16"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and says in lines[0], proc.stderr
    assert not out.exists()


def test_world_paths_carry_onto_a_vtk_mesh_as_onto_the_obj(tmp_path):
    """encode --mesh reads meshes through the same reader: a .vtk copy of the plane gives the same paths."""
    from path_detail.encode.worldpaths import parse_world_scene

    _plane_polydata().save(tmp_path / "plane.vtk")
    doc = {"format": "path-detail/paths", "version": 1, "paths": [],
           "profiles": {"v": {"points": [[-0.5, 0.0], [0.0, -0.5], [0.5, 0.0]]}},
           "world_paths": [{"points3d": [[-0.6, 0.0, 0.3], [0.2, 0.0, -0.1], [0.7, 0.0, 0.5]], "profile": "v",
                            "width": 0.03, "depth": 0.01}]}
    a = parse_world_scene(doc, SAMPLES / "plane.obj").scene
    b = parse_world_scene(doc, tmp_path / "plane.vtk").scene
    assert len(a.paths) == len(b.paths) == 1
    assert a.paths[0].model_dump() == b.paths[0].model_dump()


def test_a_render_after_a_pyvista_read_gives_the_same_pixels(ctx, tmp_path):
    """VTK only disturbs the GL context when it renders (DESIGN.md); reading must not: the same plane read
    by trimesh and by pyvista renders the same pixels, and so does the trimesh one rendered again after."""
    from path_detail.render.camera import orbit_camera
    from path_detail.render.detail import load_detail
    from path_detail.render.renderer import Renderer

    detail = load_detail(SAMPLES / "plane.paths.json")

    def render(mesh):
        cam = orbit_camera(mesh.centre, mesh.radius, (25.0, 45.0, 1.4), 35.0, (48, 48))
        r = Renderer(mesh, (48, 48), detail, ctx=ctx)
        try:
            return r.render(cam, (60.0, 45.0)).color
        finally:
            r.release()

    obj = load_mesh(SAMPLES / "plane.obj")
    before = render(obj)
    _plane_polydata().save(tmp_path / "plane.vtk")
    vtk_mesh = load_mesh(tmp_path / "plane.vtk")
    from_vtk = render(vtk_mesh)
    after = render(obj)
    assert before[..., :3].std() > 0.01  # a real picture, not a blank frame
    np.testing.assert_array_equal(after, before)
    np.testing.assert_allclose(from_vtk, before, atol=1e-4)


def test_the_rounded_box_sidecar_is_its_world_paths_carried_onto_it():
    """samples/rounded_box.paths.json is what encode --mesh makes of samples/rounded_box.world.json (so the
    sample cannot drift from its 3D source), and its pieces cross every chart they should."""
    import json

    from path_detail.encode.paths import parse_scene
    from path_detail.encode.worldpaths import load_world_scene

    stats: dict = {}
    carried = load_world_scene(SAMPLES / "rounded_box.world.json", SAMPLES / "rounded_box.obj", stats=stats).scene
    sidecar = parse_scene(json.loads((SAMPLES / "rounded_box.paths.json").read_text())).scene
    assert stats["world_paths"] == 4 and stats["seam_splits"] == 12
    assert [p.id for p in carried.paths] == [p.id for p in sidecar.paths]
    for a, b in zip(carried.paths, sidecar.paths, strict=True):
        np.testing.assert_allclose(a.start, b.start, atol=2e-6)
        assert len(a.segments) == len(b.segments)
        np.testing.assert_allclose(a.width, b.width, atol=1e-6)  # the sidecar keeps 6 decimals
    # a piece in each of the four side charts for each band: columns of the 3 x 2 layout hold 2 faces each
    mesh = load_mesh(SAMPLES / "rounded_box.obj")
    assert mesh.uv_source == "file"
    charts = {(int(p.start[0] * 3), int(p.start[1] * 2)) for p in sidecar.paths if p.id.startswith("upper/")}
    assert len(charts) == 4
