"""The fast paths of the flutter search agree with the slow ones they replaced.

``_eig`` is scipy.linalg.eig's LAPACK call; ``root_near`` is the nearest root of all
roots with its exact derivative; ``refine_crossing`` (safeguarded Newton) gives
Brent's crossing; ``truncation_confirmed`` (critical root first) answers as the
all-roots test; ``_candidate_intervals`` holds every interval with a crossing.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from conftest import AN1_LEVEL, PROBLEMS

from mdo.aeroelastic.analysis import (
    FLUTTER_MODES,
    TRUNCATION_RTOL,
    _with_onset,
    aeroelastic,
    analyse_flutter,
    truncation_confirmed,
)
from mdo.aeroelastic.flutter import (
    ROUNDOFF,
    FlutterResult,
    _candidate_intervals,
    _interval_crossings,
    flutter_search,
    grid,
    refine_crossing,
)
from mdo.aeroelastic.roots import Aeroelastic, _eig, eigenvalue_near, root_near, solve_roots
from mdo.problem import load_problem
from mdo.structure.aircraft import lambda_a_per_q, omega_scale
from mdo.structure.model import build_structural_model


@pytest.fixture(scope="module")
def an1() -> tuple[Aeroelastic, Aeroelastic, FlutterResult]:
    """AN1: reduced and unreduced matrices and the reduced search."""
    job = load_problem(PROBLEMS / "an1.toml", AN1_LEVEL)
    model = build_structural_model(job.aircraft, job.flight)
    reduced, full = aeroelastic(model), aeroelastic(model, None, None)
    assert (reduced.size, full.size) == (2 * FLUTTER_MODES + 2, 162)
    q = grid(job.flight.q_max, job.flight.q_points)
    res = flutter_search(reduced, q, omega_scale(job.aircraft), lambda_a_per_q(job.aircraft))
    assert res.q_flutter is not None
    return reduced, full, res


def _two_dof(kappa: float, c: float, h: float) -> Aeroelastic:
    """Clamped 2-DOF of tests/test_flutter.py: K = diag(1, 2), K_A = [[kappa, c], [-c, 0]]."""
    KA = np.array([[kappa, c], [-c, 0.0]])
    return Aeroelastic(np.eye(2), np.diag([1.0, 2.0]), KA, h * np.eye(2), 1.0, False)


def _brent(ae: Aeroelastic, qa: float, la: complex, qb: float, lb: complex) -> float:
    """The refinement it replaced: Brent on the root nearest the linear interpolation."""

    def damping(q: float) -> float:
        t = (q - qa) / (qb - qa)
        return eigenvalue_near(ae, q, la + t * (lb - la)).real

    return scipy.optimize.brentq(damping, qa, qb, xtol=1e-14 * max(qb, 1.0), rtol=1e-12)


def _onset_bracket(res: FlutterResult) -> tuple[float, complex, float, complex]:
    """The sweep samples around the first onset, on its branch."""
    onset = next(c for c in res.crossings if c.kind == "onset")
    k = int(np.searchsorted(res.sweep.q, onset.q))
    b = onset.branch
    sw = res.sweep
    return float(sw.q[k - 1]), complex(sw.lam[k - 1, b]), float(sw.q[k]), complex(sw.lam[k, b])


def test_eig_is_scipy_eig_bit_for_bit(an1) -> None:
    """The lean dgeev call returns exactly what scipy.linalg.eig does."""
    reduced, full, res = an1
    rng = np.random.default_rng(4)
    mats = [rng.standard_normal((n, n)) for n in (1, 2, 7, 30)] + [np.diag([1.0, 2.0, 3.0])]
    mats += [ae.state_matrix(0.9 * res.q_flutter)[0] for ae in (reduced, full)]
    for A in mats:
        got = _eig(A)
        ref = scipy.linalg.eig(A, left=True, right=True)
        for g, r in zip(got, ref, strict=True):
            np.testing.assert_array_equal(g, r)


def test_root_near_is_the_nearest_root_with_its_derivative(an1) -> None:
    """Inverse iteration finds the root ``solve_roots`` has nearest the guess, with the
    same exact derivative, from the seeded start and from a previous call's vectors."""
    reduced, full, res = an1
    for ae in (reduced, full):
        for q in (0.3 * res.q_flutter, res.q_flutter, 1.7 * res.q_flutter):
            roots = solve_roots(ae, q)
            low = np.argsort(np.abs(roots.lam))[2:40:6]
            start = None
            for j in low:
                guess = roots.lam[j] * (1.0 + 1e-3)
                lam, dlam, start = root_near(ae, q, complex(guess), start)
                assert abs(lam - roots.lam[j]) <= 1e-9 * abs(roots.lam[j])
                assert abs(dlam - roots.dlam_dq[j]) <= 1e-6 * abs(roots.dlam_dq[j])


@pytest.mark.parametrize("which", ["reduced", "full"])
def test_newton_refinement_agrees_with_brent_on_a_wing(an1, which: str) -> None:
    """AN1's onset, bracketed by the sweep samples: Newton and Brent agree to 1e-10."""
    reduced, full, res = an1
    ae = reduced if which == "reduced" else full
    qa, la, qb, lb = _onset_bracket(res)
    if which == "full":  # the unreduced branch through the reduced samples
        la, lb = eigenvalue_near(full, qa, la), eigenvalue_near(full, qb, lb)
    q_star, lam = refine_crossing(ae, qa, la, qb, lb)
    assert q_star == pytest.approx(_brent(ae, qa, la, qb, lb), rel=1e-10)
    assert abs(lam.real) < ROUNDOFF * abs(lam)
    assert lam == pytest.approx(eigenvalue_near(ae, q_star, lam), rel=1e-10)


