"""Finite-element cross-check (mdo.studies.fecheck, pyfe3d) against theory and the Ritz model."""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("pyfe3d")

from mdo.studies import fecheck  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

#: Leissa, Vibration of Plates (NASA SP-160): square plate clamped on one edge,
#: omega a^2 sqrt(rho h / D), nu = 0.3.
LEISSA_CFFF = (3.471, 8.507, 21.29, 27.20, 30.96)

SQUARE = """
name = "SQ"
title = "thin square cantilever plate"
units = "in-lbf-s"

[planform]
root_chord = {a}
tip_chord = {a}
semi_span = {a}
le_sweep_deg = 0.0

[materials.AL]
E1 = {E}
E2 = {E}
nu12 = {nu}
G12 = {G}
G13 = {G}
G23 = {G}
mass_density = {rho}

[[layers]]
material = "AL"
angle_deg = 0.0
thickness = {{ bernstein = [[{half}]] }}

[fuselage]
boundary = "clamped"

[reference]
material = "AL"
"""


def ritz(path: Path, terms: int) -> tuple[np.ndarray, float | None, float | None]:
    """Ritz elastic frequencies [Hz], flutter q and flutter frequency at n = terms."""
    from mdo.aeroelastic.analysis import analyse_flutter
    from mdo.problem import load_problem
    from mdo.structure.model import build_structural_model
    from mdo.structure.modes import free_vibration

    prob = load_problem(path, {"ritz.terms": terms})
    model = build_structural_model(prob.aircraft, prob.flight)
    freqs = np.asarray(free_vibration(model).frequencies_hz, dtype=float)
    if prob.aircraft.fuselage.boundary == "free":
        freqs = freqs[2:]
    result = analyse_flutter(model)
    return freqs, result.q_flutter, result.frequency_hz


def test_bernstein_field_is_the_bilinear_plane_and_its_slope() -> None:
    control = np.array([[2.0, 1.0], [0.5, 0.25]])  # rows root->tip, columns LE->TE
    xi = np.array([0.0, 1.0, 0.0, 1.0, 0.3])
    eta = np.array([0.0, 0.0, 1.0, 1.0, 0.6])
    t = fecheck.thickness_at(control, xi, eta)
    bilinear = (1 - eta) * ((1 - xi) * 2.0 + xi * 1.0) + eta * ((1 - xi) * 0.5 + xi * 0.25)
    np.testing.assert_allclose(t, bilinear, rtol=1e-14)
    slope = (1 - eta) * (1.0 - 2.0) + eta * (0.25 - 0.5)
    np.testing.assert_allclose(fecheck.thickness_dxi(control, xi, eta), slope, rtol=1e-14)


def test_richardson_recovers_a_quadratic_error_and_its_order() -> None:
    n = [8, 16, 24]
    ext = fecheck.richardson(n, [5.0 + 3.0 / k**2 for k in n])
    assert ext.value == pytest.approx(5.0, rel=1e-12)
    assert ext.order == pytest.approx(2.0, rel=1e-9)
    assert ext.error == pytest.approx(1.25 * 3.0 / 24**2 / 5.0, rel=1e-9)


def test_laminate_of_one_ply_has_the_fibre_angle_convention_of_the_ritz_model() -> None:
    fe = fecheck.require_pyfe3d()
    mat = SimpleNamespace(
        E1=2.1e7, E2=1.7e6, nu12=0.21, G12=6.5e5, G13=4.0e5, G23=3.0e5, density=2e-4
    )
    aircraft = SimpleNamespace(
        layers=[SimpleNamespace(material=mat, angle=math.radians(-10.0))],
        shear_correction=5.0 / 6.0,
        nonstructural_mass_per_area=1e-5,
    )
    geom = fecheck.Trapezoid(100.0, 100.0, 100.0, math.radians(40.0))  # midchord sweep 40 deg
    (theta,) = fecheck.fibre_angles_deg(aircraft, geom)
    assert theta == pytest.approx(90.0 - 40.0 + 10.0)
    h = 0.1  # one side; the plate is 0.2 thick
    prop = fecheck.shell_property(aircraft, [theta], np.array([h]), fe)
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
    den = 1.0 - mat.nu12**2 * mat.E2 / mat.E1
    q11, q22, q12, q66 = mat.E1 / den, mat.E2 / den, mat.nu12 * mat.E2 / den, mat.G12
    q16 = (q11 - q12 - 2 * q66) * c**3 * s + (q12 - q22 + 2 * q66) * c * s**3
    assert prop.D16 == pytest.approx(q16 * (2 * h) ** 3 / 12.0, rel=1e-10)
    assert prop.A44 == pytest.approx(5 / 6 * (mat.G23 * c * c + mat.G13 * s * s) * 2 * h, rel=1e-10)
    assert prop.A55 == pytest.approx(5 / 6 * (mat.G23 * s * s + mat.G13 * c * c) * 2 * h, rel=1e-10)
    assert prop.intrho == pytest.approx(2 * h * mat.density + 1e-5, rel=1e-12)
    assert prop.intrhoz2 == 0.0
    assert abs(prop.B11) < 1e-9 * abs(prop.A11)


