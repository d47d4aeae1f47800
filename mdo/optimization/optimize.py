"""Flutter optimization with Ipopt (CasADi ``nlpsol``) and verification of the optimum.

Bound form (docs/optimization.md): maximise beta, a lower bound on the flutter
dynamic pressure, over the design x subject to

    g_jk = Re(lambda_j) / omega_1 at q = s_k beta  <=  -margin 4 s_k (1 - s_k)

for the K least-damped roots j at every level s_k = k/L (k = 1..L), and the
exact linear laminate-weight budget. The converse problem minimises the weight
with beta fixed at the required q. After Ipopt returns, the full flutter
search runs on the optimum; only a converged and verified optimum is reported
as such.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from mdo.aeroelastic.aerodynamics import Flight
from mdo.aeroelastic.analysis import analyse_flutter
from mdo.aeroelastic.envelope import MachPoint
from mdo.aeroelastic.flutter import STATICALLY_UNSTABLE, FlutterResult
from mdo.files import json_number
from mdo.optimization.convex import Projection, minimum_gauge_design, project, scp
from mdo.optimization.design import DesignSpace, laminate_weight_vector
from mdo.optimization.sensitivities import (
    DampingSpec,
    DesignDamping,
    DesignDampingCallback,
    DesignFrequencies,
    DesignFrequencyCallback,
    Root,
    elastic_frequencies,
    root_design_gradients,
)
from mdo.refinement import finer
from mdo.structure.model import StructuralModel, build_structural_model
from mdo.structure.modes import AnalysisError

#: Relative agreement required between the NLP's beta and the verification sweep.
VERIFY_RTOL = 1e-4

#: A max-flutter bound beta within this of q_cap is at the cap.
CAP_RTOL = 1e-6

#: Upper bound of beta / (baseline flutter q) in the NLP.
BETA_CAP = 200.0

#: Start and lower bound of the NLP's beta / q_ref (max-flutter).
BETA_START, BETA_LOW = 0.95, 0.05

#: Ipopt statuses accepted as converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class Condition:
    """One flight condition of a min-weight problem with several (an envelope).

    Attributes
    ----------
    label : str
        Name in reports, e.g. ``"Mach 2"``.
    flight : Flight
        The flight condition of its damping constraint and verification.
    q_required : float
        The design must be flutter-free up to it there [force/length^2].
    """

    label: str
    flight: Flight
    q_required: float


@dataclass(frozen=True)
class ConditionResult:
    """The verification of a design at one ``Condition``.

    Attributes
    ----------
    label : str
        The condition's label.
    q_required : float
        Its required q [force/length^2].
    q_searched : float
        Top of the verification search [force/length^2].
    flutter : FlutterResult or None
        The flutter search there (None when it failed).
    ok : bool
        True when the first onset does not lie below ``q_required``.
    reason : str
        Why not, else ''.
    """

    label: str
    q_required: float
    q_searched: float
    flutter: FlutterResult | None
    ok: bool
    reason: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        fr = self.flutter
        return {
            "label": self.label,
            "q_required": self.q_required,
            "q_flutter": None if fr is None else fr.q_flutter,
            "q_searched": self.q_searched,
            "mechanism": None if fr is None else fr.mechanism,
            "ok": self.ok,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class OptimizationSpec:
    """The optimization problem of a problem file.

    Attributes
    ----------
    objective : str
        ``"max-flutter"`` or ``"min-weight"``.
    weight_budget : float or None
        Laminate weight of both wings allowed [force] (max-flutter).
    q_required : float or None
        Required flutter dynamic pressure (min-weight) [force/length^2].
    levels : int
        L, grid levels s_k = k / L of the damping constraint.
    modes : int
        K, roots constrained per level.
    margin : float
        Peak of the damping bound curve margin 4 s (1 - s).
    ipopt : dict
        Extra Ipopt options.
    solver : str
        ``"ipopt"`` or ``"scp"`` (sequential convex programming, ``mdo.optimization.convex``).
    min_first_hz, min_separation_hz : float or None
        Optional frequency constraints: first elastic frequency >= min_first_hz,
        second minus first >= min_separation_hz [Hz] (Ipopt only).
    exchanged : tuple of float
        Levels (fractions of beta, below 1) added by the exchange rounds of
        ``optimize`` where a verification found a crossing between the grid levels.
    q_cap : float or None
        Highest flutter q a max-flutter optimum is pushed to [force/length^2]:
        at the cap the design only needs to be flutter-free up to it.
    conditions : tuple of Condition
        Min-weight with several flight conditions (an envelope): flutter-free up
        to each one's q_required at its flight condition, instead of
        ``q_required`` at the model's.
    """

    objective: str
    weight_budget: float | None
    q_required: float | None
    levels: int
    modes: int
    margin: float
    ipopt: dict[str, Any] = field(default_factory=dict)
    solver: str = "ipopt"
    min_first_hz: float | None = None
    min_separation_hz: float | None = None
    exchanged: tuple[float, ...] = ()
    q_cap: float | None = None
    conditions: tuple[Condition, ...] = ()

    @property
    def level_fractions(self) -> tuple[float, ...]:
        """s_k = k / L and the exchanged levels, ascending."""
        grid = {(k + 1) / self.levels for k in range(self.levels)}
        return tuple(sorted(grid | set(self.exchanged)))

    @property
    def budget_limit(self) -> float | None:
        """The weight budget that constrains the design (max-flutter), else None."""
        return self.weight_budget if self.objective == "max-flutter" else None

    @property
    def frequency_constrained(self) -> bool:
        """True when a natural-frequency constraint is set."""
        return self.min_first_hz is not None or self.min_separation_hz is not None

    def bound(self) -> np.ndarray:
        """Upper bound of each damping constraint (level by level, K per level)."""
        s = np.repeat(self.level_fractions, self.modes)
        return -self.margin * 4.0 * s * (1.0 - s)


@dataclass
class OptimizationResult:
    """Outcome of ``optimize``; ``status`` is ``"converged"`` only when verified."""

    status: str
    reason: str
    solver_status: str
    iterations: int
    x0: np.ndarray
    x: np.ndarray
    beta: float
    weight0: float
    weight: float
    baseline: FlutterResult
    optimum: FlutterResult | None
    history: dict[str, list[float]]
    active: list[str]
    seconds: float
    evaluations: int
    solver: str = "ipopt"
    projection: Projection | None = None
    subproblem_seconds: list[float] = field(default_factory=list)
    level: str = ""
    finer: FinerCheck | None = None
    refinements: int = 0
    exchanges: int = 0
    exchanged: tuple[float, ...] = ()
    per_condition: tuple[ConditionResult, ...] = ()
    envelope: tuple[MachPoint, ...] = ()


@dataclass(frozen=True)
class FinerCheck:
    """The optimum re-analysed on the next finer discretisation level.

    Attributes
    ----------
    level : str or None
        The finer level (None when the optimum's level is the last one).
    q_flutter : float or None
        First onset there [force/length^2].
    change : float
        |q_finer - q| / q_finer: the estimated discretisation error of the optimum.
    tolerance : float
        ``ritz.tolerance``.
    """

    level: str | None
    q_flutter: float | None
    change: float
    tolerance: float

    @property
    def ok(self) -> bool:
        """True when the finer level confirms the optimum within the tolerance."""
        return self.level is not None and self.change <= self.tolerance

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "finer_level": self.level,
            "q_flutter_finer": self.q_flutter,
            "relative_change": json_number(self.change),
            "tolerance": self.tolerance,
            "confirmed": self.ok,
        }


@dataclass(frozen=True)
class _Start:
    """What every solver path of ``optimize`` starts from.

    Attributes
    ----------
    baseline : FlutterResult
        Flutter of the nominal design.
    w_vec : np.ndarray
        Laminate weight per parameter (weight = w_vec @ p) [force].
    weight0 : float
        Weight of the nominal design [force].
    projection : Projection
        The start design moved into the budget and the gauges.
    q_ref : float
        Reference q of the damping constraint: the baseline's flutter q
        (max-flutter, the NLP bound is beta = s q_ref) or q_required (min-weight).
    t0 : float
        ``time.perf_counter()`` when the optimization began.
    x_init, beta_init : np.ndarray or None, float
        Where the NLP starts: the design (default: the projected start) and
        beta / q_ref (max-flutter); an exchange round starts from the last candidate.
    """

    baseline: FlutterResult
    w_vec: np.ndarray
    weight0: float
    projection: Projection
    q_ref: float
    t0: float
    x_init: np.ndarray | None = None
    beta_init: float = BETA_START

    def result(self, spec: OptimizationSpec, **fields: Any) -> OptimizationResult:
        """An ``OptimizationResult`` from this start; ``fields`` override the defaults
        (nothing moved: the projected start design, its weight, no iterations)."""
        x0 = self.projection.x
        defaults: dict[str, Any] = {
            "iterations": 0,
            "x0": x0,
            "x": x0,
            "beta": self.q_ref,
            "weight0": self.weight0,
            "weight": self.weight0,
            "baseline": self.baseline,
            "optimum": None,
            "history": {},
            "active": [],
            "evaluations": 0,
            "solver": spec.solver,
            "projection": self.projection,
        }
        seconds = time.perf_counter() - self.t0
        return OptimizationResult(**{**defaults, "seconds": seconds, **fields})


def _start(
    model: StructuralModel,
    space: DesignSpace,
    spec: OptimizationSpec,
    x_start: np.ndarray | None,
) -> _Start:
    """Baseline flutter, weights and the projected start (raises AnalysisError)."""
    if model.flight is None:
        raise AnalysisError("optimization needs a [flight] section")
    t0 = time.perf_counter()
    baseline = analyse_flutter(model, space.p(space.x0))
    w_vec = laminate_weight_vector(model, model.aircraft.units.g)
    start = space.x0 if x_start is None else np.asarray(x_start, dtype=float)
    projection = project(space, w_vec, spec.budget_limit, start)
    if spec.objective == "max-flutter" and baseline.q_flutter is None:
        raise AnalysisError(
            "the baseline design does not flutter below q_max: raise "
            "flight.q_max or flight.lambda_a_max"
        )
    if spec.objective == "max-flutter" and baseline.q_flutter <= 0.0:
        raise AnalysisError(
            f"the baseline design is unstable from q = 0 ({baseline.description}), so there"
            f" is no flutter q to maximise: {STATICALLY_UNSTABLE}"
        )
    if spec.objective == "max-flutter":
        q_ref = baseline.q_flutter
    else:  # the largest required q of the conditions (result.beta of a min-weight run)
        q_ref = max(q for _, _, q in requirements(model, spec))
    weight0 = float(w_vec @ space.p(space.x0))
    return _Start(baseline, w_vec, weight0, projection, q_ref, t0)


def optimize(
    model: StructuralModel,
    space: DesignSpace,
    spec: OptimizationSpec,
    x_start: np.ndarray | None = None,
) -> OptimizationResult:
    """Solve the NLP from ``x_start`` (default: the nominal design clipped to the bounds).

    A minimum-weight problem whose minimum-gauge design already flutters above
    q_required returns that design without an NLP; otherwise Ipopt (or the
    convex SCP path, ``solver = "scp"``) solves it, and the optimum is verified
    by a full flutter search (``verify``).
    """
    start = _start(model, space, spec, x_start)
    if spec.objective == "min-weight":
        met = _minimum_gauge(model, space, spec, start)
        if met is not None:
            return met
    solve = _optimize_scp if spec.solver == "scp" else _optimize_ipopt
    res = solve(model, space, spec, start)
    for rounds in range(1, MAX_EXCHANGES + 1):
        missed = missed_levels(res)
        if not missed:
            break
        spec = dataclasses.replace(spec, exchanged=tuple(sorted({*spec.exchanged, *missed})))
        q_first = min(_onsets(res.optimum), default=res.beta)
        beta_init = min(BETA_START, 0.95 * q_first / start.q_ref)
        warm = dataclasses.replace(start, x_init=res.x, beta_init=max(beta_init, BETA_LOW))
        res = dataclasses.replace(solve(model, space, spec, warm), exchanges=rounds)
        if rounds == MAX_EXCHANGES and missed_levels(res):
            res.reason += f" (after {rounds} exchange rounds)"
    res.exchanged = spec.exchanged
    return res


#: Exchange rounds (``optimize``) before a candidate that still misses a crossing fails.
MAX_EXCHANGES = 4

#: Relative half-width of the cluster of levels an exchange adds around a crossing.
EXCHANGE_CLUSTER = 0.01


def _onsets(fr: FlutterResult | None) -> list[float]:
    return [] if fr is None else [c.q for c in fr.crossings if c.kind == "onset"]


def missed_levels(res: OptimizationResult) -> tuple[float, ...]:
    """Levels (fractions of beta) to add to the damping constraint of a candidate
    whose verification found a crossing below its bound beta.

    Every crossing below beta (onsets and restabilisations, so that a hump that
    crosses zero and returns between two levels is sampled on both sides and at
    its middle) gives its fraction s = q / beta and a cluster s (1 +- EXCHANGE_CLUSTER).
    Empty when the candidate verified, failed for another reason, or has no
    crossing below beta. With several conditions (``spec.conditions``) beta is
    each failed condition's q_required, and the levels join every condition's
    constraint.
    """
    if res.status == "converged" or not res.reason.startswith("verification:"):
        return ()
    searches = [
        (c.q_required, c.flutter) for c in res.per_condition if c.reason.startswith("verification:")
    ] or [(res.beta, res.optimum)]
    below = sorted(
        c.q / beta
        for beta, fr in searches
        if fr is not None
        for c in fr.crossings
        if 0.0 < c.q < beta * (1 - VERIFY_RTOL)
    )
    if not below:
        return ()
    middles = [0.5 * (a + b) for a, b in zip(below, below[1:], strict=False)]
    levels = {s * f for s in below for f in (1.0 - EXCHANGE_CLUSTER, 1.0, 1.0 + EXCHANGE_CLUSTER)}
    return tuple(sorted(s for s in levels | set(middles) if 0.0 < s < 1.0))


def _minimum_gauge(
    model: StructuralModel, space: DesignSpace, spec: OptimizationSpec, start: _Start
) -> OptimizationResult | None:
    """The minimum-gauge design when it already meets q_required (min-weight), else None.

    Every variable that weighs goes to the bound of least weight; the others
    (ply angles) keep their start values. The design is verified like any
    optimum (full flutter search, first onset not below q_required).
    """
    if spec.frequency_constrained:
        return None
    x = minimum_gauge_design(space, start.w_vec, start.projection.x)
    p = space.p(x)
    status, _, optimum, checks = _verified(model, spec, p, start.q_ref, True, "")
    if status != "converged" or optimum is None:
        return None
    onset = "none found" if optimum.q_flutter is None else f"q = {optimum.q_flutter:.6g}"
    met = "every condition's q_required is" if checks else f"q_required = {spec.q_required:.6g} is"
    reason = (
        f"{met} already met at the minimum gauges (first onset: {onset}): the"
        " minimum-gauge design is the optimum, no NLP was solved"
    )
    return start.result(
        spec,
        status="converged",
        reason=reason,
        solver_status="not run: minimum gauge meets q_required",
        x=x,
        weight=float(start.w_vec @ p),
        optimum=optimum,
        per_condition=checks,
    )


def damping_spec(model: StructuralModel, spec: OptimizationSpec, omega_ref: float) -> DampingSpec:
    """The damping constraint of ``spec`` on ``model`` (roots scaled by ``omega_ref``)."""
    return DampingSpec(
        spec.level_fractions, spec.modes, model.flight.airspeed, model.free, omega_ref
    )


@dataclass(frozen=True)
class _NLP:
    """The CasADi NLP of ``optimize``: problem, start, bounds and its callbacks."""

    problem: dict[str, Any]
    bounds: dict[str, np.ndarray]
    damping: list[DesignDampingCallback]
    frequencies: DesignFrequencyCallback | None

    @property
    def evaluations(self) -> int:
        """Eigen-analyses of the damping constraints."""
        return sum(cb.evaluations for cb in self.damping)

    @property
    def failures(self) -> list[str]:
        """Why the analysis failed at trial points, in order of the constraints."""
        return [f for cb in self.damping for f in cb.failures]


def _nlp(model: StructuralModel, space: DesignSpace, spec: OptimizationSpec, start: _Start) -> _NLP:
    """Variables z = x / scale (and beta / q_ref for max-flutter), objective, constraints.

    Constraints: the damping values below ``spec.bound()`` (at each condition of a
    min-weight problem with several), the weight within the budget (max-flutter),
    and the optional frequency constraints, all scaled to O(1).
    """
    z = ca.MX.sym("z", space.size)
    p = ca.mtimes(ca.DM(space.P), z * ca.DM(space.scale)) + ca.DM(space.p_fixed)
    maximise = spec.objective == "max-flutter"
    at = [("", model, start.q_ref)] if maximise else requirements(model, spec)
    omega = start.baseline.omega_1
    cbs = [
        DesignDampingCallback(
            f"damping{k}",
            DesignDamping(m, space, damping_spec(m, spec, omega)),
            q_ref,
            maximise,
        )
        for k, (_, m, q_ref) in enumerate(at)
    ]
    weight = ca.dot(ca.DM(start.w_vec), p) / start.weight0
    x_init = start.projection.x if start.x_init is None else start.x_init
    x0, lo, hi = x_init / space.scale, space.lower / space.scale, space.upper / space.scale
    if maximise:
        beta = ca.MX.sym("beta")
        w, objective = ca.vertcat(z, beta), -beta
        cap = BETA_CAP if spec.q_cap is None else min(BETA_CAP, spec.q_cap / start.q_ref)
        x0 = np.append(x0, min(start.beta_init, cap))
        lo, hi = np.append(lo, min(BETA_LOW, cap)), np.append(hi, cap)
    else:
        w, objective = z, weight
    bound = spec.bound()
    cons = [(cb(w), np.full(bound.size, -np.inf), bound) for cb in cbs]
    if maximise:
        cons.append((weight, [-np.inf], [spec.weight_budget / start.weight0]))
    fcb = None
    if spec.frequency_constrained:
        fcb = DesignFrequencyCallback("frequencies", DesignFrequencies(model, space, 2))
        freqs = fcb(z)
        if spec.min_first_hz is not None:
            cons.append((freqs[0] / spec.min_first_hz, [1.0], [np.inf]))
        if spec.min_separation_hz is not None:
            cons.append(((freqs[1] - freqs[0]) / spec.min_separation_hz, [1.0], [np.inf]))
    constraints, lbg, ubg = zip(*cons, strict=True)
    bounds = {
        "x0": x0,
        "lbx": lo,
        "ubx": hi,
        "lbg": np.concatenate(lbg),
        "ubg": np.concatenate(ubg),
    }
    return _NLP({"x": w, "f": objective, "g": ca.vertcat(*constraints)}, bounds, cbs, fcb)


def ipopt_options(spec: OptimizationSpec) -> dict[str, Any]:
    """Ipopt settings: limited-memory Hessian, hard bounds, the file's ``design.ipopt`` last."""
    opts: dict[str, Any] = {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.tol": 1e-7,
        "ipopt.bound_relax_factor": 0.0,  # gauges and the weight budget are hard limits
        "ipopt.sb": "yes",
        "ipopt.max_iter": 100,
        "ipopt.print_level": 5,
        "print_time": False,
    }
    return {**opts, **{f"ipopt.{k}": val for k, val in spec.ipopt.items()}}


@contextlib.contextmanager
def _interrupt_recorded() -> Iterator[list[bool]]:
    """Record a Ctrl-C (SIGINT) during an Ipopt solve, in the main thread.

    CasADi catches the KeyboardInterrupt raised in the NLP's callbacks and Ipopt
    returns NonIpopt_Exception_Thrown, which would be reported as a failed
    optimization; with the interrupt recorded the solve re-raises it (exit 130).
    The previous handler is restored on exit; outside the main thread (Dask
    workers) nothing is installed.
    """
    seen = [False]
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return

    def handler(signum: int, frame: Any) -> None:
        seen[0] = True
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


def _optimize_ipopt(
    model: StructuralModel, space: DesignSpace, spec: OptimizationSpec, start: _Start
) -> OptimizationResult:
    """Ipopt on the NLP (exact damping gradients), then the verification of its optimum."""
    nlp = _nlp(model, space, spec, start)
    solver = ca.nlpsol("flutter_nlp", "ipopt", nlp.problem, ipopt_options(spec))
    with _interrupt_recorded() as interrupted:
        try:
            sol = solver(**nlp.bounds)
        except RuntimeError as exc:
            error: RuntimeError | None = exc
        else:
            error = None
    if interrupted[0]:
        raise KeyboardInterrupt
    if error is not None:
        detail = "; ".join(nlp.failures[-1:]) or str(error).strip().splitlines()[-1]
        return start.result(
            spec,
            status="failed",
            reason=f"Ipopt stopped: {detail}",
            solver_status="error",
            evaluations=nlp.evaluations,
        )
    stats = solver.stats()
    w_opt = np.asarray(sol["x"]).ravel()
    # Ipopt relaxes bounds by ~1e-8: clip, so the minimum gauge holds exactly (the
    # verification below runs on the clipped design)
    x_opt = np.clip(w_opt[: space.size] * space.scale, space.lower, space.upper)
    maximise = spec.objective == "max-flutter"
    beta_opt = float(w_opt[space.size] * start.q_ref) if maximise else start.q_ref
    p_opt = space.p(x_opt)
    solver_status = str(stats.get("return_status", "unknown"))
    why = f"Ipopt returned {solver_status}"
    if nlp.failures:
        failures = nlp.failures
        why += f" (analysis failed at {len(failures)} trial points: {failures[-1]})"
    converged = solver_status in CONVERGED
    status, reason, optimum, checks = _verified(model, spec, p_opt, beta_opt, converged, why)
    if status == "converged" and nlp.frequencies is not None:
        reason = _frequency_violation(model, spec, p_opt)
        status = "failed" if reason else status
    its = stats.get("iterations", {})
    return start.result(
        spec,
        status=status,
        reason=reason,
        solver_status=solver_status,
        iterations=int(stats.get("iter_count", 0)),
        x=x_opt,
        beta=beta_opt,
        weight=float(start.w_vec @ p_opt),
        optimum=optimum,
        history={k: [float(v) for v in its.get(k, [])] for k in ("obj", "inf_pr", "inf_du")},
        active=_active(space, spec, x_opt, np.asarray(sol["g"]).ravel(), start.weight0),
        evaluations=nlp.evaluations,
        per_condition=checks,
    )


#: Times an optimum may move on to a finer level before it is reported not converged.
MAX_REFINEMENTS = 2


def check_finer(
    model: StructuralModel, space: DesignSpace, spec: OptimizationSpec, res: OptimizationResult
) -> tuple[FinerCheck, StructuralModel | None]:
    """Re-analyse a verified optimum on the next finer level (and return that model).

    Min-weight: every condition (or the one q_required) is re-analysed; the change
    is the largest relative change of min(q_F, CONDITION_SATURATION q_required)
    over them (an onset far above its requirement does not decide the design), the
    q reported the critical condition's.
    """
    tol = model.aircraft.ritz.tolerance
    fine_ac = finer(model.aircraft)
    if fine_ac is None or res.optimum is None:
        return FinerCheck(None, None, math.inf, tol), None
    fine_model = build_structural_model(fine_ac, model.flight)
    p = space.p(res.x)
    if spec.objective == "min-weight":
        checks = res.per_condition or (
            ConditionResult(
                "", res.beta, verification_q_max(model, res.beta), res.optimum, True, ""
            ),
        )
        change, q_crit, worst = 0.0, None, math.inf
        for check, (_, at, q_req) in zip(checks, requirements(fine_model, spec), strict=True):
            q_fine = analyse_flutter(at, p, check.q_searched).q_flutter
            top = CONDITION_SATURATION * q_req
            coarse = top if check.flutter.q_flutter is None else min(check.flutter.q_flutter, top)
            fine = top if q_fine is None else min(q_fine, top)
            change = max(change, abs(fine - coarse) / fine)
            if fine / q_req < worst:
                worst, q_crit = fine / q_req, q_fine
        return FinerCheck(fine_ac.ritz.label, q_crit, change, tol), fine_model
    q_max = verification_q_max(model, res.beta)
    q_fine = analyse_flutter(fine_model, p, q_max).q_flutter
    # stable up to q_max (an optimum at q_cap): compared as q_max
    coarse, fine = (q_max if q is None else q for q in (res.optimum.q_flutter, q_fine))
    return FinerCheck(fine_ac.ritz.label, q_fine, abs(fine - coarse) / fine, tol), fine_model


#: Min-weight: an onset above this times its q_required counts as met at any level (the
#: discretisation error of such an onset does not decide the design).
CONDITION_SATURATION = 2.0


def optimize_converged(
    model: StructuralModel,
    space: DesignSpace,
    spec: OptimizationSpec,
    x_start: np.ndarray | None = None,
) -> tuple[StructuralModel, OptimizationResult]:
    """``optimize``, then confirm the optimum on the next finer level.

    When the flutter q of the optimum moves by more than ``ritz.tolerance`` on
    the finer level, the optimization continues there, warm-started from the
    optimum (at most ``MAX_REFINEMENTS`` times); if it still moves, the result
    is reported failed. Returns the model of the final level and the result.
    """
    res = optimize(model, space, spec, x_start)
    for k in range(MAX_REFINEMENTS + 1):
        res.level, res.refinements = model.aircraft.ritz.label, k
        if res.status != "converged":
            return model, res
        check, fine_model = check_finer(model, space, spec, res)
        res.finer = check
        if check.ok or fine_model is None:
            if fine_model is None:
                res.status = "failed"
                res.reason = (
                    f"no finer level than {res.level} to confirm the optimum's discretisation error"
                )
            return model, res
        if k == MAX_REFINEMENTS:
            break
        model = fine_model
        spec = dataclasses.replace(spec, exchanged=res.exchanged)
        start = res.x0, res.projection  # the user's start, not the warm start below
        res = optimize(model, space, spec, res.x)
        res.x0, res.projection = start
    res.status = "failed"
    res.reason = (
        f"optimum not converged in the discretisation: its flutter q moves by"
        f" {100 * res.finer.change:.3g} % from {res.level} to {res.finer.level} (tolerance"
        f" {100 * res.finer.tolerance:.3g} %) after {MAX_REFINEMENTS} refinements"
    )
    return model, res


def _optimize_scp(
    model: StructuralModel, space: DesignSpace, spec: OptimizationSpec, start: _Start
) -> OptimizationResult:
    """The same problem with sequential convex programming (``mdo.optimization.convex.scp``)."""
    res = scp(
        model,
        space,
        damping_spec(model, spec, start.baseline.omega_1),
        spec.bound(),
        start.w_vec,
        spec.objective,
        spec.budget_limit,
        start.q_ref,
        start.projection.x,
        max_iter=3 * int(spec.ipopt.get("max_iter", 100)),
    )
    p_opt = space.p(res.x)
    status, reason, optimum = verify(
        model, spec, p_opt, res.beta, res.ok, f"SCP stopped: {res.message}"
    )
    weight = float(start.w_vec @ p_opt)
    return start.result(
        spec,
        status=status,
        reason=reason,
        solver_status=res.message,
        iterations=res.iterations,
        x=res.x,
        beta=res.beta,
        weight=weight,
        active=_active(space, spec, res.x, np.append(res.g, weight / start.weight0), start.weight0),
        optimum=optimum,
        history=res.history,
        evaluations=res.evaluations,
        subproblem_seconds=res.solve_seconds,
    )


def _frequency_violation(model: StructuralModel, spec: OptimizationSpec, p: np.ndarray) -> str:
    """'' when the frequency constraints hold at p (relative 1e-6), else the reason."""
    mats = model.evaluate(p)
    f, _ = elastic_frequencies(mats["M"], mats["Kc"], model.rigid, 2, False)
    tol = 1e-6
    if spec.min_first_hz is not None and f[0] < spec.min_first_hz * (1 - tol):
        return f"first elastic frequency {f[0]:.6g} Hz below {spec.min_first_hz:.6g} Hz"
    if spec.min_separation_hz is not None and f[1] - f[0] < spec.min_separation_hz * (1 - tol):
        return f"frequency separation {f[1] - f[0]:.6g} Hz below {spec.min_separation_hz:.6g} Hz"
    return ""


def verification_q_max(model: StructuralModel, beta: float) -> float:
    """Upper end of a verification sweep: max(q_max of the file, 1.5 beta)."""
    return max(model.flight.q_max, 1.5 * beta)


def _verified(
    model: StructuralModel,
    spec: OptimizationSpec,
    p_opt: np.ndarray,
    beta: float,
    solver_ok: bool,
    solver_reason: str,
) -> tuple[str, str, FlutterResult | None, tuple[ConditionResult, ...]]:
    """``verify_conditions`` for a problem with conditions, else ``verify`` (no checks)."""
    if spec.conditions:
        return verify_conditions(model, spec, p_opt, solver_ok, solver_reason)
    return (*verify(model, spec, p_opt, beta, solver_ok, solver_reason), ())


def verify(
    model: StructuralModel,
    spec: OptimizationSpec,
    p_opt: np.ndarray,
    beta: float,
    solver_ok: bool,
    solver_reason: str,
) -> tuple[str, str, FlutterResult | None]:
    """Full flutter search on an optimum; ("converged" | "failed", reason, result).

    Converged needs the solver's success and a first onset that agrees with the
    bound beta to VERIFY_RTOL (max-flutter; so no crossing lies below it) or does
    not lie below the required q (min-weight, and max-flutter with beta at q_cap).
    """
    optimum, reason = None, ""
    try:
        optimum = analyse_flutter(model, p_opt, verification_q_max(model, beta))
    except AnalysisError as exc:
        reason = f"verification sweep failed: {exc}"
    if not solver_ok:
        return "failed", solver_reason, optimum
    if optimum is None:
        return "failed", reason, None
    q_f = optimum.q_flutter
    capped = spec.q_cap is not None and beta >= spec.q_cap * (1.0 - CAP_RTOL)
    if capped and (q_f is None or q_f >= beta * (1.0 - VERIFY_RTOL)):
        return "converged", "", optimum  # flutter-free up to the cap: all that is asked
    if q_f is None:
        if spec.objective == "min-weight":
            return "converged", "", optimum  # flutter-free beyond the required q
        return "failed", "verification sweep found no flutter up to 1.5 beta", optimum
    if spec.objective == "max-flutter":
        if abs(q_f - beta) > VERIFY_RTOL * beta:
            where = "below" if q_f < beta else "above"
            return (
                "failed",
                (
                    f"verification: first crossing at q = {q_f:.8g} {where} the "
                    f"bound {beta:.8g} (relative {abs(q_f - beta) / beta:.2e} > "
                    f"{VERIFY_RTOL})"
                ),
                optimum,
            )
    elif q_f < beta * (1.0 - VERIFY_RTOL):
        return (
            "failed",
            (f"verification: flutter at q = {q_f:.8g} below the required {beta:.8g}"),
            optimum,
        )
    return "converged", "", optimum


def requirements(
    model: StructuralModel, spec: OptimizationSpec
) -> list[tuple[str, StructuralModel, float]]:
    """(label, model at its flight condition, q_required) of each requirement of a
    min-weight problem: ``spec.conditions``, or q_required at the model's flight."""
    if not spec.conditions:
        return [("", model, float(spec.q_required))]
    return [
        (c.label, dataclasses.replace(model, flight=c.flight), c.q_required)
        for c in spec.conditions
    ]


def _margin(check: ConditionResult) -> float:
    """q_F / q_required of a verified condition (inf when stable, -inf when not searched)."""
    if check.flutter is None:
        return -math.inf
    q = check.flutter.q_flutter
    return math.inf if q is None else q / check.q_required


def verify_conditions(
    model: StructuralModel,
    spec: OptimizationSpec,
    p_opt: np.ndarray,
    solver_ok: bool,
    solver_reason: str,
) -> tuple[str, str, FlutterResult | None, tuple[ConditionResult, ...]]:
    """``verify`` at every condition of a min-weight problem with ``spec.conditions``.

    Returns status, reason, the search at the critical condition (lowest
    q_F / q_required) and every condition's check; converged only when the
    solver succeeded and every condition is flutter-free up to its q_required.
    """
    checks = []
    for label, at, q_req in requirements(model, spec):
        status, reason, fr = verify(at, spec, p_opt, q_req, True, "")
        if reason.startswith("verification: "):
            reason = f"verification: {label}: {reason.removeprefix('verification: ')}"
        elif reason:
            reason = f"{label}: {reason}"
        q_top = verification_q_max(at, q_req)
        checks.append(ConditionResult(label, q_req, q_top, fr, status == "converged", reason))
    critical = min(checks, key=_margin).flutter
    failed = [c.reason for c in checks if not c.ok]
    if not solver_ok:
        return "failed", solver_reason, critical, tuple(checks)
    if failed:
        return "failed", "; ".join(failed), critical, tuple(checks)
    return "converged", "", critical, tuple(checks)


def _active(
    space: DesignSpace,
    spec: OptimizationSpec,
    x: np.ndarray,
    g: np.ndarray,
    weight0: float,
    tol: float = 1e-6,
) -> list[str]:
    """Names of the constraints and bounds active at the solution."""
    out = []
    labels = [c.label + ", " for c in spec.conditions] or [""]
    bound = np.tile(spec.bound(), len(labels))
    k = len(bound)
    for i in np.nonzero(g[:k] > bound - tol)[0]:
        at, j = divmod(int(i), len(spec.bound()))
        lvl, rank = divmod(j, spec.modes)
        out.append(f"damping[{labels[at]}s={spec.level_fractions[lvl]:.3g}, root {rank + 1}]")
    budget = spec.budget_limit
    if budget is not None and g[k] > budget / weight0 - tol:
        out.append("weight budget")
    for name, xi, lo, hi, sc in zip(
        space.names, x, space.lower, space.upper, space.scale, strict=True
    ):
        if xi <= lo + tol * sc:
            out.append(f"{name} at lower bound")
        elif xi >= hi - tol * sc:
            out.append(f"{name} at upper bound")
    return out


def flutter_gradient(
    model: StructuralModel, space: DesignSpace, x: np.ndarray, result: FlutterResult
) -> np.ndarray:
    """d q_F / dx at a simple flutter root, by the implicit function theorem.

    Re lambda(q_F(x), x) = 0 gives dq_F/dx = -(d Re lambda/dx) / (d Re lambda/dq),
    both from the eigenvectors of the root by the adjoint contraction
    (``sensitivities.root_design_gradients``).
    """
    if result.q_flutter is None:
        raise AnalysisError("no flutter point to differentiate")
    mats = model.evaluate(space.p(x))
    q = result.q_flutter
    lam = next(c.lam for c in result.crossings if c.q == q)
    d_x, d_q = root_design_gradients(model, space, x, mats, [Root(complex(lam), q, 1.0)])
    return -d_x[0] / d_q[0]
