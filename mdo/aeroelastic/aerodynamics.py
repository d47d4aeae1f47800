"""First-order piston theory (Eqs. 15-18) and the aerodynamic matrices K_A and H.

Force density on the wing (Eq. 15): f = -C(x, y) (w_p,x + w_p,t / U) with
C = (4 q / M) (1 + (gamma + 1)/2 M dt_N/dx) (Eq. 16), t_N the laminate
half-thickness. With the generalised displacement and slope vectors

    N = [1, x - x_R, phi_1..phi_n],   S = [0, 1, phi_1,x..phi_n,x]

(w_p = N . r and w_p,x = S . r over r = [w_R, psi_R, a_w]), the virtual work is
dW = -dr^T (K_A r + H r' / U) with

    K_A = int C N S^T dx dy   (rows: virtual displacement; non-symmetric)
    H   = int C N N^T dx dy   (symmetric, positive semi-definite when C > 0).

Eq. (25) prints K_A transposed (its first row vanishes instead of its first
column: a uniform plunge displacement has no slope and so no load); the test
of the virtual work decides (docs/conventions.md). Both matrices are linear in
q, so the model returns them per unit dynamic pressure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mdo import backend as bk
from mdo.structure.assembly import constant, quadratic_form
from mdo.structure.basis import TrialSpace


@dataclass(frozen=True)
class Flight:
    """Flight condition of a dynamic-pressure sweep (airspeed fixed, density varies).

    Attributes
    ----------
    mach : float
        Freestream Mach number M (piston theory wants M^2 >> 1).
    airspeed : float
        U [length/s].
    gamma : float
        Ratio of specific heats (1.4).
    thickness_term : bool
        Include the (gamma + 1)/2 M dt_N/dx term of Eq. (16).
    q_max : float
        Upper end of the flutter sweep [force/length^2].
    q_points : int
        Grid points of the sweep (refined adaptively near crossings).
    """

    mach: float
    airspeed: float
    gamma: float
    thickness_term: bool
    q_max: float
    q_points: int


def piston_coefficient(flight: Flight, dtn_dx: Any) -> Any:
    """C / q of Eq. (16) at points: (4 / M) (1 + (gamma + 1)/2 M dt_N/dx) [1]."""
    if not flight.thickness_term:
        return 4.0 / flight.mach + 0.0 * dtn_dx
    return (4.0 / flight.mach) * (1.0 + 0.5 * (flight.gamma + 1.0) * flight.mach * dtn_dx)


def aerodynamic_matrices(
    space: TrialSpace,
    weight: np.ndarray,
    x: np.ndarray,
    c_hat: Any,
    x_ref: Any,
    free: bool,
    shape: tuple[int, int] | None = None,
) -> tuple[Any, Any]:
    """K_A / q and H / q over [w_R, psi_R, a_w] (free) or a_w (clamped).

    Parameters
    ----------
    space : TrialSpace
        Trial functions at the Gauss points (w and w_,x are used).
    weight, x : np.ndarray
        Gauss weights [length^2] and x of the points [length].
    c_hat : array or CasADi column
        C / q at the points (``piston_coefficient``).
    x_ref : float or CasADi scalar
        Rigid-body reference point x_R [length].
    free : bool
        Include the plunge and pitch rows and columns.
    shape : (int, int) or None
        Shape of the tensor rule of the points (``Quadrature.shape``).
    """
    c = weight * c_hat
    phi, phi_x = space.w_terms["phi"], space.w_terms["w_x"]
    KA_ee = quadratic_form(phi, c, phi_x, shape)
    H_ee = quadratic_form(phi, c, phi, shape)
    if not free:
        return KA_ee, H_ee
    arm = x - x_ref
    one = constant(len(x))
    c_arm = c * arm
    force = bk.total(c)  # int C
    moment = bk.total(c_arm)  # int C (x - x_R)
    second = bk.total(c_arm * arm)  # int C (x - x_R)^2
    f_slope = quadratic_form(one, c, phi_x, shape)  # int C phi_j,x
    m_slope = quadratic_form(one, c_arm, phi_x, shape)  # int C (x - x_R) phi_j,x
    f_disp = quadratic_form(one, c, phi, shape)  # int C phi_j
    m_disp = quadratic_form(one, c_arm, phi, shape)  # int C (x - x_R) phi_j
    n = space.n_w
    if bk.is_symbolic(c):
        zero = ca.MX(n + 2, 1)
        top = ca.horzcat(ca.vertcat(force, moment, f_disp.T), ca.vertcat(f_slope, m_slope, KA_ee))
        KA = ca.horzcat(zero, top)
        H = ca.blockcat(
            [[force, moment, f_disp], [moment, second, m_disp], [f_disp.T, m_disp.T, H_ee]]
        )
        return KA, H
    KA = np.zeros((n + 2, n + 2), dtype=np.result_type(c, x_ref))
    KA[0, 1], KA[1, 1], KA[2:, 1] = force, moment, f_disp.ravel()
    KA[0, 2:], KA[1, 2:], KA[2:, 2:] = f_slope.ravel(), m_slope.ravel(), KA_ee
    H = np.block(
        [
            [np.array([[force, moment], [moment, second]]), np.vstack([f_disp, m_disp])],
            [np.vstack([f_disp, m_disp]).T, H_ee],
        ]
    )
    return KA, H
