"""Does the default error estimate bound the true error on designs no test was tuned on?

Draws random variants of shipped wings (mid-chord sweep -30..30 deg and every layer
angle but the core's -90..90 deg; for OR1 and IS1 also taper ratio 0.25..1 and aspect
ratio 1.5..4; AN1's thickness plane does not allow other planforms) and analyses each
at the default (``terms = "auto"``): the flutter q (``refined_flutter``) and the first six
elastic frequencies (``refined_modes``) with their error estimates. The reference is the
same model three nested levels finer than the reported one (the levels converge from
above, so the measured error is, if anything, smaller than the true one). Prints one
row per design and a summary per wing: the designs whose error exceeds the estimate,
the largest error / estimate and the largest errors.

``--wings ge,t300`` varies two clamped plates instead (``PLATES``, ``plate_variant``).

With ``--fe`` the default analysis is also compared with the independent Mindlin
finite-element model of ``mdo check`` (``mdo.studies.fecheck``, meshes 20, 40, 60 with
Richardson extrapolation, about 5 s a design): the largest Ritz - FE difference of the
six frequencies and of the flutter q, beside the FE extrapolation's own uncertainty.

Run: python benchmarks/random_designs.py [--designs N] [--seed S] [--wings or1,an1,is1]
[--fe] (about 2 minutes for the defaults, one BLAS thread).
"""

from __future__ import annotations

import argparse
import random
import time
import tomllib
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.problem import ProblemError, load_problem
from mdo.refinement import elastic_frequencies, finer, refined_flutter, refined_modes
from mdo.structure.aircraft import Aircraft
from mdo.structure.model import build_structural_model
from mdo.structure.modes import AnalysisError, free_vibration
from mdo.studies.fecheck import fe_check

ROOT = Path(__file__).resolve().parents[1]

#: Nested levels between the reported one and the reference.
REFERENCE_STEPS = 3


#: Clamped plates varied besides the wings (``--wings ge,t300``): their problem files.
PLATES = {"ge": "checks/ge_swept_tapered", "t300": "checks/t300_pm45"}


def problem_file(wing: str) -> Path:
    """The problem file of a wing (``problems/<wing>.toml``) or of a plate (``PLATES``)."""
    return ROOT / "problems" / f"{PLATES.get(wing, wing)}.toml"


def plate_variant(rng: random.Random, plate: str) -> dict[str, float]:
    """Random overrides of one of the ``PLATES``, searched to q = 60: the swept tapered GE
    plate's leading-edge sweep (-30 ... 45 deg), tip chord (10 ... 40 in, root 40),
    semi-span (40 ... 120 in) and fibre angle; the T300 laminate's four ply angles and
    semi-span (3 ... 12 in, chord 3)."""
    if plate == "ge":
        ov = {
            "planform.le_sweep_deg": round(rng.uniform(-30, 45), 1),
            "planform.tip_chord": round(rng.uniform(10, 40), 1),
            "planform.semi_span": round(rng.uniform(40, 120), 1),
            "layers[1].angle_deg": round(rng.uniform(-90, 90), 1),
        }
    else:
        ov = {f"layers[{j}].angle_deg": round(rng.uniform(-90, 90), 1) for j in range(1, 5)}
        ov["planform.semi_span"] = round(rng.uniform(3, 12), 2)
    return ov | {"flight.q_max": 60.0}


def variant(rng: random.Random, wing: str) -> dict[str, float]:
    """Random overrides of one design of ``problems/<wing>.toml`` (or of a plate)."""
    if wing in PLATES:
        return plate_variant(rng, wing)
    data = tomllib.loads(problem_file(wing).read_text())
    ov = {"planform.midchord_sweep_deg": round(rng.uniform(-30.0, 30.0), 1)}
    if wing != "an1":
        ov["planform.taper_ratio"] = round(rng.uniform(0.25, 1.0), 3)
        ov["planform.aspect_ratio"] = round(rng.uniform(1.5, 4.0), 2)
    for j in range(2, len(data["layers"]) + 1):
        ov[f"layers[{j}].angle_deg"] = round(rng.uniform(-90.0, 90.0), 1)
    return ov


def reference_level(aircraft: Aircraft) -> Aircraft:
    """The aircraft REFERENCE_STEPS levels finer (or at the end of the sequence)."""
    for _ in range(REFERENCE_STEPS):
        aircraft = finer(aircraft) or aircraft
    return aircraft


def _q_error(q: float | None, q_ref: float | None) -> float:
    if q is None or q_ref is None:
        return 0.0 if q == q_ref else float("inf")
    return 0.0 if q == q_ref else abs(q / q_ref - 1.0)


