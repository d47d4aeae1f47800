"""Natural frequencies of the OR1 wing with their discretisation error (mdo modes)."""

from pathlib import Path

import mdo

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"

analysis = mdo.analyse_modes(PROBLEMS / "or1.toml")
print(f"level {analysis.model.aircraft.ritz.label}")
for k, (f, err) in enumerate(
    zip(analysis.elastic_frequencies_hz[:6], analysis.estimate.error, strict=True), start=1
):
    print(f"elastic mode {k}: {f:8.3f} Hz  (estimated error {100 * err:.2f} %)")
