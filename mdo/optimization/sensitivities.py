"""Eigenvalue sensitivities for the optimizer: CasADi Callbacks with exact Jacobians.

CasADi has no derivative-carrying eigen-solver for non-symmetric matrices, so
the damping of the flutter eigenproblem enters the NLP through a Callback:
the damping measures g = Re(lambda) / omega_ref of the K least-damped roots at
each level q_k = s_k beta (omega_ref: the baseline's first elastic frequency,
a constant), sorted in descending order at each level (no mode tracking: the
order statistics are continuous functions of the design). Each root's
derivative comes from the right and left eigenvectors a, b of the quadratic
problem T(lambda) a = 0, T = lambda^2 M + lambda (q/U) H + K_c + q K_A:

    d lambda = -b^H dT a / (b^H T'(lambda) a),   T' = 2 lambda M + (q/U) H.

``DesignDampingCallback`` (what the NLP uses) takes the scaled design vector:
``DesignDamping`` contracts the rank-one weight conj(b) a^T with the pointwise
fields of the model in reverse (``mdo.optimization.adjoint``), so the
Jacobian costs about the same for 16 or 200 design variables
(docs/optimization.md). ``DampingCallback`` takes the matrices themselves,
v = [vec(M), vec(K_c), vec(K_A/q), vec(H/q), beta], and ``MatrixDerivatives``
their complex-step derivatives in the design directions: the independent
reference of the tests. The natural frequencies of the frequency constraints
have the same adjoint (``DesignFrequencies``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg

from mdo.aeroelastic.analysis import FLUTTER_MODES, reduction
from mdo.aeroelastic.quadratic import start_vector
from mdo.aeroelastic.roots import Aeroelastic
from mdo.optimization.adjoint import Sensitivity, Tables, tables
from mdo.optimization.design import DesignSpace
from mdo.structure.model import StructuralModel
from mdo.structure.modes import AnalysisError


@dataclass(frozen=True)
class DampingSpec:
    """What the damping constraint samples.

    Attributes
    ----------
    levels : tuple of float
        Fractions s_k of beta at which the roots are evaluated (0 < s <= 1).
    modes : int
        K, least-damped roots (one of each conjugate pair) kept per level.
    airspeed : float
        U [length/s].
    free : bool
        Free aircraft (plunge and pitch).
    omega_ref : float
        Frequency that makes Re(lambda) dimensionless [rad/s].
    """

    levels: tuple[float, ...]
    modes: int
    airspeed: float
    free: bool
    omega_ref: float


#: Roots per damping constraint among which the least damped are chosen (lowest |lambda|).
CANDIDATES_PER_MODE = 3


def _unpack(v: np.ndarray, m: int) -> tuple[np.ndarray, ...]:
    blocks = [v[i * m * m : (i + 1) * m * m].reshape(m, m, order="F") for i in range(4)]
    return (*blocks, float(v[4 * m * m]))


@dataclass(frozen=True)
class Root:
    """One constrained root lambda of T(lambda) at q = s beta.

    Attributes
    ----------
    lam : complex
        The root [rad/s].
    q : float
        Dynamic pressure of its level [force/length^2].
    s : float
        The level's fraction of beta.
    vectors : RootVectors or None
        The vectors of its derivative when the root came with them (the refinement of
        ``least_damped``); None: ``root_vectors`` computes them.
    """

    lam: complex
    q: float
    s: float
    vectors: RootVectors | None = field(default=None, compare=False, repr=False)


#: Roots refined on the full matrices per level beyond the K kept (``least_damped``): the
#: K kept are the least damped of the refined ones, so that the reduced model's order
#: only has to be right up to a guard of two places.
GUARD = 2

#: A reduced root closer to zero than this fraction of omega_ref, a refined root farther
#: than FAR_FROM_GUESS from its guess, or two refined roots within SAME_ROOT of each other
#: (relative) send their level to all eigenvalues.
NEAR_ZERO = 1e-2
FAR_FROM_GUESS = 1e-2
SAME_ROOT = 1e-8


def least_damped(
    spec: DampingSpec,
    M: np.ndarray,
    Kc: np.ndarray,
    KA: np.ndarray,
    H: np.ndarray,
    beta: float,
    reduce: bool = True,
) -> tuple[np.ndarray, list[Root]]:
    """g (levels x K, flattened level by level) and the root of each entry.

    The K least-damped roots are chosen among the ``CANDIDATES_PER_MODE`` K
    roots of smallest modulus: the high wing modes of a fine trial space all
    carry nearly the same aerodynamic damping, and letting them into the set
    would constrain modes far above any flutter mechanism (with eigenvalue
    derivatives that lose their accuracy at |lambda| ~ 10^3 omega_ref).

    With ``reduce`` (and more wing functions than ``FLUTTER_MODES``) the candidates
    come from the modal reduction the flutter search uses, and the K + GUARD least
    damped of them are refined to roots of the full matrices by residual inverse
    iteration (``mdo.aeroelastic.quadratic``: one factorisation of order m each, against
    all eigenvalues of the state matrix of order 2m), with their derivative vectors.
    The values are those of the full matrices; only the choice of the roots comes
    from the reduction. A level where a refinement fails, lands on another root's
    value or starts next to zero is solved for all eigenvalues of the full state
    matrix, as is every level without ``reduce``.
    """
    ae = Aeroelastic(M, Kc, KA, H, spec.airspeed, spec.free)
    reduced = reduction(ae, FLUTTER_MODES) if reduce else None
    K = spec.modes
    g = np.empty(len(spec.levels) * K)
    roots: list[Root] = []
    for k, s in enumerate(spec.levels):
        q = s * beta
        chosen = None if reduced is None else _refined_level(spec, ae, reduced, q)
        if chosen is None:
            chosen = _full_level(spec, ae, q)
        if len(chosen) < K:
            raise AnalysisError(f"only {len(chosen)} roots for {K} damping constraints")
        meas = np.array([root.real for root, _ in chosen]) / spec.omega_ref
        order = np.argsort(-meas, kind="stable")[:K]
        g[k * K : (k + 1) * K] = meas[order]
        roots += [Root(complex(chosen[j][0]), q, s, chosen[j][1]) for j in order]
    return g, roots


def _candidates(lam: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` roots of smallest modulus, one of each conjugate pair."""
    upper = np.flatnonzero(lam.imag >= -1e-12 * np.abs(lam).max())
    return upper[np.argsort(np.abs(lam[upper]), kind="stable")[:count]]


