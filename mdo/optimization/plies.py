"""Ply-count sizing of a zoned laminate: integer sequential linear programming in cvxpy.

The design is a count n_uz of plies (one side of the midplane) for every sizing
group u of ``[manufacturing]`` and zone z; the zone thickness of the group's
layers is x_uz = t_u n_uz with t_u the cured ply thickness. At a verified
design n_c the first flutter onsets q_k (k = 1..K, ``BRANCHES``) are linearised
with the exact gradients of the continuous model
(``mdo.optimization.optimize.flutter_gradient``, the implicit-function
derivative of the onset, as ``mdo allocate`` uses), and one mixed-integer LP
(HiGHS through cvxpy) is solved:

    maximise   tau - mu sum_uz e_uz
    subject to tau <= q_k + g_k . (t n - x_c)          (each onset k)
               w_fixed + c . (t n) <= budget            (exact laminate weight)
               n_min,u <= n_uz <= n_max,u, integer      (min / max plies)
               sum_u m_u d_u,ab <= max_drop,  d_u,ab >= |n_ua - n_ub|  (adjacent a, b)
               n_ua >= n_ub   (``monotone``: a nearer the key zone than b)
               e >= |n - n_c|,  sum e <= R              (L1 trust region, plies)

(m_u: layers in group u, balance pairs are merged groups, so their counts are
equal by construction). The problem is built once with cvxpy Parameters (q_k -
g_k . x_c, g_k t, n_c, R, mu: DPP), so every re-solve only changes parameter
values. The sizing (``size_plies``):

1. start: the rule-satisfying integer design nearest (L1, in plies) to the
   continuous optimum, ties broken by the linear model (mu large, R unlimited);
2. integer SCP: mu = 0, the trust region centred at the incumbent; every
   candidate is verified by the full flutter search (``analyse_flutter``); an
   improvement of the verified q is accepted (R doubles when the step used the
   whole region), anything else sets R to half the rejected step;
3. stop when the MILP predicts no improvement within R, or R < 1 ply.

``naive_rounding`` is the baseline it is compared with: each zone's continuous
thickness rounded to the nearest ply count, then repaired (without adding
weight) until the rules hold.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.aeroelastic.flutter import FlutterResult
from mdo.optimization.convex import weight_coefficients
from mdo.optimization.design import (
    DesignSpace,
    VariableGroup,
    design_space,
    laminate_weight_vector,
)
from mdo.optimization.optimize import flutter_gradient
from mdo.structure.model import StructuralModel
from mdo.structure.modes import AnalysisError
from mdo.structure.zones import PlyRules, layer_counts, rule_violations

#: Flutter onsets linearised in the MILP (the lowest ones of the verified design).
BRANCHES = 3

#: Mixed-integer LP solver (ships with cvxpy's HiGHS interface).
MILP_SOLVER = cp.HIGHS

#: Relative improvement of the verified flutter q that counts as one.
IMPROVEMENT = 1e-9

#: Largest number of MILP solves of one sizing.
MAX_SOLVES = 60

#: Smallest trust radius [plies] and relative improvement of the relaxed (real-valued) sizing.
RELAXED_RADIUS, RELAXED_IMPROVEMENT = 0.01, 1e-6


@dataclass(frozen=True)
class PlySpace:
    """Integer ply counts and the zoned thickness variables they stand for.

    Attributes
    ----------
    rules : PlyRules
        Zones, groups and rules.
    space : DesignSpace
        One thickness variable per group and zone (group by group, zones
        row-major), bounds min_plies t .. max_plies t.
    ply : np.ndarray
        Ply thickness t of each variable [length].
    lower, upper : np.ndarray
        Count bounds of each variable.
    weight : np.ndarray
        Laminate weight of one ply of each variable (both wings, both halves) [force].
    weight_fixed : float
        Weight of everything not sized [force].
    """

    rules: PlyRules
    space: DesignSpace
    ply: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    weight: np.ndarray
    weight_fixed: float

    @property
    def size(self) -> int:
        """Number of count variables (groups x zones)."""
        return len(self.ply)

    def x(self, n: np.ndarray) -> np.ndarray:
        """Zone thicknesses x = t n of counts n [length]."""
        return self.ply * np.asarray(n, dtype=float)

    def plies(self, x: np.ndarray) -> np.ndarray:
        """Counts (not rounded) of zone thicknesses x."""
        return np.asarray(x, dtype=float) / self.ply

    def groups(self, n: np.ndarray) -> list[np.ndarray]:
        """The counts of each group, (rows, columns)."""
        zones = self.rules.grid.size
        return [
            np.asarray(n)[k * zones : (k + 1) * zones].reshape(self.rules.grid.shape)
            for k in range(len(self.rules.groups))
        ]

    def by_layer(self, n: np.ndarray) -> dict[int, np.ndarray]:
        """The counts of each sized layer, (rows, columns) (real-valued as given)."""
        return layer_counts(self.rules, self.groups(np.asarray(n, dtype=float)))

    def total_weight(self, n: np.ndarray) -> float:
        """Laminate weight of counts n [force]."""
        return self.weight_fixed + float(self.weight @ np.asarray(n, dtype=float))


def ply_space(model: StructuralModel, rules: PlyRules) -> PlySpace:
    """The ``PlySpace`` of the zoned layers of ``model`` (their fields are ``ZonedField``)."""
    groups = [
        VariableGroup(
            "thickness", g.layers, g.min_plies * g.ply_thickness, g.max_plies * g.ply_thickness
        )
        for g in rules.groups
    ]
    space = design_space(model.aircraft, model.layout, model.p0, groups)
    zones = rules.grid.size
    ply = np.concatenate([np.full(zones, g.ply_thickness) for g in rules.groups])
    lower = np.concatenate([np.full(zones, g.min_plies) for g in rules.groups])
    upper = np.concatenate([np.full(zones, g.max_plies) for g in rules.groups])
    c, w_fixed = weight_coefficients(space, laminate_weight_vector(model, model.aircraft.units.g))
    return PlySpace(rules, space, ply, lower, upper, c * ply, w_fixed)


def least_weight(ps: PlySpace) -> float:
    """Weight of the lightest design the rules allow: min_plies everywhere [force].

    A uniform count satisfies every drop and continuity rule, and the weight is
    increasing in every count, so no rule-satisfying design is lighter.
    """
    return ps.total_weight(ps.lower)


# --- the mixed-integer LP ---------------------------------------------------------------


@dataclass
class PlyMILP:
    """The MILP of the module docstring, compiled once; Parameters change per solve."""

    problem: cp.Problem
    n: cp.Variable
    tau: cp.Variable
    offset: cp.Parameter
    gain: cp.Parameter
    center: cp.Parameter
    radius: cp.Parameter
    mu: cp.Parameter
    integer: bool = True
    seconds: list[float] = field(default_factory=list)
    compile_seconds: list[float] = field(default_factory=list)
    solver_seconds: list[float] = field(default_factory=list)

    def solve(self) -> tuple[np.ndarray, float]:
        """(counts, predicted q) of the current parameter values; raises AnalysisError.

        Records the wall time of the solve, cvxpy's compilation time (the whole
        canonicalisation on the first solve, only the parameter update later) and
        the solver's own time.
        """
        t0 = time.perf_counter()
        self.problem.solve(solver=MILP_SOLVER)
        self.seconds.append(time.perf_counter() - t0)
        self.compile_seconds.append(float(self.problem.compilation_time or 0.0))
        self.solver_seconds.append(float(self.problem.solver_stats.solve_time or 0.0))
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise AnalysisError(f"ply-count MILP {self.problem.status}")
        n = np.asarray(self.n.value, dtype=float).ravel()
        return (np.rint(n) if self.integer else n), float(self.tau.value)


def _differences(ps: PlySpace, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Rows n_ua - n_ub for every group u and zone pair (a, b), pair by pair."""
    zones = ps.rules.grid.size
    groups = len(ps.rules.groups)
    A = np.zeros((len(pairs) * groups, ps.size))
    for p, (a, b) in enumerate(pairs):
        for u in range(groups):
            A[p * groups + u, u * zones + a] = 1.0
            A[p * groups + u, u * zones + b] = -1.0
    return A


