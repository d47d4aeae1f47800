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

from mdo.aeroelastic.analysis import analyse_flutter, first_onset
from mdo.problem import load_problem
from mdo.refinement import (
    A_DEFAULT,
    FLOOR,
    FLUTTER_STALL,
    SAFETY,
    Continuation,
    coarser,
    elastic_frequencies,
    error_bound,
    finer,
    flutter_estimate,
    flutter_values,
    frequencies_kept,
    refine,
    refined_flutter,
    refined_modes,
)
from mdo.structure.model import build_structural_model
from mdo.structure.modes import AnalysisError, free_vibration

DATA = Path(__file__).parent / "data"


#: A full flutter search with the natural frequencies its estimate covers.
search_with_frequencies = frequencies_kept(analyse_flutter)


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


def test_an_oscillating_sequence_is_bounded_by_half_its_range() -> None:
    """The flutter q of an OR1 variant (OSCILLATING[0]) on 6x5, 7x6 and 8x7+edge: down
    0.52 %, then up 0.03 %. Its last change alone implied 0.11 %, against a true error
    of 0.16 %; half the range of the three levels is 0.26 %."""
    hist = [np.array([102.59917520621778]), np.array([102.07087757402336])]
    hist.append(np.array([102.09798947730953]))
    est = error_bound(hist, [37, 49, 63], 2)[0]
    assert est >= 0.5 * (102.59917520621778 - 102.07087757402336) / 102.09798947730953
    # the same two changes in one direction: the second is below STALL times the first,
    # so it is small by chance (a stall) and bounded the same way
    monotone = [hist[0], hist[1], np.array([2 * 102.07087757402336 - 102.09798947730953])]
    half = 0.5 * (102.59917520621778 - monotone[2][0]) / monotone[2][0]
    assert error_bound(monotone, [37, 49, 63], 2)[0] == pytest.approx(half, rel=1e-12)


def test_a_stalled_sequence_is_bounded_by_half_its_range() -> None:
    """The flutter q of an OR1 variant (seed 23, design 8 of benchmarks/random_designs.py)
    on 5x6 ... 8x10+edge: its last change, 0.002 %, follows one of 0.23 %. The true error
    of 8x10 is 0.057 % (54.6486 from 14x17 to 20x24+edge); the last change alone gave the
    floor, 0.05 %. Half the range of the last three levels is 0.115 %."""
    values = [53.56546818353317, 54.80569857630793, 54.681324943590795, 54.68008763308412]
    hist = [np.array([v]) for v in values]
    est = error_bound(hist, [30, 42, 63, 80], 3)[0]
    assert est >= 54.68008763308412 / 54.6486 - 1.0
    assert est == pytest.approx(0.5 * (values[1] - values[3]) / values[3], rel=1e-12)
    # a last change of a tenth of the one before is not a stall: the implied tail
    settled = [*hist[:3], np.array([values[2] - 0.1 * (values[1] - values[2])])]
    d = (settled[2][0] - settled[3][0]) / settled[3][0]
    tail = SAFETY * d / ((80 / 63) ** A_DEFAULT - 1.0)
    assert error_bound(settled, [30, 42, 63, 80], 3)[0] == pytest.approx(tail, rel=1e-12)


#: A random swept GE plate (``problems/checks/ge_swept_tapered.toml`` varied): its
#: flutter q stalls on the first four levels while the frequencies of the two modes
#: that coalesce are still far off.
SWEPT_PLATE = {
    "planform.le_sweep_deg": 3.7,
    "planform.tip_chord": 38.7,
    "planform.semi_span": 55.1,
    "layers[1].angle_deg": -31.6,
    "flight.q_max": 60.0,
}

#: Its flutter q from the independent FE model (``fe_check``, meshes 40, 60 and 80,
#: Richardson) and that extrapolation's uncertainty.
SWEPT_PLATE_FE_Q, SWEPT_PLATE_FE_ERROR = 4.625397564187631, 0.0005989554549702665


