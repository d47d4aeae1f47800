"""Parameter studies built on the analyses: convergence with n, one-input sweeps."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mdo.problem import load_problem
from mdo.refinement import refined_flutter, refined_modes
from mdo.structure.model import build_structural_model
from mdo.structure.modes import AnalysisError, free_vibration
from mdo.threads import single_blas_thread
from mdo.units import UnitSystem


@dataclass(frozen=True)
class Convergence:
    """First elastic frequencies against n for one or more bases.

    Attributes
    ----------
    terms : list of int
        The n values.
    Omega, hz : dict
        Basis -> array (len(terms), modes); NaN where the analysis failed.
    mass_condition : dict
        Basis -> scaled mass-matrix condition number per n (inf when singular).
    failures : dict
        Basis -> {n: reason}.
    """

    terms: list[int]
    Omega: dict[str, np.ndarray]
    hz: dict[str, np.ndarray]
    mass_condition: dict[str, list[float]]
    failures: dict[str, dict[int, str]]


def convergence_study(
    path: str | Path, terms: Sequence[int], bases: Sequence[str], modes: int = 5
) -> Convergence:
    """Free-vibration frequencies of a problem file for each n and basis."""
    Omega, hz, cond, failures = {}, {}, {}, {}
    for basis in bases:
        om = np.full((len(terms), modes), np.nan)
        fr = np.full((len(terms), modes), np.nan)
        cond[basis], failures[basis] = [], {}
        for i, n in enumerate(terms):
            problem = load_problem(path, {"ritz.terms": n, "ritz.basis": basis})
            model = build_structural_model(problem.aircraft)
            try:
                res = free_vibration(model)
            except AnalysisError as exc:
                failures[basis][n] = str(exc)
                cond[basis].append(math.inf)
                continue
            k = min(modes, len(res.omega) - res.rigid)
            om[i, :k] = res.Omega[res.rigid : res.rigid + k]
            fr[i, :k] = res.frequencies_hz[res.rigid : res.rigid + k]
            cond[basis].append(res.mass_condition)
        Omega[basis], hz[basis] = om, fr
    return Convergence(list(terms), Omega, hz, cond, failures)


def convergence_table(study: Convergence) -> str:
    """Markdown table: n, then Omega of each mode per basis, and the mass condition."""
    bases = list(study.Omega)
    modes = next(iter(study.Omega.values())).shape[1]
    head = ["n"]
    for b in bases:
        head += [f"{b} Ω{j + 1}" for j in range(modes)] + [f"{b} cond(M)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, n in enumerate(study.terms):
        row = [str(n)]
        for b in bases:
            row += ["—" if math.isnan(v) else f"{v:.4f}" for v in study.Omega[b][i]]
            c = study.mass_condition[b][i]
            row.append("singular" if math.isinf(c) else f"{c:.1e}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def sweep_point(
    value: float | int, path: str, key: str, overrides: dict | None = None
) -> dict[str, float | str | None]:
    """One row of a parameter sweep: first elastic frequency and the flutter result.

    A module-level function of plain arguments, so a Dask worker can run it
    (it rebuilds the model from the problem file).
    """
    with single_blas_thread():
        problem = load_problem(path, {**(overrides or {}), key: value})
        row: dict[str, float | str | None] = {"value": value}
        try:
            refined = refined_modes(problem.aircraft)
            modes = refined.result
            row["f1_hz"] = float(modes.frequencies_hz[modes.rigid])
            row["Omega1"] = float(modes.Omega[modes.rigid])
            row["f1_error_estimate"] = float(refined.estimate.error[0])
            row["level"] = refined.model.aircraft.ritz.label
            if problem.flight is not None:
                fl = refined_flutter(problem.aircraft, problem.flight)
                res = fl.result
                row.update(
                    q_flutter=res.q_flutter,
                    q_error_estimate=fl.estimate.worst,
                    lambda_a=res.lambda_a,
                    flutter_hz=res.frequency_hz,
                    mechanism=res.mechanism,
                    flutter_level=fl.model.aircraft.ritz.label,
                )
        except AnalysisError as exc:
            row["error"] = str(exc)
    return row


def parameter_sweep(
    path: str | Path,
    key: str,
    values: Sequence[float | int],
    overrides: dict | None = None,
    client: Any = None,
) -> list[dict[str, float | str | None]]:
    """Modes and (with a [flight] section) flutter for each value of one input.

    Each row: ``value``, first elastic frequency (Hz, Omega) and the flutter
    result (q, lambda_a, frequency, mechanism), or the analysis error. Every
    value is validated here first; with a Dask ``client`` the points run on
    its workers (independent points: the rows equal a serial run's).
    """
    for v in values:
        load_problem(path, {**(overrides or {}), key: v})
    if client is None:
        return [sweep_point(v, str(path), key, overrides) for v in values]
    # ``key`` is a keyword of Client.map itself: bind the arguments first
    point = functools.partial(sweep_point, path=str(path), key=key, overrides=overrides)
    futures = client.map(point, list(values), pure=False)
    return client.gather(futures)


def sweep_table(key: str, rows: list[dict], units: UnitSystem) -> str:
    """CSV text of a parameter sweep."""
    cols = [
        "value",
        "f1_hz",
        "f1_error_estimate",
        "Omega1",
        "q_flutter",
        "q_error_estimate",
        "lambda_a",
        "flutter_hz",
        "mechanism",
        "level",
        "flutter_level",
        "error",
    ]
    head = [
        key,
        "f1 [Hz]",
        "f1 est. rel. error",
        "Omega1",
        f"q_flutter [{units.pressure}]",
        "q est. rel. error",
        "lambda_a",
        "flutter [Hz]",
        "mechanism",
        "modes level",
        "flutter level",
        "error",
    ]
    lines = [",".join(head)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c)
            cells.append(
                ""
                if v is None
                else f"{v:.8g}"
                if isinstance(v, float)
                else f'"{v}"'
                if c in ("error", "level", "flutter_level")
                else str(v)
            )
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
