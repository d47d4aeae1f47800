"""Flutter of the OR1 wing on a free fuselage, with the error estimate of q (mdo flutter)."""

import json
from pathlib import Path

import mdo

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"

problem = mdo.load(PROBLEMS / "or1.toml")
units = problem.aircraft.units
analysis = mdo.analyse_flutter(problem)
fl = analysis.result
print(f"q_flutter = {fl.q_flutter:.5g} {units.pressure} (lambda_a = {fl.lambda_a:.4g})")
print(f"at {fl.frequency_hz:.3f} Hz: {fl.description}")
print(f"estimated discretisation error of q: {100 * analysis.estimate.worst:.2f} %")
record = analysis.to_dict()  # the record `mdo flutter --json` prints
print(json.dumps({k: record[k] for k in ("q_flutter", "mechanism", "crossings")}, indent=1))
