"""Weight against flutter: the maximum flutter q of OR1 at two weight budgets (mdo tradeoff)."""

import tempfile
from pathlib import Path

import mdo

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"

with tempfile.TemporaryDirectory() as out:  # point files: a second run would reuse them
    result = mdo.run_tradeoff(PROBLEMS / "or1_tailoring.toml", out, budgets=[900.0, 1000.0])
for budget, point in zip(result.study.values, result.points, strict=True):
    print(f"budget {budget:g} lbf: {point['status']}, q_flutter {point['q_flutter']:.5g} lbf/in^2")