def ply_milp(
    ps: PlySpace, budget: float, branches: int = BRANCHES, integer: bool = True
) -> PlyMILP:
    """Build the sizing MILP once (module docstring); checked to be DPP.

    ``integer`` False relaxes the counts to real numbers (an LP: the same rules
    on a continuous laminate, ``size_plies(..., integer=False)``).
    """
    rules, N = ps.rules, ps.size
    n = cp.Variable(N, integer=integer)
    tau = cp.Variable()
    e = cp.Variable(N, nonneg=True)
    offset, gain = cp.Parameter(branches), cp.Parameter((branches, N))
    center, radius, mu = cp.Parameter(N), cp.Parameter(nonneg=True), cp.Parameter(nonneg=True)
    cons = [
        tau <= offset + gain @ n,
        ps.weight @ n <= budget - ps.weight_fixed,
        n >= ps.lower,
        n <= ps.upper,
        e >= n - center,
        e >= center - n,
        cp.sum(e) <= radius,
    ]
    pairs = rules.grid.adjacent()
    if rules.max_drop is not None and pairs:
        A = _differences(ps, pairs)
        d = cp.Variable(A.shape[0], nonneg=True)
        layers = np.array([len(g.layers) for g in rules.groups], dtype=float)
        S = np.kron(np.eye(len(pairs)), layers[None, :])  # plies dropped per pair
        cons += [d >= A @ n, d >= -(A @ n), S @ d <= rules.max_drop]
    ordered = rules.ordered_pairs()
    if ordered:
        cons.append(_differences(ps, ordered) @ n >= 0)
    problem = cp.Problem(cp.Maximize(tau - mu * cp.sum(e)), cons)
    if not problem.is_dpp():
        raise AssertionError("the ply MILP must be DPP (re-solved with new parameters)")
    return PlyMILP(problem, n, tau, offset, gain, center, radius, mu, integer)


