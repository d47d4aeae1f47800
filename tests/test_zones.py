"""Zoned laminates (mdo/structure/zones.py): the zone field, its exact quadrature, the
layup rules and the [manufacturing] section of problem files (docs/plies.md)."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROBLEMS
from test_problem_errors import Edit, assert_one_line_error, edits, put, run_modes, shipped, write

from mdo.cli import EXIT_INPUT
from mdo.optimization.design import laminate_weight_vector
from mdo.problem import ProblemError, load_problem
from mdo.structure import levels
from mdo.structure.aircraft import Aircraft
from mdo.structure.basis import trial_space
from mdo.structure.laminate import Layer, ThicknessField
from mdo.structure.model import (
    StructuralModel,
    build_structural_model,
    nominal_parameters,
    parameter_layout,
)
from mdo.structure.modes import free_vibration
from mdo.structure.quadrature import EDGE_POINTS, graded_unit, trapezoid_quadrature
from mdo.structure.zones import (
    PlyRules,
    SizingGroup,
    ZonedField,
    ZoneGrid,
    field_breaks,
    footprints,
    pieces,
    rule_violations,
    tiling_error,
    zone_averages,
    zoned_layer,
)

IRREGULAR = ZoneGrid((0.0, 0.1, 0.35, 0.8, 1.0), (0.0, 0.2, 0.45, 0.7, 0.9, 1.0))

# --- the zone field ----------------------------------------------------------------------


def test_zone_basis_is_the_indicator_of_each_zone() -> None:
    field = ZonedField(IRREGULAR)
    rng = np.random.default_rng(1)
    xi, eta = rng.random(500), rng.random(500)
    E = field.basis(xi, eta)
    assert E.shape == (500, IRREGULAR.size)
    assert np.all(E.sum(axis=1) == 1.0) and set(np.unique(E)) == {0.0, 1.0}
    z = np.argmax(E, axis=1)
    row, col = np.divmod(z, IRREGULAR.columns)
    xb, eb = np.array(IRREGULAR.xi_breaks), np.array(IRREGULAR.eta_breaks)
    assert np.all((xb[col] <= xi) & (xi < xb[col + 1]))
    assert np.all((eb[row] <= eta) & (eta < eb[row + 1]))
    # the corners belong to the corner zones (half-open zones, the last one closed)
    corners = field.basis(np.array([0.0, 1.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0]))
    assert list(np.argmax(corners, axis=1)) == [0, 3, 16, 19]
    assert not np.any(field.basis_dxi(xi, eta))
    assert (field.degree_xi, field.degree_eta) == (0, 0)


def test_graded_unit_without_breaks_is_the_previous_rule() -> None:
    """No breaks: exactly the three-piece rule (edge strip, interior, strip) as before."""
    for order, low, high in ((9, 0.0, 0.0), (12, 0.1, 0.1), (7, 0.0, 0.15)):
        u, w = graded_unit(order, low, high)
        edge = EDGE_POINTS
        pieces_ = [(0.0, low, edge), (low, 1.0 - high, order), (1.0 - high, 1.0, edge)]
        ref_u, ref_w = [], []
        for a, b, n in pieces_:
            if b > a:
                g, gw = np.polynomial.legendre.leggauss(n)
                ref_u.append(a + (b - a) * 0.5 * (g + 1.0))
                ref_w.append((b - a) * 0.5 * gw)
        np.testing.assert_array_equal(u, np.concatenate(ref_u))
        np.testing.assert_array_equal(w, np.concatenate(ref_w))


def test_composite_rule_integrates_every_zone_exactly() -> None:
    """Gauss weights of the points inside each zone sum to its area (to rounding), so a
    piecewise-constant field and every polynomial on a zone integrate exactly."""
    ac = load_problem(PROBLEMS / "or1_plies.toml", {"ritz.terms": 32}).aircraft
    grid = ac.layers[4].field.grid
    quad = build_structural_model(ac).quadrature
    zone = grid.locate(quad.xi, quad.eta)
    per_zone = np.bincount(zone, weights=quad.weight, minlength=grid.size)
    np.testing.assert_allclose(per_zone, grid.areas(ac.planform).ravel(), rtol=1e-13)
    # x^3 y^2 over one zone: exact against the same integral with a rule 3 times finer
    z = 5
    f = np.where(zone == z, quad.x**3 * quad.y**2, 0.0)
    fine = trapezoid_quadrature(ac.planform, 40, 40, (0.0, 0.0), grid.breaks)
    zf = grid.locate(fine.xi, fine.eta)
    ref = np.sum(np.where(zf == z, fine.weight * fine.x**3 * fine.y**2, 0.0))
    assert np.sum(quad.weight * f) == pytest.approx(ref, rel=1e-13)


def test_breaks_of_the_layers_enter_the_quadrature() -> None:
    ac = load_problem(PROBLEMS / "or1_plies.toml", {"ritz.terms": 32}).aircraft
    assert field_breaks(ac.layers) == ((0.25, 0.5, 0.75), (0.25, 0.5, 0.75))
    smooth = load_problem(PROBLEMS / "or1_tailoring.toml", {"ritz.terms": 32}).aircraft
    assert field_breaks(smooth.layers) == ((), ())
    quad = build_structural_model(ac).quadrature
    # no Gauss point on a zone edge, and points on both sides of each
    for b in (0.25, 0.5, 0.75):
        assert np.min(np.abs(quad.xi - b)) > 1e-6 and np.min(np.abs(quad.eta - b)) > 1e-6


def test_zone_averages_keep_the_weight_of_each_zone() -> None:
    """The zoned laminate of a smooth field weighs what the field weighs, zone by zone."""
    ac = load_problem(PROBLEMS / "or1_tailoring.toml", {"ritz.terms": 32}).aircraft
    ctrl = np.array([[0.25, 0.1, 0.02, 0.01], [0.2, 0.05, 0.01, 0.01], [0.05, 0.02, 0.01, 0.005]])
    layer = Layer(ac.layers[4].material, ThicknessField(3, 2), ctrl, ac.layers[4].angle)
    avg = zone_averages(ac.planform, layer.field, layer.control, IRREGULAR)
    fine = trapezoid_quadrature(ac.planform, 30, 30, (0.0, 0.0), IRREGULAR.breaks)
    t = layer.field.basis(fine.xi, fine.eta) @ ctrl.ravel()
    zone = IRREGULAR.locate(fine.xi, fine.eta)
    integral = np.bincount(zone, weights=fine.weight * t, minlength=IRREGULAR.size)
    np.testing.assert_allclose(avg.ravel() * IRREGULAR.areas(ac.planform).ravel(), integral)
    zoned = zoned_layer(layer, IRREGULAR, ac.planform)
    w = []
    for lay in (layer, zoned):
        a = dataclasses.replace(ac, layers=(*ac.layers[:4], lay))
        m = build_structural_model(a)
        w.append(laminate_weight_vector(m, a.units.g) @ m.p0)
    assert w[1] == pytest.approx(w[0], rel=1e-12)


def _with_layer5(ac: Aircraft, field: ThicknessField | ZonedField, control: np.ndarray) -> Aircraft:
    """``ac`` with layer 5 replaced (its level rebuilt for the new field)."""
    layers = list(ac.layers)
    layers[4] = Layer(layers[4].material, field, control, layers[4].angle)
    out = dataclasses.replace(ac, layers=tuple(layers))
    i = levels.index_of(ac.planform, ac.ritz)
    return dataclasses.replace(out, ritz=levels.neighbour(ac.planform, out.layers, ac.ritz, i))


def _model_on(ac: Aircraft, breaks: tuple[tuple[float, ...], tuple[float, ...]]) -> StructuralModel:
    """The model of ``ac`` on its Gauss rule broken at ``breaks``."""
    pf, r = ac.planform, ac.ritz
    quad = trapezoid_quadrature(pf, *r.quadrature, r.edge_strips, breaks)
    space = trial_space(pf, r.basis, r.size, quad.xi, quad.eta, r.edge_layers)
    return StructuralModel(ac, quad, space, parameter_layout(ac), nominal_parameters(ac))


@pytest.mark.parametrize("name", ["or1", "an1"])
@pytest.mark.parametrize("grid", [ZoneGrid.uniform(4, 4), IRREGULAR], ids=["4x4", "irregular"])
def test_equal_counts_in_every_zone_are_the_smooth_constant_field(
    name: str, grid: ZoneGrid
) -> None:
    """Zones that all hold the same thickness give the frequencies of the constant
    Bernstein field (1e-10) on the same composite Gauss rule: the zone basis, the
    parameter layout and the assembly add nothing."""
    ac = load_problem(PROBLEMS / f"{name}.toml", {"ritz.terms": 32}).aircraft
    t = 6 * 0.0052
    smooth = _with_layer5(ac, ThicknessField(0, 0), np.array([[t]]))
    zoned = _with_layer5(ac, ZonedField(grid), np.full(grid.shape, t))
    a, b = _model_on(smooth, grid.breaks), _model_on(zoned, grid.breaks)
    ma, mb = a.evaluate(), b.evaluate()
    for key in ("M", "K", "Kc"):
        scale = np.max(np.abs(ma[key]))
        assert np.max(np.abs(ma[key] - mb[key])) <= 1e-13 * scale, key
    fa, fb = free_vibration(a), free_vibration(b)
    k = fa.rigid
    np.testing.assert_allclose(
        fb.frequencies_hz[k : k + 10], fa.frequencies_hz[k : k + 10], rtol=1e-10
    )


def test_equal_counts_on_the_models_own_rules() -> None:
    """The shipped 4 x 4 grid on OR1 with each model's own Gauss rule (the zoned one
    composite): the same frequencies to 1e-10, because the zone edges do not cut the
    edge-layer strip and both rules integrate the polynomial part exactly."""
    ac = load_problem(PROBLEMS / "or1.toml", {"ritz.terms": 32}).aircraft
    grid = ZoneGrid.uniform(4, 4)
    t = 6 * 0.0052
    fa = free_vibration(
        build_structural_model(_with_layer5(ac, ThicknessField(0, 0), np.array([[t]])))
    )
    fz = free_vibration(
        build_structural_model(_with_layer5(ac, ZonedField(grid), np.full(grid.shape, t)))
    )
    k = fa.rigid
    np.testing.assert_allclose(
        fz.frequencies_hz[k : k + 10], fa.frequencies_hz[k : k + 10], rtol=1e-10
    )


# --- zone grid and rules -----------------------------------------------------------------


def test_tiling_errors_name_what_is_uncovered() -> None:
    assert tiling_error([0.0, 0.5, 1.0]) is None
    assert "start at 0" in tiling_error([0.1, 0.5, 1.0])
    assert "end at 1" in tiling_error([0.0, 0.5, 0.9])
    assert "increase strictly" in tiling_error([0.0, 0.6, 0.5, 1.0])
    assert "increase strictly" in tiling_error([0.0, 0.5, 0.5, 1.0])
    assert "at least" in tiling_error([0.0])
    with pytest.raises(ValueError, match="eta_breaks must end at 1"):
        ZoneGrid((0.0, 1.0), (0.0, 0.5))


def test_adjacent_zones_and_the_directions_away_from_the_key() -> None:
    g = ZoneGrid.uniform(3, 3)
    assert len(g.adjacent()) == 12
    assert (0, 1) in g.adjacent() and (0, 3) in g.adjacent() and (2, 3) not in g.adjacent()
    away = g.away_from((1, 1))  # the centre zone: every edge points outward from it
    assert (4, 3) in away and (4, 5) in away and (4, 1) in away and (4, 7) in away
    assert (1, 0) in away and (3, 0) in away and (5, 8) in away and (7, 8) in away


def _rules(**kw: Any) -> PlyRules:
    groups = (SizingGroup((5,), 0.005, 1, 10, "g1"), SizingGroup((2, 3), 0.005, 2, 6, "g2"))
    return PlyRules(ZoneGrid.uniform(2, 3), groups, **kw)


def test_each_rule_is_detected() -> None:
    ok = {5: np.array([[6, 4, 2], [4, 3, 1]]), 2: np.full((2, 3), 2), 3: np.full((2, 3), 2)}
    base = {"balance": ((2, 3),), "max_drop": 2, "continuity": "monotone", "key_zone": (0, 0)}
    assert rule_violations(_rules(**base), ok) == []

    def broken(change: dict, **rules: Any) -> list[str]:
        counts = {**copy.deepcopy(ok), **change}
        return rule_violations(_rules(**{**base, **rules}), counts)

    assert "outside [1, 10]" in broken({5: ok[5] * 0 + 11})[0]
    assert "outside [2, 6]" in broken({2: np.full((2, 3), 1), 3: np.full((2, 3), 1)})[0]
    assert "not integers" in broken({5: ok[5] + 0.5})[0]
    assert any("balance pair (2, 3)" in v for v in broken({3: np.full((2, 3), 3)}))
    steep = np.array([[6, 3, 2], [4, 3, 1]])  # 3 plies end between R1C1 and R1C2
    assert broken({5: steep}) == ["3 plies end between zones R1C1 and R1C2 (max_drop 2)"]
    assert broken({5: steep}, max_drop=3) == []
    bump = np.array([[6, 4, 2], [4, 3, 3]])  # R2C3 thicker than R2C2, nearer the key
    assert any("continuity monotone" in v for v in broken({5: bump}))
    assert broken({5: bump}, continuity="nested") == []
    # the drop counts every sized layer: the balance pair's step counts twice
    pair = np.array([[3, 2, 2], [2, 2, 2]])
    both = broken({2: pair, 3: pair}, max_drop=2, continuity="nested")
    assert "4 plies end between zones R1C1 and R1C2" in both[0]


def test_counts_read_as_nested_plies() -> None:
    n = np.array([[3, 1, 2], [1, 1, 0]])
    masks = footprints(n)
    assert len(masks) == 3
    np.testing.assert_array_equal(masks[0], n >= 1)
    np.testing.assert_array_equal(masks[2], n >= 3)
    assert sum(m.astype(int) for m in masks).tolist() == n.tolist()  # the plies add up
    assert [pieces(m) for m in masks] == [1, 2, 1]  # ply 2: zones R1C1 and R1C3 apart


def test_monotone_counts_give_one_piece_per_ply() -> None:
    """Non-increasing along rows and columns away from the key zone: every ply is one
    connected piece (random fields made monotone by running minima)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        R, C = rng.integers(1, 6, size=2)
        key = (int(rng.integers(R)), int(rng.integers(C)))
        n = rng.integers(0, 9, size=(R, C))
        grid = ZoneGrid.uniform(int(R), int(C))
        for _ in range(R * C):  # lower every zone to its neighbour nearer the key
            for a, b in grid.away_from(key):
                ia, ib = np.unravel_index(a, n.shape), np.unravel_index(b, n.shape)
                n[ib] = min(n[ib], n[ia])
        rules = PlyRules(grid, (SizingGroup((1,), 1.0, 0, 9),), continuity="monotone", key_zone=key)
        assert rule_violations(rules, {1: n}) == []
        assert all(pieces(m) == 1 for m in footprints(n) if m.any())


