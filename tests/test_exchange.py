"""The exchange method of the damping constraint (``mdo.optimization.optimize.missed_levels``,
``optimize``'s rounds): a crossing between two grid levels found by the verification
becomes a constrained level, so the NLP cannot step over it."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mdo.aeroelastic.flutter import Crossing
from mdo.optimization.optimize import EXCHANGE_CLUSTER, OptimizationSpec, missed_levels


def _candidate(status: str, reason: str, beta: float, crossings: list[tuple[float, str]]):
    fr = SimpleNamespace(crossings=[Crossing(q, kind, 0, "mode", 0j) for q, kind in crossings])
    return SimpleNamespace(status=status, reason=reason, beta=beta, optimum=fr, per_condition=())


def test_a_hump_between_levels_is_sampled_on_both_sides_and_inside() -> None:
    """A mode that crosses at 0.43 beta and returns at 0.47 beta (between the grid
    levels 0.4 and 0.5) gives the two crossings, their clusters and the middle."""
    res = _candidate(
        "failed",
        "verification: first crossing at q = 4.3 below the bound 10",
        10.0,
        [(4.3, "onset"), (4.7, "restabilisation"), (10.0, "onset")],
    )
    c = EXCHANGE_CLUSTER
    expected = sorted(
        {0.43 * (1 - c), 0.43, 0.43 * (1 + c), 0.45, 0.47 * (1 - c), 0.47, 0.47 * (1 + c)}
    )
    assert missed_levels(res) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "status, reason, crossings",
    [
        ("converged", "", [(10.0, "onset")]),
        ("failed", "Ipopt returned Maximum_Iterations_Exceeded", [(4.0, "onset")]),
        (
            "failed",
            "verification: first crossing at q = 10.5 above the bound 10",
            [(10.5, "onset")],
        ),
    ],
)
def test_nothing_is_exchanged_without_a_crossing_below_the_bound(status, reason, crossings):
    assert missed_levels(_candidate(status, reason, 10.0, crossings)) == ()


def test_exchanged_levels_join_the_grid() -> None:
    spec = OptimizationSpec("max-flutter", 1.0, None, 4, 2, 0.01, exchanged=(0.43, 0.6))
    assert spec.level_fractions == (0.25, 0.43, 0.5, 0.6, 0.75, 1.0)
    bound = spec.bound()
    assert len(bound) == 2 * 6
    s = 0.43
    assert bound[2] == pytest.approx(-0.01 * 4 * s * (1 - s))


@pytest.fixture(scope="module")
def an1_1100():
    """AN1 tailoring at a 1100-lbf budget on the old 20-term level, where the NLP's ten
    grid levels step over a second branch's crossing (issue: optimizer); without the
    file's q_cap, which keeps beta below that crossing."""
    import dataclasses
    from pathlib import Path

    from mdo.run import prepare

    path = Path(__file__).resolve().parents[1] / "problems" / "an1_tailoring.toml"
    job = prepare(path, {"ritz.terms": 20, "ritz.basis": "legendre", "design.ipopt.print_level": 0})
    return job, dataclasses.replace(job.spec, weight_budget=1100.0, q_cap=None)


def test_the_an1_1100_lbf_point_converges_after_an_exchange(an1_1100) -> None:
    from mdo.optimization.optimize import optimize

    job, spec = an1_1100
    res = optimize(job.model, job.space, spec)
    assert res.status == "converged", res.reason
    assert res.exchanges >= 1 and res.exchanged
    first = min(c.q for c in res.optimum.crossings if c.kind == "onset")
    assert first == pytest.approx(res.beta, rel=1e-4) == res.optimum.q_flutter
    assert res.weight <= 1100.0 * (1 + 1e-9)


def test_without_the_exchange_the_same_point_fails_verification(an1_1100, monkeypatch) -> None:
    from mdo.optimization import optimize as mo

    job, spec = an1_1100
    monkeypatch.setattr(mo, "MAX_EXCHANGES", 0)
    res = mo.optimize(job.model, job.space, spec)
    assert res.status == "failed" and res.reason.startswith("verification: first crossing")
    assert missed_levels(res)
