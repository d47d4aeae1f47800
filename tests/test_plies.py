"""Ply-count sizing (mdo/optimization/plies.py) and the `mdo plies` job (mdo/layup.py).

The MILP is checked against brute-force enumeration on small grids, its re-solves
against a freshly built problem, the naive repair against the rules, the zoned
flutter gradient against central differences, and the shipped problem end to end
(on a coarse Ritz level, for speed): every rule is checked again here on the
written ply table, independently of ``rule_violations``.
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import cvxpy as cp
import numpy as np
import pytest
from conftest import PROBLEMS
from test_problem_errors import assert_one_line_error, put, shipped, write

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.cli import EXIT_INPUT, main
from mdo.layup import prepare_plies
from mdo.optimization.plies import (
    PlySpace,
    linearise,
    naive_rounding,
    ply_milp,
    repair,
)
from mdo.problem import load_problem
from mdo.structure.model import build_structural_model
from mdo.structure.zones import PlyRules, SizingGroup, ZoneGrid, rule_violations

#: The coarse level of the end-to-end tests (tensor 4x8: a few seconds per sizing).
COARSE = "32"


def synthetic(
    grid: ZoneGrid, groups: tuple[SizingGroup, ...], seed: int, **rules: object
) -> PlySpace:
    """A ply space without a model (the MILP needs only rules, bounds and ply weights)."""
    rng = np.random.default_rng(seed)
    r = PlyRules(grid, groups, **rules)
    z = grid.size
    lower = np.concatenate([np.full(z, g.min_plies) for g in groups])
    upper = np.concatenate([np.full(z, g.max_plies) for g in groups])
    ply = np.concatenate([np.full(z, g.ply_thickness) for g in groups])
    weight = rng.uniform(0.5, 2.0, lower.size) * np.concatenate(
        [np.full(z, len(g.layers)) for g in groups]
    )
    return PlySpace(r, None, ply, lower, upper, weight, 3.0)  # type: ignore[arg-type]


def feasible_designs(ps: PlySpace, budget: float) -> np.ndarray:
    """Every integer design that satisfies the rules and the budget (brute force)."""
    axes = [range(int(lo), int(hi) + 1) for lo, hi in zip(ps.lower, ps.upper, strict=True)]
    designs = np.array(list(itertools.product(*axes)), dtype=float)
    ok = designs @ ps.weight + ps.weight_fixed <= budget
    keep = [i for i in np.nonzero(ok)[0] if not rule_violations(ps.rules, ps.by_layer(designs[i]))]
    return designs[keep]


CASES = {
    "one group, drops, monotone": (
        ZoneGrid.uniform(2, 3),
        (SizingGroup((5,), 0.01, 1, 5, "g"),),
        {"max_drop": 2, "continuity": "monotone", "key_zone": (0, 1)},
    ),
    "two groups, one a balance pair": (
        ZoneGrid((0.0, 0.4, 1.0), (0.0, 0.5, 1.0)),
        (SizingGroup((5,), 0.01, 0, 3, "g1"), SizingGroup((2, 3), 0.02, 1, 3, "g2")),
        {"max_drop": 3, "balance": ((2, 3),)},
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_milp_optimum_is_the_brute_force_optimum(case: str) -> None:
    """max min_k (h_k + G_k n) over the rules, the budget and an L1 trust region: the MILP
    finds the enumerated optimum (several random linear models and centres)."""
    grid, groups, rules = CASES[case]
    ps = synthetic(grid, groups, 0, **rules)
    budget = ps.total_weight(ps.lower) + 0.6 * float(ps.weight @ (ps.upper - ps.lower))
    designs = feasible_designs(ps, budget)
    assert len(designs) > 10
    milp = ply_milp(ps, budget, branches=2)
    rng = np.random.default_rng(1)
    for trial in range(4):
        G = rng.normal(size=(2, ps.size))
        h = rng.normal(size=2)
        center = designs[rng.integers(len(designs))]
        radius = [1e6, 4.0, 2.0, 1.0][trial]
        milp.offset.value, milp.gain.value = h, G
        milp.center.value, milp.radius.value, milp.mu.value = center, radius, 0.0
        n, tau = milp.solve()
        value = np.min(h[:, None] + G @ designs.T, axis=0)
        inside = np.sum(np.abs(designs - center), axis=1) <= radius + 1e-9
        best = float(np.max(value[inside]))
        assert tau == pytest.approx(best, abs=1e-6)
        assert float(np.min(h + G @ n)) == pytest.approx(best, abs=1e-6)
        assert any(np.array_equal(n, d) for d in designs[inside])  # feasible by the rules


def test_start_is_the_nearest_rule_satisfying_design() -> None:
    """With a large distance weight mu the MILP returns the integer design nearest (L1)
    to a real-valued point that satisfies the rules and the budget."""
    grid, groups, rules = CASES["one group, drops, monotone"]
    ps = synthetic(grid, groups, 2, **rules)
    budget = ps.total_weight(ps.upper)
    designs = feasible_designs(ps, budget)
    milp = ply_milp(ps, budget)
    target = np.array([5.0, 1.0, 1.0, 4.6, 1.2, 1.0])  # steps of 4 plies: breaks the rules
    assert rule_violations(ps.rules, ps.by_layer(np.rint(target)))
    milp.offset.value, milp.gain.value = np.zeros(3), np.zeros((3, ps.size))
    milp.center.value, milp.radius.value, milp.mu.value = target, 1e6, 1.0
    n, _ = milp.solve()
    nearest = np.min(np.sum(np.abs(designs - target), axis=1))
    assert np.sum(np.abs(n - target)) == pytest.approx(nearest)
    assert not rule_violations(ps.rules, ps.by_layer(n))


def test_re_solves_change_only_parameters() -> None:
    """The problem is DPP; after the first solve cvxpy keeps its compiled form (the same
    parametrised program object), and a re-solve with new values gives what a freshly
    built problem gives."""
    grid, groups, rules = CASES["two groups, one a balance pair"]
    ps = synthetic(grid, groups, 4, **rules)
    budget = ps.total_weight(ps.upper) * 0.8
    milp = ply_milp(ps, budget)
    assert milp.problem.is_dpp()
    assert any(v.attributes["integer"] for v in milp.problem.variables())

    def set_values(m: object, seed: int) -> None:
        r = np.random.default_rng(seed)
        m.offset.value = r.normal(size=3)  # type: ignore[attr-defined]
        m.gain.value = r.normal(size=(3, ps.size))  # type: ignore[attr-defined]
        m.center.value = np.rint(r.uniform(ps.lower, ps.upper))  # type: ignore[attr-defined]
        m.radius.value, m.mu.value = 3.0, 0.0  # type: ignore[attr-defined]

    set_values(milp, 10)
    milp.solve()
    compiled = milp.problem._cache.param_prog  # cvxpy's canonicalised, parametrised problem
    assert compiled is not None
    for seed in (11, 12):
        set_values(milp, seed)
        n, tau = milp.solve()
        assert milp.problem._cache.param_prog is compiled
        fresh = ply_milp(ps, budget)
        set_values(fresh, seed)
        n_fresh, tau_fresh = fresh.solve()
        assert tau == pytest.approx(tau_fresh, abs=1e-7)
    assert len(milp.seconds) == len(milp.compile_seconds) == 3


def test_naive_repair_holds_the_rules_and_adds_no_weight() -> None:
    grid, groups, rules = CASES["one group, drops, monotone"]
    ps = synthetic(grid, groups, 6, **rules)
    rng = np.random.default_rng(7)
    for _ in range(50):
        x = rng.uniform(0.0, 6.0, ps.size) * ps.ply
        rounded, repaired = naive_rounding(ps, x)
        assert not rule_violations(ps.rules, ps.by_layer(repaired))
        assert np.all(repaired <= rounded) and np.all(repaired >= ps.lower)
        if not rule_violations(ps.rules, ps.by_layer(rounded)):
            np.testing.assert_array_equal(repaired, rounded)
    assert np.array_equal(repair(ps, ps.upper), ps.upper)  # uniform: nothing to repair


def test_balance_pair_is_one_variable_per_zone(tmp_path: Path) -> None:
    """Layers 2 and 3 (-45 / +45) sized as a balance pair: one thickness variable per zone
    moves both, and one ply of it weighs two plies."""
    data = shipped("or1_plies")
    data["manufacturing"]["groups"] += [
        {"layers": [2], "min_plies": 2, "max_plies": 12},
        {"layers": [3], "min_plies": 2, "max_plies": 12},
    ]
    data["manufacturing"]["balance"] = [[2, 3]]
    data["ritz"]["terms"] = int(COARSE)
    pj = prepare_plies(write(tmp_path, "balanced", data))
    ps = pj.plies
    assert ps.size == 2 * 16
    layout = pj.job.model.layout
    P = ps.space.P
    k = 16  # the first zone of the pair's group (groups in order: [5], then [2, 3])
    moved = {layout.names[i].split(".")[0] for i in np.nonzero(P[:, k])[0]}
    assert moved == {"layer2", "layer3"}
    assert ps.weight[k] / ps.ply[k] == pytest.approx(2 * ps.weight[0] / ps.ply[0])
    counts = ps.by_layer(np.arange(ps.size) % 5 + 2)
    assert np.array_equal(counts[2], counts[3])


def test_zoned_flutter_gradient_matches_central_differences() -> None:
    """The exact onset gradient on zone variables (what the MILP linearises) against
    central differences of the full flutter search, three zones."""
    pj = prepare_plies(PROBLEMS / "or1_plies.toml", {"ritz.terms": int(COARSE)})
    model, ps = pj.job.model, pj.plies
    x = ps.space.x0
    res = analyse_flutter(model, ps.space.p(x))
    lin = linearise(model, ps.space, x, res, 1)
    for i in (0, 5, 15):
        h = 1e-4
        e = np.zeros_like(x)
        e[i] = h
        q_plus = analyse_flutter(model, ps.space.p(x + e)).q_flutter
        q_minus = analyse_flutter(model, ps.space.p(x - e)).q_flutter
        fd = (q_plus - q_minus) / (2 * h)
        assert lin.gradient[0, i] == pytest.approx(fd, rel=2e-4)


# --- the job end to end ------------------------------------------------------------------


@pytest.fixture(scope="module")
def sized(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """`mdo plies problems/or1_plies.toml --terms 32 --out DIR` (about 8 s)."""
    out = tmp_path_factory.mktemp("plies") / "out"
    assert (
        main(["plies", str(PROBLEMS / "or1_plies.toml"), "--terms", COARSE, "--out", str(out)]) == 0
    )
    return out, json.loads((out / "summary.json").read_text(encoding="utf-8"))


def _table(out: Path) -> list[dict[str, str]]:
    with (out / "ply_table.csv").open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_sized_laminate_holds_every_rule(sized: tuple[Path, dict]) -> None:
    """Each rule of or1_plies.toml checked here on the written ply table (not by
    ``rule_violations``): whole plies within 1..48, at most 8 plies ending between
    zones sharing an edge, never more plies farther from the root leading edge."""
    out, s = sized
    rows = _table(out)
    assert len(rows) == 16 and s["rules"]["max_drop"] == 8
    n = np.zeros((4, 4))
    for r in rows:
        v = float(r["layer5_sized"])
        assert v == int(v) and 1 <= v <= 48
        n[int(r["row"]) - 1, int(r["column"]) - 1] = v
        assert float(r["layer5_sized_thickness"]) == pytest.approx(0.0052 * v)
    assert np.all(np.abs(np.diff(n, axis=0)) <= 8) and np.all(np.abs(np.diff(n, axis=1)) <= 8)
    assert np.all(np.diff(n, axis=0) <= 0) and np.all(np.diff(n, axis=1) <= 0)  # key R1C1
    assert s["designs"]["sized"]["plies"]["layer5"] == n.tolist()
    assert s["designs"]["sized"]["violations"] == []


def test_sized_laminate_is_within_budget_and_verified(sized: tuple[Path, dict]) -> None:
    """Weight of the counts (recomputed) within the budget; the flutter q of the written
    thicknesses re-analysed independently; the stated gaps (docs/plies.md)."""
    out, s = sized
    pj = prepare_plies(PROBLEMS / "or1_plies.toml", {"ritz.terms": int(COARSE)})
    ps, model = pj.plies, pj.job.model
    d = s["designs"]
    n = np.array(d["sized"]["plies"]["layer5"]).ravel()
    assert ps.total_weight(n) == pytest.approx(d["sized"]["weight"], rel=1e-12)
    assert d["sized"]["weight"] <= s["weight_budget"]
    q = analyse_flutter(model, ps.space.p(np.array(d["sized"]["thickness"]))).q_flutter
    assert q == pytest.approx(d["sized"]["q_flutter"], rel=1e-9)
    assert d["sized"]["mechanism"] == "body-freedom"
    qc, qs, qn = (d[k]["q_flutter"] for k in ("continuous", "sized", "naive"))
    assert s["continuous_status"] == "converged"
    assert qs >= 0.90 * qc  # within the stated 10 % of the continuous optimum
    assert qs >= 0.99 * d["relaxed"]["q_flutter"]  # whole plies cost under 1 %
    assert qs > qn and d["naive"]["rules_satisfied"] and d["naive"]["within_budget"]
    assert not d["rounded"]["rules_satisfied"]  # the rounded optimum breaks the drop rule
    assert s["gap"]["continuous_to_sized"] == pytest.approx((qc - qs) / qc)
    assert s["sizing"]["milp_solves"] >= 2


def test_outputs_of_the_ply_job(sized: tuple[Path, dict]) -> None:
    out, s = sized
    names = {p.name for p in out.iterdir()}
    assert names >= {"summary.json", "report.txt", "ply_table.csv", "stacking.txt"}
    assert (out / "ply_drops.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stack = (out / "stacking.txt").read_text(encoding="utf-8")
    first = next(r for r in _table(out) if r["zone"] == "R1C1")
    k = int(first["layer5_sized"])
    assert f"layer 5 GE -10.0 deg: {k} plies" in stack
    assert f"L5-{k}: 1 piece(s): R1C1" in stack  # the shortest ply: only the key zone
    report = (out / "report.txt").read_text(encoding="utf-8")
    assert "gap continuous -> sized" in report and "MILP solves" in report


def test_rounding_over_the_budget_is_reported(sized: tuple[Path, dict]) -> None:
    _, s = sized
    r = s["designs"]["rounded"]
    assert r["within_budget"] == (r["weight"] <= s["weight_budget"])
    assert any("plies end between" in v for v in r["violations"])


def test_infeasible_budget_names_the_binding_rule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = shipped("or1_plies")
    put("manufacturing.groups[1].min_plies", 30)(data)
    path = write(tmp_path, "heavy", data)
    assert main(["plies", str(path), "--out", str(tmp_path / "o")]) == EXIT_INPUT
    c = capsys.readouterr()
    assert_one_line_error(c.err, c.out, path, "manufacturing.groups[1].min_plies", "infeasible")
    assert "above the weight budget" in c.err
    assert not (tmp_path / "o").exists()


def test_plies_needs_a_manufacturing_section_and_max_flutter(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plies", str(PROBLEMS / "or1_tailoring.toml")]) == EXIT_INPUT
    c = capsys.readouterr()
    assert_one_line_error(
        c.err, c.out, PROBLEMS / "or1_tailoring.toml", "manufacturing", "required"
    )
    data = shipped("or1_plies")
    design = data["design"]
    del design["weight_budget_ratio"]
    design.update(objective="min-weight", q_required=8.0)
    path = write(tmp_path, "min_weight", data)
    assert main(["plies", str(path)]) == EXIT_INPUT
    c = capsys.readouterr()
    assert_one_line_error(c.err, c.out, path, "design.objective", "max-flutter")


def test_shipped_problem_keeps_its_settings() -> None:
    """The shipped file: the layer-5 tailoring ply in >= 12 zones at 0.0052 in, the
    fixed level whose error estimate docs/plies.md states."""
    problem = load_problem(PROBLEMS / "or1_plies.toml")
    rules = problem.manufacturing
    assert rules.grid.size >= 12 and rules.layers == [5]
    assert problem.aircraft.ritz.label == "tensor 8x15+edge"
    assert build_structural_model(problem.aircraft).quadrature.shape == (95, 56)
    assert cp.HIGHS in cp.installed_solvers()
