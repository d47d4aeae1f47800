"""Regenerate the paper-comparison studies of docs/paper_comparison.md.

Every table and figure of docs/paper_comparison.md comes from this script. Each
study writes CSV files, PNG figures and a Markdown ``table.md`` into
``results/paper/<study>/``; all tables are also collected in
``results/paper/tables.md``.

Studies (Meirovitch & Seitz, section VI):

- ``fig4_convergence``: flutter lambda_a against n, legendre and qcf bases and the
  tensor levels (Fig. 4);
- ``fig5_plate_convergence``: square cantilever plate (PL1 material) against the
  converged thin-plate frequencies, the three bases (Fig. 5);
- ``fig6_fig7_ply_angle``: first elastic Omega and flutter lambda_a against the
  tailoring-ply angle (Figs. 6 and 7), run through ``mdo sweep``;
- ``ply_distribution``: chordwise and spanwise linear distributions of the
  tailoring layer at the nominal layer mass (OR1 at AR 6, flutter; AN1, modes);
- ``frequency_ratio``: flutter / fundamental frequency (Weisshaar's ratio);
- ``pl2_rossettos_tong``: the square plate PL2 with 24 deg fibres;
- ``pitch_inertia``: the two readings of Table 2's pitch-inertia unit;
- ``free_vs_clamped``: free-flying against clamped forward-swept wings.

Unless a study varies the discretisation, every analysis uses the problem
file's default, ``[ritz] terms = "auto"`` (nested ``tensor`` levels refined until
the estimated error is below ``ritz.tolerance``), and reports the estimated
relative discretisation error next to each value.

Run from the repository root::

    python benchmarks/paper_studies.py            # every study
    python benchmarks/paper_studies.py --only pitch_inertia free_vs_clamped
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import shutil
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from mdo.aeroelastic.analysis import aeroelastic, analyse_flutter  # noqa: E402
from mdo.aeroelastic.flutter import FlutterResult, coalescence, mechanism  # noqa: E402
from mdo.aeroelastic.roots import solve_roots  # noqa: E402
from mdo.cli import main as mdo_main  # noqa: E402
from mdo.problem import load_problem  # noqa: E402
from mdo.refinement import (  # noqa: E402
    FLUTTER_STALL,
    flutter_estimate,
    flutter_values,
    frequencies_kept,
    refine,
    refined_modes,
)
from mdo.structure.aircraft import lambda_a_per_q  # noqa: E402
from mdo.structure.levels import TENSOR_DEGREES, tensor_degrees  # noqa: E402
from mdo.structure.model import StructuralModel, build_structural_model  # noqa: E402
from mdo.structure.modes import AnalysisError, free_vibration  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
PAPER = PROBLEMS / "paper"

#: Grid points of the flutter sweeps run here (the search refines crossings itself).
Q_POINTS = 41

#: Control value at the unfavoured edge of a "full" linear distribution, relative to the
#: favoured edge (a Bernstein control value must be > 0, so exactly zero is not allowed).
FULL_FLOOR = 1e-3

#: End ratio of a "half" linear distribution (mean +-50 %).
HALF_FLOOR = 1.0 / 3.0

#: Mechanism markers in plots.
MARKERS = {"body-freedom": "o", "bending-torsion": "s", "divergence": "^", "none": "x"}


# --------------------------------------------------------------------------------------
# analysis helpers
# --------------------------------------------------------------------------------------


@dataclass
class Outcome:
    """Everything the studies need from one design.

    Attributes
    ----------
    label : str
        Short name of the design.
    error : str
        Analysis error ("" when it succeeded).
    q_flutter, lambda_a, frequency_hz, frequency_ratio, rigid_share : float or None
        First onset of instability found by ``mdo.aeroelastic.flutter.analyse_flutter``; q = 0
        (mechanism ``divergence``) for a statically unstable aircraft.
    mechanism : str
        Its mechanism (``none`` when stable up to q_max).
    onsets : list of tuple
        Every onset up to q_max as (lambda_a, mechanism, frequency [Hz]).
    omega_1 : float
        First elastic natural frequency [rad/s] used by the flutter search.
    f_hz : list of float
        First three elastic natural frequencies [Hz].
    omega : list of float
        Their Omega (Eq. 43).
    wing_mass : float
        One-wing mass from ``model.evaluate()``.
    static_margin : float or None
        (x_np - x_cm) / root chord, x_np the rigid wing's neutral point (free only).
    statically_unstable : bool
        mdo reports an onset at q = 0: a rigid-body root is unstable from q = 0+
        (negative static margin of the free aircraft).
    divergence_lambda_a : float or None
        Clamped only: lowest lambda_a with det(K_c + q K_A) = 0.
    lambda_a_per_q : float
        lambda_a / q of this design (its own t_ref).
    q_max : float
        Upper end of the sweep.
    pitch_gyration : float or None
        Radius of gyration of the non-wing pitch inertia [length] (free only).
    model, result : object
        The model and flutter result (for plots).
    level, modes_level : str
        Ritz level of the reported flutter result and of the modes.
    f_error : list of float
        Estimated relative error of the f_hz (``terms = "auto"`` only).
    q_error : float or None
        Estimated relative error of the first onset with q > 0 (``auto`` only).
    """

    label: str
    error: str = ""
    q_flutter: float | None = None
    lambda_a: float | None = None
    frequency_hz: float | None = None
    frequency_ratio: float | None = None
    rigid_share: float | None = None
    mechanism: str = "none"
    onsets: list[tuple[float, str, float]] = field(default_factory=list)
    omega_1: float = math.nan
    f_hz: list[float] = field(default_factory=list)
    omega: list[float] = field(default_factory=list)
    wing_mass: float = math.nan
    static_margin: float | None = None
    statically_unstable: bool = False
    divergence_lambda_a: float | None = None
    lambda_a_per_q: float = math.nan
    q_max: float = math.nan
    pitch_gyration: float | None = None
    model: StructuralModel | None = None
    result: FlutterResult | None = None
    level: str = ""
    modes_level: str = ""
    f_error: list[float] = field(default_factory=list)
    q_error: float | None = None

    def first(self, kind: str) -> tuple[float, str, float] | None:
        """First onset of one mechanism, or of any oscillatory one (``kind = "flutter"``)."""
        for onset in self.onsets:
            if onset[1] == kind or (kind == "flutter" and onset[1] != "divergence"):
                return onset
        return None

    def first_above_zero(self, oscillatory: bool = False) -> tuple[float, str, float] | None:
        """First onset with q > 0 (and, with ``oscillatory``, not a divergence).

        The same as the first onset unless the aircraft is statically unstable, whose
        first onset (the rigid-pitch divergence at q = 0) it skips.
        """
        for onset in self.onsets:
            if onset[0] > 0.0 and not (oscillatory and onset[1] == "divergence"):
                return onset
        return None

    def ratio(self, onset: tuple[float, str, float] | None) -> float | None:
        """Frequency of an onset / first elastic natural frequency (as ``analyse_flutter``)."""
        return None if onset is None else 2.0 * math.pi * onset[2] / self.omega_1


def classify_onsets(model: StructuralModel, res: FlutterResult) -> list[tuple[float, str, float]]:
    """(lambda_a, mechanism, frequency [Hz]) of every onset crossing of a flutter result.

    ``analyse_flutter`` classifies only the first onset; the later ones are
    classified here with the same rule (``mdo.aeroelastic.flutter.mechanism``). An onset at
    q = 0 (static instability) can only be the first one: its class is taken from
    ``analyse_flutter``.
    """
    ae = aeroelastic(model)
    out = []
    for c in res.crossings:
        if c.kind != "onset":
            continue
        if c.q == 0.0:
            out.append((0.0, res.mechanism, abs(c.lam.imag) / (2.0 * math.pi)))
            continue
        roots = solve_roots(ae, c.q)
        j = int(np.argmin(np.abs(roots.lam - c.lam)))
        a = ae.displacement(roots.right[:, j], roots.lam[j], c.q)
        co = coalescence(ae, res.sweep, c, res.omega_1)
        mech = mechanism(ae, c.lam, a, res.omega_1, co.critical, co.partner)
        out.append((c.q * res.lambda_a_per_q, mech, abs(c.lam.imag) / (2.0 * math.pi)))
    return out


def static_margin(model: StructuralModel, mats: dict[str, Any]) -> float | None:
    """(x_np - x_cm) / r of a free aircraft; x_np the neutral point of the rigid wing.

    The piston-theory pitch stiffness per unit q is K_A[1, 1] = int C (x - x_R) with
    x_R = x_cm, and the lift per unit pitch is K_A[0, 1] = int C, so the rigid
    aircraft is statically stable in pitch when K_A[1, 1] > 0.
    """
    if not model.free:
        return None
    KA = mats["KA"]
    x_np = mats["x_ref"] + KA[1, 1] / KA[0, 1]
    return float((x_np - mats["x_cm"]) / model.aircraft.planform.root_chord)


def divergence_lambda_a(model: StructuralModel, mats: dict[str, Any]) -> float | None:
    """Lowest lambda_a with det(K_c + q K_A) = 0 (clamped root; None if there is none)."""
    if model.free:
        return None
    ev = scipy.linalg.eigvals(mats["Kc"], -mats["KA"])
    ev = ev[np.isfinite(ev)]
    real = ev[(np.abs(ev.imag) <= 1e-9 * np.abs(ev)) & (ev.real > 0.0)].real
    return float(real.min() * lambda_a_per_q(model.aircraft)) if real.size else None


def onset_q(res: FlutterResult) -> np.ndarray:
    """The quantities the flutter estimate covers (``mdo.refinement.flutter_values``:
    q and the natural frequencies of the modes the mechanism names), with the q of the
    first onset with q > 0 (NaN: none).

    The same as ``flutter_values`` unless the aircraft is statically unstable: its first
    onset (q = 0 on every level) has no relative change, so the estimate (and an
    ``auto`` refinement) would never settle on it; the estimate covers the first onset
    after it instead.
    """
    values = flutter_values(res)
    if res.q_flutter != 0.0:
        return values
    later = (c.q for c in res.crossings if c.kind == "onset" and c.q > 0.0)
    values[0] = next(later, np.nan)
    return values


def analyse(label: str, path: Path, overrides: dict[str, Any] | None = None) -> Outcome:
    """Modes and flutter of one problem file with overrides; errors are recorded, not raised.

    With ``terms = "auto"`` (the file default) modes and flutter are each refined
    until their estimated error is below ``ritz.tolerance`` (``refined_modes``;
    the flutter refinement is ``refined_flutter``'s, on ``onset_q``); an
    explicit ``ritz.terms`` is analysed on that level only (convergence studies).
    """
    overrides = {"flight.q_points": Q_POINTS, **(overrides or {})}
    problem = load_problem(path, overrides)
    ac = problem.aircraft
    out = Outcome(label, lambda_a_per_q=lambda_a_per_q(ac))
    out.q_max = problem.flight.q_max
    fus = ac.fuselage
    if fus.boundary == "free":
        out.pitch_gyration = math.sqrt(fus.pitch_inertia / fus.mass)
    try:
        if ac.ritz.auto:
            rm = refined_modes(ac)
            modes = rm.result
            out.f_error = [float(v) for v in rm.estimate.error[:3]]
            out.modes_level = rm.estimate.reported
            fl = refine(
                ac,
                problem.flight,
                frequencies_kept(analyse_flutter),
                onset_q,
                stall=FLUTTER_STALL,
                combine=flutter_estimate,
            )
            model, res = fl.model, fl.result
            out.q_error = fl.estimate.worst
            out.level = fl.estimate.reported
        else:
            model = build_structural_model(ac, problem.flight)
            modes = free_vibration(model)
            res = analyse_flutter(model)
            out.level = out.modes_level = ac.ritz.label
        mats = model.evaluate()
        out.wing_mass = mats["wing_mass"]
        out.static_margin = static_margin(model, mats)
        out.divergence_lambda_a = divergence_lambda_a(model, mats)
        k = modes.rigid
        out.f_hz = [float(v) for v in modes.frequencies_hz[k : k + 3]]
        out.omega = [float(v) for v in modes.Omega[k : k + 3]]
    except AnalysisError as exc:
        out.error = str(exc)
        return out
    out.model, out.result = model, res
    out.q_flutter, out.lambda_a = res.q_flutter, res.lambda_a
    out.frequency_hz, out.frequency_ratio = res.frequency_hz, res.frequency_ratio
    out.rigid_share, out.mechanism = res.rigid_participation, res.mechanism
    out.onsets = classify_onsets(model, res)
    out.omega_1 = res.omega_1
    out.statically_unstable = res.q_flutter == 0.0
    return out


# --------------------------------------------------------------------------------------
# output helpers
# --------------------------------------------------------------------------------------


def fmt(value: Any, digits: int = 4) -> str:
    """A table cell: numbers to ``digits`` significant figures, None as a dash."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def pct(new: float | None, ref: float | None, digits: int = 1) -> str:
    """Relative change of ``new`` against ``ref`` in percent, signed."""
    if new is None or ref is None or ref == 0.0:
        return "—"
    return f"{100.0 * (new / ref - 1.0):+.{digits}f} %"


def err(value: float | None) -> str:
    """An estimated relative error in percent ("—" when unknown, "> 100 %" when unbounded)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if not math.isfinite(value) or value > 1.0:
        return "> 100 %"
    return f"{100.0 * value:.2g} %"


def with_err(value: float | None, error: float | None, digits: int = 4) -> str:
    """``value (est. error)``, e.g. ``10.82 (0.07 %)``."""
    if value is None:
        return "—"
    return f"{fmt(value, digits)} ({err(error)})"


def tensor_terms(path: Path, count: int) -> list[tuple[int, str]]:
    """(ritz.terms, label) of the first ``count`` tensor levels of a problem file's planform."""
    planform = load_problem(path).aircraft.planform
    out = []
    for d in TENSOR_DEGREES[:count]:
        p, q = tensor_degrees(planform, d)
        out.append((p * q, f"{p}x{q}"))
    return out


def markdown(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    """CSV file with full-precision numbers."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow(
                ["" if v is None else f"{v:.10g}" if isinstance(v, float) else v for v in row]
            )
    return path


#: Short mechanism names in tables.
SHORT = {"body-freedom": "BF", "bending-torsion": "BT", "divergence": "DIV", "none": ""}

#: Table text of the onset at q = 0 of a statically unstable aircraft.
STATIC = "static (q = 0)"


def onsets_text(out: Outcome, limit: int = 3) -> str:
    """First onsets as 'mechanism lambda_a' (BF, BT, DIV), or 'none up to lambda_a_max'.

    The onset at q = 0 of a statically unstable aircraft is shown as ``STATIC``.
    """
    if out.error:
        return "error"
    if not out.onsets:
        return f"none up to {out.q_max * out.lambda_a_per_q:.4g}"
    return ", ".join(
        STATIC if la == 0.0 else f"{SHORT.get(m, m)} {la:.4g}" for la, m, _ in out.onsets[:limit]
    )


def first_mechanism(out: Outcome) -> str:
    """Mechanism of the first onset; ``divergence, static (q = 0)`` for a static instability."""
    return f"{out.mechanism}, {STATIC}" if out.statically_unstable else out.mechanism


def _branches(res: FlutterResult, count: int) -> list[int]:
    """The ``count`` lowest upper-half branches and every branch with a crossing."""
    lam1 = res.sweep.lam[min(1, len(res.sweep.q) - 1)]
    upper = sorted(
        (b for b in range(lam1.size) if lam1[b].imag >= 0.0),
        key=lambda b: abs(res.sweep.lam[0, b]),
    )[:count]
    return upper + sorted({c.branch for c in res.crossings} - set(upper))


def plot_vg_grid(cases: Sequence[Outcome], title: str, path: Path, count: int = 6) -> Path:
    """Damping and frequency against lambda_a for several designs side by side."""
    fig, axes = plt.subplots(
        2, len(cases), figsize=(4.6 * len(cases), 7.0), squeeze=False, layout="constrained"
    )
    for col, out in enumerate(cases):
        ax_g, ax_f = axes[0, col], axes[1, col]
        res = out.result
        if res is None:
            ax_g.set_title(f"{out.label}: {out.error}", fontsize=9)
            continue
        sw = res.sweep
        lam_a = sw.q * res.lambda_a_per_q
        for n, b in enumerate(_branches(res, count)):
            lam = sw.lam[:, b]
            mag = np.where(np.abs(lam) > 0, np.abs(lam), np.nan)
            name = sw.labels[b].removesuffix(" (-)")
            ax_g.plot(lam_a, lam.real / mag, color=f"C{n % 10}", lw=1.3, label=name)
            ax_f.plot(lam_a, np.abs(lam.imag) / (2 * np.pi), color=f"C{n % 10}", lw=1.3)
        for la, mech, f in out.onsets:
            ax_g.plot(la, 0.0, MARKERS.get(mech, "o"), mfc="none", mec="k", ms=9)
            ax_f.plot(la, f, MARKERS.get(mech, "o"), mfc="none", mec="k", ms=9)
        ax_g.axhline(0.0, color="k", lw=0.8)
        if out.statically_unstable:
            nxt = out.first_above_zero()
            later = "none" if nxt is None else f"{nxt[1]} at λa = {fmt(nxt[0])}"
            first = f"static divergence (rigid pitch, q = 0)\nfirst onset with q > 0: {later}"
        elif out.lambda_a is not None:
            first = f"{out.mechanism} at λa = {fmt(out.lambda_a)}"
        else:
            first = "stable"
        est = "" if out.q_error is None else f", est. error {err(out.q_error)}"
        ax_g.set_title(f"{out.label} ({out.level}{est})\nfirst onset: {first}", fontsize=9)
        ax_g.set_ylim(-1.05, 1.05)
        ax_g.set_ylabel("Re(λ)/|λ|  (> 0 unstable)")
        ax_f.set_ylabel("|Im(λ)|/2π [Hz]")
        ax_f.set_xlabel("λa (Eq. 44)")
        ax_g.legend(fontsize=7, loc="lower left", ncol=2)
        for ax in (ax_g, ax_f):
            ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"{title}\n(markers: onsets; o body-freedom, □ bending-torsion, △ divergence)",
        fontsize=10,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------
# Fig. 4: flutter convergence with n
# --------------------------------------------------------------------------------------

TERMS = list(range(4, 31, 2))
REFERENCE_TERMS = 40

#: Tensor levels of the convergence figures (base degrees 4 ... 17).
TENSOR_LEVELS = 9


def study_fig4(out_dir: Path) -> str:
    """lambda_a of the first flutter onset against n: legendre, qcf and the tensor levels.

    The reference is the file default (``terms = "auto"``, tensor) with its
    estimated error; legendre n = 40 is shown as well. A statically unstable
    aircraft (AN1-FSW30) has its first onset at q = 0 for every n (the rigid-pitch
    divergence, which does not depend on n); its convergence is that of the first
    onset with q > 0.
    """
    cases = [
        ("AN1-FSW30", PAPER / "an1_forward.toml", 300.0),
        ("OR1-FSW30", PAPER / "or1_forward.toml", 60.0),
    ]
    rows, results, tensor, auto = [], {}, {}, {}
    for name, path, lmax in cases:
        tensor[name] = tensor_terms(path, TENSOR_LEVELS)
        runs = [("legendre", n) for n in [*TERMS, REFERENCE_TERMS]]
        runs += [("qcf", n) for n in TERMS] + [("tensor", n) for n, _ in tensor[name]]
        runs += [("auto", 0)]
        for basis, n in runs:
            over: dict[str, Any] = {"flight.lambda_a_max": lmax}
            if basis != "auto":
                over |= {"ritz.terms": n, "ritz.basis": basis}
            o = analyse(name, path, over)
            results[name, basis, n] = o
            if basis == "auto":
                auto[name] = o
            nxt = o.first_above_zero()
            rows.append(
                [
                    name,
                    basis,
                    n,
                    o.level,
                    o.lambda_a,
                    o.mechanism,
                    o.statically_unstable,
                    None if nxt is None else nxt[0],
                    None if nxt is None else nxt[1],
                    o.ratio(nxt),
                    o.q_error,
                    o.static_margin,
                    o.error,
                ]
            )
    write_csv(
        out_dir / "fig4_convergence.csv",
        [
            "wing",
            "basis",
            "n",
            "level",
            "lambda_a_first_onset",
            "mechanism_first_onset",
            "statically_unstable",
            "lambda_a_first_onset_q_gt_0",
            "mechanism_first_onset_q_gt_0",
            "frequency_ratio_first_onset_q_gt_0",
            "estimated_rel_error_q_gt_0",
            "static_margin",
            "error",
        ],
        rows,
    )

    def above(o: Outcome) -> tuple[float | None, str]:
        nxt = o.first_above_zero()
        return (None, "none") if nxt is None else (nxt[0], nxt[1])

    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), layout="constrained")
    for ax, (name, _, lmax) in zip(axes, cases, strict=True):
        static = all(o.statically_unstable for (wing, _, _), o in results.items() if wing == name)
        curves = (
            ("legendre", "-", "C0", TERMS),
            ("qcf", "--", "C1", TERMS),
            ("tensor", "-.", "C2", [n for n, _ in tensor[name]]),
        )
        for basis, style, color, ns in curves:
            la = [above(results[name, basis, n])[0] for n in ns]
            y = np.array([np.nan if v is None else v for v in la], dtype=float)
            label = basis if basis != "tensor" else "tensor levels (default basis)"
            ax.plot(ns, y, style, color=color, label=label)
            for mech, mk in MARKERS.items():
                sel = [i for i, n in enumerate(ns) if above(results[name, basis, n])[1] == mech]
                if sel and mech != "none":
                    ax.plot(np.array(ns)[sel], y[sel], mk, color=color, mfc="none", ms=6)
            none = [n for n in ns if above(results[name, basis, n])[0] is None]
            if none:
                ax.plot(
                    none,
                    [lmax] * len(none),
                    "v",
                    color=color,
                    ms=6,
                    label=f"{basis}: none up to λa = {lmax:g}",
                )
        ref = above(results[name, "legendre", REFERENCE_TERMS])[0]
        if ref is not None:
            ax.axhline(ref, color="k", ls=":", lw=1, label=f"legendre n = {REFERENCE_TERMS}")
        a = auto[name]
        la_auto = above(a)[0]
        if la_auto is not None:
            ax.axhspan(
                la_auto * (1 - a.q_error),
                la_auto * (1 + a.q_error),
                color="C3",
                alpha=0.25,
                lw=0,
            )
            ax.axhline(
                la_auto,
                color="C3",
                lw=1,
                label=f"auto ({a.level}): {la_auto:.4g}, est. error {err(a.q_error)}",
            )
        ax.axvline(20, color="0.6", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("number of w functions (legendre, qcf: n; tensor: p q)")
        mech = above(results[name, "legendre", 20])[1]
        if static:
            ax.set_ylabel("λa of the first onset with q > 0 (Eq. 44)")
            title = (
                f"{name}: statically unstable (static divergence at q = 0 for every n);\n"
                f"first onset with q > 0 against n (legendre n = 20: {mech})"
            )
        else:
            ax.set_ylabel("first-onset λa (Eq. 44)")
            title = f"{name}: first onset against n (legendre n = 20: {mech})"
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 4 analogue: flutter dynamic-pressure convergence (o BF, □ BT, △ DIV)")
    fig.savefig(out_dir / "fig4_convergence.png", dpi=100)
    plt.close(fig)

    def cell(o: Outcome | None, lmax: float) -> str:
        if o is None:
            return ""
        if o.error:
            return "error"
        la, mech = above(o)
        text = f"none ≤ {lmax:g}" if la is None else f"{la:.4g} {SHORT[mech]}"
        return f"{STATIC}; {text}" if o.statically_unstable else text

    header = ["n"] + [f"{name} {basis}" for name, _, _ in cases for basis in ("legendre", "qcf")]
    table = []
    for n in [*TERMS, REFERENCE_TERMS]:
        row: list[Any] = [n]
        for name, _, lmax in cases:
            for basis in ("legendre", "qcf"):
                row.append(cell(results.get((name, basis, n)), lmax))
        table.append(row)
    text = markdown(header, table)
    t_header = ["level"] + [f"{name} tensor" for name, _, _ in cases]
    t_table = []
    for i in range(TENSOR_LEVELS):
        row = [" / ".join(f"{tensor[name][i][1]} ({tensor[name][i][0]})" for name, _, _ in cases)]
        for name, _, lmax in cases:
            row.append(cell(results[name, "tensor", tensor[name][i][0]], lmax))
        t_table.append(row)
    row = ["auto: " + " / ".join(auto[name].level for name, _, _ in cases)]
    for name, _, lmax in cases:
        row.append(f"{cell(auto[name], lmax)} (est. error {err(auto[name].q_error)})")
    t_table.append(row)
    text += (
        "\nTensor levels (p x q w functions; the default basis) and the file default "
        '(`terms = "auto"`) with its estimated relative error:\n\n' + markdown(t_header, t_table)
    )
    notes = []
    for name, _, _ in cases:
        a = auto[name]
        ref, _ = above(a)
        leg40 = above(results[name, "legendre", REFERENCE_TERMS])[0]
        notes.append(
            f"- {name}, default (auto, {a.level}): λa = {fmt(ref)} ({above(a)[1]}), "
            f"estimated error {err(a.q_error)}; legendre n = {REFERENCE_TERMS}: "
            f"{fmt(leg40)} ({pct(leg40, ref)})"
        )
        for basis in ("legendre", "qcf"):
            o = results[name, basis, 20]
            la, mech = above(o)
            what = "first onset"
            if o.statically_unstable:
                kind = "onset with q > 0" if mech == "divergence" else "oscillatory onset"
                what = (
                    f"first onset {STATIC}, static margin {fmt(o.static_margin)} r; "
                    f"first {kind} (the aircraft is statically unstable)"
                )
            notes.append(
                f"- {name}, {basis} n = 20: {what}: λa = {fmt(la)} ({mech}), "
                f"{pct(la, ref)} against the default (λa = {fmt(ref)})"
            )
    if any(o.statically_unstable and o.first_above_zero() for o in results.values()):
        notes.append(
            f"\n{STATIC}: mdo reports the rigid-pitch divergence at q = 0 as the first onset "
            "(negative static margin); the value after it is the first onset with q > 0."
        )
    return text + "\n" + "\n".join(notes) + "\n"


# --------------------------------------------------------------------------------------
# Fig. 5: cantilever plate convergence
# --------------------------------------------------------------------------------------

#: Converged thin-plate omega a^2 sqrt(rho h / D) of the square cantilever (nu = 0.3).
CANTILEVER_SQUARE = (3.4710, 8.5063, 21.284, 27.199, 30.955)


def plate_parameters(path: Path, overrides: dict[str, Any]) -> tuple[float, float, float]:
    """The factor omega -> omega a^2 sqrt(rho h / D) of a single-material plate (a: span)."""
    problem = load_problem(path, overrides)
    ac = problem.aircraft
    model = build_structural_model(ac)
    mass = float(model.evaluate()["wing_mass"])
    pf = ac.planform
    area = 0.5 * (pf.root_chord + pf.tip_chord) * pf.semi_span
    # the layers are one half of a symmetric laminate
    h = 2.0 * sum(float(layer.control.ravel()[0]) for layer in ac.layers)
    mat = ac.layers[0].material
    D = mat.E1 * h**3 / (12.0 * (1.0 - mat.nu12**2))
    return pf.semi_span**2 * math.sqrt(mass / area / D), pf.semi_span / pf.root_chord, h


def study_fig5(out_dir: Path) -> str:
    """Square cantilever (PL1 steel, clamped root) against converged thin-plate values.

    The paper's Fig. 5 is PL1 (AR 5) against Leissa-type exact values it does
    not list; the square plate (PL1 at AR 2) is the case with converged values
    to compare with. PL1 itself is reported at the default with its estimate.
    """
    pl1 = PROBLEMS / "pl1.toml"
    square = {"planform.aspect_ratio": 2.0}
    scale, ratio, h = plate_parameters(pl1, square)
    count = len(CANTILEVER_SQUARE)

    def params(overrides: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, str]:
        problem = load_problem(pl1, {**square, **overrides})
        if problem.aircraft.ritz.auto:
            rm = refined_modes(problem.aircraft)
            modes, error, level = rm.result, rm.estimate.error, rm.estimate.reported
        else:
            modes = free_vibration(build_structural_model(problem.aircraft))
            error, level = np.full(count, np.nan), problem.aircraft.ritz.label
        k = modes.rigid
        om = np.full(count, np.nan)
        vals = modes.omega[k : k + count] * scale
        om[: len(vals)] = vals
        e = np.full(count, np.nan)
        e[: min(count, len(error))] = error[:count]
        return om, e, level

    # the square plate's tensor levels
    planform = load_problem(pl1, square).aircraft.planform
    tensor = []
    for d in TENSOR_DEGREES[:TENSOR_LEVELS]:
        p, q = tensor_degrees(planform, d)
        tensor.append((p * q, f"{p}x{q}"))
    curves: dict[str, list[tuple[int, str, np.ndarray]]] = {"legendre": [], "qcf": [], "tensor": []}
    failures = []
    for basis in ("legendre", "qcf"):
        for n in TERMS:
            try:
                om, _, level = params({"ritz.terms": n, "ritz.basis": basis})
            except AnalysisError as exc:
                failures.append(f"{basis} n = {n}: {exc}")
                continue
            curves[basis].append((n, level, om))
    for n, _ in tensor:
        om, _, level = params({"ritz.terms": n, "ritz.basis": "tensor"})
        curves["tensor"].append((n, level, om))
    auto_om, auto_err, auto_level = params({})
    exact = np.array(CANTILEVER_SQUARE)

    rows = []
    for basis, pts in curves.items():
        for n, level, om in pts:
            rows.append([basis, n, level, *om, *(100 * (om / exact - 1))])
    rows.append(["auto", 0, auto_level, *auto_om, *(100 * (auto_om / exact - 1))])
    mode_cols = [f"Omega{j + 1}" for j in range(count)]
    write_csv(
        out_dir / "fig5_square_cantilever.csv",
        ["basis", "n", "level", *mode_cols, *[f"{c}_vs_exact_pct" for c in mode_cols]],
        rows,
    )

    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), layout="constrained")
    styles = {"legendre": ("-", "o"), "qcf": ("--", "s"), "tensor": ("-.", "^")}
    for j in range(count):
        for basis, pts in curves.items():
            ns = [n for n, _, _ in pts]
            y = np.array([om[j] for _, _, om in pts])
            ls, mk = styles[basis]
            lab = basis if j == 0 else None
            axes[0].plot(ns, y, ls, marker=mk, ms=3, color=f"C{j}", label=lab)
            axes[1].plot(ns, np.abs(y / exact[j] - 1) * 100, ls, marker=mk, ms=3, color=f"C{j}")
        axes[0].axhline(exact[j], color=f"C{j}", ls=":", lw=0.9)
    axes[0].set_ylim(0.0, 1.3 * exact[-1])
    axes[0].set_ylabel("ω a² √(ρh/D)")
    axes[0].set_title("square cantilever: modes 1-5 (dotted: converged thin plate)", fontsize=10)
    axes[1].set_yscale("log")
    axes[1].axhline(100 * 2e-3, color="k", lw=0.8, ls="--")
    axes[1].set_ylabel("|error| vs converged thin plate [%]")
    axes[1].set_title(
        f"error (colours: modes 1-5; dashed line: 0.2 %); auto {auto_level}", fontsize=10
    )
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("number of w functions (legendre, qcf: n; tensor: p q)")
        ax.grid(True, alpha=0.3, which="both")
    axes[0].legend(fontsize=8, title="basis (line style)")
    fig.suptitle(
        f"Fig. 5 analogue: steel cantilever plate, square (PL1 material, h = {h:g} in, "
        "clamped root)"
    )
    fig.savefig(out_dir / "fig5_square_cantilever.png", dpi=100)
    plt.close(fig)

    header = ["basis", "n", "level"] + [f"Ω{j + 1} (vs exact)" for j in range(count)]
    table = []
    shown = {4, 8, 12, 16, 20, 24, 30}
    for basis, pts in curves.items():
        for n, level, om in pts:
            if basis != "tensor" and n not in shown:
                continue
            table.append(
                [basis, n, level]
                + [
                    f"{v:.4f} ({pct(float(v), float(x), 2)})"
                    for v, x in zip(om, exact, strict=True)
                ]
            )
    table.append(
        ["auto", "—", auto_level]
        + [
            f"{v:.4f} ({pct(float(v), float(x), 2)}; est. {err(float(e))})"
            for v, x, e in zip(auto_om, exact, auto_err, strict=True)
        ]
    )
    table.append(["converged thin plate", "—", "—"] + [f"{v:.4f}" for v in exact])
    # PL1 as shipped (the paper's AR 5 plate) at the default
    problem = load_problem(pl1)
    rm = refined_modes(problem.aircraft)
    k = rm.result.rigid
    pl1_scale, pl1_ratio, _ = plate_parameters(pl1, {})
    pl1_om = rm.result.omega[k : k + count] * pl1_scale
    text = (
        f"Square plate: PL1 (`problems/pl1.toml`, steel, h = {h:g} in, clamped root) with "
        f"`planform.aspect_ratio = 2` (span / chord = {ratio:.3g}); ω a² √(ρh/D) with a the "
        "side, D = E h³ / 12(1 - ν²), ρh the plate's mass per area. In brackets: the change "
        "against the converged thin-plate values (mdo is a first-order shear-deformation "
        f"model, h / a = {h / planform.semi_span:.3g}).\n\n"
    )
    text += markdown(header, table)
    if failures:
        text += "\nFailed: " + "; ".join(failures) + "\n"
    text += (
        f"\nPL1 as shipped (AR 5, span / chord = {pl1_ratio:.3g}), "
        f"default ({rm.estimate.reported}): "
        "ω s² √(ρh/D) = "
        + ", ".join(
            f"{v:.4f} (est. {err(float(e))})"
            for v, e in zip(pl1_om, rm.estimate.error, strict=False)
        )
        + "; Ω (Eq. 43) = "
        + ", ".join(f"{v:.4f}" for v in rm.result.Omega[k : k + count])
        + ".\n"
    )
    return text


# --------------------------------------------------------------------------------------
# Figs. 6 and 7: tailoring-ply angle
# --------------------------------------------------------------------------------------

ANGLES = "-30.0:30.0:25"

#: (label, problem file, tailoring layer, group); group "shipped" = Table 2 wings as
#: shipped (Fig. 6 per the brief), "forward" = the body-freedom wings of Fig. 7.
PLY_WINGS = [
    ("AN1", PROBLEMS / "an1.toml", 5, "shipped"),
    ("OR1", PROBLEMS / "or1.toml", 5, "shipped"),
    ("IS1", PROBLEMS / "is1.toml", 3, "both"),
    ("OR1-FSW30", PAPER / "or1_forward.toml", 5, "forward"),
    ("OR1-AR6", PAPER / "or1_ar6_forward.toml", 5, "forward"),
    ("AN1-FSW30", PAPER / "an1_forward.toml", 5, "forward"),
]


def run_mdo_sweep(
    path: Path, key: str, spec: str, out_dir: Path, extra: Sequence[str] = ()
) -> list[dict[str, str]]:
    """``mdo sweep PATH --set KEY=SPEC --out OUT_DIR [EXTRA]``; returns the rows of its CSV."""
    buf = io.StringIO()
    # this script's own folder, regenerated: the committed copy has no mdo results
    # marker (``mdo sweep`` replaces only folders it wrote), so it is removed first
    shutil.rmtree(out_dir, ignore_errors=True)
    argv = ["sweep", str(path), "--set", f"{key}={spec}", "--out", str(out_dir), *extra]
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        status = mdo_main(argv)
    if status != 0:
        raise RuntimeError(f"mdo sweep {path} failed with status {status}")
    stem = "sweep_" + "".join(ch if ch.isalnum() else "_" for ch in key).strip("_")
    with (out_dir / f"{stem}.csv").open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _column(rows: list[dict[str, str]], prefix: str) -> np.ndarray:
    """A numeric column of an ``mdo sweep`` CSV (empty cells as NaN)."""
    key = next(k for k in rows[0] if k.startswith(prefix))
    return np.array([float(r[key]) if r[key] else np.nan for r in rows])


def vertex(x: np.ndarray, y: np.ndarray) -> tuple[float, float, bool]:
    """Location and value of the maximum and whether it is interior.

    A parabola through the best grid point and its two neighbours; the grid point
    itself (``interior = False``) at an end of the range or next to a missing value.
    """
    i = int(np.nanargmax(y))
    if i == 0 or i == len(y) - 1 or np.isnan(y[i - 1 : i + 2]).any():
        return float(x[i]), float(y[i]), False
    c = np.polyfit(x[i - 1 : i + 2], y[i - 1 : i + 2], 2)
    xv = -c[1] / (2 * c[0])
    return float(xv), float(np.polyval(c, xv)), True


def first_onsets_above_zero(
    path: Path, key: str, angles: np.ndarray, first_q: np.ndarray
) -> tuple[np.ndarray, list[str], np.ndarray, list[str]]:
    """lambda_a, mechanism, estimated error and level of the first onset with q > 0 per angle.

    For a wing whose ``mdo sweep`` reports the static divergence at q = 0 (the
    aircraft is statically unstable), each angle is analysed again (``analyse``,
    refined on ``onset_q``) to find the first onset after it; ``first_q`` (the
    sweep's q_flutter) is checked against it.
    """
    la, mech, error, level = [], [], [], []
    for a, q0 in zip(angles, first_q, strict=True):
        o = analyse(f"{path.stem} {a:g}", path, {key: float(a)})
        if (q0 == 0.0) != o.statically_unstable:
            raise RuntimeError(f"{path} at {a:g} deg: mdo sweep and analyse_flutter disagree")
        nxt = o.first_above_zero()
        la.append(np.nan if nxt is None else nxt[0])
        mech.append("none" if nxt is None else nxt[1])
        error.append(np.nan if o.q_error is None else o.q_error)
        level.append(o.level)
    return np.array(la), mech, np.array(error), level


#: Level at which ``mdo sweep`` runs a statically unstable wing (w functions): its
#: first onset is at q = 0 on every level, so ``terms = "auto"`` would never settle
#: (``onset_q``); its first onset with q > 0 comes from ``first_onsets_above_zero``.
STATIC_SWEEP_TERMS = 80


def study_ply_angle(out_dir: Path) -> str:
    """Figs. 6-7: ``mdo sweep`` of the tailoring-ply angle for six wings.

    ``lambda_a`` is the first onset with q > 0: the first onset that ``mdo sweep``
    reports, except for a statically unstable wing (AN1-FSW30), whose first onset is
    the static divergence at q = 0 at every angle.
    """
    data = {}
    for name, path, layer, group in PLY_WINGS:
        key = f"layers[{layer}].angle_deg"
        problem = load_problem(path)
        start = build_structural_model(problem.aircraft, problem.flight)
        margin = static_margin(start, start.evaluate())
        extra = ["--terms", str(STATIC_SWEEP_TERMS)] if margin is not None and margin < 0 else []
        rows = run_mdo_sweep(path, key, ANGLES, out_dir / name.lower(), extra)
        angle = _column(rows, "layers[")
        first_q = _column(rows, "q_flutter")
        first_la = _column(rows, "lambda_a")
        first_mech = [r["mechanism"] or "none" for r in rows]
        static = first_q == 0.0
        if static.any():
            la, mech, q_err, q_level = first_onsets_above_zero(path, key, angle, first_q)
        else:
            la, mech = first_la, first_mech
            q_err = _column(rows, "q est")
            q_level = [r["flutter level"] for r in rows]
        data[name] = {
            "f1_error": _column(rows, "f1 est"),
            "modes_level": [r["modes level"] for r in rows],
            "q_error": q_err,
            "flutter_level": q_level,
            "sweep_terms": extra[1] if extra else "auto",
            "group": group,
            "angle": angle,
            "omega": _column(rows, "Omega1"),
            "first_lambda_a": first_la,
            "first_mechanism": first_mech,
            "static": static,
            "lambda_a": la,
            "mechanism": mech,
        }
    unstable = [name for name, d in data.items() if d["static"].any()]
    # combined CSV
    header = [
        "wing",
        "angle_deg",
        "Omega1",
        "lambda_a_first_onset",
        "mechanism_first_onset",
        "statically_unstable",
        "lambda_a_first_onset_q_gt_0",
        "mechanism_first_onset_q_gt_0",
        "Omega1_est_rel_error",
        "modes_level",
        "lambda_a_q_gt_0_est_rel_error",
        "flutter_level",
    ]
    rows_out = []
    for name, d in data.items():
        for i, a in enumerate(d["angle"]):
            rows_out.append(
                [
                    name,
                    float(a),
                    float(d["omega"][i]),
                    None if np.isnan(d["first_lambda_a"][i]) else float(d["first_lambda_a"][i]),
                    d["first_mechanism"][i],
                    bool(d["static"][i]),
                    None if np.isnan(d["lambda_a"][i]) else float(d["lambda_a"][i]),
                    d["mechanism"][i],
                    float(d["f1_error"][i]),
                    d["modes_level"][i],
                    float(d["q_error"][i]),
                    d["flutter_level"][i],
                ]
            )
    write_csv(out_dir / "ply_angle_all.csv", header, rows_out)

    # Fig. 6: Omega1 / Omega1(0)
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), layout="constrained", sharey=True)
    groups = (("shipped", "Table 2 wings as shipped"), ("forward", "forward-swept Fig. 7 wings"))
    for ax, (group, title) in zip(axes, groups, strict=True):
        for n, (name, d) in enumerate(data.items()):
            if d["group"] not in (group, "both"):
                continue
            a, om = d["angle"], d["omega"]
            om0 = float(om[np.argmin(np.abs(a))])
            xv, yv, _ = vertex(a, om / om0)
            ax.plot(a, om / om0, "-o", ms=3, color=f"C{n}", label=f"{name} (Ω1(0) = {om0:.3f})")
            ax.plot(xv, yv, "*", color=f"C{n}", ms=12, mec="k")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("tailoring-ply angle from the midchord line [deg, + aft]")
        ax.set_title(f"{title} (★ maximum)", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("Ω1 / Ω1(0 deg), first elastic mode")
    fig.suptitle("Fig. 6 analogue: first elastic frequency parameter against ply angle")
    fig.savefig(out_dir / "fig6_omega_vs_ply_angle.png", dpi=100)
    plt.close(fig)

    # Fig. 7: lambda_a / lambda_a(0) and raw lambda_a
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.8), layout="constrained")
    for n, (name, d) in enumerate(data.items()):
        if d["group"] not in ("forward", "both"):
            continue
        a, la = d["angle"], d["lambda_a"]
        la0 = float(la[np.argmin(np.abs(a))])
        # a statically unstable wing (first onset with q > 0) only in the absolute panel
        panels = [(axes[1], la)] if name in unstable else [(axes[0], la / la0), (axes[1], la)]
        label = f"{name}: statically unstable, first onset with q > 0" if name in unstable else name
        for ax, y in panels:
            ax.plot(a, y, "-", color=f"C{n}", lw=1, label=label)
            for mech, mk in MARKERS.items():
                sel = np.array([m == mech for m in d["mechanism"]])
                if sel.any() and mech != "none":
                    ax.plot(a[sel], y[sel], mk, color=f"C{n}", ms=4, mfc="none")
        if name not in unstable:
            xv, yv, _ = vertex(a, la / la0)
            axes[0].plot(xv, yv, "*", color=f"C{n}", ms=12, mec="k")
    axes[0].set_ylabel("λa / λa(0 deg)")
    axes[1].set_ylabel("first-onset λa (Eq. 44)\n(statically unstable: first onset with q > 0)")
    axes[1].set_yscale("log")
    for ax in axes:
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("tailoring-ply angle from the midchord line [deg, + aft]")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_title("body-freedom wings, normalised by the 0-deg value (★ maximum)", fontsize=10)
    axes[1].set_title("absolute (o body-freedom, □ bending-torsion, △ divergence)", fontsize=10)
    fig.suptitle("Fig. 7 analogue: first-onset dynamic pressure against ply angle")
    fig.savefig(out_dir / "fig7_lambda_vs_ply_angle.png", dpi=100)
    plt.close(fig)

    table = []
    for name, d in data.items():
        a, om, la = d["angle"], d["omega"], d["lambda_a"]
        i0 = int(np.argmin(np.abs(a)))
        ao, _, _ = vertex(a, om)
        row: list[Any] = [name, float(om[i0]), float(a[int(np.nanargmax(om))]), round(ao, 1)]
        if np.isnan(la).all():
            row += [None, None, None, None, ""]
        else:
            al, lv, interior = vertex(a, la)
            mechs = "/".join(sorted({m for m in d["mechanism"] if m != "none"}))
            edge = "" if interior else " (edge)"
            i = int(np.nanargmax(la))
            if interior and len(set(d["mechanism"][i - 1 : i + 2])) > 1:
                al, lv, edge = float(a[i]), float(la[i]), " (mechanism change)"
            elif interior and np.nanmin(la[i - 1 : i + 2]) < 0.5 * la[i]:
                # another branch's onset takes over next to the maximum: no parabola
                al, lv, edge = float(a[i]), float(la[i]), " (jump to another onset)"
            mech0 = d["mechanism"][i0]
            if d["static"].any():
                statics = "every angle" if d["static"].all() else "some angles"
                mech0 = f"{STATIC}, then {mech0}" if d["static"][i0] else mech0
                mechs = f"{STATIC} at {statics}, then {mechs}"
            row += [float(la[i0]), mech0, f"{al:.1f}{edge}", pct(lv, float(la[i0])) + edge, mechs]
        row += [
            f"{err(float(np.nanmax(d['f1_error'])))} / {err(float(np.nanmax(d['q_error'])))}",
        ]
        table.append(row)
    header = [
        "wing",
        "Ω1(0)",
        "Ω1 max at (grid) [deg]",
        "Ω1 max at (fit) [deg]",
        "λa(0)",
        "mechanism at 0",
        "λa max at (fit) [deg]",
        "λa gain max vs 0",
        "mechanisms over ±30 deg",
        "est. error Ω1 / λa (worst angle)",
    ]
    note = (
        f"\n{', '.join(unstable)}: statically unstable; mdo's first onset is the static "
        "divergence at q = 0 (`mdo sweep` reports λa = 0, divergence), so its λa columns "
        "are those of the first onset with q > 0 (`ply_angle_all.csv` has both).\n"
        if unstable
        else ""
    )
    for name in unstable:
        note += (
            f"\n{name}: `mdo sweep` runs at the fixed level of {data[name]['sweep_terms']} "
            "w functions (`--terms`; with `auto` the q = 0 onset, equal on every level, "
            "has no relative change, so the refinement would never settle); its λa "
            "(first onset with q > 0) and estimated error come from the refinement of "
            "that onset at each angle (levels "
            + ", ".join(sorted(set(data[name]["flutter_level"])))
            + ").\n"
        )
    return markdown(header, table) + note


# --------------------------------------------------------------------------------------
# ply distribution
# --------------------------------------------------------------------------------------


def distribution_shapes(control: np.ndarray) -> dict[str, np.ndarray]:
    """Unscaled degree-(1, 1) Bernstein arrays (rows root->tip, columns LE->TE).

    Chordwise variants keep the nominal spanwise variation of the chordwise mean;
    spanwise variants are uniform along the chord. "full": linear from the
    favoured edge to FULL_FLOOR of it at the other edge; "half": 3 : 1.
    """
    mean = control.mean(axis=1)  # chordwise mean at root and tip (bilinear field)
    shapes = {}
    for tag, floor in (("full", FULL_FLOOR), ("half", HALF_FLOOR)):
        shapes[f"LE {tag}"] = np.outer(mean, [1.0, floor])
        shapes[f"TE {tag}"] = np.outer(mean, [floor, 1.0])
        shapes[f"root {tag}"] = np.array([[1.0, 1.0], [floor, floor]])
        shapes[f"tip {tag}"] = np.array([[floor, floor], [1.0, 1.0]])
    return shapes


def mass_matched(path: Path, layer: int) -> tuple[np.ndarray, dict[str, np.ndarray], float]:
    """Nominal control array of ``layer`` and each shape scaled to the nominal wing mass.

    The wing mass (``model.evaluate()["wing_mass"]``) is affine in the layer's
    control values: M(c) = M_rest + L c, with M_rest the mass at c = 0. Each
    shape is scaled by (M_nom - M_rest) / (M(shape) - M_rest).
    """
    problem = load_problem(path)
    model = build_structural_model(problem.aircraft)
    nominal = problem.aircraft.layers[layer - 1].control
    sl = model.layout.thickness[layer - 1]

    def mass(control: np.ndarray) -> float:
        p = model.p0.copy()
        p[sl] = control.ravel()
        return float(model.evaluate(p)["wing_mass"])

    m_nom, m_rest = mass(nominal), mass(np.zeros_like(nominal))
    scaled = {
        k: s * (m_nom - m_rest) / (mass(s) - m_rest)
        for k, s in distribution_shapes(nominal).items()
    }
    return nominal, scaled, m_nom - m_rest


#: Shipped files of the four "full" OR1-AR6 variants.
VARIANT_FILES = {
    "LE full": PAPER / "or1_ar6_ply_le.toml",
    "TE full": PAPER / "or1_ar6_ply_te.toml",
    "root full": PAPER / "or1_ar6_ply_root.toml",
    "tip full": PAPER / "or1_ar6_ply_tip.toml",
}

#: Paper's flutter dynamic-pressure changes of the OR1-AR6 study [%].
PAPER_FLUTTER = {"LE": 25.0, "TE": -25.0, "root": 29.0, "tip": -35.0}


def shipped_control(path: Path, layer: int) -> np.ndarray:
    """The Bernstein control array of ``layer`` in a problem file."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return np.array(data["layers"][layer - 1]["thickness"]["bernstein"], dtype=float)


def study_ply_distribution(out_dir: Path) -> str:
    """OR1-AR6 flutter and AN1 frequencies for linear tailoring-layer distributions."""
    base = PAPER / "or1_ar6_forward.toml"
    nominal, scaled, layer_mass = mass_matched(base, 5)
    designs: dict[str, Outcome] = {"nominal": analyse("nominal", base)}
    shipped_ok = {}
    for key, arr in scaled.items():
        over = {"layers[5].thickness": {"bernstein": arr.tolist()}}
        if key in VARIANT_FILES:
            ship = shipped_control(VARIANT_FILES[key], 5)
            shipped_ok[key] = float(np.max(np.abs(ship - arr) / np.max(arr)))
            if shipped_ok[key] > 1e-5:
                raise RuntimeError(
                    f"{VARIANT_FILES[key]}: layer 5 differs from the mass-matched array "
                    f"{arr.tolist()} (max rel. difference {shipped_ok[key]:.2e}); regenerate it"
                )
            designs[key] = analyse(key, VARIANT_FILES[key])
        else:
            designs[key] = analyse(key, base, over)
    nom = designs["nominal"]
    ref_la = nom.lambda_a_per_q
    rows, table = [], []
    for key, o in designs.items():
        arr = nominal if key == "nominal" else scaled[key]
        dm = o.wing_mass / nom.wing_mass - 1.0
        if abs(dm) > 1e-3:
            raise RuntimeError(f"{key}: wing mass differs by {100 * dm:.3f} % from nominal")
        paper = PAPER_FLUTTER.get(key.split()[0]) if key.endswith("full") else None
        src = VARIANT_FILES.get(key, base).relative_to(ROOT)
        rows.append(
            [
                key,
                json.dumps(np.round(arr, 6).tolist()),
                o.wing_mass,
                dm,
                o.q_flutter,
                None if o.q_flutter is None else o.q_flutter * ref_la,
                o.mechanism,
                o.frequency_hz,
                *o.f_hz,
                paper,
                str(src),
            ]
        )
        # the q_F change is a difference of two refined values: its error is at most the sum
        change_err = None if key == "nominal" else (o.q_error or 0.0) + (nom.q_error or 0.0)
        table.append(
            [
                key,
                "[" + "; ".join(", ".join(f"{v:.4f}" for v in r) for r in arr) + "]",
                f"{100 * dm:+.1e} %",
                o.q_flutter,
                None if o.q_flutter is None else o.q_flutter * ref_la,
                o.mechanism,
                err(o.q_error),
                o.level,
                "—" if key == "nominal" else pct(o.q_flutter, nom.q_flutter),
                "—" if change_err is None else f"±{100 * change_err:.2g}",
                "—" if paper is None else f"{paper:+.0f} %",
                "—"
                if paper is None or o.q_flutter is None
                else f"{100 * (o.q_flutter / nom.q_flutter - 1) - paper:+.1f}",
            ]
        )
        rows[-1].insert(5, o.q_error)
        rows[-1].insert(6, o.level)
    write_csv(
        out_dir / "or1_ar6_distribution.csv",
        [
            "variant",
            "layer5_bernstein",
            "wing_mass",
            "rel_mass_diff",
            "q_flutter",
            "q_flutter_est_rel_error",
            "flutter_level",
            "lambda_a_nominal_tref",
            "mechanism",
            "flutter_hz",
            "f1_hz",
            "f2_hz",
            "f3_hz",
            "paper_change_pct",
            "problem_file",
        ],
        rows,
    )
    text = (
        f"OR1-AR6 (`{base.relative_to(ROOT)}`), layer 5 at -10 deg; layer-5 mass "
        f"(one wing) {layer_mass:.6g} lbf s^2/in, wing mass {nom.wing_mass:.6g} lbf s^2/in. "
        f"λa uses the nominal t_ref for every row.\n\n"
    )
    text += markdown(
        [
            "variant",
            "layer-5 control [root LE, TE; tip LE, TE] in",
            "wing mass vs nominal",
            "q_F [psi]",
            "λa",
            "mechanism",
            "q_F est. error",
            "level",
            "q_F change",
            "change est. error [points]",
            "paper",
            "ours - paper [points]",
        ],
        table,
    )

    # AN1 free vibration (paper: LE vs TE +8, +6, +3 %; root vs tip +34, +14, +12 %)
    an1 = PROBLEMS / "an1.toml"
    a_nom, a_scaled, _ = mass_matched(an1, 5)
    freqs, ferr = {}, {}
    freqs["nominal"], ferr["nominal"] = modes_hz(an1, {})
    for key, arr in a_scaled.items():
        over = {"layers[5].thickness": {"bernstein": arr.tolist()}}
        freqs[key], ferr[key] = modes_hz(an1, over)
    an1_rows, an1_table = [], []
    for tag in ("full", "half"):
        for fav, unf, paper, psep in (
            ("LE", "TE", (8.0, 6.0, 3.0), 5.0),
            ("root", "tip", (34.0, 14.0, 12.0), 2.5),
        ):
            f_a, f_b = freqs[f"{fav} {tag}"], freqs[f"{unf} {tag}"]
            change = [100 * (a / b - 1) for a, b in zip(f_a, f_b, strict=True)]
            sep = 100 * ((f_a[1] - f_a[0]) / (f_b[1] - f_b[0]) - 1)
            e_a, e_b = ferr[f"{fav} {tag}"], ferr[f"{unf} {tag}"]
            change_err = [100 * (x + y) for x, y in zip(e_a, e_b, strict=True)]
            an1_rows.append([f"{fav} vs {unf} {tag}", *f_a, *f_b, *change, sep, *change_err])
            an1_table.append(
                [
                    f"{unf} → {fav} ({tag})",
                    ", ".join(f"{c:+.1f}" for c in change),
                    ", ".join(f"±{c:.2g}" for c in change_err),
                    f"{sep:+.1f}",
                    ", ".join(f"{p:+.0f}" for p in paper),
                    f"{psep:+.1f}",
                    ", ".join(f"{c - p:+.1f}" for c, p in zip(change, paper, strict=True)),
                ]
            )
    write_csv(
        out_dir / "an1_distribution_modes.csv",
        ["comparison", "fa1", "fa2", "fa3", "fb1", "fb2", "fb3", "d1_pct", "d2_pct", "d3_pct"]
        + ["separation_pct", "d1_est_error_points", "d2_est_error_points", "d3_est_error_points"],
        an1_rows,
    )
    text += (
        "\nAN1 (shipped, Λ = 0), layer 5 redistributed at its nominal mass; "
        f"nominal first three elastic frequencies {', '.join(f'{v:.4g}' for v in freqs['nominal'])}"
        " Hz (estimated errors "
        + ", ".join(err(v) for v in ferr["nominal"])
        + "). Changes of the first three elastic frequencies and of the separation f2 - f1"
        " (the estimated error of a change is at most the sum of the two frequencies'"
        " estimates):\n\n"
    )
    text += markdown(
        [
            "change",
            "ours f1, f2, f3 [%]",
            "est. error [points]",
            "ours f2 - f1 [%]",
            "paper [%]",
            "paper separation [%]",
            "ours - paper f1, f2, f3 [points]",
        ],
        an1_table,
    )

    # figure: flutter changes against the paper
    keys = ["LE", "TE", "root", "tip"]
    x = np.arange(len(keys))
    fig, ax = plt.subplots(figsize=(8.0, 4.6), layout="constrained")
    for k, (tag, color) in enumerate((("full", "C0"), ("half", "C2"))):
        vals = [
            100 * (designs[f"{key} {tag}"].q_flutter / nom.q_flutter - 1)
            if designs[f"{key} {tag}"].q_flutter
            else np.nan
            for key in keys
        ]
        ax.bar(x - 0.27 + 0.27 * k, vals, 0.27, color=color, label=f"ours, {tag} linear")
    ax.bar(x + 0.27, [PAPER_FLUTTER[k] for k in keys], 0.27, color="0.6", label="paper")
    ax.set_xticks(x, [f"{k}-favoured" for k in keys])
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("change of flutter q vs nominal [%]")
    ax.set_title(
        f"OR1-AR6 (Λ = -20°, layer 5 at -10°): tailoring layer redistributed at equal mass\n"
        f"nominal: {nom.mechanism} at q = {nom.q_flutter:.4g} psi",
        fontsize=10,
    )
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(out_dir / "or1_ar6_distribution.png", dpi=100)
    plt.close(fig)
    return text


def modes_hz(path: Path, overrides: dict[str, Any]) -> tuple[list[float], list[float]]:
    """First three elastic natural frequencies [Hz] and their estimated relative errors.

    ``refined_modes`` at the file default (``terms = "auto"``).
    """
    problem = load_problem(path, overrides)
    rm = refined_modes(problem.aircraft)
    modes = rm.result
    hz = [float(v) for v in modes.frequencies_hz[modes.rigid : modes.rigid + 3]]
    return hz, [float(v) for v in rm.estimate.error[:3]]


def variant_toml(key: str, control: np.ndarray) -> str:
    """Problem-file text of one mass-matched OR1-AR6 variant (used to write VARIANT_FILES)."""
    base = (PAPER / "or1_ar6_forward.toml").read_text(encoding="utf-8")
    old = "thickness = { root_le = 0.06, root_te = 0.06, tip_le = 0.036 }"
    rows = ", ".join("[" + ", ".join(f"{v:.8g}" for v in r) + "]" for r in control)
    new = f"thickness = {{ bernstein = [{rows}] }}  # {key} linear, nominal layer mass"
    tag = key.split()[0]
    head = (
        f"# OR1-AR6, tailoring layer 5 linear and {tag}-favoured ('{key}',\n"
        "# docs/paper_comparison.md) at the nominal layer mass; benchmarks/paper_studies.py\n"
        "# checks the mass and the values (python benchmarks/paper_studies.py --write-variants).\n"
    )
    body = (
        base.split("\n", 4)[4]
        .replace(old, new)
        .replace('name = "OR1-AR6"', f'name = "OR1-AR6-{tag.upper()}"')
    )
    return head + body


# --------------------------------------------------------------------------------------
# Weisshaar's frequency ratio
# --------------------------------------------------------------------------------------


def study_frequency_ratio(out_dir: Path) -> str:
    """Flutter / first elastic natural frequency for body-freedom and bending-torsion cases.

    A statically unstable aircraft (first onset: the static divergence at q = 0, no
    frequency) is represented by its first oscillatory onset.
    """
    cases = [
        ("OR1-FSW30", PAPER / "or1_forward.toml", {}),
        ("OR1-AR6", PAPER / "or1_ar6_forward.toml", {}),
        ("IS1", PROBLEMS / "is1.toml", {}),
        ("AN1", PROBLEMS / "an1.toml", {}),
        ("OR1", PROBLEMS / "or1.toml", {}),
        ("AN1-FSW30", PAPER / "an1_forward.toml", {}),
        ("OR1-FSW30 clamped", PAPER / "or1_forward_clamped.toml", {}),
    ]
    outs = [analyse(name, path, ov) for name, path, ov in cases]
    rows, used = [], []
    for o in outs:
        kind, ratio = "first onset", o.frequency_ratio
        onset: tuple[Any, str, Any] | None = (o.lambda_a, o.mechanism, o.frequency_hz)
        if o.statically_unstable:
            onset = o.first_above_zero(oscillatory=True)
            kind, ratio = "first oscillatory onset (statically unstable)", o.ratio(onset)
        onset = onset or (None, "none", None)
        rows.append(
            [
                o.label,
                first_mechanism(o),
                kind,
                onset[1],
                onset[0],
                onset[2],
                o.f_hz[0],
                ratio,
                o.q_error,
                o.f_error[0],
                o.level,
            ]
        )
        used.append(onset[1])
    write_csv(
        out_dir / "frequency_ratio.csv",
        [
            "wing",
            "first_onset_mechanism",
            "onset_used",
            "mechanism",
            "lambda_a",
            "flutter_hz",
            "first_elastic_hz",
            "ratio",
            "q_est_rel_error",
            "f1_est_rel_error",
            "flutter_level",
        ],
        rows,
    )
    paper = {"body-freedom": (0.42, 0.26), "bending-torsion": (2.64, 3.40)}
    table = []
    for r in rows:
        ours, ref = r[7], paper.get(r[3])
        shown = [*r[:8], f"{err(r[8])} / {err(r[9])}", r[10]]
        if ref is None or ours is None:
            table.append([*shown, "—", "—", "—"])
        else:
            table.append([*shown, f"{ref[0]} ({ref[1]})", pct(ours, ref[0]), pct(ours, ref[1])])
    fig, ax = plt.subplots(figsize=(8.5, 4.4), layout="constrained")
    colors = ["C0" if m == "body-freedom" else "C3" for m in used]
    ax.bar(range(len(outs)), [r[7] or 0.0 for r in rows], color=colors)
    for y, ls, lab in (
        (0.42, "-", "paper BF 0.42"),
        (0.26, ":", "Weisshaar BF 0.26"),
        (2.64, "-", "paper BT 2.64"),
        (3.40, ":", "Weisshaar BT 3.40"),
    ):
        ax.axhline(y, color="k", ls=ls, lw=0.9)
        ax.text(len(outs) - 0.5, y, lab, fontsize=7, va="bottom", ha="right")
    tag = "\n(first oscillatory;\nstatically unstable)"
    ticks = [
        f"{o.label}\n{m}" + (tag if o.statically_unstable else "")
        for o, m in zip(outs, used, strict=True)
    ]
    ax.set_xticks(range(len(outs)), ticks, fontsize=7)
    ax.set_ylabel("flutter / first elastic frequency")
    ax.set_title("Flutter-to-fundamental frequency ratio (blue: body-freedom, red: other)")
    ax.grid(True, axis="y", alpha=0.3)
    fig.savefig(out_dir / "frequency_ratio.png", dpi=100)
    plt.close(fig)
    return markdown(
        [
            "wing",
            "first onset",
            "onset used",
            "mechanism",
            "λa",
            "f_flutter [Hz]",
            "f1 [Hz]",
            "ratio",
            "est. error λa / f1",
            "level",
            "paper (Weisshaar)",
            "vs paper",
            "vs Weisshaar",
        ],
        table,
    )


# --------------------------------------------------------------------------------------
# PL2 against Rossettos & Tong
# --------------------------------------------------------------------------------------


def study_pl2(out_dir: Path) -> str:
    """PL2 (clamped square plate, GE standing in for "R") with fibres at 0 and +-24 deg."""
    rows_sweep = run_mdo_sweep(
        PROBLEMS / "pl2.toml", "layers[1].angle_deg", "-90.0:90.0:73", out_dir
    )
    cases = [
        ("PL2 0 deg", PROBLEMS / "pl2.toml", {}),
        ("PL2 +24 deg", PAPER / "pl2_24deg.toml", {}),
        ("PL2 -24 deg", PAPER / "pl2_24deg.toml", {"layers[1].angle_deg": -24.0}),
    ]
    outs = [analyse(name, path, ov) for name, path, ov in cases]
    rows, table = [], []
    for o in outs:
        div = o.first("divergence")
        flu = o.first("flutter")
        rows.append(
            [
                o.label,
                o.mechanism,
                o.lambda_a,
                o.frequency_hz,
                None if div is None else div[0],
                None if flu is None else flu[0],
                None if flu is None else flu[2],
                None if flu is None else 2.0 * flu[0],
                o.divergence_lambda_a,
                o.q_error,
                o.level,
            ]
        )
        table.append(rows[-1])
    header = [
        "case",
        "first mechanism",
        "first λa",
        "first f [Hz]",
        "divergence λa",
        "first flutter λa",
        "flutter f [Hz]",
        "flutter λa, one-sided flow (x2)",
        "det(Kc + q KA) = 0 λa",
        "first λa est. error",
        "level",
    ]
    write_csv(out_dir / "pl2.csv", header, rows)
    table = [[*r[:-2], err(r[-2]), r[-1]] for r in rows]
    ang = _column(rows_sweep, "layers[")
    la = _column(rows_sweep, "lambda_a")
    mech = [r["mechanism"] or "none" for r in rows_sweep]
    fig, ax = plt.subplots(figsize=(7.5, 4.6), layout="constrained")
    ax.plot(ang, la, "-", color="0.6")
    for m, mk in MARKERS.items():
        sel = np.array([v == m for v in mech])
        if sel.any() and m != "none":
            ax.plot(ang[sel], la[sel], mk, label=m)
    for o in outs[1:]:
        ax.axvline(24.0 if "+" in o.label else -24.0, color="k", ls=":", lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("fibre angle from the midchord line [deg, + aft]")
    ax.set_ylabel("first-onset λa (Eq. 44), two-sided flow")
    ax.set_title("PL2 (clamped square GE plate, M = 2): first instability against fibre angle")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.savefig(out_dir / "pl2_vs_fibre_angle.png", dpi=100)
    plt.close(fig)
    return markdown(header, table)


# --------------------------------------------------------------------------------------
# pitch-inertia reading
# --------------------------------------------------------------------------------------


def study_pitch_inertia(out_dir: Path) -> str:
    """Forward-swept wings with Table 2's pitch inertia read as lb in^2 and as lbf in s^2."""
    wings = [
        ("OR1-FSW30", PAPER / "or1_forward.toml", {"flight.lambda_a_max": 200.0}),
        ("OR1-AR6", PAPER / "or1_ar6_forward.toml", {"flight.q_max": 150.0}),
        ("IS1", PROBLEMS / "is1.toml", {}),
        ("AN1-FSW30", PAPER / "an1_forward.toml", {"flight.lambda_a_max": 200.0}),
        (
            "AN1-FSW30, c.g. 0.46 % r",
            PAPER / "an1_forward.toml",
            {"flight.lambda_a_max": 200.0, "fuselage.cg_root_chord_fraction": 0.0046},
        ),
    ]
    outs: dict[tuple[str, str], Outcome] = {}
    rows = []
    for name, path, ov in wings:
        for basis in ("weight", "mass"):
            o = analyse(f"{name} ({basis})", path, {**ov, "fuselage.pitch_inertia_basis": basis})
            outs[name, basis] = o
            bf = [la for la, m, _ in o.onsets if m == "body-freedom"]
            rows.append(
                [
                    name,
                    basis,
                    o.pitch_gyration,
                    o.static_margin,
                    o.statically_unstable,
                    first_mechanism(o),
                    o.lambda_a,
                    o.frequency_ratio,
                    o.rigid_share,
                    None if not bf else bf[0],
                    onsets_text(o),
                    o.q_error,
                    o.level,
                ]
            )
    header = [
        "wing",
        "pitch_inertia_basis",
        "k_pitch [in]",
        "static margin / r",
        "statically unstable (onset at q = 0)",
        "first mechanism",
        "first λa",
        "f_F / f1",
        "rigid share",
        "first BF λa",
        "onsets (λa)",
        "est. error (first onset q > 0)",
        "level",
    ]
    write_csv(out_dir / "pitch_inertia.csv", header, rows)
    shown = [[*r[:-2], err(r[-2]), r[-1]] for r in rows]
    for name in ("OR1-FSW30", "IS1", "AN1-FSW30"):
        plot_vg_grid(
            [outs[name, "weight"], outs[name, "mass"]],
            f"{name}: pitch inertia read as weight (lb in^2) and as mass (lbf in s^2)",
            out_dir / f"vg_{name.lower()}.png",
        )
    # static margin of the rigid aircraft against midchord sweep (independent of inertia)
    sweeps = [0.0, -5.0, -10.0, -20.0, -30.0, -40.0]
    margins = []
    for name, path in (
        ("AN1", PROBLEMS / "an1.toml"),
        ("OR1", PROBLEMS / "or1.toml"),
        ("IS1", PROBLEMS / "is1.toml"),
    ):
        row: list[Any] = [name]
        for sweep in sweeps:
            problem = load_problem(path, {"planform.midchord_sweep_deg": sweep})
            model = build_structural_model(problem.aircraft, problem.flight)
            row.append(static_margin(model, model.evaluate()))
        margins.append(row)
    m_header = ["wing"] + [f"Λ = {s:g} deg" for s in sweeps]
    write_csv(out_dir / "static_margin_vs_sweep.csv", m_header, margins)
    # what the flutter search reports when the pitch root is unstable from q = 0+ (an onset
    # at q = 0) and restabilises later
    an1 = analyse("AN1-FSW10", PROBLEMS / "an1.toml", {"planform.midchord_sweep_deg": -10.0})
    listed = "; ".join(
        f"{c.kind} of {c.label} at λa = {c.q * an1.lambda_a_per_q:.4g} "
        f"({abs(c.lam.imag) / (2 * math.pi):.4g} Hz)"
        for c in an1.result.crossings
    )
    return (
        markdown(header, shown)
        + "\nStatic margin (x_np - x_cm) / r of the rigid aircraft against midchord sweep:\n\n"
        + markdown(m_header, margins)
        + f"\nAN1 at Λ = -10 deg (λa ≤ {an1.q_max * an1.lambda_a_per_q:.4g}, static margin "
        f"{fmt(an1.static_margin)} r; {an1.level}, est. error of the first onset with q > 0 "
        f"{err(an1.q_error)}): statically unstable: {fmt(an1.statically_unstable)}; "
        f"crossings reported by mdo: {listed}.\n"
    )


# --------------------------------------------------------------------------------------
# free against clamped
# --------------------------------------------------------------------------------------


def study_free_vs_clamped(out_dir: Path) -> str:
    """Free-flying and clamped forward-swept wings; static divergence of the clamped ones."""
    big = {"flight.lambda_a_max": 200.0}
    cases = [
        ("IS1", PROBLEMS / "is1.toml", PAPER / "is1_clamped.toml", {}),
        ("OR1-FSW30", PAPER / "or1_forward.toml", PAPER / "or1_forward_clamped.toml", big),
        (
            "OR1-FSW40",
            PAPER / "or1_forward.toml",
            PAPER / "or1_forward_clamped.toml",
            {**big, "planform.midchord_sweep_deg": -40.0},
        ),
        ("OR1-AR6", PAPER / "or1_ar6_forward.toml", None, {"flight.q_max": 150.0}),
        (
            "OR1-AR6, layer 5 at 0",
            PAPER / "or1_ar6_forward.toml",
            None,
            {"flight.q_max": 150.0, "layers[5].angle_deg": 0.0},
        ),
        ("AN1-FSW30", PAPER / "an1_forward.toml", None, big),
    ]
    rows, pairs = [], {}
    for name, free_path, clamped_path, ov in cases:
        free = analyse(f"{name} free", free_path, ov)
        if clamped_path is None:
            clamped = analyse(f"{name} clamped", free_path, {**ov, "fuselage.boundary": "clamped"})
        else:
            clamped = analyse(f"{name} clamped", clamped_path, ov)
        pairs[name] = (free, clamped)
        rows.append(
            [
                name,
                first_mechanism(free),
                free.lambda_a,
                onsets_text(free),
                first_mechanism(clamped),
                clamped.lambda_a,
                onsets_text(clamped),
                clamped.divergence_lambda_a,
                free.q_error,
                clamped.q_error,
                f"{free.level} / {clamped.level}",
            ]
        )
    header = [
        "wing",
        "free: first mechanism",
        "free: λa",
        "free: onsets",
        "clamped: first mechanism",
        "clamped: λa",
        "clamped: onsets",
        "clamped: det(Kc + q KA) = 0 λa",
        "free: est. error",
        "clamped: est. error",
        "levels free / clamped",
    ]
    write_csv(out_dir / "free_vs_clamped.csv", header, rows)
    for name in ("IS1", "OR1-FSW30"):
        plot_vg_grid(
            list(pairs[name]),
            f"{name}: free-flying against clamped root",
            out_dir / f"vg_{name.lower()}.png",
        )
    shown = [[*r[:-3], err(r[-3]), err(r[-2]), r[-1]] for r in rows]
    return markdown(header, shown)


# --------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------

STUDIES: dict[str, tuple[str, Callable[[Path], str]]] = {
    "fig4_convergence": ("Fig. 4: flutter convergence with n", study_fig4),
    "fig5_plate_convergence": ("Fig. 5: cantilever-plate convergence", study_fig5),
    "fig6_fig7_ply_angle": ("Figs. 6 and 7: tailoring-ply angle", study_ply_angle),
    "ply_distribution": ("Ply distribution at equal layer mass", study_ply_distribution),
    "frequency_ratio": ("Flutter-to-fundamental frequency ratio", study_frequency_ratio),
    "pl2_rossettos_tong": ("PL2 with 24 deg fibres (Rossettos & Tong)", study_pl2),
    "pitch_inertia": ("Pitch-inertia reading", study_pitch_inertia),
    "free_vs_clamped": ("Free against clamped", study_free_vs_clamped),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the selected studies; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=list(STUDIES), help="studies to run")
    parser.add_argument("--out", default=str(ROOT / "results" / "paper"), help="output folder")
    parser.add_argument(
        "--write-variants",
        action="store_true",
        help="(re)write the mass-matched OR1-AR6 variant problem files and exit",
    )
    args = parser.parse_args(argv)
    threadpool_limits(1)
    if args.write_variants:
        _, scaled, _ = mass_matched(PAPER / "or1_ar6_forward.toml", 5)
        for key, path in VARIANT_FILES.items():
            path.write_text(variant_toml(key, scaled[key]), encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
        return 0
    out_root = Path(args.out)
    selected = args.only or list(STUDIES)
    sections, total = [], time.perf_counter()
    for key in selected:
        title, func = STUDIES[key]
        start = time.perf_counter()
        out_dir = out_root / key
        out_dir.mkdir(parents=True, exist_ok=True)
        text = func(out_dir)
        (out_dir / "table.md").write_text(f"## {title}\n\n{text}", encoding="utf-8")
        sections.append(f"## {title}\n\n{text}")
        print(f"{key}: {time.perf_counter() - start:.1f} s -> {out_dir}")
    if args.only is None:
        (out_root / "tables.md").write_text(
            "# Paper-comparison tables (benchmarks/paper_studies.py)\n\n" + "\n".join(sections),
            encoding="utf-8",
        )
    print(f"total {time.perf_counter() - total:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
