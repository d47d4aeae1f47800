"""`mdo tradeoff`: Dask equals serial, resumption after a kill, monotone curve, --force, errors."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from conftest import COARSE, PROBLEMS, ROOT

import mdo.studies.tradeoff as tr
from mdo.cli import main


def _coarse_copy() -> Path:
    """The shipped file at a fixed coarse level (``COARSE``), so that the command-line
    runs and the API runs of these tests solve the same problems quickly (written once,
    at import, so every test and every Dask worker sees the same file)."""
    text = (PROBLEMS / "or1_tailoring.toml").read_text()
    text = text.replace('terms = "auto"', f"terms = {COARSE['ritz.terms']}")
    text = text.replace("tolerance = 0.002", f"tolerance = {COARSE['ritz.tolerance']}")
    path = Path(tempfile.mkdtemp(prefix="mdo-tradeoff-")) / "or1_tailoring.toml"
    path.write_text(text)
    return path


FILE = _coarse_copy()


QUIET = {"design.ipopt.print_level": 0, **COARSE}
BUDGETS = [850.0, 925.0, 1000.0]  # lbf; the baseline laminate weighs 937.4


def _study(chains: int = 2) -> tr.Study:
    return tr.make_study(FILE, "max-flutter", BUDGETS, QUIET, chains=chains)


def _exact(points: list[dict]) -> list[dict]:
    return [tr.without_timing(p) for p in points]


@pytest.fixture(scope="module")
def serial_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Results folder of the serial study."""
    return tmp_path_factory.mktemp("serial")


@pytest.fixture(scope="module")
def serial(serial_dir: Path) -> tr.TradeoffResult:
    """Three budgets in two chains ([850, 925] and [1000]), serially in this process."""
    return tr.run_tradeoff(_study(), serial_dir, progress=False)