@pytest.mark.parametrize("name", ["or1", "checks/steel_strip"])
def test_the_frequencies_a_flutter_estimate_covers_are_the_natural_frequencies(name) -> None:
    """``FlutterResult.natural_hz`` (eigenvalues only, on the unreduced matrices, as
    ``refined_flutter`` keeps them: ``frequencies_kept``) are the
    elastic frequencies of ``free_vibration``, and ``flutter_values`` picks those of the
    modes the mechanism names (OR1: bending-torsion of modes 1 and 2; the strip too)."""
    problem = load_problem(PROBLEMS / f"{name}.toml", {"ritz.terms": 63})
    model = build_structural_model(problem.aircraft, problem.flight)
    res = search_with_frequencies(model)
    f = elastic_frequencies(free_vibration(model), 32)
    assert np.allclose(res.natural_hz[: len(f)], f, rtol=1e-10, atol=0.0)
    assert (res.critical_mode, res.partner_mode) in {
        ("elastic mode 1", "elastic mode 2"),
        ("elastic mode 2", "elastic mode 1"),
    }
    assert np.array_equal(flutter_values(res), [res.q_flutter, *res.natural_hz[:2]])


def test_a_q_that_settles_before_its_frequencies_is_not_taken_for_converged() -> None:
    """The plate's q on 5x6 ... 8x10+edge: 4.6619, 4.6337, 4.6363, 4.6355 (its own
    estimate 0.11 %), while f1 goes 5.567, 5.534, 5.519, 5.508 Hz (converged 5.488). The
    q of 8x10 is 0.22 % from the FE's; the estimate of f1, 1.9 %, bounds it."""
    sizes = [30, 42, 63, 80]
    q = [4.66191433, 4.63373519, 4.63628818, 4.63551935]
    f1 = [5.56657809, 5.53428248, 5.5186523, 5.50774449]
    f2 = [17.648394, 17.5762319, 17.56519282, 17.56045904]
    hist = [np.array(v) for v in zip(q, f1, f2, strict=True)]
    err = error_bound(hist, sizes, 3, FLUTTER_STALL)
    assert err[0] < abs(q[3] / SWEPT_PLATE_FE_Q - 1.0)  # q's own estimate misses it
    assert flutter_estimate(err)[0] == err[1] >= abs(q[3] / SWEPT_PLATE_FE_Q - 1.0)
    # a frequency estimate that is not finite is left out
    assert flutter_estimate(np.array([1e-3, np.inf, 2e-3]))[0] == 2e-3


def test_the_default_flutter_q_of_the_plate_is_within_its_estimate_of_the_fe() -> None:
    """``auto`` goes on until the named frequencies are within the tolerance (17x21+edge)."""
    problem = load_problem(PROBLEMS / "checks" / "ge_swept_tapered.toml", SWEPT_PLATE)
    res = refined_flutter(problem.aircraft, problem.flight)
    assert res.estimate.within_tolerance and res.estimate.levels[3] == "tensor 8x10+edge"
    assert len(res.estimate.levels) > 4
    err = abs(res.result.q_flutter / SWEPT_PLATE_FE_Q - 1.0)
    assert err <= res.estimate.worst + SWEPT_PLATE_FE_ERROR


#: Random OR1 variants (sweep, taper, aspect ratio and four ply angles drawn by a spot
#: check of the ninth session) whose default flutter q or frequencies the estimate did not
#: bound before it took oscillating levels and the safety factor into account (true errors
#: 0.16 % and 0.056 % against estimates of 0.11 % and 0.05 %).
OSCILLATING = [
    {
        "planform.midchord_sweep_deg": 17.3,
        "planform.taper_ratio": 0.32,
        "planform.aspect_ratio": 1.57,
        "layers[2].angle_deg": 60.4,
        "layers[3].angle_deg": -12.1,
        "layers[4].angle_deg": 47.2,
        "layers[5].angle_deg": -89.6,
    },
    {
        "planform.midchord_sweep_deg": 10.2,
        "planform.taper_ratio": 0.478,
        "planform.aspect_ratio": 2.97,
        "layers[2].angle_deg": 68.8,
        "layers[3].angle_deg": 62.3,
        "layers[4].angle_deg": 1.0,
        "layers[5].angle_deg": 16.0,
    },
    {  # stopped on its third level before MIN_LEVELS (0.19 % off, estimate 0.098 %)
        "planform.midchord_sweep_deg": 29.5,
        "planform.taper_ratio": 0.342,
        "planform.aspect_ratio": 1.96,
        "layers[2].angle_deg": 29.8,
        "layers[3].angle_deg": -60.9,
        "layers[4].angle_deg": -86.2,
        "layers[5].angle_deg": -19.0,
    },
    {  # stalled (STALL): 101.07, 100.83, 100.815 on 6x6 ... 8x8+edge, 0.091 % off, 0.077 %
        "planform.midchord_sweep_deg": -12.6,
        "planform.taper_ratio": 0.449,
        "planform.aspect_ratio": 2.16,
        "layers[2].angle_deg": -51.5,
        "layers[3].angle_deg": 74.2,
        "layers[4].angle_deg": -45.9,
        "layers[5].angle_deg": -9.9,
    },
]


