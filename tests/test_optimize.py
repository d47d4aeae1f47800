"""Optimizer: derivatives against finite differences, the optimum, its verification."""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np
import pytest
from conftest import COARSE, PROBLEMS

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.design import elevate, laminate_weight_vector, weight_neutral_moves
from mdo.optimization.optimize import flutter_gradient, optimize, optimize_converged
from mdo.optimization.sensitivities import DampingCallback, DampingSpec, damping_values
from mdo.problem import ProblemError
from mdo.refinement import finer
from mdo.run import prepare
from mdo.structure.model import build_structural_model


@pytest.fixture(scope="module")
def job():
    return prepare(PROBLEMS / "or1_tailoring.toml", COARSE)


def _richardson_along(f, x: np.ndarray, d: np.ndarray, h: float) -> np.ndarray:
    """Central difference of f along direction d, Richardson-extrapolated (error O(h^4))."""

    def central(step: float) -> np.ndarray:
        e = step * d
        return (np.asarray(f(x + e), dtype=float) - np.asarray(f(x - e), dtype=float)) / (2 * step)

    return (4.0 * central(h / 2) - central(h)) / 3.0


def _richardson(f, x: np.ndarray, i: int, h: float) -> np.ndarray:
    """Central difference of f along coordinate i (``_richardson_along`` a unit vector)."""
    return _richardson_along(f, x, np.eye(len(x))[i], h)


def _directions(space, count: int = 3) -> list[np.ndarray]:
    """``count`` seeded random design directions, each entry in units of its variable's scale."""
    rng = np.random.default_rng(7)
    return [rng.standard_normal(space.size) * space.scale for _ in range(count)]


def _v(model, p, beta: float) -> np.ndarray:
    mats = model.evaluate(p)
    return np.concatenate([mats[k].ravel(order="F") for k in ("M", "Kc", "KA", "H")] + [[beta]])


def test_damping_jacobian_matches_central_differences(job) -> None:
    """Perturb M, K_c and beta freely (K_A and H keep the identity K_A[:, 1] = H[:, 0]
    that makes the climb root exact; they are checked through the graph below)."""
    model, space = job.model, job.space
    base = analyse_flutter(model, space.p(space.x0))
    m = model.evaluate()["M"].shape[0]
    spec = DampingSpec(job.spec.level_fractions, 6, model.flight.airspeed, True, base.omega_1)
    v = _v(model, space.p(space.x0), 0.9 * base.q_flutter)
    g, J = damping_values(spec, v, m, True)
    rng = np.random.default_rng(3)
    for _ in range(3):
        d = rng.standard_normal(len(v)) * np.abs(v)
        d[2 * m * m : 4 * m * m] = 0.0
        # the eigenvalues of the ~200-state matrix carry round-off of ~1e-13 |lambda|,
        # amplified near the coalescence at 0.9 q_flutter by the eigenvector condition:
        # measured, J d and the central difference agree to 3e-7 ... 2e-5 of its largest
        # entry, the same for every h from 1e-5 to 1e-6 (a floor that moves with the
        # matrices' last bits: it changed from 4e-6 to 1.8e-5 with a 1e-12 change of
        # q_flutter; 0.5 ... 0.9 q_flutter alike), against 5e-3 for a derivative off by 0.5 %
        h = 1e-5
        gp, _ = damping_values(spec, v + h * d, m, False)
        gm, _ = damping_values(spec, v - h * d, m, False)
        fd = (gp - gm) / (2 * h)
        assert np.max(np.abs(J @ d - fd)) < 1e-4 * np.max(np.abs(fd))


