"""Reliability promises of docs/reliability.md: safe output paths, locked and cleaned
results folders, one-line errors with the documented exit codes."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import PROBLEMS, ROOT

from mdo.cli import EXIT_INPUT, EXIT_INTERRUPTED, main
from mdo.files import MARKER, OutputError, check_output_dir, replace_folder


def _problem_with(tmp_path: Path, old: str, new: str, name: str = "or1.toml") -> Path:
    text = (PROBLEMS / name).read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("bad", ["../escape", "", "..", "/abs/path", ".hidden", "a b"])
def test_name_must_be_a_plain_file_name(tmp_path, capsys, bad) -> None:
    text = (PROBLEMS / "or1.toml").read_text()
    line = next(x for x in text.splitlines() if x.startswith("name ="))
    path = _problem_with(tmp_path, line, f'name = "{bad}"')
    assert main(["modes", str(path), "--no-plots", "--json"]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "name: must be a plain file name" in err


def test_out_never_replaces_a_users_file_or_folder(tmp_path, capsys) -> None:
    user_file = tmp_path / "notes.txt"
    user_file.write_text("mine")
    user_dir = tmp_path / "mine"
    user_dir.mkdir()
    (user_dir / "data.csv").write_text("1,2")
    problem = str(PROBLEMS / "or1.toml")
    for out in (user_file, user_file / "sub", user_dir):
        assert main(["modes", problem, "--out", str(out), "--json"]) == EXIT_INPUT
        assert capsys.readouterr().err.startswith("error: output folder")
    assert user_file.read_text() == "mine" and (user_dir / "data.csv").read_text() == "1,2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "notes.txt"]
    # a new folder is created readable by all, marked as mdo's, and may be rewritten
    new = tmp_path / "new"
    for _ in range(2):
        assert main(["modes", problem, "--out", str(new), "--json"]) == 0
    assert (new / MARKER).exists() and (new / "modes.png").exists()
    assert new.stat().st_mode & 0o777 == 0o755


def _write_many(folder: str, tag: int, count: int) -> None:
    for i in range(count):
        with replace_folder(Path(folder)) as tmp:
            (tmp / "a.txt").write_text(f"{tag} {i}")
            (tmp / "b.txt").write_text(f"{tag} {i}")


def test_concurrent_writers_take_turns_and_both_succeed(tmp_path) -> None:
    folder = tmp_path / "results" / "wing"
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_write_many, args=(str(folder), k, 60)) for k in (1, 2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0]
    # the folder is one writer's complete version; no work folders are left
    assert (folder / "a.txt").read_text() == (folder / "b.txt").read_text()
    assert sorted(p.name for p in folder.parent.iterdir()) == [".wing.lock", "wing"]


def test_stale_work_folders_of_a_killed_writer_are_cleaned(tmp_path) -> None:
    folder = tmp_path / "wing"
    for stale in (tmp_path / ".wing.k3j9x_", tmp_path / ".wing.old"):
        stale.mkdir()
        (stale / MARKER).write_text("written by mdo\n")
        (stale / "summary.json.tmp").write_text("{")
    user = tmp_path / ".wing.user"  # not marked: not ours, left alone
    user.mkdir()
    with replace_folder(folder) as tmp:
        (tmp / "summary.json").write_text("{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".wing.lock", ".wing.user", "wing"]
    with pytest.raises(OutputError):
        check_output_dir(tmp_path / "wing" / "summary.json")


def test_regress_with_nothing_to_check_is_an_input_error(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["regress"]) == EXIT_INPUT
    assert "nothing to check" in capsys.readouterr().err


def test_ctrl_c_exits_130_with_one_line(tmp_path) -> None:
    """SIGINT during a long command: exit 130, one line of mdo's, no traceback.

    The command is the main job, ``mdo run`` on the shipped OR1 tailoring problem
    (about 8 s: optimization, verification, finer level, plots); the signal comes 0.5 s
    after its first line (the problem is loaded and the optimization starts), not after
    a fixed wait the command could outlast on a faster machine."""
    problem = PROBLEMS / "or1_tailoring.toml"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mdo.cli", "run", str(problem), "--out", str(tmp_path / "out")],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    first = proc.stdout.readline()
    assert first.startswith("OR1_tailoring: max-flutter"), first
    time.sleep(0.5)
    # a SIGINT that lands inside CasADi's C++ solve can be lost (seen once: the run then
    # completed with exit 0), so it is repeated, as a user presses Ctrl-C again
    for _ in range(60):
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=1.0)
            break
        except subprocess.TimeoutExpired:
            continue
    else:
        proc.kill()
        out, err = proc.communicate()
    assert proc.returncode == EXIT_INTERRUPTED, err
    lines = err.strip().splitlines()
    assert "interrupted" in lines[-1] and "Traceback" not in err
    # CasADi's own C++ warning of the interrupt inside Ipopt may precede mdo's line
    assert all(line.startswith("CasADi - ") for line in lines[:-1]), err


def test_q_required_met_at_minimum_gauge_returns_that_design(tmp_path) -> None:
    """min-weight with q_required below the minimum-gauge design's own flutter q: the
    minimum-gauge design, verified, with a note (not an infeasible NLP)."""
    from conftest import COARSE

    from mdo.optimization.optimize import optimize
    from mdo.run import prepare

    job = prepare(PROBLEMS / "or1_min_weight.toml", {**COARSE, "design.q_required": 1.0})
    res = optimize(job.model, job.space, job.spec)
    assert res.status == "converged" and "already met at the minimum gauges" in res.reason
    assert res.x == pytest.approx(job.space.lower)
    assert res.optimum is not None and res.optimum.q_flutter >= 1.0


def test_materials_in_the_wrong_units_are_named_in_a_warning(tmp_path, capsys) -> None:
    """An inch-pound file declared SI: moduli of 2e7 Pa and 0.054 N/m^3 are not materials."""
    path = _problem_with(tmp_path, 'units = "in-lbf-s"', 'units = "SI"')
    assert main(["modes", str(path), "--no-plots", "--json"]) == 0
    err = capsys.readouterr().err
    assert "materials.GE.weight_density = 0.054" in err and "other unit system" in err
    assert main(["modes", str(PROBLEMS / "or1.toml"), "--no-plots", "--json"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_byte_order_mark_is_ignored(tmp_path, capsys) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (PROBLEMS / "or1.toml").read_bytes())
    assert main(["modes", str(path), "--no-plots", "--json"]) == 0


def test_negative_radius_is_a_usage_error(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["allocate", str(PROBLEMS / "or1_tailoring.toml"), "--radius", "-1"])
    assert exc.value.code == EXIT_INPUT
    assert "--radius: must be a finite number > 0" in capsys.readouterr().err


def test_an_incomplete_point_file_is_recomputed(tmp_path) -> None:
    import json

    from mdo.studies.tradeoff import POINT_KEYS, read_point

    record = {k: None for k in POINT_KEYS}
    path = tmp_path / "point_000.json"
    path.write_text(json.dumps(record))
    assert read_point(path) == record
    for key in sorted(POINT_KEYS):
        path.write_text(json.dumps({k: v for k, v in record.items() if k != key}))
        assert read_point(path) is None, key


def test_huge_mach_reports_no_flutter_at_zero_and_warns(tmp_path, capsys) -> None:
    """Mach 1e6 makes the airloads ~1e-6 of Mach 2's: round-off is not read as flutter at
    q = 0, and the Mach number outside piston theory is named."""
    import json

    path = _problem_with(tmp_path, "mach = 2.0", "mach = 1.0e6")
    assert main(["flutter", str(path), "--no-plots", "--json", "--terms", "20"]) == 0
    captured = capsys.readouterr()
    res = json.loads(captured.out)
    assert res["q_flutter"] is None or res["q_flutter"] > 0.0
    assert not any(c["q"] == 0.0 for c in res["crossings"])
    assert "flight.mach = 1e+06 is outside" in captured.err