# --- [manufacturing] in problem files ----------------------------------------------------


def test_shipped_plies_problem_is_zoned() -> None:
    problem = load_problem(PROBLEMS / "or1_plies.toml")
    rules = problem.manufacturing
    assert rules.grid.size >= 12 and rules.layers == [5]
    layer = problem.aircraft.layers[4]
    assert isinstance(layer.field, ZonedField) and layer.control.shape == rules.grid.shape
    assert all(isinstance(lay.field, ThicknessField) for lay in problem.aircraft.layers[:4])
    assert rules.groups[0].ply_thickness == 0.0052
    assert load_problem(PROBLEMS / "or1_tailoring.toml").manufacturing is None


def test_break_lists_and_balance_pairs_load(tmp_path: Path) -> None:
    data = shipped("or1_plies")
    m = data["manufacturing"]
    m["zones"] = {"span_breaks": [0.0, 0.3, 0.6, 1.0], "chord_breaks": [0.0, 0.2, 0.5, 1.0]}
    m["groups"].append({"layers": [2], "min_plies": 2, "max_plies": 12})
    m["groups"].append({"layers": [3], "min_plies": 4, "max_plies": 20})
    m["balance"] = [[2, 3]]
    rules = load_problem(write(tmp_path, "ok", data)).manufacturing
    assert rules.grid.xi_breaks == (0.0, 0.2, 0.5, 1.0) and rules.grid.rows == 3
    # the pair's groups merge: one count per zone, the tighter bounds
    (pair,) = [g for g in rules.groups if 2 in g.layers]
    assert (pair.layers, pair.min_plies, pair.max_plies) == ((2, 3), 4, 12)