def test_damping_constraint_gradient_through_the_graph(job) -> None:
    """d(constraints)/d(design) from CasADi's chain rule = central differences."""
    model, space = job.model, job.space
    base = analyse_flutter(model, space.p(space.x0))
    m = model.evaluate()["M"].shape[0]
    spec = DampingSpec(job.spec.level_fractions, 6, model.flight.airspeed, True, base.omega_1)
    cb = DampingCallback("damping_test", spec, m)
    x = ca.MX.sym("x", space.size)
    p = ca.mtimes(ca.DM(space.P), x) + ca.DM(space.p_fixed)
    mats = model.function.call({"p": p})
    v = ca.vertcat(*(ca.vec(mats[k]) for k in ("M", "Kc", "KA", "H")), 0.9 * base.q_flutter)
    g = cb(v)
    f = ca.Function("g", [x], [g, ca.jacobian(g, x)])
    values = ca.Function("g_only", [x], [g])  # the differences need no Jacobian
    x0 = space.x0
    g0, J = (np.asarray(a) for a in f(x0))
    for d in _directions(space):
        fd = _richardson_along(lambda x: np.asarray(values(x)).ravel(), x0, d, 2e-4)
        np.testing.assert_allclose(J @ d, fd, rtol=2e-5, atol=1e-6 * np.abs(fd).max())


def test_flutter_q_gradient_matches_central_differences(job) -> None:
    model, space = job.model, job.space
    x = space.x0
    res = analyse_flutter(model, space.p(x))
    grad = flutter_gradient(model, space, x, res)

    def q_flutter(xx: np.ndarray) -> float:
        return analyse_flutter(model, space.p(xx)).q_flutter

    for d in _directions(space):
        fd = float(_richardson_along(q_flutter, x, d, 2e-3))
        assert grad @ d == pytest.approx(fd, rel=1e-6, abs=1e-6 * np.abs(grad).max())


def test_weight_is_exact_and_linear(job) -> None:
    model, space = job.model, job.space
    g = model.aircraft.units.g
    w = laminate_weight_vector(model, g)
    for x in (space.x0, space.upper, 0.5 * (space.lower + space.upper)):
        p = space.p(x)
        wing = model.evaluate(p)["wing_mass"]
        ns = model.aircraft.nonstructural_mass_per_area * model.aircraft.planform.area
        assert w @ p == pytest.approx(2.0 * g * (wing - ns), rel=1e-12)


def test_degree_elevation_keeps_the_field() -> None:
    rng = np.random.default_rng(4)
    c = rng.uniform(0.1, 1.0, (2, 2))
    e = elevate(c, 3, 2)
    from mdo.structure.laminate import ThicknessField

    u, v = rng.uniform(0, 1, 30), rng.uniform(0, 1, 30)
    np.testing.assert_allclose(
        ThicknessField(3, 2).basis(u, v) @ e.ravel(),
        ThicknessField(1, 1).basis(u, v) @ c.ravel(),
        rtol=1e-13,
    )


@pytest.fixture(scope="module")
def solved(job):
    return optimize(job.model, job.space, job.spec)


def test_or1_optimum_is_converged_verified_and_better(job, solved) -> None:
    res = solved
    assert res.status == "converged", res.reason
    assert res.solver_status == "Solve_Succeeded"
    assert res.optimum.q_flutter == pytest.approx(res.beta, rel=1e-4)
    # measured gain at this level: 7.47519 -> 9.38138, x 1.2550025
    assert res.optimum.q_flutter / res.baseline.q_flutter == pytest.approx(1.255003, rel=1e-6)
    assert res.weight <= job.spec.weight_budget * (1 + 1e-10)
    assert np.all(res.x >= job.space.lower - 1e-12) and np.all(res.x <= job.space.upper + 1e-12)
    assert res.history["inf_du"][-1] < 1e-6
    # the paper's trend: tailoring material moves to the root and the leading edge
    ctrl = res.x.reshape(4, 4)  # rows root->tip, columns LE->TE
    assert ctrl[0, 0] >= ctrl.max() - 1e-6


