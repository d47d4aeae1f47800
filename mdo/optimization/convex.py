"""Convex weight-budget subproblems with cvxpy: projection, budget allocation, SCP.

The laminate weight is linear in the thickness control values and the gauges
are bounds, so the weight-budget part of every design question is convex and
solved exactly here:

* ``project``: the nearest design (scaled Euclidean norm) meeting the budget
  and the gauges (a QP);
* ``allocate``: where the next unit of weight should go, from the exact
  flutter-q gradient, within a trust region (an LP);
* ``scp``: sequential convex programming, the second optimizer of ``mdo run``
  (``solver = "scp"``): one cvxpy LP per iteration, compiled once with
  parameters (DPP) and re-solved.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from mdo.optimization.design import DesignSpace
from mdo.optimization.sensitivities import DampingSpec, DesignDamping
from mdo.structure.model import StructuralModel
from mdo.structure.modes import AnalysisError

#: Solver for the QP of the projection and the LPs.
QP_SOLVER = cp.CLARABEL
LP_SOLVER = cp.CLARABEL


#: Largest damping-constraint violation (in Re(lambda) / omega_1) SCP accepts as feasible;
#: the verification sweep decides in the end.
FEASIBLE = 1e-7


class BudgetError(ValueError):
    """The weight budget is below the least weight the gauges allow."""


@dataclass(frozen=True)
class Projection:
    """Result of ``project``.

    Attributes
    ----------
    x : np.ndarray
        Projected design.
    moved : bool
        False when the input was already feasible (returned unchanged).
    distance : float
        Scaled distance moved.
    weight_multiplier : float
        Dual value of the budget constraint (0 when inactive).
    """

    x: np.ndarray
    moved: bool
    distance: float
    weight_multiplier: float


def weight_coefficients(space: DesignSpace, w_vec: np.ndarray) -> tuple[np.ndarray, float]:
    """(c, w_fixed) with laminate weight = c . x + w_fixed."""
    return space.P.T @ w_vec, float(w_vec @ space.p_fixed)


def minimum_gauge_design(space: DesignSpace, w_vec: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The least-weight design within the bounds: every variable that weighs at the bound
    of least weight (thicknesses at their minimum gauge), the others (ply angles) as in x."""
    c, _ = weight_coefficients(space, w_vec)
    return np.where(c > 0.0, space.lower, np.where(c < 0.0, space.upper, x))


def minimum_weight(space: DesignSpace, w_vec: np.ndarray) -> float:
    """Least laminate weight within the bounds (every thickness at its minimum gauge)."""
    c, w_fixed = weight_coefficients(space, w_vec)
    return float(w_fixed + c @ minimum_gauge_design(space, w_vec, space.x0))


def check_budget(
    space: DesignSpace, w_vec: np.ndarray, budget: float | None, force: str = ""
) -> None:
    """Raise ``BudgetError`` when ``budget`` is below the minimum achievable weight
    (``force``: the unit the message quotes)."""
    if budget is None:
        return
    w_min = minimum_weight(space, w_vec)
    if w_min > budget:
        unit = f" {force}" if force else ""
        raise BudgetError(
            f"budget {budget:.6g}{unit} is below the minimum achievable laminate weight"
            f" {w_min:.6g}{unit} (every designed thickness at its gauge)"
        )


def project(
    space: DesignSpace, w_vec: np.ndarray, budget: float | None, x: np.ndarray
) -> Projection:
    """Nearest feasible design: min ||(x' - x)/scale||^2, c.x' + w_fixed <= budget, bounds.

    Raises
    ------
    BudgetError
        When the budget is below the minimum achievable weight.
    """
    c, w_fixed = weight_coefficients(space, w_vec)
    feasible = (
        np.all(x >= space.lower)
        and np.all(x <= space.upper)
        and (budget is None or c @ x + w_fixed <= budget * (1.0 + 1e-12))
    )
    if feasible:
        return Projection(np.asarray(x, dtype=float), False, 0.0, 0.0)
    check_budget(space, w_vec, budget)
    y = cp.Variable(space.size)
    z = (y - x) / space.scale
    cons = [y >= space.lower, y <= space.upper]
    if budget is not None:
        cons.append(c @ y + w_fixed <= budget)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(z)), cons)
    prob.solve(solver=QP_SOLVER)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise AnalysisError(f"feasibility projection failed: {prob.status}")
    xp = np.clip(np.asarray(y.value).ravel(), space.lower, space.upper)
    mult = float(cons[2].dual_value) if budget is not None else 0.0
    return Projection(xp, True, float(np.linalg.norm((xp - x) / space.scale)), mult)


@dataclass(frozen=True)
class Allocation:
    """Result of ``allocate``: the best use of ``extra`` weight for flutter q.

    Attributes
    ----------
    dx : np.ndarray
        Change of each design variable.
    gain : np.ndarray
        Predicted flutter-q change of each variable's step (gradient x step).
    weight : np.ndarray
        Weight of each variable's step.
    predicted : float
        Total predicted flutter-q change.
    """

    dx: np.ndarray
    gain: np.ndarray
    weight: np.ndarray
    predicted: float


