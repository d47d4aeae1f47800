"""Least weight with the flutter margin over a flight envelope (``design.envelope_margin``,
docs/envelope.md and docs/optimization.md): the requirement at each Mach number, the
multi-condition damping constraint and its gradient, and the matched-point check of the
optimum."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import COARSE
from test_optimize import _richardson_along

import mdo.optimization.optimize as mo
from mdo.aeroelastic.envelope import atmosphere_q, margin_points
from mdo.problem import ProblemError, load_problem, problem_from_data
from mdo.run import prepare, solve
from mdo.units import UNIT_SYSTEMS

FILE = Path(__file__).resolve().parents[1] / "problems" / "or1_envelope_min_weight.toml"
QUIET = {**COARSE, "design.ipopt.print_level": 0}

#: 1 kt [m/s], 1 psi [Pa], ICAO sea-level density [kg/m^3] (exact or tabulated values).
KNOT, PSI, RHO_0 = 1852.0 / 3600.0, 4.4482216152605 / 0.0254**2, 1.225


@pytest.fixture(scope="module")
def job():
    return prepare(FILE, QUIET)


@pytest.fixture(scope="module")
def solved(job):
    return solve(job)


def test_the_requirement_is_the_margin_on_the_dive_eas_at_each_mach_number() -> None:
    """450 KEAS dive line above the band's floor at Mach 1.6-2.5: q_required is
    1.15^2 rho_0 EAS_D^2 / 2 (in psi, from SI by hand) at every Mach number, checked at
    the airspeed of the altitude where the atmosphere flies at it."""
    problem = load_problem(FILE)
    units = UNIT_SYSTEMS["in-lbf-s"]
    q_hand = 1.15**2 * 0.5 * RHO_0 * (450.0 * KNOT) ** 2 / PSI
    points = margin_points(problem.envelope, units)
    assert [pt.mach for pt in points] == [1.6, 2.0, 2.5]
    for pt in points:
        assert pt.q_required == pytest.approx(q_hand, rel=1e-9)
        assert 0.0 < pt.altitude < problem.envelope.altitude_max
        assert atmosphere_q(pt.mach, pt.altitude, units) == pytest.approx(q_hand, rel=1e-7)
        assert pt.flight.mach == pt.mach


def test_a_sea_level_limited_mach_number_is_checked_at_the_band_floor() -> None:
    """With a dive EAS above the sea-level EAS at Mach 1.6, the limit is the sea-level q
    and the enlarged point lies below the band: the band's floor is used."""
    problem = load_problem(FILE, {"envelope.dive_eas": 2000.0})
    units = UNIT_SYSTEMS["in-lbf-s"]
    pt = margin_points(problem.envelope, units)[0]
    assert pt.altitude == problem.envelope.altitude_min
    assert pt.q_required == pytest.approx(1.15**2 * atmosphere_q(1.6, 0.0, units), rel=1e-12)


def _without_envelope(data: dict) -> None:
    del data["envelope"]


def _with(**design):
    return lambda data: data["design"].update(design)


@pytest.mark.parametrize(
    "edit, field, words",
    [
        (_without_envelope, "design.envelope_margin", "needs an [envelope] section"),
        (_with(q_required=6.0), "design", "not several"),
        (_with(solver="scp"), "design", "solver = 'ipopt' only"),
        (
            _with(objective="max-flutter", weight_budget=900.0),
            "design",
            "envelope_margin belongs to objective = 'min-weight'",
        ),
    ],
)
def test_bad_envelope_requirements_name_the_field(edit, field, words) -> None:
    data = tomllib.loads(FILE.read_text(encoding="utf-8"))
    edit(data)
    with pytest.raises(ProblemError) as err:
        problem_from_data(data, FILE)
    assert err.value.field == field
    assert words in str(err.value)


