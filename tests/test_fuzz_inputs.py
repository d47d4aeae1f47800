"""Property-based: malformed and non-physical problem files are always rejected cleanly.

Every generated file breaks the shipped OR1 optimization problem in one way
(wrong type, missing or unknown key, NaN or infinite number, non-physical
value, bounds that exclude every design, a budget below the minimum gauge).
``mdo run`` must exit with status 2 and one line naming the file and the
field, write no results and print no traceback.
"""

from __future__ import annotations

import copy
import functools
import math
import tomllib

import pytest
from conftest import PROBLEMS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_problem_errors import toml_dumps

import mdo.aeroelastic.flutter as flutter
import mdo.studies.fecheck as fecheck
from mdo.cli import main

BASE = tomllib.loads((PROBLEMS / "or1_tailoring.toml").read_text())

#: (path, kind): kind says which values are invalid there.
POSITIVE = [
    ("planform.wing_area", "positive"),
    ("planform.aspect_ratio", "positive"),
    ("planform.taper_ratio", "positive"),
    ("materials.GE.E1", "positive"),
    ("materials.GE.E2", "positive"),
    ("materials.GE.G12", "positive"),
    ("materials.GE.G13", "positive"),
    ("materials.C.G23", "positive"),
    ("materials.GE.weight_density", "positive"),
    ("layers.0.thickness.root_le", "positive"),
    ("layers.4.thickness.tip_le", "positive"),
    ("fuselage.nonwing_weight", "positive"),
    ("fuselage.pitch_inertia", "positive"),
    ("flight.speed_of_sound", "positive"),
    ("flight.lambda_a_max", "positive"),
    ("shear_correction", "positive"),
]
FINITE = [
    ("layers.2.angle_deg", "finite"),
    ("fuselage.cg_root_chord_fraction", "finite"),
    ("planform.midchord_sweep_deg", "finite"),
    ("materials.GE.nu12", "finite"),
]
INTEGER = [("ritz.terms", "int"), ("flight.q_points", "int"), ("design.damping.levels", "int")]
REQUIRED = [
    "name",
    "units",
    "planform",
    "materials",
    "layers",
    "fuselage",
    "reference",
    "planform.wing_area",
    "materials.GE.E1",
    "layers.3.material",
    "fuselage.boundary",
    "flight.mach",
    "design.objective",
    "design.variables",
    "reference.material",
]
TABLES = [
    "",
    "planform",
    "materials.GE",
    "layers.1",
    "layers.4.thickness",
    "fuselage",
    "nonstructural",
    "ritz",
    "flight",
    "design",
    "design.damping",
]

printable = st.characters(min_codepoint=32, max_codepoint=126)
junk = st.one_of(
    st.text(printable, max_size=5),
    st.booleans(),
    st.lists(st.integers(), max_size=2),
    st.dictionaries(st.text(printable, min_size=1, max_size=3), st.integers(), max_size=1),
)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])


def _node(data, path: str):
    parent = data
    parts = path.split(".") if path else []
    for p in parts[:-1]:
        parent = parent[int(p)] if isinstance(parent, list) else parent[p]
    return parent, (
        int(parts[-1]) if parts and isinstance(parent, list) else parts[-1] if parts else None
    )