@pytest.mark.parametrize("overrides", OSCILLATING, ids=["sweep17", "sweep10", "sweep30", "stalled"])
def test_estimate_bounds_the_error_of_oscillating_variants(overrides: dict) -> None:
    """The default flutter q and frequencies against the level three steps finer (whose
    own error only makes the measured one smaller: these levels converge from above); the
    flutter estimate also bounds the natural frequencies of the modes it names."""
    problem = load_problem(PROBLEMS / "or1.toml", overrides)
    flutter = refined_flutter(problem.aircraft, problem.flight)
    modes = refined_modes(problem.aircraft)
    for res, values in ((flutter, flutter_values), (modes, elastic_frequencies)):
        ac = res.model.aircraft
        for _ in range(3):
            ac = finer(ac)
        fine = build_structural_model(ac, problem.flight)
        ref = values(search_with_frequencies(fine) if res is flutter else free_vibration(fine))
        got = values(res.result)
        err = np.nan_to_num(np.abs(got / ref[: len(got)] - 1.0))  # NaN: a mode not named
        assert np.all(err <= res.estimate.error[: len(err)]), (err, res.estimate.error)


def _slowly_converging(model) -> np.ndarray:
    """A stand-in analysis: 1 + N^-0.2 in the number N of w functions (never within the
    tolerance at any level of the sequence)."""
    return np.array([1.0 + model.aircraft.ritz.terms**-0.2])


def test_auto_reports_the_finest_level_that_worked_when_the_next_one_fails() -> None:
    """The finest levels of some planforms are ill-conditioned (docs/verification.md):
    ``auto`` keeps the levels that worked and says why it stopped, instead of failing."""
    aircraft = load_problem(PROBLEMS / "or1.toml").aircraft

    def analyse(model):
        if model.aircraft.ritz.terms > 100:
            raise AnalysisError("condensed stiffness matrix is indefinite")
        return _slowly_converging(model)

    res = refine(aircraft, None, analyse, lambda values: values)
    assert res.model.aircraft.ritz.terms <= 100 < finer(res.model.aircraft).ritz.terms
    assert not res.estimate.within_tolerance
    stopped = f"the next level, {finer(res.model.aircraft).ritz.label}, failed"
    assert res.estimate.stopped.startswith(stopped)
    assert stopped in res.estimate.warning("flutter q")
    assert res.estimate.to_dict()["stopped"] == res.estimate.stopped

    def first_finer_fails(model):
        if model.aircraft.ritz.terms > aircraft.ritz.terms:
            raise AnalysisError("condensed stiffness matrix is indefinite")
        return _slowly_converging(model)

    with pytest.raises(AnalysisError):  # one level only, no estimate: the error itself
        refine(aircraft, None, first_finer_fails, lambda values: values)


def test_auto_says_when_the_level_sequence_ends_above_the_tolerance() -> None:
    res = refine(
        load_problem(PROBLEMS / "or1.toml").aircraft,
        None,
        _slowly_converging,
        lambda values: values,
    )
    assert finer(res.model.aircraft) is None and not res.estimate.within_tolerance
    assert res.estimate.stopped == "the level sequence ends there"
    assert res.estimate.warning("frequencies").endswith("; the level sequence ends there")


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


