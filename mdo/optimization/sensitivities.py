"""Eigenvalue sensitivities for the optimizer: a CasADi Callback with an exact Jacobian.

CasADi has no derivative-carrying eigen-solver for non-symmetric matrices, so
the damping of the flutter eigenproblem enters the graph through
``DampingCallback``: input v = [vec(M), vec(K_c), vec(K_A/q), vec(H/q), beta]
(column-major), output the damping measures g = Re(lambda) / omega_ref of the
K least-damped roots at each level q_k = s_k beta (omega_ref: the baseline's
first elastic frequency, a constant), sorted in descending order at each
level (no mode tracking: the order statistics are continuous functions of v).
The Jacobian dg/dv comes from the left and right eigenvectors of the quadratic
problem T(lambda) a = 0, T = lambda^2 M + lambda (q/U) H + K_c + q K_A:

    d lambda = -b^H dT a / (b^H T'(lambda) a),   T' = 2 lambda M + (q/U) H,

and ``DesignDamping`` multiplies it by the forward derivatives of the
matrices in the design directions (one CasADi Function of the structural
graph), so the cost of the eigen-derivatives does not grow with the number of
design variables (docs/optimization.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from mdo.aeroelastic.flutter import Aeroelastic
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


def damping_values(
    spec: DampingSpec, v: np.ndarray, m: int, jacobian: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """g (levels x K, flattened level by level) and optionally dg/dv.

    The K least-damped roots are chosen among the ``CANDIDATES_PER_MODE`` K
    roots of smallest modulus: the high wing modes of a fine trial space all
    carry nearly the same aerodynamic damping, and letting them into the set
    would constrain modes far above any flutter mechanism (with eigenvalue
    derivatives that lose their accuracy at |lambda| ~ 10^3 omega_ref).
    """
    M, Kc, KA, H, beta = _unpack(v, m)
    ae = Aeroelastic(M, Kc, KA, H, spec.airspeed, spec.free)
    U = spec.airspeed
    K = spec.modes
    g = np.empty(len(spec.levels) * K)
    J = np.zeros((len(g), len(v))) if jacobian else None
    for k, s in enumerate(spec.levels):
        q = s * beta
        A, _ = ae.state_matrix(q)
        if not np.all(np.isfinite(A)):
            raise AnalysisError(f"state matrix not finite at q = {q:g}")
        lam = scipy.linalg.eigvals(A, check_finite=False)
        lam = lam[lam.imag >= -1e-12 * np.abs(lam).max()]
        lam = lam[np.argsort(np.abs(lam))[: CANDIDATES_PER_MODE * K]]
        meas = lam.real / spec.omega_ref
        order = np.argsort(-meas)[:K]
        if len(order) < K:
            raise AnalysisError(f"only {len(order)} roots for {K} damping constraints")
        g[k * K : (k + 1) * K] = meas[order]
        if not jacobian:
            continue
        for i, j in enumerate(order):
            J[k * K + i] = root_gradient(M, Kc, KA, H, U, q, s, complex(lam[j])).real
            J[k * K + i] /= spec.omega_ref
    return g, J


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
    T = lam * lam * M + lam * (q / U) * H + Kc + q * KA
    left, _, right_h = np.linalg.svd(T)
    a = right_h[-1].conj()
    b = left[:, -1]
    den = b.conj() @ ((2.0 * lam * M + (q / U) * H) @ a)
    outer = np.outer(b.conj(), a)  # D_ij = conj(b_i) a_j
    d_lam = np.concatenate(
        [
            (-lam * lam / den * outer).ravel(order="F"),
            (-1.0 / den * outer).ravel(order="F"),
            (-q / den * outer).ravel(order="F"),
            (-lam * q / U / den * outer).ravel(order="F"),
            [-(b.conj() @ ((lam * H / U + KA) @ a)) / den * s],
        ]
    )
    return d_lam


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


def elastic_frequencies(
    M: np.ndarray, Kc: np.ndarray, rigid: int, count: int, jacobian: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """The first ``count`` elastic natural frequencies [Hz] and d f / d[vec(M), vec(Kc)].

    For a simple eigenvalue lambda = omega^2 of K phi = lambda M phi with
    phi^T M phi = 1: d lambda = phi^T (dK - lambda dM) phi, and
    d f = d lambda / (4 pi omega).
    """
    lam, phi = scipy.linalg.eigh(Kc, M)
    lam, phi = lam[rigid : rigid + count], phi[:, rigid : rigid + count]
    omega = np.sqrt(np.clip(lam, 0.0, None))
    f = omega / (2.0 * np.pi)
    if not jacobian:
        return f, None
    J = np.empty((count, 2 * M.size))
    for i in range(count):
        outer = np.outer(phi[:, i], phi[:, i]).ravel(order="F")
        J[i] = np.concatenate([-lam[i] * outer, outer]) / (4.0 * np.pi * omega[i])
    return f, J


class FrequencyCallback(VectorCallback):
    """[vec(M), vec(Kc)] -> first elastic frequencies [Hz] (``elastic_frequencies``)."""

    def __init__(self, name: str, m: int, rigid: int, count: int) -> None:
        self.m, self.rigid, self.count = m, rigid, count
        super().__init__(name, 2 * m * m, count)

    def compute(self, v: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Frequencies of the matrices packed in v."""
        m = self.m
        M = v[: m * m].reshape(m, m, order="F")
        Kc = v[m * m :].reshape(m, m, order="F")
        return elastic_frequencies(M, Kc, self.rigid, self.count, jacobian)


class MatrixDerivatives:
    """v(x) = [vec(M), vec(K_c), vec(K_A/q), vec(H/q)] at p = p_fixed + P x, and dv/dx.

    The derivatives are complex-step directional derivatives of the model in
    the design directions (the columns of P): exact to rounding, through the
    NumPy code of the matrices (``StructuralModel.derivatives``); measured ten
    times faster than the forward derivatives of the CasADi graph at 100-200 w
    functions.
    """

    def __init__(self, model: StructuralModel, space: DesignSpace) -> None:
        self.model, self.space = model, space

    @staticmethod
    def _vec(mats: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([mats[k].ravel(order="F") for k in ("M", "Kc", "KA", "H")])

    def values(self, x: np.ndarray) -> np.ndarray:
        """v at x."""
        return self._vec(self.model.evaluate(self.space.p(x)))

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, dv/dx) at x."""
        d = self.model.derivatives(self.space.p(x), self.space.P)
        cols = [self._vec({k: d[k][j] for k in d}) for j in range(self.space.size)]
        return self.values(x), np.column_stack(cols)


class DesignDamping:
    """Damping measures and their exact Jacobians in the design variables x.

    dg/dx = dg/dv dv/dx: the matrices' derivatives in the design directions
    (``MatrixDerivatives``), then the eigenvalue derivatives of
    ``damping_values``.
    """

    def __init__(self, model: StructuralModel, space: DesignSpace, spec: DampingSpec) -> None:
        self.space, self.spec = space, spec
        self.m = model.evaluate()["M"].shape[0]
        self._matrices = MatrixDerivatives(model, space)
        self.evaluations = 0

    def values(
        self, x: np.ndarray, beta: float, jacobian: bool
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """g at (x, beta) and, with ``jacobian``, (dg/dx, dg/dbeta)."""
        self.evaluations += 1
        if jacobian:
            v, dv = self._matrices.jacobian(x)
        else:
            v, dv = self._matrices.values(x), None
        g, J = damping_values(self.spec, np.append(v.ravel(), beta), self.m, jacobian)
        if not jacobian:
            return g, None, None
        return g, J[:, :-1] @ dv, J[:, -1]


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
