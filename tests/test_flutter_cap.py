"""``design.q_cap``: a max-flutter optimum stops at the cap, flutter-free up to it."""

from __future__ import annotations

from pathlib import Path

import pytest

from mdo.optimization.optimize import optimize
from mdo.problem import ProblemError
from mdo.run import prepare

PATH = Path(__file__).resolve().parents[1] / "problems" / "or1_tailoring.toml"
COARSE = {"ritz.terms": 20, "ritz.basis": "legendre", "design.ipopt.print_level": 0}


def test_optimum_stops_at_the_cap_and_is_flutter_free_below_it() -> None:
    """Uncapped this problem reaches q = 9.386 from the baseline's 7.475 (measured);
    capped at 8.5 the bound is the cap and the design does not flutter below it."""
    job = prepare(PATH, {**COARSE, "design.q_cap": 8.5})
    res = optimize(job.model, job.space, job.spec)
    assert res.status == "converged", res.reason
    assert res.beta == pytest.approx(8.5, rel=1e-9)
    assert res.optimum.q_flutter is None or res.optimum.q_flutter >= 8.5 * (1 - 1e-4)
    assert res.weight <= job.spec.weight_budget * (1 + 1e-9)


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"design.q_cap": -1.0}, "design.q_cap"),
        ({"design.q_cap": 8.5, "design.solver": "scp"}, "design.q_cap"),
    ],
)
def test_bad_cap_is_a_clear_error(overrides, field) -> None:
    with pytest.raises(ProblemError, match=field):
        prepare(PATH, {**COARSE, **overrides})