def test_multistart_reaches_the_same_optimum(job, solved) -> None:
    """Five feasible starts (random thickness fields rescaled to the weight budget)."""
    space, model = job.space, job.model
    w = laminate_weight_vector(model, model.aircraft.units.g)
    rng = np.random.default_rng(11)
    for _ in range(5):
        x = rng.uniform(0.02, 0.1, space.size)
        # keep the other layers; scale the designed layer onto the budget
        fixed = w @ space.p_fixed
        x *= (job.spec.weight_budget - fixed) / (w @ (space.P @ x))
        res = optimize(model, space, job.spec, x_start=x)
        assert res.status == "converged", res.reason
        # measured: all five within 2.9e-12 of the nominal start's optimum (14 bounds,
        # the budget and a damping constraint active); 1e-8 leaves room for another BLAS
        assert res.beta == pytest.approx(solved.beta, rel=1e-8)


def _full_search(job) -> tuple[np.ndarray, Callable[[np.ndarray], float]]:
    """(dW/dx, q): the laminate weight's gradient and the flutter q of a design by a full
    search (``analyse_flutter``) at a design that must be within the bounds."""
    space, model = job.space, job.model

    def q(x: np.ndarray) -> float:
        assert np.all(x >= space.lower - 1e-12) and np.all(x <= space.upper + 1e-12)
        return analyse_flutter(model, space.p(x)).q_flutter

    return space.P.T @ laminate_weight_vector(model, model.aircraft.units.g), q


def _moves(job, x: np.ndarray, weights: np.ndarray) -> dict[str, list]:
    """``weight_neutral_moves`` of 0.002 in (the problems have no angle variables) by kind."""
    out: dict[str, list] = {"between": [], "off bound": []}
    for move in weight_neutral_moves(job.space, x, weights, 0.002, 0.0):
        out[move.kind].append(move)
    return out


def test_weight_neutral_moves_keep_the_weight_and_the_bounds() -> None:
    """Two free thicknesses, one at its lower and one at its upper bound, an angle at its
    upper bound and one free: every move keeps the weight and the bounds, the angle at a
    bound moves only inward, and a thickness at a bound moves against the first free one."""
    from mdo.optimization.design import DesignSpace

    names = ("t0", "t1", "t2", "t3", "a0", "a1")
    units = ("in", "in", "in", "in", "rad", "rad")
    lower, upper = np.array([0.005] * 4 + [-0.5] * 2), np.array([0.25] * 4 + [0.5] * 2)
    x = np.array([0.1, 0.005, 0.2, 0.25, 0.5, 0.1])
    space = DesignSpace(names, units, np.eye(6), np.zeros(6), x, lower, upper, np.ones(6))
    weights = np.array([300.0, 250.0, 200.0, 150.0, 0.0, 0.0])
    moves = weight_neutral_moves(space, x, weights, 0.002, 0.01)
    assert [(m.kind, m.label) for m in moves] == [
        ("angle", "a0 -1 step"),
        ("angle", "a1 +1 step"),
        ("angle", "a1 -1 step"),
        ("between", "t0 +1 step against t2"),
        ("between", "t0 -1 step against t2"),
        ("off bound", "t1 off its bound"),
        ("off bound", "t3 off its bound"),
    ]
    for m in moves:
        assert abs(weights @ m.dx) <= 1e-12 * weights.max()
        assert np.all(x + m.dx >= lower) and np.all(x + m.dx <= upper)
    assert moves[5].dx[1] == 0.002 and moves[5].dx[0] == pytest.approx(-0.002 * 250 / 300)
    assert moves[6].dx[3] == -0.002 and moves[6].dx[0] > 0.0