def test_an_explicit_level_off_the_sequence_says_why_it_has_no_estimate() -> None:
    """legendre n = 28 lies between the levels 26 and 34: no neighbour, an unknown
    estimate, and the warning names the levels to use instead (it said to raise terms)."""
    problem = load_problem(PROBLEMS / "or1.toml", {"ritz.basis": "legendre", "ritz.terms": 28})
    res = refined_modes(problem.aircraft)
    assert res.estimate.levels == ("legendre n=28",) and math.isinf(res.estimate.worst)
    msg = res.estimate.warning("frequencies")
    assert "legendre n=28 is not a level of the nested sequence" in msg
    assert "20, 26, 34, 44" in msg and msg.endswith("terms = 'auto'")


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


def test_a_fixed_level_whose_finer_level_fails_names_the_cause() -> None:
    """OR1 tailoring on 4x8+edge with a 4 x 4 Gauss rule (a case of test_fuzz_inputs):
    the level analyses, its finer neighbour's mass matrix is not positive definite. The
    level is reported, and its warning says that the next level failed and why (it was
    LAPACK's message on a leading minor, an exit 3 that named no field)."""
    overrides = {"ritz.terms": 20, "ritz.quadrature": [4, 4]}
    problem = load_problem(PROBLEMS / "or1_tailoring.toml", overrides)
    res = refined_flutter(problem.aircraft, problem.flight)
    assert res.result.q_flutter is not None
    nxt = finer(res.model.aircraft).ritz.label
    assert res.estimate.stopped.startswith(f"the next level, {nxt}, failed (mass matrix is")
    assert "ritz.quadrature" in res.estimate.warning("flutter q")


def _levels_of(aircraft, labels):
    """The aircraft on each level of ``labels`` (in order), from the finer sequence."""
    out, ac = [], aircraft
    while ac is not None and len(out) < len(labels):
        if ac.ritz.label in labels:
            out.append(ac)
        ac = finer(ac)
    return out


@pytest.mark.parametrize("name", ["or1", "paper/is1_clamped"])
def test_continued_levels_give_the_q_of_their_own_search(name: str) -> None:
    """The levels below the reported one are continued from the level below
    (``continued_onset``) instead of searched: each q of the history is the q a full
    search of that level finds (a free bending-torsion onset; a clamped divergence)."""
    problem = load_problem(PROBLEMS / f"{name}.toml")
    res = refined_flutter(problem.aircraft, problem.flight)
    levels = _levels_of(problem.aircraft, res.estimate.levels)
    assert len(levels) == len(res.estimate.levels) >= 4
    for ac, continued in zip(levels, res.estimate.history, strict=True):
        searched = analyse_flutter(build_structural_model(ac, problem.flight)).q_flutter
        assert continued[0] == pytest.approx(searched, rel=1e-9)
    # what the record says: every level but the first and the reported one continued
    assert res.estimate.to_dict()["continued_levels"] == list(res.estimate.levels[1:-1])


def test_the_neighbours_of_an_explicit_level_are_continued_from_it() -> None:
    """``terms = 63`` (7x9) is searched; the coarser and the finer level are continued
    from its onset, and each q is that of its own search."""
    problem = load_problem(PROBLEMS / "or1.toml", {"ritz.terms": 63})
    res = refined_flutter(problem.aircraft, problem.flight)
    est = res.estimate
    assert len(est.levels) == 3 and est.reported == est.levels[1] == "tensor 7x9+edge"
    assert est.continued == (est.levels[0], est.levels[2])
    lower, upper = coarser(problem.aircraft), finer(problem.aircraft)
    for ac, continued in zip((lower, upper), (est.history[0], est.history[2]), strict=True):
        searched = analyse_flutter(build_structural_model(ac, problem.flight)).q_flutter
        assert continued[0] == pytest.approx(searched, rel=1e-9)


def _converging(model) -> np.ndarray:
    """A stand-in analysis: 1 + N^-1 in the number N of w functions."""
    return np.array([1.0 + 1.0 / model.aircraft.ritz.terms])


