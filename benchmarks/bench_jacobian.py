"""Cost of one damping-constraint Jacobian against one flutter analysis, by design size.

For the OR1 tailoring aircraft at its converged level (tensor 8 x 15 with edge
layers) with 16 variables (problems/or1_tailoring.toml), 50 (layers 4 and 5
at degree (4, 4)) and 198 (problems/or1_tailoring_large.toml) it times, with
one BLAS thread, the best of ``REPEAT`` runs of:

* one flutter analysis of the start design (``analyse_flutter``);
* the damping values alone (``DesignDamping.values(..., jacobian=False)``:
  the 10 levels' eigenvalues);
* the values with the adjoint Jacobian at a new point;
* the adjoint Jacobian at the point whose values were just taken (what Ipopt
  asks for each iteration: ``DesignDamping`` reuses that point's roots);
* the values with the complex-step Jacobian (the tests' reference:
  every matrix differentiated in every design direction);

Every timed call is at a point the previous call did not see (the design nudged by
1e-12 relative, alternately), so no call reuses another's roots unless it says so.

and the peak memory each Jacobian call allocates (``tracemalloc``, in a
separate run: tracing slows the allocations down). The goal of the issue:
the Jacobian within 3 x one flutter analysis at >= 150 variables.

Run: python benchmarks/bench_jacobian.py
"""

from __future__ import annotations

import itertools
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

from bench_optimize import FIFTY_VARIABLES
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.optimize import damping_spec
from mdo.optimization.sensitivities import DesignDamping
from mdo.run import prepare

ROOT = Path(__file__).resolve().parents[1]

#: Timing runs per measurement (the best is kept).
REPEAT = 3

#: (label, problem file, overrides).
CASES = (
    ("16", "or1_tailoring.toml", {}),
    ("50", "or1_tailoring.toml", FIFTY_VARIABLES),
    ("198", "or1_tailoring_large.toml", {}),
)


def best_time(f: Callable[[], object]) -> float:
    """Shortest wall time of ``REPEAT`` calls of f [s]."""
    times = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def peak_mb(f: Callable[[], object]) -> float:
    """Peak memory traced during one call of f [MB]."""
    tracemalloc.start()
    f()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 1e6


def measure(name: str, overrides: dict) -> dict[str, float | int | str]:
    """The timings and peaks of one case."""
    job = prepare(ROOT / "problems" / name, overrides)
    model, space = job.model, job.space
    x = space.x0
    base = analyse_flutter(model, space.p(x))
    spec = damping_spec(model, job.spec, base.omega_1)
    beta = 0.95 * base.q_flutter
    adjoint = DesignDamping(model, space, spec)
    reference = DesignDamping(model, space, spec, "complex-step")
    adjoint.values(x, beta, True)  # warm the caches (trial-space tables)
    points = itertools.cycle([x * (1.0 + 1e-12), x])

    def after_values() -> float:
        """Time of the Jacobian call that follows the values at the same new point [s]."""
        xn = next(points)
        adjoint.values(xn, beta, False)
        t0 = time.perf_counter()
        adjoint.values(xn, beta, True)
        return time.perf_counter() - t0

    return {
        "variables": space.size,
        "level": model.aircraft.ritz.label,
        "flutter": best_time(lambda: analyse_flutter(model.cold(), space.p(x))),
        "values": best_time(lambda: adjoint.values(next(points), beta, False)),
        "adjoint": best_time(lambda: adjoint.values(next(points), beta, True)),
        "after_values": min(after_values() for _ in range(REPEAT)),
        "complex": best_time(lambda: reference.values(next(points), beta, True)),
        "mem_adjoint": peak_mb(lambda: adjoint.values(next(points), beta, True)),
        "mem_complex": peak_mb(lambda: reference.values(next(points), beta, True)),
    }


def main() -> None:
    """Print the table."""
    rows = []
    with threadpool_limits(limits=1, user_api="blas"):
        for _, name, overrides in CASES:
            rows.append(measure(name, overrides))
    print(f"level: {rows[0]['level']}; times are the best of {REPEAT} runs, one BLAS thread")
    print(
        "| variables | flutter analysis | damping values | values + adjoint Jacobian |"
        " / flutter | / values | Jacobian after the values | / flutter |"
        " complex-step Jacobian | / flutter | peak memory adjoint | peak memory complex step |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['variables']} | {r['flutter']:.3f} s | {r['values']:.3f} s |"
            f" {r['adjoint']:.3f} s | {r['adjoint'] / r['flutter']:.2f} |"
            f" {r['adjoint'] / r['values']:.2f} | {r['after_values']:.3f} s |"
            f" {r['after_values'] / r['flutter']:.2f} | {r['complex']:.3f} s |"
            f" {r['complex'] / r['flutter']:.1f} | {r['mem_adjoint']:.0f} MB |"
            f" {r['mem_complex']:.0f} MB |"
        )


if __name__ == "__main__":
    main()
