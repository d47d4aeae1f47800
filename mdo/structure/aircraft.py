"""The half-aircraft the Ritz model describes: one wing plate plus half the fuselage.

The aircraft is symmetric and only symmetric motions (plunge, pitch, symmetric
wing bending and torsion) are modelled, so one wing carries half of every
whole-aircraft mass and inertia (docs/conventions.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mdo.structure.basis import EdgeLayers
from mdo.structure.laminate import Layer
from mdo.structure.materials import Material
from mdo.structure.planform import Planform
from mdo.units import UnitSystem

BOUNDARIES = ("free", "clamped")


@dataclass(frozen=True)
class Fuselage:
    """Rigid fuselage share of the one-wing model.

    Attributes
    ----------
    boundary : str
        ``"free"``: plunge and pitch are degrees of freedom; ``"clamped"``:
        the wing root is fixed (no rigid-body degrees of freedom).
    mass : float
        Half the non-wing aircraft mass [mass].
    pitch_inertia : float
        Half the non-wing pitch inertia about the non-wing c.g. [mass*length^2].
    x_cg : float
        x of the non-wing c.g. from the root leading edge [length].
    """

    boundary: str
    mass: float
    pitch_inertia: float
    x_cg: float


@dataclass(frozen=True)
class RitzOptions:
    """Discretisation settings of one model (one level of a nested sequence).

    Attributes
    ----------
    terms : int
        n: trial functions of each of w, psi_x, psi_y (``legendre``, ``qcf``,
        even), or the number of w functions p q (``tensor``).
    basis : str
        ``"tensor"`` (default), ``"legendre"`` or ``"qcf"`` (paper).
    quadrature : tuple of int
        Gauss points (chordwise, spanwise).
    degrees : tuple of int or None
        ``tensor``: ((p, q), (p_g, q_g)), chordwise and spanwise numbers of w
        and of shear-strain functions; None for the other bases.
    auto : bool
        The problem file asked for ``terms = "auto"``: analyses refine the
        level until the estimated error is below ``tolerance``.
    tolerance : float
        Target relative discretisation error of the reported quantities.
    auto_quadrature : bool
        The Gauss rule follows the level (``mdo.structure.levels.auto_quadrature``);
        False when the problem file fixes it.
    edge_layers : EdgeLayers or None
        ``tensor``: the free-edge shear layers its shear fields are enriched
        with (``mdo.structure.levels.edge_layers``).
    edge_strips : (float, float)
        Mapped widths of the graded quadrature strips along the leading and
        trailing edges and along the tip (0: none).
    """

    terms: int
    basis: str
    quadrature: tuple[int, int]
    degrees: tuple[tuple[int, int], tuple[int, int]] | None = None
    auto: bool = False
    tolerance: float = 2e-3
    auto_quadrature: bool = False
    edge_layers: EdgeLayers | None = None
    edge_strips: tuple[float, float] = (0.0, 0.0)

    @property
    def size(self) -> int | tuple[tuple[int, int], tuple[int, int]]:
        """What ``mdo.structure.basis.trial_space`` takes: n or the tensor degrees."""
        return self.terms if self.degrees is None else self.degrees

    @property
    def label(self) -> str:
        """Short description, e.g. ``tensor 6x8`` or ``legendre n=20``."""
        if self.degrees is None:
            return f"{self.basis} n={self.terms}"
        (p, q), (pg, qg) = self.degrees
        label = f"{self.basis} {p}x{q}" + ("" if (pg, qg) == (p, q) else f" (shear {pg}x{qg})")
        return label + ("+edge" if self.edge_layers is not None and self.edge_layers.any else "")


@dataclass(frozen=True)
class Aircraft:
    """Everything the structural model needs, in one consistent unit system.

    Attributes
    ----------
    name : str
        Short designation (e.g. ``"AN1"``).
    units : UnitSystem
        Units of every number below and of the results.
    planform : Planform
        The wing.
    layers : tuple of Layer
        Half-stack from the midplane outward.
    shear_correction : float
        Factor on A_44, A_45, A_55.
    nonstructural_mass_per_area : float
        Uniform fuel and non-skin structure [mass/length^2].
    fuselage : Fuselage
        Rigid body.
    reference_point : float or None
        x of the rigid-body reference point [length]; None: the system mass
        centre C, as in the paper.
    reference_material : Material
        Supplies E_ref = E2 and rho_ref of Eqs. (43)-(44).
    ritz : RitzOptions
        Discretisation.
    """

    name: str
    units: UnitSystem
    planform: Planform
    layers: tuple[Layer, ...]
    shear_correction: float
    nonstructural_mass_per_area: float
    fuselage: Fuselage
    reference_point: float | None
    reference_material: Material
    ritz: RitzOptions


def reference_thickness(aircraft: Aircraft) -> float:
    """t_ref of Eqs. (43)-(44): total thickness 2 sum_j t_j at the root leading edge.

    Taken from the nominal design of the problem file (a Bernstein field equals
    its corner control value there), so Omega and lambda_a stay comparable
    between designs.
    """
    return 2.0 * sum(float(layer.control[0, 0]) for layer in aircraft.layers)


def omega_scale(aircraft: Aircraft) -> float:
    """Omega / omega = A sqrt(rho_ref / (E_ref t_ref^2)), Eq. (43) [s]; A = one-wing area."""
    ref = aircraft.reference_material
    t_ref = reference_thickness(aircraft)
    return aircraft.planform.area * math.sqrt(ref.density / (ref.E2 * t_ref**2))


def lambda_a_per_q(aircraft: Aircraft) -> float:
    """lambda_a / q = 2 A^2 / (E_ref t_ref^4), Eq. (44) [length^2/force]."""
    t_ref = reference_thickness(aircraft)
    return 2.0 * aircraft.planform.area**2 / (aircraft.reference_material.E2 * t_ref**4)