M = "manufacturing"
BAD_MANUFACTURING = [
    (
        "ply-thickness-zero",
        put(f"{M}.ply_thickness.GE", 0.0),
        f"{M}.ply_thickness.GE",
        "greater than 0",
    ),
    (
        "ply-thickness-negative",
        put(f"{M}.ply_thickness.GE", -0.005),
        f"{M}.ply_thickness.GE",
        "greater than 0",
    ),
    (
        "ply-thickness-unknown-material",
        put(f"{M}.ply_thickness.T300", 0.005),
        f"{M}.ply_thickness.T300",
        "unknown material",
    ),
    (
        "zones-start-above-0",
        put(f"{M}.zones", {"rows": 4, "chord_breaks": [0.1, 0.5, 1.0]}),
        f"{M}.zones.chord_breaks",
        "do not tile the planform",
    ),
    (
        "zones-stop-below-1",
        put(f"{M}.zones", {"span_breaks": [0.0, 0.5, 0.9], "columns": 3}),
        f"{M}.zones.span_breaks",
        "must end at 1",
    ),
    (
        "zones-overlap",
        put(f"{M}.zones", {"span_breaks": [0.0, 0.6, 0.4, 1.0], "columns": 3}),
        f"{M}.zones.span_breaks",
        "increase strictly",
    ),
    (
        "zones-two-forms",
        put(f"{M}.zones", {"rows": 3, "span_breaks": [0.0, 1.0], "columns": 2}),
        f"{M}.zones",
        "exactly one of rows or span_breaks",
    ),
    (
        "group-layer-missing",
        put(f"{M}.groups[1].layers", [7]),
        f"{M}.groups[1].layers",
        "layer 7 does not exist",
    ),
    (
        "group-min-above-max",
        put(f"{M}.groups[1].min_plies", 60),
        f"{M}.groups[1]",
        "infeasible: min_plies (60) exceeds max_plies (48)",
    ),
    (
        "group-core-without-ply-thickness",
        put(f"{M}.groups[1].layers", [1]),
        f"{M}.ply_thickness",
        "no ply thickness for material 'C'",
    ),
    (
        "balance-not-opposite",
        edits(
            lambda d: d[M]["groups"].append({"layers": [4], "max_plies": 20}),
            put(f"{M}.balance", [[4, 5]]),
        ),
        f"{M}.balance[1]",
        "not a balance pair",
    ),
    (
        "balance-layer-not-sized",
        put(f"{M}.balance", [[2, 3]]),
        f"{M}.balance[1]",
        "layer 2 is not in a sized group",
    ),
    (
        "key-zone-outside",
        put(f"{M}.key_zone", [5, 1]),
        f"{M}.key_zone",
        "outside the 4 x 4 zone grid",
    ),
    (
        "unknown-continuity",
        put(f"{M}.continuity", "connected"),
        f"{M}.continuity",
        "'nested' or 'monotone'",
    ),
    ("negative-drop", put(f"{M}.max_drop", -1), f"{M}.max_drop", "greater than or equal to 0"),
    (
        "degree-on-zoned-layer",
        put("design.variables[1].degree", [3, 3]),
        "design.variables[1].degree",
        "zoned by [manufacturing]",
    ),
]


@pytest.mark.parametrize(
    ("edit", "field", "reason"),
    [case[1:] for case in BAD_MANUFACTURING],
    ids=[case[0] for case in BAD_MANUFACTURING],
)
def test_bad_manufacturing_section(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    edit: Edit,
    field: str,
    reason: str,
) -> None:
    data = copy.deepcopy(shipped("or1_plies"))
    edit(data)
    path = write(tmp_path, "bad_plies", data)
    rc, out, err = run_modes(capsys, str(path), "--json")
    assert rc == EXIT_INPUT
    assert_one_line_error(err, out, path, field, reason)


def test_disjoint_balance_pair_is_infeasible(tmp_path: Path) -> None:
    data = shipped("or1_plies")
    data[M]["groups"] += [
        {"layers": [2], "min_plies": 2, "max_plies": 5},
        {"layers": [3], "min_plies": 8, "max_plies": 12},
    ]
    data[M]["balance"] = [[2, 3]]
    with pytest.raises(ProblemError) as info:
        load_problem(write(tmp_path, "disjoint", data))
    assert info.value.field == f"{M}.balance[1]"
    assert "infeasible" in info.value.reason and "no common count" in info.value.reason