def _changes(a, b, where: str = "") -> list[str]:
    """Paths where two parsed documents differ (for failure messages)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [
            c
            for k in sorted(set(a) | set(b), key=str)
            for c in _changes(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{where}.{k}")
        ]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [
            c
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for c in _changes(x, y, f"{where}[{i}]")
        ]
    return [] if a == b or (a != a and b != b) else [f"{where}: {a!r} -> {b!r}"]


@st.composite
def broken_problem(draw) -> dict:
    data = copy.deepcopy(BASE)
    kind = draw(st.sampled_from(["numeric", "missing", "unknown", "physics", "design"]))
    if kind == "numeric":
        path, rule = draw(st.sampled_from(POSITIVE + FINITE + INTEGER))
        parent, key = _node(data, path)
        bad = {
            "positive": st.one_of(non_finite, st.floats(max_value=0.0, allow_nan=False), junk),
            "finite": st.one_of(non_finite, junk),
            "int": st.one_of(st.floats(allow_nan=True), junk, st.integers(max_value=1)),
        }
        parent[key] = draw(bad[rule])
    elif kind == "missing":
        parent, key = _node(data, draw(st.sampled_from(REQUIRED)))
        del parent[key]
    elif kind == "unknown":
        parent, key = _node(data, draw(st.sampled_from(TABLES)))
        table = parent[key] if key is not None else parent
        table[draw(st.sampled_from(["typo", "E_1", "thicknes", "Mach", "extra"]))] = 1.0
    elif kind == "physics":
        choice = draw(st.sampled_from(["nu", "taper", "plane", "layers", "boundary"]))
        if choice == "nu":  # nu12 * nu21 >= 1
            data["materials"]["GE"]["nu12"] = draw(st.floats(min_value=3.52, max_value=1e3))
        elif choice == "taper":
            data["planform"]["taper_ratio"] = -draw(st.floats(min_value=0.0, max_value=10.0))
        elif choice == "plane":  # the plane is negative at the tip trailing edge
            data["layers"][0]["thickness"] = {"root_le": 1.0, "root_te": 0.01, "tip_le": 0.01}
        elif choice == "layers":
            data["design"]["variables"][0]["layers"] = [draw(st.integers(6, 40))]
        else:
            data["fuselage"]["boundary"] = draw(st.sampled_from(["fixed", "Free", ""]))
    else:
        choice = draw(st.sampled_from(["bounds", "budget", "ipopt"]))
        var = data["design"]["variables"][0]
        if choice == "bounds":  # lower >= upper excludes every design
            var["lower"] = draw(st.floats(min_value=0.01, max_value=1.0))
            var["upper"] = var["lower"] * draw(st.floats(min_value=0.0, max_value=1.0))
        elif choice == "budget":  # below the weight at the minimum gauge (0.791 of nominal)
            data["design"]["weight_budget_ratio"] = draw(st.floats(min_value=1e-3, max_value=0.78))
        else:
            data["design"]["ipopt"] = {draw(st.sampled_from(["maxiter", "tolerance", "x"])): 1}
    return data


#: 200 files: each of the five kinds of damage about 40 times (500 took 37 s of the suite).
@settings(
    max_examples=200,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=broken_problem())
def test_broken_problem_files_are_rejected_in_one_line(data, tmp_path_factory, capsys) -> None:
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / "broken.toml"
    path.write_text(toml_dumps(data))
    out = folder / "results"
    code = main(["run", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, (_changes(BASE, data), captured.err)
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), captured.err
    field = lines[0][len(f"error: {path}: ") :].split(": ", 1)[0]
    assert field and field != "(file)"
    assert "Traceback" not in captured.err + captured.out
    assert not out.exists()


#: Well-typed but extreme values: (path, value). Each must end with exit 0, 2, 3 or 4
#: and at most one error line, in every command, never with a traceback.
EXTREME = [
    ("layers.0.thickness.root_le", 1e5),
    ("layers.4.thickness.tip_le", 1e-9),
    ("planform.wing_area", 1e-300),
    ("planform.wing_area", 1e-12),
    ("planform.wing_area", 1e12),
    ("flight.speed_of_sound", 1e-300),
    ("shear_correction", 1e-300),
    ("shear_correction", 1e-20),
    ("flight.lambda_a_max", 1e-12),
    ("flight.mach", 1e6),
    ("materials.GE.E1", 1e29),
    ("materials.GE.weight_density", 1e-25),
    ("fuselage.pitch_inertia", 1e-25),
    ("ritz.quadrature", [4, 4]),
    ("design.ipopt.print_level", "loud"),
    ("design.ipopt.tol", "tight"),
]

#: Every command that analyses the problem, with its cheapest options.
COMMANDS = [
    ["modes", "--no-plots", "--json"],
    ["flutter", "--no-plots", "--json"],
    ["convergence"],
    ["allocate", "--json"],
    ["check", "--meshes", "6,8,10", "--json"],
    ["run", "--no-plots"],
]


#: Extremes whose flutter sweeps run to the solve limit (MAX_SOLVES: the first two, which
#: end with exit 3 "did not resolve the roots"; the test lowers the limit tenfold, the
#: same path at a tenth of the cost) or over nine decades of q (lambda_a_max = 1e15:
#: about 2000 solves, ~3 s a sweep): checked in ``mdo flutter`` only, to keep the suite
#: short.
SLOW_EXTREME = [
    ("flight.lambda_a_max", 1e15),
    ("layers.0.thickness", {"root_le": 1e4, "root_te": 1e4, "tip_le": 1e4}),
    ("flight.speed_of_sound", 1e-20),
]


@pytest.mark.parametrize(("path", "value"), SLOW_EXTREME, ids=[p for p, _ in SLOW_EXTREME])
def test_slow_extreme_values_end_in_one_line(path, value, tmp_path, capsys, monkeypatch) -> None:
    at_limit = path != "flight.lambda_a_max"  # the two that end at the solve limit
    if at_limit:
        monkeypatch.setattr(flutter, "MAX_SOLVES", flutter.MAX_SOLVES // 10)
    data = copy.deepcopy(BASE)
    data["ritz"] = {"terms": 20, "tolerance": 0.05}
    parent, key = _node(data, path)
    parent[key] = value
    problem = tmp_path / "extreme.toml"
    problem.write_text(toml_dumps(data))
    code = main(["flutter", str(problem), "--no-plots", "--json"])
    captured = capsys.readouterr()
    errors = [x for x in captured.err.splitlines() if x.startswith("error:")]
    assert code == (3 if at_limit else 0), captured.err
    assert "Traceback" not in captured.err + captured.out, captured.err
    assert len(errors) == (code != 0), captured.err
    assert not at_limit or "did not resolve the roots" in errors[0]


@pytest.mark.parametrize(("path", "value"), EXTREME, ids=[f"{p}={v}" for p, v in EXTREME])
def test_extreme_values_end_in_one_line_in_every_command(
    path, value, tmp_path, capsys, monkeypatch
) -> None:
    # mdo check's FE sweep on 20 points, not 200 (the same code path; 1.7 of the 2 s a
    # command took were its 600 eigen-solutions)
    monkeypatch.setattr(
        fecheck, "flutter_onset", functools.partial(fecheck.flutter_onset, points=20)
    )
    data = copy.deepcopy(BASE)
    data["ritz"] = {"terms": 20, "tolerance": 0.05}
    data["design"]["ipopt"] = {"max_iter": 3}
    parent, key = _node(data, path)
    parent[key] = value
    problem = tmp_path / "extreme.toml"
    problem.write_text(toml_dumps(data))
    for cmd in COMMANDS:
        out = [] if cmd[0] == "check" else ["--out", str(tmp_path / f"out_{cmd[0]}")]
        code = main([cmd[0], str(problem), *cmd[1:], *out])
        captured = capsys.readouterr()
        errors = [x for x in captured.err.splitlines() if x.startswith("error:")]
        assert code in (0, 2, 3, 4), (cmd, captured.err)
        assert "Traceback" not in captured.err + captured.out, (cmd, captured.err)
        assert len(errors) == (code != 0), (cmd, captured.err)
        if cmd[0] == "run" and code in (0, 4):  # --no-plots: the summary, and no plot
            written = {p.name for p in (tmp_path / "out_run").rglob("*")}
            assert "summary.json" in written and not any(n.endswith(".png") for n in written)