# --- linearisation and verification -----------------------------------------------------


@dataclass(frozen=True)
class Linearisation:
    """The lowest flutter onsets of a design and their exact gradients.

    Attributes
    ----------
    q : np.ndarray
        Onset dynamic pressures q_k, ascending [force/length^2].
    gradient : np.ndarray
        d q_k / dx, (K, variables) [force/length^2 per length].
    """

    q: np.ndarray
    gradient: np.ndarray


def linearise(
    model: StructuralModel, space: DesignSpace, x: np.ndarray, res: FlutterResult, count: int
) -> Linearisation:
    """Gradients of the first ``count`` onsets of ``res`` (the design x): each by
    ``flutter_gradient`` with that crossing taken as the flutter point."""
    onsets = [c for c in res.crossings if c.kind == "onset" and c.q > 0.0][:count]
    if res.q_flutter is None or not onsets:
        raise AnalysisError("the design has no flutter onset to linearise")
    grads = [
        flutter_gradient(model, space, x, dataclasses.replace(res, q_flutter=c.q)) for c in onsets
    ]
    return Linearisation(np.array([c.q for c in onsets]), np.array(grads))


def _set_model(milp: PlyMILP, ps: PlySpace, lin: Linearisation, x_c: np.ndarray) -> None:
    """Parameters of the linear model tau <= q_k + g_k . (t n - x_c), slots padded with k = 1."""
    K = milp.offset.shape[0]
    idx = [min(k, len(lin.q) - 1) for k in range(K)]
    q, g = lin.q[idx], lin.gradient[idx]
    milp.offset.value = q - g @ x_c
    milp.gain.value = g * ps.ply[None, :]


