"""Free vibration: K_c a = omega^2 M a on the condensed coordinates.

Nondimensional frequency, Eq. (43): Omega = omega A sqrt(rho_ref / (E_ref t_ref^2)),
with A the planform area of one wing, E_ref = E2 and rho_ref the mass density
of the reference material, t_ref the total laminate thickness at the root
leading edge (docs/conventions.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from mdo.structure.aircraft import omega_scale
from mdo.structure.model import StructuralModel

#: Eigenvalues below this fraction of the largest are rigid-body zeros.
ZERO_EIGENVALUE = 1e-9

#: Mass matrices worse conditioned than this have linearly dependent trial functions.
MAX_MASS_CONDITION = 1e14


class AnalysisError(RuntimeError):
    """A numerical analysis failed for the design it was given."""


@dataclass(frozen=True)
class Modes:
    """Result of a free-vibration analysis.

    Attributes
    ----------
    omega : np.ndarray
        Circular frequencies, ascending [rad/s]; rigid-body ones are 0.
    shapes : np.ndarray
        Mass-normalised eigenvectors (columns) over [w_R, psi_R, a_w] (free)
        or a_w (clamped).
    rigid : int
        Number of rigid-body modes (2 free, 0 clamped).
    omega_scale : float
        Omega / omega of Eq. (43) [s].
    mass_condition : float
        Condition number of the Jacobi-scaled mass matrix.
    """

    omega: np.ndarray
    shapes: np.ndarray
    rigid: int
    omega_scale: float
    mass_condition: float

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies [Hz]."""
        return self.omega / (2.0 * math.pi)

    @property
    def Omega(self) -> np.ndarray:
        """Nondimensional frequencies of Eq. (43)."""
        return self.omega * self.omega_scale

    @property
    def elastic_frequencies_hz(self) -> np.ndarray:
        """Natural frequencies of the elastic modes [Hz] (the rigid-body zeros left out)."""
        return self.frequencies_hz[self.rigid :]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (frequencies of every mode, rigid ones first)."""
        return {
            "rigid_modes": self.rigid,
            "frequencies_hz": self.frequencies_hz.tolist(),
            "elastic_frequencies_hz": self.elastic_frequencies_hz.tolist(),
            "omega_rad_s": self.omega.tolist(),
            "omega": self.Omega.tolist(),
            "omega_scale_s": self.omega_scale,
            "mass_condition": self.mass_condition,
        }


#: The error of a mass matrix that is not positive definite.
INDEFINITE_MASS = (
    "mass matrix is not positive definite: the Gauss rule (ritz.quadrature) is too"
    " coarse for the level, or the trial functions are nearly linearly dependent"
)


def definite_eigh(K: np.ndarray, M: np.ndarray, **options: Any) -> Any:
    """``scipy.linalg.eigh(K, M, **options)`` of a symmetric-definite pair; AnalysisError
    naming the likely causes when M is not positive definite (LAPACK's own message, its
    leading minor, stays in the chained exception: ``MDO_DEBUG=1``)."""
    try:
        return scipy.linalg.eigh(K, M, **options)
    except np.linalg.LinAlgError as exc:
        raise AnalysisError(INDEFINITE_MASS) from exc


def check_definite_mass(M: np.ndarray) -> None:
    """AnalysisError (``definite_eigh``'s) unless M is positive definite: its Cholesky
    factorisation, for analyses that solve no symmetric eigenproblem."""
    try:
        scipy.linalg.cholesky(M, lower=True, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise AnalysisError(INDEFINITE_MASS) from exc


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Symmetric-definite eigenproblem K v = lam M v, ascending; raises AnalysisError.

    Returns the eigenvalues, the M-normalised eigenvectors and the scaled
    condition number of M.
    """
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(M))):
        raise AnalysisError("mass or stiffness matrix contains NaN or infinite entries")
    cond = mass_condition(M)
    if not cond < MAX_MASS_CONDITION:
        raise AnalysisError(
            f"mass matrix is numerically singular (scaled condition {cond:.1e} >"
            f" {MAX_MASS_CONDITION:.0e}): the trial functions are nearly linearly dependent;"
            " use fewer terms or basis = 'legendre'"
        )
    lam, vec = definite_eigh(K, M)
    return lam, vec, cond


def free_vibration(model: StructuralModel, p: np.ndarray | None = None) -> Modes:
    """Natural frequencies and mode shapes at parameters p (default: nominal)."""
    p = model.p0 if p is None else np.asarray(p, dtype=float)
    mats = model.evaluate(p)
    M, Kc = mats["M"], mats["Kc"]
    lam, vec, cond = generalized_eigh(Kc, M)
    rigid = model.rigid
    tol = ZERO_EIGENVALUE * max(abs(lam[-1]), 1.0)
    if lam[0] < -tol:
        raise AnalysisError(
            f"condensed stiffness matrix is indefinite (eigenvalue {lam[0]:.3e}): round-off in"
            " an ill-conditioned basis (thin plates lock in the qcf basis); use"
            " basis = 'legendre'"
        )
    lam[:rigid] = np.where(np.abs(lam[:rigid]) <= tol, 0.0, lam[:rigid])
    if rigid and lam[rigid - 1] != 0.0:
        raise AnalysisError("rigid-body modes are not at zero frequency")
    omega = np.sqrt(np.clip(lam, 0.0, None))
    scale = omega_scale(model.aircraft)
    return Modes(omega, vec, rigid, scale, cond)


def mass_condition(M: np.ndarray) -> float:
    """2-norm condition number of the Jacobi-scaled mass matrix D^-1/2 M D^-1/2.

    Scaling removes the units of the rigid-body rows, so the number measures
    how nearly linearly dependent the trial functions are.
    """
    d = np.sqrt(np.clip(np.diag(M), np.finfo(float).tiny, None))
    ev = np.linalg.eigvalsh(M / np.outer(d, d))
    return float(ev[-1] / ev[0]) if ev[0] > 0 else math.inf
