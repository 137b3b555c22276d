"""One test per special geometry: the relation found and the priorities (q1/q2) stored in the cells."""

from __future__ import annotations

import numpy as np
import pytest

from path_detail.encode.decode import decode
from path_detail.encode.elements import CAP, CORNER, SIDE_BOTH, SIDE_LEFT, SIDE_RIGHT, TJUNCTION
from path_detail.encode.encoder import encode_scene
from path_detail.encode.pack import FLAG_CROSSING, FLAG_ISOLATED, FLAG_SPECIAL
from path_detail.encode.paths import parse_scene

from helpers import line_path, scene_doc


def _encode(paths, grid=20, **kw):
    res = encode_scene(parse_scene(scene_doc(paths, **kw)).scene, grid=grid)
    return res, decode(res.encoded)


def _cell_of(dec, uv):
    return dec.cells[(int(uv[0] * dec.nu), int(uv[1] * dec.nv))]


def _tags(cell):
    """{element id: (q1, q2)} and the list order."""
    return {e.id: (e.q1, e.q2) for e in cell.elements}, [e.id for e in cell.elements]


def _relation_between(cell, x, y):
    """The (side, kind, end) tags x holds toward y: through q2 if y follows x, q1 if it precedes (cyclic)."""
    ids = [e.id for e in cell.elements]
    n = len(ids)
    i = ids.index(x)
    out = []
    if ids[(i + 1) % n] == y:
        out.append(cell.elements[i].q2)
    if ids[i - 1] == y:
        out.append(cell.elements[i].q1)
    return [t for t in out if t[1]]


@pytest.mark.parametrize("turn,outer", [((0.7, 0.8), SIDE_RIGHT), ((0.7, 0.2), SIDE_LEFT)])
def test_corner_miter_priorities(turn, outer):
    res, dec = _encode([line_path((0.2, 0.5), (0.7, 0.5), turn, caps="none")])
    (rel,) = res.elements.relations
    assert rel.kind == CORNER and rel.a_side == rel.b_side == outer
    cell = _cell_of(dec, (0.7, 0.5))
    assert cell.flags & FLAG_SPECIAL
    assert _relation_between(cell, 0, 1) == [(outer, CORNER, 1)]  # at the end of the first element
    assert _relation_between(cell, 1, 0) == [(outer, CORNER, 0)]  # at the start of the second
    # every cell near the joint that lists one of them lists both (the shader needs the neighbour)
    for (i, j), c in dec.cells.items():
        ids = {e.id for e in c.elements}
        centre = np.array([(i + 0.5) / 20, (j + 0.5) / 20])
        if ids & {0, 1} and np.hypot(*(centre - (0.7, 0.5))) < 0.05:
            assert {0, 1} <= ids


def test_straight_continuation_is_not_a_corner():
    res, dec = _encode([line_path((0.2, 0.5), (0.5, 0.5), (0.8, 0.5), caps="none")])
    assert res.elements.relations == []
    assert _cell_of(dec, (0.5, 0.5)).flags & FLAG_SPECIAL == 0


def test_t_junction_priorities():
    through = line_path((0.1, 0.5), (0.9, 0.5), caps="none")
    ending = line_path((0.5, 0.1), (0.5, 0.5), caps="none")  # comes from below, ends on the through groove
    res, dec = _encode([through, ending])
    (rel,) = res.elements.relations
    assert rel.kind == TJUNCTION and rel.a == 1 and rel.a_end == 1 and rel.b == 0
    cell = _cell_of(dec, (0.5, 0.5))
    assert _relation_between(cell, 1, 0) == [(SIDE_BOTH, TJUNCTION, 1)]
    # the through groove prevails on its far side: the left of an eastward groove (the ending one is below)
    assert _relation_between(cell, 0, 1) == [(SIDE_LEFT, TJUNCTION, 0)]
    assert res.stats["t_junctions"] == 1 and res.stats["caps"] == 0


def test_t_junction_from_above_and_slightly_off_centre():
    through = line_path((0.1, 0.5), (0.9, 0.5), caps="none")
    ending = line_path((0.5, 0.9), (0.5, 0.5 + 0.004), caps="none")  # 0.004 < 0.25 * half-width 0.02
    res, _ = _encode([through, ending])
    (rel,) = res.elements.relations
    assert rel.kind == TJUNCTION and rel.b_side == SIDE_RIGHT


def test_end_beyond_the_t_tolerance_is_an_isolated_end():
    through = line_path((0.1, 0.5), (0.9, 0.5), caps="none")
    ending = line_path((0.5, 0.9), (0.5, 0.5 + 0.012))
    res, _ = _encode([through, ending])
    kinds = sorted(r.kind for r in res.elements.relations)
    assert kinds == [CAP, CAP]