@dataclass(frozen=True)
class Candidate:
    """A verified design.

    Attributes
    ----------
    n : np.ndarray or None
        Ply counts (None for a continuous design).
    x : np.ndarray
        Zone thicknesses [length].
    flutter : FlutterResult
        Full flutter search of the design.
    weight : float
        Laminate weight of both wings [force].
    """

    n: np.ndarray | None
    x: np.ndarray
    flutter: FlutterResult
    weight: float

    @property
    def q(self) -> float:
        """First onset (``-inf`` when the search found none: never an improvement)."""
        return -math.inf if self.flutter.q_flutter is None else self.flutter.q_flutter


def evaluate(model: StructuralModel, ps: PlySpace, n: np.ndarray, q_max: float) -> Candidate:
    """Flutter search (``analyse_flutter`` up to q_max) and weight of counts n."""
    n = np.asarray(n, dtype=float)
    x = ps.x(n)
    res = analyse_flutter(model, ps.space.p(x), q_max)
    return Candidate(n, x, res, ps.total_weight(n))


# --- naive rounding ---------------------------------------------------------------------


def repair(ps: PlySpace, n: np.ndarray) -> np.ndarray:
    """Counts n made to satisfy the rules without adding weight (the naive repair).

    Each count is clipped into its bounds; then, until nothing changes, a zone
    holding more plies than its neighbour nearer the key zone is lowered to it
    (``monotone``), and across every edge where more than ``max_drop`` plies
    end the thicker zone of the group with the largest step loses one ply.
    Counts only decrease, so the loop ends.
    """
    rules, zones = ps.rules, ps.rules.grid.size
    n = np.clip(np.rint(n), ps.lower, ps.upper).astype(int)
    groups = len(rules.groups)
    layers = np.array([len(g.layers) for g in rules.groups])
    changed = True
    while changed:
        changed = False
        for a, b in rules.ordered_pairs():
            for u in range(groups):
                ia, ib = u * zones + a, u * zones + b
                if n[ib] > n[ia]:
                    n[ib], changed = n[ia], True
        if rules.max_drop is None:
            continue
        for a, b in rules.grid.adjacent():
            while True:
                step = np.array([n[u * zones + a] - n[u * zones + b] for u in range(groups)])
                if int(np.sum(layers * np.abs(step))) <= rules.max_drop:
                    break
                u = int(np.argmax(np.abs(step)))
                i = u * zones + (a if step[u] > 0 else b)
                n[i] -= 1
                changed = True
    return n.astype(float)


