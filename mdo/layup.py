"""The ply job, ``mdo plies FILE``: from the continuous optimum to a sized, verified laminate.

Steps (docs/plies.md):

1. the continuous optimum of the zoned thickness variables (``optimize``, the
   NLP of ``mdo run`` on one thickness per zone and sized group, bounds
   min_plies t .. max_plies t, the file's budget and settings);
2. naive rounding of it (nearest ply counts, then repaired without adding weight);
3. the same rules on real-valued counts (``size_plies(integer=False)``), which
   splits the gap into what the rules cost and what whole plies cost;
4. the integer sizing (``size_plies``);
5. each design re-analysed on the next finer discretisation level.

``write_plies`` writes ``results/NAME/plies/`` (swapped in whole, like ``mdo run``'s
folder): ``summary.json``, ``report.txt``, ``ply_table.csv``, ``stacking.txt``
and ``ply_drops.png``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.files import json_number, jsonable, replace_folder
from mdo.optimization.optimize import OptimizationResult, optimize, verification_q_max
from mdo.optimization.plies import (
    Candidate,
    PlySpace,
    Sizing,
    evaluate,
    least_weight,
    naive_rounding,
    ply_space,
    size_plies,
    violations,
)
from mdo.plots import plot_ply_drops
from mdo.problem import ProblemError
from mdo.refinement import finer
from mdo.run import Job, prepare
from mdo.structure.model import StructuralModel, build_structural_model
from mdo.structure.modes import AnalysisError
from mdo.structure.zones import footprints, pieces, stacking, zone_averages

#: The designs of a ply job, in the order they are reported.
DESIGNS = ("continuous", "rounded", "naive", "relaxed", "sized")

#: The files of a ply job's folder.
FILES = ("summary.json", "report.txt", "ply_table.csv", "stacking.txt", "ply_drops.png")

#: What each design is (summary.json, report.txt).
DESCRIPTIONS = {
    "continuous": "continuous optimum of the zone thicknesses (Ipopt; bounds and budget only)",
    "rounded": "continuous optimum rounded to the nearest ply counts (no repair)",
    "naive": "naive rounding repaired without adding weight until the rules hold",
    "relaxed": "the rules on real-valued ply counts (sequential LP): the best without whole plies",
    "sized": "integer ply counts sized by sequential MILP, every candidate verified",
}


@dataclass(frozen=True)
class PliesJob:
    """A prepared ply job: the ``mdo run`` job of the file and its ply space."""

    job: Job
    plies: PlySpace
    budget: float


def prepare_plies(path: str | Path, overrides: dict[str, Any] | None = None) -> PliesJob:
    """``run.prepare`` plus the ply space; one-line errors naming the field.

    Raises ProblemError without a [manufacturing] section, for another objective
    than max-flutter, and when no integer design satisfies the rules within the
    budget (the binding rule named).
    """
    job = prepare(path, overrides)
    rules = job.problem.manufacturing
    if rules is None:
        raise ProblemError(path, "manufacturing", "a [manufacturing] section is required")
    if job.spec.objective != "max-flutter" or job.spec.weight_budget is None:
        raise ProblemError(
            path,
            "design.objective",
            "mdo plies sizes for the highest flutter q under a weight budget: use 'max-flutter'",
        )
    ps = ply_space(job.model, rules)
    budget = float(job.spec.weight_budget)
    force = job.model.aircraft.units.force
    w_min = least_weight(ps)
    if w_min > budget:
        design = job.problem.spec.design
        binding = next((g for g in rules.groups if g.min_plies > 0), None)
        field = (
            f"{binding.source}.min_plies"
            if binding is not None
            else ("design.weight_budget" if design.weight_budget else "design.weight_budget_ratio")
        )
        raise ProblemError(
            path,
            field,
            f"infeasible: no integer design satisfies the rules within the budget: with"
            f" min_plies in every zone the laminate weighs {w_min:.6g} {force}, above the"
            f" weight budget {budget:.6g} {force}",
        )
    return PliesJob(job, ps, budget)


@dataclass(frozen=True)
class Design:
    """One reported design.

    Attributes
    ----------
    candidate : Candidate
        Counts (real-valued for ``continuous`` and ``relaxed``), thicknesses,
        flutter search and weight.
    violations : list of str
        Rules and budget it breaks (``plies.violations``; rounding only for the
        continuous design is not asked to hold the rules).
    finer_q : float or None
        Its first onset on the next finer level [force/length^2].
    """

    candidate: Candidate
    violations: list[str]
    finer_q: float | None

    @property
    def change(self) -> float | None:
        """|q_finer - q| / q_finer, the estimated discretisation error of its q."""
        q, qf = self.candidate.flutter.q_flutter, self.finer_q
        return None if not q or not qf else abs(qf - q) / qf


@dataclass(frozen=True)
class PliesResult:
    """Outcome of ``run_plies``."""

    plies_job: PliesJob
    continuous: OptimizationResult
    designs: dict[str, Design]
    relaxed: Sizing
    sizing: Sizing
    finer_level: str | None
    seconds: dict[str, float]

    @property
    def gap(self) -> float:
        """(q_continuous - q_sized) / q_continuous: the headline number."""
        qc = self.designs["continuous"].candidate.q
        return (qc - self.designs["sized"].candidate.q) / qc

    @property
    def ok(self) -> bool:
        """The continuous optimum verified, and the sized design holds every rule."""
        return self.continuous.status == "converged" and not self.designs["sized"].violations


def _finer_model(model: StructuralModel) -> StructuralModel | None:
    fine = finer(model.aircraft)
    return None if fine is None else build_structural_model(fine, model.flight)


def run_plies(pj: PliesJob, verbose: bool = False) -> PliesResult:
    """The whole ply job of a prepared file (module docstring); raises AnalysisError.

    ``verbose`` lets Ipopt print its iterations (the file's ``design.ipopt.print_level``
    decides otherwise; 0 by default here).
    """
    t0 = time.perf_counter()
    job, ps, budget = pj.job, pj.plies, pj.budget
    model = job.model
    quiet = {} if verbose else {"print_level": 0}
    spec = dataclasses.replace(job.spec, ipopt={**quiet, **job.spec.ipopt})
    cont = optimize(model, ps.space, spec)
    if cont.optimum is None or cont.optimum.q_flutter is None:
        raise AnalysisError(f"the continuous optimum has no flutter onset: {cont.reason}")
    t1 = time.perf_counter()
    q_max = verification_q_max(model, cont.beta)
    rounded, repaired = naive_rounding(ps, cont.x)
    relaxed = size_plies(model, ps, budget, cont.x, cont.optimum, q_max, integer=False)
    sizing = size_plies(model, ps, budget, cont.x, cont.optimum, q_max)
    t2 = time.perf_counter()
    candidates = {
        "continuous": Candidate(ps.plies(cont.x), cont.x, cont.optimum, cont.weight),
        "rounded": evaluate(model, ps, rounded, q_max),
        "naive": evaluate(model, ps, repaired, q_max),
        "relaxed": relaxed.best,
        "sized": sizing.best,
    }
    fine = _finer_model(model)
    designs = {}
    for name, c in candidates.items():
        broken = violations(ps, c.n, budget)
        if name in ("continuous", "relaxed"):  # real-valued counts are not whole plies
            broken = [v for v in broken if "not integers" not in v]
        q_fine = None if fine is None else analyse_flutter(fine, ps.space.p(c.x), q_max).q_flutter
        designs[name] = Design(c, broken, q_fine)
    seconds = {
        "continuous": t1 - t0,
        "relaxed": relaxed.seconds,
        "sizing": sizing.seconds,
        "checks": time.perf_counter() - t2,
        "total": time.perf_counter() - t0,
    }
    level = None if fine is None else fine.aircraft.ritz.label
    return PliesResult(pj, cont, designs, relaxed, sizing, level, seconds)


# --- records ------------------------------------------------------------------------------


def _design_record(result: PliesResult, name: str) -> dict[str, Any]:
    d = result.designs[name]
    c, ps = d.candidate, result.plies_job.plies
    integer = name not in ("continuous", "relaxed")
    counts = {
        f"layer{j}": (np.rint(n) if integer else n).tolist()
        for j, n in _layer_plies(ps, c.n).items()
    }
    fl = c.flutter.to_dict()
    return {
        "what": DESCRIPTIONS[name],
        "q_flutter": json_number(c.flutter.q_flutter),
        "lambda_a": fl["lambda_a"],
        "weight": c.weight,
        "within_budget": c.weight <= result.plies_job.budget * (1.0 + 1e-12),
        "mechanism": c.flutter.mechanism,
        "description": c.flutter.description,
        "verified": "full flutter search (analyse_flutter)",
        "q_flutter_finer": json_number(d.finer_q),
        "error_estimate": json_number(d.change),
        "rules_satisfied": not [v for v in d.violations if not v.startswith("weight")],
        "violations": d.violations,
        "plies": counts,
        "thickness": c.x.tolist(),
    }


def _layer_plies(ps: PlySpace, n: np.ndarray) -> dict[int, np.ndarray]:
    """Real-valued counts of each sized layer, (rows, columns)."""
    out = {}
    for g, arr in zip(ps.rules.groups, ps.groups(n), strict=True):
        for j in g.layers:
            out[j] = np.asarray(arr, dtype=float)
    return out


def _relative(a: float, b: float, over: bool = False) -> float | None:
    """(a - b) / a, or (b - a) / a with ``over``; None when either is missing."""
    if not a or not math.isfinite(a) or not math.isfinite(b):
        return None
    return (b - a) / a if over else (a - b) / a


def plies_summary(result: PliesResult) -> dict[str, Any]:
    """JSON-ready record of a ply job (problem units)."""
    pj = result.plies_job
    ac = pj.job.model.aircraft
    rules = pj.plies.rules
    q = {k: result.designs[k].candidate.q for k in DESIGNS}
    sz = result.sizing
    solve = sz.solve_seconds
    return {
        "name": ac.name,
        "units": ac.units.describe(),
        "weight_budget": pj.budget,
        "weight_note": f"laminate weight of both wings [{ac.units.force}]",
        "level": ac.ritz.label,
        "finer_level": result.finer_level,
        "continuous_status": result.continuous.status,
        "continuous_reason": result.continuous.reason,
        "rules": {
            "xi_breaks": list(rules.grid.xi_breaks),
            "eta_breaks": list(rules.grid.eta_breaks),
            "zones": rules.grid.size,
            "groups": [
                {
                    "layers": list(g.layers),
                    "ply_thickness": g.ply_thickness,
                    "min_plies": g.min_plies,
                    "max_plies": g.max_plies,
                }
                for g in rules.groups
            ],
            "balance": [list(p) for p in rules.balance],
            "max_drop": rules.max_drop,
            "continuity": rules.continuity,
            "key_zone": rules.grid.label(
                rules.key_zone[0] * rules.grid.columns + rules.key_zone[1]
            ),
        },
        "designs": {k: _design_record(result, k) for k in DESIGNS},
        "gap": {
            "continuous_to_sized": _relative(q["continuous"], q["sized"]),
            "continuous_to_relaxed": _relative(q["continuous"], q["relaxed"]),
            "relaxed_to_sized": _relative(q["relaxed"], q["sized"]),
            "sized_over_naive": _relative(q["naive"], q["sized"], over=True),
            "continuous_to_sized_finer": _relative(
                result.designs["continuous"].finer_q or math.nan,
                result.designs["sized"].finer_q or math.nan,
            ),
        },
        "sizing": {
            "milp_solves": sz.solves,
            "relaxed_lp_solves": result.relaxed.solves,
            "flutter_searches": sz.evaluations,
            "stop": sz.reason,
            "relaxed_stop": result.relaxed.reason,
            "first_solve_seconds": solve[0] if solve else None,
            "later_solve_median_seconds": float(np.median(solve[1:])) if len(solve) > 1 else None,
            "first_compile_seconds": sz.compile_seconds[0] if solve else None,
            "later_compile_median_seconds": (
                float(np.median(sz.compile_seconds[1:])) if len(solve) > 1 else None
            ),
            "solver_median_seconds": float(np.median(sz.solver_seconds)) if solve else None,
            "steps": sz.steps,
        },
        "seconds": result.seconds,
    }


def ply_table(result: PliesResult) -> str:
    """CSV: one row per zone, its geometry and the ply counts of each design and layer."""
    pj = result.plies_job
    ps, ac = pj.plies, pj.job.model.aircraft
    grid = ps.rules.grid
    areas = grid.areas(ac.planform).ravel()
    per = {k: _layer_plies(ps, result.designs[k].candidate.n) for k in DESIGNS}
    layers = ps.rules.layers
    head = ["zone", "row", "column", "xi_from", "xi_to", "eta_from", "eta_to", "area"]
    for j in layers:
        head += [f"layer{j}_{k}" for k in DESIGNS] + [f"layer{j}_sized_thickness"]
    lines = [",".join(head)]
    for z in range(grid.size):
        i, c = grid.row_col(z)
        row = [grid.label(z), str(i + 1), str(c + 1)]
        row += [f"{v:.6g}" for v in (grid.xi_breaks[c], grid.xi_breaks[c + 1])]
        row += [f"{v:.6g}" for v in (grid.eta_breaks[i], grid.eta_breaks[i + 1])]
        row.append(f"{areas[z]:.6g}")
        for j in layers:
            t = ps.rules.group_of(j).ply_thickness
            for k in DESIGNS:
                v = per[k][j].ravel()[z]
                row.append(f"{v:.4f}" if k in ("continuous", "relaxed") else f"{int(round(v))}")
            row.append(f"{t * round(per['sized'][j].ravel()[z]):.6g}")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def stacking_text(result: PliesResult) -> str:
    """The stacking listing of the sized design, zone by zone, and the ply footprints."""
    pj = result.plies_job
    ps, ac = pj.plies, pj.job.model.aircraft
    rules, grid = ps.rules, ps.rules.grid
    counts = ps.by_layer(result.designs["sized"].candidate.n)
    angles = {j: math.degrees(layer.angle) for j, layer in enumerate(ac.layers, start=1)}
    means = {
        j: zone_averages(ac.planform, layer.field, layer.control, grid).ravel()
        for j, layer in enumerate(ac.layers, start=1)
        if j not in counts
    }
    u = ac.units.length
    lines = [
        f"{ac.name}: stacking of the sized laminate, zone by zone, one side of the midplane"
        " from the midplane outward (mirrored below it).",
        "Ply L5-k is ply k of layer 5 in the nested reading: it covers every zone holding at"
        " least k plies of that layer; L5-1 (the longest) is laid outermost in the layer.",
        "",
    ]
    for z, entry in enumerate(stacking(rules, counts, angles)):
        i, c = grid.row_col(z)
        lines.append(
            f"{entry['zone']} (xi {grid.xi_breaks[c]:g}-{grid.xi_breaks[c + 1]:g}, eta"
            f" {grid.eta_breaks[i]:g}-{grid.eta_breaks[i + 1]:g}):"
        )
        for layer in entry["sequence"]:
            j = layer["layer"]
            mat = ac.layers[j - 1].material.name
            head = f"  layer {j} {mat} {layer['angle_deg']:+.1f} deg:"
            if layer["plies"] is None:
                lines.append(f"{head} not sized (mean {means[j][z]:.4g} {u} in this zone)")
            else:
                plies = layer["plies"]
                t = rules.group_of(j).ply_thickness
                lines.append(
                    f"{head} {len(plies)} plies ({len(plies) * t:.4g} {u}): {' '.join(plies)}"
                )
        lines.append("")
    lines.append("Ply footprints (zones each ply covers; pieces = edge-connected parts):")
    for j, n in counts.items():
        for k, mask in enumerate(footprints(n), start=1):
            zones = " ".join(grid.label(z) for z in np.nonzero(mask.ravel())[0])
            lines.append(f"  L{j}-{k}: {pieces(mask)} piece(s): {zones}")
    return "\n".join(lines) + "\n"


def plies_report(s: dict[str, Any]) -> str:
    """Short text report of a ply job summary."""
    u = s["units"]
    r = s["rules"]
    lines = [
        f"{s['name']}: ply sizing on {r['zones']} zones, {s['level']}; budget"
        f" {s['weight_budget']:.6g} {u['force']}; max_drop {r['max_drop']}, continuity"
        f" {r['continuity']} (key zone {r['key_zone']})",
        f"  {'design':>10} {'q_F [' + u['pressure'] + ']':>16} {'weight':>10} {'budget':>7}"
        f" {'rules':>6} {'finer q':>10} {'est.':>7}  mechanism",
    ]
    for k in DESIGNS:
        d = s["designs"][k]
        q = d["q_flutter"]
        est = d["error_estimate"]
        fq = d["q_flutter_finer"]
        lines.append(
            f"  {k:>10} {q if q is not None else float('nan'):>16.6g} {d['weight']:>10.6g}"
            f" {'ok' if d['within_budget'] else 'OVER':>7}"
            f" {'ok' if d['rules_satisfied'] else 'BROKEN':>6}"
            f" {fq if fq is not None else float('nan'):>10.6g}"
            f" {'-' if est is None else f'{100 * est:.2g} %':>7}  {d['description']}"
        )
    for k in ("rounded", "naive"):
        broken = s["designs"][k]["violations"]
        if broken:
            more = f" (and {len(broken) - 3} more)" if len(broken) > 3 else ""
            lines.append(f"  {k} breaks: " + "; ".join(broken[:3]) + more)
    sz = s["sizing"]
    later = sz["later_solve_median_seconds"]
    lines.append(
        f"  sizing: {sz['milp_solves']} MILP solves (first {1e3 * sz['first_solve_seconds']:.3g}"
        f" ms with {1e3 * sz['first_compile_seconds']:.3g} ms compiling; later median"
        f" {1e3 * (later or math.nan):.3g} ms with"
        f" {1e3 * (sz['later_compile_median_seconds'] or math.nan):.3g} ms for the parameters),"
        f" {sz['flutter_searches']} verified candidates; stopped: {sz['stop']}"
    )
    if s["continuous_status"] != "converged":
        lines.append(f"  the continuous optimum FAILED: {s['continuous_reason']}")
    sec = s["seconds"]
    lines.append(
        f"  time: continuous {sec['continuous']:.1f} s, relaxed {sec['relaxed']:.1f} s, sizing"
        f" {sec['sizing']:.1f} s, checks (rounded, naive, finer level) {sec['checks']:.1f} s, total"
        f" {sec['total']:.1f} s"
    )
    g = s["gap"]
    lines.append(
        f"  gap continuous -> sized: {100 * g['continuous_to_sized']:.2f} % of flutter q"
        f" (rules {100 * g['continuous_to_relaxed']:.2f} %, whole plies"
        f" {100 * g['relaxed_to_sized']:.2f} %); sized vs naive rounding"
        f" {100 * g['sized_over_naive']:+.1f} %"
    )
    if g["continuous_to_sized_finer"] is not None:
        lines.append(
            f"  on the finer level {s['finer_level']}: gap"
            f" {100 * g['continuous_to_sized_finer']:.2f} %"
        )
    return "\n".join(lines) + "\n"


def write_plies(result: PliesResult, out_dir: Path) -> dict[str, Any]:
    """Write the ply job's folder (module docstring), swapped in whole; returns the summary."""
    s = plies_summary(result)
    pj = result.plies_job
    ps = pj.plies
    with replace_folder(out_dir) as tmp:
        panels = [
            (k, _layer_plies(ps, result.designs[k].candidate.n), s["designs"][k])
            for k in ("continuous", "naive", "sized")
        ]
        plot_ply_drops(pj.job.model.aircraft, ps.rules, panels, tmp / "ply_drops.png")
        s["files"] = [
            str(out_dir / n)
            for n in (
                "summary.json",
                "report.txt",
                "ply_table.csv",
                "stacking.txt",
                "ply_drops.png",
            )
        ]
        (tmp / "ply_table.csv").write_text(ply_table(result), encoding="utf-8")
        (tmp / "stacking.txt").write_text(stacking_text(result), encoding="utf-8")
        (tmp / "summary.json").write_text(json.dumps(jsonable(s), indent=2), encoding="utf-8")
        (tmp / "report.txt").write_text(plies_report(s), encoding="utf-8")
    return s
