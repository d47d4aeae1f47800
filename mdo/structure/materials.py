"""Orthotropic layer materials and their transformed stiffnesses (Eqs. 5-8).

Stiffness indices follow the paper: 1, 2 in-plane normal, 6 in-plane shear
(x-y), 4 transverse shear y-z, 5 transverse shear x-z.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mdo import backend as bk


@dataclass(frozen=True)
class Material:
    """An orthotropic lamina in its principal axes (Table 3).

    Attributes
    ----------
    name : str
        Label used by layers.
    E1, E2 : float
        Young's moduli along and across the fibres [force/length^2].
    nu12 : float
        Major Poisson ratio; nu21 = nu12 E2 / E1.
    G12, G13, G23 : float
        Shear moduli [force/length^2].
    density : float
        Mass density [mass/length^3].
    """

    name: str
    E1: float
    E2: float
    nu12: float
    G12: float
    G13: float
    G23: float
    density: float

    @property
    def nu21(self) -> float:
        """Minor Poisson ratio nu21 = nu12 E2 / E1 (reciprocity)."""
        return self.nu12 * self.E2 / self.E1

    def Q(self) -> dict[str, float]:
        """Reduced stiffnesses in the principal axes, Eq. (6)."""
        den = 1.0 - self.nu12 * self.nu21
        return {
            "11": self.E1 / den,
            "12": self.nu12 * self.E2 / den,
            "22": self.E2 / den,
            "44": self.G23,
            "55": self.G13,
            "66": self.G12,
        }


def transformed_stiffness(mat: Material, theta: Any) -> dict[str, Any]:
    """Stiffnesses Qbar_ab of a lamina rotated by theta, Eq. (8b).

    Parameters
    ----------
    mat : Material
        The lamina.
    theta : float or CasADi expression
        Angle from the plate x axis to the fibre axis 1, counter-clockwise
        seen from +z (x aft, y spanwise, z up) [rad].

    Returns
    -------
    dict
        Keys "11", "12", "22", "16", "26", "66" (in-plane, engineering shear
        strain) and "44", "45", "55" (transverse shear). Equivalent to
        T^-1 Q T^-T of Eq. (8b); tests check both forms agree.
    """
    q = mat.Q()
    c = bk.cos(theta)
    s = bk.sin(theta)
    c2, s2 = c * c, s * s
    q11, q12, q22, q66 = q["11"], q["12"], q["22"], q["66"]
    return {
        "11": q11 * c2 * c2 + 2.0 * (q12 + 2.0 * q66) * s2 * c2 + q22 * s2 * s2,
        "22": q11 * s2 * s2 + 2.0 * (q12 + 2.0 * q66) * s2 * c2 + q22 * c2 * c2,
        "12": (q11 + q22 - 4.0 * q66) * s2 * c2 + q12 * (s2 * s2 + c2 * c2),
        "66": (q11 + q22 - 2.0 * q12 - 2.0 * q66) * s2 * c2 + q66 * (s2 * s2 + c2 * c2),
        "16": (q11 - q12 - 2.0 * q66) * s * c2 * c + (q12 - q22 + 2.0 * q66) * s2 * s * c,
        "26": (q11 - q12 - 2.0 * q66) * s2 * s * c + (q12 - q22 + 2.0 * q66) * s * c2 * c,
        "44": q["44"] * c2 + q["55"] * s2,
        "55": q["44"] * s2 + q["55"] * c2,
        "45": (q["55"] - q["44"]) * c * s,
    }
