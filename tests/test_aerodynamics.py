"""Piston-theory matrices: virtual work (Eqs. 17-18, 24), symmetry and definiteness of H."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PROBLEMS

from mdo.problem import load_problem
from mdo.structure.basis import trial_space
from mdo.structure.model import build_structural_model

CASES = {
    "an1_free": ("an1.toml", {}),
    "an1_clamped": ("an1.toml", {"fuselage.boundary": "clamped"}),
    "is1_free_ref_point": ("is1.toml", {"fuselage.reference_point": 40.0}),
    "an1_no_thickness_term": ("an1.toml", {"flight.thickness_term": False}),
}


def _gauss_trapezoid(pf, order: int):
    """Own Gauss rule: points (xi, eta), physical (x, y) and weights s c(y) w."""
    u, w = np.polynomial.legendre.leggauss(order)
    u, w = 0.5 * (u + 1.0), 0.5 * w
    xi, eta = (a.ravel() for a in np.meshgrid(u, u))
    weight = (w[:, None] * w[None, :]).ravel()
    s = pf.semi_span
    chord = pf.root_chord + (pf.tip_chord - pf.root_chord) * eta
    x = math.tan(pf.le_sweep) * s * eta + xi * chord
    return xi, eta, x, s * eta, weight * s * chord


def _half_thickness(aircraft, xi, eta) -> np.ndarray:
    """t_N = sum_j t_j from the layers' Bernstein control values (own evaluation)."""
    total = np.zeros_like(xi)
    for layer in aircraft.layers:
        ctrl = layer.control
        pe, px = ctrl.shape[0] - 1, ctrl.shape[1] - 1
        for a in range(pe + 1):
            for b in range(px + 1):
                be = math.comb(pe, a) * eta**a * (1 - eta) ** (pe - a)
                bx = math.comb(px, b) * xi**b * (1 - xi) ** (px - b)
                total += ctrl[a, b] * be * bx
    return total


@pytest.mark.parametrize("case", list(CASES))
def test_virtual_work_of_piston_theory(case: str) -> None:
    """-dr^T (K_A r + H r'/U) q equals int f dw_p with f = -C (w_p,x + w_p,t / U)."""
    path, overrides = CASES[case]
    problem = load_problem(PROBLEMS / path, overrides)
    ac, flight = problem.aircraft, problem.flight
    model = build_structural_model(ac, flight)
    mats = model.evaluate()
    pf = ac.planform
    xi, eta, x, _, W = _gauss_trapezoid(pf, 32)
    bv = trial_space(pf, ac.ritz.basis, ac.ritz.size, xi, eta, ac.ritz.edge_layers).w
    # dt_N/dx at fixed y by central differences of the thickness in x
    h = 1e-6 * pf.root_chord
    chord = pf.root_chord + (pf.tip_chord - pf.root_chord) * eta
    dtn_dx = (
        _half_thickness(ac, xi + h / chord, eta) - _half_thickness(ac, xi - h / chord, eta)
    ) / (2 * h)
    q_dyn = 3.7
    C = 4.0 * q_dyn / flight.mach
    if flight.thickness_term:
        C = C * (1.0 + 0.5 * (flight.gamma + 1.0) * flight.mach * dtn_dx)
    free = model.free
    rng = np.random.default_rng(7)
    size = mats["M"].shape[0]
    for _ in range(3):
        r, rdot, dr = (rng.standard_normal(size) for _ in range(3))
        if free:
            arm = x - mats["x_ref"]
            wp = r[0] + arm * r[1] + bv.phi @ r[2:]
            wp_x = r[1] + bv.phi_x @ r[2:]
            wp_t = rdot[0] + arm * rdot[1] + bv.phi @ rdot[2:]
            dwp = dr[0] + arm * dr[1] + bv.phi @ dr[2:]
        else:
            wp = bv.phi @ r
            wp_x, wp_t, dwp = bv.phi_x @ r, bv.phi @ rdot, bv.phi @ dr
        assert wp.shape == x.shape
        direct = np.sum(W * (-C * (wp_x + wp_t / flight.airspeed)) * dwp)
        assembled = -dr @ (q_dyn * mats["KA"] @ r + q_dyn * mats["H"] @ rdot / flight.airspeed)
        assert assembled == pytest.approx(direct, rel=1e-9)


def test_plunge_displacement_carries_no_load_and_H_is_symmetric_semidefinite() -> None:
    problem = load_problem(PROBLEMS / "an1.toml")
    mats = build_structural_model(problem.aircraft, problem.flight).evaluate()
    KA, H = mats["KA"], mats["H"]
    assert np.all(KA[:, 0] == 0.0)  # Eq. (25) as printed has this as its first row
    assert np.abs(KA[0, 1:]).max() > 0.0
    np.testing.assert_allclose(H, H.T, atol=1e-12 * np.abs(H).max())
    d = np.sqrt(np.diag(H))
    assert np.linalg.eigvalsh(H / np.outer(d, d)).min() > -1e-12
    assert np.abs(KA - KA.T).max() > 1e-3 * np.abs(KA).max()  # non-symmetric
