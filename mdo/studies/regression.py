"""Regression of optimum values: committed references and ``mdo regress``.

``results/regression/NAME.json`` holds the optimum of a shipped problem as a
real run produced it (flutter q, lambda_a, weight, mechanism, the first elastic
frequencies, design vector, level, status, the versions that produced it) and
the tolerance of each quantity. ``mdo regress`` re-runs the problems and
compares, and re-analyses the committed optimum design on its level: the
analysis has no optimizer in it and repeats to ~1e-12, so any change of the
physics (a material constant moved by 1 %) shows there even where the optimizer
itself only repeats to its measured run-to-run variation.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi
import cvxpy
import numpy as np
import scipy

from mdo import __version__
from mdo.aeroelastic.analysis import analyse_flutter
from mdo.files import write_atomic
from mdo.optimization.optimize import verify_conditions
from mdo.refinement import elastic_frequencies
from mdo.run import prepare, solve
from mdo.structure.model import StructuralModel
from mdo.structure.modes import free_vibration

#: Default tolerances, from the measured variation of the OR1 optimizations between
#: runs and between one and two BLAS threads (q, weight: 1e-10; design: 1e-10 of
#: the variable scales; benchmarks/regression_variation.py), with a wide margin:
#: relative on scalars and frequencies, absolute in units of each variable's scale
#: on the design vector; ``analysis`` applies to the re-analysis of the committed
#: design. A reference may widen them (``tolerances`` in its file) where its own
#: measured variation is larger.
DEFAULT_TOLERANCES = {
    "q_flutter": 1e-6,
    "lambda_a": 1e-6,
    "weight": 1e-6,
    "frequencies": 1e-6,
    "design": 1e-4,
    "analysis": 1e-8,
}

#: Elastic frequencies recorded with an optimum.
FREQUENCIES = 6


@dataclass(frozen=True)
class Difference:
    """One compared quantity."""

    problem: str
    quantity: str
    reference: Any
    value: Any
    difference: float
    tolerance: float
    ok: bool


def versions() -> dict[str, str]:
    """Versions of the software that produced a result."""
    return {
        "mdo": __version__,
        "casadi": casadi.__version__,
        "ipopt": "bundled with casadi",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cvxpy": cvxpy.__version__,
    }


def _frequencies(model: StructuralModel, p: np.ndarray) -> list[float]:
    """First ``FREQUENCIES`` elastic natural frequencies [Hz] of a design."""
    return [float(f) for f in elastic_frequencies(free_vibration(model, p), FREQUENCIES)]


def run_problem(path: Path, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Optimize one problem file and return its regression record (no files written)."""
    job = prepare(path, {"design.ipopt.print_level": 0, **(overrides or {})})
    model, res = solve(job)
    flutter = res.optimum.to_dict() if res.optimum else {}
    finer = res.finer.to_dict() if res.finer else {}
    return {
        "problem": str(path),
        "level": res.level,
        "terms": model.aircraft.ritz.terms,
        "finer_level": finer.get("finer_level"),
        "q_flutter_finer": finer.get("q_flutter_finer"),
        "discretisation_error": finer.get("relative_change"),
        "status": res.status,
        "solver_status": res.solver_status,
        "q_flutter": flutter.get("q_flutter"),
        "lambda_a": flutter.get("lambda_a"),
        "mechanism": flutter.get("mechanism"),
        "weight": res.weight,
        "frequencies_hz": _frequencies(model, job.space.p(res.x)),
        # envelope_margin: the first onset at each Mach number and the matched-point margins
        "conditions": {c.label: c.flutter.q_flutter for c in res.per_condition if c.flutter},
        "envelope_margins": {f"Mach {pt.mach:g}": pt.margin for pt in res.envelope},
        "design": {n: float(v) for n, v in zip(job.space.names, res.x, strict=True)},
        "design_scale": {
            n: float(v) for n, v in zip(job.space.names, job.space.scale, strict=True)
        },
        "versions": versions(),
    }


def reanalyse(path: Path, ref: dict[str, Any]) -> dict[str, Any]:
    """Flutter q and frequencies of the reference's design on the reference's level."""
    job = prepare(path, {"ritz.terms": ref["terms"], "design.ipopt.print_level": 0})
    p = job.space.p(np.array([ref["design"][n] for n in job.space.names]))
    freqs = _frequencies(job.model, p)
    if not job.spec.conditions:
        q_top = 1.5 * ref["q_flutter"] if ref.get("q_flutter") else None
        return {
            "q_flutter": analyse_flutter(job.model, p, q_top).q_flutter,
            "frequencies_hz": freqs,
        }
    # every Mach number of envelope_margin, as the verification searches them; q_flutter
    # the critical one's
    _, _, critical, checks = verify_conditions(job.model, job.spec, p, True, "")
    conditions = {c.label: None if c.flutter is None else c.flutter.q_flutter for c in checks}
    return {
        "q_flutter": None if critical is None else critical.q_flutter,
        "conditions": conditions,
        "frequencies_hz": freqs,
    }


