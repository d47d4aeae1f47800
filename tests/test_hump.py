"""The exchange method on a real hump mode (``problems/or1_hump.toml``).

OR1 swept 11 deg forward, least tailoring-ply weight for flutter q >= 125 with the
damping constraint sampled at three levels only (q_required x 1/3, 2/3, 1). Thinning the
ply opens a body-freedom hump: the rigid-pitch branch goes unstable and restabilises
between the first two levels, where the NLP does not look. The first NLP optimum
therefore fails verification; the exchange rounds (``mdo.optimization.optimize``) add
levels on and inside the hump and the next optimum verifies (docs/optimization.md,
"Exchange: crossings between the grid levels").
"""

from __future__ import annotations

import pytest
from conftest import PROBLEMS

import mdo.optimization.optimize as mo
from mdo.run import prepare

FILE = PROBLEMS / "or1_hump.toml"


@pytest.fixture(scope="module")
def job():
    """The problem on its own ("auto") level, Ipopt quiet."""
    return prepare(FILE, {"design.ipopt.print_level": 0})


@pytest.fixture(scope="module")
def without_exchange(job):
    """The NLP on the file's three levels only: the candidate the verification sees."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mo, "MAX_EXCHANGES", 0)
        return mo.optimize(job.model, job.space, job.spec)


@pytest.fixture(scope="module")
def with_exchange(job):
    """The same NLP with the exchange rounds, as ``mdo run`` solves it."""
    return mo.optimize(job.model, job.space, job.spec)


def _hump(crossings: list) -> tuple:
    """The first (onset, restabilisation, later onset) of the crossing list.

    Parameters
    ----------
    crossings : list of Crossing
        Sign changes of a flutter search, ascending in q.

    Returns
    -------
    tuple of Crossing
        The onset and restabilisation of one branch, with the next onset after them.
    """
    for a, b, c in zip(crossings, crossings[1:], crossings[2:], strict=False):
        if (a.kind, b.kind, c.kind) == ("onset", "restabilisation", "onset"):
            if a.branch == b.branch and a.q < b.q < c.q:
                return a, b, c
    raise AssertionError(f"no hump in {[(x.q, x.kind) for x in crossings]}")


def test_the_first_optimum_has_a_hump_between_two_initial_levels(job, without_exchange) -> None:
    """The baseline has no crossing below its bending-torsion onset (the hump is opened
    by the optimizer); the NLP's optimum on the three levels has an onset and a
    restabilisation of one branch between s = 1/3 and 2/3 times q_required, below the
    later onset at q_required."""
    q_req = job.spec.q_required
    assert job.spec.level_fractions == pytest.approx((1 / 3, 2 / 3, 1.0))
    baseline = without_exchange.baseline
    assert [c.kind for c in baseline.crossings if c.q < q_req] == ["onset"]
    assert baseline.q_flutter < q_req  # the ply must be redistributed, not only thinned

    onset, back, later = _hump(without_exchange.optimum.crossings)
    levels = [s * q_req for s in job.spec.level_fractions]
    assert levels[0] < onset.q < back.q < levels[1]
    assert later.q == pytest.approx(q_req, rel=1e-4)
    assert onset.label == back.label == "rigid pitch"  # a body-freedom hump
    assert without_exchange.optimum.q_flutter == onset.q


def test_without_the_exchange_the_hump_fails_verification(job, without_exchange) -> None:
    """Ipopt converges, the verification rejects its optimum because of the hump, and
    the levels the exchange would add lie on both crossings and inside the hump."""
    res = without_exchange
    assert res.solver_status in mo.CONVERGED
    assert res.status == "failed" and res.exchanges == 0
    assert res.reason.startswith("verification:")
    onset, back, _ = _hump(res.optimum.crossings)
    q_req = job.spec.q_required
    assert res.optimum.q_flutter == onset.q < q_req
    missed = mo.missed_levels(res)
    for crossing in (onset, back):
        assert min(abs(s - crossing.q / q_req) for s in missed) < 1e-12
    assert any(onset.q < s * q_req < back.q for s in missed)


def test_the_exchange_converges_past_the_hump(job, without_exchange, with_exchange) -> None:
    """With the exchange the optimum verifies after at least one round: no crossing
    below q_required (no hump left under the bound), its first onset at q_required,
    the levels of the first round in the constraint, and a weight between the rejected
    candidate's and the baseline's."""
    res = with_exchange
    assert res.status == "converged", res.reason
    assert res.exchanges >= 1
    assert set(mo.missed_levels(without_exchange)) <= set(res.exchanged)
    q_req = job.spec.q_required
    below = [c for c in res.optimum.crossings if c.q < q_req * (1 - mo.VERIFY_RTOL)]
    assert not below
    assert res.optimum.q_flutter == pytest.approx(q_req, rel=1e-4)
    assert without_exchange.weight < res.weight < res.weight0
