"""World-space paths (encode/worldpaths.py): 3D polylines on a mesh carried into its UV space."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from path_detail.cli import encode_cmd
from path_detail.encode import tolerances
from path_detail.encode import worldpaths as W
from path_detail.encode.kernel.curves import polyline_distance
from path_detail.encode.paths import InputError, Line, Quad
from path_detail.encode.solid import Solid

from helpers import SAMPLES, scene_doc

R_CYL = 0.35
H_CYL = 2 * math.pi * R_CYL
# a flat-bottomed groove: the depth at the centre does not depend on small lateral offsets
FLAT = {"points": [[-0.02, 0.0], [-0.012, -0.015], [0.012, -0.015], [0.02, 0.0]]}


@pytest.fixture(scope="module")
def cylinder() -> W.SurfaceMesh:
    return W.load_surface(SAMPLES / "cylinder.obj")


@pytest.fixture(scope="module")
def sphere() -> W.SurfaceMesh:
    return W.load_surface(SAMPLES / "sphere.obj")


def _doc(world, profiles=None, paths=()):
    doc = scene_doc(list(paths), profiles=profiles)
    doc["world_paths"] = world
    return doc


def _curve_points(path, n=64) -> np.ndarray:
    """Dense points (k, 2) along a validated PathModel."""
    cur = np.asarray(path.start)
    out = [cur[None]]
    t = np.linspace(0, 1, n)[1:, None]
    for s in path.segments:
        to = np.asarray(s.to)
        if isinstance(s, Line):
            out.append(cur + t * (to - cur))
        else:
            assert isinstance(s, Quad)
            c = np.asarray(s.ctrl)
            out.append((1 - t) ** 2 * cur + 2 * (1 - t) * t * c + t**2 * to)
        cur = to
    return np.vstack(out)


def _on_cylinder(angle, y):
    return [R_CYL * math.sin(angle), y, R_CYL * math.cos(angle)]


# --- the cylinder: a circle around it, and one on its side --------------------------------------------


def test_circle_around_cylinder_is_the_full_seam_to_seam_line(cylinder):
    """The cylinder's UVs wrap: u = 0 and u = 1 are one seam (at +Z). A horizontal circle around it crosses
    that seam once, so it comes out as one path from the seam to the seam with both ends open; in UV it
    is the whole line v = const, u from 0 to 1 (the full circle)."""
    y = 0.3
    angles = np.linspace(0, 2 * math.pi, 17)[:-1] + 0.2
    world = [{"id": "ring", "points3d": [_on_cylinder(a, y) for a in angles], "closed": True,
              "profile": "v", "width": 1.0, "depth": 1.0}]
    stats: dict = {}
    loaded = W.parse_world_scene(_doc(world), cylinder, stats=stats)
    assert stats["seam_splits"] == 1 and stats["pieces"] == 1
    (p,) = loaded.scene.paths
    assert p.caps == "none" and not p.closed
    pts = _curve_points(p)
    v_expected = (y + H_CYL / 2) / H_CYL
    # the cylinder's faces are vertical: following the surface keeps the height, so v is constant
    assert np.abs(pts[:, 1] - v_expected).max() < 1e-6
    us = sorted([p.start[0], p.segments[-1].to[0]])
    assert us[0] == pytest.approx(0.0, abs=1e-9) and us[1] == pytest.approx(1.0, abs=1e-9)
    # u runs monotonically around: the union is the full circle, no overlap
    du = np.diff(pts[:, 0])
    assert (du > -1e-9).all() or (du < 1e-9).all()
    # width: one texture unit is 2πr world units on this cylinder, in u and v alike
    assert p.width == pytest.approx(1.0 / H_CYL, rel=2e-3)


def test_circle_on_the_side_of_the_cylinder_stays_one_closed_path(cylinder):
    """A circle drawn on the cylinder's side, away from the seam, is one closed path in UV: a circle of
    radius rho / (2 pi r) around its centre's UV (the cylinder's UVs are an isometry up to scale)."""
    rho, centre_angle, yc = 0.3, math.pi, 0.1  # rho in world units along the surface
    phis = np.linspace(0, 2 * math.pi, 49)[:-1]
    pts = [_on_cylinder(centre_angle + rho * math.cos(f) / R_CYL, yc + rho * math.sin(f)) for f in phis]
    world = [{"points3d": pts, "closed": True, "profile": "v", "width": 0.5, "depth": 0.5}]
    loaded = W.parse_world_scene(_doc(world), cylinder)
    (p,) = loaded.scene.paths
    assert p.closed and p.caps == "both"
    centre = np.array([0.5, (yc + H_CYL / 2) / H_CYL])
    radius = np.linalg.norm(_curve_points(p) - centre, axis=1)
    # an inscribed 48-gon (0.2 % inside the circle) followed on a 48-sided prism, refit within 5e-4 UV
    assert np.abs(radius / (rho / H_CYL) - 1).max() < 0.006
    assert len(p.segments) < 48  # refit: fewer segments than the dense samples (and than the points)
    assert not loaded.warnings


def test_refit_stays_within_tolerance_with_few_segments():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 1, 400))
    t[0], t[-1] = 0.0, 1.0
    pts = np.stack([0.2 + 0.6 * t, 0.5 + 0.2 * np.sin(2 * math.pi * t)], axis=1)
    tol = 5e-4
    segs = W.fit_polyline(pts, tol)
    assert 2 <= len(segs) <= 30
    assert any(s["kind"] == "quad" for s in segs)

    class _P:
        start = tuple(pts[0])
        segments = [Line(**s) if s["kind"] == "line" else Quad(**s) for s in segs]

    curve = _curve_points(_P, n=200)
    assert polyline_distance(pts, curve).max() <= tol * 1.05
    assert polyline_distance(curve, pts).max() <= tol * 1.05
    assert np.allclose(curve[-1], pts[-1])


# --- the sphere: a path across its seam -----------------------------------------------------------------


def _equator(degrees, lat=0.0):
    c, s = math.cos(math.radians(lat)), math.sin(math.radians(lat))
    return [[0.5 * c * math.sin(math.radians(a)), 0.5 * s, 0.5 * c * math.cos(math.radians(a))] for a in degrees]


@pytest.mark.parametrize("lat", [0.0, 10.0])  # along the mesh's equator edges (seam vertex), and off them
def test_path_across_sphere_seam_is_split_with_open_ends_and_no_gap(sphere, lat):
    world = [{"id": "belt", "points3d": _equator([-40, -20, 0.5, 20, 40], lat), "profile": "flat",
              "width": 0.5, "depth": 1.0}]
    # (the faceted sphere bends the path a little: no extension past the seam here, see the oblique test)
    loaded = W.parse_world_scene(_doc(world, profiles={"flat": FLAT}), sphere, extend_seams=False)
    a, b = loaded.scene.paths
    assert (a.id, b.id) == ("belt/0", "belt/1")
    # the first piece runs from -40 deg (u = 8/9) to the seam at u = 1, the second from u = 0 onward
    assert a.start[0] == pytest.approx(1 - 40 / 360, abs=2e-4) and a.segments[-1].to[0] == pytest.approx(1.0)
    assert b.start[0] == pytest.approx(0.0, abs=1e-9) and b.segments[-1].to[0] == pytest.approx(40 / 360, abs=2e-4)
    assert a.segments[-1].to[1] == pytest.approx(b.start[1], abs=1e-9)  # the same seam point, both sides
    assert (a.caps, b.caps) == ("start", "end")  # capped at the real ends, open on the seam
    assert a.depth == pytest.approx(b.depth, rel=1e-3)

    solid = Solid.from_scene(loaded.scene)
    v = a.segments[-1].to[1]
    middle = solid.top(np.array([[0.95, v], [0.05, v]]))
    near_seam = solid.top(np.array([[u, v] for u in (0.9995, 0.99995, 0.00005, 0.0005)]))
    expected = -0.015 * a.depth
    assert middle == pytest.approx([expected] * 2, rel=2e-3)
    assert near_seam == pytest.approx([expected] * 4, rel=2e-3)  # no cap, no gap right at the seam
    # the real ends are capped: the groove closes there, within the profile's half-width
    extent = 0.02 * a.width
    assert solid.top(np.array([[a.start[0] - 0.9 * extent, v]]))[0] > 0.5 * expected
    assert solid.top(np.array([[a.start[0] - 1.1 * extent, v]]))[0] == 0.0
    # the seam ends are open: nothing of either piece reaches past the seam (out of its chart)
    past = np.array([[1.0 + 0.5 * extent, v], [-0.5 * extent, v]])
    assert (solid.top(past) == 0.0).all()
    # ... which a cap there would do: the same pieces with caps close the groove beyond the seam
    from path_detail.encode.paths import Scene

    capped = Scene.model_validate({**loaded.scene.model_dump(), "paths": [
        {**p.model_dump(), "caps": "both"} for p in loaded.scene.paths]})
    assert (Solid.from_scene(capped).top(past) < 0.5 * expected).all()


def test_sphere_scale_varies_toward_the_pole_warns(sphere):
    pts = [[0.5 * math.cos(math.radians(lat)) * math.sin(1.0), 0.5 * math.sin(math.radians(lat)),
            0.5 * math.cos(math.radians(lat)) * math.cos(1.0)] for lat in (0, 40, 85)]
    world = [{"id": "meridian", "points3d": pts, "profile": "v", "width": 0.01, "depth": 0.01}]
    loaded = W.parse_world_scene(_doc(world), sphere)
    assert any("meridian" in w and "UV scale varies" in w for w in loaded.warnings)


# --- errors and width conversion on the plane -------------------------------------------------------------


def test_point_off_the_surface_is_a_clear_error():
    doc = _doc([{"id": "lift", "points3d": [[0, 0, 0], [0.2, 0.001, 0], [0.4, 0.1, 0]], "profile": "v"}])
    with pytest.raises(InputError, match=r"world_paths\[0\] \('lift'\)\.points3d\[2\]: the point is 0\.1 from"):
        W.parse_world_scene(doc, SAMPLES / "plane.obj", source="doc.json")


@pytest.mark.parametrize(
    ("world", "match"),
    [
        ([{"points3d": [[0, 0, 0]], "profile": "v"}], r"world_paths\[0\]\.points3d: List should have at least 2"),
        ([{"points3d": [[0, 0, 0], [1, 0, 0]], "profile": "v", "width": -1}], r"world_paths\[0\]\.width"),
        ([{"points3d": [[0, 0, 0], [1, 0, 0]], "profile": "v", "space": "uv"}], r"world_paths\[0\]\.space"),
        ([{"points3d": [[0, 0, 0], [1, 0]], "profile": "v"}], r"world_paths\[0\]\.points3d\[1\]"),
        ([{"points3d": [[0, 0, 0], [1, 0, 0]], "profile": "nope"}], r"world_paths\[0\]\.profile: unknown profile"),
    ],
)
def test_bad_world_paths_name_their_location(world, match):
    with pytest.raises(InputError, match=match):
        W.parse_world_scene(_doc(world), SAMPLES / "plane.obj")


def test_world_paths_need_a_mesh():
    with pytest.raises(InputError, match="need the mesh"):
        W.parse_world_scene(_doc([{"points3d": [[0, 0, 0], [1, 0, 0]], "profile": "v"}]), None)


def test_width_on_the_plane_maps_to_the_expected_uv_width():
    """plane.obj is 2 x 2 world units over UV [0,1]^2: 2 world units per texture unit. The plane lies in
    XZ with u along +X and v along -Z."""
    world = [{"points3d": [[-0.5, 0.0, 0.2], [0.5, 0.0, 0.2]], "profile": "v", "width": 0.04, "depth": 0.03,
              "caps": "end"}]
    loaded = W.parse_world_scene(_doc(world), SAMPLES / "plane.obj")
    (p,) = loaded.scene.paths
    assert p.width == pytest.approx(0.02) and p.depth == pytest.approx(0.015)
    assert p.start == pytest.approx((0.25, 0.4)) and p.segments[-1].to == pytest.approx((0.75, 0.4))
    assert len(p.segments) == 1 and p.caps == "end"  # a straight line stays one line; caps carried over
    # in the reference solid the groove is the profile's half-width (0.02) times 0.02 wide each side
    solid = Solid.from_scene(loaded.scene)
    inside = solid.top(np.array([[0.5, 0.4 - 0.0003], [0.5, 0.4 + 0.0003]]))
    outside = solid.top(np.array([[0.5, 0.4 - 0.0005], [0.5, 0.4 + 0.0005]]))
    assert (inside < 0).all() and (outside == 0).all()


def test_texture_paths_pass_through_and_mesh_from_trimesh(tmp_path):
    """A document with only texture-space paths works with a mesh; a mesh built in memory works too."""
    doc = scene_doc([{"start": [0.1, 0.1], "segments": [{"kind": "line", "to": [0.9, 0.1]}], "profile": "v"}])
    path = tmp_path / "t.paths.json"
    path.write_text(json.dumps(doc))
    loaded = W.load_world_scene(path, SAMPLES / "plane.obj")
    assert len(loaded.scene.paths) == 1
    # a unit square in XY with UVs = XY (one texture unit per world unit), built in memory
    sq = W.SurfaceMesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]),
                       np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), source="square")
    doc["world_paths"] = [{"points3d": [[0.2, 0.5, 0.001], [0.8, 0.5, -0.001]], "profile": "v", "width": 0.5}]
    loaded = W.parse_world_scene(doc, sq)
    assert len(loaded.scene.paths) == 2 and loaded.scene.paths[1].width == pytest.approx(0.5)


def test_perturbation_is_cut_across_pieces(sphere):
    world = [{"points3d": _equator([-40, 0.5, 40]), "profile": "v", "width": 0.5,
              "perturbation": {"kind": "taper", "start": 1.0, "end": 0.0}}]
    a, b = W.parse_world_scene(_doc(world), sphere, extend_seams=False).scene.paths
    assert a.perturbation.start == pytest.approx(1.0) and b.perturbation.end == pytest.approx(0.0, abs=1e-9)
    assert a.perturbation.end == pytest.approx(b.perturbation.start) == pytest.approx(0.5, abs=0.01)


def test_sine_phase_is_continuous_across_the_seam(sphere):
    world = [{"points3d": _equator([-40, 0.5, 40]), "profile": "v", "width": 0.5,
              "perturbation": {"kind": "sine", "amplitude": 0.5, "period": 0.1, "phase": 0.3}}]
    a, b = W.parse_world_scene(_doc(world), sphere, extend_seams=False).scene.paths
    length_a = float(np.linalg.norm(_curve_points(a)[1:] - _curve_points(a)[:-1], axis=1).sum())
    end_a = 2 * math.pi * length_a / a.perturbation.period + a.perturbation.phase
    assert math.sin(end_a) == pytest.approx(math.sin(b.perturbation.phase), abs=1e-3)
    # the period is 0.1 world units: on the equator one texture unit of u is pi world units long
    assert a.perturbation.period == pytest.approx(0.1 / math.pi, rel=0.01)


def test_schema_knows_world_paths():
    jsonschema = pytest.importorskip("jsonschema")
    schema = W.json_schema()
    doc = _doc([{"points3d": [[0, 0, 0], [1, 0, 0]], "profile": "v", "perturbation": {"kind": "taper"}}])
    jsonschema.validate(doc, schema)
    doc["world_paths"][0]["space"] = "uv"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)


def test_cli_encode_with_mesh(tmp_path):
    doc = _doc([{"points3d": _equator([-30, 0.5, 30]), "profile": "v", "width": 0.5}])
    src = tmp_path / "belt.paths.json"
    src.write_text(json.dumps(doc))
    app = typer.Typer()
    encode_cmd.register(app)

    @app.command()
    def _other() -> None:
        pass

    rep = tmp_path / "r.json"
    res = CliRunner().invoke(app, ["encode", str(src), "--mesh", str(SAMPLES / "sphere.obj"), "--report", str(rep)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "belt.exr").is_file()
    report = json.loads(rep.read_text())
    assert report["world"]["pieces"] == 2 and report["paths"] == 2
    bad = tmp_path / "bad.paths.json"
    bad.write_text(json.dumps(_doc([{"points3d": [[0, 3, 0], [0, 0.5, 0]], "profile": "v"}])))
    res = CliRunner().invoke(app, ["encode", str(bad), "--mesh", str(SAMPLES / "sphere.obj")])
    assert res.exit_code == 2 and "points3d[0]" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(app, ["encode", str(src)])  # world paths without --mesh: one clear line
    assert res.exit_code == 2 and "need --mesh" in res.output


def _uv_to_world(surf: W.SurfaceMesh, uv: np.ndarray) -> list[np.ndarray]:
    """Every 3D point whose UV is ``uv`` (the faces whose UV triangle holds it)."""
    t = surf.uvs[surf.faces]  # (m, 3, 2)
    d1, d2, r = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], uv - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-14
    b1 = np.where(ok, (r[:, 0] * d2[:, 1] - d2[:, 0] * r[:, 1]) / np.where(ok, det, 1), -1)
    b2 = np.where(ok, (d1[:, 0] * r[:, 1] - r[:, 0] * d1[:, 1]) / np.where(ok, det, 1), -1)
    inside = ok & (b1 >= -1e-7) & (b2 >= -1e-7) & (b1 + b2 <= 1 + 1e-7)
    p = surf.positions[surf.faces]
    return [p[f, 0] + b1[f] * (p[f, 1] - p[f, 0]) + b2[f] * (p[f, 2] - p[f, 0]) for f in np.nonzero(inside)[0]]


def test_loop_over_an_xatlas_atlas_meets_itself_at_every_seam():
    """blob_nouv.obj has no UVs: xatlas cuts it into charts (as the renderer does). A closed loop around it
    crosses several; each piece runs seam to seam, open, and each piece's end is, on the model, exactly
    where the next piece starts (the same 3D point, read back through the two charts' UVs)."""
    surf = W.load_surface(SAMPLES / "blob_nouv.obj")
    assert surf.charts > 1
    ang = np.linspace(0, 2 * math.pi, 25)[:-1]
    pts, _, _, _ = surf.project(np.array([[0.5 * math.cos(a), 0.05, 0.5 * math.sin(a)] for a in ang]))
    world = [{"id": "loop", "points3d": pts.tolist(), "closed": True, "profile": "v", "width": 0.4}]
    stats: dict = {}
    paths = W.parse_world_scene(_doc(world), surf, stats=stats, extend_seams=False).scene.paths
    assert stats["seam_splits"] >= 2 and len(paths) == stats["seam_splits"]
    assert all(p.caps == "none" and not p.closed for p in paths)
    for p, q in zip(paths, paths[1:] + paths[:1], strict=True):
        end = _uv_to_world(surf, np.asarray(p.segments[-1].to))
        start = _uv_to_world(surf, np.asarray(q.start))
        assert end and start
        gap = min(np.linalg.norm(a - b) for a in end for b in start)
        assert gap < 1e-6 * surf.diagonal
    # with the extensions past oblique crossings (the default), each extended end lies in empty UV space
    # or its own chart, never in another chart
    stats = {}
    extended = W.parse_world_scene(_doc(world), surf, stats=stats).scene.paths
    assert len(extended) == len(paths) and stats["seam_extensions"] >= 1
    for p, e in zip(paths, extended, strict=True):
        for mine, theirs in ((p.start, e.start), (p.segments[-1].to, e.segments[-1].to)):
            if np.allclose(mine, theirs):
                continue
            assert np.linalg.norm(np.subtract(mine, theirs)) <= tolerances.WORLD_SEAM_EXTEND_MAX * 0.5 * e.width * 1.001


def test_oblique_seam_crossing_leaves_no_wedge(cylinder):
    """A helix crossing the cylinder's seam at 45 degrees in UV (v = u + c). An open end stops on its
    normal line, which is not the seam: carried past the seam by the half-width (tan 45 = 1), each piece
    covers its side of the seam across the whole width; without that, a wedge is missing on either side."""
    turns = np.linspace(-0.6, 0.6, 13)  # angle around the axis, radians: the seam is at 0
    pts = [_on_cylinder(a, a * R_CYL + 0.05) for a in turns]  # dy = r da: 45 degrees in UV
    world = [{"id": "helix", "points3d": pts, "profile": "flat", "width": 1.5, "depth": 1.0}]
    doc = _doc(world, profiles={"flat": FLAT})
    probe = []
    loaded = W.parse_world_scene(doc, cylinder)
    a, b = loaded.scene.paths
    r = 0.02 * a.width
    v0 = 0.5 + 0.05 / H_CYL  # the helix crosses the seam at height 0.05 (between two vertex rows)
    assert b.start[0] < 0 and a.segments[-1].to[0] > 1  # carried past u = 0 and u = 1
    for u in (0.9995, 0.0005):  # just either side of the seam, across the flat bottom (|lateral| < 0.6 r)
        probe += [[u, v0 + k * r * math.sqrt(2)] for k in np.linspace(-0.55, 0.55, 5)]
    probe = np.array(probe)
    expected = -0.015 * a.depth
    assert Solid.from_scene(loaded.scene).top(probe) == pytest.approx([expected] * len(probe), rel=2e-3)
    short = W.parse_world_scene(doc, cylinder, extend_seams=False).scene
    assert (Solid.from_scene(short).top(probe) > 0.5 * expected).any()  # the wedges
