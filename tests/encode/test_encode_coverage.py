"""Coverage is conservative and tight: hypothesis-generated scenes of lines and quadratics.

A cell within ``r`` (half-width + margin) of an element lists it; a cell farther than ``r`` plus the
encoder's chord bound for quadratics (5% of a cell) does not.
"""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from path_detail.encode.decode import decode
from path_detail.encode.encoder import encode_scene
from path_detail.encode.grid import rect_segment_distance
from path_detail.encode.kernel.curves import quad_point as bezier
from path_detail.encode.paths import parse_scene

coord = st.floats(-0.2, 1.2, allow_nan=False)
point = st.tuples(coord, coord)


@st.composite
def scenes(draw):
    n = draw(st.integers(0, 12))
    paths = []
    for _ in range(n):
        start = draw(point)
        if draw(st.booleans()):
            seg = {"kind": "line", "to": list(draw(point))}
        else:
            seg = {"kind": "quad", "ctrl": list(draw(point)), "to": list(draw(point))}
        paths.append({"start": list(start), "segments": [seg], "profile": "v", "caps": "none",
                      "width": draw(st.floats(0.2, 3.0))})
    grid = draw(st.integers(2, 24))
    margin = draw(st.sampled_from([0.0, 0.5, 1.0]))
    return {"format": "path-detail/paths", "version": 1,
            "profiles": {"v": {"points": [[-0.01, 0.0], [0.0, -0.01], [0.01, 0.0]]}},
            "paths": paths}, grid, margin


def _sample(p, quad, n=200):
    t = np.linspace(0.0, 1.0, n)
    return bezier(p, t) if quad else p[0] + t[:, None] * (p[2] - p[0])


#: a piece wholly outside the tile whose box reaches a cell it is not within reach of (found by CI's run)
_GRAZING = ({"format": "path-detail/paths", "version": 1,
             "profiles": {"v": {"points": [[-0.01, 0.0], [0.0, -0.01], [0.01, 0.0]]}},
             "paths": [{"start": [0.0, -0.125], "segments": [{"kind": "line", "to": [-0.125, 0.0]}],
                        "profile": "v", "caps": "none", "width": 1.0}]}, 2, 0.0)


@settings(max_examples=30, deadline=None)
@given(scenes())
@example(_GRAZING)
def test_every_touched_cell_lists_the_element_and_no_far_cell_does(case):
    doc, g, margin = case
    loaded = parse_scene(doc)
    res = encode_scene(loaded.scene, grid=g, margin_cells=margin)
    dec = decode(res.encoded)
    els = res.elements
    listed: dict[int, set[tuple[int, int]]] = {}
    for ij, cell in dec.cells.items():
        for e in cell.elements:
            listed.setdefault(e.id, set()).add(ij)
    cell_size = 1.0 / g
    ii, jj = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    x0, y0 = ii.ravel() * cell_size, jj.ravel() * cell_size
    for e in range(els.n):
        r = els.extent[e] + margin * cell_size
        pts = _sample(els.p[e], bool(els.quad[e]))
        step = float(np.max(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
        # distance of each cell rectangle to the sampled curve (an independent, brute-force measure)
        dx = np.maximum(np.maximum(x0[:, None] - pts[None, :, 0], 0), pts[None, :, 0] - (x0[:, None] + cell_size))
        dy = np.maximum(np.maximum(y0[:, None] - pts[None, :, 1], 0), pts[None, :, 1] - (y0[:, None] + cell_size))
        d = np.hypot(dx, dy).min(axis=1)
        got = listed.get(e, set())
        cells = list(zip(ii.ravel().tolist(), jj.ravel().tolist(), strict=True))
        must = {c for c, dd in zip(cells, d, strict=True) if dd + step / 2 < r - 1e-7}
        far = {c for c, dd in zip(cells, d, strict=True) if dd - step / 2 > r + 0.05 * cell_size + 1e-6}
        assert must <= got, f"element {e} missing from cells {sorted(must - got)[:5]}"
        # a relation (T junction, cap) lists its elements within its reach of the joint too (docs/format.md)
        for rel in els.relations:
            if e in (rel.a, rel.b):
                reach = max(rel.reach, els.extent[rel.a], els.extent[rel.b]) + margin * cell_size
                jx = np.maximum(np.maximum(x0 - rel.at[0], 0), rel.at[0] - (x0 + cell_size))
                jy = np.maximum(np.maximum(y0 - rel.at[1], 0), rel.at[1] - (y0 + cell_size))
                near_joint = np.hypot(jx, jy) <= reach + 1e-6
                far -= {c for c, ok in zip(cells, near_joint, strict=True) if ok}
        assert not (got & far), f"element {e} listed in far cells {sorted(got & far)[:5]}"


@settings(max_examples=200, deadline=None)
@given(st.floats(-1, 2), st.floats(-1, 2), st.floats(-1, 2), st.floats(-1, 2),
       st.floats(-1, 2), st.floats(-1, 2), st.floats(0.01, 1), st.floats(0.01, 1))
def test_rect_segment_distance_matches_brute_force(ax, ay, bx, by, x0, y0, w, h):
    a, b = np.array([[ax, ay]]), np.array([[bx, by]])
    got = rect_segment_distance(np.array([x0]), np.array([y0]), np.array([x0 + w]), np.array([y0 + h]), a, b)[0]
    t = np.linspace(0, 1, 4001)[:, None]
    pts = a + t * (b - a)
    dx = np.maximum(np.maximum(x0 - pts[:, 0], 0), pts[:, 0] - (x0 + w))
    dy = np.maximum(np.maximum(y0 - pts[:, 1], 0), pts[:, 1] - (y0 + h))
    brute = np.hypot(dx, dy).min()
    step = np.hypot(bx - ax, by - ay) / 4000
    assert got <= brute + 1e-9
    assert got >= brute - step - 1e-9