def check(wing: str, overrides: dict[str, float]) -> dict | None:
    """Errors and estimates of one design (None when the variant is not a valid problem;
    ``reference`` says why there is no error when the reference level is missing or
    fails: the finest levels of some planforms are ill-conditioned)."""
    try:
        problem = load_problem(problem_file(wing), overrides)
    except ProblemError:
        return None
    flutter = refined_flutter(problem.aircraft, problem.flight)
    modes = refined_modes(problem.aircraft, problem.flight)
    row = {
        "level": flutter.model.aircraft.ritz.label,
        "q": flutter.result.q_flutter,
        "q_est": flutter.estimate.worst,
        "reference": None,
    }
    fine = reference_level(flutter.model.aircraft)
    if fine.ritz.terms == flutter.model.aircraft.ritz.terms:
        return row | {"reference": "no finer level"}
    try:
        fine_q = analyse_flutter(build_structural_model(fine, problem.flight)).q_flutter
        fine_f = build_structural_model(reference_level(modes.model.aircraft), problem.flight)
        f_ref = elastic_frequencies(free_vibration(fine_f))
    except AnalysisError as exc:
        return row | {"reference": f"reference {fine.ritz.label} failed: {exc}"}
    f = elastic_frequencies(modes.result)
    n = min(len(f), len(f_ref))
    return row | {
        "f": f,
        "q_err": _q_error(flutter.result.q_flutter, fine_q),
        "f_err": np.abs(f[:n] / f_ref[:n] - 1.0),
        "f_est": modes.estimate.error[:n],
    }


def against_fe(wing: str, overrides: dict[str, float], r: dict) -> str:
    """Largest Ritz - FE differences of one design's default analysis (``--fe``)."""
    fe = fe_check(problem_file(wing), (20, 40, 60), overrides=overrides)
    f = r["f"]
    n = min(len(f), len(fe.frequencies_hz))
    df = float(np.max(np.abs(f[:n] / np.asarray(fe.frequencies_hz[:n]) - 1.0)))
    ef = float(np.max(fe.frequency_errors[:n]))
    dq = _q_error(r["q"], fe.q_flutter)
    return (
        f"  FE: f {100 * df:.3f} % (FE uncertainty {100 * ef:.3f} %),"
        f" q {100 * dq:.3f} % (FE {100 * (fe.q_flutter_error or 0.0):.3f} %)"
    )


def main() -> None:
    """Print the rows and the summaries."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=15, help="designs per wing")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--wings", default="or1,an1,is1")
    parser.add_argument("--fe", action="store_true", help="also compare with mdo check's FE")
    args = parser.parse_args()
    summary = []
    with threadpool_limits(limits=1, user_api="blas"):
        for wing in args.wings.split(","):
            rng = random.Random(f"{args.seed}-{wing}")
            rows, start = [], time.perf_counter()
            print(f"\n{wing}: error against {REFERENCE_STEPS} levels finer / estimate")
            print(
                f"{'#':>3} {'flutter level':>18} {'q':>10} {'q err':>8} {'q est':>8}"
                f" {'max f err / est':>16}"
            )
            for k in range(args.designs):
                overrides = variant(rng, wing)
                try:
                    r = check(wing, overrides)
                except AnalysisError as exc:
                    print(f"{k:3d} analysis failed: {exc}")
                    continue
                if r is None:
                    continue
                if r["reference"] is not None:
                    print(
                        f"{k:3d} {r['level']:>18} {r['q']:10.4g} est {100 * r['q_est']:.3f} %:"
                        f" {r['reference']}"
                    )
                    continue
                rows.append(r)
                ratio_f = float(np.max(r["f_err"] / r["f_est"]))
                over = r["q_err"] > r["q_est"] or ratio_f > 1.0
                q = f"{r['q']:10.4g}" if r["q"] is not None else f"{'none':>10}"
                print(
                    f"{k:3d} {r['level']:>18} {q} {100 * r['q_err']:7.3f}% {100 * r['q_est']:7.3f}%"
                    f" {ratio_f:16.2f}"
                    + ("  NOT BOUNDED" if over else "")
                    + (against_fe(wing, overrides, r) if args.fe else "")
                )
            q_ratio = [r["q_err"] / r["q_est"] for r in rows]
            f_ratio = [float(np.max(r["f_err"] / r["f_est"])) for r in rows]
            missed = sum(a > 1.0 or b > 1.0 for a, b in zip(q_ratio, f_ratio, strict=True))
            summary.append(
                f"{wing}: {len(rows)} designs, {missed} not bounded; largest error / estimate"
                f" q {max(q_ratio):.2f}, f {max(f_ratio):.2f}; largest error q"
                f" {100 * max(r['q_err'] for r in rows):.3f} %, f"
                f" {100 * max(float(np.max(r['f_err'])) for r in rows):.3f} %"
                f" ({time.perf_counter() - start:.0f} s)"
            )
    print("\n" + "\n".join(summary))


if __name__ == "__main__":
    main()
