"""Flutter search: constructed systems with closed-form roots, and wing properties."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from conftest import PROBLEMS

import mdo.aeroelastic.analysis as analysis
from mdo.aeroelastic.analysis import aeroelastic, analyse_flutter
from mdo.aeroelastic.flutter import assignment, flutter_search, grid, static_crossing, track
from mdo.aeroelastic.roots import Aeroelastic, solve_roots
from mdo.problem import load_problem
from mdo.run import prepare
from mdo.structure.aircraft import lambda_a_per_q, omega_scale
from mdo.structure.model import build_structural_model
from mdo.structure.modes import free_vibration

U = 1.0


def _two_dof(k1: float, k2: float, kappa: float, c: float, h: float) -> Aeroelastic:
    """Clamped 2-DOF: M = I, K = diag(k1, k2), K_A = [[kappa, c], [-c, 0]], H = h I."""
    return Aeroelastic(
        np.eye(2), np.diag([k1, k2]), np.array([[kappa, c], [-c, 0.0]]), h * np.eye(2), U, False
    )


def _closed_form(ae: Aeroelastic, q: float) -> np.ndarray:
    """Roots of det(lambda^2 I + lambda q h / U I + K + q K_A) = 0 in closed form.

    H = h I commutes, so lambda solves lambda^2 + (q h / U) lambda + mu = 0 for each
    eigenvalue mu of K + q K_A, mu = tr/2 +- sqrt(tr^2/4 - det) (2 x 2).
    """
    Kq = ae.Kc + q * ae.KA
    tr, det = np.trace(Kq), np.linalg.det(Kq)
    disc = np.sqrt(complex(tr * tr / 4.0 - det))
    h = ae.H[0, 0]
    out = []
    for mu in (tr / 2.0 + disc, tr / 2.0 - disc):
        b = q * h / U
        root = np.sqrt(b * b / 4.0 - mu + 0j)
        out += [-b / 2.0 + root, -b / 2.0 - root]
    return np.array(out)


def _closed_form_crossings(ae: Aeroelastic, q_max: float) -> list[float]:
    """q where the largest real part of the closed-form roots changes sign."""
    qs = np.linspace(1e-9, q_max, 20001)
    g = np.array([_closed_form(ae, q).real.max() for q in qs])
    out = []
    for i in np.nonzero(np.sign(g[1:]) != np.sign(g[:-1]))[0]:
        out.append(
            scipy.optimize.brentq(
                lambda q: _closed_form(ae, q).real.max(), qs[i], qs[i + 1], xtol=1e-14
            )
        )
    return out


def test_tracking_follows_branches_through_a_frequency_crossing() -> None:
    """Uncoupled modes whose frequencies cross: each branch keeps its own closed form."""
    ae = Aeroelastic(
        np.eye(2), np.diag([1.0, 4.0]), np.diag([1.0, -1.0]), 0.02 * np.eye(2), U, False
    )
    q = np.linspace(0.0, 2.5, 26)  # frequencies cross at q = 1.5
    sw = track(ae, q, 1.0)
    for b in range(4):
        kind = (
            0 if abs(sw.lam[0, b].imag - 1.0) < 1e-9 or abs(sw.lam[0, b].imag + 1.0) < 1e-9 else 1
        )
        sign = math.copysign(1.0, sw.lam[0, b].imag)
        k0, dk = (1.0, 1.0) if kind == 0 else (4.0, -1.0)
        for qi, lam in zip(sw.q, sw.lam[:, b], strict=True):
            b_ = 0.02 * qi / U
            expected = -b_ / 2 + sign * 1j * math.sqrt(k0 + dk * qi - b_ * b_ / 4)
            assert lam == pytest.approx(expected, abs=1e-9)


def test_coalescence_flutter_matches_closed_form() -> None:
    ae = _two_dof(1.0, 2.0, 0.0, 0.4, 0.05)
    exact = _closed_form_crossings(ae, 4.0)
    res = flutter_search(ae, grid(4.0, 21), 1.0, 1.0)
    assert res.q_flutter == pytest.approx(exact[0], rel=1e-8)
    # the refined root is on the imaginary axis to round-off
    roots = scipy.linalg.eigvals(ae.state_matrix(res.q_flutter)[0])
    assert np.abs(roots.real).min() < 1e-9 * np.abs(roots).max()
    # the tracked roots agree with the closed form at every sample (as sets); next to
    # the coalescence the roots are ill-conditioned (error ~ round-off / their gap)
    for qi, lam in zip(res.sweep.q, res.sweep.lam, strict=True):
        exact_roots = _closed_form(ae, qi)
        dist = np.abs(lam[:, None] - exact_roots[None, :])
        gap = np.min(np.abs(exact_roots[:, None] - exact_roots[None, :]) + np.eye(4))
        rows, cols = scipy.optimize.linear_sum_assignment(dist)
        assert dist[rows, cols].max() < 1e-9 + min(1e-13 / max(gap, 1e-300), 1e-7)


def test_narrow_hump_between_grid_points_is_found() -> None:
    """Mode 1 stiffens through mode 2: flutter only while they are close (a hump).

    The unstable interval is narrower than one grid step of the sweep.
    """
    ae = _two_dof(1.0, 2.0, 1.0, 0.04, 0.01)
    exact = _closed_form_crossings(ae, 2.8)
    assert len(exact) == 2 and 0.8 < exact[0] < exact[1] < 1.2
    res = flutter_search(ae, grid(2.8, 8), 1.0, 1.0)  # points 0.8 and 1.2 straddle the hump
    assert [c.kind for c in res.crossings] == ["onset", "restabilisation"]
    np.testing.assert_allclose([c.q for c in res.crossings], exact, rtol=1e-8)


def _decoupled(omega: np.ndarray, damping: np.ndarray) -> Aeroelastic:
    """Uncoupled modes lambda^2 + q c lambda + omega^2 = 0 (U = 1, no K_A)."""
    n = len(omega)
    return Aeroelastic(np.eye(n), np.diag(omega**2), np.zeros((n, n)), np.diag(damping), 1.0, False)


def _decoupled_root(omega: float, c: float, q: float) -> complex:
    return complex(-0.5 * q * c, math.sqrt(omega**2 - (0.5 * q * c) ** 2))


@pytest.mark.parametrize("extra", [0, 60], ids=["all-eigenvalues", "refined-on-T"])
def test_hidden_coalescence_pair_is_the_two_branches_not_a_root_between(extra: int) -> None:
    """Two branches of like frequency and damping -1 and -9 at q = 1, a third branch
    between them (-5, at their mean): the pair's roots are the two branches' own, the
    least stable first. (The two roots nearest the pair's middle, the rule before the
    seventh session, are the third and one of the two.) When both interpolated positions
    are next to one root, the two roots nearest the middle are taken. ``extra``
    well-separated higher modes make the state matrix large enough for the T(lambda)
    refinement (which then lands twice on one root and hands over to all eigenvalues)."""
    import mdo.aeroelastic.flutter as fl

    roots = {"A": (-1.0, 10.0), "B": (-9.0, 10.1), "C": (-5.0, 10.05)}  # (Re, Im) at q = 1
    c = np.array([-2.0 * re for re, _ in roots.values()])
    omega = np.sqrt([re**2 + im**2 for re, im in roots.values()])
    high = 100.0 + 10.0 * np.arange(extra)
    ae = _decoupled(np.concatenate([omega, high]), np.concatenate([c, np.full(extra, 0.1)]))
    assert (ae.M.shape[0] * 2 >= fl.PAIR_REFINE_FROM) == (extra > 0)
    pair = np.array([[_decoupled_root(omega[i], c[i], q) for i in (0, 1)] for q in (0.9, 1.1)])
    got = fl._pair_roots(ae, 1.0, 0.9, 1.1, pair)
    a, b, c_root = (_decoupled_root(omega[i], c[i], 1.0) for i in range(3))
    np.testing.assert_allclose(got, [a, b], rtol=1e-10)
    # both interpolated positions next to one root (A): the two roots nearest the
    # middle instead, A and then C (distance 4) rather than B (distance 8)
    close = np.array([[pair[0, 0], pair[0, 0] + 1e-3], [pair[1, 0], pair[1, 0] + 1e-3]])
    np.testing.assert_allclose(fl._pair_roots(ae, 1.0, 0.9, 1.1, close), [a, c_root], rtol=1e-10)


@pytest.fixture(scope="module")
def an1():
    problem = load_problem(PROBLEMS / "an1.toml")
    model = build_structural_model(problem.aircraft, problem.flight)
    return problem, model, analyse_flutter(model)


def test_zero_dynamic_pressure_gives_the_free_vibration_frequencies(an1) -> None:
    """At q = 0 the roots of the unreduced state matrix are i omega of free vibration
    (``free_vibration``: the symmetric generalized eigenproblem, another code path)."""
    _, model, _ = an1
    modes = free_vibration(model)
    lam0 = solve_roots(aeroelastic(model, modes=None), 0.0).lam
    omega = np.sort(np.abs(lam0.imag[lam0.imag > 1e-6]))
    np.testing.assert_allclose(omega, modes.omega[2:], rtol=1e-9)
    assert np.abs(lam0.real).max() < 1e-9 * np.abs(lam0).max()


def test_refined_onset_is_on_the_imaginary_axis(an1) -> None:
    _, model, res = an1
    assert res.q_flutter is not None
    full = aeroelastic(model, modes=None)  # the reported onset is the unreduced model's
    roots = scipy.linalg.eigvals(full.state_matrix(res.q_flutter)[0])
    j = np.argmin(np.abs(roots - complex(0.0, 2 * math.pi * res.frequency_hz)))
    assert abs(roots[j].real) < 1e-9 * abs(roots[j])
    # nothing unstable just below it
    below = scipy.linalg.eigvals(full.state_matrix(res.q_flutter * 0.999)[0])
    assert below.real.max() < 0.0


def test_flutter_does_not_depend_on_the_rigid_body_reference_point(an1) -> None:
    problem, _, res = an1
    for x_r in (0.0, 300.0):
        ac = dataclasses.replace(problem.aircraft, reference_point=x_r)
        moved = analyse_flutter(build_structural_model(ac, problem.flight))
        assert moved.q_flutter == pytest.approx(res.q_flutter, rel=1e-7)
        assert moved.frequency_hz == pytest.approx(res.frequency_hz, rel=1e-7)


def test_forward_swept_wing_body_freedom_free_and_divergence_clamped() -> None:
    free = load_problem(PROBLEMS / "is1.toml")
    res = analyse_flutter(build_structural_model(free.aircraft, free.flight))
    assert res.mechanism == "body-freedom"
    assert res.frequency_ratio < 1.0
    clamped = load_problem(
        PROBLEMS / "is1.toml", {"fuselage.boundary": "clamped", "flight.lambda_a_max": 200.0}
    )
    res_c = analyse_flutter(build_structural_model(clamped.aircraft, clamped.flight))
    assert res_c.mechanism == "divergence"
    assert abs(res_c.frequency_hz) < 1e-6


def test_rigid_aircraft_short_period_matches_two_dof_piston_theory() -> None:
    """A very stiff wing: the lowest roots are those of the rigid 2-DOF aircraft.

    Independent model: rectangular flat plate (no thickness term), uniform C, mass
    properties and aerodynamic moments integrated in closed form here.
    """
    problem = load_problem(
        PROBLEMS / "pl1.toml",
        {
            "fuselage": {
                "boundary": "free",
                "nonwing_weight": 2000.0,
                "pitch_inertia": 4.0e6,
                "pitch_inertia_basis": "weight",
                "cg_root_chord_fraction": 0.3,
                "reference_point": 0.0,
            },
            "flight.thickness_term": False,
            "materials.S.E1": 3.0e13,
            "materials.S.E2": 3.0e13,
            "materials.S.G12": 1.15e13,
            "materials.S.G13": 1.15e13,
            "materials.S.G23": 1.15e13,
        },
    )
    ac, fl = problem.aircraft, problem.flight
    ae = aeroelastic(build_structural_model(ac, fl))
    c, s = ac.planform.root_chord, ac.planform.semi_span
    area = c * s
    m_w = 2.0 * ac.layers[0].material.density * ac.layers[0].control[0, 0] * area
    m_f, i_f, x_f = ac.fuselage.mass, ac.fuselage.pitch_inertia, ac.fuselage.x_cg
    M = np.array(
        [
            [m_f + m_w, m_f * x_f + m_w * c / 2],
            [m_f * x_f + m_w * c / 2, i_f + m_f * x_f**2 + m_w * c * c / 3],
        ]
    )
    q = 50.0  # psi (q_max scales with the stiffened E_ref)
    C = 4.0 * q / fl.mach
    # load: -int C (psi + w' / U + x psi' / U) (dw + x dpsi) over the plate, x_R = 0
    K_A = C * area * np.array([[0.0, 1.0], [0.0, c / 2]])
    H = C * area * np.array([[1.0, c / 2], [c / 2, c * c / 3]])
    # 2-DOF quadratic eigenproblem in state form
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K_A, -Minv @ H / fl.airspeed]])
    expected = scipy.linalg.eigvals(A)
    expected = expected[np.abs(expected) > 1e-9 * np.abs(expected).max()]  # climb root
    roots = scipy.linalg.eigvals(ae.state_matrix(q)[0])
    low = roots[np.argsort(np.abs(roots))][: len(expected)]
    np.testing.assert_allclose(np.sort_complex(low), np.sort_complex(expected), rtol=1e-6)


def test_statically_unstable_aircraft_diverges_from_zero_q() -> None:
    """AN1 at 30 deg forward sweep: c.g. behind the neutral point, a real root > 0 at q = 0+."""
    problem = load_problem(PROBLEMS / "an1.toml", {"planform.midchord_sweep_deg": -30.0})
    res = analyse_flutter(build_structural_model(problem.aircraft, problem.flight))
    assert res.q_flutter == 0.0
    assert res.mechanism == "divergence"
    assert res.crossings[0].label == "rigid pitch"
    # the oscillatory instability later on is still reported
    assert any(c.q > 0.0 and c.kind == "onset" for c in res.crossings)


SHIPPED_FLUTTER = sorted(p.stem for p in PROBLEMS.glob("*.toml") if "[flight]" in p.read_text())


def _analysis_inputs(name: str) -> str:
    """Everything ``analyse_flutter`` of the file's nominal design depends on, exactly:
    the aircraft (all but its name) and the flight condition at the test's level, as a
    repr with every float to round-trip precision."""
    job = load_problem(PROBLEMS / f"{name}.toml", {"ritz.terms": 20})
    with np.printoptions(threshold=sys.maxsize, precision=17):
        return repr((dataclasses.replace(job.aircraft, name=""), job.flight))


def _same_analysis_groups(names: list[str]) -> list[list[str]]:
    """The shipped files grouped by identical analysis inputs: files that differ only in
    their [design], [envelope], name or title (or1_tailoring, or1_min_weight and
    or1_tailoring_large; or1 and or1_envelope; an1 and an1_tailoring) give bit for bit
    the same flutter searches, so each group is searched once (the 1e4 sweep is most of
    this test's time) and its other members are checked to be in it."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(_analysis_inputs(name), []).append(name)
    return list(groups.values())


FLUTTER_GROUPS = _same_analysis_groups(SHIPPED_FLUTTER)


def test_every_shipped_flutter_problem_is_in_one_range_group() -> None:
    assert sorted(n for g in FLUTTER_GROUPS for n in g) == SHIPPED_FLUTTER
    for group in FLUTTER_GROUPS:  # recomputed here, so a changed file leaves its group
        assert all(_analysis_inputs(n) == _analysis_inputs(group[0]) for n in group)


@pytest.mark.parametrize("group", FLUTTER_GROUPS, ids=["+".join(g) for g in FLUTTER_GROUPS])
def test_first_onset_does_not_depend_on_the_range_searched(group: list[str]) -> None:
    """Every shipped problem: the same q_flutter (1e-6) for q_max from 1.01 to 1e4 times
    q_flutter (the steps follow the roots, not the grid: the first grid interval is then
    hundreds of times the onset, and the search halves its way down), and no instability
    reported for a q_max far below it (the round-off floor), with a note where it is
    unresolvable. Files with identical analysis inputs (``FLUTTER_GROUPS``) are searched
    once. (Up to 1e8 the onset is the same too, but beyond 1e7 q_flutter PL1's real roots
    sit at the round-off floor, 1e-9 of the largest root, and the search spends 6 s on
    their sign; docs/flutter.md.)"""
    job = load_problem(PROBLEMS / f"{group[0]}.toml", {"ritz.terms": 20})
    model = build_structural_model(job.aircraft, job.flight)
    base = analyse_flutter(model)
    if base.q_flutter is None:
        base = analyse_flutter(model, q_max=1e3 * model.flight.q_max)
    qf = base.q_flutter
    assert qf is not None and qf > 0.0
    for factor in (1.01, 1e4):
        res = analyse_flutter(model, q_max=factor * qf)
        assert res.q_flutter == pytest.approx(qf, rel=1e-6)
        assert factor != 1.01 or not res.notes
    for q_max in (1e-3 * qf, 1e-9):
        res = analyse_flutter(model, q_max=q_max)
        assert res.q_flutter is None and not res.crossings
    assert res.notes  # at 1e-9: far below what the model resolves


@pytest.mark.parametrize("hungarian_rows", [8, 10**6])
def test_assignment_is_the_minimum_cost_assignment(hungarian_rows, monkeypatch) -> None:
    """``assignment`` against SciPy's, on costs with and without conflicting rows; with
    the shipped limit of the Hungarian completion, and with it for every conflict."""
    import mdo.aeroelastic.flutter as flutter

    monkeypatch.setattr(flutter, "HUNGARIAN_ROWS", hungarian_rows)
    rng = np.random.default_rng(7)
    conflicts = 0
    for n in (1, 2, 5, 12, 40):
        for clear in (True, False):  # each row's cheapest column a different one, or random
            cost = rng.random((n, n)) - (10.0 * np.eye(n) if clear else 0.0)
            cost = cost[:, rng.permutation(n)]
            rows, cols = scipy.optimize.linear_sum_assignment(cost)
            mine = assignment(cost)
            conflicts += np.unique(np.argmin(cost, axis=1)).size < n
            assert sorted(mine) == list(range(n))
            best = cost[rows, cols].sum()
            assert cost[np.arange(n), mine].sum() == pytest.approx(best, rel=1e-14)
    assert conflicts >= 3  # the fallback ran
    # the Hungarian completion: one column cheapest for many rows, skewed costs, and
    # few conflicts in a well-tracked step (a near-diagonal cost with two swapped rows)
    for trial in range(300):
        n = int(rng.integers(2, 50))
        cost = rng.random((n, n)) ** (1, 4, 12)[trial % 3]
        if trial % 4 == 0:
            cost[:, int(rng.integers(n))] *= 1e-3
        elif trial % 4 == 1:
            cost = cost + 10.0 * (1.0 - np.eye(n))
            i = int(rng.integers(n - 1))
            cost[i + 1, i] = cost[i, i] - 1e-3
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        assert np.array_equal(assignment(cost), cols[np.argsort(rows)]), trial


#: The AN1 tailoring optimum committed in the eighth session (results/regression, made on
#: tensor 10x13+edge, 130 w functions; the ninth session's estimate optimizes on 12x15):
#: the layer-5 angle [rad] and bilinear thickness controls [in], and its flutter q.
AN1_OPTIMUM_S8 = {
    "layer5.angle": 0.31960631810536066,
    "layer5.t[0,0]": 0.12767002623270565,
    "layer5.t[0,1]": 0.005000000000081488,
    "layer5.t[1,0]": 0.0759951751390043,
    "layer5.t[1,1]": 0.005000000000111125,
}
AN1_OPTIMUM_S8_Q = 1405.206338302473  # measured with the strips of levels.strip_points


def test_an_onset_followed_far_onto_the_unreduced_matrices_lists_no_truncated_crossings() -> None:
    """An AN1 tailoring optimum (lambda_a 280, ``AN1_OPTIMUM_S8``): the 32-mode search
    puts the onset 2.6 % high, ``onset_on_full`` follows it onto the unreduced matrices
    (no second search on 64 modes), and the reduced search's later crossings (elastic
    modes 18-26 at 210-255 Hz) are left out with a note. The onset is the one committed
    with the optimum, which was made by following the onset of a second search, on 64
    modes."""
    path = PROBLEMS / "an1_tailoring.toml"
    job = prepare(path, {"ritz.terms": 130, "design.ipopt.print_level": 0})
    p = job.space.p(np.array([AN1_OPTIMUM_S8[n] for n in job.space.names]))
    res = analyse_flutter(job.model, p, 1.5 * AN1_OPTIMUM_S8_Q)  # as ``reanalyse``
    assert [c.kind for c in res.crossings] == ["onset"]
    assert any("not listed" in n and "% from the unreduced" in n for n in res.notes)
    assert res.q_flutter == pytest.approx(AN1_OPTIMUM_S8_Q, rel=1e-9)


def test_every_listed_crossing_is_a_sign_change_of_the_unreduced_model(monkeypatch) -> None:
    """The forward-swept AN1 on tensor 7x9+edge (63 w functions, its default level until
    the ninth session), searched on 24 modes (a truncation with an artefact): the reduced
    search lists an onset of elastic mode 10 near 1462 lbf/in^2 that the unreduced matrices
    do not have; it is left out with a note, and every crossing listed is where a root of
    the unreduced state matrix changes sign, the way its kind says (all eigenvalues, 1e-7
    either side)."""
    monkeypatch.setattr(analysis, "FLUTTER_MODES", 24)
    problem = load_problem(PROBLEMS / "paper" / "an1_forward.toml", {"ritz.terms": 63})
    model = build_structural_model(problem.aircraft, problem.flight)
    assert model.aircraft.ritz.label == "tensor 7x9+edge"
    reduced = aeroelastic(model, modes=24)
    assert reduced.basis is not None
    q = grid(problem.flight.q_max, problem.flight.q_points)
    searched = flutter_search(
        reduced, q, omega_scale(problem.aircraft), lambda_a_per_q(problem.aircraft)
    )
    assert any(abs(c.q / 1462.57 - 1.0) < 1e-3 for c in searched.crossings)
    res = analyse_flutter(model)
    assert not any(abs(c.q / 1462.57 - 1.0) < 1e-2 for c in res.crossings)
    assert any("1462.57 (onset, elastic mode 10)" in n for n in res.notes)
    full = aeroelastic(model, modes=None)
    later = [c for c in res.crossings if c.q > 0.0]
    assert later
    for c in later:
        below, above = (
            scipy.linalg.eigvals(full.state_matrix(c.q * f)[0]) for f in (1 - 1e-7, 1 + 1e-7)
        )
        lo, hi = (r[np.argmin(np.abs(r - c.lam))].real for r in (below, above))
        assert (lo < 0.0 < hi) if c.kind == "onset" else (hi < 0.0 < lo), c


def test_static_crossing_is_the_divergence_eigenvalue() -> None:
    """A clamped wing's divergence onset (``static_crossing``) is the smallest positive real
    eigenvalue q of K_c x = -q K_A x of the unreduced matrices (QZ, scipy.linalg.eigvals)."""
    problem = load_problem(PROBLEMS / "is1_clamped_divergence.toml")
    model = build_structural_model(problem.aircraft, problem.flight)
    res = analyse_flutter(model)
    assert res.mechanism == "divergence"
    mats = model.evaluate()
    q = scipy.linalg.eigvals(mats["Kc"], -mats["KA"])
    real = q[np.isfinite(q) & (np.abs(q.imag) <= 1e-9 * np.abs(q)) & (q.real > 0.0)].real
    assert res.q_flutter == pytest.approx(real.min(), rel=1e-10)
    full = aeroelastic(model, modes=None)
    q_f = res.q_flutter
    got = static_crossing(full, 1.001 * q_f, 0.99 * q_f, 1.01 * q_f)
    assert got == pytest.approx(q_f, rel=1e-12)
    # nothing in a bracket without a divergence eigenvalue
    assert static_crossing(full, 0.5 * q_f, 0.4 * q_f, 0.6 * q_f) is None


def test_a_narrow_body_freedom_window_is_found() -> None:
    """OR1 with the tailoring ply at 15 deg (tensor 12x15+edge): the unreduced model has a
    body-freedom onset at 67.53 lbf/in^2 that restabilises 0.8 % later, below the
    bending-torsion onset at 142.68. The search must report it (on 24 modes it did not:
    why ``FLUTTER_MODES`` is 32), with every q the unreduced model's: all eigenvalues of the
    unreduced state matrix change sign 1e-6 either side of both, and a 31-point scan finds
    no instability outside the window."""
    job = load_problem(PROBLEMS / "or1.toml", {"layers.5.angle_deg": 15.0, "ritz.terms": 180})
    model = build_structural_model(job.aircraft, job.flight)
    res = analyse_flutter(model)
    got = [(c.kind, c.label) for c in res.crossings]
    assert got[:3] == [
        ("onset", "rigid pitch"),
        ("restabilisation", "rigid pitch"),
        ("onset", "elastic mode 2"),
    ]
    assert res.mechanism == "body-freedom"
    full = aeroelastic(model, modes=None)

    def growth(q: float) -> float:
        return float(scipy.linalg.eigvals(full.state_matrix(q)[0]).real.max())

    q_on, q_off = res.crossings[0].q, res.crossings[1].q
    assert q_off / q_on - 1.0 < 0.01
    assert growth(q_on * (1 - 1e-6)) < 0.0 < growth(q_on * (1 + 1e-6))
    assert growth(q_off * (1 + 1e-6)) < 0.0 < growth(q_off * (1 - 1e-6))
    for q in np.linspace(50.0, 140.0, 31):
        assert (growth(q) > 0.0) == (q_on < q < q_off), q


def test_a_near_miss_of_the_reduction_sends_the_search_to_more_modes(monkeypatch) -> None:
    """The same OR1 at 15 deg searched first on 24 modes, whose rigid-pitch branch peaks
    at -2e-4 1/s where the unreduced model is unstable: ``near_miss_unstable`` sees it,
    the search repeats on 48 modes and reports the unreduced window (as on 32 modes)."""
    job = load_problem(PROBLEMS / "or1.toml", {"layers.5.angle_deg": 15.0, "ritz.terms": 180})
    model = build_structural_model(job.aircraft, job.flight)
    reduced = aeroelastic(model, modes=24)
    q = grid(job.flight.q_max, job.flight.q_points)
    on_24 = flutter_search(reduced, q, omega_scale(job.aircraft), lambda_a_per_q(job.aircraft))
    assert on_24.crossings[0].label == "elastic mode 2"  # the window is missed on 24 modes
    assert analysis.near_miss_unstable(aeroelastic(model, modes=None), on_24)
    monkeypatch.setattr(analysis, "FLUTTER_MODES", 24)
    res = analyse_flutter(model)
    monkeypatch.setattr(analysis, "FLUTTER_MODES", 32)
    ref = analyse_flutter(model)
    assert [(c.kind, c.label) for c in res.crossings] == [(c.kind, c.label) for c in ref.crossings]
    for a, b in zip(res.crossings, ref.crossings, strict=True):
        assert a.q == pytest.approx(b.q, rel=1e-9)
    # no near miss on the 32-mode search of the shipped OR1
    shipped = load_problem(PROBLEMS / "or1.toml", {"ritz.terms": 80})
    plain = build_structural_model(shipped.aircraft, shipped.flight)
    searched = flutter_search(
        aeroelastic(plain), q, omega_scale(shipped.aircraft), lambda_a_per_q(shipped.aircraft)
    )
    assert not analysis.near_miss_unstable(aeroelastic(plain, modes=None), searched)
