"""Regression of optimum values, determinism, and atomic result writing."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import COARSE, PROBLEMS, ROOT
from threadpoolctl import threadpool_limits

from mdo import plots as plots_module
from mdo.cli import EXIT_REGRESSION, main
from mdo.optimization.optimize import optimize
from mdo.run import prepare, write_results
from mdo.studies.regression import run_problem


def test_committed_optimum_designs_still_analyse_to_their_values(capsys, monkeypatch) -> None:
    """`mdo regress --analysis-only` on every shipped optimization problem: each committed
    optimum design, re-analysed on its level, repeats its flutter q and frequencies to 1e-8.

    The optimizations themselves are re-run by `mdo regress` in .ci/run (minutes: not a
    unit test); their machinery is tested below on a coarse level."""
    monkeypatch.chdir(ROOT)
    code = main(["regress", "--analysis-only"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.count("REGRESSION") == 0 and "or1_tailoring" in out and "an1_tailoring" in out
    quantities = [line.split()[1] for line in out.splitlines()[1:]]
    assert "q_flutter" not in quantities and "status" not in quantities  # no optimization


def test_update_and_analysis_only_is_a_usage_error(capsys, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    assert main(["regress", "--update", "--analysis-only"]) == 2
    assert "--analysis-only" in capsys.readouterr().err


#: (material, constant, value in the file): each moved by 1 % must be caught.
CONSTANTS = [
    ("GE", "E1", "21000000.0"),
    ("GE", "nu12", "0.21"),
    ("GE", "G12", "650000.0"),
    ("GE", "G13", "650000.0"),
    ("C", "E1", "100.0"),
    ("C", "G13", "30.0"),
]


def _with_constant(text: str, material: str, key: str, old: str, new: str) -> str:
    head, _, rest = text.partition(f"[materials.{material}]")
    table, sep, tail = rest.partition("\n\n")
    assert f"{key} = {old}\n" in table + "\n"
    return (
        head
        + f"[materials.{material}]"
        + (table + "\n").replace(f"{key} = {old}\n", f"{key} = {new}\n", 1).removesuffix("\n")
        + sep
        + tail
    )


def test_a_one_percent_change_of_any_material_constant_is_a_readable_regression(
    capsys, tmp_path
) -> None:
    """The re-analysis of the committed design repeats to ~1e-12, so a 1 % change of any
    material constant moves its q or a frequency beyond the 1e-8 analysis tolerance."""
    problem = tmp_path / "or1_tailoring.toml"
    text = (PROBLEMS / "or1_tailoring.toml").read_text()
    text = text.replace('terms = "auto"', "terms = 20").replace(
        "tolerance = 0.002", "tolerance = 0.05"
    )
    problem.write_text(text)
    refs = tmp_path / "refs"
    assert main(["regress", str(problem), "--update", "--refs", str(refs)]) == 0
    capsys.readouterr()
    for material, key, value in CONSTANTS:
        moved = repr(float(value) * 1.01)
        problem.write_text(_with_constant(text, material, key, value, moved))
        # the re-analysis of the committed design is what must see it (no re-optimization)
        args = ["regress", str(problem), "--refs", str(refs), "--analysis-only"]
        assert main(args) == EXIT_REGRESSION
        out = capsys.readouterr().out
        assert out.splitlines()[0].split()[:4] == ["problem", "quantity", "reference", "now"]
        flagged = [ln for ln in out.splitlines() if ln.rstrip().endswith("REGRESSION")]
        assert any(" design q_flutter " in ln or " design f" in ln for ln in flagged), (
            material,
            key,
            out,
        )
    problem.write_text(text)
    assert main(["regress", str(problem), "--refs", str(refs)]) == 0


def test_same_optimum_on_repeated_runs_and_with_two_threads() -> None:
    path = PROBLEMS / "or1_tailoring.toml"
    with threadpool_limits(limits=1, user_api="blas"):
        a = run_problem(path, COARSE)
        b = run_problem(path, COARSE)
    with threadpool_limits(limits=2, user_api="blas"):
        c = run_problem(path, COARSE)
    assert a["q_flutter"] == b["q_flutter"] and a["design"] == b["design"]
    assert c["q_flutter"] == pytest.approx(a["q_flutter"], rel=1e-9)
    np.testing.assert_allclose(list(c["design"].values()), list(a["design"].values()), atol=1e-8)


def test_interrupted_write_keeps_the_previous_results(tmp_path, monkeypatch) -> None:
    job = prepare(PROBLEMS / "or1_min_weight.toml", {"design.ipopt.print_level": 0, **COARSE})
    res = optimize(job.model, job.space, job.spec)
    out = tmp_path / "OR1_min_weight"
    write_results(job, res, out, plots=False)  # the interrupted write crashes in its plots

    def crash(model, res, x_ref, folder, title):  # noqa: ANN001, ANN202
        """A plot half written, then Ctrl-C (the real plots take seconds)."""
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "vg_vf.png").write_bytes(b"\x89PNG half")
        raise KeyboardInterrupt

    (out / "tradeoff.csv").write_text("kept\n")  # another command's output survives a run
    write_results(job, res, out, plots=False)
    assert (out / "tradeoff.csv").read_text() == "kept\n"
    before = json.loads((out / "summary.json").read_text())
    monkeypatch.setattr(plots_module, "plot_flutter", crash)  # run imports it when it plots
    with pytest.raises(KeyboardInterrupt):
        write_results(job, res, out)
    assert json.loads((out / "summary.json").read_text()) == before
    # no half-written folder beside it, only the writers' lock
    assert sorted(p.name for p in tmp_path.iterdir()) == [".OR1_min_weight.lock", "OR1_min_weight"]
    shutil.rmtree(out)


def test_numerical_failures_are_caught_and_reported() -> None:
    from mdo.aeroelastic.roots import Aeroelastic, solve_roots
    from mdo.optimization.sensitivities import DampingCallback, DampingSpec
    from mdo.structure.modes import AnalysisError, generalized_eigh

    bad = np.eye(3)
    bad[1, 1] = np.nan
    with pytest.raises(AnalysisError, match="NaN"):
        generalized_eigh(bad, np.eye(3))
    ae = Aeroelastic(np.eye(2), bad[:2, :2], np.zeros((2, 2)), np.eye(2), 1.0, False)
    with pytest.raises(AnalysisError, match="not finite"):
        solve_roots(ae, 1.0)
    cb = DampingCallback("nan_test", DampingSpec((1.0,), 1, 1.0, False, 1.0), 2)
    v = np.concatenate(
        [np.eye(2).ravel(), bad[:2, :2].ravel(), np.zeros(4), np.eye(2).ravel(), [1.0]]
    )
    g, _ = cb.values(v, False)
    assert np.all(np.isnan(g)) and "not finite" in cb.failures[-1]
