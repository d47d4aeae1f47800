"""Trapezoidal wing planform (paper Fig. 1) and its map to the unit square.

Coordinates: x chordwise, positive aft, from the root leading edge; y spanwise
from the root (y = 0) to the tip (y = s). Root and tip chords are parallel to x.
The mapped coordinates are

    xi  = (x - LE(y)) / c(y)  in [0, 1]   (0 at the leading edge)
    eta = y / s               in [0, 1]   (0 at the root)

with LE(y) = y tan(eta_L) and c(y) = r + y (tan(eta_T) - tan(eta_L)) (Eq. 35).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Planform:
    """One wing of a symmetric aircraft, in the direct (unambiguous) form.

    Attributes
    ----------
    root_chord : float
        r, chord at y = 0 [length].
    tip_chord : float
        Chord at y = s [length].
    semi_span : float
        s, distance root to tip [length].
    le_sweep : float
        eta_L, leading-edge sweep, positive aft [rad].
    """

    root_chord: float
    tip_chord: float
    semi_span: float
    le_sweep: float

    @classmethod
    def from_paper(
        cls, wing_area: float, aspect_ratio: float, taper_ratio: float, midchord_sweep: float
    ) -> Planform:
        """Build from the parameters of Table 2.

        Parameters
        ----------
        wing_area : float
            Total area of both wings S [length^2].
        aspect_ratio : float
            AR = b^2 / S with the full span b = 2 s (docs/conventions.md).
        taper_ratio : float
            TR = tip chord / root chord.
        midchord_sweep : float
            Lambda, sweep of the midchord line, positive aft [rad].
        """
        span = math.sqrt(aspect_ratio * wing_area)
        s = 0.5 * span
        r = wing_area / (s * (1.0 + taper_ratio))
        ct = taper_ratio * r
        tan_le = math.tan(midchord_sweep) - (ct - r) / (2.0 * s)
        return cls(r, ct, s, math.atan(tan_le))

    @property
    def tan_le(self) -> float:
        """tan(eta_L), leading-edge sweep slope."""
        return math.tan(self.le_sweep)

    @property
    def tan_te(self) -> float:
        """tan(eta_T), trailing-edge sweep slope: tan(eta_L) + (c_t - r) / s."""
        return self.tan_le + (self.tip_chord - self.root_chord) / self.semi_span

    @property
    def te_sweep(self) -> float:
        """eta_T, trailing-edge sweep, positive aft [rad]."""
        return math.atan(self.tan_te)

    @property
    def midchord_sweep(self) -> float:
        """Lambda, midchord sweep, positive aft [rad]."""
        return math.atan(0.5 * (self.tan_le + self.tan_te))

    @property
    def e(self) -> float:
        """e = tan(eta_T) - tan(eta_L), chord growth per unit span (Eq. 41b)."""
        return self.tan_te - self.tan_le

    @property
    def area(self) -> float:
        """Planform area of this one wing [length^2]."""
        return 0.5 * self.semi_span * (self.root_chord + self.tip_chord)

    @property
    def aspect_ratio(self) -> float:
        """AR = (2 s)^2 / (2 * area): the aircraft aspect ratio of Table 2."""
        return (2.0 * self.semi_span) ** 2 / (2.0 * self.area)

    @property
    def taper_ratio(self) -> float:
        """TR = tip chord / root chord."""
        return self.tip_chord / self.root_chord

    def chord(self, eta: np.ndarray) -> np.ndarray:
        """Local chord c(y) at mapped span station eta [length]."""
        return self.root_chord + self.e * self.semi_span * np.asarray(eta)

    def leading_edge(self, eta: np.ndarray) -> np.ndarray:
        """x of the leading edge at mapped span station eta [length]."""
        return self.tan_le * self.semi_span * np.asarray(eta)

    def to_physical(self, xi: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map (xi, eta) in the unit square to (x, y) on the planform."""
        eta = np.asarray(eta)
        return self.leading_edge(eta) + np.asarray(xi) * self.chord(eta), self.semi_span * eta

    def jacobian(self, eta: np.ndarray) -> np.ndarray:
        """dx dy = J dxi deta with J = s c(y)."""
        return self.semi_span * self.chord(eta)

    def dxi_dy(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Partial derivative of xi with respect to y at fixed x [1/length]."""
        return -(self.tan_le + np.asarray(xi) * self.e) / self.chord(eta)

    def outline(self) -> tuple[np.ndarray, np.ndarray]:
        """Closed polygon (x, y) of the planform: root LE, tip LE, tip TE, root TE."""
        xi = np.array([0.0, 0.0, 1.0, 1.0, 0.0])
        eta = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
        return self.to_physical(xi, eta)
