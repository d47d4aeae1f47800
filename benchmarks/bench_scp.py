"""SCP (cvxpy) against Ipopt on every shipped optimization problem.

Prints, per problem, the optimum flutter q (or weight), iterations, eigen-
analyses and wall time of both optimizers and their relative difference
(target: within 0.5 %), and the cvxpy solve time of each SCP iteration: the
trust-region LP is compiled once (first solve) and re-solved with new
parameter values afterwards (DPP).

Run: python benchmarks/bench_scp.py
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from mdo.optimization.optimize import optimize
from mdo.run import prepare

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ("or1_tailoring", "an1_tailoring", "is1_clamped_divergence", "or1_min_weight")


def main() -> None:
    """Print the comparison table."""
    print(
        f"{'problem':>24} {'solver':>6} {'status':>9} {'optimum':>11} {'iter':>5} "
        f"{'evals':>6} {'time [s]':>9}"
    )
    with threadpool_limits(limits=1, user_api="blas"):
        for name in PROBLEMS:
            job = prepare(ROOT / "problems" / f"{name}.toml", {"design.ipopt.print_level": 0})
            out = {}
            for solver in ("ipopt", "scp"):
                spec = dataclasses.replace(job.spec, solver=solver)
                t0 = time.perf_counter()
                res = optimize(job.model, job.space, spec)
                seconds = time.perf_counter() - t0
                value = res.weight if spec.objective == "min-weight" else res.beta
                out[solver] = (value, res)
                print(
                    f"{name:>24} {solver:>6} {res.status:>9} {value:>11.6g} "
                    f"{res.iterations:>5} {res.evaluations:>6} {seconds:>9.2f}"
                )
            a, b = out["ipopt"][0], out["scp"][0]
            lp = out["scp"][1].subproblem_seconds
            later = statistics.median(lp[1:]) if len(lp) > 1 else float("nan")
            print(
                f"{'':>24} relative difference {abs(a - b) / abs(a):.2e}; cvxpy solve "
                f"first {1e3 * lp[0]:.1f} ms, later median {1e3 * later:.1f} ms "
                f"({len(lp)} solves)"
            )


if __name__ == "__main__":
    main()
