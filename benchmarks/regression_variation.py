"""Run-to-run and BLAS-thread variation of the shipped optimizations (regression tolerances).

For each shipped problem with a [design] section, runs ``mdo.studies.regression.run_problem`` with
one BLAS thread, again with one, and with two, and prints the largest relative change of the
optimum's flutter q, weight and frequencies, and of the design (in units of each variable's
scale). docs/regression.md sets the tolerances of the references from these numbers.

Run: python benchmarks/regression_variation.py [PROBLEM.toml ...]   (minutes per problem)
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

from mdo.studies.regression import run_problem

ROOT = Path(__file__).resolve().parents[1]


def _change(a: dict[str, Any], b: dict[str, Any]) -> dict[str, float]:
    def rel(x: float | None, y: float | None) -> float:
        if x is None or y is None:
            return 0.0 if x == y else float("inf")
        return abs(x - y) / max(abs(x), 1e-300)

    freqs = zip(a["frequencies_hz"], b["frequencies_hz"], strict=True)
    return {
        "q_flutter": rel(a["q_flutter"], b["q_flutter"]),
        "weight": rel(a["weight"], b["weight"]),
        "frequencies": max(rel(x, y) for x, y in freqs),
        "design": max(
            abs(a["design"][k] - b["design"][k]) / a["design_scale"][k] for k in a["design"]
        ),
    }


def main() -> None:
    """Print the variation table."""
    files = [Path(f) for f in sys.argv[1:]] or sorted(
        p for p in (ROOT / "problems").glob("*.toml") if "[design]" in p.read_text()
    )
    print(f"{'problem':>24} {'compared':>14} {'q':>9} {'weight':>9} {'freqs':>9} {'design':>9}")
    for path in files:
        runs = {}
        for label, threads in (("1 thread", 1), ("1 thread again", 1), ("2 threads", 2)):
            with threadpool_limits(limits=threads, user_api="blas"):
                runs[label] = run_problem(path)
        for label in ("1 thread again", "2 threads"):
            d = _change(runs["1 thread"], runs[label])
            print(
                f"{path.stem:>24} {label:>14} {d['q_flutter']:>9.1e} {d['weight']:>9.1e}"
                f" {d['frequencies']:>9.1e} {d['design']:>9.1e}"
            )


if __name__ == "__main__":
    main()