def allocate(
    space: DesignSpace,
    w_vec: np.ndarray,
    x: np.ndarray,
    grad_q: np.ndarray,
    extra: float,
    radius: float,
) -> Allocation:
    """max grad_q . dx  s.t.  c . dx <= extra, bounds, |dx_i| <= radius scale_i (an LP)."""
    c, _ = weight_coefficients(space, w_vec)
    dx = cp.Variable(space.size)
    cons = [
        c @ dx <= extra,
        x + dx >= space.lower,
        x + dx <= space.upper,
        cp.abs(dx) <= radius * space.scale,
    ]
    prob = cp.Problem(cp.Maximize(grad_q @ dx), cons)
    prob.solve(solver=LP_SOLVER)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise AnalysisError(f"budget allocation LP failed: {prob.status}")
    step = np.asarray(dx.value).ravel()
    return Allocation(step, grad_q * step, c * step, float(grad_q @ step))


@dataclass(frozen=True)
class TrustRegionLP:
    """The SCP subproblem, built once; its parameters are set each iteration (DPP)."""

    lp: cp.Problem
    g0: cp.Parameter
    Jz: cp.Parameter
    Jb: cp.Parameter
    z0: cp.Parameter
    radius: cp.Parameter
    dz: cp.Variable
    db: cp.Variable
    L: cp.Parameter
    damping: cp.Constraint


def trust_region_lp(
    space: DesignSpace,
    c: np.ndarray,
    w_fixed: float,
    w0: float,
    bound: np.ndarray,
    maxflut: bool,
    budget: float | None,
    penalty: float,
) -> TrustRegionLP:
    """Linearised damping constraints (elastic slacks s), exact weight, bounds, trust region.

    Variables dz = step of x / scale and db = step of beta / q_ref; parameters
    g0 (damping values), Jz, Jb (their gradients), z0 (current x / scale), the
    trust radius and L, a factor of the quasi-Newton Hessian B = L^T L of the
    Lagrangian (objective term 1/2 |L [dz, db]|^2; L = 0 gives an LP).
    """
    n, m_g = space.size, len(bound)
    g0, Jz, Jb = cp.Parameter(m_g), cp.Parameter((m_g, n)), cp.Parameter(m_g)
    z0, radius = cp.Parameter(n), cp.Parameter(nonneg=True)
    dz, db, s = cp.Variable(n), cp.Variable(), cp.Variable(m_g, nonneg=True)
    L = cp.Parameter((n + 1, n + 1))
    zl, zu = space.lower / space.scale, space.upper / space.scale
    cz = c * space.scale / w0
    cons = [
        g0 + Jz @ dz + (Jb * db if maxflut else 0) <= bound + s,
        z0 + dz >= zl,
        z0 + dz <= zu,
        cp.abs(dz) <= radius,
    ]
    if maxflut:
        cons += [cp.abs(db) <= radius]
        if budget is not None:
            cons.append(cz @ (z0 + dz) <= (budget - w_fixed) / w0)
        objective = -db + penalty * cp.sum(s)
    else:
        cons.append(db == 0)
        objective = cz @ dz + penalty * cp.sum(s)
    objective = objective + 0.5 * cp.sum_squares(
        L @ cp.hstack([dz, cp.reshape(db, (1,), order="F")])
    )
    return TrustRegionLP(
        cp.Problem(cp.Minimize(objective), cons), g0, Jz, Jb, z0, radius, dz, db, L, cons[0]
    )


def _factor(B: np.ndarray) -> np.ndarray:
    """L with L^T L = B+, the positive semi-definite part of B (zero stays zero).

    The damped BFGS update keeps B positive semi-definite in exact arithmetic;
    on large design spaces (198 variables) rounding leaves eigenvalues below
    -1e-12 trace(B), where a Cholesky factorisation fails. L = diag(sqrt(w+)) V^T
    from B = V diag(w) V^T drops them.
    """
    if not np.any(B):
        return B
    w, V = np.linalg.eigh(0.5 * (B + B.T))
    return np.sqrt(np.clip(w, 0.0, None))[:, None] * V.T


