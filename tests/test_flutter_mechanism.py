"""Flutter mechanism from the branches that coalesce (docs/flutter.md, "Result and mechanism").

Two wings: OR1 swept 30 deg aft with a free fuselage (bending-torsion although the
flutter mode has about 25 % rigid-body participation, which the former participation
rule called body-freedom) and OR1 swept 30 deg forward (body-freedom: the rigid pitch
branch coalesces with the first bending mode). A constructed three-mode system checks
the partner search where the answer is known in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from conftest import PROBLEMS

from mdo.aeroelastic.analysis import aeroelastic, analyse_flutter
from mdo.aeroelastic.flutter import (
    BODY_FREEDOM_PARTICIPATION,
    FlutterResult,
    branch_roots,
    coalescence,
    flutter_search,
    grid,
    is_rigid,
    mechanism,
)
from mdo.aeroelastic.roots import Aeroelastic
from mdo.problem import load_problem
from mdo.structure.model import build_structural_model

TERMS = {"ritz.terms": 24}


def _analyse(path) -> tuple[Aeroelastic, FlutterResult]:
    problem = load_problem(path, TERMS)
    model = build_structural_model(problem.aircraft, problem.flight)
    return aeroelastic(model), analyse_flutter(model)


@pytest.fixture(scope="module")
def aft() -> tuple[Aeroelastic, FlutterResult]:
    """OR1, midchord sweep +30 deg, free fuselage."""
    return _analyse(PROBLEMS / "checks" / "or1_aft30_free.toml")


@pytest.fixture(scope="module")
def forward() -> tuple[Aeroelastic, FlutterResult]:
    """OR1, midchord sweep -30 deg, free fuselage (the paper's body-freedom example)."""
    return _analyse(PROBLEMS / "paper" / "or1_forward.toml")


def _hz(lam: complex) -> float:
    return abs(lam.imag) / (2.0 * math.pi)


def _natural_hz(res: FlutterResult) -> list[float]:
    """Elastic natural frequencies [Hz] (q = 0 roots with Im > 0), ascending."""
    lam0 = res.sweep.lam[0]
    return sorted(_hz(v) for v in lam0 if v.imag > 1e-6 * res.omega_1)


def test_aft_swept_free_wing_is_bending_torsion_despite_rigid_participation(aft) -> None:
    ae, res = aft
    assert res.q_flutter is not None and res.q_flutter > 0.0
    assert res.mechanism == "bending-torsion"
    assert res.critical_mode == "elastic mode 1"
    assert res.partner_mode == "elastic mode 2"
    # the case the former rule got wrong: rigid-body share above its 0.2 threshold
    assert res.rigid_participation > BODY_FREEDOM_PARTICIPATION
    assert mechanism(ae, res.coalescence.lam, res.mode, res.omega_1) == "body-freedom"
    assert res.description.startswith("bending-torsion (mode 1 with mode 2, rigid-body")


def test_aft_swept_crossing_is_an_elastic_coalescence_away_from_the_pitch_branch(aft) -> None:
    ae, res = aft
    co = res.coalescence
    f1, f2 = _natural_hz(res)[:2]
    # flutter between the two elastic natural frequencies, partner at nearly the same one
    assert f1 < res.frequency_hz < f2
    assert co.frequency_gap < 0.05
    assert co.lam_partner.real < -0.1 * abs(co.lam_partner)  # the stable mirror root
    # the rigid pitch (short-period) branch is far below the coalescence
    lam = branch_roots(ae, res.sweep, res.q_flutter, res.omega_1)
    pitch = [_hz(lam[b]) for b, name in enumerate(res.sweep.labels) if is_rigid(name)]
    assert pitch and max(pitch) < 0.6 * res.frequency_hz


def test_forward_swept_free_wing_is_body_freedom(forward) -> None:
    ae, res = forward
    assert res.mechanism == "body-freedom"
    assert res.critical_mode == "rigid pitch"
    assert res.partner_mode == "elastic mode 1"
    assert res.frequency_hz < _natural_hz(res)[0]
    assert res.coalescence.lam_partner.real < 0.0
    assert res.description.startswith("body-freedom (rigid pitch with mode 1, rigid-body")


def test_branch_roots_at_the_onset_are_the_roots_in_sweep_order(aft) -> None:
    ae, res = aft
    lam = branch_roots(ae, res.sweep, res.q_flutter, res.omega_1)
    direct = scipy.linalg.eigvals(ae.state_matrix(res.q_flutter)[0])
    dist = np.abs(lam[:, None] - direct[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(dist)
    assert dist[rows, cols].max() < 1e-8 * np.abs(direct).max()
    co = res.coalescence
    assert abs(lam[co.branch] - res.crossings[0].lam) < 1e-6 * abs(co.lam)
    assert res.sweep.labels[co.branch] == res.critical_mode
    # grid points are returned as tracked
    np.testing.assert_array_equal(
        branch_roots(ae, res.sweep, float(res.sweep.q[3]), res.omega_1), res.sweep.lam[3]
    )


def _three_modes() -> Aeroelastic:
    """Clamped 3-DOF, M = I: modes 1 and 2 coupled by K_A (coalescence), mode 3 uncoupled."""
    KA = np.zeros((3, 3))
    KA[0, 1], KA[1, 0] = 0.4, -0.4
    return Aeroelastic(np.eye(3), np.diag([1.0, 2.0, 9.0]), KA, 0.05 * np.eye(3), 1.0, False)


def test_constructed_coalescence_names_both_branches() -> None:
    ae = _three_modes()
    res = flutter_search(ae, grid(4.0, 21), 1.0, 1.0)
    assert res.q_flutter is not None
    assert {res.critical_mode, res.partner_mode} == {"elastic mode 1", "elastic mode 2"}
    assert res.mechanism == "bending-torsion"
    assert res.rigid_participation == 0.0
    assert res.description == (
        f"bending-torsion ({res.critical_mode.removeprefix('elastic ')} with "
        f"{res.partner_mode.removeprefix('elastic ')})"
    )
    # closed form of the coupled pair: lambda^2 + b lambda + mu = 0, mu eigenvalues of
    # [[1, 0.4 q], [-0.4 q, 2]]; at the onset the partner is the other root of the pair
    q, b = res.q_flutter, 0.05 * res.q_flutter
    mus = np.linalg.eigvals(np.array([[1.0, 0.4 * q], [-0.4 * q, 2.0]]))
    pair = [r for mu in mus for r in np.roots([1.0, b, mu]) if r.imag > 0.0]
    co = res.coalescence
    assert min(abs(co.lam - r) for r in pair) < 1e-8
    assert min(abs(co.lam_partner - r) for r in pair) < 1e-8
    assert abs(co.lam_partner - co.lam) > 1e-6


def test_mechanism_rule_from_branch_labels(aft) -> None:
    ae, res = aft
    lam, a, w = res.coalescence.lam, res.mode, res.omega_1
    assert mechanism(ae, lam, a, w, "elastic mode 1", "elastic mode 2") == "bending-torsion"
    assert mechanism(ae, lam, a, w, "elastic mode 1", "rigid pitch") == "body-freedom"
    assert mechanism(ae, lam, a, w, "rigid pitch", "elastic mode 1") == "body-freedom"
    assert mechanism(ae, lam, a, w, critical="elastic mode 2", partner="") == "bending-torsion"
    assert mechanism(ae, complex(1e-9 * w, 0.0), a, w, "rigid pitch", "") == "divergence"
    assert is_rigid("rigid pitch") and not is_rigid("elastic mode 1 (-)")


def test_static_onset_has_no_partner() -> None:
    problem = load_problem(PROBLEMS / "an1.toml", {**TERMS, "planform.midchord_sweep_deg": -30.0})
    model = build_structural_model(problem.aircraft, problem.flight)
    res = analyse_flutter(model)
    assert res.q_flutter == 0.0 and res.mechanism == "divergence"
    assert res.partner_mode == ""
    onset = res.crossings[0]
    co = coalescence(aeroelastic(model), res.sweep, onset, res.omega_1)
    assert co.critical == "rigid pitch" and co.partner == "" and co.lam_partner is None


def test_stable_result_has_no_labels() -> None:
    ae = _three_modes()
    res = flutter_search(ae, grid(0.5, 6), 1.0, 1.0)
    assert res.q_flutter is None and res.mechanism == "none"
    assert res.partner_mode == "" and res.coalescence is None and res.description == "none"