def _relative(name: str, quantity: str, a: float | None, b: float | None, tol: float) -> Difference:
    if a is None or b is None:
        return Difference(name, quantity, a, b, math.inf, tol, a == b)
    d = abs(b - a) / max(abs(a), 1e-300)
    return Difference(name, quantity, a, b, d, tol, d <= tol)


def _frequency_rows(
    name: str, prefix: str, ref: list[float], new: list[float], tol: float
) -> list[Difference]:
    """One relative difference per recorded frequency, named ``{prefix}f1 [Hz]``..."""
    pairs = enumerate(zip(ref, new, strict=True), start=1)
    return [_relative(name, f"{prefix}f{k} [Hz]", a, b, tol) for k, (a, b) in pairs]


def _condition_rows(
    name: str, prefix: str, ref: dict[str, Any], new: dict[str, Any], tol: float
) -> list[Difference]:
    """The first onset at each flight condition (``envelope_margin``): ``q_flutter Mach M``."""
    got = new.get("conditions", {})
    return [
        _relative(name, f"{prefix}q_flutter {k}", v, got.get(k), tol)
        for k, v in ref.get("conditions", {}).items()
    ]


def compare_analysis(name: str, ref: dict[str, Any], again: dict[str, Any]) -> list[Difference]:
    """The re-analysed committed design (``reanalyse``) against the reference's values."""
    tol = {**DEFAULT_TOLERANCES, **ref.get("tolerances", {})}["analysis"]
    out = [_relative(name, "design q_flutter", ref.get("q_flutter"), again["q_flutter"], tol)]
    out += _condition_rows(name, "design ", ref, again, tol)
    return out + _frequency_rows(
        name, "design ", ref["frequencies_hz"], again["frequencies_hz"], tol
    )


def compare(name: str, ref: dict[str, Any], new: dict[str, Any]) -> list[Difference]:
    """Differences of ``new`` against ``ref`` with the reference's tolerances."""
    tol = {**DEFAULT_TOLERANCES, **ref.get("tolerances", {})}
    out = []
    for key in ("status", "mechanism"):
        out.append(
            Difference(
                name, key, ref.get(key), new.get(key), 0.0, 0.0, ref.get(key) == new.get(key)
            )
        )
    for key in ("q_flutter", "lambda_a", "weight"):
        out.append(_relative(name, key, ref.get(key), new.get(key), tol[key]))
    out += _condition_rows(name, "", ref, new, tol["q_flutter"])
    out += [
        _relative(name, f"margin {k}", v, new.get("envelope_margins", {}).get(k), tol["q_flutter"])
        for k, v in ref.get("envelope_margins", {}).items()
    ]
    if "frequencies_hz" in ref:  # references before 2026-12-17 have none
        out += _frequency_rows(
            name, "", ref["frequencies_hz"], new["frequencies_hz"], tol["frequencies"]
        )
    names = sorted(set(ref.get("design", {})) | set(new.get("design", {})))
    for n in names:
        a, b = ref["design"].get(n), new["design"].get(n)
        if a is None or b is None:
            out.append(Difference(name, f"design {n}", a, b, math.inf, tol["design"], False))
            continue
        scale = ref.get("design_scale", {}).get(n, 1.0)
        d = abs(b - a) / scale
        out.append(Difference(name, f"design {n}", a, b, d, tol["design"], d <= tol["design"]))
    return out


def reference_path(problem: Path, ref_dir: Path) -> Path:
    """results/regression/<file stem>.json."""
    return ref_dir / f"{problem.stem}.json"


def write_reference(
    record: dict[str, Any], path: Path, tolerances: dict[str, float] | None = None
) -> None:
    """Write a reference atomically (temporary file, then rename)."""
    record = {**record, "tolerances": {**DEFAULT_TOLERANCES, **(tolerances or {})}}
    text = json.dumps(record, indent=2) + "\n"
    write_atomic(path, lambda f: f.write(text.encode("utf-8")))


def format_table(rows: list[Difference]) -> str:
    """Readable table of the compared quantities."""
    lines = [
        f"{'problem':>24} {'quantity':>22} {'reference':>14} {'now':>14} {'diff':>9} "
        f"{'tol':>8}  result"
    ]
    for r in rows:
        ref = f"{r.reference:.8g}" if isinstance(r.reference, float) else str(r.reference)
        val = f"{r.value:.8g}" if isinstance(r.value, float) else str(r.value)
        diff = "" if r.tolerance == 0.0 else f"{r.difference:.2e}"
        tol = "" if r.tolerance == 0.0 else f"{r.tolerance:.0e}"
        lines.append(
            f"{r.problem:>24} {r.quantity:>22} {ref:>14} {val:>14} {diff:>9} "
            f"{tol:>8}  {'ok' if r.ok else 'REGRESSION'}"
        )
    return "\n".join(lines) + "\n"
