"""Properties of the assembled structural model and free vibration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from conftest import PROBLEMS, isotropic, plate

from mdo.problem import load_problem
from mdo.structure.aircraft import Fuselage
from mdo.structure.model import build_structural_model
from mdo.structure.modes import free_vibration


@pytest.fixture(scope="module")
def an1():
    """AN1 at n = 20 (paper basis) and its matrices."""
    model = build_structural_model(load_problem(PROBLEMS / "an1.toml").aircraft)
    return model, model.evaluate()


def test_matrices_symmetric_mass_definite_stiffness_semidefinite(an1) -> None:
    _, mats = an1
    M, K, Kc = mats["M"], mats["K"], mats["Kc"]
    for A in (M, K, Kc):
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-12 * np.abs(A).max())
    d = np.sqrt(np.diag(M))
    assert np.linalg.eigvalsh(M / np.outer(d, d)).min() > 0.0
    # K is positive semi-definite; its null space is the two rigid-body motions
    assert np.all(K[:2] == 0.0) and np.all(K[:, :2] == 0.0)
    assert np.linalg.eigvalsh(K[2:, 2:])[0] > 0.0
    assert np.linalg.eigvalsh(Kc[2:, 2:])[0] > 0.0
    lam = scipy.linalg.eigh(Kc, M, eigvals_only=True)
    assert np.sum(np.abs(lam) < 1e-9 * lam[-1]) == 2
    assert lam[2] > 1e-6 * lam[-1]


def test_condensed_problem_has_the_finite_eigenvalues_of_the_full_one(an1) -> None:
    model, mats = an1
    n = model.aircraft.ritz.terms
    K = mats["K"]
    M_full = np.zeros_like(K)
    M_full[: n + 2, : n + 2] = mats["M"]
    lam_full = scipy.linalg.eigvals(K, M_full)
    finite = np.sort(lam_full[np.isfinite(lam_full)].real)
    assert len(finite) == n + 2  # the 2n rotation coordinates give infinite eigenvalues
    lam_c = scipy.linalg.eigh(mats["Kc"], mats["M"], eigvals_only=True)
    np.testing.assert_allclose(finite[2:12], lam_c[2:12], rtol=1e-7)


def test_frequencies_do_not_depend_on_the_rigid_body_reference_point() -> None:
    base = load_problem(PROBLEMS / "or1.toml").aircraft
    ref = free_vibration(build_structural_model(base)).omega
    for x_r in (0.0, 250.0, -80.0):
        moved = dataclasses.replace(base, reference_point=x_r)
        om = free_vibration(build_structural_model(moved)).omega
        np.testing.assert_allclose(om[2:12], ref[2:12], rtol=1e-8)


def test_clamped_root_equals_very_heavy_fuselage() -> None:
    clamped = load_problem(PROBLEMS / "an1.toml", {"fuselage.boundary": "clamped"}).aircraft
    heavy = dataclasses.replace(clamped, fuselage=Fuselage("free", 1e12, 1e18, 80.0))
    om_c = free_vibration(build_structural_model(clamped)).omega
    om_h = free_vibration(build_structural_model(heavy)).omega
    assert np.all(om_h[:2] == 0.0)
    np.testing.assert_allclose(om_h[2:9], om_c[:7], rtol=1e-6)


@pytest.mark.parametrize("basis", ["qcf", "legendre"])
def test_frequencies_decrease_monotonically_as_nested_terms_are_added(basis: str) -> None:
    prev = None
    for n in range(4, 24, 2):
        ac = load_problem(PROBLEMS / "an1.toml", {"ritz.terms": n, "ritz.basis": basis}).aircraft
        om = free_vibration(build_structural_model(ac)).omega[2:5]
        if prev is not None:
            assert np.all(om <= prev * (1.0 + 1e-9)), (n, om, prev)
        prev = om


def test_quadrature_order_has_converged() -> None:
    """A 24 x 24 Gauss rule against 48 x 48 on every shipped wing (legendre, qcf at n = 20).

    The tensor basis's own rule is checked in tests/test_levels.py.
    """
    for path in sorted(PROBLEMS.glob("*.toml")):
        for basis in ("qcf", "legendre"):
            ov = {"ritz.basis": basis, "ritz.terms": 20, "ritz.quadrature": [24, 24]}
            ac = load_problem(path, ov).aircraft
            fine = dataclasses.replace(ac, ritz=dataclasses.replace(ac.ritz, quadrature=(48, 48)))
            om = free_vibration(build_structural_model(ac)).omega
            om_fine = free_vibration(build_structural_model(fine)).omega
            k = 2 if ac.fuselage.boundary == "free" else 0
            # legendre integrands are polynomial up to the rational taper terms; the
            # ill-conditioned qcf basis amplifies quadrature errors (docs/verification.md)
            tol = {"legendre": 1e-9, "qcf": 3e-4}[basis]
            np.testing.assert_allclose(
                om[k : k + 8], om_fine[k : k + 8], rtol=tol, err_msg=f"{path.name} {basis}"
            )


def test_fibres_along_the_span_stiffen_first_bending() -> None:
    ge = load_problem(PROBLEMS / "pl2.toml").aircraft.layers[0].material
    span = free_vibration(build_structural_model(plate(1.0, 3.0, 0.01, material=ge)))
    chord = free_vibration(
        build_structural_model(plate(1.0, 3.0, 0.01, material=ge, angle_deg=90.0))
    )
    assert span.omega[0] > 1.5 * chord.omega[0]


SQUARE_PLATE = np.array([3.4710, 8.5063, 21.284, 27.199, 30.955])  # omega a^2 sqrt(rho h / D)


def _plate_parameter(n: int, basis: str, c_over_h: float, span: float = 1.0) -> np.ndarray:
    """omega L^2 sqrt(rho h / D) of a clamped isotropic plate of chord 1 and length ``span``."""
    h = 1.0 / c_over_h
    mat = isotropic()
    ac = plate(1.0, span, h, n=n, basis=basis, quadrature=(24, 24))
    D = mat.E1 * h**3 / (12.0 * (1.0 - mat.nu12**2))
    om = free_vibration(build_structural_model(ac)).omega
    return om * span**2 * math.sqrt(mat.density * h / D)


def test_thin_square_cantilever_plate_legendre_within_half_percent() -> None:
    lam = _plate_parameter(40, "legendre", 100.0)
    np.testing.assert_allclose(lam[:5], SQUARE_PLATE, rtol=5e-3)


def test_thin_square_cantilever_plate_qcf_converges_slowly() -> None:
    """QCF: within 2.5 % for the first three modes at n = 30 (locking, docs/verification.md)."""
    lam = _plate_parameter(30, "qcf", 100.0)
    err = lam[:5] / SQUARE_PLATE - 1.0
    assert np.all(err > -1e-3)  # Ritz upper bound up to the small shear flexibility
    assert np.all(err[:3] < 0.025)


def test_long_strip_approaches_euler_bernoulli_beam() -> None:
    """Chord 1, length L, L / h = 500: the excess over the beam decays like c / L.

    The clamped root suppresses the anticlastic curvature over about one chord,
    so a finite strip stays above 3.516 sqrt(1 - nu^2) (docs/verification.md).
    """
    beam = 1.875104068711961**2 * math.sqrt(1.0 - 0.3**2)
    excess = [
        _plate_parameter(30, "legendre", 500.0 / L, span=L)[0] / beam - 1.0
        for L in (10.0, 20.0, 40.0)
    ]
    assert 0.0 < excess[2] < excess[1] < excess[0]
    assert excess[2] < 0.01
    assert excess[1] / excess[2] > 1.5  # roughly halves as the length doubles


def test_si_units_give_the_same_frequencies() -> None:
    """PL1 restated in SI (m, N, kg): identical natural frequencies."""
    inch, lbf = 0.0254, 4.4482216152605
    psi = lbf / inch**2
    mass_unit = lbf / inch  # 1 lbf s^2 / in in kg
    steel = load_problem(PROBLEMS / "pl1.toml").aircraft.layers[0].material
    overrides = {
        "units": "SI",
        "planform.wing_area": 4204.8 * inch**2,
        "layers[1].thickness": {
            "root_le": 0.25 * inch,
            "root_te": 0.25 * inch,
            "tip_le": 0.25 * inch,
        },
        "materials.S": {
            "E1": 3.0e7 * psi,
            "E2": 3.0e7 * psi,
            "nu12": 0.3,
            "G12": 1.15e7 * psi,
            "G13": 1.15e7 * psi,
            "G23": 1.15e7 * psi,
            "mass_density": steel.density * mass_unit / inch**3,
        },
    }
    si = load_problem(PROBLEMS / "pl1.toml", overrides).aircraft
    ips = load_problem(PROBLEMS / "pl1.toml").aircraft
    om_si = free_vibration(build_structural_model(si)).omega
    om_ips = free_vibration(build_structural_model(ips)).omega
    np.testing.assert_allclose(om_si[:10], om_ips[:10], rtol=1e-9)
    assert si.units.name == "SI" and si.units.mass == "kg"


@pytest.mark.parametrize("name", ["an1", "checks/ge_swept_tapered", "checks/steel_strip"])
def test_sum_factorised_assembly_equals_the_dense_one(name: str) -> None:
    """The sum-factorised integrals (numbers on the tensor Gauss rule) against the dense
    Gauss sums B_a^T diag(c) B_b of the same strains (the CasADi path), real and complex
    (complex step), on spaces with edge layers, a swept tapered planform and a strip."""
    from mdo.structure.assembly import elastic_stiffness, factored, mass_matrix
    from mdo.structure.laminate import fibre_angle_from_x, mass_per_area, stiffness_fields
    from mdo.structure.model import layer_thicknesses

    ac = load_problem(PROBLEMS / f"{name}.toml", {"ritz.terms": 60}).aircraft
    model = build_structural_model(ac)
    quad, space = model.quadrature, model.space
    assert factored(space) and space.size > 3 * space.n_w  # edge layers present
    p = model.p0 + 1e-3j * np.linspace(0.0, 1.0, model.layout.size)
    materials = [layer.material for layer in ac.layers]
    thetas = [fibre_angle_from_x(p[i], ac.planform.midchord_sweep) for i in model.layout.angle]
    t = layer_thicknesses(ac, model.layout, p, quad.xi, quad.eta)
    D, A = stiffness_fields(materials, thetas, t, ac.shear_correction)
    m = mass_per_area(materials, t)
    for part in (np.real, lambda z: z):  # real, then complex coefficients
        mp = part(m)
        Dp = {k: part(v) for k, v in D.items()}
        Ap = {k: part(v) for k, v in A.items()}
        fast = elastic_stiffness(space, quad.weight, Dp, Ap, quad.shape)
        dense = elastic_stiffness(space, quad.weight, Dp, Ap)
        assert np.max(np.abs(fast - dense)) < 1e-12 * np.max(np.abs(dense))
        rigid = (10.0, 5.0, 1.0)
        fast_m = mass_matrix(space, quad.weight, quad.x, mp, rigid, 2.0, quad.shape)
        dense_m = mass_matrix(space, quad.weight, quad.x, mp, rigid, 2.0)
        assert np.max(np.abs(fast_m - dense_m)) < 1e-12 * np.max(np.abs(dense_m))
