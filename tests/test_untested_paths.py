"""Paths that had no test before issue 13: the exit codes 3 and 4 of the command
line, a whole successful ``mdo run`` (its files and its report, including the
projected-start line that was once written twice), the ``min_first_hz``
constraint, the flutter-q gradient with respect to a ply angle and the cap of
the NLP's flutter bound (``mdo.optimization.optimize.BETA_CAP``).

Every problem runs at the fixed coarse level of ``conftest.COARSE``; ``mdo run``
has no ``--set``, so the command-line tests run a copy of a shipped file with
that level written in, in pytest's temporary folder.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import COARSE, PROBLEMS

import mdo.cli as cli
import mdo.optimization.optimize as mo
import mdo.run
from mdo.aeroelastic.analysis import analyse_flutter
from mdo.files import MARKER, stale_temporaries
from mdo.optimization.sensitivities import elastic_frequencies
from mdo.run import Job, prepare, report

QUIET = {**COARSE, "design.ipopt.print_level": 0}

#: The line ``report`` writes for a projected start (it appeared twice in 321eb10).
PROJECTED = "the start design violated the budget or the gauges and was projected"


def _coarse_file(folder: Path, name: str, **replace: str) -> Path:
    """``problems/NAME.toml`` at the level of ``COARSE``, Ipopt quiet, with further
    text replacements (each must occur exactly once), written into ``folder``."""
    text = (PROBLEMS / f"{name}.toml").read_text(encoding="utf-8")
    subs = {
        'terms = "auto"': f"terms = {COARSE['ritz.terms']}",
        "tolerance = 0.002": f"tolerance = {COARSE['ritz.tolerance']}",
        "[design.ipopt]": "[design.ipopt]\nprint_level = 0",
        **replace,
    }
    for old, new in subs.items():
        assert text.count(old) == 1, f"{name}.toml: {old!r} does not occur exactly once"
        text = text.replace(old, new)
    path = folder / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _main(argv: list[str]) -> tuple[int, str, str]:
    """``mdo.cli.main`` with its stdout and stderr captured (usable in module fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def _first_two_hz(job: Job, x: np.ndarray) -> np.ndarray:
    """First two elastic natural frequencies [Hz] of the design x."""
    mats = job.model.evaluate(job.space.p(x))
    return elastic_frequencies(mats["M"], mats["Kc"], 2, 2, False)[0]


# --- exit code 3: an unexpected exception ------------------------------------------


def test_unexpected_exception_exits_3_with_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _coarse_file(tmp_path, "or1_tailoring")
    out = tmp_path / "out"

    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("injected failure")

    # cmd_run calls it (through mdo.run.solve) after prepare
    monkeypatch.setattr(mdo.run, "optimize_converged", boom)
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    code, stdout, stderr = _main(["run", str(path), "--out", str(out)])
    assert code == cli.EXIT_ANALYSIS == 3
    assert stderr.splitlines() == [
        f"error: {path}: analysis failed: RuntimeError: injected failure"
        f" (set {cli.DEBUG_ENV}=1 for the traceback)"
    ]
    assert "Traceback" not in stderr + stdout
    assert not out.exists()  # nothing was written
    # MDO_DEBUG=1: the same exception propagates, with its traceback
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    with pytest.raises(RuntimeError, match="injected failure"):
        _main(["run", str(path), "--out", str(out)])


# --- exit code 4: an optimization that cannot succeed ------------------------------


def test_impossible_requirement_exits_4_and_is_recorded_as_failed(tmp_path: Path) -> None:
    """OR1 min-weight with q_required = 200 lbf/in^2: even every control value at its
    upper bound flutters near 33 (measured), so Ipopt detects infeasibility."""
    path = _coarse_file(tmp_path, "or1_min_weight", **{"q_required = 8.0": "q_required = 200.0"})
    out = tmp_path / "out"
    code, stdout, stderr = _main(["run", str(path), "--out", str(out)])
    assert code == cli.EXIT_NOT_CONVERGED == 4
    assert stderr.splitlines() == [
        f"error: {path}: optimization failed: Ipopt returned Infeasible_Problem_Detected"
    ]
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["status"] == "failed"
    assert s["solver_status"] == "Infeasible_Problem_Detected"
    assert s["reason"] == "Ipopt returned Infeasible_Problem_Detected"
    assert s["q_required"] == 200.0
    # the last iterate is recorded for what it is: far below the requirement, and
    # never confirmed on a finer level (no error estimate)
    assert s["flutter_after"]["q_flutter"] < 0.25 * s["q_required"]
    assert "finer_level" not in s["discretisation"]
    assert s["error_estimate"]["q_flutter"] is None
    # its last design is plotted as a candidate, never as an optimum
    assert {Path(f).parent.name for f in s["plots"]} == {"baseline", "candidate", out.name}
    text = (out / "report.txt").read_text(encoding="utf-8")
    assert text.splitlines()[0] == (
        "OR1_min_weight: min-weight -> FAILED (Ipopt returned Infeasible_Problem_Detected)"
    )
    assert "CONVERGED" not in text
    assert (
        text.splitlines()[-1] == "  discretisation: tensor 4x8+edge (not checked on a finer level)"
    )
    assert stdout.endswith("\n" + text + f"  results: {out}\n")


# --- a successful mdo run, end to end -----------------------------------------------


@pytest.fixture(scope="module")
def run_or1(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, str, Path]:
    """``mdo run`` on OR1 tailoring at 95 % of the baseline weight: the nominal start
    is over the budget, so it is projected first."""
    folder = tmp_path_factory.mktemp("run")
    path = _coarse_file(
        folder, "or1_tailoring", **{"weight_budget_ratio = 1.0": "weight_budget_ratio = 0.95"}
    )
    out = folder / "out"
    code, stdout, stderr = _main(["run", str(path), "--out", str(out)])
    return code, stdout, stderr, out


def test_mdo_run_writes_the_documented_files_and_a_consistent_report(
    run_or1: tuple[int, str, str, Path],
) -> None:
    code, stdout, stderr, out = run_or1
    assert code == 0 and stderr == ""
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    plots = [
        f"{d}/{n}.png"
        for d in ("baseline", "optimum")
        for n in ("flutter_mode", "root_locus", "vg_vf")
    ]
    assert files == sorted(
        [MARKER, "summary.json", "report.txt", "history.png", "thickness.png", *plots]
    )
    assert stale_temporaries(out) == []
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["plots"] == sorted(str(out / p) for p in files if p.endswith(".png"))
    assert all((out / p).stat().st_size > 10_000 for p in files if p.endswith(".png"))

    # the optimum: converged, verified (first onset = NLP bound), on the budget,
    # confirmed on the next finer level (measured: 7.4751906004 -> 7.9075819528
    # lbf/in^2, on the budget to 2.7e-12; 7.851541236 on tensor 5x10+edge, 0.714 %;
    # the flutter search repeats to ~1e-12, the change amplifies that by q / dq = 140)
    assert s["status"] == "converged" and s["reason"] == ""
    assert s["solver_status"] == "Solve_Succeeded"
    before, after = s["flutter_before"]["q_flutter"], s["flutter_after"]["q_flutter"]
    assert before == pytest.approx(7.4751906004, rel=1e-9)
    assert after == pytest.approx(7.9075819528, rel=1e-8)
    assert after == pytest.approx(s["nlp_flutter_bound"]["q"], rel=mo.VERIFY_RTOL)
    assert s["weight_budget"] == pytest.approx(0.95 * s["weight_before"], rel=1e-12)
    assert s["weight_after"] == pytest.approx(s["weight_budget"], rel=3e-11)
    d = s["discretisation"]
    assert (d["level"], d["finer_level"], d["confirmed"]) == (
        "tensor 4x8+edge",
        "tensor 5x10+edge",
        True,
    )
    assert d["relative_change"] == pytest.approx(
        abs(d["q_flutter_finer"] - after) / d["q_flutter_finer"]
    )
    assert d["q_flutter_finer"] == pytest.approx(7.851541236, rel=1e-8)
    assert d["relative_change"] == pytest.approx(7.1375435e-3, rel=1e-6)
    assert s["error_estimate"]["q_flutter"] == d["relative_change"]

    # report.txt is report() of summary.json, and its key lines carry summary.json's values
    text = (out / "report.txt").read_text(encoding="utf-8")
    assert report(s) == text
    assert stdout.startswith("OR1_tailoring: max-flutter over 16 design variables")
    assert stdout.endswith(text + f"  results: {out}\n")
    lines = text.splitlines()
    assert lines[0] == "OR1_tailoring: max-flutter -> CONVERGED"
    assert lines[1].startswith(
        f"  ipopt: Solve_Succeeded after {s['solver_iterations']} iterations"
    )
    assert lines[2].startswith(f"  flutter q: {before:.6g} -> {after:.6g} lbf/in^2")
    assert lines[2].endswith(f"NLP bound {s['nlp_flutter_bound']['q']:.6g}")
    assert lines[3] == "  mechanism: body-freedom -> body-freedom"
    assert lines[4] == (
        f"  laminate weight (both wings): {s['weight_before']:.6g} -> {s['weight_after']:.6g} lbf"
    )
    assert lines[-1] == (
        f"  discretisation: optimized on tensor 4x8+edge (0 refinements); on tensor 5x10+edge"
        f" the optimum flutters at q = {d['q_flutter_finer']:.6g} lbf/in^2: estimated error"
        f" {100 * d['relative_change']:.3g} % (tolerance 5 %)"
    )


def test_projected_start_is_reported_once(run_or1: tuple[int, str, str, Path]) -> None:
    """Regression: ``report`` wrote the projected-start line twice (two copies of the same
    ``if s["start_projected"]`` block in 321eb10; one was removed in 77386f6)."""
    code, stdout, _, out = run_or1
    assert code == 0
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["start_projected"] is True
    # measured 0.16807164650 (a Clarabel QP, tolerance ~1e-8)
    assert s["start_projection_distance"] == pytest.approx(0.1680716465, rel=1e-6)
    text = (out / "report.txt").read_text(encoding="utf-8")
    line = f"  {PROJECTED} onto them (scaled distance {s['start_projection_distance']:.3g})"
    assert text.splitlines().count(line) == 1
    assert text.count(PROJECTED) == 1 and stdout.count(PROJECTED) == 1
    # placed after the design table, before the active constraints
    lines = text.splitlines()
    last_row = max(i for i, x in enumerate(lines) if x.endswith("[0.005, 0.25]"))
    active = next(i for i, x in enumerate(lines) if x.startswith("  active: "))
    assert last_row < lines.index(line) < active
    assert PROJECTED not in report({**s, "start_projected": False})


def test_the_notes_of_the_results_flutter_search_are_in_the_report(
    run_or1: tuple[int, str, str, Path],
) -> None:
    """A note of the verifying search (e.g. crossings left out after a far follow onto
    the unreduced matrices) is a line of report.txt, after the weight, before the design."""
    _, _, _, out = run_or1
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["flutter_after"]["notes"] == []
    plain = report(s).splitlines()
    noted = {**s, "flutter_after": {**s["flutter_after"], "notes": ["one", "two"]}}
    lines = report(noted).splitlines()
    at = plain.index("  design:")
    assert lines == [
        *plain[:at],
        "  note on the result's flutter search: one",
        "  note on the result's flutter search: two",
        *plain[at:],
    ]


# --- the first-frequency constraint -------------------------------------------------


def test_min_first_hz_is_met_active_and_changes_the_optimum() -> None:
    """Unconstrained, the first elastic frequency of the optimum is 4.2542 Hz (4.1284 at
    the start); asking 4.28 Hz makes the constraint active and costs flutter q
    (measured: 9.3813828971 -> 9.2214064451 lbf/in^2, f1 = 4.28 to 2.2e-12; from two
    random starts the constrained optimum repeats to 2.5e-12 and f1 to 1.7e-12)."""
    bound = 4.28
    free_job = prepare(PROBLEMS / "or1_tailoring.toml", QUIET)
    free = mo.optimize(free_job.model, free_job.space, free_job.spec)
    assert free.status == "converged", free.reason
    f_free = _first_two_hz(free_job, free.x)[0]
    assert f_free == pytest.approx(4.25423616, rel=1e-8)
    assert f_free < bound * (1 - 5e-3)  # the bound excludes the unconstrained optimum

    job = prepare(
        PROBLEMS / "or1_tailoring.toml", {**QUIET, "design.frequency": {"min_first_hz": bound}}
    )
    assert job.spec.min_first_hz == bound
    res = mo.optimize(job.model, job.space, job.spec)
    assert res.status == "converged", res.reason
    assert res.solver_status == "Solve_Succeeded"
    f1 = _first_two_hz(job, res.x)[0]
    assert f1 >= bound * (1 - 1e-6)  # the tolerance of the re-check (_frequency_violation)
    assert f1 == pytest.approx(bound, rel=1e-8)  # active
    assert res.optimum.q_flutter == pytest.approx(res.beta, rel=mo.VERIFY_RTOL)
    assert free.beta == pytest.approx(9.3813828971, rel=1e-8)
    assert res.beta == pytest.approx(9.2214064451, rel=1e-8)  # 1.7 % below the free one
    assert np.abs(res.x - free.x).max() > 0.3 * job.space.scale.max()  # measured 0.40


# --- flutter-q gradient with respect to a ply angle ---------------------------------


def test_flutter_gradient_in_a_ply_angle_matches_central_differences() -> None:
    """AN1 tailoring: the layer-5 angle and four thickness values. Directional
    derivatives of q_F along three random directions (unit length in scaled
    variables, the angle in radians) and along the angle alone, against Richardson-
    extrapolated central differences with step h = 3e-3.

    Measured on these four directions, the largest relative error of the
    extrapolated difference: 5e-6 at h = 3e-2 and 6e-8 at 1e-2 (truncation),
    2.1e-9 at 3e-3 and 1.5e-9 at 1e-3 (the flat region, at the round-off floor of
    the flutter search), 1.3e-8 at 3e-4 (round-off); three more random directions
    (seed 1) agree. The plain central difference at h = 3e-3 is off by 3e-6 ... 3e-5.
    """
    job = prepare(PROBLEMS / "an1_tailoring.toml", QUIET)
    model, space = job.model, job.space
    assert space.names[0] == "layer5.angle" and space.units[0] == "rad"
    x = space.x0
    res = analyse_flutter(model, space.p(x))
    grad = mo.flutter_gradient(model, space, x, res)
    assert abs(grad[0]) > 0.2 * np.abs(grad * space.scale).max()  # the angle matters

    def q_flutter(xx: np.ndarray) -> float:
        return analyse_flutter(model, space.p(xx)).q_flutter

    def richardson(d: np.ndarray, h: float) -> float:
        def central(step: float) -> float:
            return (q_flutter(x + step * d) - q_flutter(x - step * d)) / (2 * step)

        return (4.0 * central(h / 2) - central(h)) / 3.0

    rng = np.random.default_rng(0)
    directions = [rng.standard_normal(space.size) * space.scale for _ in range(3)]
    directions.append(np.eye(space.size)[0])  # the angle alone
    for d in directions:
        d = d / np.linalg.norm(d / space.scale)
        exact = float(grad @ d)
        assert abs(exact) > 1.0  # measured 2.7 ... 68 lbf/in^2 per unit step
        assert richardson(d, 3e-3) == pytest.approx(exact, rel=2e-8)


# --- the cap of the flutter bound ---------------------------------------------------


def test_flutter_bound_is_capped_at_beta_cap_times_the_baseline(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """beta / q_baseline is bounded by ``BETA_CAP`` (200). With the cap lowered below
    the OR1 optimum (1.255 x the baseline at this level), Ipopt stops on the cap
    (measured: 1.1 x the baseline to 4.7e-11) and the verification reports the
    design's true first onset above the bound (measured 1.10076 x, 6.9e-4 above)."""
    assert mo.BETA_CAP == 200.0  # the value docs/tradeoff.md states
    job = prepare(PROBLEMS / "or1_tailoring.toml", QUIET)
    monkeypatch.setattr(mo, "BETA_CAP", 1.1)
    res = mo.optimize(job.model, job.space, job.spec)
    q0 = res.baseline.q_flutter
    assert res.solver_status == "Solve_Succeeded"
    assert res.beta / q0 == pytest.approx(1.1, rel=1e-8)
    assert res.status == "failed"
    assert res.reason.startswith("verification: first crossing at q = ")
    assert f"above the bound {res.beta:.8g}" in res.reason
    assert res.optimum.q_flutter > res.beta * (1 + mo.VERIFY_RTOL)
    assert res.weight <= job.spec.weight_budget * (1 + 1e-10)


def test_a_statically_unstable_baseline_is_an_analysis_error_not_a_crash(tmp_path: Path) -> None:
    """AN1 tailoring swept 15 deg forward: the aircraft is statically unstable (its first
    onset is the rigid pitch divergence at q = 0), so there is no flutter q to maximise.
    ``mdo run`` ends with one line saying so and exit 3 (it was a ZeroDivisionError: the
    NLP's bound is scaled by the baseline q)."""
    path = _coarse_file(
        tmp_path, "an1_tailoring", **{"midchord_sweep_deg = 0.0": "midchord_sweep_deg = -15.0"}
    )
    code, _, stderr = _main(["run", str(path), "--no-plots", "--out", str(tmp_path / "out")])
    assert code == cli.EXIT_ANALYSIS == 3
    (line,) = stderr.strip().splitlines()
    assert line.startswith(f"error: {path}: analysis failed: the baseline design is unstable")
    assert "statically unstable" in line and "fuselage.cg_root_chord_fraction" in line
