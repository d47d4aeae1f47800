"""The main job, ``mdo run FILE``: optimize a problem and write ``results/NAME/``.

Results are written into a temporary folder beside the target and renamed
into place, so an interrupted run leaves either the previous results or the
new ones.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from mdo.aeroelastic.aerodynamics import Flight
from mdo.aeroelastic.envelope import margin_points, matched_point
from mdo.files import jsonable, replace_folder
from mdo.optimization.convex import BudgetError, check_budget
from mdo.optimization.design import (
    DesignSpace,
    VariableGroup,
    design_space,
    laminate_weight_vector,
    prepare_aircraft,
)
from mdo.optimization.optimize import (
    CONDITION_SATURATION,
    Condition,
    OptimizationResult,
    OptimizationSpec,
    optimize_converged,
)
from mdo.problem import DesignIn, Problem, ProblemError, load_problem
from mdo.refinement import refined_flutter
from mdo.structure.aircraft import lambda_a_per_q
from mdo.structure.model import StructuralModel, build_structural_model


@dataclass(frozen=True)
class Job:
    """A prepared optimization: problem, model, design space and NLP settings."""

    problem: Problem
    model: StructuralModel
    space: DesignSpace
    spec: OptimizationSpec
    groups: list[VariableGroup]

    @property
    def thickness_layers(self) -> list[int]:
        """Indices of the layers whose thickness is designed, ascending."""
        return sorted({j for g in self.groups if g.kind == "thickness" for j in g.layers})


def prepare(path: str | Path, overrides: dict[str, Any] | None = None) -> Job:
    """Load a problem with a [design] section and build everything the NLP needs."""
    problem = load_problem(path, overrides)
    design = problem.spec.design
    if design is None:
        raise ProblemError(
            path,
            "design",
            "a [design] section is required: mdo run, allocate, plies and tradeoff optimize"
            " or differentiate its design variables",
        )
    _check_solver_options(path, design)
    groups = variable_groups(design)
    try:
        aircraft = prepare_aircraft(problem.aircraft, groups)
    except ValueError as exc:
        raise ProblemError(path, "design.variables", str(exc)) from None
    conditions = envelope_conditions(problem) if design.envelope_margin else ()
    flights = [c.flight for c in conditions] or [problem.flight]
    # The variables and the budget do not depend on the Ritz level: checked on the
    # file's level first, a bad [design] is reported before the level selection's
    # flutter searches (0.4 s on OR1).
    start = build_structural_model(aircraft, flights[0])
    space = _design_space(path, start, groups)
    spec = optimization_spec(path, design, start, space, conditions)
    model = design_model(start, flights)
    if model is not start:
        space = _design_space(path, model, groups)
        spec = optimization_spec(path, design, model, space, conditions)
    return Job(problem, model, space, spec, groups)


def _design_space(
    path: str | Path, model: StructuralModel, groups: list[VariableGroup]
) -> DesignSpace:
    """``design_space`` of the model; a group it cannot build is an error of the file."""
    try:
        return design_space(model.aircraft, model.layout, model.p0, groups)
    except ValueError as exc:
        raise ProblemError(path, "design.variables", str(exc)) from None


def variable_groups(design: DesignIn) -> list[VariableGroup]:
    """The ``[[design.variables]]`` as variable groups (angles in radians)."""
    return [
        VariableGroup(
            v.kind,
            tuple(v.layers),
            math.radians(v.lower) if v.kind == "angle" else v.lower,
            math.radians(v.upper) if v.kind == "angle" else v.upper,
            tuple(v.degree) if v.degree else None,
        )
        for v in design.variables
    ]


def design_model(start: StructuralModel, flights: list[Flight]) -> StructuralModel:
    """The model the optimization starts on, at the first flight condition.

    ``start`` is the file's level at that condition. With ``terms = "auto"`` the
    finest of the levels whose flutter q of the start design is within
    ``ritz.tolerance`` at each flight condition; else ``start`` itself.
    """
    aircraft = start.aircraft
    if not aircraft.ritz.auto:
        return start
    refined = [refined_flutter(aircraft, f).model for f in flights]
    return dataclasses.replace(max(refined, key=lambda m: m.space.size), flight=flights[0])


def optimization_spec(
    path: str | Path,
    design: DesignIn,
    model: StructuralModel,
    space: DesignSpace,
    conditions: tuple[Condition, ...],
) -> OptimizationSpec:
    """The NLP settings of ``[design]``: the budget (from the ratio of the start
    design's weight) or the required q (from lambda_a), checked against the gauges."""
    ac = model.aircraft
    w_vec = laminate_weight_vector(model, ac.units.g)
    budget = design.weight_budget
    if design.objective == "max-flutter" and budget is None:
        budget = design.weight_budget_ratio * float(w_vec @ space.p(space.x0))
    q_req = design.q_required
    if design.objective == "min-weight" and q_req is None and not conditions:
        q_req = design.lambda_a_required / lambda_a_per_q(ac)
    try:
        check_budget(space, w_vec, budget, ac.units.force)
    except BudgetError as exc:
        field = "design.weight_budget" if design.weight_budget else "design.weight_budget_ratio"
        raise ProblemError(path, field, str(exc)) from None
    d, fr = design.damping, design.frequency
    return OptimizationSpec(
        design.objective,
        budget,
        q_req,
        d.levels,
        d.modes,
        d.margin,
        dict(design.ipopt),
        design.solver,
        fr.min_first_hz,
        fr.min_separation_hz,
        q_cap=design.q_cap,
        conditions=conditions,
    )


def _check_solver_options(path: str | Path, design: DesignIn) -> None:
    """Ipopt's options, and what the SCP path does not support (one-line errors)."""
    _check_ipopt_options(path, design.ipopt)
    fr = design.frequency
    if design.solver == "scp" and design.q_cap is not None:
        raise ProblemError(path, "design.q_cap", "q_cap is supported with solver = 'ipopt' only")
    if design.solver == "scp" and (fr.min_first_hz or fr.min_separation_hz):
        raise ProblemError(
            path,
            "design.frequency",
            "frequency constraints are supported with solver = 'ipopt' only",
        )


def envelope_conditions(problem: Problem) -> tuple[Condition, ...]:
    """The requirement at each Mach number of ``[envelope]`` (``envelope_margin``):
    flutter-free up to (1 + margin)^2 q of the envelope's largest EAS (docs/envelope.md)."""
    points = margin_points(problem.envelope, problem.aircraft.units)
    return tuple(
        Condition(
            f"Mach {pt.mach:g}",
            # searched up to CONDITION_SATURATION q_required, where the finer-level
            # check stops counting (the matched-point analysis searches higher)
            dataclasses.replace(pt.flight, q_max=CONDITION_SATURATION * pt.q_required),
            pt.q_required,
        )
        for pt in points
    )


def solve(job: Job) -> tuple[StructuralModel, OptimizationResult]:
    """Optimize a prepared job: ``optimize_converged``, and with ``envelope_margin``
    the matched-point envelope of the result on its final level (``mdo envelope``'s
    analysis, ``envelope.matched_point``), an independent check of the damping
    constraints: a Mach number without the margin fails the run.

    Returns the model of the final level and the result.
    """
    model, res = optimize_converged(job.model, job.space, job.spec)
    env = job.problem.envelope
    if not job.spec.conditions or res.optimum is None:
        return model, res
    p = job.space.p(res.x)
    res.envelope = tuple(matched_point(model, env, mach, p) for mach in env.mach)
    lacking = [pt for pt in res.envelope if not pt.has_margin]
    if res.status == "converged" and lacking:
        res.status = "failed"
        res.reason = "envelope: " + "; ".join(
            f"Mach {pt.mach:g} has an EAS margin of {100 * pt.margin:+.2f} %, below"
            f" {100 * pt.required_margin:.3g} %"
            for pt in lacking
        )
    return model, res


def _check_ipopt_options(path: str | Path, options: dict[str, Any]) -> None:
    """Let Ipopt itself judge [design.ipopt] on a one-variable problem (clear error)."""
    x = ca.MX.sym("x")
    opts: dict[str, Any] = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    opts.update({f"ipopt.{k}": v for k, v in options.items()})  # the user's, checked too
    try:
        ca.nlpsol("check", "ipopt", {"x": x, "f": x * x}, opts)
    except RuntimeError as exc:
        reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
        given = ", ".join(f"{k} = {v!r}" for k, v in options.items())
        raise ProblemError(
            path, "design.ipopt", f"Ipopt rejects the options ({given}): {reason}"
        ) from None


def summary(job: Job, res: OptimizationResult) -> dict[str, Any]:
    """JSON-ready record of a run (problem units)."""
    ac = job.model.aircraft
    per_q = lambda_a_per_q(ac)
    u = ac.units

    return {
        "name": ac.name,
        "status": res.status,
        "reason": res.reason,
        "solver": res.solver,
        "start_projected": bool(res.projection and res.projection.moved),
        "start_projection_distance": res.projection.distance if res.projection else 0.0,
        "subproblem_seconds": res.subproblem_seconds,
        "solver_status": res.solver_status,
        "solver_iterations": res.iterations,
        "exchange_rounds": res.exchanges,
        "exchanged_levels": list(res.exchanged),
        "objective": job.spec.objective,
        "objective_value": (
            None
            if res.status != "converged"
            else res.beta
            if job.spec.objective == "max-flutter"
            else res.weight
        ),
        "units": u.describe(),
        # several conditions: each has its own required q (below)
        "nlp_flutter_bound": (
            None if res.per_condition else {"q": res.beta, "lambda_a": res.beta * per_q}
        ),
        "flutter_before": res.baseline.to_dict() if res.baseline else None,
        "flutter_after": res.optimum.to_dict() if res.optimum else None,
        "weight_before": res.weight0,
        "weight_after": res.weight,
        "weight_budget": job.spec.weight_budget,
        "weight_note": f"laminate weight of both wings [{u.force}]",
        "q_required": job.spec.q_required,
        "conditions": [c.to_dict() for c in res.per_condition],
        "envelope": [pt.to_dict() for pt in res.envelope],
        "design": [
            {
                "name": n,
                "unit": un,
                "start": float(a),
                "optimum": float(b),
                "lower": float(lo),
                "upper": float(hi),
            }
            for n, un, a, b, lo, hi in zip(
                job.space.names,
                job.space.units,
                res.x0,
                res.x,
                job.space.lower,
                job.space.upper,
                strict=True,
            )
        ],
        "active_constraints": res.active,
        "discretisation": {
            "level": res.level or ac.ritz.label,
            "refinements": res.refinements,
            **(res.finer.to_dict() if res.finer else {}),
        },
        "error_estimate": {
            "q_flutter": None
            if res.finer is None or not math.isfinite(res.finer.change)
            else res.finer.change
        },
        "model_evaluations": res.evaluations,
        "seconds": res.seconds,
        "history": res.history,
    }


def report(s: dict[str, Any]) -> str:
    """Short text report of a run summary."""
    u = s["units"]
    before, after = s["flutter_before"], s["flutter_after"] or {}
    lines = [
        f"{s['name']}: {s['objective']} -> {s['status'].upper()}"
        + (f" ({s['reason']})" if s["reason"] else ""),
        f"  {s['solver']}: {s['solver_status']} after {s['solver_iterations']} iterations, "
        f"{s['model_evaluations']} eigen-analyses, {s['seconds']:.1f} s",
        f"  flutter q: {before['q_flutter']:.6g} -> {after.get('q_flutter') or float('nan'):.6g}"
        f" {u['pressure']} (lambda_a {before['lambda_a']:.5g} -> "
        f"{after.get('lambda_a') or float('nan'):.5g}); "
        + (
            f"NLP bound {s['nlp_flutter_bound']['q']:.6g}"
            if s["nlp_flutter_bound"]
            else "start at the first flight condition, result at the critical one"
        ),
        f"  mechanism: {before['mechanism']} -> {after.get('mechanism')}",
        f"  laminate weight (both wings): {s['weight_before']:.6g} -> {s['weight_after']:.6g} "
        f"{u['force']}",
    ]
    lines += [f"  note on the result's flutter search: {n}" for n in after.get("notes", [])]
    lines.append("  design:")
    for d in s["design"]:
        lines.append(
            f"    {d['name']:>18} {d['start']:>11.5g} -> {d['optimum']:>11.5g} {d['unit']}"
            f"  [{d['lower']:.4g}, {d['upper']:.4g}]"
        )
    if s["start_projected"]:
        lines.append(
            f"  the start design violated the budget or the gauges and was projected "
            f"onto them (scaled distance {s['start_projection_distance']:.3g})"
        )
    if s["exchange_rounds"]:
        levels = ", ".join(f"{v:.4g}" for v in s["exchanged_levels"])
        lines.append(
            f"  exchange: {s['exchange_rounds']} rounds added the damping levels s = {levels}"
            " (crossings a verification found between the grid levels)"
        )
    if s["conditions"]:
        lines.append("  flight conditions (flutter-free up to q_required at each):")
        for c in s["conditions"]:
            onset = "none" if c["q_flutter"] is None else f"{c['q_flutter']:.6g}"
            lines.append(
                f"    {c['label']:>10}: q_required {c['q_required']:.6g}, first onset {onset}"
                f" {u['pressure']} (searched to {c['q_searched']:.6g}), "
                + ("met" if c["ok"] else f"NOT MET: {c['reason']}")
            )
    if s["envelope"]:
        lines.append("  envelope of the result (matched points, mdo envelope's analysis):")
        for pt in s["envelope"]:
            bound = " (lower bound)" if pt["margin_is_lower_bound"] else ""
            lines.append(
                f"    Mach {pt['mach']:g}: {pt['status']}, EAS margin {100 * pt['margin']:+.2f} %"
                f"{bound} (required {100 * pt['required_margin']:.3g} %), {pt['mechanism']}"
                + ("" if pt["has_margin"] else "  LACKS MARGIN")
            )
    lines.append("  active: " + (", ".join(s["active_constraints"]) or "none"))
    d = s["discretisation"]
    if d.get("finer_level"):
        change = d["relative_change"]
        lines.append(
            f"  discretisation: optimized on {d['level']} ({d['refinements']} refinements);"
            f" on {d['finer_level']} the optimum flutters at q = {d['q_flutter_finer']:.6g}"
            f" {u['pressure']}: estimated error "
            + ("unknown" if change is None else f"{100 * change:.3g} %")
            + f" (tolerance {100 * d['tolerance']:.3g} %)"
        )
    else:
        lines.append(f"  discretisation: {d['level']} (not checked on a finer level)")
    return "\n".join(lines) + "\n"


def write_results(
    job: Job, res: OptimizationResult, out_dir: Path, plots: bool = True
) -> dict[str, Any]:
    """Write summary.json, report.txt and (``plots``) the plots into ``out_dir``, swapped in
    whole (``files.replace_folder``: locked, never over a folder mdo did not write)."""
    s = summary(job, res)
    with replace_folder(out_dir) as tmp:
        if plots:
            _plot_results(job, res, tmp)
        s["plots"] = sorted(str(out_dir / p.relative_to(tmp)) for p in tmp.rglob("*.png"))
        (tmp / "summary.json").write_text(json.dumps(jsonable(s), indent=2), encoding="utf-8")
        (tmp / "report.txt").write_text(report(s), encoding="utf-8")
        _carry_over(out_dir, tmp)
    return s


def _plot_results(job: Job, res: OptimizationResult, folder: Path) -> None:
    """The flutter plots of the start and the optimum (or the failed run's candidate), the
    thickness maps, the iteration history and the envelope into ``folder``."""
    from mdo.plots import plot_envelope, plot_flutter, plot_history, plot_thickness_maps

    x_ref = job.model.evaluate()["x_ref"]
    name = job.model.aircraft.name
    plot_flutter(job.model, res.baseline, x_ref, folder / "baseline", f"{name} baseline")
    # a failed run's last design is a candidate, never written as an optimum
    converged = res.status == "converged"
    final = "optimum" if converged else "candidate"
    title = name if converged else f"{name} (failed, not an optimum):"
    if res.optimum is not None:
        x_opt_ref = job.model.evaluate(job.space.p(res.x))["x_ref"]
        plot_flutter(job.model, res.optimum, x_opt_ref, folder / final, f"{title} {final}")
    layers = job.thickness_layers
    if layers:
        plot_thickness_maps(
            job.model,
            job.space.p(res.x0),
            job.space.p(res.x),
            layers,
            folder / "thickness.png",
            title,
        )
    plot_history(res.history, folder / "history.png", name)
    if res.envelope:
        env, units = job.problem.envelope, job.model.aircraft.units
        plot_envelope(f"{title} {final}", env, units, res.envelope, folder / "envelope.png")


def _carry_over(old_dir: Path, new_dir: Path) -> None:
    """Hard-link (or copy) entries of other commands (trade-off, allocation) into the new folder.

    The old folder is left untouched until the swap, so an interruption keeps it whole.
    """
    if not old_dir.is_dir():
        return
    for entry in old_dir.iterdir():
        target = new_dir / entry.name
        if target.exists():
            continue
        if entry.is_dir():
            shutil.copytree(entry, target, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, target)


def _link_or_copy(src: str | Path, dst: str | Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)