def naive_rounding(ps: PlySpace, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rounded, repaired): nearest ply counts of zone thicknesses x, and those repaired."""
    rounded = np.clip(np.rint(ps.plies(x)), ps.lower, ps.upper)
    return rounded, repair(ps, rounded)


# --- the sizing ---------------------------------------------------------------------------


@dataclass
class Sizing:
    """Outcome of ``size_plies``.

    Attributes
    ----------
    start : Candidate
        The rule-satisfying design nearest the continuous optimum (first MILP).
    best : Candidate
        The sized design: the best verified candidate.
    steps : list of dict
        One record per MILP solve: stage, radius, predicted and verified q, accepted.
    reason : str
        Why the iteration stopped.
    solve_seconds : list of float
        Wall time of each MILP solve (the first compiles the problem).
    compile_seconds, solver_seconds : list of float
        cvxpy's compilation time and the solver's time of each solve.
    evaluations : int
        Flutter searches of candidates.
    seconds : float
        Wall time of the sizing.
    """

    start: Candidate
    best: Candidate
    steps: list[dict[str, Any]]
    reason: str
    solve_seconds: list[float]
    evaluations: int
    seconds: float
    compile_seconds: list[float] = field(default_factory=list)
    solver_seconds: list[float] = field(default_factory=list)

    @property
    def solves(self) -> int:
        """Number of MILP solves."""
        return len(self.solve_seconds)


def size_plies(
    model: StructuralModel,
    ps: PlySpace,
    budget: float,
    x_start: np.ndarray,
    start_flutter: FlutterResult,
    q_max: float,
    max_solves: int = MAX_SOLVES,
    integer: bool = True,
) -> Sizing:
    """Integer SCP from the continuous design x_start (module docstring).

    Parameters
    ----------
    model, ps
        The zoned model and its ply space.
    budget : float
        Laminate weight allowed [force].
    x_start, start_flutter
        The continuous optimum and its flutter search (linearised for the start).
    q_max : float
        Top of every verification search [force/length^2].
    max_solves : int
        Limit on the MILP solves.
    integer : bool
        False: the same iteration on real-valued counts (LPs), the best laminate the
        rules allow without whole plies; the radius then halves down to
        ``RELAXED_RADIUS`` plies and improvements count from ``RELAXED_IMPROVEMENT``.
    """
    t0 = time.perf_counter()
    milp = ply_milp(ps, budget, integer=integer)
    space = ps.space
    cache: dict[tuple[float, ...], Candidate] = {}
    min_radius = 1.0 if integer else RELAXED_RADIUS
    better = IMPROVEMENT if integer else RELAXED_IMPROVEMENT

    def verified(n: np.ndarray) -> Candidate:
        key = tuple(np.round(n, 9).tolist())
        if key not in cache:
            cache[key] = evaluate(model, ps, n, q_max)
        return cache[key]

    lin = linearise(model, space, x_start, start_flutter, BRANCHES)
    _set_model(milp, ps, lin, x_start)
    milp.center.value = ps.plies(x_start)
    milp.radius.value = float(ps.size * (np.max(ps.upper) + 1.0))
    milp.mu.value = 10.0 * float(np.max(np.abs(lin.gradient * ps.ply[None, :]))) + 1e-12
    n, predicted = milp.solve()
    best = start = verified(n)
    steps = [_step("start", None, predicted, start.q, start.weight, True)]
    milp.mu.value = 0.0
    radius = float(ps.rules.grid.size)
    reason = f"MILP solve limit ({max_solves}) reached"
    lin_at = None
    while len(milp.seconds) < max_solves:
        if lin_at is not best:
            lin = linearise(model, space, best.x, best.flutter, BRANCHES)
            lin_at = best
            _set_model(milp, ps, lin, best.x)
            milp.center.value = best.n
        milp.radius.value = radius
        n, predicted = milp.solve()
        if predicted <= best.q * (1.0 + better) or np.allclose(n, best.n, rtol=0, atol=1e-9):
            reason = f"no predicted improvement within the trust region ({radius:.3g} plies)"
            steps.append(_step("scp", radius, predicted, None, best.weight, False))
            break
        cand = verified(n)
        accepted = cand.q > best.q * (1.0 + better)
        steps.append(_step("scp", radius, predicted, cand.q, cand.weight, accepted))
        if accepted:
            used = float(np.sum(np.abs(n - best.n)))
            best = cand
            if used >= radius * (1.0 - 1e-6) - (0.5 if integer else 0.0):
                radius = min(2.0 * radius, float(np.sum(ps.upper - ps.lower)))
        else:  # shrink below the rejected step, so the next candidate differs
            used = float(np.sum(np.abs(n - best.n)))
            radius = 0.5 * min(radius, used)
            radius = math.floor(radius) if integer else radius
            if radius < min_radius:
                reason = f"trust region below {min_radius:g} ply: no verified improvement"
                break
    return Sizing(
        start,
        best,
        steps,
        reason,
        milp.seconds,
        len(cache),
        time.perf_counter() - t0,
        milp.compile_seconds,
        milp.solver_seconds,
    )


def _step(
    stage: str, radius: float, predicted: float, q: float | None, weight: float, accepted: bool
) -> dict[str, Any]:
    return {
        "stage": stage,
        "radius": radius,
        "predicted_q": predicted,
        "q": q,
        "weight": weight,
        "accepted": accepted,
    }


def violations(ps: PlySpace, n: np.ndarray, budget: float) -> list[str]:
    """Every rule counts n break (``rule_violations``) and the weight budget."""
    out = rule_violations(ps.rules, ps.by_layer(n))
    w = ps.total_weight(n)
    if w > budget * (1.0 + 1e-12):
        out.append(f"weight {w:.6g} above the budget {budget:.6g}")
    return out
