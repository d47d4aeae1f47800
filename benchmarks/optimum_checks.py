"""The committed optima checked without the optimizer (docs/optimization.md).

For each optimum of ``results/regression/*.json`` with one flight condition, at the level
it was made at (or, with ``--finer``, the next nested one), this runs a full flutter
search (``analyse_flutter``) at every move of ``mdo.optimization.design.
weight_neutral_moves``: each ply angle by +-0.25 deg, each pair of free thicknesses
against each other, each thickness at a bound into the interior, all by 0.002 in and
keeping the laminate weight and the bounds. It prints the relative change of the flutter
q for each move.

At a local optimum none of them raises q, as long as the onset's damping constraint
(s = 1) is the only active damping constraint of the NLP. For a move that raises q,
the script also evaluates the NLP's damping values there (``least_damped`` at the
optimum's beta, against the margin curve ``OptimizationSpec.bound``). A move that breaks
the margin is infeasible for the NLP and says nothing against the optimum. A move that
keeps it would be a better design, and is marked CONTRADICTS (with ``--finer``: "better on
this level", how far the optimum of the coarser level is from the finer level's).

Run: python benchmarks/optimum_checks.py [NAMES] [--finer] (about 1 minute for all,
one BLAS thread).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.design import laminate_weight_vector, weight_neutral_moves
from mdo.optimization.optimize import damping_spec
from mdo.optimization.sensitivities import least_damped
from mdo.refinement import finer
from mdo.run import prepare
from mdo.structure.model import build_structural_model

ROOT = Path(__file__).resolve().parents[1]
REFERENCES = ROOT / "results" / "regression"

#: Moves of a thickness [in] and of a ply angle [rad].
STEP = 0.002
ANGLE_STEP = math.radians(0.25)


def check(path: Path, on_finer: bool) -> list[str]:
    """The lines of one committed optimum."""
    ref = json.loads(path.read_text(encoding="utf-8"))
    if ref.get("conditions") or ref.get("q_flutter") is None:
        return [f"{path.stem}: skipped (several flight conditions, or no flutter)"]
    overrides = {"ritz.terms": ref["terms"], "design.ipopt.print_level": 0}
    job = prepare(ROOT / ref["problem"], overrides)
    space, spec = job.space, job.spec
    model = job.model
    if on_finer:
        model = build_structural_model(finer(model.aircraft), model.flight)
    x = np.array([ref["design"][n] for n in space.names])
    q_max = 1.5 * ref["q_flutter"]

    def q(dx: np.ndarray) -> float | None:
        return analyse_flutter(model, space.p(x + dx), q_max).q_flutter

    q_star = q(np.zeros(space.size))
    weights = space.P.T @ laminate_weight_vector(model, model.aircraft.units.g)
    moves = weight_neutral_moves(space, x, weights, STEP, ANGLE_STEP)
    baseline = analyse_flutter(model, space.p(space.x0))
    nlp = damping_spec(model, spec, baseline.omega_1)
    beta = spec.q_required if spec.objective == "min-weight" else q_star
    bound = spec.bound()

    def margin(dx: np.ndarray) -> tuple[float, float]:
        """The largest excess of the NLP's damping values over the margin curve, and its s."""
        mats = model.evaluate(space.p(x + dx))
        g = least_damped(nlp, mats["M"], mats["Kc"], mats["KA"], mats["H"], beta)[0]
        excess = g - bound
        return float(excess.max()), spec.level_fractions[int(np.argmax(excess)) // nlp.modes]

    lines = [
        f"{path.stem} ({spec.objective}) on {model.aircraft.ritz.label}: q = {q_star:.6g},"
        f" {len(moves)} moves"
    ]
    raised = 0
    for move in moves:
        moved = q(move.dx)
        change = math.inf if moved is None else moved / q_star - 1.0
        line = f"  {move.label:44s} {change:+.3e}"
        if change > 0.0:
            raised += 1
            excess, s = margin(move.dx)
            verdict = "better on this level" if on_finer else "CONTRADICTS"
            line += (
                f"  breaks the margin at s = {s:.2g} by {excess:.2e}"
                if excess > 0.0
                else f"  keeps every margin ({excess:.2e}): {verdict}"
            )
        lines.append(line)
    lines.append(f"  {raised} of {len(moves)} moves raise q")
    return lines


def main() -> None:
    """Print the checks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="reference names (default: all)")
    parser.add_argument("--finer", action="store_true", help="on the next nested level")
    args = parser.parse_args()
    paths = [REFERENCES / f"{n}.json" for n in args.names] or sorted(REFERENCES.glob("*.json"))
    with threadpool_limits(limits=1, user_api="blas"):
        for path in paths:
            print("\n".join(check(path, args.finer)))


if __name__ == "__main__":
    main()
