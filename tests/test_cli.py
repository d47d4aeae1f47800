"""Command-line behaviour of ``mdo flutter``, ``mdo sweep`` and ``mdo convergence``."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from conftest import PROBLEMS

from mdo.cli import main, parse_setting_range, parse_terms


def test_flutter_json_has_the_documented_keys(capsys, tmp_path) -> None:
    assert main(["flutter", str(PROBLEMS / "is1.toml"), "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("q_flutter", "lambda_a", "frequency_hz", "mechanism", "crossings"):
        assert key in out
    assert out["mechanism"] in ("body-freedom", "bending-torsion", "divergence", "none")
    assert out["mechanism"] == "body-freedom"
    assert out["lambda_a"] == pytest.approx(
        out["q_flutter"] * out["crossings"][0]["lambda_a"] / out["crossings"][0]["q"]
    )
    assert [c["q"] for c in out["crossings"]] == sorted(c["q"] for c in out["crossings"])
    assert out["crossings"][0]["kind"] == "onset"
    for name in out["plots"]:
        assert (tmp_path / name.split("/")[-1]).stat().st_size > 10_000


def test_flutter_without_flight_section_is_a_clear_error(capsys, tmp_path) -> None:
    text = (PROBLEMS / "pl1.toml").read_text()
    cut = tmp_path / "noflight.toml"
    cut.write_text(text[: text.index("[flight]")])
    assert main(["flutter", str(cut)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flight" in err[0] and str(cut) in err[0]


def test_sweep_writes_table_and_plot(capsys, tmp_path) -> None:
    args = [
        "sweep",
        str(PROBLEMS / "or1.toml"),
        "--set",
        "layers[5].angle_deg=-10:10:3",
        "--terms",
        "80",  # a fixed level: three analyses a point instead of the six levels of auto
        "--out",
        str(tmp_path),
        "--json",
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["value"] for r in out["rows"]] == [-10.0, 0.0, 10.0]
    assert all(r["mechanism"] for r in out["rows"])
    lines = (tmp_path / "sweep_layers_5__angle_deg.csv").read_text().splitlines()
    assert len(lines) == 4
    assert out["plot"] == str(tmp_path / "sweep_layers_5__angle_deg.png")
    assert (tmp_path / "sweep_layers_5__angle_deg.png").stat().st_size > 10_000
    # the middle row is the nominal design
    nominal = main(["flutter", str(PROBLEMS / "or1.toml"), "--terms", "80", "--json", "--no-plots"])
    assert nominal == 0
    q0 = json.loads(capsys.readouterr().out)["q_flutter"]
    assert out["rows"][1]["q_flutter"] == pytest.approx(q0, rel=1e-9)


def test_sweep_of_an_unknown_key_is_a_clear_error(capsys) -> None:
    assert main(["sweep", str(PROBLEMS / "or1.toml"), "--set", "layers[9].angle_deg=0:1:2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "layers[9]" in err[0]


def test_range_and_terms_parsing() -> None:
    assert parse_terms("4,6,...,12") == [4, 6, 8, 10, 12]
    assert parse_terms("10,20") == [10, 20]
    assert parse_setting_range("ritz.terms=10:20:6") == ("ritz.terms", [10, 12, 14, 16, 18, 20])
    key, vals = parse_setting_range("layers[5].angle_deg=-20:20:5")
    assert key == "layers[5].angle_deg" and vals == [-20.0, -10.0, 0.0, 10.0, 20.0]
    for bad in ("x=1:2", "x=a:2:3", "=1:2:3", "x=1:2:0"):
        with pytest.raises(ValueError):
            parse_setting_range(bad)


def test_convergence_command(capsys, tmp_path) -> None:
    assert (
        main(
            [
                "convergence",
                str(PROBLEMS / "pl1.toml"),
                "--terms",
                "4,6,8",
                "--json",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    leg = out["omega"]["legendre"]
    assert len(leg) == 3 and all(not math.isnan(v) for v in leg[-1])
    assert (tmp_path / "convergence.png").exists()


def test_allocate_prints_a_table_and_spends_the_extra_weight(capsys, tmp_path) -> None:
    args = [
        "allocate",
        str(PROBLEMS / "or1_tailoring.toml"),
        "--terms",
        "20",
        "--extra",
        "5.0",
        "--json",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert sum(r["dweight"] for r in out["rows"]) == pytest.approx(5.0, rel=1e-5)
    assert out["predicted_dq"] > 0
    best = max(out["rows"], key=lambda r: r["dq_per_weight"])
    assert best["step"] > 0  # the best place per unit weight receives material
    assert (tmp_path / "allocation.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("command", "written"),
    [
        (["convergence", str(PROBLEMS / "pl1.toml"), "--terms", "4,6"], [".md"]),
        (["sweep", str(PROBLEMS / "or1.toml"), "--set", "layers[5].angle_deg=0:10:2"], [".csv"]),
        (["modes", str(PROBLEMS / "or1.toml")], []),
        (["flutter", str(PROBLEMS / "or1.toml")], []),
    ],
    ids=["convergence", "sweep", "modes", "flutter"],
)
def test_no_plots_writes_the_tables_and_no_plot(command, written, capsys, tmp_path) -> None:
    """--no-plots in the commands that draw (``mdo run``'s: test_fuzz_inputs; ``mdo
    tradeoff``'s: test_tradeoff; ``mdo envelope``'s: test_envelope)."""
    out = tmp_path / "out"
    level = [] if command[0] == "convergence" else ["--terms", "20"]
    for json_flag in ([], ["--json"]):
        assert main([*command, *level, "--out", str(out), "--no-plots", *json_flag]) == 0
        text = capsys.readouterr().out
        files = [p for p in out.glob("*") if p.name != ".mdo-results"]  # the folder's marker
        assert sorted(p.suffix for p in files) == written
        if json_flag and command[0] == "sweep":
            assert json.loads(text)["plot"] is None
        elif not json_flag:
            assert "plot:" not in text


#: Modules a plain analysis command never needs: the optimizer's convex solvers, the
#: plots, the distributed studies, and SciPy's optimizers (whose import alone takes a
#: quarter of a second: the branch assignment of the flutter search solves its
#: unambiguous steps without them).
HEAVY = ("cvxpy", "matplotlib", "dask", "tqdm", "scipy.optimize")

STARTUP_PROBE = """
import contextlib, io, json, sys
import mdo.cli
with contextlib.redirect_stdout(io.StringIO()):
    status = mdo.cli.main([sys.argv[1], sys.argv[2], "--json", "--no-plots"])
