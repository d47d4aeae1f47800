"""Optimization cost: Ipopt with exact sensitivities vs SLSQP with finite differences.

For the OR1 tailoring aircraft at its converged level, with 16 variables
(problems/or1_tailoring.toml), 50 (layers 4 and 5 at degree (4, 4)) and 198
(problems/or1_tailoring_large.toml, least weight for a required flutter q),
prints the wall time and the number of model evaluations of ``mdo``'s Ipopt
solve (``optimize``: exact adjoint eigenvalue sensitivities, with the
baseline and verification sweeps and building the NLP), and of
``scipy.optimize.minimize(method="SLSQP")`` on the same NLP (same variables,
damping constraints, weight budget or objective, start point) with
finite-difference gradients, measured in the same run; the ratio of the wall
times and the relative difference of the optima (target: within 0.5 %). An
SLSQP run longer than ``SLSQP_SECONDS`` is stopped at the end of the
iteration that passes it and its last iterate reported. On the large case it
also times the convex SCP path (``solver = "scp"``, docs/convex.md).

Run: python benchmarks/bench_optimize.py [or1_tailoring_large.toml ...]  (the cases of
those problem files only; about 50 minutes for all)
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.design import laminate_weight_vector
from mdo.optimization.optimize import OptimizationResult, damping_spec, optimize
from mdo.optimization.sensitivities import DesignDamping
from mdo.run import Job, prepare

ROOT = Path(__file__).resolve().parents[1]

#: Wall time after which an SLSQP run is stopped (at the end of an iteration) [s].
SLSQP_SECONDS = 1200.0


class _TimeUp(Exception):
    """Raised by the SLSQP callback when ``SLSQP_SECONDS`` have passed."""


@dataclasses.dataclass
class SlsqpRun:
    """Outcome of ``slsqp``."""

    objective: float
    violation: float
    evaluations: int
    iterations: int
    seconds: float
    message: str


def slsqp(job: Job, q_ref: float, omega_ref: float) -> SlsqpRun:
    """The NLP of ``optimize`` solved by SLSQP with finite differences.

    Max-flutter: maximise beta / q_ref over w = [x / scale, beta / q_ref]; min-weight:
    minimise the weight over w = x / scale at beta = q_required. The objective is
    beta (max-flutter) or the laminate weight (min-weight) of the last iterate.
    """
    model, space, spec = job.model, job.space, job.spec
    damping = DesignDamping(model, space, damping_spec(model, spec, omega_ref))
    w_vec = laminate_weight_vector(model, model.aircraft.units.g)
    weight0 = float(w_vec @ space.p(space.x0))
    bound = spec.bound()
    maximise = spec.objective == "max-flutter"
    n = space.size
    count = [0]
    cache: dict[bytes, np.ndarray] = {}

    def damping_of(w: np.ndarray) -> np.ndarray:
        key = w.tobytes()
        if key not in cache:
            count[0] += 1
            beta = w[n] * q_ref if maximise else q_ref
            cache[key] = damping.values(w[:n] * space.scale, beta, False)[0]
        return cache[key]

    def weight(w: np.ndarray) -> float:
        return float(w_vec @ space.p(w[:n] * space.scale))

    cons = [{"type": "ineq", "fun": lambda w: bound - damping_of(w)}]
    if maximise:
        cons.append({"type": "ineq", "fun": lambda w: (spec.weight_budget - weight(w)) / weight0})
    w0 = space.x0 / space.scale
    bounds = list(zip(space.lower / space.scale, space.upper / space.scale, strict=True))
    if maximise:
        w0 = np.append(w0, 0.95)
        bounds.append((0.05, 200.0))
    last = {"w": w0, "iterations": 0}
    t0 = time.perf_counter()

    def callback(w: np.ndarray) -> None:
        last["w"], last["iterations"] = np.array(w), last["iterations"] + 1
        if time.perf_counter() - t0 > SLSQP_SECONDS:
            raise _TimeUp

    try:
        res = scipy.optimize.minimize(
            (lambda w: -w[n]) if maximise else (lambda w: weight(w) / weight0),
            w0,
            method="SLSQP",
            bounds=bounds,
            constraints=cons,
            callback=callback,
            options={"maxiter": 300, "ftol": 1e-10},
        )
        w, message = res.x, str(res.message)
        iterations = int(res.nit)
    except _TimeUp:
        w, iterations = last["w"], int(last["iterations"])
        message = f"stopped after {iterations} iterations (time limit {SLSQP_SECONDS:.0f} s)"
    seconds = time.perf_counter() - t0
    objective = float(w[n] * q_ref) if maximise else weight(w)
    violation = float(np.max(damping_of(w) - bound, initial=0.0))
    if maximise:
        violation = max(violation, (weight(w) - spec.weight_budget) / weight0)
    return SlsqpRun(objective, violation, count[0], iterations, seconds, message)


#: Overrides of or1_tailoring.toml for 50 variables: layers 4 and 5 at degree (4, 4).
FIFTY_VARIABLES = {
    "design.variables": [
        {"kind": "thickness", "layers": [j], "lower": 0.005, "upper": 0.25, "degree": [4, 4]}
        for j in (4, 5)
    ],
}

#: (label, problem file, overrides).
CASES = (
    ("or1_tailoring, 16 variables", "or1_tailoring.toml", {}),
    (
        "or1_tailoring, layers 4 + 5 at degree (4, 4), 50 variables",
        "or1_tailoring.toml",
        FIFTY_VARIABLES,
    ),
    ("or1_tailoring_large (min-weight), 198 variables", "or1_tailoring_large.toml", {}),
)

#: Cases whose SCP path is timed too.
SCP_CASES = ("or1_tailoring_large.toml",)


def _objective(job: Job, res: OptimizationResult) -> float:
    """beta (max-flutter) or the laminate weight (min-weight) of an optimum."""
    return res.beta if job.spec.objective == "max-flutter" else res.weight


def main() -> None:
    """Print the comparison for each case (those of the problem files named on the
    command line, default all), then the table."""
    rows = []
    chosen = sys.argv[1:]
    for label, name, overrides in CASES:
        if chosen and name not in chosen:
            continue
        with threadpool_limits(limits=1, user_api="blas"):
            job = prepare(ROOT / "problems" / name, {**overrides, "design.ipopt.print_level": 0})
            base = analyse_flutter(job.model, job.space.p(job.space.x0))
            t0 = time.perf_counter()
            ours = optimize(job.model, job.space, job.spec)
            t_ours = time.perf_counter() - t0
            q_ref = base.q_flutter if job.spec.objective == "max-flutter" else job.spec.q_required
            theirs = slsqp(job, q_ref, base.omega_1)
            scp = None
            if name in SCP_CASES:
                spec = dataclasses.replace(job.spec, solver="scp")
                t0 = time.perf_counter()
                scp = optimize(job.model, job.space, spec)
                t_scp = time.perf_counter() - t0
        what = "q*" if job.spec.objective == "max-flutter" else "weight*"
        f_ours = _objective(job, ours)
        diff = abs(f_ours - theirs.objective) / f_ours
        level = job.model.aircraft.ritz.label
        print(f"{label}: baseline flutter q {base.q_flutter:.6g}, level {level}")
        print(
            f"  mdo/Ipopt : {what} = {f_ours:.6g} ({ours.status}), {ours.iterations} "
            f"iterations, {ours.evaluations} eigen-analyses, {t_ours:.2f} s"
        )
        print(
            f"  SLSQP + FD: {what} = {theirs.objective:.6g}, {theirs.iterations} iterations, "
            f"{theirs.evaluations} model evaluations, {theirs.seconds:.2f} s ({theirs.message});"
            f" largest constraint violation of its last iterate {theirs.violation:.1e}"
        )
        print(
            f"  optima differ by {diff:.2e} (relative); SLSQP / mdo = {theirs.seconds / t_ours:.1f}"
        )
        row = (
            f"| {label} | {ours.iterations} iterations, {ours.evaluations} eigen-analyses,"
            f" {t_ours:.1f} s ({ours.status}) | {theirs.iterations} iterations,"
            f" {theirs.evaluations} model evaluations, {theirs.seconds:.1f} s |"
            f" {theirs.seconds / t_ours:.1f} | {diff:.1e} |"
        )
        rows.append(row)
        if scp is not None:
            f_scp = _objective(job, scp)
            print(
                f"  mdo/SCP   : {what} = {f_scp:.6g} ({scp.status}: {scp.solver_status}), "
                f"{scp.iterations} iterations, {scp.evaluations} eigen-analyses, {t_scp:.2f} s; "
                f"differs from Ipopt by {abs(f_scp - f_ours) / f_ours:.2e}"
            )
            rows.append(
                f"| {label}, SCP | {scp.iterations} iterations, {scp.evaluations}"
                f" eigen-analyses, {t_scp:.1f} s ({scp.status}) | | |"
                f" {abs(f_scp - f_ours) / f_ours:.1e} (against Ipopt) |"
            )
    print("\n| case | mdo | SLSQP + finite differences | SLSQP / mdo | optima differ |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
