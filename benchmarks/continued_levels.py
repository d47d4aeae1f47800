"""The continued levels of ``refined_flutter`` against every level searched, on random designs.

``terms = "auto"`` searches the first level and the reported one in full and continues the
first onset onto the levels between (``mdo.aeroelastic.analysis.continued_onset``,
docs/conventions.md). For random variants of OR1, AN1 and IS1 (``random_designs.variant``:
sweep, ply angles, taper and aspect ratio) this prints, per design, whether the reported
level, its q and the error estimate are those of the procedure that searches every level,
how many levels were searched in full (2, the first and the reported, unless a
continuation failed or the reported level's search contradicted it, when every level is
searched), and the times of both procedures.

Run: python benchmarks/continued_levels.py [--designs N] [--seed S]
"""

from __future__ import annotations

import argparse
import random
import time

from random_designs import ROOT, variant
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.problem import ProblemError, load_problem
from mdo.refinement import refined_flutter
from mdo.structure.modes import AnalysisError

WINGS = ("or1", "an1", "is1")


def compare(wing: str, overrides: dict[str, float]) -> str | None:
    """One line for one design (None when the variant is not a valid problem)."""
    try:
        problem = load_problem(ROOT / "problems" / f"{wing}.toml", overrides)
    except ProblemError:
        return None
    searches: list[int] = []

    def analyse(model):  # noqa: ANN001, ANN202
        searches.append(model.aircraft.ritz.terms)
        return analyse_flutter(model)

    ac, flight = problem.aircraft, problem.flight
    try:
        t0 = time.perf_counter()
        cont = refined_flutter(ac, flight, analyse=analyse)
        t1 = time.perf_counter()
        full = refined_flutter(ac, flight, continued=False)
        t2 = time.perf_counter()
    except AnalysisError as exc:
        return f"{wing} failed: {exc}"
    same = (
        cont.estimate.levels == full.estimate.levels
        and cont.result.q_flutter == full.result.q_flutter
        and abs(cont.estimate.worst - full.estimate.worst) <= 1e-6 * full.estimate.worst
    )
    return (
        f"{wing} {cont.estimate.reported:>20} q {cont.result.q_flutter or 0.0:10.5g}"
        f" est {100 * cont.estimate.worst:6.3f} % {'same' if same else 'DIFFERENT':>9}"
        f" {len(searches)} of {len(cont.estimate.levels)} levels searched"
        f" {1e3 * (t1 - t0):6.0f} ms vs {1e3 * (t2 - t1):6.0f} ms"
    )


def main() -> None:
    """Compare the two procedures on ``--designs`` random variants."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    with threadpool_limits(1):
        for i in range(args.designs):
            wing = WINGS[i % len(WINGS)]
            line = compare(wing, variant(rng, wing))
            if line is not None:
                print(f"{i:3d} {line}", flush=True)


if __name__ == "__main__":
    main()