def test_thin_square_cantilever_matches_leissa(tmp_path: Path) -> None:
    a, h, E, nu, rho = 10.0, 0.1, 1.0e7, 0.3, 2.5e-4
    path = tmp_path / "square.toml"
    G = E / (2 * (1 + nu))
    path.write_text(SQUARE.format(a=a, E=E, nu=nu, G=G, rho=rho, half=h / 2))
    check = fecheck.fe_check(path, meshes=(8, 16, 24), modes=5)
    D = E * h**3 / (12 * (1 - nu * nu))
    scale = 2 * math.pi * a * a * math.sqrt(rho * h / D)
    lam = np.array(check.frequencies_hz) * scale
    np.testing.assert_allclose(lam, LEISSA_CFFF, rtol=0.01)
    assert check.q_flutter is None  # no [flight] section
    assert max(check.frequency_errors) < 0.01


@pytest.fixture(scope="module")
def or1() -> tuple[fecheck.FECheck, tuple[np.ndarray, float | None, float | None]]:
    path = PROBLEMS / "or1.toml"
    return fecheck.fe_check(path), ritz(path, 60)


def test_or1_free_fe_is_converged(or1) -> None:
    check, _ = or1
    assert check.boundary == "free"
    assert len(check.frequencies_hz) == 6
    assert max(check.frequency_errors) < 3e-3
    assert check.q_flutter_error < 3e-3
    assert [m.elements for m in check.meshes] == sorted(m.elements for m in check.meshes)
    # the modal truncation of the FE q: the finest mesh on twice the basis modes
    # (measured 1e-5 on OR1; 0.2 % on an AN1 variant that flutters above its sixth mode)
    finest = check.meshes[-1]
    assert finest.q_flutter_more_modes is not None and check.meshes[0].q_flutter_more_modes is None
    truncation = abs(finest.q_flutter_more_modes / finest.q_flutter - 1.0)
    assert check.q_flutter_truncation == truncation < 1e-4
    assert check.q_flutter_error >= truncation


def test_or1_free_fe_matches_ritz_n60(or1) -> None:
    check, (f_ritz, q_ritz, fq_ritz) = or1
    np.testing.assert_allclose(check.frequencies_hz, f_ritz[:6], rtol=5e-3)
    assert check.q_flutter == pytest.approx(q_ritz, rel=5e-3)
    assert check.flutter_frequency_hz == pytest.approx(fq_ritz, rel=5e-3)


def test_or1_table_and_json(or1) -> None:
    check, (f_ritz, q_ritz, fq_ritz) = or1
    table = fecheck.fe_check_table(check, np.r_[0.0, 0.0, f_ritz], q_ritz, fq_ritz, ritz_terms=60)
    assert "q flutter" in table and "Ritz (n=60)" in table
    first = next(line for line in table.splitlines() if line.startswith("f1 [Hz]"))
    assert f"{f_ritz[0]:.6g}" in first  # rigid-body zeros dropped
    data = json.loads(json.dumps(check.to_dict(), allow_nan=False))
    assert data["meshes"][-1]["elements"] == check.meshes[-1].elements


def test_clamped_swept_or1_matches_ritz() -> None:
    path = PROBLEMS / "paper" / "or1_forward_clamped.toml"
    check = fecheck.fe_check(path, meshes=(10, 20, 30), modes=4)
    f_ritz, q_ritz, _ = ritz(path, 40)
    assert check.boundary == "clamped"
    np.testing.assert_allclose(check.frequencies_hz, f_ritz[:4], rtol=1e-2)
    assert check.q_flutter == pytest.approx(q_ritz, rel=1e-2)


def test_rigid_body_reference_point_changes_nothing() -> None:
    path = PROBLEMS / "or1.toml"
    centre = fecheck.fe_check(path, meshes=(6,), modes=4)
    other = fecheck.fe_check(
        path, meshes=(6,), modes=4, overrides={"fuselage.reference_point": 80.0}
    )
    np.testing.assert_allclose(other.frequencies_hz, centre.frequencies_hz, rtol=1e-9)
    assert other.q_flutter == pytest.approx(centre.q_flutter, rel=1e-8)


def test_missing_library_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyfe3d", None)
    with pytest.raises(ImportError, match=r'pip install -e "\.\[fe\]"') as info:
        fecheck.fe_check(PROBLEMS / "or1.toml", meshes=(4,))
    assert isinstance(info.value, fecheck.FELibraryMissing)


def test_check_command_names_the_level_of_each_ritz_value(capsys, monkeypatch) -> None:
    """OR1's frequencies and flutter q come from different levels (8x10 and 12x15 since
    the ninth session's error estimate): the text and the JSON name both."""
    from mdo.cli import main

    # the FE flutter sweep on 20 points (test_fuzz_inputs does the same)
    monkeypatch.setattr(
        fecheck, "flutter_onset", functools.partial(fecheck.flutter_onset, points=20)
    )
    path = str(PROBLEMS / "or1.toml")
    assert main(["check", path, "--meshes", "6,8,10"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert main(["check", path, "--meshes", "6,8,10", "--json"]) == 0
    ritz = json.loads(capsys.readouterr().out)["ritz"]
    assert ritz["level"] != ritz["flutter_level"]
    assert f"frequencies on {ritz['level']} " in last
    assert f"flutter on {ritz['flutter_level']} " in last
