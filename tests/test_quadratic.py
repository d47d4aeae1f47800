"""Roots of T(lambda) from a close guess, and the damping constraint's reduced choice of roots.

``Quadratic.refine`` (residual inverse iteration) against all roots of a companion
linearisation; ``least_damped`` with the candidates of the modal reduction refined on the
full matrices against ``least_damped`` from all eigenvalues of the full state matrix, on
the shipped optimization problems at their default (auto) levels, where the reduction
applies; and the adjoint Jacobian from the refined roots' own vectors against the
complex step.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from conftest import AN1_LEVEL, PROBLEMS

import mdo.aeroelastic.roots as roots
import mdo.optimization.sensitivities as sens
from mdo.aeroelastic.analysis import FLUTTER_MODES, aeroelastic, analyse_flutter
from mdo.aeroelastic.quadratic import Quadratic
from mdo.aeroelastic.roots import INVERSE_ITERATION_FROM, OSCILLATORY, eigenvalue_near
from mdo.optimization.optimize import damping_spec
from mdo.optimization.sensitivities import DesignDamping, least_damped
from mdo.problem import load_problem
from mdo.run import prepare
from mdo.structure.model import build_structural_model


def _random_quadratic(m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((m, m))
    M = A @ A.T + m * np.eye(m)
    C = 0.3 * rng.standard_normal((m, m))
    B = rng.standard_normal((m, m))
    K = B @ B.T + 0.5 * rng.standard_normal((m, m))  # not symmetric (the aerodynamic part)
    return M, C, K


def _all_roots(M, C, K) -> tuple[np.ndarray, np.ndarray]:
    """Roots and right null vectors of lambda^2 M + lambda C + K (companion form)."""
    m = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ K, -Minv @ C]])
    lam, vec = scipy.linalg.eig(A)
    return lam, vec[:m]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_refine_converges_to_the_root_with_its_null_vectors(seed: int) -> None:
    """From a guess 1e-4 off and a start vector 10 % off, every tenth root: the root to
    1e-12 and residuals ||T a||, ||b^H T|| below 1e-10 ||T|| (measured: 1e-15 and 4e-12;
    the left vector's accuracy is the rounding of T(lambda)^H b amplified by T(sigma)^-H)."""
    M, C, K = _random_quadratic(30, seed)
    T = Quadratic(M, C, K)
    lam, vec = _all_roots(M, C, K)
    rng = np.random.default_rng(seed + 10)
    for j in range(0, lam.size, 10):
        guess = lam[j] * (1.0 + 1e-4 * (1.0 + 1.0j))
        start = vec[:, j] + 0.1 * np.linalg.norm(vec[:, j]) * rng.standard_normal(30)
        got = T.refine(guess, start)
        assert got is not None
        assert abs(got.lam - lam[j]) <= 1e-12 * abs(lam[j])
        Tl = got.lam**2 * M + got.lam * C + K
        scale = np.linalg.norm(Tl, 2)
        assert np.linalg.norm(Tl @ got.right) <= 1e-10 * scale
        assert np.linalg.norm(got.left.conj() @ Tl) <= 1e-10 * scale
        assert np.linalg.norm(got.right) == pytest.approx(1.0)
        assert np.linalg.norm(got.left) == pytest.approx(1.0)


def test_refine_gives_up_where_the_guess_is_an_exact_root() -> None:
    """T(i) = diag(0, 3) is singular: no factorisation, None (the caller solves for all)."""
    T = Quadratic(np.eye(2), np.zeros((2, 2)), np.diag([1.0, 4.0]))
    assert T.refine(1j, np.ones(2)) is None
    assert T.refine(1.01j, np.ones(2)).lam == pytest.approx(1j, rel=1e-14)


#: Shipped optimization problems whose default level has more wing functions than the
#: flutter reduction: free (OR1, AN1) and clamped (IS1), a hump (OR1 swept forward).
REDUCED = ["or1_min_weight", "an1_tailoring", "is1_clamped_divergence", "or1_hump"]


def _setting(name: str):
    job = prepare(PROBLEMS / f"{name}.toml")
    assert job.model.space.n_w > FLUTTER_MODES
    base = analyse_flutter(job.model, job.space.p(job.space.x0))
    return job, damping_spec(job.model, job.spec, base.omega_1), base.q_flutter


@pytest.mark.parametrize("name", REDUCED)
def test_reduced_choice_equals_all_eigenvalues(name: str, monkeypatch) -> None:
    """A design moved 10 % from the start, beta at 0.95 and 3 q_F: the same roots (1e-9) and
    damping values (1e-10 of omega_ref) as all eigenvalues of the full state matrix, and
    at least 9 levels in 10 from the refinement (measured with the start too and 0.5 q_F:
    all 60 of OR1 and IS1, 59 of 60 of AN1, 17 of 18 of OR1 swept forward, whose exception
    at 3 q_F has two wing roots 0.2 % apart, where the iteration is too slow and the level
    takes all eigenvalues)."""
    job, spec, q_f = _setting(name)
    full_levels = []
    real_full = sens._full_level
    monkeypatch.setattr(sens, "_full_level", lambda *a: full_levels.append(a[2]) or real_full(*a))
    rng = np.random.default_rng(3)
    x0 = job.space.x0
    moved = np.clip(x0 * (1.0 + 0.1 * rng.standard_normal(x0.size)), job.space.lower, None)
    levels = fallbacks = 0
    mats = job.model.evaluate(job.space.p(moved))
    M, Kc, KA, H = (mats[k] for k in ("M", "Kc", "KA", "H"))
    for fraction in (0.95, 3.0):
        before = len(full_levels)
        g, roots = least_damped(spec, M, Kc, KA, H, fraction * q_f)
        fallback = set(full_levels[before:])
        fallbacks += len(fallback)
        levels += len(spec.levels)
        assert all(r.vectors is not None for r in roots if r.q not in fallback)
        g_ref, roots_ref = least_damped(spec, M, Kc, KA, H, fraction * q_f, reduce=False)
        del full_levels[before:]
        np.testing.assert_allclose(g, g_ref, rtol=0.0, atol=1e-10)
        lam, lam_ref = (np.array([r.lam for r in rs]) for rs in (roots, roots_ref))
        np.testing.assert_allclose(lam, lam_ref, rtol=1e-9)
    assert fallbacks <= 0.1 * levels


def test_a_failed_refinement_falls_back_to_all_eigenvalues(monkeypatch) -> None:
    """Refinements that fail: every level from all eigenvalues, bit for bit as without
    the reduction."""
    job, spec, q_f = _setting("or1_min_weight")
    mats = job.model.evaluate()
    args = (spec, *(mats[k] for k in ("M", "Kc", "KA", "H")), 0.95 * q_f)
    g_ref, roots_ref = least_damped(*args, reduce=False)
    monkeypatch.setattr(Quadratic, "refine", lambda self, guess, start: None)
    g, roots = least_damped(*args)
    np.testing.assert_array_equal(g, g_ref)
    assert roots == roots_ref and all(r.vectors is None for r in roots)


def test_adjoint_from_the_refined_vectors_equals_the_complex_step() -> None:
    """OR1 (free) at its default level, 0.95 q_F: dg/dx and dg/dbeta of the adjoint, with
    the vectors the refinement returned, against the complex step with every root's null
    vectors recomputed at its root (1e-8 of the largest entry)."""
    fraction = 0.95
    job, spec, q_f = _setting("or1_tailoring")
    space = job.space
    adjoint = DesignDamping(job.model, space, spec)
    reference = DesignDamping(job.model, space, spec, "complex-step")
    x = space.x0 + 0.1 * (space.upper - space.x0) * np.linspace(0, 1, space.size)
    g, Jx, Jb = adjoint.values(x, fraction * q_f, True)
    g_ref, Jx_ref, Jb_ref = reference.values(x, fraction * q_f, True)
    np.testing.assert_array_equal(g, g_ref)
    assert np.abs(Jx - Jx_ref).max() <= 1e-8 * np.abs(Jx_ref).max()
    assert np.abs(Jb - Jb_ref).max() <= 1e-8 * np.abs(Jb_ref).max()


def test_eigenvalue_near_refines_oscillatory_guesses_on_t(monkeypatch) -> None:
    """AN1 unreduced (state order 162), at 0.9 and 1.1 of its flutter q: the root nearest
    a guess 1e-4 off, for the ten lowest oscillatory roots, is the nearest of all the
    eigenvalues (1e-12), and comes from T(lambda) (no state-matrix factorisation)."""
    job = load_problem(PROBLEMS / "an1.toml", AN1_LEVEL)
    model = build_structural_model(job.aircraft, job.flight)
    full = aeroelastic(model, None, None)
    assert full.size >= INVERSE_ITERATION_FROM
    q_f = analyse_flutter(model).q_flutter
    monkeypatch.setattr(roots, "_shifted_lu", lambda *a: pytest.fail("state path"))
    for q in (0.9 * q_f, 1.1 * q_f):
        lam = scipy.linalg.eigvals(full.state_matrix(q)[0])
        upper = lam[lam.imag > OSCILLATORY * np.abs(lam)]
        for root in upper[np.argsort(np.abs(upper))[:10]]:
            got = eigenvalue_near(full, q, root * (1.0 + 1e-4))
            assert got == pytest.approx(root, rel=1e-12)