def test_no_move_that_keeps_the_weight_raises_the_flutter_q_of_a_full_search(job, solved) -> None:
    """The optimum checked without the optimizer: the flutter q of a full search
    (``analyse_flutter``, not the NLP's damping constraints or their gradients) at moves
    of 0.002 in that keep the weight and the bounds. Every move lowers it; between the
    two free variables both signs lower it alike (the optimum is stationary there, the
    change is second order); adding weight raises it (the budget binds). From the start
    design, moving material from the tip trailing edge to the root leading edge raises it
    (the check can fail).

    The premise: the only active damping constraint is the onset's (s = 1). Where the
    margin curve binds at lower q too (or1_tailoring_large at s = 0.3 and 0.7), a move
    may raise the flutter q while it breaks that margin, which this check cannot see."""
    space = job.space
    assert [a for a in solved.active if a.startswith("damping")] == ["damping[s=1, root 1]"]
    c, q = _full_search(job)
    x = solved.x
    q_star = q(x)
    assert q_star == pytest.approx(solved.optimum.q_flutter, rel=1e-12)
    moves = _moves(job, x, c)
    between = moves["between"]
    assert (len(between), len(moves["off bound"])) == (2, 14)  # 2 free variables, 14 at bounds
    changes = {m.label: q(x + m.dx) / q_star - 1.0 for m in between + moves["off bound"]}
    # measured: -2.9e-6 between the free variables, -1.3e-4 ... -1.5e-3 off a bound
    assert all(change < -1e-7 for change in changes.values()), changes
    plus, minus = (changes[m.label] for m in between)
    assert abs(plus - minus) <= 0.05 * abs(plus + minus)  # measured: 0.002
    for m in between:
        heavier = x + np.where(m.dx > 0, m.dx, 0.0)  # only the increase: more weight
        assert q(heavier) > q_star, m.label
    # from the start: material from the tip trailing edge to the root leading edge
    tip_te, root_le = space.names.index("layer5.t[3,3]"), space.names.index("layer5.t[0,0]")
    d = np.zeros(space.size)
    d[root_le], d[tip_te] = 0.002, -0.002 * c[root_le] / c[tip_te]
    assert q(space.x0 + d) > q(space.x0) * (1 + 1e-4)


def test_failed_optimization_is_reported_as_failed(job) -> None:
    spec = type(job.spec)(**{**job.spec.__dict__, "ipopt": {"max_iter": 2}})
    res = optimize(job.model, job.space, spec)
    assert res.status == "failed"
    assert "Maximum_Iterations_Exceeded" in res.reason


