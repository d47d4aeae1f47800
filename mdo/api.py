"""The library's entry points: load a problem file, analyse it, optimize it, trade weight
against flutter.

Each entry point runs with one BLAS thread (``mdo.threads``: the matrices are
small and a second thread only slows them down; the caller's settings come
back afterwards), is quiet unless ``verbose=True``, and returns a result whose
``to_dict()`` is the same record the command line writes as JSON::

    import mdo

    problem = mdo.load("problems/or1.toml")
    print(mdo.analyse_modes(problem).elastic_frequencies_hz[:6])  # Hz
    fl = mdo.analyse_flutter(problem)
    print(fl.q_flutter, fl.mechanism, fl.estimate.worst)  # q, label, rel. error
    opt = mdo.run_optimization("problems/or1_tailoring.toml")
    print(opt.status, opt.q_flutter, opt.weight)

The command line (``mdo.cli``) formats these results; it computes nothing of its own.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mdo.problem import Problem, ProblemError, load_problem
from mdo.refinement import Estimate, refined_flutter, refined_modes
from mdo.structure.modes import Modes
from mdo.threads import single_blas_thread

if TYPE_CHECKING:
    from mdo.aeroelastic.flutter import FlutterResult
    from mdo.optimization.optimize import OptimizationResult
    from mdo.run import Job
    from mdo.structure.model import StructuralModel
    from mdo.studies.tradeoff import TradeoffResult


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Problem:
    """Read and validate a problem file (TOML); ``overrides`` as ``{"ritz.terms": 40}``.

    Raises ``ProblemError`` naming the file and field of bad input.
    """
    return load_problem(path, overrides)


def _problem(problem: Problem | str | Path) -> Problem:
    return problem if isinstance(problem, Problem) else load_problem(problem)


@dataclass(frozen=True)
class ModesAnalysis:
    """Free vibration on the level ``terms = "auto"`` (or the file's level) reports.

    Attributes
    ----------
    model : StructuralModel
        The model of the reported level.
    modes : Modes
        Frequencies [rad/s, Hz] and mode shapes, rigid-body modes first.
    estimate : Estimate
        Relative discretisation error of the first elastic frequencies.
    """

    model: StructuralModel
    modes: Modes
    estimate: Estimate

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Every natural frequency [Hz], the rigid-body zeros first."""
        return self.modes.frequencies_hz

    @property
    def elastic_frequencies_hz(self) -> np.ndarray:
        """The elastic natural frequencies [Hz]."""
        return self.modes.elastic_frequencies_hz

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (``mdo modes --json`` without the problem's header)."""
        return {
            "level": self.model.aircraft.ritz.label,
            "terms": self.model.aircraft.ritz.terms,
            **self.modes.to_dict(),
            "error_estimate": {"elastic_frequencies": self.estimate.to_dict()},
        }


def analyse_modes(problem: Problem | str | Path) -> ModesAnalysis:
    """Natural frequencies of a problem (or problem file) with their error estimate."""
    with single_blas_thread():
        refined = refined_modes(_problem(problem).aircraft)
    return ModesAnalysis(refined.model, refined.result, refined.estimate)


@dataclass(frozen=True)
class FlutterAnalysis:
    """Flutter search on the level ``terms = "auto"`` (or the file's level) reports.

    Attributes
    ----------
    model : StructuralModel
        The model of the reported level.
    result : FlutterResult
        First onset, mechanism, crossings and the tracked roots.
    estimate : Estimate
        Relative discretisation error of the onset q.
    """

    model: StructuralModel
    result: FlutterResult
    estimate: Estimate

    @property
    def q_flutter(self) -> float | None:
        """Dynamic pressure of the first onset [problem units]; None when stable."""
        return self.result.q_flutter

    @property
    def mechanism(self) -> str:
        """``body-freedom``, ``bending-torsion``, ``divergence`` or ``none``."""
        return self.result.mechanism

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (``mdo flutter --json`` without the problem's header)."""
        return {
            "level": self.model.aircraft.ritz.label,
            **self.result.to_dict(),
            "error_estimate": {"q_flutter": self.estimate.to_dict()},
        }


def analyse_flutter(problem: Problem | str | Path) -> FlutterAnalysis:
    """Flutter search from q = 0 to the file's q_max, with the error estimate of q."""
    problem = _problem(problem)
    if problem.flight is None:
        raise ProblemError(problem.path, "flight", "a [flight] section is required for flutter")
    with single_blas_thread():
        refined = refined_flutter(problem.aircraft, problem.flight)
    return FlutterAnalysis(refined.model, refined.result, refined.estimate)


@dataclass(frozen=True)
class Optimum:
    """An optimization, verified on the finer level (``status`` says whether it is one).

    Attributes
    ----------
    job : Job
        Problem, model of the final level, design space and NLP settings.
    result : OptimizationResult
        Design, flutter before and after, weight, solver record.
    """

    job: Job
    result: OptimizationResult

    @property
    def status(self) -> str:
        """``converged`` (a verified optimum) or ``failed`` (``result.reason`` says why)."""
        return self.result.status

    @property
    def q_flutter(self) -> float | None:
        """Verified flutter q of the optimum (None when it failed)."""
        return self.result.optimum.q_flutter if self.result.optimum else None

    @property
    def weight(self) -> float:
        """Laminate weight of both wings [problem force unit]."""
        return self.result.weight

    @property
    def design(self) -> dict[str, float]:
        """Design variables by name (thicknesses in length, angles in radians)."""
        return dict(zip(self.job.space.names, map(float, self.result.x), strict=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (the ``summary.json`` of ``mdo run``)."""
        from mdo.run import summary

        return summary(self.job, self.result)


def run_optimization(
    path: str | Path, overrides: dict[str, Any] | None = None, *, verbose: bool = False
) -> Optimum:
    """Optimize a problem file with a [design] section (``mdo run`` without the files).

    ``verbose=True`` prints the solver's log (Ipopt's ``print_level`` from the file).
    """
    from mdo.run import prepare, solve

    quiet = {} if verbose else {"design.ipopt.print_level": 0}
    with single_blas_thread():
        job = prepare(path, {**quiet, **(overrides or {})})
        model, res = solve(job)
    return Optimum(dataclasses.replace(job, model=model), res)


def run_tradeoff(
    path: str | Path,
    out_dir: str | Path,
    *,
    budgets: list[float] | None = None,
    q_required: list[float] | None = None,
    overrides: dict[str, Any] | None = None,
    verbose: bool = False,
) -> TradeoffResult:
    """One optimization per weight budget (max flutter q) or per required q (min weight).

    Serial, in this process; every point is written to ``out_dir`` as it finishes
    and reused by the next call with the same inputs (``mdo tradeoff`` resumes the
    same way). Exactly one of ``budgets`` and ``q_required`` is given.
    """
    from mdo.run import prepare
    from mdo.studies import tradeoff as tr

    if (budgets is None) == (q_required is None):
        raise ValueError("give exactly one of budgets and q_required")
    flag, values = ("--budgets", budgets) if budgets is not None else ("--q-required", q_required)
    quiet = {} if verbose else {"design.ipopt.print_level": 0}
    settings = {**quiet, **(overrides or {})}
    with single_blas_thread():
        tr.check_values(prepare(path, settings), path, flag, values)
        study = tr.make_study(path, tr.OBJECTIVES[flag], list(values), settings, 1)
        return tr.run_tradeoff(study, Path(out_dir), progress=verbose)
