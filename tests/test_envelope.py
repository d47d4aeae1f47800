"""The ICAO atmosphere, unit conversions, matched-point flutter and ``mdo envelope``.

Published values: ICAO, *Manual of the ICAO Standard Atmosphere*, Doc 7488/3
(1993), Table 5 (geopotential altitude; identical to the U.S. Standard
Atmosphere 1976 below 32 km): sea level rho = 1.225 kg/m^3, a = 340.294 m/s,
p = 101325 Pa; 11 000 m rho = 0.36392 kg/m^3, a = 295.07 m/s, p = 22632 Pa.
The flutter analyses run on a coarse fixed level (``COARSE``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS

from mdo.aeroelastic import atmosphere as atm
from mdo.aeroelastic.aerodynamics import Flight
from mdo.aeroelastic.analysis import analyse_flutter
from mdo.aeroelastic.envelope import (
    EVERYWHERE,
    MATCHED,
    NO_FLUTTER,
    SEARCH_FACTOR,
    analyse_envelope,
    atmosphere_q,
    constant_q_mach,
    eas,
    eas_limit,
    eas_q,
)
from mdo.cli import EXIT_INPUT, EXIT_NOT_CONVERGED, main
from mdo.problem import Problem, ProblemError, load_problem
from mdo.structure.model import build_structural_model
from mdo.units import UNIT_SYSTEMS

SHIPPED = PROBLEMS / "or1_envelope.toml"
COARSE = {"ritz.terms": 20, "ritz.basis": "legendre"}
INCH = UNIT_SYSTEMS["in-lbf-s"]
FOOT = 0.3048


def coarse(**envelope: object) -> Problem:
    """The shipped envelope problem on the coarse level, with [envelope] values replaced."""
    return load_problem(SHIPPED, {**COARSE, **{f"envelope.{k}": v for k, v in envelope.items()}})


# ------------------------------------------------------------------ atmosphere and units


@pytest.mark.parametrize(
    ("h", "rho", "a", "p"),
    [(0.0, 1.225, 340.294, 101325.0), (11000.0, 0.36392, 295.07, 22632.0)],
)
def test_atmosphere_matches_the_icao_tables(h: float, rho: float, a: float, p: float) -> None:
    assert atm.density(h) == pytest.approx(rho, rel=2e-5)
    assert atm.speed_of_sound(h) == pytest.approx(a, abs=0.006)
    assert atm.pressure(h) == pytest.approx(p, rel=2e-5)


def test_atmosphere_takes_arrays_and_returns_floats_for_scalars() -> None:
    h = np.array([0.0, 11000.0, 20000.0])
    rho = atm.density(h)
    assert rho.shape == (3,) and np.all(np.diff(rho) < 0.0)
    assert isinstance(atm.speed_of_sound(5000.0), float)
    # rho a^2 = kappa p: the dynamic pressure is kappa p M^2 / 2
    assert atm.dynamic_pressure(2.0, 11000.0) == pytest.approx(0.5 * 1.4 * 22632.0 * 4, rel=2e-5)


def test_unit_conversions() -> None:
    si = UNIT_SYSTEMS["SI"]
    assert atm.density_in(si, 1.225) == 1.225 and atm.pressure_in(si, 5.0) == 5.0
    # sea level in lbf, in, s: 1.1463e-7 lbf s^2/in^4, 14.696 psi, 13397 in/s (problems/or1.toml)
    assert atm.density_in(INCH, atm.RHO_0) == pytest.approx(1.14627e-7, rel=1e-5)
    assert atm.pressure_in(INCH, 101325.0) == pytest.approx(14.69595, rel=1e-6)
    assert atm.speed_in(INCH, 340.294) == pytest.approx(13397.4, rel=1e-5)
    assert atm.speed_unit("kt", INCH) == pytest.approx(1852.0 / 3600.0 / 0.0254)
    assert atm.speed_unit("kt", si) == pytest.approx(0.514444, rel=1e-6)
    assert atm.ALTITUDE_UNITS["ft"] == FOOT
    # the in-lbf-s system's g is 9.80665 m/s^2 in inches (386.088, rounded in mdo.units)
    assert atm.speed_in(INCH, 9.80665) == pytest.approx(INCH.g, rel=2e-6)


def test_eas_and_the_dive_line() -> None:
    # at sea level EAS is the true airspeed
    a0 = atm.speed_in(INCH, atm.speed_of_sound(0.0))
    assert eas(atmosphere_q(2.0, 0.0, INCH), INCH) == pytest.approx(2.0 * a0, rel=1e-7)
    # a dive EAS line is a line of constant q = rho_0 EAS^2 / 2
    v_dive = 1000.0 * atm.speed_unit("kt", INCH)
    h = np.linspace(0.0, 18000.0, 7)
    mach = constant_q_mach(eas_q(v_dive, INCH), h, INCH)
    assert np.all(np.diff(mach) > 0.0)
    for m, hh in zip(mach, h, strict=True):
        assert eas(atmosphere_q(m, hh, INCH), INCH) == pytest.approx(v_dive, rel=1e-12)
    # a 15 % margin in EAS is 1.15^2 = 1.3225 in q
    assert eas(1.3225 * eas_q(v_dive, INCH), INCH) == pytest.approx(1.15 * v_dive, rel=1e-12)


# ------------------------------------------------------------------ [envelope] input


def test_shipped_envelope_problem() -> None:
    problem = load_problem(SHIPPED)
    env = problem.envelope
    assert env is not None and env.altitude_unit == "ft" and env.eas_unit == "kt"
    assert env.altitude_max == pytest.approx(60000.0 * FOOT)
    assert env.margin == 0.15 and env.mach == tuple(sorted(env.mach))
    assert not problem.warnings
    # [flight] is the one of problems/or1.toml, unchanged; or1 itself has no envelope
    assert problem.flight == load_problem(PROBLEMS / "or1.toml").flight
    assert load_problem(PROBLEMS / "or1.toml").envelope is None


@pytest.mark.parametrize(
    ("key", "value", "field", "reason"),
    [
        ("envelope.mach", [], "envelope.mach", "at least 1 item"),
        ("envelope.mach", [2.0, 1.8], "envelope.mach", "strictly increasing"),
        ("envelope.mach", [2.0, 0.8], "envelope.mach[2]", "greater than 1"),
        ("envelope.altitude_min", 60000.0, "envelope.altitude_max", "above altitude_min"),
        ("envelope.altitude_max", 1.0e6, "envelope.altitude_max", "ICAO standard atmosphere"),
        ("envelope.dive_eas", -700.0, "envelope.dive_eas", "greater than 0"),
        ("envelope.dive_eas_unit", "mph", "envelope.dive_eas_unit", "'kt'"),
        ("envelope.margin", -0.1, "envelope.margin", "greater than or equal to 0"),
        ("envelope.dive_speed", 700.0, "envelope.dive_speed", "not permitted"),
    ],
)
def test_bad_envelope_names_the_field(key: str, value: object, field: str, reason: str) -> None:
    with pytest.raises(ProblemError) as info:
        load_problem(SHIPPED, {key: value})
    assert info.value.field == field and reason in info.value.reason


def test_mach_outside_piston_theory_warns() -> None:
    (warning,) = load_problem(SHIPPED, {"envelope.mach": [1.2, 2.0]}).warnings
    assert "envelope.mach[1] = 1.2" in warning and "piston theory" in warning


def test_envelope_without_flight_section_uses_the_piston_defaults(tmp_path: Path) -> None:
    text = SHIPPED.read_text(encoding="utf-8")
    start, end = text.index("[flight]"), text.index("[envelope]")
    path = tmp_path / "or1_envelope.toml"
    path.write_text(text[:start] + text[end:], encoding="utf-8")
    problem = load_problem(path)
    assert problem.flight is None
    env = problem.envelope
    assert (env.gamma, env.thickness_term, env.q_points) == (1.4, True, 11)


# ------------------------------------------------------------------ matched points


def test_matched_point_is_consistent() -> None:
    """At h_F an independent flutter search at U = M a(h_F) finds q_F = q_atm(M, h_F)."""
    problem = coarse(mach=[6.0])
    res = analyse_envelope(problem)
    (p,) = res.points
    assert p.status == MATCHED and p.mechanism == "bending-torsion"
    h = p.altitude * FOOT
    assert 0.0 < h < problem.envelope.altitude_max
    q_atm = atmosphere_q(6.0, h, INCH)
    u = 6.0 * atm.speed_in(INCH, atm.speed_of_sound(h))
    flight = Flight(6.0, u, 1.4, True, 2.0 * q_atm, 11)
    alone = analyse_flutter(build_structural_model(problem.aircraft, flight))
    assert alone.q_flutter == pytest.approx(q_atm, rel=1e-6)
    assert p.q_flutter == pytest.approx(q_atm, rel=1e-6)
    assert p.airspeed == pytest.approx(u, rel=1e-12)
    # margin arithmetic: EAS_F / min(dive EAS, EAS at altitude_min) - 1, in knots
    kt = atm.speed_unit("kt", INCH)
    v_f = math.sqrt(2.0 * q_atm / atm.density_in(INCH, atm.RHO_0))
    limit = min(2800.0 * kt, 6.0 * atm.speed_in(INCH, atm.speed_of_sound(0.0)))
    assert p.flutter_eas == pytest.approx(v_f / kt, rel=1e-6)
    assert p.eas_limit == pytest.approx(limit / kt, rel=1e-12)
    assert p.eas_limit == pytest.approx(2800.0)  # the dive line is inside the band at Mach 6
    assert p.margin == pytest.approx(v_f / limit - 1.0, rel=1e-6)
    assert p.has_margin == (p.margin >= 0.15)
    assert 0.0 < p.dive_altitude * FOOT < problem.envelope.altitude_max
    record = json.loads(json.dumps(res.to_dict()))
    assert record["points"][0]["altitude"] == pytest.approx(p.altitude)
    assert record["level"] == "legendre n=20"
    assert record["lacking"] == ([] if p.has_margin else [6.0])


def test_no_flutter_in_the_envelope_and_flutters_everywhere() -> None:
    # Mach 2: stable at sea level, so the matched point is below altitude_min
    (low,) = analyse_envelope(coarse(mach=[2.0])).points
    assert low.status == NO_FLUTTER and low.altitude == 0.0
    assert low.q_flutter > low.q_atmosphere
    # the floor limits the EAS at Mach 2 (2 a_0 < 2800 kt): margin against it
    floor = eas(atmosphere_q(2.0, 0.0, INCH), INCH) / atm.speed_unit("kt", INCH)
    assert low.eas_limit == pytest.approx(floor) and low.dive_altitude is None
    assert low.margin == pytest.approx(low.flutter_eas / floor - 1.0, rel=1e-12)
    # Mach 6 flutters near 6400 ft: a band of 0-3000 ft is unstable at both ends ...
    (high,) = analyse_envelope(coarse(mach=[6.0], altitude_max=3000.0)).points
    assert high.status == EVERYWHERE and high.altitude == 3000.0
    assert high.q_flutter < high.q_atmosphere
    # ... but above the dive EAS everywhere (the dive line is near 18000 ft): outside the
    # envelope, so the margin is against the dive EAS and there is one
    assert high.dive_altitude is None and "outside the envelope" in high.notes[-1]
    assert high.eas_limit == pytest.approx(2800.0) and high.has_margin
    # with a dive EAS above the sea-level EAS of Mach 6 the band is in the envelope
    (fast,) = analyse_envelope(coarse(mach=[6.0], altitude_max=3000.0, dive_eas=5000.0)).points
    assert fast.status == EVERYWHERE and fast.eas_limit < 5000.0
    assert fast.margin < 0.0 and not fast.has_margin and not fast.notes


def test_no_flutter_up_to_the_search_gives_a_lower_bound() -> None:
    (p,) = analyse_envelope(coarse(mach=[1.6], altitude_min=40000.0)).points
    assert p.status == NO_FLUTTER and p.q_flutter is None and p.mechanism == "none"
    top = SEARCH_FACTOR * 1.15**2 * atmosphere_q(1.6, 40000.0 * FOOT, INCH)
    assert p.q_searched == pytest.approx(top, rel=1e-12)
    assert p.margin >= 2.0 * 1.15 - 1.0 - 1e-12 and p.has_margin
    assert p.to_dict()["margin_is_lower_bound"]


def test_eas_limit_is_the_dive_line_or_the_floor() -> None:
    env = coarse().envelope
    kt = atm.speed_unit("kt", INCH)
    a0 = atm.speed_in(INCH, atm.speed_of_sound(0.0))
    assert eas_limit(env, 2.0, INCH) == pytest.approx(2.0 * a0)  # floor: 1323 kt < 2800
    assert eas_limit(env, 6.0, INCH) == pytest.approx(2800.0 * kt)  # dive line


# ------------------------------------------------------------------ command line


def _file(tmp_path: Path, mach: list[float]) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    line = next(s for s in text.splitlines() if s.startswith("mach = ["))
    path = tmp_path / "or1_envelope.toml"
    path.write_text(text.replace(line, f"mach = {mach}"), encoding="utf-8")
    return path


def test_cli_exit_0_with_margin(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _file(tmp_path, [2.0, 3.0])
    args = ["envelope", str(path), "--terms", "20", "--basis", "legendre", "--json"]
    assert main([*args, "--out", str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["name"] == "OR1_envelope" and out["has_margin"] and out["lacking"] == []
    assert [p["mach"] for p in out["points"]] == [2.0, 3.0]
    assert all(p["status"] == NO_FLUTTER for p in out["points"])
    assert (tmp_path / "out" / "envelope.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "out" / "envelope.json").read_text())["points"]


def test_cli_exit_4_without_margin(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _file(tmp_path, [2.0, 4.0])
    args = ["envelope", str(path), "--terms", "20", "--basis", "legendre", "--no-plots"]
    assert main(args) == EXIT_NOT_CONVERGED
    captured = capsys.readouterr()
    assert "LACKS MARGIN" in captured.out and "Mach" in captured.out
    # the coarse level also warns about its discretisation error
    (line,) = [s for s in captured.err.splitlines() if not s.startswith("warning: ")]
    assert line.startswith(f"error: {path}: ") and "Mach 4 " in line and "Mach 2 " not in line


def test_cli_input_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["envelope", str(PROBLEMS / "or1.toml"), "--no-plots"]) == EXIT_INPUT
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "envelope" in line and "required" in line
    bad = _file(tmp_path, [])
    assert main(["envelope", str(bad), "--no-plots"]) == EXIT_INPUT
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {bad}: envelope.mach: ")


def test_a_statically_unstable_aircraft_lacks_the_margin_everywhere_and_is_told_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The mass centre moved aft of the neutral point: every Mach number's first onset is
    the rigid pitch divergence at q = 0 (margin -100 %), and the error line says why."""
    path = _file(tmp_path, [2.0, 4.0])
    text = path.read_text(encoding="utf-8")
    line = next(s for s in text.splitlines() if s.startswith("cg_root_chord_fraction"))
    path.write_text(text.replace(line, "cg_root_chord_fraction = 0.6"), encoding="utf-8")
    args = ["envelope", str(path), "--terms", "20", "--basis", "legendre", "--no-plots"]
    assert main(args) == EXIT_NOT_CONVERGED
    captured = capsys.readouterr()
    assert captured.out.count("divergence (rigid pitch") == 2
    (line,) = [s for s in captured.err.splitlines() if s.startswith("error:")]
    assert "Mach 2 (-100.0 %), Mach 4 (-100.0 %)" in line
    assert "statically unstable" in line and "fuselage.cg_root_chord_fraction" in line
