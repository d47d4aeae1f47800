"""Minimum laminate weight of OR1 with flutter q >= 8 lbf/in^2 (mdo run, without files)."""

from pathlib import Path

import mdo

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"

opt = mdo.run_optimization(PROBLEMS / "or1_min_weight.toml")
print(f"status: {opt.status}")
if opt.status == "converged":  # verified on the next finer level
    print(f"weight {opt.weight:.5g} lbf, verified q_flutter {opt.q_flutter:.5g} lbf/in^2")
    for name, value in list(opt.design.items())[:4]:
        print(f"  {name} = {value:.4g} in")
else:
    print(f"failed: {opt.result.reason}")
