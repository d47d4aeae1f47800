"""Adjoint (reverse) design derivatives of eigenvalues: pointwise products of mode fields.

Every matrix of the model is a sum of quadratic forms B_a^T diag(W c(p)) B_b of
constant tables B (trial functions, their slopes and strains at the Gauss
points, ``mdo.structure.assembly``) and pointwise fields c(p): the stiffness
fields D_ab, A_ab (``assembly.PAIRS``), the mass per area m, the piston
coefficient C/q (``aerodynamics``), and, in the rigid-body rows, the constant
function and the arm x - x_R(p). For a rank-one weight conj(b) a^T, as the
derivative of an eigenvalue needs,

    conj(b)^T dX a = sum_g dc(g) (B_a conj(b))(g) (B_b a)(g),

a pointwise product of the fields of the two vectors. The condensed
stiffness K_c = K_rr - K_rp K_pp^-1 K_pr obeys conj(b)^T dK_c a =
conj(e_b)^T dK e_a with e = [r; -K_pp^-1 K_pr r] (the rotations or shear
strains recovered from r). A functional sum_X coef_X conj(b)^T dX a of the
matrices X = M, K_c, K_A/q, H/q therefore has the weights sigma_c(g) on the
fields and sigma_R on x_R (``Sensitivity.weights``), and its gradient in the
parameters p follows in reverse through the pointwise laws of the fields
(``Sensitivity.gradient``):

    d/dt_j(g):    sum_c sigma_c dc/dt_j + (sigma_m + sigma_R dx_R/dm) dm/dt_j,
    d/dphi_j:     sum_g sum_c sigma_c dc/dphi_j,
    d/d(slope)(g): sigma_C d(C/q)/d(slope),

then through t_j = E_j p_j and dt_N/dx = sum_j (E_xi,j / c) p_j (the thickness
term of piston theory) and p = p_fixed + P x. The pointwise partials
dc/dt_j(g), dc/dphi_j(g) are complex steps of the pointwise laws
(``point_fields``, ``piston_coefficient``) at every point at once, two per
layer; dx_R/dm(g) = W_g (x_g - x_C) / (m_f + wing mass) when x_R is the mass
centre. Nothing here is evaluated per design variable: the cost is that of
the vectors' fields, whatever the number of variables. ``tests/test_adjoint.py``
checks the result against the complex-step derivatives of every matrix
(``sensitivities.MatrixDerivatives``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mdo.aeroelastic.aerodynamics import piston_coefficient
from mdo.optimization.design import DesignSpace
from mdo.structure.assembly import PAIRS
from mdo.structure.basis import STRAIN_NAMES
from mdo.structure.laminate import A_KEYS, D_KEYS
from mdo.structure.model import (
    COMPLEX_STEP,
    StructuralModel,
    half_thickness_slope,
    layer_thicknesses,
    mass_properties,
    point_fields,
)

#: Stiffness fields (``"D11"``, ..., ``"A55"``), the rows of the weights that follow the strains.
STIFFNESS: tuple[str, ...] = (*(f"D{k}" for k in D_KEYS), *(f"A{k}" for k in A_KEYS))


@dataclass(frozen=True)
class Tables:
    """Design-independent tables of the adjoint contraction of one model.

    Attributes
    ----------
    phi, phi_x : np.ndarray
        w functions and their x derivatives at the points, (points, n_w).
    strains : np.ndarray
        (len(STRAIN_NAMES) * points, elastic size): the strains of ``STRAIN_NAMES``
        at the points, strain by strain, over the elastic coordinates [w, groups...].
    thickness : tuple of np.ndarray
        E_j with t_j = E_j p_j at the points, per layer (points, controls).
    slope : tuple of np.ndarray
        E_xi,j / c with dt_N/dx = sum_j (E_xi,j / c) p_j, per layer [1/length].
    """

    phi: np.ndarray
    phi_x: np.ndarray
    strains: np.ndarray
    thickness: tuple[np.ndarray, ...]
    slope: tuple[np.ndarray, ...]


def tables(model: StructuralModel) -> Tables:
    """The ``Tables`` of ``model``."""
    space, quad, ac = model.space, model.quadrature, model.aircraft
    rows = []
    for name in STRAIN_NAMES:
        blocks = space.strains[name]
        rows.append(
            np.hstack([blocks.get(g, np.zeros((space.points, n))) for g, n in space.groups])
        )
    chord = ac.planform.chord(quad.eta)[:, None]
    return Tables(
        space.w.phi,
        space.w.phi_x,
        np.vstack(rows),
        tuple(layer.field.basis(quad.xi, quad.eta) for layer in ac.layers),
        tuple(layer.field.basis_dxi(quad.xi, quad.eta) / chord for layer in ac.layers),
    )


def _real_times(B: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """B @ Z for real B and complex Z as one real product (half the work of a complex one)."""
    n = Z.shape[1]
    out = B @ np.hstack([Z.real, Z.imag])
    return out[:, :n] + 1j * out[:, n:]


def _stack(D: dict, A: dict, m: object, points: int) -> np.ndarray:
    """The fields of ``point_fields`` as rows (STIFFNESS, then m), (len(STIFFNESS) + 1, points)."""
    rows = [D[k] for k in D_KEYS] + [A[k] for k in A_KEYS] + [m]
    return np.array([np.broadcast_to(r, (points,)) for r in rows])


@dataclass(frozen=True)
class Weights:
    """The weights of functionals sum_X coef_X conj(b)^T dX a on the fields (one row each).

    Attributes
    ----------
    fields : np.ndarray
        (functionals, len(STIFFNESS) + 2, points): on D_ab, A_ab, m and C/q at the points.
    reference : np.ndarray
        (functionals,): on x_R.
    """

    fields: np.ndarray
    reference: np.ndarray


class Sensitivity:
    """The adjoint contraction at one design p.

    Parameters
    ----------
    model : StructuralModel
        The model.
    tables : Tables
        Its ``tables``.
    p : np.ndarray
        The design parameters.
    K : np.ndarray
        The full stiffness at p (``model.evaluate(p)["K"]``), for the recovery of
        the condensed coordinates: -X r with X = K_pp^-1 K_pr.
    """

    def __init__(
        self, model: StructuralModel, tables: Tables, p: np.ndarray, K: np.ndarray
    ) -> None:
        self.model, self.tables, self.p = model, tables, np.asarray(p, dtype=float)
        n_kept = model.space.n_w + model.rigid
        K_pp, K_pr = K[n_kept:, n_kept:], K[n_kept:, :n_kept]
        try:
            self.recovery = scipy.linalg.cho_solve(
                scipy.linalg.cho_factor(K_pp, check_finite=False), K_pr
            )
        except np.linalg.LinAlgError:
            self.recovery = np.linalg.solve(K_pp, K_pr)
        ac, quad, layout = model.aircraft, model.quadrature, model.layout
        self.points = quad.weight.size
        self.angles = [self.p[i] for i in layout.angle]
        self.thickness = layer_thicknesses(ac, layout, self.p, quad.xi, quad.eta)
        _, _, self.m = point_fields(ac, self.angles, self.thickness)
        wing_mass, x_cm, x_ref = mass_properties(ac, quad, self.m)
        self.x_ref = float(x_ref)
        # dx_R/dm(g): x_R = x_C = (m_f x_f + sum W m x) / (m_f + sum W m), or a constant
        self.dxref_dm = (
            quad.weight * (quad.x - x_cm) / (ac.fuselage.mass + wing_mass)
            if ac.reference_point is None
            else np.zeros(self.points)
        )
        if model.flight is None:
            self.c_hat = np.zeros(self.points)
            self.dchat_dslope = np.zeros(self.points)
        else:
            slope = half_thickness_slope(ac, layout, self.p, quad.xi, quad.eta)
            self.c_hat = np.broadcast_to(piston_coefficient(model.flight, slope), (self.points,))
            stepped = piston_coefficient(model.flight, slope + 1j * COMPLEX_STEP)
            self.dchat_dslope = np.broadcast_to(np.imag(stepped) / COMPLEX_STEP, (self.points,))

    def _displacement(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w_p, w_p,x) at the points of coordinate vectors r (columns over [w_R, psi_R, a_w]).

        w_p = N . r, w_p,x = S . r with N = [1, x - x_R, phi], S = [0, 1, phi_x]
        (``aerodynamics``); over a_w only when clamped.
        """
        k = self.model.rigid
        u = _real_times(self.tables.phi, r[k:])
        s = _real_times(self.tables.phi_x, r[k:])
        if k:
            arm = (self.model.quadrature.x - self.x_ref)[:, None]
            u += r[0] + arm * r[1]
            s += r[1]
        return u, s

    def _strains(self, r: np.ndarray) -> np.ndarray:
        """Strains (len(STRAIN_NAMES), points, columns) of r with its condensed coordinates."""
        e = np.vstack([r, -self.recovery @ r])[self.model.rigid :]
        out = _real_times(self.tables.strains, e)
        return out.reshape(len(STRAIN_NAMES), self.points, -1)

    def weights(
        self,
        left: np.ndarray,
        right: np.ndarray,
        coef: np.ndarray,
        mass: np.ndarray | None = None,
        damping: np.ndarray | None = None,
    ) -> Weights:
        """The ``Weights`` of sum_X coef_X conj(b)^T dX a_X, one functional per column.

        Parameters
        ----------
        left : np.ndarray
            conj(b) of each functional, columns over the coordinates of M.
        right : np.ndarray
            a of each functional, the same shape: a_X of K_c and K_A.
        coef : np.ndarray
            (functionals, 4): the weights of M, K_c, K_A / q and H / q.
        mass, damping : np.ndarray, optional
            a_X of M and of H (``sensitivities.RootVectors``); default ``right``.

        Notes
        -----
        With u = N . r and s = S . r the displacement and slope of a vector
        and eps its strains (with the recovered condensed coordinates):
        sigma_D_ab = c_K W (eps_a(b) eps_b(a) + eps_b(b) eps_a(a)) (one term
        when a = b), sigma_m = c_M W u_b u_a, sigma_C = W (c_KA u_b s_a + c_H u_b u_a),
        and sigma_R the derivative of the arm terms (wing and fuselage point mass).
        """
        cM, cK, cKA, cH = (coef[:, i] for i in range(4))
        W = self.model.quadrature.weight[:, None]
        mass = right if mass is None else mass
        damping = right if damping is None else damping
        ub, _ = self._displacement(left)
        ua, sa = self._displacement(right)
        um = ua if mass is right else self._displacement(mass)[0]
        uh = ua if damping is right else self._displacement(damping)[0]
        eb, ea = self._strains(left), self._strains(right)
        index = {name: i for i, name in enumerate(STRAIN_NAMES)}
        row = {name: i for i, name in enumerate(STIFFNESS)}
        sigma = np.zeros((len(STIFFNESS) + 2, self.points, left.shape[1]), dtype=complex)
        for a, b, kind, key in PAIRS:
            i, j = index[a], index[b]
            sigma[row[kind + key]] += eb[i] * ea[j] if a == b else eb[i] * ea[j] + eb[j] * ea[i]
        sigma[: len(STIFFNESS)] *= W * cK
        sigma[-2] = W * cM * ub * um
        sigma[-1] = W * (cKA * ub * sa + cH * ub * uh)
        if self.model.free:
            reference = self._reference_weight(left, (mass, damping), ub, (um, uh), sa, coef)
        else:
            reference = np.zeros(left.shape[1], dtype=complex)
        return Weights(sigma.transpose(2, 0, 1), reference)

    def _reference_weight(
        self,
        left: np.ndarray,
        rights: tuple[np.ndarray, np.ndarray],
        ub: np.ndarray,
        displacements: tuple[np.ndarray, np.ndarray],
        sa: np.ndarray,
        coef: np.ndarray,
    ) -> np.ndarray:
        """d/dx_R of sum_X coef_X conj(b)^T X a_X: the arm x - x_R in N (dN = [0, -1, 0]).

        M holds the wing's W m N N^T and the fuselage's m_f N_f N_f^T with
        N_f = [1, x_f - x_R]; K_A and H the wing's W C N S^T and W C N N^T.
        ``rights`` are a_M and a_H, ``displacements`` their w_p at the points, ``sa``
        the slope of a_KA.
        """
        quad, fus = self.model.quadrature, self.model.aircraft.fuselage
        mw = (quad.weight * self.m)[:, None]
        cw = (quad.weight * self.c_hat)[:, None]
        (m0, m1), (_, h1) = (r[:2] for r in rights)
        um, uh = displacements
        b0, b1 = left[0], left[1]
        arm_f = fus.x_cg - self.x_ref
        fuselage = fus.mass * (b1 * (m0 + arm_f * m1) + (b0 + arm_f * b1) * m1)
        d_mass = -np.sum(mw * (b1 * um + ub * m1), axis=0) - fuselage
        d_ka = -np.sum(cw * b1 * sa, axis=0)
        d_h = -np.sum(cw * (b1 * uh + ub * h1), axis=0)
        return coef[:, 0] * d_mass + coef[:, 2] * d_ka + coef[:, 3] * d_h

    def _partials(self) -> tuple[np.ndarray, np.ndarray]:
        """(d fields / dt_j, d fields / dphi_j) at the points, each (layers, fields, points).

        The fields are those of ``point_fields`` (``STIFFNESS``, then m).
        Complex steps of the pointwise laws: each field at a
        point depends on the thicknesses and angles at that point only, so one
        step of a layer's thickness at every point at once gives its partial
        derivative at every point.
        """
        ac, h = self.model.aircraft, COMPLEX_STEP
        d_t, d_phi = [], []
        for j in range(len(self.thickness)):
            t = list(self.thickness)
            t[j] = t[j] + 1j * h
            d_t.append(np.imag(_stack(*point_fields(ac, self.angles, t), self.points)) / h)
            angles = list(self.angles)
            angles[j] = angles[j] + 1j * h
            d_phi.append(
                np.imag(_stack(*point_fields(ac, angles, self.thickness), self.points)) / h
            )
        return np.array(d_t), np.array(d_phi)

    def gradient(self, w: Weights, space: DesignSpace) -> np.ndarray:
        """Re of sum_X coef_X conj(b)^T (dX/dx) a for each functional, (functionals, len(x)).

        Reverse through the pointwise laws (module docstring): the weights on
        the fields become weights on each layer's thickness at the points and
        on its ply angle, then on the parameters p and on x = P^T.
        """
        layout = self.model.layout
        sig = w.fields.real  # the design derivatives are real: Re(sigma . dc) = Re(sigma) . dc
        ref = w.reference.real
        d_t, d_phi = self._partials()
        n = len(STIFFNESS)
        on_m = sig[:, n] + ref[:, None] * self.dxref_dm  # m feeds M and, through x_C, x_R
        on_slope = sig[:, n + 1] * self.dchat_dslope
        grad = np.zeros((sig.shape[0], layout.size))
        for j, sl in enumerate(layout.thickness):
            on_t = np.einsum("rfg,fg->rg", sig[:, :n], d_t[j, :n]) + on_m * d_t[j, n]
            grad[:, sl] = on_t @ self.tables.thickness[j] + on_slope @ self.tables.slope[j]
        grad[:, list(layout.angle)] = np.einsum("rfg,jfg->rj", sig[:, :n], d_phi[:, :n])
        return grad @ space.P