def test_one_damping_block_per_mach_number_with_exact_gradients(job) -> None:
    """The NLP stacks one damping constraint per Mach number, each at its own flight
    condition (they differ), and its Jacobian through the CasADi graph matches central
    differences along three random directions (relative 1e-6)."""
    model, space, spec = job.model, job.space, job.spec
    start = mo._start(model, space, spec, None)
    nlp = mo._nlp(model, space, spec, start)
    z, g = nlp.problem["x"], nlp.problem["g"]
    f = ca.Function("g", [z], [g])
    jac = ca.Function("J", [z], [ca.jacobian(g, z)])
    z0 = np.asarray(nlp.bounds["x0"], dtype=float)
    k = len(spec.bound())
    g0 = np.asarray(f(z0)).ravel()
    assert g0.size == 3 * k  # min-weight: the damping blocks only
    blocks = g0.reshape(3, k)
    assert not np.allclose(blocks[0], blocks[1]) and not np.allclose(blocks[1], blocks[2])
    J = np.asarray(jac(z0))
    rng = np.random.default_rng(11)
    for _ in range(3):
        d = rng.standard_normal(z0.size)
        fd = _richardson_along(lambda w: np.asarray(f(w)).ravel(), z0, d, 1e-4)
        assert J @ d == pytest.approx(fd, rel=1e-6, abs=1e-6 * np.abs(fd).max())


def test_the_optimum_has_the_margin_at_every_mach_number(job, solved) -> None:
    """Converged and confirmed on the finer level; every Mach number flutter-free up to its
    q_required, Mach 1.6 (the start lacks the margin there) at it; the matched points of
    ``mdo envelope``'s analysis give at least 15 % everywhere and 15 % at Mach 1.6."""
    _, res = solved
    assert res.status == "converged", res.reason
    assert res.finer is not None and res.finer.ok
    assert [c.label for c in res.per_condition] == ["Mach 1.6", "Mach 2", "Mach 2.5"]
    assert all(c.ok for c in res.per_condition)
    first = res.per_condition[0]
    assert first.flutter.q_flutter == pytest.approx(first.q_required, rel=1e-4)
    assert res.baseline.q_flutter < first.q_required  # the start design lacks the margin
    assert [pt.mach for pt in res.envelope] == [1.6, 2.0, 2.5]
    assert all(pt.has_margin for pt in res.envelope)
    assert res.envelope[0].margin == pytest.approx(0.15, abs=1e-4)
    assert res.envelope[1].margin > 0.2 and res.envelope[2].margin > res.envelope[1].margin
    assert any(a.startswith("damping[Mach 1.6,") for a in res.active)


def test_the_matched_point_check_fails_a_design_sized_for_less(job) -> None:
    """Sized for 90 % of each required q, the optimum passes its own (weakened) damping
    constraints, and the matched-point analysis of ``solve`` reports it failed: Mach 1.6
    lacks the 15 % margin."""
    weak = dataclasses.replace(
        job.spec,
        conditions=tuple(
            dataclasses.replace(c, q_required=0.9 * c.q_required) for c in job.spec.conditions
        ),
    )
    _, res = solve(dataclasses.replace(job, spec=weak))
    assert all(c.ok for c in res.per_condition)
    assert res.status == "failed"
    assert res.reason.startswith("envelope: Mach 1.6 has an EAS margin of +9.")
    assert not res.envelope[0].has_margin


def test_the_report_lists_every_condition_and_margin(job, solved, tmp_path) -> None:
    from mdo.run import report, write_results

    model, res = solved
    s = write_results(dataclasses.replace(job, model=model), res, tmp_path / "out")
    text = report(s)
    assert s["nlp_flutter_bound"] is None
    assert [c["label"] for c in s["conditions"]] == ["Mach 1.6", "Mach 2", "Mach 2.5"]
    assert "    Mach 1.6: matched, EAS margin +15.00 % (required 15 %)" in text
    assert "LACKS MARGIN" not in text
    assert (tmp_path / "out" / "envelope.png").is_file()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["tradeoff", str(FILE), "--q-required", "5:6:2"], "a trade-off varies one required q"),
        (["allocate", str(FILE)], "differentiates the flutter q at one flight condition"),
    ],
)
def test_commands_of_one_flight_condition_reject_an_envelope_requirement(
    argv, words, tmp_path, capsys
) -> None:
    from mdo.cli import main

    code = main([*argv, "--out", str(tmp_path / "out"), "--terms", "20"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"error: {FILE}: design.envelope_margin: ") and words in err
