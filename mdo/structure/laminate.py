"""Symmetric variable-thickness laminate: thickness fields and stiffness fields.

The laminate has 2k layers stacked symmetrically; the k layers of one half are
listed from the midplane outward. Layer j has a thickness t_j(x, y) (one side of
the midplane) described by a Bernstein polynomial on the mapped unit square, so
control values >= t_min guarantee t_j >= t_min everywhere (convex hull property).
The paper's three-point plane (Table 2) is exactly a bilinear Bernstein field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mdo.structure.materials import Material, transformed_stiffness
from mdo.structure.planform import Planform

#: Keys of the bending (D) and transverse-shear (A) stiffness fields of Eq. (12).
D_KEYS = ("11", "12", "22", "16", "26", "66")
A_KEYS = ("44", "45", "55")


def bernstein_1d(degree: int, u: np.ndarray) -> np.ndarray:
    """Bernstein polynomials B_{i,degree}(u), i = 0..degree, as columns."""
    u = np.asarray(u, dtype=float)[:, None]
    i = np.arange(degree + 1)[None, :]
    binom = np.array([math.comb(degree, k) for k in range(degree + 1)])[None, :]
    return binom * u**i * (1.0 - u) ** (degree - i)


@dataclass(frozen=True)
class ThicknessField:
    """Tensor-product Bernstein polynomial on the unit square (xi, eta).

    Control values are stored as an array of shape (degree_eta + 1,
    degree_xi + 1): row index along the span (root first), column index
    along the chord (leading edge first); flattened row-major in parameter
    vectors.
    """

    degree_xi: int
    degree_eta: int

    @property
    def size(self) -> int:
        """Number of control values."""
        return (self.degree_xi + 1) * (self.degree_eta + 1)

    def basis(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Matrix E with t(xi, eta) = E @ control.ravel(), shape (npts, size)."""
        bx = bernstein_1d(self.degree_xi, xi)
        be = bernstein_1d(self.degree_eta, eta)
        return (be[:, :, None] * bx[:, None, :]).reshape(len(np.atleast_1d(xi)), -1)

    def basis_dxi(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Matrix E_xi with dt/dxi (xi, eta) = E_xi @ control.ravel()."""
        p = self.degree_xi
        if p == 0:
            bx = np.zeros((len(np.atleast_1d(xi)), 1))
        else:
            low = bernstein_1d(p - 1, xi)
            pad = np.zeros((low.shape[0], 1))
            bx = p * (np.hstack([pad, low]) - np.hstack([low, pad]))
        be = bernstein_1d(self.degree_eta, eta)
        return (be[:, :, None] * bx[:, None, :]).reshape(len(np.atleast_1d(xi)), -1)


def plane_control_values(
    planform: Planform, root_le: float, root_te: float, tip_le: float
) -> np.ndarray:
    """Bilinear control values of the plane t = a + b x + c y through Table 2's points.

    A plane in (x, y) is bilinear in (xi, eta), hence fixed by its four corner
    values; the tip trailing-edge value follows as
    t_tip_te = tip_le + (root_te - root_le) c_tip / r.
    """
    tip_te = tip_le + (root_te - root_le) * planform.tip_chord / planform.root_chord
    return np.array([[root_le, root_te], [tip_le, tip_te]], dtype=float)


@dataclass(frozen=True)
class Layer:
    """One layer of the half-stack (mirrored below the midplane).

    Attributes
    ----------
    material : Material
        Lamina material.
    field : ThicknessField
        Shape of the thickness polynomial.
    control : np.ndarray
        Nominal control values, shape (degree_eta + 1, degree_xi + 1) [length].
    angle : float
        Ply angle from the midchord line, positive aft [rad] (Table 2).
    """

    material: Material
    field: ThicknessField
    control: np.ndarray
    angle: float


def fibre_angle_from_x(ply_angle: Any, midchord_sweep: float) -> Any:
    """theta of Eq. (8): angle from the x axis to fibre axis 1 [rad].

    The midchord line points along (sin Lambda, cos Lambda) in (x, y), i.e. at
    pi/2 - Lambda from x; a ply rotated aft by the angle phi lies at
    theta = pi/2 - Lambda - phi.
    """
    return 0.5 * math.pi - midchord_sweep - ply_angle


def stiffness_fields(
    materials: list[Material], thetas: list[Any], thicknesses: list[Any], shear_correction: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Laminate bending and shear stiffness fields D_ab and A_ab, Eq. (12).

    Parameters
    ----------
    materials : list of Material
        Layer materials, midplane outward.
    thetas : list
        Fibre angles from x [rad] (floats or CasADi scalars).
    thicknesses : list
        Layer thicknesses at the evaluation points (arrays or CasADi columns),
        one side of the midplane [length].
    shear_correction : float
        Factor on A_ab (1.0 in the paper).

    Returns
    -------
    D, A : dict
        D_ab = (2/3) sum_j (z_j^3 - z_{j-1}^3) Qbar_ab [force*length];
        A_ab = kappa * 2 sum_j t_j Qbar_ab [force/length], with z_j the height
        of the top of layer j over the midplane; the factor 2 counts both halves.
    """
    D: dict[str, Any] = {}
    A: dict[str, Any] = {}
    z_below: Any = 0.0
    for mat, theta, t in zip(materials, thetas, thicknesses, strict=True):
        qbar = transformed_stiffness(mat, theta)
        z_top = z_below + t
        cube = (2.0 / 3.0) * (z_top * z_top * z_top - z_below * z_below * z_below)
        for key in D_KEYS:
            D[key] = D.get(key, 0.0) + qbar[key] * cube
        for key in A_KEYS:
            A[key] = A.get(key, 0.0) + (2.0 * shear_correction) * qbar[key] * t
        z_below = z_top
    return D, A


def mass_per_area(materials: list[Material], thicknesses: list[Any]) -> Any:
    """Structural mass per unit area m = 2 sum_j rho_j t_j [mass/length^2]."""
    total: Any = 0.0
    for mat, t in zip(materials, thicknesses, strict=True):
        total = total + 2.0 * mat.density * t
    return total
