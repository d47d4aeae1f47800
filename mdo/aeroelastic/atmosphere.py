"""The ICAO standard atmosphere (Doc 7488/3, 1993, through ``ambiance``) and unit conversions.

Altitudes are geopotential [m], the altitude of the ICAO tables and of an
altimeter set to 1013.25 hPa (pressure altitude); ``ambiance`` works in
geometric altitude, h = r H / (r - H) with r its Earth radius. The tables hold
from -5 km to 80 km (``ALTITUDE_RANGE``). ``ambiance`` (and the SciPy
optimizers it imports) is loaded on first use, so reading a problem file stays
fast.

Problem files use "SI" (N, m, s, kg) or "in-lbf-s" (lbf, in, s, lbf s^2/in);
the factors below are exact by definition (1 in = 0.0254 m; 1 lbf =
0.45359237 kg x 9.80665 m/s^2; 1 ft = 0.3048 m; 1 kt = 1852 m / 3600 s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mdo.units import UnitSystem

#: Sea-level density of the ICAO standard atmosphere rho_0 [kg/m^3] (EAS is based on it).
RHO_0 = 1.225

#: Geopotential altitudes [m] covered by the ICAO tables.
ALTITUDE_RANGE = (-5000.0, 80000.0)

#: Metres per altitude unit of problem files.
ALTITUDE_UNITS = {"m": 1.0, "ft": 0.3048}

#: Metres per second per airspeed unit of problem files.
SPEED_UNITS = {"m/s": 1.0, "ft/s": 0.3048, "in/s": 0.0254, "kt": 1852.0 / 3600.0}

#: (metres per length unit, newtons per force unit) of each unit system.
SI_SCALE = {"SI": (1.0, 1.0), "in-lbf-s": (0.0254, 0.45359237 * 9.80665)}


def _standard(h: Any) -> Any:
    """``ambiance.Atmosphere`` at geopotential altitudes h [m] (scalar or array)."""
    from ambiance import Atmosphere

    return Atmosphere(Atmosphere.geop2geom_height(np.asarray(h, dtype=float)))


def _shaped(values: np.ndarray, h: Any) -> Any:
    """``values`` in the shape of h: a float for a scalar altitude."""
    out = np.asarray(values, dtype=float).reshape(np.shape(h))
    return float(out) if out.ndim == 0 else out


def density(h: Any) -> Any:
    """Air density rho(h) [kg/m^3] at geopotential altitude h [m].

    rho = p / (R T), R = 287.05287 J/(kg K); 1.225 at sea level.
    """
    return _shaped(_standard(h).density, h)


def speed_of_sound(h: Any) -> Any:
    """Speed of sound a(h) = sqrt(kappa R T) [m/s], kappa = 1.4, at geopotential altitude h [m]."""
    return _shaped(_standard(h).speed_of_sound, h)


def pressure(h: Any) -> Any:
    """Static pressure p(h) [Pa] at geopotential altitude h [m]; 101325 at sea level."""
    return _shaped(_standard(h).pressure, h)


def dynamic_pressure(mach: Any, h: Any) -> Any:
    """q = rho(h) (M a(h))^2 / 2 [Pa] of flight at Mach M and geopotential altitude h [m]."""
    return 0.5 * density(h) * (np.asarray(mach) * speed_of_sound(h)) ** 2


def equivalent_airspeed(q: Any, rho_0: float = RHO_0) -> Any:
    """EAS = sqrt(2 q / rho_0): the sea-level airspeed of the same dynamic pressure.

    Units are those of q and rho_0 (SI by default: Pa -> m/s).
    """
    return np.sqrt(2.0 * np.asarray(q) / rho_0)


def metres(units: UnitSystem) -> float:
    """Metres per length unit of ``units``."""
    return SI_SCALE[units.name][0]


def newtons(units: UnitSystem) -> float:
    """Newtons per force unit of ``units``."""
    return SI_SCALE[units.name][1]


def speed_in(units: UnitSystem, v: Any) -> Any:
    """A speed [m/s] in the units' length/s."""
    return v / metres(units)


def pressure_in(units: UnitSystem, p: Any) -> Any:
    """A pressure [Pa] in the units' force/length^2."""
    return p * metres(units) ** 2 / newtons(units)


def density_in(units: UnitSystem, rho: Any) -> Any:
    """A density [kg/m^3 = N s^2/m^4] in the units' mass/length^3 (force s^2/length^4)."""
    return rho * metres(units) ** 4 / newtons(units)


def speed_unit(unit: str, units: UnitSystem) -> float:
    """One ``unit`` of airspeed (``SPEED_UNITS``: kt, m/s, ft/s, in/s) in the units' length/s."""
    return SPEED_UNITS[unit] / metres(units)