def _bfgs(B: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Damped BFGS update of the Lagrangian Hessian (Powell), from B = 0 by scaling."""
    if not np.any(B):
        sy, yy = float(s @ y), float(y @ y)
        if sy <= 0.0 or yy == 0.0:
            return B
        B = (yy / sy) * np.eye(len(s))
    Bs = B @ s
    sBs = float(s @ Bs)
    if sBs <= 0.0:
        return B
    sy = float(s @ y)
    if sy < 0.2 * sBs:
        theta = 0.8 * sBs / (sBs - sy)
        y = theta * y + (1.0 - theta) * Bs
        sy = float(s @ y)
    return B - np.outer(Bs, Bs) / sBs + np.outer(y, y) / sy


@dataclass
class SCPResult:
    """Outcome of ``scp`` (same meaning as the Ipopt result fields; ``g``: the damping
    measures at (x, beta), as the NLP's constraints)."""

    x: np.ndarray
    beta: float
    g: np.ndarray
    ok: bool
    message: str
    iterations: int
    evaluations: int
    history: dict[str, list[float]]
    solve_seconds: list[float]


def scp(
    model: StructuralModel,
    space: DesignSpace,
    dspec: DampingSpec,
    bound: np.ndarray,
    w_vec: np.ndarray,
    objective: str,
    budget: float | None,
    q_ref: float,
    x0: np.ndarray,
    max_iter: int = 100,
    tol: float = 1e-7,
    penalty: float = 100.0,
) -> SCPResult:
    """Sequential convex programming with a trust region and an exact weight budget.

    Each iteration linearises the damping constraints (exact gradients) and
    solves one LP (elastic: slacks s >= 0 with penalty), accepts or rejects
    the step on the true model with the merit objective - penalty * sum of
    violations, and adapts the trust radius. Variables are scaled: z = x /
    scale and, for max-flutter, b = beta / q_ref.
    """
    dm = DesignDamping(model, space, dspec)
    c, w_fixed = weight_coefficients(space, w_vec)
    m_g = len(bound)
    maxflut = objective == "max-flutter"
    w0 = float(c @ x0 + w_fixed)
    tr = trust_region_lp(space, c, w_fixed, w0, bound, maxflut, budget, penalty)
    g0, Jz, Jb, z0, radius, dz, db, lp = tr.g0, tr.Jz, tr.Jb, tr.z0, tr.radius, tr.dz, tr.db, tr.lp
    B = np.zeros((space.size + 1, space.size + 1))  # LP until the first accepted step

    def merit(g: np.ndarray, x: np.ndarray, b: float) -> float:
        obj = -b if maxflut else float(c @ x + w_fixed) / w0
        return obj + penalty * float(np.sum(np.maximum(g - bound, 0.0)))

    x = np.clip(np.asarray(x0, dtype=float), space.lower, space.upper)
    b = 0.95 if maxflut else 1.0
    r = 0.1
    hist: dict[str, list[float]] = {"obj": [], "inf_pr": [], "radius": []}
    times: list[float] = []
    g, Jx, Jbeta = dm.values(x, b * q_ref, True)
    iterations, ok, msg = 0, False, "iteration limit"
    for _ in range(max_iter):
        iterations += 1
        hist["obj"].append(-b if maxflut else float(c @ x + w_fixed) / w0)
        hist["inf_pr"].append(float(np.max(np.maximum(g - bound, 0.0))))
        hist["radius"].append(r)
        g0.value, Jz.value = g, Jx * space.scale
        Jb.value = Jbeta * q_ref if maxflut else np.zeros(m_g)
        z0.value, radius.value = x / space.scale, r
        tr.L.value = _factor(B)
        t0 = time.perf_counter()
        lp.solve(solver=LP_SOLVER)
        times.append(time.perf_counter() - t0)
        if lp.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            msg = f"LP subproblem {lp.status}"
            break
        step_z = np.asarray(dz.value).ravel()
        step_b = float(db.value) if maxflut else 0.0
        current = merit(g, x, b)
        predicted = current - (float(lp.value) + (-b if maxflut else float(c @ x + w_fixed) / w0))
        feasible = hist["inf_pr"][-1] < FEASIBLE
        if feasible and (predicted < tol or np.max(np.abs(step_z)) < tol):
            ok, msg = True, "converged: predicted merit decrease below tolerance"
            break
        x_new = np.clip(x + step_z * space.scale, space.lower, space.upper)
        b_new = b + step_b
        g_new, _, _ = dm.values(x_new, b_new * q_ref, False)
        actual = current - merit(g_new, x_new, b_new)
        rho = actual / predicted if predicted > 0 else -1.0
        if rho > 0.1:
            lam = np.maximum(np.asarray(tr.damping.dual_value).ravel(), 0.0)
            J_old = np.column_stack([Jx * space.scale, Jbeta * q_ref])
            x, b = x_new, b_new
            g, Jx, Jbeta = dm.values(x, b * q_ref, True)
            J_new = np.column_stack([Jx * space.scale, Jbeta * q_ref])
            if not maxflut:
                J_old[:, -1] = J_new[:, -1] = 0.0
            B = _bfgs(B, np.append(step_z, step_b), (J_new - J_old).T @ lam)
            if rho > 0.75:
                r = min(2.0 * r, 1.0)
        else:
            r *= 0.25
        if rho < 0.25:
            r *= 0.5
        if r < 1e-9:
            msg = "trust region collapsed"
            ok = hist["inf_pr"][-1] < FEASIBLE
            break
    beta = b * q_ref if maxflut else q_ref
    return SCPResult(x, beta, g, ok, msg, iterations, dm.evaluations, hist, times)
