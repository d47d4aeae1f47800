"""Command line: ``mdo run``, ``mdo modes``, ``mdo convergence``, ``mdo flutter``, ``mdo sweep``.

Every user error (bad problem file, failed analysis) is one line on stderr and
a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mdo import __version__
from mdo.files import OutputError, check_output_dir, claim_output_dir
from mdo.problem import ProblemError, load_problem
from mdo.structure.basis import BASES
from mdo.structure.modes import AnalysisError
from mdo.threads import single_blas_thread

if TYPE_CHECKING:  # the commands import what they use: `mdo modes` loads no optimizer
    from mdo.aeroelastic.envelope import MachPoint
    from mdo.api import FlutterAnalysis
    from mdo.problem import Problem
    from mdo.run import Job

EXIT_INPUT = 2
EXIT_ANALYSIS = 3
EXIT_NOT_CONVERGED = 4
EXIT_REGRESSION = 5
EXIT_INTERRUPTED = 130


TERMS_HELP = (
    "'auto' (refine to ritz.tolerance) or the number of w functions (legendre/qcf: n per field,"
    " even); default from the file"
)


#: Elastic modes the text output of ``mdo modes`` lists.
MODES_SHOWN = 12


class UsageError(ValueError):
    """A command-line argument is invalid."""


def parse_terms(text: str) -> list[int]:
    """'4,6,...,30' -> [4, 6, ..., 30]; plain lists '10,20,30' work too."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    try:
        if "..." in parts:
            k = parts.index("...")
            if k < 2 or k != len(parts) - 2:
                raise UsageError
            a, b, end = int(parts[k - 2]), int(parts[k - 1]), int(parts[k + 1])
            step = b - a
            if step <= 0 or (end - a) % step:
                raise UsageError
            values = [int(p) for p in parts[: k - 2]] + list(range(a, end + 1, step))
        else:
            values = [int(p) for p in parts]
    except (ValueError, UsageError):
        raise UsageError(
            f"--terms: expected a list like 4,6,...,30 or 10,20,30 (got {text!r})"
        ) from None
    if not values or any(v < 4 or v % 2 for v in values):
        raise UsageError(f"--terms: every n must be even and >= 4 (got {text!r})")
    return values


def terms_argument(text: str) -> int | str:
    """``--terms``: ``auto`` or an integer (its range is checked with the problem file)."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or an integer (got {text!r})") from None


def positive_float(text: str) -> float:
    """A finite number > 0 (``--radius``, ``--extra``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number (got {text!r})") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text!r})")
    return value


def _overrides(args: argparse.Namespace) -> dict[str, object]:
    out: dict[str, object] = {}
    if getattr(args, "terms", None) is not None:
        out["ritz.terms"] = args.terms
    if getattr(args, "basis", None) is not None:
        out["ritz.basis"] = args.basis
    return out


def _output_dir(args: argparse.Namespace, name: str, claim: bool = True) -> Path:
    """``--out`` or results/NAME, checked (``files.check_output_dir``) and, with
    ``claim``, created with its marker; ``mdo run`` swaps its folder in whole instead."""
    path = Path(args.out) if args.out else Path("results") / name.lower()
    return claim_output_dir(path) if claim else check_output_dir(path)


def _warn(message: str | None) -> None:
    if message:
        print(message, file=sys.stderr)


def _warn_all(warnings: tuple[str, ...]) -> None:
    for w in warnings:
        _warn(f"warning: {w}")


def _load(path: str, overrides: dict[str, object] | None = None) -> Problem:
    """``load_problem``, printing its plausibility warnings."""
    problem = load_problem(path, overrides)
    _warn_all(problem.warnings)
    return problem


def _prepare(path: str, overrides: dict[str, object] | None = None) -> Job:
    """``run.prepare``, printing the problem's plausibility warnings."""
    from mdo.run import prepare

    job = prepare(path, overrides)
    _warn_all(job.problem.warnings)
    return job