def test_a_continuation_the_reported_level_contradicts_is_replaced_by_full_analyses() -> None:
    """The reported level is analysed in full. When that analysis does not give the
    continued value (the continuation followed another crossing), or nothing to continue
    from, every level is analysed in full (each once: the two analysed before are kept),
    so the history is the full analyses'; when it does, only the first and the reported
    level are analysed."""
    aircraft = load_problem(PROBLEMS / "or1.toml").aircraft
    calls: list[int] = []

    def analyse(model):
        calls.append(model.aircraft.ritz.terms)
        return _converging(model)

    def run(offset: float):
        calls.clear()
        cont = Continuation(
            seed=lambda values: values,
            step=lambda model, _: _converging(model) + offset,
            values=lambda values: values,
        )
        return refine(aircraft, None, analyse, lambda values: values, cont)

    def full_history():
        return refine(aircraft, None, _converging, lambda values: values).estimate.history

    agreeing = run(0.0)
    levels = agreeing.estimate.levels
    assert len(calls) == 2 and calls[0] == aircraft.ritz.terms
    assert agreeing.estimate.reported == levels[-1]

    calls.clear()  # a reported level with nothing to continue from: every level searched
    no_seed = Continuation(
        seed=lambda values: None if values[0] < 1.0 + 1.0 / 80 else values,
        step=lambda model, _: _converging(model),
        values=lambda values: values,
    )
    unseeded = refine(aircraft, None, analyse, lambda values: values, no_seed)
    assert np.array_equal(np.ravel(unseeded.estimate.history), np.ravel(full_history()))
    terms = [ac.ritz.terms for ac in _levels_of(aircraft, unseeded.estimate.levels)]
    assert sorted(calls) == terms  # each level once

    contradicted = run(1e-3)
    full = refine(aircraft, None, _converging, lambda values: values)
    assert contradicted.estimate.levels == full.estimate.levels
    assert np.array_equal(np.ravel(contradicted.estimate.history), np.ravel(full.estimate.history))
    assert np.array_equal(contradicted.estimate.error, full.estimate.error)
    terms = [ac.ritz.terms for ac in _levels_of(aircraft, full.estimate.levels)]
    assert len(calls) == len(set(calls)) and set(terms) <= set(calls)  # each level once
    assert len(calls) > 2


@pytest.mark.parametrize(("angle", "window"), [(14.0, False), (15.0, True)])
def test_a_window_that_opens_on_a_continued_level_is_searched(angle: float, window: bool) -> None:
    """OR1 with the tailoring ply at 15 deg: below the bending-torsion onset the
    rigid-pitch damping has a maximum at -2e-3 |lambda| on the first level (5x6), -9e-5 on
    the next two, and from 8x10 on a body-freedom window opens there. The maximum is
    followed onto each continued level (``continued_onset``), so 8x10 is searched and its
    first onset, the window's, is continued from there. At 14 deg the maximum stays near
    -1e-2 and only the first and the reported level are searched. Either way the levels,
    the q and the history are those of every level searched."""
    problem = load_problem(PROBLEMS / "or1.toml", {"layers.5.angle_deg": angle})
    first = analyse_flutter(build_structural_model(problem.aircraft, problem.flight))
    assert len(first_onset(first).humps) == 1 and first.mechanism == "bending-torsion"
    searches: list[int] = []

    def analyse(model):
        searches.append(model.aircraft.ritz.terms)
        return analyse_flutter(model)

    res = refined_flutter(problem.aircraft, problem.flight, analyse=analyse)
    terms = [ac.ritz.terms for ac in _levels_of(problem.aircraft, res.estimate.levels)]
    assert searches == ([terms[0], terms[3], terms[-1]] if window else [terms[0], terms[-1]])
    assert (res.result.mechanism == "body-freedom") == window
    full = refined_flutter(problem.aircraft, problem.flight, continued=False)
    assert res.estimate.levels == full.estimate.levels
    assert res.result.q_flutter == full.result.q_flutter
    history, full_history = np.ravel(res.estimate.history), np.ravel(full.estimate.history)
    assert np.allclose(history, full_history, rtol=1e-9, equal_nan=True)
