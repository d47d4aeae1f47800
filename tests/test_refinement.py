"""Error estimates and automatic levels (mdo.refinement) against independent references.

The references are converged solutions that share no code with the Ritz model:
the Bardell-function Ritz code ``panels`` at m = n = 30 (tests/data/peer_references.json,
written by benchmarks/bench_peer.py) and the pyfe3d Mindlin finite-element model of
mdo/studies/fecheck.py on fine meshes with Richardson extrapolation
(tests/data/fe_references.json, written by benchmarks/fe_references.py). For every
case class the default analysis (``terms = "auto"``, tolerance 0.2 %) must be within
0.3 % on the first six elastic frequencies and 0.5 % on the first instability q, and
its reported error estimate must bound the true error (allowing for the reference's
own stated uncertainty).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS, ROOT

from mdo.problem import load_problem
from mdo.refinement import FLOOR, error_bound, refined_flutter, refined_modes

DATA = Path(__file__).parent / "data"


def _peer_cases() -> list[tuple[str, dict]]:
    refs = json.loads((DATA / "peer_references.json").read_text())["plates"]
    out = []
    for name, r in refs.items():
        inst = r["first_instability"]
        out.append(
            (
                name,
                {
                    "problem": r["problem"],
                    "frequencies_hz": r["frequencies_hz"],
                    "frequency_uncertainty": r["frequencies_change_from_previous"],
                    "q": inst["q"],
                    "q_uncertainty": inst["q_change_from_previous"],
                },
            )
        )
    return out


def _fe_cases() -> list[tuple[str, dict]]:
    path = DATA / "fe_references.json"
    if not path.exists():
        return []
    refs = json.loads(path.read_text())["cases"]
    out = []
    for name, r in refs.items():
        inst = r.get("first_instability") or {}
        out.append(
            (
                f"fe_{name}",
                {
                    "problem": r["problem"],
                    "frequencies_hz": r["frequencies_hz"],
                    "frequency_uncertainty": r["frequency_errors"],
                    "q": inst.get("q"),
                    "q_uncertainty": inst.get("q_error"),
                },
            )
        )
    return out


CASES = _peer_cases() + _fe_cases()


def _by_problem(cases: list[tuple[str, dict]]) -> dict[str, list[tuple[str, dict]]]:
    """The references grouped by problem file: each problem is analysed once and checked
    against every reference of it (the strip and the square have a peer and an FE one)."""
    out: dict[str, list[tuple[str, dict]]] = {}
    for name, ref in cases:
        out.setdefault(ref["problem"], []).append((name, ref))
    return out


MODE_PROBLEMS = _by_problem(CASES)


@pytest.mark.parametrize("path", sorted(MODE_PROBLEMS))
def test_default_frequencies_are_within_0p3_percent_and_bounded(path: str) -> None:
    """The first six elastic frequencies of ``mdo modes`` at the default, against the
    references."""
    problem = load_problem(ROOT / path)
    assert problem.aircraft.ritz.auto
    res = refined_modes(problem.aircraft)
    f = res.result.frequencies_hz[res.result.rigid :][:6]
    for name, ref in MODE_PROBLEMS[path]:
        want = np.asarray(ref["frequencies_hz"][: len(f)])
        err = np.abs(f / want - 1.0)
        unc = np.asarray(ref["frequency_uncertainty"][: len(f)])
        assert np.all(err < 3e-3), f"{name}: {np.round(100 * err, 3)} %"
        assert np.all(err <= res.estimate.error[: len(f)] + unc), (
            f"{name}: true {np.round(100 * err, 4)} % > estimate "
            f"{np.round(100 * res.estimate.error, 4)} % + reference {np.round(100 * unc, 4)} %"
        )


FLUTTER_PROBLEMS = _by_problem([c for c in CASES if c[1]["q"] is not None])


@pytest.mark.parametrize("path", sorted(FLUTTER_PROBLEMS))
def test_default_flutter_q_is_within_0p5_percent_and_bounded(path: str) -> None:
    """The first instability of ``mdo flutter`` at the default, against the references."""
    problem = load_problem(ROOT / path)
    res = refined_flutter(problem.aircraft, problem.flight)
    q = res.result.q_flutter
    assert q is not None
    for name, ref in FLUTTER_PROBLEMS[path]:
        err = abs(q / ref["q"] - 1.0)
        assert err < 5e-3, f"{name}: {100 * err:.3f} %"
        assert err <= res.estimate.worst + ref["q_uncertainty"], (
            f"{name}: true {100 * err:.4f} % > estimate {100 * res.estimate.worst:.4f} %"
        )


def test_error_bound_of_an_algebraic_sequence() -> None:
    """f_N = 1 + C N^-1.3: the estimate bounds the true error and is within 3x of it."""
    sizes = [25, 36, 49, 64, 100, 144]
    hist = [np.array([1.0 + 0.5 * n**-1.3]) for n in sizes]
    for k in range(1, len(sizes)):
        est = error_bound(hist[: k + 1], sizes[: k + 1], k)[0]
        true = (hist[k][0] - 1.0) / hist[k][0]
        assert true <= est <= 3.0 * max(true, FLOOR)
    # a level with a finer neighbour known
    est = error_bound(hist, sizes, 2)[0]
    true = (hist[2][0] - 1.0) / hist[2][0]
    assert true <= est <= 3.0 * true


def test_missing_quantities_give_an_infinite_estimate() -> None:
    """Flutter on one level and none on the next: no estimate can be claimed."""
    hist = [np.array([np.nan]), np.array([10.0])]
    assert math.isinf(error_bound(hist, [20, 30], 1)[0])
    both = [np.array([np.nan]), np.array([np.nan])]
    assert error_bound(both, [20, 30], 1)[0] == FLOOR


def test_explicit_level_is_estimated_from_its_neighbours() -> None:
    """terms = 20 is analysed as given; the estimate uses the coarser and finer levels."""
    problem = load_problem(PROBLEMS / "or1.toml", {"ritz.terms": 30})
    res = refined_modes(problem.aircraft)
    est = res.estimate
    assert len(est.levels) == 3 and est.reported == est.levels[1]
    assert res.model.aircraft.ritz.label == est.reported
    assert not res.model.aircraft.ritz.auto
    # the coarse level's real error (against the default) is inside its estimate
    fine = refined_modes(load_problem(PROBLEMS / "or1.toml").aircraft)
    f_fine = fine.result.frequencies_hz[2:8]
    f = res.result.frequencies_hz[2:8]
    assert np.all(np.abs(f / f_fine - 1.0) <= est.error + fine.estimate.error)


def test_auto_stops_at_the_tolerance() -> None:
    """A looser tolerance stops at a coarser level; every estimate is within its tolerance."""
    out = {}
    for tol in (1e-2, 2e-3):
        problem = load_problem(PROBLEMS / "checks/square_offaxis.toml", {"ritz.tolerance": tol})
        res = refined_modes(problem.aircraft)
        assert res.estimate.within_tolerance
        out[tol] = res.model.aircraft.ritz.terms
    assert out[1e-2] < out[2e-3]


def test_warning_when_the_estimate_exceeds_the_tolerance() -> None:
    problem = load_problem(PROBLEMS / "or1.toml", {"ritz.terms": 20})
    res = refined_modes(problem.aircraft)
    msg = res.estimate.warning("first elastic frequencies")
    assert msg is not None and "above the tolerance 0.2 %" in msg
