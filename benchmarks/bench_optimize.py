"""Optimization cost: Ipopt with exact sensitivities vs SLSQP with finite differences.

For problems/or1_tailoring.toml (issue: flutter optimization) prints the wall
time and the number of model evaluations of ``mdo``'s Ipopt solve (exact
eigenvalue sensitivities through the CasADi graph), and of
``scipy.optimize.minimize(method="SLSQP")`` on the same NLP (same variables,
damping constraints, weight budget, start point) with finite-difference
gradients, measured in the same run; the ratio of the wall times and the
relative difference of the optima (target: within 0.5 %, >= 10x faster).

Run: python benchmarks/bench_optimize.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.flutter import analyse_flutter
from mdo.optimization.design import laminate_weight_vector
from mdo.optimization.optimize import optimize
from mdo.optimization.sensitivities import DampingSpec, damping_values
from mdo.run import prepare

ROOT = Path(__file__).resolve().parents[1]


def slsqp(job, q_ref: float, omega_ref: float) -> tuple[float, int, float, np.ndarray]:
    """The bound-form NLP solved by SLSQP with finite differences; (beta, evals, s, x)."""
    model, space, spec = job.model, job.space, job.spec
    m = model.evaluate()["M"].shape[0]
    dspec = DampingSpec(
        spec.level_fractions, spec.modes, model.flight.airspeed, model.free, omega_ref
    )
    w_vec = laminate_weight_vector(model, model.aircraft.units.g)
    bound = spec.bound()
    count = [0]
    cache: dict[bytes, np.ndarray] = {}

    def damping(w: np.ndarray) -> np.ndarray:
        key = w.tobytes()
        if key not in cache:
            count[0] += 1
            mats = model.evaluate(space.p(w[:-1] * space.scale))
            v = np.concatenate(
                [mats[k].ravel(order="F") for k in ("M", "Kc", "KA", "H")] + [[w[-1] * q_ref]]
            )
            cache[key] = damping_values(dspec, v, m, False)[0]
        return cache[key]

    cons = [
        {"type": "ineq", "fun": lambda w: bound - damping(w)},
        {
            "type": "ineq",
            "fun": lambda w: spec.weight_budget - w_vec @ space.p(w[:-1] * space.scale),
        },
    ]
    w0 = np.concatenate([space.x0 / space.scale, [0.95]])
    bounds = list(zip(space.lower / space.scale, space.upper / space.scale, strict=True))
    bounds.append((0.05, 20.0))
    t0 = time.perf_counter()
    res = scipy.optimize.minimize(
        lambda w: -w[-1],
        w0,
        method="SLSQP",
        bounds=bounds,
        constraints=cons,
        options={"maxiter": 300, "ftol": 1e-10},
    )
    seconds = time.perf_counter() - t0
    if not res.success:
        print(f"  SLSQP: {res.message}")
    return float(res.x[-1] * q_ref), count[0], seconds, res.x[:-1] * space.scale


#: The shipped problem, and a larger variant (layers 4 and 5, 5 x 5 controls each).
CASES = {
    "or1_tailoring (16 variables)": {},
    "or1_tailoring, layers 4 + 5 at degree (4, 4) (50 variables)": {
        "design.variables": [
            {"kind": "thickness", "layers": [4], "lower": 0.005, "upper": 0.25, "degree": [4, 4]},
            {"kind": "thickness", "layers": [5], "lower": 0.005, "upper": 0.25, "degree": [4, 4]},
        ],
    },
}


def main() -> None:
    """Print the comparison for each case."""
    for label, overrides in CASES.items():
        with threadpool_limits(limits=1, user_api="blas"):
            job = prepare(
                ROOT / "problems" / "or1_tailoring.toml",
                {**overrides, "design.ipopt.print_level": 0},
            )
            model = job.model
            base = analyse_flutter(model, job.space.p(job.space.x0))
            t0 = time.perf_counter()
            ours = optimize(model, job.space, job.spec)
            t_ours = time.perf_counter() - t0
            beta_s, n_s, t_s, _ = slsqp(job, base.q_flutter, base.omega_1)
        print(f"{label}: baseline flutter q {base.q_flutter:.6g}")
        print(
            f"  mdo/Ipopt : q* = {ours.beta:.6g} ({ours.status}), {ours.iterations} "
            f"iterations, {ours.evaluations} eigen-analyses, {t_ours:.2f} s (with the "
            "baseline and verification sweeps and building the NLP)"
        )
        print(f"  SLSQP + FD: q* = {beta_s:.6g}, {n_s} model evaluations, {t_s:.2f} s")
        print(
            f"  optima differ by {abs(ours.beta - beta_s) / ours.beta:.2e} (relative); "
            f"wall-time ratio SLSQP / mdo = {t_s / t_ours:.1f}"
        )


if __name__ == "__main__":
    main()