print(json.dumps([status, [m for m in sys.argv[3:] if m in sys.modules]]))
"""


@pytest.mark.parametrize("command", ["modes", "flutter"])
def test_analysis_commands_load_no_optional_heavy_module(command: str) -> None:
    """What keeps ``mdo modes|flutter --json --no-plots`` quick to start (issue 13 item 3;
    the time itself is measured by benchmarks/bench_startup.py)."""
    argv = [sys.executable, "-c", STARTUP_PROBE, command, str(PROBLEMS / "or1.toml"), *HEAVY]
    done = subprocess.run(argv, capture_output=True, text=True, check=True)
    assert json.loads(done.stdout) == [0, []]


def test_the_optimization_loads_matplotlib_only_to_plot() -> None:
    """``mdo.run`` (``mdo run --no-plots``, ``mdo.run_optimization``) imports the plots on
    first use: matplotlib alone is about 0.3 s of a process."""
    probe = "import sys, mdo.run; print('matplotlib' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["False"]


@pytest.mark.parametrize("command", ["run", "allocate", "tradeoff", "plies"])
def test_a_file_without_a_design_section_is_one_line_naming_it(command, capsys, tmp_path) -> None:
    """Every command that optimizes or differentiates the design (the message named
    ``mdo run`` whichever command it was)."""
    extra = ["--budgets", "900:1000:2"] if command == "tradeoff" else []
    path = str(PROBLEMS / "an1.toml")
    assert main([command, path, *extra, "--out", str(tmp_path / "out")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {path}: design: a [design] section is required: ")
    assert not (tmp_path / "out").exists()