def cmd_modes(args: argparse.Namespace) -> int:
    """Free vibration of one problem file, with the discretisation error estimated."""
    from mdo.api import analyse_modes

    problem = _load(args.file, _overrides(args))
    analysis = analyse_modes(problem)
    model, res, est = analysis.model, analysis.modes, analysis.estimate
    ac = model.aircraft
    mats = model.evaluate()
    out_dir = _output_dir(args, ac.name)
    plot = None
    if not args.no_plots:
        from mdo.plots import plot_modes

        plot = plot_modes(model, res, mats["x_ref"], out_dir / "modes.png")
    u = ac.units
    summary = {
        "name": ac.name,
        "boundary": ac.fuselage.boundary,
        "terms": ac.ritz.terms,
        "basis": ac.ritz.basis,
        "units": u.describe(),
        **analysis.to_dict(),
        "wing_mass": mats["wing_mass"],
        "x_cm": mats["x_cm"] if model.free else None,
        "plot": str(plot) if plot else None,
    }
    _warn(est.warning("first elastic frequencies"))
    if args.json:
        print(json.dumps(summary))
        return 0
    pf = ac.planform
    print(f"{ac.name}: {problem.spec.title or ac.name} [{u.name}]")
    print(
        f"  planform: root chord {pf.root_chord:.4g} {u.length}, tip chord "
        f"{pf.tip_chord:.4g}, semi-span {pf.semi_span:.4g}, LE/mid/TE sweep "
        + "/".join(f"{math.degrees(a):.2f}" for a in (pf.le_sweep, pf.midchord_sweep, pf.te_sweep))
        + " deg"
    )
    print(
        f"  root: {ac.fuselage.boundary}; {ac.ritz.label} ({ac.ritz.terms} w functions; levels "
        f"{', '.join(est.levels)}), scaled cond(M) = {res.mass_condition:.2e}; one-wing mass "
        f"{mats['wing_mass']:.5g} {u.mass}"
    )
    print(
        f"  {'mode':>5} {'kind':>8} {'f [Hz]':>12} {'omega [rad/s]':>14} {'Omega':>10}"
        f" {'est. error':>11}"
    )
    shown = res.rigid + MODES_SHOWN
    for i, (f, w, om) in enumerate(zip(res.frequencies_hz, res.omega, res.Omega, strict=True)):
        if i == shown:
            print(f"  ({len(res.omega) - shown} higher modes in --json)")
            break
        kind = "rigid" if i < res.rigid else "elastic"
        k = i - res.rigid
        err = f"{100 * est.error[k]:.3g} %" if 0 <= k < len(est.error) else ""
        print(f"  {i + 1:>5} {kind:>8} {f:>12.4f} {w:>14.4f} {om:>10.4f} {err:>11}")
    if plot:
        print(f"  mode shapes: {plot}")
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    """Convergence of the first elastic frequencies with n."""
    from mdo.plots import plot_convergence
    from mdo.studies.sweeps import convergence_study, convergence_table

    terms = parse_terms(args.terms)
    bases = BASES if args.basis == "both" else (args.basis,)
    problem = _load(args.file)
    study = convergence_study(args.file, terms, bases, args.modes)
    out_dir = _output_dir(args, problem.aircraft.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = convergence_table(study)
    (out_dir / "convergence.md").write_text(table, encoding="utf-8")
    name = problem.aircraft.name
    plot = (
        None
        if args.no_plots
        else plot_convergence(name, terms, study.Omega, out_dir / "convergence.png")
    )
    if args.json:
        print(
            json.dumps(
                {
                    "name": problem.aircraft.name,
                    "terms": terms,
                    "omega": {b: v.tolist() for b, v in study.Omega.items()},
                    "frequencies_hz": {b: v.tolist() for b, v in study.hz.items()},
                    "mass_condition": study.mass_condition,
                    "failures": {
                        b: {str(k): v for k, v in f.items()} for b, f in study.failures.items()
                    },
                }
            )
            .replace("NaN", "null")
            .replace("Infinity", "null")
        )
        return 0
    print(table, end="")
    for b, fails in study.failures.items():
        for n, why in fails.items():
            print(f"  {b}, n = {n}: {why}")
    print(f"  table: {out_dir / 'convergence.md'}" + ("" if plot is None else f"; plot: {plot}"))
    return 0


def flutter_summary(problem: Problem, analysis: FlutterAnalysis) -> dict[str, object]:
    """JSON-ready description of a flutter analysis (units of the problem file)."""
    return {
        "name": problem.aircraft.name,
        "boundary": problem.aircraft.fuselage.boundary,
        "units": problem.aircraft.units.describe(),
        "mach": problem.flight.mach,
        "airspeed": problem.flight.airspeed,
        **analysis.to_dict(),
    }


def _flutter_problem(args: argparse.Namespace, overrides: dict[str, object]) -> Problem:
    problem = _load(args.file, overrides)
    if problem.flight is None:
        raise ProblemError(args.file, "flight", "a [flight] section is required for flutter")
    return problem


def cmd_flutter(args: argparse.Namespace) -> int:
    """Flutter search of one problem file, with the discretisation error of q estimated."""
    from mdo.api import analyse_flutter

    problem = _flutter_problem(args, _overrides(args))
    analysis = analyse_flutter(problem)
    model, res, est = analysis.model, analysis.result, analysis.estimate
    summary = flutter_summary(problem, analysis)
    plots = []
    if not args.no_plots:
        from mdo.plots import plot_flutter

        out_dir = _output_dir(args, problem.aircraft.name)
        plots = plot_flutter(model, res, model.evaluate()["x_ref"], out_dir, problem.aircraft.name)
    summary["plots"] = [str(p) for p in plots]
    _warn(est.warning("flutter q"))
    _warn_all(res.notes)
    if args.json:
        print(json.dumps(summary))
        return 0
    u = problem.aircraft.units
    print(
        f"{problem.aircraft.name}: flutter search, {problem.aircraft.fuselage.boundary} root, "
        f"M = {problem.flight.mach:g}, U = {problem.flight.airspeed:g} {u.length}/s, "
        f"q up to {summary['q_max']:.5g} {u.pressure}"
    )
    print(f"  model: {model.aircraft.ritz.label} (levels {', '.join(est.levels)})")
    if res.q_flutter is None:
        print("  no flutter in the swept range (mechanism: none)")
    else:
        print(
            f"  flutter q = {res.q_flutter:.8g} {u.pressure}   lambda_a = {res.lambda_a:.6g}"
            f"   (estimated discretisation error {100 * est.worst:.2g} %)"
        )
        print(
            f"  frequency {res.frequency_hz:.5g} Hz (Omega = {res.Omega:.5g}); "
            f"flutter / first elastic = {res.frequency_ratio:.3f}"
        )
        print(f"  mechanism: {res.description}")
    for c in summary["crossings"]:
        print(
            f"  {c['kind']:>16} at q = {c['q']:.8g} (lambda_a = {c['lambda_a']:.5g}), "
            f"{c['frequency_hz']:.4g} Hz, {c['mode']}"
        )
    for p in plots:
        print(f"  plot: {p}")
    return 0


def _envelope_altitude(point: MachPoint) -> str:
    """h_F, or where the matched point lies beyond the band ('< 0', '> 60000')."""
    from mdo.aeroelastic.envelope import EVERYWHERE, NO_FLUTTER

    prefix = {NO_FLUTTER: "< ", EVERYWHERE: "> "}.get(point.status, "")
    return f"{prefix}{point.altitude:.0f}"


def cmd_envelope(args: argparse.Namespace) -> int:
    """Matched-point flutter over the file's [envelope]; 4 when a Mach number lacks margin."""
    from mdo.aeroelastic.envelope import analyse_envelope
    from mdo.aeroelastic.flutter import STATICALLY_UNSTABLE
    from mdo.files import write_atomic

    problem = _load(args.file, _overrides(args))
    result = analyse_envelope(problem)
    env, u = result.envelope, problem.aircraft.units
    summary = {
        "name": problem.aircraft.name,
        "boundary": problem.aircraft.fuselage.boundary,
        "units": u.describe(),
        **result.to_dict(),
    }
    plots = []
    if not args.no_plots:
        from mdo.plots import plot_envelope

        out_dir = _output_dir(args, problem.aircraft.name)
        plots = [
            plot_envelope(
                result.name, result.envelope, result.units, result.points, out_dir / "envelope.png"
            )
        ]
    summary["plots"] = [str(p) for p in plots]
    if plots:
        text = json.dumps(summary, indent=2).encode("utf-8")
        write_atomic(plots[0].with_name("envelope.json"), lambda f: f.write(text))
    _warn(result.estimate.warning("flutter q"))
    _warn_all(tuple(dict.fromkeys(n for p in result.points for n in p.notes)))
    if args.json:
        print(json.dumps(summary))
    else:
        a, e = env.altitude_unit, env.eas_unit
        print(
            f"{problem.aircraft.name}: matched-point flutter, {problem.aircraft.fuselage.boundary}"
            f" root; altitude {summary['altitude_min']:g} ... {summary['altitude_max']:g} {a},"
            f" dive EAS {summary['dive_eas']:.5g} {e}, required EAS margin"
            f" {100 * env.margin:g} %"
        )
        print(
            f"  model: {result.level} (levels {', '.join(result.estimate.levels)}), estimated"
            f" error of flutter q {100 * result.estimate.worst:.2g} %"
        )
        print(
            f"  {'Mach':>5} {'h_F [' + a + ']':>11} {'h_dive':>8} {'q_F [' + u.pressure + ']':>17}"
            f" {'EAS_F [' + e + ']':>11} {'limit [' + e + ']':>10} {'margin':>8}  mechanism"
        )
        for p in result.points:
            q = f"> {p.q_searched:.4g}" if p.q_flutter is None else f"{p.q_flutter:.5g}"
            margin = (">" if p.q_flutter is None else "") + f"{100 * p.margin:+.1f}"
            dive = "-" if p.dive_altitude is None else f"{p.dive_altitude:.0f}"
            print(
                f"  {p.mach:>5g} {_envelope_altitude(p):>11} {dive:>8} {q:>17}"
                f" {p.flutter_eas:>11.4g} {p.eas_limit:>10.4g} {margin:>6} %"
                f"  {p.description}{'' if p.has_margin else '  LACKS MARGIN'}"
            )
        print(
            f"  h_F '< {summary['altitude_min']:g}': no flutter in the envelope (q_F at the"
            f" airspeed of altitude_min); '> {summary['altitude_max']:g}': flutters everywhere;"
            f" limit = min(dive EAS, EAS at altitude_min)"
        )
        for p in plots:
            print(f"  plot: {p}")
    if result.lacking:
        static = all(p.q_flutter == 0.0 for p in result.lacking)
        print(
            f"error: {args.file}: below the required {100 * env.margin:g} % EAS flutter margin at "
            + ", ".join(f"Mach {p.mach:g} ({100 * p.margin:+.1f} %)" for p in result.lacking)
            + (f" (unstable from q = 0: {STATICALLY_UNSTABLE})" if static else ""),
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def parse_meshes(text: str) -> list[int]:
    """'20,40,60' -> [20, 40, 60] (at least three increasing element counts)."""
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if len(values) < 3 or any(v < 2 for v in values) or values != sorted(set(values)):
        raise UsageError(
            f"--meshes: expected three or more increasing element counts like 20,40,60"
            f" (got {text!r})"
        )
    return values


def cmd_check(args: argparse.Namespace) -> int:
    """Ritz against an independent finite-element model (pyfe3d), side by side."""
    from mdo.refinement import refined_flutter, refined_modes
    from mdo.studies.fecheck import FELibraryMissing, fe_check, fe_check_table

    problem = _load(args.file, _overrides(args))
    modes = refined_modes(problem.aircraft)
    flutter = refined_flutter(problem.aircraft, problem.flight) if problem.flight else None
    try:
        check = fe_check(args.file, parse_meshes(args.meshes), overrides=_overrides(args))
    except FELibraryMissing as exc:
        raise UsageError(str(exc)) from None
    res_f = flutter.result if flutter else None
    if args.json:
        out = {
            "name": problem.aircraft.name,
            "ritz": {
                "level": modes.model.aircraft.ritz.label,
                "frequencies_hz": modes.result.frequencies_hz.tolist(),
                "error_estimate": {"elastic_frequencies": modes.estimate.to_dict()},
                "q_flutter": res_f.q_flutter if res_f else None,
                "flutter_level": flutter.model.aircraft.ritz.label if flutter else None,
                "q_flutter_error_estimate": flutter.estimate.to_dict() if flutter else None,
            },
            "fe": check.to_dict(),
        }
        print(json.dumps(out))
        return 0
    print(
        fe_check_table(
            check,
            modes.result.frequencies_hz,
            res_f.q_flutter if res_f else None,
            res_f.frequency_hz if res_f else None,
        ),
        end="",
    )
    print(
        f"  Ritz: frequencies on {modes.model.aircraft.ritz.label} (estimated error of the"
        f" first elastic ones {100 * modes.estimate.worst:.2g} %)"
        + (
            f", flutter on {flutter.model.aircraft.ritz.label} (estimated error of q"
            f" {100 * flutter.estimate.worst:.2g} %)"
            if flutter
            else ""
        )
    )
    return 0


def parse_setting_range(text: str) -> tuple[str, list[float | int]]:
    """'KEY=START:STOP:COUNT' -> (KEY, values); integers stay integers."""
    key, sep, spec = text.partition("=")
    parts = spec.split(":")
    if not sep or not key or len(parts) != 3:
        raise UsageError(f"--set: expected KEY=START:STOP:COUNT (got {text!r})")
    try:
        count = int(parts[2])
        if count < 1:
            raise ValueError
        if all(p.strip().lstrip("+-").isdigit() for p in parts[:2]):
            start, stop = int(parts[0]), int(parts[1])
            values = [int(round(v)) for v in _linspace(start, stop, count)]
            if len(set(values)) != len(values):
                raise ValueError
            return key, values
        return key, _linspace(float(parts[0]), float(parts[1]), count)
    except ValueError:
        raise UsageError(
            f"--set: START and STOP must be numbers and COUNT a positive "
            f"integer giving distinct values (got {text!r})"
        ) from None


def _linspace(a: float, b: float, n: int) -> list[float]:
    return [a] if n == 1 else [a + (b - a) * i / (n - 1) for i in range(n)]


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run one scalar input through modes and flutter."""
    from mdo.plots import plot_sweep
    from mdo.studies import tradeoff as tr
    from mdo.studies.sweeps import parameter_sweep, sweep_table

    key, values = parse_setting_range(args.set)
    base = _load(args.file, _overrides(args))
    try:
        with tr.dask_client(args.workers, args.scheduler) as client:
            rows = parameter_sweep(args.file, key, values, _overrides(args), client)
    except tr.StudyError as exc:
        raise UsageError(str(exc)) from None
    out_dir = _output_dir(args, base.aircraft.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = "sweep_" + "".join(ch if ch.isalnum() else "_" for ch in key).strip("_")
    table = sweep_table(key, rows, base.aircraft.units)
    (out_dir / f"{stem}.csv").write_text(table, encoding="utf-8")
    png = out_dir / f"{stem}.png"
    plot = None if args.no_plots else plot_sweep(base.aircraft.name, key, rows, png)
    if args.json:
        print(
            json.dumps(
                {
                    "key": key,
                    "rows": rows,
                    "table": str(out_dir / f"{stem}.csv"),
                    "plot": None if plot is None else str(plot),
                }
            )
        )
        return 0
    print(table, end="")
    print(f"  table: {out_dir / (stem + '.csv')}" + ("" if plot is None else f"; plot: {plot}"))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """Optimize a problem file and write results/NAME/."""
    from mdo.run import report, solve, write_results

    job = _prepare(args.file, _overrides(args))
    ac = job.model.aircraft
    print(
        f"{ac.name}: {job.spec.objective} over {job.space.size} design variables "
        f"({', '.join(job.space.names)}); solver {job.spec.solver}",
        flush=True,
    )
    model, res = solve(job)
    job = dataclasses.replace(job, model=model)
    out_dir = _output_dir(args, ac.name, claim=False)
    s = write_results(job, res, out_dir, plots=not args.no_plots)
    print(report(s), end="")
    print(f"  results: {out_dir}")
    if res.status != "converged":
        print(f"error: {args.file}: optimization failed: {res.reason}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def cmd_plies(args: argparse.Namespace) -> int:
    """Size the ply counts of the file's zoned laminate; write results/NAME/plies/."""
    from mdo.layup import plies_report, prepare_plies, run_plies, write_plies

    pj = prepare_plies(args.file, _overrides(args))
    _warn_all(pj.job.problem.warnings)
    name = pj.job.model.aircraft.name
    parent = None if args.out else check_output_dir(Path("results") / name.lower())
    out_dir = check_output_dir(Path(args.out) if args.out else parent / "plies")
    if not args.json:
        print(f"{name}: continuous optimum, then ply sizing (docs/plies.md)", flush=True)
    result = run_plies(pj)
    if parent is not None:
        claim_output_dir(parent)  # results/NAME carries the marker, as mdo run's folder
    s = write_plies(result, out_dir)
    if args.json:
        print(json.dumps(s))
    else:
        print(plies_report(s), end="")
        print(f"  results: {out_dir}")
        g = s["gap"]["continuous_to_sized"]
        d = s["designs"]
        print(
            f"gap between the continuous and the discrete optimum: {100 * g:.2f} % of flutter q"
            f" ({d['continuous']['q_flutter']:.6g} -> {d['sized']['q_flutter']:.6g}"
            f" {result.plies_job.job.model.aircraft.units.pressure})"
        )
    if not result.ok:
        why = result.continuous.reason or "; ".join(result.designs["sized"].violations)
        print(f"error: {args.file}: ply sizing not verified: {why}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def cmd_allocate(args: argparse.Namespace) -> int:
    """Where the next unit of weight should go: the budget-allocation LP at the start design."""
    from mdo.optimization.allocation import weight_allocation
    from mdo.plots import plot_thickness_maps

    job = _prepare(args.file, _overrides(args))
    model, space = job.model, job.space
    ac = model.aircraft
    study = weight_allocation(job, args.extra, args.radius)
    res, extra, alloc, rows = study, study.extra, study.allocation, study.rows()
    out_dir = _output_dir(args, ac.name)
    x = space.x0
    plot = (
        plot_thickness_maps(
            model,
            space.p(x),
            space.p(x + alloc.dx),
            job.thickness_layers,
            out_dir / "allocation.png",
            f"{ac.name} allocation",
        )
        if job.thickness_layers
        else None
    )
    if args.json:
        print(json.dumps({**study.to_dict(), "plot": str(plot) if plot else None}))
        return 0
    u = ac.units
    print(
        f"{ac.name}: flutter q {res.q_flutter:.6g} {u.pressure}; allocating "
        f"{extra:.4g} {u.force} of extra laminate weight (trust radius {args.radius:g} of "
        "each variable's scale)"
    )
    print(f"  {'variable':>18} {'dq/dx':>12} {'dq/dW':>12} {'step':>11} {'dq':>10} {'dW':>9}")
    for r in rows:
        per_w = "-" if r["dq_per_weight"] is None else f"{r['dq_per_weight']:.4g}"
        print(
            f"  {r['name']:>18} {r['dq_dx']:>12.4g} {per_w:>12} {r['step']:>11.4g} "
            f"{r['dq']:>10.4g} {r['dweight']:>9.4g}"
        )
    print(
        f"  predicted flutter-q gain {alloc.predicted:.5g} {u.pressure} "
        f"({100 * alloc.predicted / res.q_flutter:.2f} %)"
    )
    if plot:
        print(f"  map: {plot}")
    return 0


def cmd_regress(args: argparse.Namespace) -> int:
    """Re-run shipped optimizations and compare with the committed references."""
    from mdo.studies.regression import (
        compare,
        compare_analysis,
        format_table,
        reanalyse,
        reference_path,
        run_problem,
        write_reference,
    )

    files = [Path(f) for f in args.files] or sorted(
        p for p in Path("problems").glob("*.toml") if "[design]" in p.read_text(encoding="utf-8")
    )
    if not files:
        raise UsageError(
            "nothing to check: no problem files given and none with a [design] section in"
            f" {Path('problems').resolve()}"
        )
    if args.update and args.analysis_only:
        raise UsageError("--update needs the optimizations: it cannot be used with --analysis-only")
    ref_dir = Path(args.refs)
    rows, failed = [], False
    for path in files:
        ref_file = reference_path(path, ref_dir)
        old = json.loads(ref_file.read_text(encoding="utf-8")) if ref_file.exists() else None
        if old is None and not args.update:
            raise UsageError(
                f"{path}: no reference {ref_file}; create it with mdo regress --update {path}"
            )
        if args.update:
            new = run_problem(path)
            rows += compare(path.stem, old, new) if old is not None else []
            write_reference(new, ref_file, (old or {}).get("tolerances"))
            print(f"  reference written: {ref_file}")
            continue
        diffs = [] if args.analysis_only else compare(path.stem, old, run_problem(path))
        diffs += compare_analysis(path.stem, old, reanalyse(path, old))
        rows += diffs
        failed |= not all(d.ok for d in diffs)
    if rows:
        print(format_table(rows), end="")
    if failed:
        print("error: regression against the committed optimum values", file=sys.stderr)
        return EXIT_REGRESSION
    return 0


def cmd_tradeoff(args: argparse.Namespace) -> int:
    """Weight-vs-flutter trade-off: one optimization per budget (or required q)."""
    from mdo.studies import tradeoff as tr

    flag, text = ("--budgets", args.budgets) if args.budgets else ("--q-required", args.q_required)
    try:
        values = tr.parse_range(text, flag)
        job = _prepare(args.file, _overrides(args))
        tr.check_values(job, args.file, flag, values)
        out_dir = _output_dir(args, job.model.aircraft.name)
        if args.chains is not None and args.chains < 1:
            raise tr.StudyError(f"--chains: must be a positive integer (got {args.chains})")
        with tr.dask_client(args.workers, args.scheduler) as client:
            chains = args.chains or (1 if client is None else tr.cluster_workers(client))
            study = tr.make_study(args.file, tr.OBJECTIVES[flag], values, _overrides(args), chains)
            result = tr.run_tradeoff(study, out_dir, client, force=args.force)
        s = tr.write_tradeoff(job, result, out_dir, plots=not args.no_plots)
    except tr.StudyError as exc:
        raise UsageError(str(exc)) from None
    print(tr.tradeoff_report(s), end="")
    written = [Path(s["table"]).name, *(Path(p).name for p in s["plots"])]
    print(f"  results: {out_dir / 'tradeoff.json'}, " + ", ".join(written))
    if s["failed"]:
        print(
            f"error: {args.file}: {s['failed']} of {len(s['points'])} trade-off points failed "
            "(see tradeoff.csv)",
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def _analysis_parser(
    sub: argparse._SubParsersAction,
    name: str,
    help_text: str,
    needs: str,
    plots: str,
    func: Callable[[argparse.Namespace], int],
) -> None:
    """The subcommand of one analysis: FILE, --terms, --basis, --json, --out, --no-plots."""
    a = sub.add_parser(name, help=help_text)
    a.add_argument("file", help=f"problem file (TOML){needs}")
    a.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    a.add_argument("--basis", choices=BASES, help="trial functions (default from the file)")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.add_argument("--out", help="output folder (default results/NAME)")
    a.add_argument("--no-plots", action="store_true", help=f"skip {plots}")
    a.set_defaults(func=func)


def build_parser() -> argparse.ArgumentParser:
    """The ``mdo`` argument parser."""
    parser = argparse.ArgumentParser(prog="mdo", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"mdo {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="optimize a problem ([design] section), write results/NAME")
    r.add_argument("file", help="problem file (TOML) with [flight] and [design] sections")
    r.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    r.add_argument("--out", help="output folder (default results/NAME)")
    r.add_argument("--no-plots", action="store_true", help="skip the plots")
    r.set_defaults(func=cmd_run)
    a = sub.add_parser("allocate", help="where the next unit of weight raises flutter q most")
    a.add_argument("file", help="problem file with [flight] and [design] sections")
    a.add_argument(
        "--extra", type=positive_float, help="extra laminate weight [force] (default 1 %%)"
    )
    a.add_argument(
        "--radius",
        type=positive_float,
        default=0.1,
        help="trust radius as a fraction of each variable's scale",
    )
    a.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.add_argument("--out", help="output folder (default results/NAME)")
    a.set_defaults(func=cmd_allocate)
    p = sub.add_parser("plies", help="size the ply counts of a zoned laminate ([manufacturing])")
    p.add_argument("file", help="problem file with [flight], [design] and [manufacturing]")
    p.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="output folder (default results/NAME/plies)")
    p.set_defaults(func=cmd_plies)
    g = sub.add_parser("regress", help="compare optimum values with committed references")
    g.add_argument(
        "files", nargs="*", help="problem files (default: problems/*.toml with a [design] section)"
    )
    g.add_argument("--update", action="store_true", help="rewrite the references")
    g.add_argument(
        "--analysis-only",
        action="store_true",
        help="only re-analyse the committed optimum designs (no optimization: seconds)",
    )
    g.add_argument("--refs", default="results/regression", help="reference folder")
    g.set_defaults(func=cmd_regress)
    _analysis_parser(
        sub, "modes", "natural frequencies and mode shapes", "", "the mode-shape plot", cmd_modes
    )
    c = sub.add_parser("convergence", help="frequencies against the number of terms")
    c.add_argument("file", help="problem file (TOML)")
    c.add_argument("--terms", default="4,6,...,30", help="n values, e.g. 4,6,...,30")
    c.add_argument("--basis", choices=(*BASES, "both"), default="both")
    c.add_argument("--modes", type=int, default=5, help="elastic modes to follow")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--out", help="output folder (default results/NAME)")
    c.add_argument("--no-plots", action="store_true", help="skip the convergence plot")
    c.set_defaults(func=cmd_convergence)
    _analysis_parser(
        sub,
        "flutter",
        "flutter search over the dynamic pressure",
        " with a [flight] section",
        "the plots",
        cmd_flutter,
    )
    _analysis_parser(
        sub,
        "envelope",
        "matched-point flutter and EAS margin over [envelope]",
        " with an [envelope] section",
        "the plot and envelope.json",
        cmd_envelope,
    )
    w = sub.add_parser("sweep", help="run one scalar input through modes and flutter")
    w.add_argument("file", help="problem file (TOML)")
    w.add_argument(
        "--set",
        required=True,
        metavar="KEY=START:STOP:COUNT",
        help="e.g. layers[5].angle_deg=-20:20:9 (layers counted from 1)",
    )
    w.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    w.add_argument("--basis", choices=BASES, help="trial functions (default from the file)")
    w.add_argument("--workers", type=int, help="run the points on a local Dask cluster")
    w.add_argument("--scheduler", help="run the points on an existing Dask cluster")
    w.add_argument("--json", action="store_true", help="print one JSON object")
    w.add_argument("--out", help="output folder (default results/NAME)")
    w.add_argument("--no-plots", action="store_true", help="skip the sweep plot")
    w.set_defaults(func=cmd_sweep)
    k = sub.add_parser("check", help="Ritz against an independent finite-element model")
    k.add_argument("file", help="problem file (TOML)")
    k.add_argument("--meshes", default="20,40,60", help="FE elements per side, e.g. 20,40,60")
    k.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    k.add_argument("--json", action="store_true", help="print one JSON object")
    k.set_defaults(func=cmd_check)
    t = sub.add_parser("tradeoff", help="weight-vs-flutter trade-off (one optimization a point)")
    t.add_argument("file", help="problem file with [flight] and [design] sections")
    rng = t.add_mutually_exclusive_group(required=True)
    rng.add_argument("--budgets", metavar="W1:W2:COUNT", help="weight budgets (max-flutter)")
    rng.add_argument("--q-required", metavar="Q1:Q2:COUNT", help="required flutter q (min-weight)")
    ex = t.add_mutually_exclusive_group()
    ex.add_argument("--workers", type=int, help="start a local Dask cluster of N processes")
    ex.add_argument("--scheduler", metavar="ADDRESS", help="existing Dask scheduler address")
    t.add_argument(
        "--chains",
        type=int,
        help="warm-start chains (default 1 serially, else the number of workers)",
    )
    t.add_argument("--force", action="store_true", help="recompute every point")
    t.add_argument("--terms", type=terms_argument, help=TERMS_HELP)
    t.add_argument("--out", help="output folder (default results/NAME)")
    t.add_argument("--no-plots", action="store_true", help="skip the Pareto and design plots")
    t.set_defaults(func=cmd_tradeoff)
    return parser


#: Environment variable that makes unexpected errors raise with their traceback.
DEBUG_ENV = "MDO_DEBUG"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status.

    Every failure ends in one line on stderr: 2 for the input (problem file,
    options, output path), 3 for an analysis that cannot be completed, 130 for
    Ctrl-C (what was already written stays valid: every write is atomic).
    """
    args = build_parser().parse_args(argv)
    where = getattr(args, "file", None) or args.command
    try:
        with single_blas_thread():
            return args.func(args)
    except (ProblemError, UsageError, OutputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except AnalysisError as exc:
        print(f"error: {where}: analysis failed: {exc}", file=sys.stderr)
        return EXIT_ANALYSIS
    except KeyboardInterrupt:
        print("interrupted (results already written are complete)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early
        sys.stderr.close()
        return 0
    except OSError as exc:
        print(f"error: {where}: {exc.strerror or exc}: {exc.filename or ''}", file=sys.stderr)
        return EXIT_INPUT
    except Exception as exc:  # one line instead of a traceback (MDO_DEBUG=1: raise)
        if os.environ.get(DEBUG_ENV):
            raise
        print(
            f"error: {where}: analysis failed: {type(exc).__name__}: {exc}"
            f" (set {DEBUG_ENV}=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_ANALYSIS


if __name__ == "__main__":
    sys.exit(main())