def test_design_inputs_are_validated(tmp_path) -> None:
    text = (PROBLEMS / "or1_tailoring.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("lower = 0.005", "lower = 0.3"))
    with pytest.raises(ProblemError, match="exclude every design"):
        prepare(bad)
    bad.write_text(text.replace("layers = [5]", "layers = [7]"))
    with pytest.raises(ProblemError, match=r"design.variables\[1\].layers"):
        prepare(bad)


@pytest.fixture(scope="module")
def min_weight():
    job = prepare(PROBLEMS / "or1_min_weight.toml", COARSE)
    return job, optimize(job.model, job.space, job.spec)


def test_min_weight_meets_the_required_flutter_q_with_less_weight(min_weight) -> None:
    job, res = min_weight
    assert res.status == "converged", res.reason
    assert res.optimum.q_flutter >= job.spec.q_required * (1 - 1e-4)
    assert res.optimum.q_flutter == pytest.approx(job.spec.q_required, rel=1e-4)
    assert res.weight < res.weight0


def test_no_lighter_move_keeps_the_required_flutter_q(min_weight) -> None:
    """The minimum-weight optimum checked with full flutter searches alone, as the
    maximum-flutter one: one variable is free and 15 at a bound, and every move of 0.002 in
    off a bound that keeps the weight, and taking material off the free variable, puts
    the flutter q below the requirement (so no nearby design of the same or less weight
    meets it), while adding material to the free variable meets it. The premise is the
    same: only the onset's damping constraint is active."""
    job, res = min_weight
    space = job.space
    assert [a for a in res.active if a.startswith("damping")] == ["damping[s=1, root 1]"]
    c, q = _full_search(job)
    moves = _moves(job, res.x, c)
    assert (len(moves["between"]), len(moves["off bound"])) == (0, 15)
    room = 1e-6 * (space.upper - space.lower)
    (free,) = np.flatnonzero((res.x > space.lower + room) & (res.x < space.upper - room))
    lighter = np.zeros(space.size)
    lighter[free] = -0.002
    required = job.spec.q_required
    # measured: 2.9e-5 ... 1.7e-3 below off a bound
    for label, dx in [*((m.label, m.dx) for m in moves["off bound"]), ("lighter", lighter)]:
        assert q(res.x + dx) < required * (1 - 1e-5), label
    assert q(res.x - lighter) > required * (1 + 1e-5)  # and more material meets it


def test_frequency_jacobian_matches_central_differences() -> None:
    from mdo.optimization.sensitivities import elastic_frequencies
    from mdo.problem import load_problem
    from mdo.structure.model import build_structural_model

    pr = load_problem(PROBLEMS / "or1.toml")
    mats = build_structural_model(pr.aircraft).evaluate()
    M, K = mats["M"], mats["Kc"]
    _, J = elastic_frequencies(M, K, 2, 2, True)
    rng = np.random.default_rng(8)
    for _ in range(3):
        dM = rng.standard_normal(M.shape) * np.abs(M)
        dK = rng.standard_normal(K.shape) * np.abs(K)
        dM, dK = dM + dM.T, dK + dK.T
        d = np.concatenate([dM.ravel(order="F"), dK.ravel(order="F")])

        def f(t: float, dM=dM, dK=dK) -> np.ndarray:
            return elastic_frequencies(M + t * dM, K + t * dK, 2, 2, False)[0]

        fd = _richardson(lambda t: f(float(t[0])), np.zeros(1), 0, 2e-5)
        np.testing.assert_allclose(J @ d, fd, rtol=1e-6)


def test_frequency_separation_constraint_is_met_and_active() -> None:
    from mdo.optimization.sensitivities import elastic_frequencies

    job = prepare(
        PROBLEMS / "or1_tailoring.toml",
        {
            **COARSE,
            "design.ipopt.print_level": 0,
            "design.frequency": {"min_separation_hz": 12.5},
        },
    )
    res = optimize(job.model, job.space, job.spec)
    assert res.status == "converged", res.reason
    mats = job.model.evaluate(job.space.p(res.x))
    f = elastic_frequencies(mats["M"], mats["Kc"], 2, 2, False)[0]
    assert f[1] - f[0] == pytest.approx(12.5, rel=1e-6)  # active: it costs flutter q
    assert res.beta < 9.38  # the unconstrained optimum is 9.386


@pytest.fixture(scope="module")
def confirmed():
    """OR1 tailoring at ``COARSE``, Ipopt quiet, through ``optimize_converged``: solved once
    for the two tests below (the second used to repeat this very call as its first step)."""
    job = prepare(PROBLEMS / "or1_tailoring.toml", {**COARSE, "design.ipopt.print_level": 0})
    model, res = optimize_converged(job.model, job.space, job.spec)
    return job, model, res


def test_optimum_is_confirmed_on_the_next_finer_level(confirmed) -> None:
    """optimize_converged re-analyses the optimum one level finer and records the change."""
    job, model, res = confirmed
    assert res.status == "converged", res.reason
    check = res.finer
    assert check is not None and check.ok and check.level != res.level
    assert res.level == model.aircraft.ritz.label
    fine = finer(model.aircraft)
    q_fine = analyse_flutter(
        build_structural_model(fine, model.flight), job.space.p(res.x), 1.5 * res.beta
    ).q_flutter
    assert check.q_flutter == pytest.approx(q_fine, rel=1e-12)
    assert check.change == pytest.approx(abs(q_fine - res.optimum.q_flutter) / q_fine)
    assert check.change <= COARSE["ritz.tolerance"]


def test_optimum_that_moves_on_the_finer_level_is_refined_or_failed(confirmed) -> None:
    """A tolerance below the coarse optimum's change moves the run to a finer level."""
    over = {**COARSE, "design.ipopt.print_level": 0}
    _, _, first = confirmed
    tol = max(0.5 * first.finer.change, 1e-3)
    job = prepare(PROBLEMS / "or1_tailoring.toml", {**over, "ritz.tolerance": tol})
    model, res = optimize_converged(job.model, job.space, job.spec)
    assert res.refinements >= 1 and model.aircraft.ritz.label != job.model.aircraft.ritz.label
    if res.status == "converged":
        assert res.finer.change <= tol
    else:
        assert "not converged in the discretisation" in res.reason
