"""Matched-point flutter over a flight envelope (``mdo envelope``; docs/envelope.md).

At a fixed Mach number M the piston-theory loads are linear in q, with the
damping term H r' / U and U = M a(h) (``mdo.aeroelastic.aerodynamics``): the flutter q of a
sweep at fixed airspeed, q_F(M, U), depends on the altitude only through U.
The standard atmosphere flies at

    q_atm(M, h) = rho(h) (M a(h))^2 / 2,

which falls with altitude. The matched point h_F solves
q_F(M, M a(h_F)) = q_atm(M, h_F) (Brent's method on q_F / q_atm - 1 over the
envelope's altitude band); below h_F the wing flutters. Its equivalent
airspeed EAS_F = sqrt(2 q_F / rho_0) is compared with the largest EAS of the
envelope at that Mach number, EAS_lim = min(EAS_dive, EAS(M, altitude_min)):

    margin = EAS_F / EAS_lim - 1   (required: 0.15, i.e. 1.15^2 = 1.3225 in q).

Without a sign change in the band the matched point lies outside it: below
altitude_min (``NO_FLUTTER``; q_F at the airspeed of altitude_min) or above
altitude_max (``EVERYWHERE``; q_F at the airspeed of altitude_max).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mdo.aeroelastic import atmosphere as atm
from mdo.aeroelastic.aerodynamics import Flight
from mdo.aeroelastic.analysis import analyse_flutter
from mdo.aeroelastic.flutter import FlutterResult
from mdo.files import json_number
from mdo.problem import Envelope, ProblemError
from mdo.refinement import Estimate, refined_flutter
from mdo.structure.model import StructuralModel
from mdo.threads import single_blas_thread
from mdo.units import UnitSystem

if TYPE_CHECKING:
    from mdo.problem import Problem

#: Each flutter search runs up to SEARCH_FACTOR (1 + margin)^2 q_atm(M, altitude_min): a
#: wing stable up to it has an EAS margin of at least 2 (1 + margin) - 1 (a lower bound).
SEARCH_FACTOR = 4.0

#: Brent tolerance on the matched altitude [m]; q_atm changes by 1.2e-4 (sea level) to
#: 1.6e-4 (stratosphere) of itself per metre, so q_F and q_atm agree to ~2e-8 there.
ALTITUDE_TOL = 1e-4

#: Status of a Mach number: the matched point is inside the band, below it, or above it.
MATCHED = "matched"
NO_FLUTTER = "no flutter in the envelope"
EVERYWHERE = "flutters everywhere"


def airspeed(mach: float, h: float, units: UnitSystem) -> float:
    """U = M a(h) [length/s] at geopotential altitude h [m]."""
    return mach * atm.speed_in(units, atm.speed_of_sound(h))


def atmosphere_q(mach: float, h: float, units: UnitSystem) -> float:
    """q_atm = rho(h) (M a(h))^2 / 2 [force/length^2] at geopotential altitude h [m]."""
    return float(atm.pressure_in(units, atm.dynamic_pressure(mach, h)))


def sea_level_density(units: UnitSystem) -> float:
    """rho_0 of the ICAO atmosphere [mass/length^3]."""
    return atm.density_in(units, atm.RHO_0)


def eas(q: float, units: UnitSystem) -> float:
    """EAS = sqrt(2 q / rho_0) [length/s] of a dynamic pressure q [force/length^2]."""
    return float(atm.equivalent_airspeed(q, sea_level_density(units)))


def eas_q(v: float, units: UnitSystem) -> float:
    """q = rho_0 EAS^2 / 2 [force/length^2] of an equivalent airspeed [length/s]."""
    return 0.5 * sea_level_density(units) * v * v


def eas_limit(env: Envelope, mach: float, units: UnitSystem) -> float:
    """Largest EAS of the envelope at M [length/s]: min(EAS_dive, EAS(M, altitude_min))."""
    return min(env.dive_eas, eas(atmosphere_q(mach, env.altitude_min, units), units))


def search_top(env: Envelope, mach: float, units: UnitSystem) -> float:
    """q_max of the flutter searches at M: SEARCH_FACTOR (1 + margin)^2 q_atm(M, altitude_min)."""
    return SEARCH_FACTOR * (1.0 + env.margin) ** 2 * atmosphere_q(mach, env.altitude_min, units)


def flight(env: Envelope, mach: float, h: float, units: UnitSystem) -> Flight:
    """The flight condition of the flutter search at M and altitude h [m] (U = M a(h))."""
    return Flight(
        mach,
        airspeed(mach, h, units),
        env.gamma,
        env.thickness_term,
        search_top(env, mach, units),
        env.q_points,
    )


def _altitude_root(gap: Callable[[float], float], lo: float, hi: float) -> float:
    """The altitude in [lo, hi] where ``gap`` changes sign, to ALTITUDE_TOL (Brent's method;
    SciPy's optimizers are loaded on first need: a quarter of a second to import)."""
    import scipy.optimize

    return float(scipy.optimize.brentq(gap, lo, hi, xtol=ALTITUDE_TOL))


def altitude_of_q(mach: float, q: float, lo: float, hi: float, units: UnitSystem) -> float | None:
    """Altitude h [m] in [lo, hi] where q_atm(M, h) = q; None when q is outside that band."""

    def gap(h: float) -> float:
        return atmosphere_q(mach, h, units) / q - 1.0

    if gap(lo) < 0.0 or gap(hi) > 0.0:
        return None
    return _altitude_root(gap, lo, hi)


def constant_q_mach(q: float, altitudes: np.ndarray, units: UnitSystem) -> np.ndarray:
    """Mach number along a line of constant q at altitudes h [m]: M = sqrt(2 q / (rho a^2)).

    A line of constant EAS is one of constant q = rho_0 EAS^2 / 2.
    """
    rho = atm.density_in(units, atm.density(altitudes))
    a = atm.speed_in(units, atm.speed_of_sound(altitudes))
    return np.sqrt(2.0 * q / (rho * a * a))


@dataclass(frozen=True)
class MarginPoint:
    """The corner of the enlarged envelope at one Mach number, a requirement of
    ``objective = "min-weight"`` with ``envelope_margin`` (docs/envelope.md).

    Attributes
    ----------
    mach : float
        Mach number M.
    q_required : float
        (1 + margin)^2 q_lim with q_lim = rho_0 EAS_lim^2 / 2: the wing must be
        flutter-free up to it at M [force/length^2].
    altitude : float
        Altitude whose airspeed U = M a(h) the requirement is checked at [m]: where
        q_atm(M, h) = q_required, clipped to the altitude band.
    flight : Flight
        The flight condition at M and ``altitude``.
    """

    mach: float
    q_required: float
    altitude: float
    flight: Flight


def margin_points(env: Envelope, units: UnitSystem) -> tuple[MarginPoint, ...]:
    """The requirement at every Mach number of the envelope: flutter-free up to
    q_required = (1 + margin)^2 rho_0 EAS_lim(M)^2 / 2.

    A sweep at the airspeed of the altitude where the atmosphere reaches
    q_required, stable up to it, puts the matched point below that altitude, so
    ``matched_point`` then finds at least the margin. Where that altitude lies
    outside the band (below it when the sea-level EAS is the limit), the band's
    end is used, as ``matched_point`` does (q_F changes little with U).
    """
    out = []
    for mach in env.mach:
        q_req = (1.0 + env.margin) ** 2 * eas_q(eas_limit(env, mach, units), units)
        lo, hi = env.altitude_min, env.altitude_max
        h = altitude_of_q(mach, q_req, lo, hi, units)
        if h is None:
            h = lo if q_req > atmosphere_q(mach, lo, units) else hi
        out.append(MarginPoint(mach, q_req, h, flight(env, mach, h, units)))
    return tuple(out)


@dataclass(frozen=True)
class MachPoint:
    """Matched-point flutter at one Mach number (altitudes and EAS in the file's units).

    Attributes
    ----------
    mach : float
        Mach number M.
    status : str
        ``MATCHED``, ``NO_FLUTTER`` (the matched point is below altitude_min) or
        ``EVERYWHERE`` (above altitude_max).
    altitude : float
        h_F when matched, else the end of the band beyond which it lies
        [envelope altitude unit, geopotential].
    airspeed : float
        U = M a at ``altitude`` [length/s].
    q_flutter : float or None
        Flutter q at that airspeed [force/length^2]; None when stable up to ``q_searched``.
    q_atmosphere : float
        q_atm(M, altitude) [force/length^2] (= q_flutter when matched).
    q_searched : float
        Top of the flutter searches [force/length^2].
    flutter_eas : float
        EAS_F = sqrt(2 q_flutter / rho_0) [envelope EAS unit]; with no flutter found,
        the EAS of ``q_searched`` (a lower bound).
    eas_limit : float
        min(EAS_dive, EAS(M, altitude_min)) [envelope EAS unit].
    dive_altitude : float or None
        Altitude of the dive line at M [envelope altitude unit]; None outside the band.
    margin : float
        EAS_F / EAS_lim - 1 (a lower bound when ``q_flutter`` is None).
    required_margin : float
        The envelope's margin.
    mechanism, description : str
        Mechanism of the flutter point (``FlutterResult``), ``none`` without one.
    frequency_hz : float or None
        Flutter frequency [Hz].
    searches : int
        Flutter searches run at this Mach number.
    notes : tuple of str
        Warnings of the searches (``FlutterResult.notes``) and about the dive line.
    """

    mach: float
    status: str
    altitude: float
    airspeed: float
    q_flutter: float | None
    q_atmosphere: float
    q_searched: float
    flutter_eas: float
    eas_limit: float
    dive_altitude: float | None
    margin: float
    required_margin: float
    mechanism: str
    description: str
    frequency_hz: float | None
    searches: int
    notes: tuple[str, ...] = ()

    @property
    def has_margin(self) -> bool:
        """True when the EAS margin is at least the required one."""
        return self.margin >= self.required_margin

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (units of ``EnvelopeResult.to_dict``; non-finite numbers as None)."""
        return {
            "mach": self.mach,
            "status": self.status,
            "altitude": json_number(self.altitude),
            "airspeed": json_number(self.airspeed),
            "q_flutter": json_number(self.q_flutter),
            "q_atmosphere": json_number(self.q_atmosphere),
            "q_searched": json_number(self.q_searched),
            "flutter_eas": json_number(self.flutter_eas),
            "eas_limit": json_number(self.eas_limit),
            "dive_altitude": json_number(self.dive_altitude),
            "margin": json_number(self.margin),
            "margin_is_lower_bound": self.q_flutter is None,
            "required_margin": self.required_margin,
            "has_margin": self.has_margin,
            "mechanism": self.mechanism,
            "description": self.description,
            "frequency_hz": json_number(self.frequency_hz),
            "searches": self.searches,
            "notes": list(self.notes),
        }


def matched_point(
    model: StructuralModel, env: Envelope, mach: float, p: np.ndarray | None = None
) -> MachPoint:
    """Matched-point flutter at M on the level of ``model`` (module docstring).

    Each evaluation is one ``analyse_flutter`` of ``model`` (design parameters
    ``p``, default the nominal ones) with the flight condition of an altitude
    (the structural tables are reused).
    """
    units = model.aircraft.units
    q_top = search_top(env, mach, units)
    runs: dict[float, FlutterResult] = {}

    def flutter_at(h: float) -> FlutterResult:
        if h not in runs:
            at_h = dataclasses.replace(model, flight=flight(env, mach, h, units))
            runs[h] = analyse_flutter(at_h, p)
        return runs[h]

    def gap(h: float) -> float:
        q = flutter_at(h).q_flutter
        return (q_top if q is None else q) / atmosphere_q(mach, h, units) - 1.0

    lo, hi = env.altitude_min, env.altitude_max
    unstable_lo, unstable_hi = gap(lo) <= 0.0, gap(hi) <= 0.0
    if unstable_lo and unstable_hi:
        status, h = EVERYWHERE, hi
    elif not (unstable_lo or unstable_hi):
        status, h = NO_FLUTTER, lo
    else:
        status, h = MATCHED, _altitude_root(gap, lo, hi)
    res = flutter_at(h)
    limit = eas_limit(env, mach, units)
    v_f = eas(q_top if res.q_flutter is None else res.q_flutter, units)
    dive = altitude_of_q(mach, eas_q(env.dive_eas, units), lo, hi, units)
    per_alt = atm.ALTITUDE_UNITS[env.altitude_unit]
    per_eas = atm.speed_unit(env.eas_unit, units)
    notes = tuple(dict.fromkeys(n for r in runs.values() for n in r.notes))
    if eas(atmosphere_q(mach, hi, units), units) > env.dive_eas:
        notes += (
            f"Mach {mach:g} exceeds the dive EAS at every altitude of the band: it is"
            " outside the envelope",
        )
    return MachPoint(
        mach,
        status,
        h / per_alt,
        airspeed(mach, h, units),
        res.q_flutter,
        atmosphere_q(mach, h, units),
        q_top,
        v_f / per_eas,
        limit / per_eas,
        None if dive is None else dive / per_alt,
        v_f / limit - 1.0,
        env.margin,
        res.mechanism,
        res.description,
        res.frequency_hz,
        len(runs),
        notes,
    )


@dataclass(frozen=True)
class EnvelopeResult:
    """Matched-point flutter at every Mach number of an envelope.

    Attributes
    ----------
    name : str
        Problem name.
    units : UnitSystem
        Units of the problem (q, airspeed).
    envelope : Envelope
        The input (model units).
    level : str
        The Ritz level of every search (``refined_flutter`` at the first Mach number
        and altitude_min).
    estimate : Estimate
        Discretisation error of the flutter q there.
    points : tuple of MachPoint
        One per Mach number, ascending.
    """

    name: str
    units: UnitSystem
    envelope: Envelope
    level: str
    estimate: Estimate
    points: tuple[MachPoint, ...]

    @property
    def has_margin(self) -> bool:
        """True when every Mach number has the required margin."""
        return all(p.has_margin for p in self.points)

    @property
    def lacking(self) -> tuple[MachPoint, ...]:
        """The Mach numbers without the required margin."""
        return tuple(p for p in self.points if not p.has_margin)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (``mdo envelope --json`` without the problem's header).

        Altitudes in ``altitude_unit`` (geopotential), EAS in ``eas_unit``, q and
        airspeeds in the problem's units.
        """
        env, per_alt = self.envelope, atm.ALTITUDE_UNITS[self.envelope.altitude_unit]
        return {
            "level": self.level,
            "mach": list(env.mach),
            "altitude_unit": env.altitude_unit,
            "altitude_min": env.altitude_min / per_alt,
            "altitude_max": env.altitude_max / per_alt,
            "eas_unit": env.eas_unit,
            "dive_eas": env.dive_eas / atm.speed_unit(env.eas_unit, self.units),
            "required_margin": env.margin,
            "has_margin": self.has_margin,
            "lacking": [p.mach for p in self.lacking],
            "points": [p.to_dict() for p in self.points],
            "error_estimate": {"q_flutter": self.estimate.to_dict()},
        }


def analyse_envelope(problem: Problem) -> EnvelopeResult:
    """Matched-point flutter at every Mach number of the problem's ``[envelope]``.

    The Ritz level is chosen once, by ``refined_flutter`` at the first Mach number
    and altitude_min (the largest q of that Mach number), and kept for every search.
    Runs with one BLAS thread, as the ``mdo.api`` entry points.
    """
    env = problem.envelope
    if env is None:
        raise ProblemError(problem.path, "envelope", "an [envelope] section is required")
    units = problem.aircraft.units
    with single_blas_thread():
        first = refined_flutter(problem.aircraft, flight(env, env.mach[0], env.altitude_min, units))
        points = tuple(matched_point(first.model, env, m) for m in env.mach)
    return EnvelopeResult(
        problem.aircraft.name, units, env, first.model.aircraft.ritz.label, first.estimate, points
    )