@pytest.fixture
def count_optimize(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """Every ``optimize_converged`` call of ``mdo.studies.tradeoff`` appends its weight budget
    here."""
    calls: list[float] = []
    real = tr.optimize_converged

    def counted(model, space, spec, x_start=None):  # noqa: ANN001, ANN202
        calls.append(spec.weight_budget if spec.objective == "max-flutter" else spec.q_required)
        return real(model, space, spec, x_start=x_start)

    monkeypatch.setattr(tr, "optimize_converged", counted)
    return calls


def test_chains_are_contiguous_and_warm_started(serial: tr.TradeoffResult) -> None:
    assert _study().chain_indices() == [[0, 1], [2]]
    a, b, c = serial.points
    assert a["inputs"]["x_start"] is None and c["inputs"]["x_start"] is None  # chain heads
    assert b["inputs"]["x_start"] == a["x"]  # warm start from the neighbour's optimum
    assert [p["budget"] for p in serial.points] == BUDGETS
    assert all(p["status"] == "converged" for p in serial.points)
    assert all(p["weight"] == pytest.approx(p["budget"], rel=1e-8) for p in serial.points)


def test_dask_local_cluster_gives_exactly_the_serial_results(
    serial: tr.TradeoffResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A trade-off through the API and the command line, and a parameter sweep, on one
    local cluster (``--scheduler``; its start is most of this test's time)."""
    sweep = ["sweep", str(PROBLEMS / "or1.toml"), "--set", "layers[5].angle_deg=-10:10:3"]
    sweep += ["--terms", "20", "--json", "--no-plots"]
    assert main([*sweep, "--out", str(tmp_path / "sweep_serial")]) == 0
    serial_rows = json.loads(capsys.readouterr().out)["rows"]
    with tr.dask_client(workers=2) as client:
        assert tr.cluster_workers(client) == 2
        res = tr.run_tradeoff(_study(), tmp_path / "api", client, progress=False)
        # the same cluster through the command line (--scheduler; chains = its 2 workers)
        cli = ["tradeoff", str(FILE), "--budgets", "850:1000:3", "--out", str(tmp_path / "cli")]
        assert main([*cli, "--scheduler", client.scheduler.address]) == 0
        capsys.readouterr()
        address = ["--scheduler", client.scheduler.address]
        assert main([*sweep, *address, "--out", str(tmp_path / "sweep_dask")]) == 0
        assert json.loads(capsys.readouterr().out)["rows"] == serial_rows
    assert res.executor == "dask (2 workers)" and res.computed == 3
    assert _exact(res.points) == _exact(serial.points)  # bit for bit, not approximately
    folder = tmp_path / "api" / tr.POINTS_DIR
    on_disk = [json.loads(p.read_text()) for p in sorted(folder.iterdir())]
    assert _exact(on_disk) == _exact(serial.points)
    s = json.loads((tmp_path / "cli" / "tradeoff.json").read_text())
    assert s["chains"] == [[0, 1], [2]] and s["executor"] == "dask (2 workers)"
    keys = ("x", "q_flutter", "weight", "mechanism", "status")  # no print_level override here
    assert [[p[k] for k in keys] for p in s["points"]] == [
        [p[k] for k in keys] for p in serial.points
    ]


def test_killed_study_resumes_and_recomputes_only_the_missing_points(
    serial: tr.TradeoffResult, tmp_path: Path, count_optimize: list[float]
) -> None:
    points = tmp_path / tr.POINTS_DIR
    script = (
        "import mdo.studies.tradeoff as tr; from pathlib import Path; "
        f"s = tr.make_study({str(FILE)!r}, 'max-flutter', {BUDGETS!r}, {QUIET!r}, chains=2); "
        f"tr.run_tradeoff(s, Path({str(tmp_path)!r}), progress=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT)
    try:
        deadline = time.monotonic() + 120.0
        while not list(points.glob("point_*.json")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no point file within 120 s"
            time.sleep(0.02)
        proc.kill()  # SIGKILL: no clean-up in the study
    finally:
        proc.wait()
    present = sorted(points.glob("point_*.json"))
    assert 1 <= len(present) < len(BUDGETS), "the study finished before it was killed"
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in present}
    for p in present:  # complete JSON, never a torn file
        assert json.loads(before[p.name][0])["status"] == "converged"

    res = tr.run_tradeoff(_study(), tmp_path, progress=False)
    assert len(count_optimize) == len(BUDGETS) - len(present)
    assert (res.computed, res.reused) == (len(BUDGETS) - len(present), len(present))
    for p in present:  # finished points are read, not rewritten
        assert (p.read_bytes(), p.stat().st_mtime_ns) == before[p.name]
    assert not list(points.glob(".*.tmp"))
    assert _exact(res.points) == _exact(serial.points)


def test_a_deleted_point_is_the_only_one_recomputed(
    serial: tr.TradeoffResult, serial_dir: Path, tmp_path: Path, count_optimize: list[float]
) -> None:
    shutil.copytree(serial_dir / tr.POINTS_DIR, tmp_path / tr.POINTS_DIR)
    (tmp_path / tr.POINTS_DIR / "point_000.json").unlink()
    # point 1 starts from point 0's optimum: recomputing point 0 gives the same design
    # bit for bit, so point 1's file still matches its inputs and is kept
    res = tr.run_tradeoff(_study(), tmp_path, progress=False)
    assert count_optimize == [850.0]
    assert (res.computed, res.reused) == (1, 2)
    assert _exact(res.points) == _exact(serial.points)


def test_more_budget_never_gives_less_flutter_q(serial: tr.TradeoffResult) -> None:
    q = [p["q_flutter"] for p in serial.points]
    assert q == sorted(q) and q[0] < q[-1]
    assert tr.monotonicity_violations(serial.points) == []
    bad = [dict(p) for p in serial.points]
    bad[2]["q_flutter"] = bad[2]["beta"] = 0.9 * bad[1]["beta"]  # as a local optimum would
    assert tr.monotonicity_violations(bad) == [2]


def test_points_flutter_free_up_to_q_cap_are_lower_bounds(
    serial: tr.TradeoffResult, tmp_path: Path
) -> None:
    """A converged point with no flutter found (at q_cap) counts with its bound beta: it
    does not dominate or get dominated by the q above the cap of a neighbour, the report
    shows '>= beta' and the Pareto plot draws it (a triangle on the cap line)."""
    pts = [dict(p) for p in serial.points]
    cap = pts[1]["beta"]
    pts[1]["q_flutter"] = 1.2 * cap  # flutters above the cap: beta = cap verified
    pts[2] = {**pts[2], "q_flutter": None, "lambda_a": None, "mechanism": "none", "beta": cap}
    assert tr.monotonicity_violations(pts) == []
    study = tr.make_study(FILE, "max-flutter", [p["budget"] for p in pts], QUIET)
    job = tr.study_job(study)
    s = tr.write_tradeoff(job, tr.TradeoffResult(study, pts, 0, len(pts), 0.0, "serial"), tmp_path)
    assert f">={cap:.6g}" in tr.tradeoff_report(s)
    assert (tmp_path / "tradeoff.png").stat().st_size > 10_000


def test_min_weight_tradeoff_is_monotone(tmp_path: Path) -> None:
    study = tr.make_study(PROBLEMS / "or1_min_weight.toml", "min-weight", [7.0, 8.0, 9.0], QUIET)
    res = tr.run_tradeoff(study, tmp_path, progress=False)
    assert all(p["status"] == "converged" for p in res.points)
    w = [p["weight"] for p in res.points]
    assert w == sorted(w) and w[0] < w[-1]
    assert all(p["q_flutter"] >= p["q_required"] * (1 - 1e-4) for p in res.points)
    assert tr.monotonicity_violations(res.points) == []


def test_cli_writes_results_reuses_points_and_force_recomputes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], count_optimize: list[float]
) -> None:
    args = ["tradeoff", str(FILE), "--budgets", "850:925:2", "--out", str(tmp_path)]
    assert main(args) == 0
    assert count_optimize == [850.0, 925.0]
    out = capsys.readouterr()
    assert "2 computed, 0 reused" in out.out
    assert out.err.count("converged") == 2  # one status line per point
    s = json.loads((tmp_path / "tradeoff.json").read_text())
    assert [p["budget"] for p in s["points"]] == [850.0, 925.0] and s["chains"] == [[0, 1]]
    rows = (tmp_path / "tradeoff.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("index,chain,budget [lbf],weight [lbf]")
    assert len(rows[1].split(",")) == 9 + 16  # the design vector
    for name in ("tradeoff.png", "tradeoff_designs.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / tr.POINTS_DIR).iterdir()}

    assert main([*args, "--no-plots"]) == 0  # nothing to do, and no plots
    assert len(count_optimize) == 2 and "0 computed, 2 reused" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes
    assert json.loads((tmp_path / "tradeoff.json").read_text())["plots"] == []
    assert not list(tmp_path.glob("*.png"))  # none left from the first run either

    assert main([*args, "--force"]) == 0
    assert count_optimize[2:] == [850.0, 925.0]
    assert "2 computed, 0 reused" in capsys.readouterr().out
    assert all(p.stat().st_mtime_ns > t for p, t in mtimes.items())


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--budgets", "900:1000"], "--budgets"),
        (["--budgets", "900:1000:0"], "--budgets"),
        (["--budgets", "900:1000:2.5"], "--budgets"),
        (["--budgets", "heavy:1000:3"], "--budgets"),
        (["--budgets", "900:nan:3"], "--budgets"),
        (["--budgets", "900:900:3"], "--budgets"),
        (["--budgets", "100:1000:3"], "minimum achievable laminate weight"),
        (["--q-required=-1:8:3"], "--q-required"),
        (["--budgets", "900:1000:3", "--workers", "0"], "--workers"),
        (["--budgets", "900:1000:3", "--chains", "0"], "--chains"),
    ],
)
def test_bad_ranges_are_one_line_errors(
    extra: list[str], word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tradeoff", str(FILE), *extra, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and word in err[0], err
    assert not (tmp_path / tr.POINTS_DIR).exists()


def test_atomic_write_leaves_no_file_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "point_000.json"
    tr.write_json_atomic(target, {"a": 1})
    with pytest.raises(TypeError):
        tr.write_json_atomic(target, {"a": object()})  # fails while writing
    assert json.loads(target.read_text()) == {"a": 1}  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["point_000.json"]


def test_pareto_plot_shows_a_mechanism_switch_and_failed_points(
    serial: tr.TradeoffResult, tmp_path: Path
) -> None:
    pts = [dict(p) for p in serial.points]
    pts[2]["mechanism"] = "bending-torsion"  # switch between points 1 and 2
    pts.append({**pts[2], "index": 3, "budget": 1100.0, "status": "failed", "q_flutter": None})
    study = tr.make_study(FILE, "max-flutter", [p["budget"] for p in pts], QUIET)
    job = tr.study_job(study)
    path = tr.plot_tradeoff(study, job, pts, tmp_path / "tradeoff.png")
    assert path.stat().st_size > 10_000
    maps = tr.plot_designs(job, pts, tmp_path / "tradeoff_designs.png")
    assert maps is not None and maps.stat().st_size > 10_000
    assert [p["index"] for p in tr.selected_designs(pts)] == [0, 1, 2]  # converged only


def test_a_chain_continues_on_the_level_its_previous_point_was_confirmed_on() -> None:
    """The point after a converged one starts from its optimum on the level its optimum
    was confirmed on; after a failed one, from that point's own start and level."""
    from mdo.studies.tradeoff import next_start, next_terms

    done = {"status": "converged", "x": [0.1, 0.2], "terms": 130, "inputs": {"x_start": None}}
    assert (next_start(done), next_terms(done)) == ([0.1, 0.2], 130)
    failed = {"status": "failed", "x": None, "inputs": {"x_start": [0.3], "start_terms": 80}}
    assert (next_start(failed), next_terms(failed)) == ([0.3], 80)
    assert (next_start(None), next_terms(None)) == (None, None)
