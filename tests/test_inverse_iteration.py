"""The nearest-eigenvalue path of the flutter refinement (``flutter.inverse_iteration``)."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from mdo.aeroelastic.analysis import aeroelastic
from mdo.aeroelastic.roots import INVERSE_ITERATION_FROM, inverse_iteration
from mdo.problem import load_problem
from mdo.structure.model import build_structural_model


def _matrix_with(lam: np.ndarray, seed: int) -> np.ndarray:
    """A real non-normal matrix with the eigenvalues ``lam`` (closed under conjugation),
    its rows scaled over six decades like a state matrix."""
    rng = np.random.default_rng(seed)
    n = len(lam)
    blocks, k = np.zeros((n, n)), 0
    while k < n:
        if lam[k].imag == 0.0:
            blocks[k, k] = lam[k].real
            k += 1
        else:
            a, b = lam[k].real, lam[k].imag
            blocks[k : k + 2, k : k + 2] = [[a, b], [-b, a]]
            k += 2
    S = rng.standard_normal((n, n)) + 3.0 * np.eye(n)
    D = np.diag(10.0 ** rng.uniform(-3, 3, n))
    return D @ S @ blocks @ np.linalg.solve(S, np.linalg.inv(D))


def test_nearest_eigenvalue_of_a_known_spectrum() -> None:
    """Guesses near known eigenvalues return them to 1e-10 (the QR algorithm's accuracy)."""
    rng = np.random.default_rng(1)
    pairs = (rng.uniform(-5, 0, 30) + 1j * np.sort(rng.uniform(1, 300, 30))).tolist()
    lam = np.array([v for p in pairs for v in (p, p.conjugate())] + [-1.0, -2.0])
    A = _matrix_with(lam, seed=2)
    for target in lam[::7]:
        got = inverse_iteration(A, target + 0.05 * (1 + 1j))
        assert got is not None
        assert abs(got - target) <= 1e-10 * abs(target)


def test_equidistant_guess_is_left_to_the_qr_algorithm() -> None:
    """Halfway between two eigenvalues the iteration cannot single one out: None."""
    lam = np.array([-1.0 + 10j, -1.0 - 10j, -1.0 + 20j, -1.0 - 20j, -3.0, -4.0])
    A = _matrix_with(lam, seed=3)
    assert inverse_iteration(A, -1.0 + 15j) is None


def test_agrees_with_the_qr_algorithm_on_a_large_state_matrix() -> None:
    """The square off-axis plate at 250 w functions (state order ~ 500, above
    INVERSE_ITERATION_FROM): the QR algorithm's eigenvalue within the accuracy either
    method can claim, 10 kappa eps ||B||_1 (kappa: the eigenvalue's condition number on
    the balanced matrix B; measured differences 1e-10 ... 1e-9 relative, bounds 5e-10
    ... 2e-8)."""
    job = load_problem("problems/checks/square_offaxis.toml", {"ritz.terms": 250})
    ae = aeroelastic(build_structural_model(job.aircraft, job.flight), None, None)
    A, _ = ae.state_matrix(0.5 * ae.aerodynamic_scale)
    assert A.shape[0] >= INVERSE_ITERATION_FROM
    B, _ = scipy.linalg.matrix_balance(A, permute=False)
    lam, left, right = scipy.linalg.eig(B, left=True, right=True)
    eps_norm = np.finfo(float).eps * np.linalg.norm(B, 1)
    for j in np.argsort(np.abs(lam))[:12:3]:
        x, y = right[:, j], left[:, j]
        kappa = np.linalg.norm(x) * np.linalg.norm(y) / abs(np.vdot(y, x))
        got = inverse_iteration(A, lam[j] * (1.0 + 1e-3))
        assert got is not None and abs(got - lam[j]) <= 10.0 * kappa * eps_norm