def test_isolated_end_cap_element():
    res, dec = _encode([line_path((0.2, 0.5), (0.8, 0.5))])
    els = res.elements
    assert int(els.cap.sum()) == 2
    caps = [r for r in els.relations if r.kind == CAP]
    end_cap = next(r for r in caps if r.a_end == 1)
    c = end_cap.b
    # perpendicular through the end point, beyond the end on its left
    a, b = els.p[c][0], els.p[c][2]
    d = (b - a) / np.hypot(*(b - a))
    assert abs(d @ np.array([1.0, 0.0])) < 1e-12
    left = np.array([-d[1], d[0]])
    assert left @ np.array([1.0, 0.0]) > 0.99
    np.testing.assert_allclose(0.5 * (a + b), (0.8, 0.5))
    # the end profile Q: a vertical facet at 0 down to the centre depth, then the outer half of the V
    np.testing.assert_allclose(els.profiles[els.profile[c]], [[0, 0], [0, -0.015], [0.02, 0]])
    cell = _cell_of(dec, (0.8, 0.5))
    assert _relation_between(cell, 0, c) == [(SIDE_BOTH, CAP, 1)]
    assert _relation_between(cell, c, 0) == [(SIDE_LEFT, CAP, 0)]
    assert cell.flags & FLAG_SPECIAL and not cell.flags & FLAG_ISOLATED


def test_open_ends_have_no_cap():
    res, _ = _encode([line_path((0.2, 0.5), (0.8, 0.5), caps="start")])
    assert int(res.elements.cap.sum()) == 1 and res.stats["open_ends"] == 1


def test_x_crossing_has_no_priorities_but_is_flagged():
    res, dec = _encode([line_path((0.1, 0.1), (0.9, 0.9), caps="none"), line_path((0.1, 0.9), (0.9, 0.1), caps="none")])
    assert res.elements.relations == []
    cell = _cell_of(dec, (0.5, 0.5))
    assert cell.flags & FLAG_CROSSING and cell.count == 2
    assert all(e.q1 == (0, 0, 0) and e.q2 == (0, 0, 0) for e in cell.elements)
    assert res.encoded.meta["has_crossing"] == 1 and res.encoded.meta["has_special"] == 0


def test_parallel_grooves_in_one_cell():
    res, dec = _encode([line_path((0.1, 0.5), (0.9, 0.5), caps="none"),
                        line_path((0.1, 0.52), (0.9, 0.52), caps="none")], grid=10)
    cell = _cell_of(dec, (0.5, 0.5))
    assert cell.count == 2 and not cell.flags & FLAG_CROSSING and not cell.flags & FLAG_SPECIAL


def test_closed_path_of_two_quadratics_keeps_both_joints_in_one_cell():
    path = {"start": [0.45, 0.5], "segments": [{"kind": "quad", "ctrl": [0.5, 0.56], "to": [0.55, 0.5]},
                                               {"kind": "quad", "ctrl": [0.5, 0.44], "to": [0.45, 0.5]}],
            "profile": "v", "closed": True, "width": 0.1, "depth": 0.1}
    res, dec = _encode([path], grid=2)
    assert sorted(r.kind for r in res.elements.relations) == [CORNER, CORNER]
    cell = _cell_of(dec, (0.5, 0.5))
    assert [e.id for e in cell.elements] == [0, 1]
    assert {cell.elements[0].q1[1], cell.elements[0].q2[1]} == {CORNER}
    assert res.stats["unresolved_relations"] == 0


def test_square_path_corners_and_caps():
    res, _ = _encode([line_path((0.25, 0.35), (0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.4, 0.75))])
    assert res.stats["corners"] == 3 and res.stats["caps"] == 2


def test_crowded_cell_reports_unresolved_relations():
    # three grooves end on the same through element inside one cell
    through = line_path((0.0, 0.5), (1.0, 0.5), caps="none")
    ends = [line_path((0.4 + 0.1 * k, 0.9), (0.4 + 0.1 * k, 0.5), caps="none") for k in range(3)]
    res, dec = _encode([through, *ends], grid=1)
    assert res.stats["t_junctions"] == 3
    assert res.stats["unresolved_relations"] == 1
    assert dec.cells[(0, 0)].count == 4


def test_acute_corner_beyond_miter_limit_is_a_butt_join():
    res, _ = _encode([line_path((0.2, 0.5), (0.8, 0.5), (0.2, 0.52), caps="none")])
    assert res.elements.relations == [] and res.stats["butt_joins"] == 1