def _full_level(spec: DampingSpec, ae: Aeroelastic, q: float) -> list[tuple[complex, None]]:
    """The candidate roots at q from all eigenvalues of the full state matrix."""
    A, _ = ae.state_matrix(q)
    if not np.all(np.isfinite(A)):
        raise AnalysisError(f"state matrix not finite at q = {q:g}")
    lam = scipy.linalg.eigvals(A, check_finite=False)
    return [(complex(lam[j]), None) for j in _candidates(lam, CANDIDATES_PER_MODE * spec.modes)]


def _refined_level(
    spec: DampingSpec, ae: Aeroelastic, reduced: Aeroelastic, q: float
) -> list[tuple[complex, RootVectors]] | None:
    """The K + GUARD least-damped candidates of the reduction at q refined on the full
    matrices, or None when the level needs all eigenvalues (``least_damped``)."""
    A, _ = reduced.state_matrix(q)
    if not np.all(np.isfinite(A)):
        return None
    lam, vec = scipy.linalg.eig(A, check_finite=False)
    cand = _candidates(lam, CANDIDATES_PER_MODE * spec.modes)
    picked = cand[np.argsort(-lam[cand].real, kind="stable")[: spec.modes + GUARD]]
    if np.any(np.abs(lam[picked]) <= NEAR_ZERO * spec.omega_ref):
        return None
    T = ae.quadratic(q)
    out: list[tuple[complex, RootVectors]] = []
    for j in picked:
        start = reduced.expand(reduced.displacement(vec[:, j], lam[j], q))
        got = T.refine(lam[j], start)
        if got is None or abs(got.lam - lam[j]) > FAR_FROM_GUESS * abs(lam[j]):
            return None
        vectors = _null_root_vectors(got.right, got.left, got.lam, T.M, T.C, ae.free)
        if vectors is None:
            return None  # the null vector lost the mode (``root_vectors``)
        out.append((got.lam, vectors))
    found = np.array([root for root, _ in out])
    gaps = np.abs(found[:, None] - found[None, :]) + np.diag(np.full(len(found), np.inf))
    if np.any(gaps <= SAME_ROOT * np.abs(found)[:, None]):
        return None  # two guesses on one root
    return out