@pytest.mark.parametrize(
    ("kappa", "c", "h", "q_max"), [(0.0, 0.4, 0.05, 4.0), (1.0, 0.04, 0.01, 2.8)]
)
def test_newton_refinement_agrees_with_brent_on_closed_form_systems(
    kappa: float, c: float, h: float, q_max: float
) -> None:
    """Every crossing of the 2-DOF coalescence and of the narrow hump (an onset and a
    restabilisation inside one grid step): Newton and Brent agree to 1e-10."""
    ae = _two_dof(kappa, c, h)
    res = flutter_search(ae, grid(q_max, 8), 1.0, 1.0)
    assert res.crossings
    for cr in res.crossings:
        qa, qb = cr.q * (1.0 - 1e-3), cr.q * (1.0 + 1e-3)
        la, lb = eigenvalue_near(ae, qa, cr.lam), eigenvalue_near(ae, qb, cr.lam)
        q_star, _ = refine_crossing(ae, qa, la, qb, lb)
        assert q_star == pytest.approx(_brent(ae, qa, la, qb, lb), rel=1e-10)
        assert q_star == pytest.approx(cr.q, rel=1e-10)


def test_refinement_of_a_shifted_bracket_agrees_with_brent(an1) -> None:
    """Both ends unstable (as next to a neutral round-off end): the bracket is on
    Re(lambda) - s with s = ``floor`` kept inside the ends' values, as before."""
    reduced, _, res = an1
    qa, la, qb, lb = _onset_bracket(res)
    q_on, lam_on = refine_crossing(reduced, qa, la, qb, lb)
    qc = q_on + 0.1 * (qb - q_on)
    lc = eigenvalue_near(reduced, qc, lam_on)
    assert 0.0 < lc.real < lb.real
    s = 0.5 * (lc.real + lb.real)
    q_star, lam = refine_crossing(reduced, qc, lc, qb, lb, floor=s)
    ref = scipy.optimize.brentq(
        lambda q: eigenvalue_near(reduced, q, lc + (q - qc) / (qb - qc) * (lb - lc)).real - s,
        qc,
        qb,
        xtol=1e-14 * qb,
        rtol=1e-12,
    )
    assert q_star == pytest.approx(ref, rel=1e-10)
    assert lam.real == pytest.approx(s, rel=1e-8)


def _all_roots_confirmed(full: Aeroelastic, res: FlutterResult) -> bool:
    """``truncation_confirmed`` as it was: all eigenvalues below, the critical root above."""
    q = res.q_flutter
    q_lo = float(res.sweep.q[-1]) if q is None else q * (1.0 - TRUNCATION_RTOL)
    lam = scipy.linalg.eigvals(full.state_matrix(q_lo)[0])
    if np.max(lam.real) > ROUNDOFF * np.max(np.abs(lam)):
        return False
    if q is None:
        return True
    onset = next(c for c in res.crossings if c.kind == "onset")
    return eigenvalue_near(full, q * (1.0 + TRUNCATION_RTOL), onset.lam).real > 0.0


def test_truncation_check_answers_as_the_all_roots_test(an1) -> None:
    """Onsets placed around the unreduced one: both answers occur and always agree."""
    reduced, full, res = an1
    job = load_problem(PROBLEMS / "an1.toml", AN1_LEVEL)
    q_full = analyse_flutter(build_structural_model(job.aircraft, job.flight)).q_flutter
    onset = next(c for c in res.crossings if c.kind == "onset")
    answers = []
    for rel in (-3e-2, -2e-3, -3e-4, -1e-4, 0.0, 1e-4, 3e-4, 2e-3, 3e-2):
        q = q_full * (1.0 + rel)
        moved = _with_onset(res, onset, q, eigenvalue_near(full, q, onset.lam))
        answer = truncation_confirmed(full, moved)
        assert answer == _all_roots_confirmed(full, moved)
        answers.append(answer)
    assert True in answers and False in answers


@pytest.mark.parametrize("name", ["is1", "an1"])
def test_candidate_intervals_hold_every_crossing(name: str) -> None:
    """Every (interval, branch) where ``_interval_crossings`` finds something is a
    candidate (IS1: body-freedom onset, restabilisation and later onsets)."""
    job = load_problem(PROBLEMS / f"{name}.toml")
    model = build_structural_model(job.aircraft, job.flight)
    ae = aeroelastic(model)
    res = flutter_search(
        ae, grid(job.flight.q_max, job.flight.q_points), 1.0, lambda_a_per_q(job.aircraft)
    )
    sw = res.sweep
    floor = ROUNDOFF * np.max(np.abs(sw.lam), axis=1)
    slope_floor = ROUNDOFF * np.max(np.abs(sw.dlam_dq[0]))
    cand = _candidate_intervals(sw, floor, slope_floor, res.omega_1)
    hits = 0
    for b in range(sw.lam.shape[1]):
        for k in range(1, len(sw.q)):
            if _interval_crossings(ae, sw, b, k, floor, slope_floor, res.omega_1):
                hits += 1
                assert cand[k - 1, b]
    assert hits >= 1
