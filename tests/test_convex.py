"""Convex weight-budget subproblems: projection (KKT), allocation, SCP vs Ipopt."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import COARSE, PROBLEMS

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.convex import (
    BudgetError,
    allocate,
    minimum_weight,
    project,
    trust_region_lp,
    weight_coefficients,
)
from mdo.optimization.design import laminate_weight_vector
from mdo.optimization.optimize import flutter_gradient, optimize
from mdo.problem import ProblemError
from mdo.run import prepare


@pytest.fixture(scope="module")
def job():
    return prepare(PROBLEMS / "or1_tailoring.toml", COARSE)


def _weights(job):
    return laminate_weight_vector(job.model, job.model.aircraft.units.g)


def test_projection_satisfies_the_kkt_conditions(job) -> None:
    space, w = job.space, _weights(job)
    c, w_fixed = weight_coefficients(space, w)
    rng = np.random.default_rng(5)
    x0 = rng.uniform(-0.05, 0.35, space.size)  # violates gauges, upper bounds and budget
    budget = job.spec.weight_budget
    assert c @ x0 + w_fixed > budget
    res = project(space, w, budget, x0)
    x, mu = res.x, res.weight_multiplier
    assert res.moved
    assert np.all(x >= space.lower) and np.all(x <= space.upper)
    assert c @ x + w_fixed <= budget * (1 + 1e-8)
    # stationarity of 1/2 ... : grad = 2 (x - x0) / scale^2 + mu c, sign rules at the bounds
    grad = 2.0 * (x - x0) / space.scale**2 + mu * c
    tol = 1e-5 * np.abs(2.0 * (x - x0) / space.scale**2).max()
    at_lo = np.isclose(x, space.lower, atol=1e-6 * space.scale)
    at_hi = np.isclose(x, space.upper, atol=1e-6 * space.scale)
    free = ~(at_lo | at_hi)
    assert np.all(np.abs(grad[free]) < tol)
    assert np.all(grad[at_lo] > -tol) and np.all(grad[at_hi] < tol)
    assert mu >= -1e-9
    assert abs(mu * (c @ x + w_fixed - budget)) < 1e-6 * budget * max(mu, 1.0)


def test_feasible_design_is_not_moved(job) -> None:
    res = project(job.space, _weights(job), job.spec.weight_budget, job.space.x0)
    assert not res.moved and np.all(res.x == job.space.x0)


def test_budget_below_minimum_gauge_weight_is_a_clear_error(job, tmp_path) -> None:
    space, w = job.space, _weights(job)
    w_min = minimum_weight(space, w)
    with pytest.raises(BudgetError, match="minimum achievable"):
        project(space, w, 0.99 * w_min, space.upper)
    text = (PROBLEMS / "or1_tailoring.toml").read_text()
    bad = tmp_path / "budget.toml"
    bad.write_text(text.replace("weight_budget_ratio = 1.0", "weight_budget_ratio = 0.5"))
    with pytest.raises(ProblemError) as err:
        prepare(bad)
    assert "design.weight_budget_ratio" in str(err.value)
    assert "minimum achievable laminate weight" in str(err.value)


def test_allocation_is_the_fractional_knapsack(job) -> None:
    """The LP's optimum equals a greedy fill by gain per unit weight (independent)."""
    space, w = job.space, _weights(job)
    x = space.x0
    res = analyse_flutter(job.model, space.p(x))
    grad = flutter_gradient(job.model, space, x, res)
    c, _ = weight_coefficients(space, w)
    extra, radius = 0.02 * (c @ x), 0.1
    alloc = allocate(space, w, x, grad, extra, radius)
    # continuous knapsack: remove everything allowed, then refill by gain per weight
    lo = -np.minimum(radius * space.scale, x - space.lower)
    hi = np.minimum(radius * space.scale, space.upper - x)
    step = lo.copy()
    left = extra - c @ lo
    for i in np.argsort(-grad / c):
        if left <= 0 or grad[i] <= 0:
            break
        add = min(hi[i] - lo[i], left / c[i])
        step[i] += add
        left -= c[i] * add
    assert alloc.predicted == pytest.approx(grad @ step, rel=1e-6)
    assert c @ alloc.dx <= extra * (1 + 1e-7)


def test_trust_region_lp_is_dpp(job) -> None:
    space, w = job.space, _weights(job)
    c, w_fixed = weight_coefficients(space, w)
    tr = trust_region_lp(
        space,
        c,
        w_fixed,
        c @ space.x0 + w_fixed,
        job.spec.bound(),
        True,
        job.spec.weight_budget,
        100.0,
    )
    assert tr.lp.is_dpp()


def test_scp_and_ipopt_reach_the_same_optimum(job) -> None:
    ipopt = optimize(job.model, job.space, job.spec)
    scp_spec = type(job.spec)(**{**job.spec.__dict__, "solver": "scp"})
    scp = optimize(job.model, job.space, scp_spec)
    assert ipopt.status == scp.status == "converged", (ipopt.reason, scp.reason)
    # measured 9.7e-9 (9.38138281 against 9.38138290 at this level)
    assert scp.optimum.q_flutter == pytest.approx(ipopt.optimum.q_flutter, rel=1e-7)
    assert scp.weight <= job.spec.weight_budget * (1 + 1e-7)
    # the same constraints and bounds reported active (the SCP reported none before)
    assert "weight budget" in scp.active and any(a.startswith("damping[") for a in scp.active)
    assert scp.active == ipopt.active


def test_infeasible_start_is_projected_and_reported(job) -> None:
    x = np.full(job.space.size, 0.2)  # far over the weight budget
    res = optimize(job.model, job.space, job.spec, x_start=x)
    assert res.projection.moved and res.projection.distance > 0
    assert res.status == "converged"