def damping_values(
    spec: DampingSpec, v: np.ndarray, m: int, jacobian: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """g of ``least_damped`` for the matrices packed in v and optionally dg/dv."""
    M, Kc, KA, H, beta = _unpack(v, m)
    g, roots = least_damped(spec, M, Kc, KA, H, beta)
    if not jacobian:
        return g, None
    U = spec.airspeed
    rows = [root_gradient(M, Kc, KA, H, U, r.q, r.s, r.lam).real for r in roots]
    return g, np.array(rows) / spec.omega_ref


#: Inverse-iteration steps of ``null_vectors`` (each multiplies the error by sigma_min / sigma_2).
INVERSE_STEPS = 2


def null_vectors(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit right and left null vectors (a, b) of a numerically singular T: T a ~ 0, b^H T ~ 0.

    Inverse iteration on one LU factorisation of T (a tenth of the cost of the
    SVD, to the same accuracy: the solves are backward stable, so a and b are
    the exact null vectors of a matrix within rounding of T); the SVD only when
    T is exactly singular in floating point.
    """
    start = start_vector(T.shape[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        lu = scipy.linalg.lu_factor(T, check_finite=False)
        a, b = start, start
        with np.errstate(all="ignore"):
            for _ in range(INVERSE_STEPS):
                a = scipy.linalg.lu_solve(lu, a, check_finite=False)
                b = scipy.linalg.lu_solve(lu, b, trans=2, check_finite=False)
                a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
        return a, b
    left, _, right_h = np.linalg.svd(T)
    return right_h[-1].conj(), left[:, -1]


@dataclass(frozen=True)
class RootVectors:
    """The vectors of the derivative of one root lambda of T(lambda):

        d lambda = -conj(b)^T (c_M dM m + dK_c a + q dK_A a + c_H (q/U) dH h) / den,

    with m = h = a, c_M = lambda^2 and c_H = lambda for the null vectors T a = 0,
    b^H T = 0 (den = b^H T'(lambda) a, T' = 2 lambda M + (q/U) H), or the
    state-space vectors of ``flutter.DerivativeVectors`` (c_M = c_H = 1).

    Attributes
    ----------
    right, left : np.ndarray
        a and b (the stiffness vector of the state-space form).
    den : complex
        The denominator.
    mass, damping : np.ndarray or None
        m and h when they are not a (the state-space form), else None.
    """

    right: np.ndarray
    left: np.ndarray
    den: complex
    mass: np.ndarray | None = None
    damping: np.ndarray | None = None

    def coefficients(self, lam: complex) -> tuple[complex, complex]:
        """(c_M, c_H)."""
        return (lam * lam, lam) if self.mass is None else (1.0, 1.0)

    def vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """(m, h)."""
        if self.mass is None or self.damping is None:
            return self.right, self.right
        return self.mass, self.damping

    def dq(self, KA: np.ndarray, H: np.ndarray, U: float, lam: complex) -> complex:
        """d lambda / dq = -conj(b)^T (K_A a + c_H H h / U) / den."""
        b = self.left.conj()
        if self.mass is None:
            return complex(-(b @ ((lam * H / U + KA) @ self.right)) / self.den)
        return complex(-(b @ (KA @ self.right + (H @ self.damping) / U)) / self.den)


#: ||a_elastic|| / |a_plunge| of a free aircraft's null vector of T below which
#: ``root_vectors`` takes the state-space vectors instead.
PLUNGE_DOMINATED = 1e-3


def _null_root_vectors(
    a: np.ndarray, b: np.ndarray, lam: complex, M: np.ndarray, C: np.ndarray, free: bool
) -> RootVectors | None:
    """The ``RootVectors`` of null vectors a, b of T(lam) (T' = 2 lam M + C), or None when
    a free aircraft's a is plunge-dominated (``PLUNGE_DOMINATED``, ``root_vectors``)."""
    if free and np.linalg.norm(a[1:]) < PLUNGE_DOMINATED * abs(a[0]):
        return None
    return RootVectors(a, b, complex(b.conj() @ ((2.0 * lam * M + C) @ a)))


def root_vectors(
    M: np.ndarray,
    Kc: np.ndarray,
    KA: np.ndarray,
    H: np.ndarray,
    U: float,
    q: float,
    lam: complex,
) -> RootVectors:
    """The derivative vectors of the root lambda of T(lambda) = lambda^2 M +
    lambda (q/U) H + K_c + q K_A.

    The null vectors of T, except for a free aircraft's real root near zero (a
    static divergence, crossing zero beside the exact climb root): there T is
    nearly singular in two directions (the plunge w_R, on which T acts as
    lambda, and the mode), its null vector comes out as the plunge, and the
    elastic part that carries the design sensitivity is lost (measured: a
    damping gradient 4.97 x too small). When the null vector is that
    plunge-dominated (``PLUNGE_DOMINATED``) the vectors are those of the
    deflated state matrix, where the climb root is removed
    (``roots.Aeroelastic.derivative_vectors``: nothing divided by lambda).
    """
    T = lam * lam * M + lam * (q / U) * H + Kc + q * KA
    a, b = null_vectors(T)
    ignorable = not Kc[:, 0].any() and not KA[:, 0].any()  # free aircraft: w_R ignorable
    vectors = _null_root_vectors(a, b, lam, M, (q / U) * H, ignorable)
    if vectors is not None:
        return vectors
    ae = Aeroelastic(M, Kc, KA, H, U, True)
    A, _ = ae.state_matrix(q)
    roots, left, right = scipy.linalg.eig(A, left=True, right=True, check_finite=False)
    j = int(np.argmin(np.abs(roots - lam)))
    d = ae.derivative_vectors(right[:, j], left[:, j], complex(roots[j]), q)
    return RootVectors(d.stiffness, d.left, d.den, d.mass, d.damping)


def root_gradient(
    M: np.ndarray,
    Kc: np.ndarray,
    KA: np.ndarray,
    H: np.ndarray,
    U: float,
    q: float,
    s: float,
    lam: complex,
) -> np.ndarray:
    """d lambda / dv (complex) for one simple root lambda at q = s beta."""
    vec = root_vectors(M, Kc, KA, H, U, q, lam)
    b, den = vec.left.conj(), vec.den
    c_m, c_h = vec.coefficients(lam)
    m, h = vec.vectors()
    outer = np.outer(b, vec.right)  # D_ij = conj(b_i) a_j
    return np.concatenate(
        [
            (-c_m / den * np.outer(b, m)).ravel(order="F"),
            (-1.0 / den * outer).ravel(order="F"),
            (-q / den * outer).ravel(order="F"),
            (-c_h * q / U / den * np.outer(b, h)).ravel(order="F"),
            [vec.dq(KA, H, U, lam) * s],
        ]
    )


def root_design_gradients(
    model: StructuralModel,
    space: DesignSpace,
    x: np.ndarray,
    mats: dict[str, np.ndarray],
    roots: list[Root],
    tab: Tables | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(d Re lambda / dx, d Re lambda / dq) of simple roots, by the adjoint contraction.

    d lambda = -conj(b)^T (lambda^2 dM + dK_c + q dK_A + lambda (q/U) dH) a / den
    (``root_vectors``) in every design direction at once
    (``mdo.optimization.adjoint``), and d lambda / dq = -conj(b)^T (K_A + lambda H / U) a / den.

    Parameters
    ----------
    model, space, x
        The model, the design space and the design.
    mats : dict
        ``model.evaluate(space.p(x))``.
    roots : list of Root
        The roots.
    tab : Tables, optional
        ``adjoint.tables(model)``, if already built.

    Returns
    -------
    np.ndarray, np.ndarray
        (len(roots), len(x)) [rad/s per unit of x] and (len(roots),)
        [rad/s per unit of q].
    """
    M, Kc, KA, H = (mats[k] for k in ("M", "Kc", "KA", "H"))
    U = model.flight.airspeed
    vecs = [r.vectors or root_vectors(M, Kc, KA, H, U, r.q, r.lam) for r in roots]
    q = np.array([r.q for r in roots])
    den = np.array([v.den for v in vecs])
    c_m, c_h = np.array([v.coefficients(r.lam) for v, r in zip(vecs, roots, strict=True)]).T
    left = np.column_stack([v.left.conj() for v in vecs])
    right = np.column_stack([v.right for v in vecs])
    coef = -np.column_stack([c_m, np.ones_like(c_m), q + 0j, c_h * q / U]) / den[:, None]
    sens = Sensitivity(model, tab or tables(model), space.p(x), mats["K"])
    if all(v.mass is None for v in vecs):  # one right vector per root (the usual case)
        w = sens.weights(left, right, coef)
    else:
        mass, damping = (np.column_stack(c) for c in zip(*(v.vectors() for v in vecs), strict=True))
        w = sens.weights(left, right, coef, mass, damping)
    d_x = sens.gradient(w, space)
    d_q = [v.dq(KA, H, U, r.lam) for v, r in zip(vecs, roots, strict=True)]
    return d_x, np.real(d_q)


class VectorCallback(ca.Callback):
    """A CasADi Function v -> g (dense columns) computed in NumPy, with an exact Jacobian.

    Subclasses implement ``compute(v, jacobian) -> (g, dg/dv or None)``. Values
    and Jacobians are cached for the last input, since Ipopt asks for both at
    the same point. A numerical failure makes g NaN (Ipopt then cuts its step
    back) and is kept in ``failures`` for the report.
    """

    def __init__(self, name: str, n_in: int, n_out: int) -> None:
        ca.Callback.__init__(self)
        self.n_in, self.n_out = n_in, n_out
        self._cache: dict[str, object] = {}
        self.evaluations = 0
        self.failures: list[str] = []
        self.construct(name, {})

    def compute(self, v: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """g(v) and, with ``jacobian``, dg/dv."""
        raise NotImplementedError

    def get_n_in(self) -> int:  # noqa: D102 - CasADi interface
        return 1

    def get_n_out(self) -> int:  # noqa: D102
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:  # noqa: D102
        return ca.Sparsity.dense(self.n_in, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:  # noqa: D102
        return ca.Sparsity.dense(self.n_out, 1)

    def values(self, v: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Cached ``compute``."""
        key = v.tobytes()
        hit = self._cache.get("key") == key
        if hit and (not jacobian or self._cache.get("J") is not None):
            return self._cache["g"], self._cache.get("J")
        self.evaluations += 1
        try:
            g, J = self.compute(v, jacobian)
        except (AnalysisError, np.linalg.LinAlgError, ValueError) as exc:
            self.failures.append(str(exc))
            g = np.full(self.n_out, np.nan)
            J = np.full((self.n_out, self.n_in), np.nan) if jacobian else None
        self._cache = {"key": key, "g": g, "J": J}
        return g, J

    def eval(self, arg: list) -> list:  # noqa: D102
        g, _ = self.values(np.asarray(arg[0], dtype=float).ravel(), False)
        return [ca.DM(g)]

    def has_jacobian(self) -> bool:  # noqa: D102
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        """Jacobian Function (inputs: v and the nominal output; output: dg/dv)."""
        self._jac = _VectorJacobian(name, self)
        return self._jac


class _VectorJacobian(ca.Callback):
    def __init__(self, name: str, parent: VectorCallback) -> None:
        ca.Callback.__init__(self)
        self.parent = parent
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        p = self.parent
        return ca.Sparsity.dense(p.n_in, 1) if i == 0 else ca.Sparsity.dense(p.n_out, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.parent.n_out, self.parent.n_in)

    def eval(self, arg: list) -> list:
        _, J = self.parent.values(np.asarray(arg[0], dtype=float).ravel(), True)
        return [ca.DM(J)]


class DampingCallback(VectorCallback):
    """v = [vec(M), vec(K_c), vec(K_A/q), vec(H/q), beta] -> sorted damping measures."""

    def __init__(self, name: str, spec: DampingSpec, m: int) -> None:
        self.spec, self.m = spec, m
        super().__init__(name, 4 * m * m + 1, len(spec.levels) * spec.modes)

    def compute(self, v: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """``damping_values`` of v."""
        return damping_values(self.spec, v, self.m, jacobian)


def elastic_modes(
    M: np.ndarray, Kc: np.ndarray, rigid: int, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """The first ``count`` elastic eigenvalues lambda = omega^2 [rad^2/s^2] of K phi = lambda M phi
    and their M-normalised modes phi (columns)."""
    lam, phi = scipy.linalg.eigh(Kc, M)
    return lam[rigid : rigid + count], phi[:, rigid : rigid + count]


def elastic_frequencies(
    M: np.ndarray, Kc: np.ndarray, rigid: int, count: int, jacobian: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """The first ``count`` elastic natural frequencies [Hz] and d f / d[vec(M), vec(Kc)].

    For a simple eigenvalue lambda = omega^2 of K phi = lambda M phi with
    phi^T M phi = 1: d lambda = phi^T (dK - lambda dM) phi, and
    d f = d lambda / (4 pi omega).
    """
    lam, phi = elastic_modes(M, Kc, rigid, count)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    f = omega / (2.0 * np.pi)
    if not jacobian:
        return f, None
    J = np.empty((count, 2 * M.size))
    for i in range(count):
        outer = np.outer(phi[:, i], phi[:, i]).ravel(order="F")
        J[i] = np.concatenate([-lam[i] * outer, outer]) / (4.0 * np.pi * omega[i])
    return f, J


class DesignFrequencies:
    """The first elastic natural frequencies [Hz] of a design and their adjoint Jacobian in x.

    d f_i = phi_i^T (dK_c - lambda_i dM) phi_i / (4 pi omega_i) (``elastic_frequencies``)
    for every design direction at once, by the adjoint contraction of the mode's
    fields (``mdo.optimization.adjoint``).
    """

    def __init__(self, model: StructuralModel, space: DesignSpace, count: int) -> None:
        self.model, self.space, self.count = model, space, count
        self._tables = tables(model)

    def values(self, x: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """f at x and, with ``jacobian``, df/dx [Hz per unit of x]."""
        p = self.space.p(x)
        mats = self.model.evaluate(p)
        lam, phi = elastic_modes(mats["M"], mats["Kc"], self.model.rigid, self.count)
        omega = np.sqrt(np.clip(lam, 0.0, None))
        f = omega / (2.0 * np.pi)
        if not jacobian:
            return f, None
        scale = 1.0 / (4.0 * np.pi * omega)
        zero = np.zeros_like(lam)
        coef = np.column_stack([-lam * scale, scale, zero, zero]).astype(complex)
        sens = Sensitivity(self.model, self._tables, p, mats["K"])
        return f, sens.gradient(sens.weights(phi + 0j, phi + 0j, coef), self.space)


class DesignFrequencyCallback(VectorCallback):
    """z = x / scale -> the first two elastic frequencies [Hz] (``DesignFrequencies``)."""

    def __init__(self, name: str, frequencies: DesignFrequencies) -> None:
        self.frequencies = frequencies
        super().__init__(name, frequencies.space.size, frequencies.count)

    def compute(self, z: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Frequencies of the scaled design z."""
        scale = self.frequencies.space.scale
        f, J = self.frequencies.values(z * scale, jacobian)
        return f, (None if J is None else J * scale)


class MatrixDerivatives:
    """v(x) = [vec(M), vec(K_c), vec(K_A/q), vec(H/q)] at p = p_fixed + P x, and dv/dx.

    The derivatives are complex-step directional derivatives of the model in
    the design directions (the columns of P): exact to rounding, through the
    NumPy code of the matrices (``StructuralModel.derivatives``), one
    evaluation of every matrix per design variable. The optimizer uses the
    adjoint contraction instead (``root_design_gradients``); this is the
    independent reference the tests check it against
    (``DesignDamping(..., derivatives="complex-step")``, ``tests/test_adjoint.py``).
    """

    def __init__(self, model: StructuralModel, space: DesignSpace) -> None:
        self.model, self.space = model, space

    @staticmethod
    def _vec(mats: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([mats[k].ravel(order="F") for k in ("M", "Kc", "KA", "H")])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """dv/dx at x, (len(v), len(x))."""
        d = self.model.derivatives(self.space.p(x), self.space.P)
        cols = [self._vec({k: d[k][j] for k in d}) for j in range(self.space.size)]
        return np.column_stack(cols)


#: How ``DesignDamping`` differentiates: the adjoint contraction (the optimizer's) or the
#: complex step of every matrix (the tests' reference).
DERIVATIVES = ("adjoint", "complex-step")


class DesignDamping:
    """Damping measures and their exact Jacobians in the design variables x.

    ``derivatives = "adjoint"`` (what the optimizer uses): dg/dx from the
    eigenvectors of each constrained root contracted with the field Jacobian
    (``root_design_gradients``), a cost that hardly grows with the number of
    variables. ``"complex-step"``: dg/dv dv/dx with the complex-step
    derivatives of every matrix (``MatrixDerivatives``), one evaluation of
    the model per variable; the reference of the tests.
    """

    def __init__(
        self,
        model: StructuralModel,
        space: DesignSpace,
        spec: DampingSpec,
        derivatives: str = "adjoint",
    ) -> None:
        if derivatives not in DERIVATIVES:
            raise ValueError(f"derivatives must be one of {DERIVATIVES} (got {derivatives!r})")
        self.model, self.space, self.spec, self.derivatives = model, space, spec, derivatives
        self._tables = tables(model)
        self.evaluations = 0
        self._last: tuple[bytes, dict[str, np.ndarray], np.ndarray, list[Root]] | None = None

    def _roots(
        self, x: np.ndarray, beta: float
    ) -> tuple[dict[str, np.ndarray], np.ndarray, list[Root]]:
        """The matrices, g and the constrained roots at (x, beta), kept for the last point.

        Ipopt (and the SCP) ask for the Jacobian at the point whose values they
        have just taken: the roots of that evaluation are reused, not recomputed.
        """
        key = np.append(x, beta).tobytes()
        if self._last is None or self._last[0] != key:
            self.evaluations += 1
            mats = self.model.evaluate(self.space.p(x))
            M, Kc, KA, H = (mats[k] for k in ("M", "Kc", "KA", "H"))
            self._last = (key, mats, *least_damped(self.spec, M, Kc, KA, H, beta))
        return self._last[1:]

    def values(
        self, x: np.ndarray, beta: float, jacobian: bool
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """g at (x, beta) and, with ``jacobian``, (dg/dx, dg/dbeta)."""
        mats, g, roots = self._roots(x, beta)
        M, Kc, KA, H = (mats[k] for k in ("M", "Kc", "KA", "H"))
        if not jacobian:
            return g, None, None
        w = self.spec.omega_ref
        if self.derivatives == "complex-step":
            U = self.spec.airspeed
            J = np.array([root_gradient(M, Kc, KA, H, U, r.q, r.s, r.lam).real for r in roots])
            dv = MatrixDerivatives(self.model, self.space).jacobian(x)
            return g, J[:, :-1] @ dv / w, J[:, -1] / w
        d_x, d_q = root_design_gradients(self.model, self.space, x, mats, roots, self._tables)
        s = np.array([r.s for r in roots])
        return g, d_x / w, s * d_q / w


class DesignDampingCallback(VectorCallback):
    """w -> damping measures for the NLP: w = [x / scale, beta / q_ref] (max-flutter)
    or w = x / scale with beta fixed (min-weight)."""

    def __init__(self, name: str, damping: DesignDamping, q_ref: float, free_beta: bool) -> None:
        self.damping, self.q_ref, self.free_beta = damping, q_ref, free_beta
        n = damping.space.size
        super().__init__(
            name, n + (1 if free_beta else 0), len(damping.spec.levels) * damping.spec.modes
        )

    def compute(self, w: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Damping measures of the scaled NLP variables."""
        space = self.damping.space
        n = space.size
        x = w[:n] * space.scale
        beta = w[n] * self.q_ref if self.free_beta else self.q_ref
        g, Jx, Jb = self.damping.values(x, beta, jacobian)
        if not jacobian:
            return g, None
        J = Jx * space.scale
        return g, (np.column_stack([J, Jb * self.q_ref]) if self.free_beta else J)
