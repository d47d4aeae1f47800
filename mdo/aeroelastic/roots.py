"""The aeroelastic matrices of one design and their roots at a dynamic pressure.

Equations of motion over r = [w_R, psi_R, a_w] (after condensing the rotations):
M r'' + (q / U) H_hat r' + (K_c + q K_A_hat) r = 0, with the airspeed U fixed; in state
form (Eqs. 27-31) z' = A(q) z, A affine in q.

Free aircraft: the plunge displacement w_R has no stiffness and no load (the
first columns of K_c and K_A vanish), so it is left out of the state,
z = [psi_R, a_w, r'] (2n + 3 states): this removes one neutral root exactly.
The other neutral root (a steady climb: psi_R = 1, w_R' = -U, which makes the
piston-theory downwash vanish) is an exact eigenvector of the reduced state
matrix for every q; it is identified by its eigenvector and dropped, so
round-off can never turn it into a crossing.

All roots with their left and right vectors and exact q-derivatives
(``solve_roots``, LAPACK dgeev), and one root near a guess (``root_near``,
``eigenvalue_near``: residual inverse iteration on T(lambda), shifted inverse
iteration on the balanced state matrix, or the QR algorithm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, cached_property

import numpy as np
import scipy.linalg

from mdo.aeroelastic.quadratic import Quadratic
from mdo.structure.modes import AnalysisError


@dataclass(frozen=True)
class DerivativeVectors:
    """The vectors of the derivative of one root lambda of T(lambda) = lambda^2 M +
    lambda (q/U) H + K_c + q K_A:

        d lambda = -conj(b)^T (dM m + dK_c k + q dK_A k + (q/U) dH h) / den,
        d lambda / dq = -conj(b)^T (K_A k + H h / U) / den.

    With null vectors T a = 0, b^H T = 0: m = lambda^2 a, k = a, h = lambda a and
    den = b^H T'(lambda) a. ``Aeroelastic.derivative_vectors`` gives them from the
    state space without dividing by lambda.

    Attributes
    ----------
    left : np.ndarray
        b.
    mass, stiffness, damping : np.ndarray
        m, k and h, over the coordinates of M.
    den : complex
        The denominator.
    """

    left: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    den: complex


@dataclass(frozen=True)
class Aeroelastic:
    """Numeric matrices of one design, all conformal with M.

    Attributes
    ----------
    M, Kc : np.ndarray
        Mass and condensed stiffness.
    KA, H : np.ndarray
        K_A / q and H / q.
    U : float
        Airspeed [length/s].
    free : bool
        Plunge and pitch are degrees of freedom.
    basis : np.ndarray or None
        T when the matrices are a modal reduction T^T X T of the model's
        (``modal_reduction``): r = T r_reduced; None when they are the model's own.
    """

    M: np.ndarray
    Kc: np.ndarray
    KA: np.ndarray
    H: np.ndarray
    U: float
    free: bool
    basis: np.ndarray | None = None

    @cached_property
    def _state(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_0, F_1): state matrix F(q) = F_0 + q F_1 over z = [r without w_R, r']."""
        m = self.M.shape[0]
        Minv = np.linalg.inv(self.M)
        k = 1 if self.free else 0  # w_R has no stiffness and no load: not a state
        nd = m - k
        F0 = np.zeros((nd + m, nd + m))
        F1 = np.zeros_like(F0)
        F0[:nd, nd + k :] = np.eye(nd)
        F0[nd:, :nd] = -(Minv @ self.Kc)[:, k:]
        F1[nd:, :nd] = -(Minv @ self.KA)[:, k:]
        F1[nd:, nd:] = -(Minv @ self.H) / self.U
        return F0, F1

    @cached_property
    def _plane(self) -> tuple[int, float, float]:
        """(k, c, s) of the unit steady-climb state z_c = c e_0 + s e_k (free aircraft).

        F(q) z_c = 0 for every q with z_c: psi_R = 1, w_R' = -U (the downwash
        psi_R + w_R'/U vanishes). The rotation Q of the (0, k) plane with Q e_0 = z_c
        and Q e_k = -s e_0 + c e_k (``_deflation``) makes the first column of Q^T F Q
        zero, so its trailing block carries exactly the other eigenvalues. c and s are
        formed directly (a reflector I - 2 v v^T / v^T v through z_c - e_1 would take
        c ~ 1 / U as a difference of numbers near 1 and shift the eigenvalues by 5e-12).
        """
        r = math.hypot(1.0, self.U)
        return self.M.shape[0] - 1, 1.0 / r, -self.U / r

    @cached_property
    def _deflation(self) -> np.ndarray:
        """The rotation Q of ``_plane`` as a matrix (its first column z_c)."""
        k, c, s = self._plane
        Q = np.eye(self._state[0].shape[0])
        Q[[0, k, 0, k], [0, 0, k, k]] = c, s, -s, c
        return Q

    def _rotated(self, F: np.ndarray) -> np.ndarray:
        """Q^T F Q for the rotation Q of ``_plane``: two rows, then two columns, of a copy of
        F (O(n^2) copying, no matrix products)."""
        k, c, s = self._plane
        B = F.copy()
        B[0], B[k] = c * F[0] + s * F[k], c * F[k] - s * F[0]
        B[:, 0], B[:, k] = c * B[:, 0] + s * B[:, k], c * B[:, k] - s * B[:, 0]
        return B

    @cached_property
    def _affine(self) -> tuple[np.ndarray, np.ndarray]:
        F0, F1 = self._state
        if not self.free:
            return F0, F1
        return self._rotated(F0)[1:, 1:], self._rotated(F1)[1:, 1:]

    @property
    def size(self) -> int:
        """Number of roots (the climb root removed)."""
        return self._affine[0].shape[0]

    @cached_property
    def aerodynamic_scale(self) -> float:
        """q at which the aerodynamic part of the state matrix matches the structural
        part, ||A_0||_1 / ||A_1||_1 [force/length^2]."""
        A0, A1 = self._affine
        return float(np.linalg.norm(A0, 1) / max(np.linalg.norm(A1, 1), np.finfo(float).tiny))

    def rigid_roots(self, q: float) -> np.ndarray:
        """The two roots of the rigid aircraft at dynamic pressure q [1/s] (free aircraft).

        Plunge and pitch alone, the elastic coordinates held at zero:
        lambda^2 M_rr + lambda (q/U) H_rr + q K_A,rr over [w_R, psi_R] (the leading
        2 x 2 blocks), in state form over [psi_R, w_R', psi_R'] (w_R has no stiffness
        and no load). Of its three roots the one nearest zero (the steady climb, zero
        for piston theory) is dropped; the other two (the short period, or a real pair
        when statically unstable) leave zero like sqrt(q) and are the aircraft's rigid
        roots to leading order in q. Larger imaginary part first, then larger real part.
        """
        Minv = np.linalg.inv(self.M[:2, :2])
        F = np.zeros((3, 3))
        F[0, 2] = 1.0
        F[1:, 0] = -q * (Minv @ self.KA[:2, 1])
        F[1:, 1:] = -(q / self.U) * (Minv @ self.H[:2, :2])
        lam = np.linalg.eigvals(F)
        lam = np.delete(lam, np.argmin(np.abs(lam)))
        return lam[np.lexsort((-lam.real, -lam.imag))]

    @cached_property
    def _scales(self) -> list[tuple[float, np.ndarray]]:
        """(q, d) of the balancings ``balanced`` has made (filled as it goes)."""
        return []

    def balanced(self, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, dA/dq, B, d): the state matrix at q and B = D^-1 A D, D = diag(d).

        d is the diagonal balancing (``_balance``, LAPACK dgebal) of A at this q or at
        an earlier one within BALANCE_REUSE of it: any diagonal similarity keeps the
        eigenvalues, and near the q it was made for it keeps the entries of like size,
        so the shifted inverse iterations of a crossing's refinement (a dozen calls
        within a few per cent of one q) balance once instead of every time (dgebal is
        O(n^2) a sweep: 21 ms at order 1152, the 576-function plates).
        """
        A, dA = self.state_matrix(q)
        for q0, d in self._scales:
            if abs(q - q0) <= BALANCE_REUSE * max(abs(q0), abs(q)):
                return A, dA, (A / d[:, None]) * d[None, :], d
        B, d = _balance(A)
        self._scales.append((q, d))
        return A, dA, B, d

    def quadratic(self, q: float) -> Quadratic:
        """T(lambda) = lambda^2 M + lambda (q/U) H + K_c + q K_A at dynamic pressure q."""
        return Quadratic(self.M, (q / self.U) * self.H, self.Kc + q * self.KA)

    def state_matrix(self, q: float) -> tuple[np.ndarray, np.ndarray]:
        """Deflated state matrix A(q) and dA/dq (A is affine in q)."""
        A0, A1 = self._affine
        return A0 + q * A1, A1

    def displacement(self, y: np.ndarray, lam: complex, q: float) -> np.ndarray:
        """Displacement amplitudes of a root over the coordinates of the matrices.

        These are [w_R, psi_R, a_w] (or a_w), or their modal reduction
        (``expand`` maps them back).

        Parameters
        ----------
        y : np.ndarray
            Right eigenvector of the deflated state matrix.
        lam : complex
            Its eigenvalue.
        q : float
            Dynamic pressure.
        """
        m = self.M.shape[0]
        if self.free:
            Q = self._deflation
            b = self._climb_row(q)
            alpha = (b @ y) / lam if abs(lam) > 0 else 0.0
            z = Q @ np.concatenate([[alpha], y])
            nd = m - 1
        else:
            z, nd = y, m
        rates = z[nd:]
        if abs(lam) > 1e-12 * np.linalg.norm(self._state[0], 1):
            r = rates / lam
        else:
            r = np.concatenate([[0.0], z[:nd]]) if self.free else z[:nd]
        return r

    def _climb_row(self, q: float) -> np.ndarray:
        """c = (Q^T F(q) Q)[0, 1:]: how the deflated states drive the climb coordinate
        (an eigenvector's climb component is c y / lambda)."""
        F0, F1 = self._state
        Q = self._deflation
        return (Q[:, 0] @ (F0 + q * F1)) @ Q[:, 1:]

    def derivative_vectors(
        self, y: np.ndarray, u: np.ndarray, lam: complex, q: float
    ) -> DerivativeVectors:
        """The vectors of d lambda of a root from right and left eigenvectors y, u of
        ``state_matrix(q)`` (``DerivativeVectors``: d lambda = -conj(b)^T (dM m + dK_c k +
        q dK_A k + (q/U) dH h) / den).

        With the state z = [x, v] (x the displacements without w_R, v the rates) and
        the left vector w, d lambda = w^H dF z / w^H z, whose rate rows give
        b = M^-1 w_v, k = [0, x], h = v and m = lambda v_e, v_e the rates of the
        eigenvector itself, and den = w^H z. A free aircraft's z and w are
        Q [0; y] and Q [0; u] (the climb state Q e_1 left out: dF and d F/dq
        annihilate it and w is orthogonal to it); the eigenvector's own rates add
        (c y / lambda) times the climb state's, so m = lambda v + (c y) (Q e_1)_v,
        c = (Q^T F Q)[0, 1:]. Nothing is divided by lambda: for a free
        aircraft's root near zero (a static divergence beside the climb root) these
        are well conditioned where the null vectors of T are not.
        """
        m = self.M.shape[0]
        if self.free:
            Q = self._deflation
            c = self._climb_row(q)
            z = Q[:, 1:] @ y
            w = Q[:, 1:] @ u
            nd = m - 1
            mass = lam * z[nd:] + (c @ y) * Q[nd:, 0]
            stiffness = np.concatenate([[0.0], z[:nd]])
        else:
            z, w, nd = y, u, m
            mass, stiffness = lam * z[nd:], z[:nd]
        left = np.linalg.solve(self.M, w[nd:])
        return DerivativeVectors(left, mass, stiffness, z[nd:], complex(np.vdot(w, z)))

    def expand(self, r: np.ndarray) -> np.ndarray:
        """Model coordinates [w_R, psi_R, a_w] (or a_w) of reduced ones (identity if unreduced)."""
        return r if self.basis is None else self.basis @ r


@dataclass(frozen=True)
class Roots:
    """Eigen-solution at one dynamic pressure (neutral climb root removed).

    Attributes
    ----------
    q : float
        Dynamic pressure.
    lam : np.ndarray
        Eigenvalues lambda = sigma + i omega [1/s].
    right, left : np.ndarray
        Right and left eigenvectors (columns) of the deflated state matrix,
        u^H A = lambda u^H.
    dlam_dq : np.ndarray
        Exact derivative of each eigenvalue with respect to q.
    """

    q: float
    lam: np.ndarray
    right: np.ndarray
    left: np.ndarray
    dlam_dq: np.ndarray

    def take(self, perm: np.ndarray) -> Roots:
        """The same roots in the order ``perm``."""
        return Roots(
            self.q, self.lam[perm], self.right[:, perm], self.left[:, perm], self.dlam_dq[perm]
        )


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of a and b."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / den


def check_state(A: np.ndarray, q: float) -> None:
    """Raise AnalysisError when the state matrix at q is not finite."""
    if not np.all(np.isfinite(A)):
        raise AnalysisError(f"state matrix not finite at q = {q:g}")


def _complex_vectors(lam: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Complex eigenvectors from LAPACK ?geev's real columns (a conjugate pair is stored
    as its real and imaginary parts, the root with Im > 0 first)."""
    out = v.astype(complex)
    first = lam.imag > 0.0
    first[:-1] |= lam.imag[1:] < 0.0  # as scipy.linalg.eig (LAPACK ticket #709)
    j = np.flatnonzero(first)
    out.imag[:, j] = v[:, j + 1]
    out[:, j + 1] = out[:, j].conj()
    return out


#: Workspace of LAPACK dgeev (left and right vectors) by matrix order.
_GEEV_LWORK: dict[int, int] = {}


def _eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues, left and right eigenvectors of a real matrix.

    The same LAPACK call (dgeev) with the same workspace as
    ``scipy.linalg.eig(A, left=True, right=True)``, so the same numbers, without its
    per-call workspace query and argument checks.
    """
    n = A.shape[0]
    if n not in _GEEV_LWORK:
        work, info = scipy.linalg.lapack.dgeev_lwork(n, compute_vl=1, compute_vr=1)
        _GEEV_LWORK[n] = int(work) if info == 0 else 4 * max(n, 1)
    wr, wi, vl, vr, info = scipy.linalg.lapack.dgeev(
        A, compute_vl=1, compute_vr=1, lwork=_GEEV_LWORK[n]
    )
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeev did not converge (info = {info})")
    lam = wr + 1j * wi
    if not np.any(wi):
        return lam, vl, vr
    return lam, _complex_vectors(lam, vl), _complex_vectors(lam, vr)


def solve_roots(ae: Aeroelastic, q: float) -> Roots:
    """All roots at dynamic pressure q with left/right vectors and d(lambda)/dq."""
    A, dA = ae.state_matrix(q)
    check_state(A, q)
    try:
        lam, vl, vr = _eig(A)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise AnalysisError(f"eigen-solver failed at q = {q:g}: {exc}") from exc
    norm = np.einsum("ij,ij->j", vl.conj(), vr)
    dlam = np.einsum("ij,ij->j", vl.conj(), dA @ vr) / norm
    return Roots(q, lam, vr, vl, dlam)


#: State-matrix order from which ``eigenvalue_near`` first tries shifted inverse
#: iteration: measured (one BLAS thread, guesses 0.1 % off) 4.4x faster than all
#: eigenvalues at order 128 and 6x at 162 and 200 (square off-axis plate, AN1
#: unreduced), 3x at 800; at the order 62-72 of a 32-mode reduction 2x with a close
#: guess but slower with a poor one, so the QR algorithm is kept there.
INVERSE_ITERATION_FROM = 100

#: State-matrix order from which ``eigenvalue_near`` and ``root_near`` first refine an
#: oscillatory guess on T(lambda) (``quadratic.Quadratic.refine``, order m = about half):
#: at the order 96 of the strip's unreduced check a refinement takes about 0.1 ms against
#: 1.6 ms for all eigenvalues; below it (the 32-mode reductions, order 64-67) the
#: reduced searches keep the QR algorithm.
T_REFINE_FROM = 72

#: Inverse iterations before ``eigenvalue_near`` falls back to all eigenvalues.
INVERSE_ITERATIONS = 30

#: Relative distance in q within which ``Aeroelastic.balanced`` reuses a balancing.
BALANCE_REUSE = 0.25


def _balance(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B, d): B = D^-1 A D, D = diag(d), the diagonal balancing of LAPACK dgebal.

    The numbers of ``scipy.linalg.matrix_balance(A, permute=False, separate=True)``
    (the same call, scaling only), without its checks and its n x n similarity matrix.
    """
    B, _, _, scale, info = scipy.linalg.lapack.dgebal(A, scale=1, permute=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgebal failed (info = {info})")
    return B, scale


def _shifted_lu(B: np.ndarray, guess: complex) -> tuple[np.ndarray, np.ndarray] | None:
    """LU factors of B - guess I, or None when it is singular to working precision.

    A real guess (a static root) is factored in real arithmetic (the pivots and, to
    rounding, the factors of the complex factorisation with zero imaginary parts, at
    about 40 % of its cost); the solves with complex vectors use them as complex ones.
    """
    shift = complex(guess)
    shifted = B - (shift.real if shift.imag == 0.0 else shift) * np.eye(B.shape[0])
    try:
        lu = scipy.linalg.lu_factor(shifted, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(lu[0])) or np.min(np.abs(np.diag(lu[0]))) == 0.0:
        return None
    return lu


@cache
def seeded_start(n: int) -> np.ndarray:
    """The fixed start vector of inverse iteration (unit norm, seeded; read-only, made
    once per order)."""
    x = np.random.default_rng(0).standard_normal(n).astype(complex)
    x /= np.linalg.norm(x)
    x.flags.writeable = False
    return x


def _inverse_steps(
    lu: tuple[np.ndarray, np.ndarray], x: np.ndarray, tol: float, trans: int = 0
) -> tuple[complex, np.ndarray] | None:
    """Inverse iteration z <- (B - sigma I)^-1 z from x with the factors ``lu`` of B - sigma I.

    Returns (mu, z), z of unit norm and mu = z^H (B - sigma I) z = lambda - sigma, once the
    residual ||(B - sigma I) z - mu z|| is below ``tol`` (after at least two steps), or
    None after INVERSE_ITERATIONS steps. ``trans = 2`` iterates with (B - sigma I)^H: z is
    then the left eigenvector and mu the conjugate of lambda - sigma.
    """
    for step in range(INVERSE_ITERATIONS):
        y = scipy.linalg.lu_solve(lu, x, trans=trans, check_finite=False)
        size = np.linalg.norm(y)
        if not np.isfinite(size) or size == 0.0:
            return None
        z = y / size
        mu = np.vdot(z, x) / size
        residual = np.linalg.norm(x / size - mu * z)
        x = z
        if step >= 1 and residual <= tol:
            return complex(mu), z
    return None


def _residual_tolerance(B: np.ndarray) -> float:
    """8 eps ||B||_1: the backward error at which inverse iteration stops (as the QR
    algorithm's)."""
    return 8.0 * np.finfo(float).eps * float(np.linalg.norm(B, 1))


def inverse_iteration(A: np.ndarray, guess: complex) -> complex | None:
    """The eigenvalue of A nearest ``guess`` by shifted inverse iteration, or None.

    On the balanced matrix (``_balance``, LAPACK dgebal: a diagonal similarity,
    the same eigenvalues with entries of like size) z <- (A - sigma I)^-1 z,
    sigma = ``guess``, converges to the eigenvector of the eigenvalue nearest sigma
    at the rate |lambda_1 - sigma| / |lambda_2 - sigma| (fixed seeded start). It
    stops once the residual ||A z - lambda z|| of the Rayleigh estimate is below
    8 eps ||A||_1, a backward error like the QR algorithm's; None when that takes
    more than INVERSE_ITERATIONS steps (two nearly equidistant eigenvalues) or the
    shifted matrix is singular to working precision.
    """
    return _balanced_inverse_iteration(_balance(A)[0], guess)


def _balanced_inverse_iteration(B: np.ndarray, guess: complex) -> complex | None:
    """``inverse_iteration`` on an already balanced matrix B."""
    lu = _shifted_lu(B, guess)
    if lu is None:
        return None
    got = _inverse_steps(lu, seeded_start(B.shape[0]), _residual_tolerance(B))
    return None if got is None else complex(guess + got[0])


def root_near(
    ae: Aeroelastic,
    q: float,
    guess: complex,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[complex, complex, tuple[np.ndarray, np.ndarray] | None]:
    """The root at q nearest ``guess`` and its exact derivative d lambda / dq [1/s per unit q].

    Shifted inverse iteration (``_inverse_steps``) on the balanced state matrix
    B = D^-1 A D gives the right and left eigenvectors v, u of the root nearest
    ``guess``, and d lambda / dq = u^H D^-1 A_1 D v / (u^H v). The iteration starts
    from ``start`` (the vectors a previous call returned, at a nearby q: one or two
    steps then suffice) or the fixed seeded vector. When it does not converge, all
    roots (``solve_roots``) give the nearest one. State matrices of order >=
    T_REFINE_FROM first refine an oscillatory guess on T(lambda) itself
    (``_root_on_t``), as ``eigenvalue_near`` does.

    Returns
    -------
    lam, dlam_dq : complex
        The root and its derivative.
    vectors : tuple of np.ndarray or None
        (v, u) to start the next call from; None after the fallback.
    """
    if ae.size >= T_REFINE_FROM and _oscillatory(guess):
        on_t = _root_on_t(ae, q, guess, start)
        if on_t is not None:
            return on_t
    A, dA, B, scale = ae.balanced(q)
    check_state(A, q)
    if start is not None and start[0].size != B.shape[0]:
        start = None  # vectors of T(lambda) (``_root_on_t``), not of the state matrix
    lu = _shifted_lu(B, guess)
    if lu is not None:
        tol = _residual_tolerance(B)
        x0, y0 = start if start is not None else (seeded_start(B.shape[0]),) * 2
        right = _inverse_steps(lu, x0, tol)
        left = None if right is None else _inverse_steps(lu, y0, tol, trans=2)
        if right is not None and left is not None:
            (mu, v), (_, u) = right, left
            dlam = ((u.conj() / scale) @ dA @ (scale * v)) / np.vdot(u, v)
            return complex(guess + mu), complex(dlam), (v, u)
    roots = solve_roots(ae, q)
    j = int(np.argmin(np.abs(roots.lam - guess)))
    return complex(roots.lam[j]), complex(roots.dlam_dq[j]), None


def _root_on_t(
    ae: Aeroelastic, q: float, guess: complex, start: tuple[np.ndarray, np.ndarray] | None
) -> tuple[complex, complex, tuple[np.ndarray, np.ndarray]] | None:
    """``root_near`` on T(lambda) itself (``Quadratic.refine``: one factorisation of order
    m instead of the state matrix's 2m), or None when the root is not within NEAR_GUESS.

    With the right and left null vectors a, b of T(lambda) = lambda^2 M +
    lambda (q/U) H + K_c + q K_A,
    d lambda / dq = -b^H (lambda H / U + K_A) a / b^H (2 lambda M + (q/U) H) a.
    ``start`` (vectors of an earlier call, of order m) starts the iteration.
    """
    m = ae.M.shape[0]
    a0 = start[0] if start is not None and start[0].size == m else seeded_start(m)
    got = ae.quadratic(q).refine(guess, a0)
    if got is None or abs(got.lam - guess) > NEAR_GUESS * abs(guess):
        return None
    lam, a, b = got.lam, got.right, got.left
    Ha = ae.H @ a
    dlam = -np.vdot(b, (lam / ae.U) * Ha + ae.KA @ a) / np.vdot(
        b, 2.0 * lam * (ae.M @ a) + (q / ae.U) * Ha
    )
    return complex(lam), complex(dlam), (a, b)


#: A guess counts as oscillatory (``eigenvalue_near`` may refine it on T(lambda)) when its
#: imaginary part is at least this fraction of its modulus; the root found there counts
#: when it lies within NEAR_GUESS of the guess (relative), else the state matrix decides.
OSCILLATORY = 1e-2
NEAR_GUESS = 1e-2


def _oscillatory(guess: complex) -> bool:
    """Whether a guess is oscillatory (Im at least OSCILLATORY of |guess|, not zero)."""
    g = complex(guess)
    return g != 0.0 and abs(g.imag) >= OSCILLATORY * abs(g)


def refined_near(T: Quadratic, guess: complex, start: np.ndarray) -> complex | None:
    """The root of T refined from ``guess`` (``Quadratic.refine``, no left vector) when it
    lies within NEAR_GUESS of the guess, else None (the caller solves otherwise)."""
    got = T.refine(guess, start, left=False)
    if got is None or abs(got.lam - guess) > NEAR_GUESS * abs(guess):
        return None
    return got.lam


def eigenvalue_near(ae: Aeroelastic, q: float, guess: complex) -> complex:
    """The root at q closest to ``guess`` (eigenvalues only: the cheap refinement path).

    State matrices of order >= T_REFINE_FROM first refine an oscillatory guess on
    T(lambda) itself (``quadratic.Quadratic.refine``: one factorisation of order m
    instead of the state matrix's 2m; the climb root at zero and a static root near it
    are left to the state matrix); from INVERSE_ITERATION_FROM they then try
    ``inverse_iteration``; otherwise, and when neither converges, all eigenvalues.
    """
    A, _ = ae.state_matrix(q)
    check_state(A, q)
    if A.shape[0] >= T_REFINE_FROM and _oscillatory(guess):
        got = refined_near(ae.quadratic(q), guess, seeded_start(ae.M.shape[0]))
        if got is not None:
            return got
    if A.shape[0] >= INVERSE_ITERATION_FROM:
        lam_near = _balanced_inverse_iteration(ae.balanced(q)[2], guess)
        if lam_near is not None:
            return lam_near
    try:
        lam = scipy.linalg.eigvals(A, check_finite=False)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise AnalysisError(f"eigen-solver failed at q = {q:g}: {exc}") from exc
    return complex(lam[np.argmin(np.abs(lam - guess))])
