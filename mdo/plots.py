"""Figures: mode shapes, convergence, flutter, thickness maps, history, sweeps, trade-offs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import cm
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator

from mdo.aeroelastic.atmosphere import ALTITUDE_UNITS, speed_unit
from mdo.aeroelastic.envelope import (
    EVERYWHERE,
    MATCHED,
    NO_FLUTTER,
    MachPoint,
    constant_q_mach,
    eas_q,
)
from mdo.aeroelastic.flutter import FlutterResult
from mdo.files import write_atomic
from mdo.optimization.design import DesignSpace
from mdo.problem import Envelope
from mdo.structure.aircraft import Aircraft, lambda_a_per_q
from mdo.structure.basis import trial_space
from mdo.structure.model import StructuralModel
from mdo.structure.modes import Modes
from mdo.structure.zones import PlyRules
from mdo.units import UnitSystem


def mode_shape_grid(
    model: StructuralModel, shape: np.ndarray, x_ref: float, points: int = 41
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total transverse displacement w_p = w_R + (x - x_R) psi_R + w of one mode on a grid.

    Returns x, y and w_p, each (points, points). w_p is scaled so that its
    largest entry is 1 (a complex shape is also rotated to make it real there).
    """
    pf = model.aircraft.planform
    u = np.linspace(0.0, 1.0, points)
    xi, eta = (a.ravel() for a in np.meshgrid(u, u))
    x, y = pf.to_physical(xi, eta)
    ritz = model.aircraft.ritz
    phi = trial_space(pf, ritz.basis, ritz.size, xi, eta, ritz.edge_layers).w.phi
    if model.free:
        w = shape[0] + (x - x_ref) * shape[1] + phi @ shape[2:]
    else:
        w = phi @ shape
    w = w / w[np.argmax(np.abs(w))]
    return x.reshape(points, points), y.reshape(points, points), w.reshape(points, points)


def plot_modes(
    model: StructuralModel, modes: Modes, x_ref: float, path: Path, count: int = 6
) -> Path:
    """Contour plots of the first ``count`` elastic mode shapes; returns the file written."""
    pf = model.aircraft.planform
    units = model.aircraft.units
    idx = list(range(modes.rigid, min(modes.rigid + count, len(modes.omega))))
    cols = 3
    rows = (len(idx) + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 4.0 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    ox, oy = pf.outline()
    for ax, i in zip(axes.ravel(), idx, strict=False):
        x, y, w = mode_shape_grid(model, modes.shapes[:, i], x_ref)
        w = w.real
        cs = ax.contourf(y, x, w, levels=np.linspace(-1, 1, 21), cmap="RdBu_r")
        ax.contour(y, x, w, levels=[0.0], colors="k", linewidths=1.2)
        ax.plot(oy, ox, "k-", lw=1)
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_title(
            f"mode {i - modes.rigid + 1}: {modes.frequencies_hz[i]:.3f} Hz, "
            f"$\\Omega$ = {modes.Omega[i]:.3f}",
            fontsize=10,
        )
        ax.set_xlabel(f"y, span [{units.length}]")
        ax.set_ylabel(f"x, aft [{units.length}]")
    for ax in axes.ravel()[len(idx) :]:
        ax.set_visible(False)
    fig.colorbar(cs, ax=axes.ravel().tolist(), shrink=0.8, label="w / max|w| (black: node line)")
    fig.suptitle(
        f"{model.aircraft.name}: elastic mode shapes ({model.aircraft.fuselage.boundary} root, "
        f"{model.aircraft.ritz.label}); "
        "flow from top to bottom"
    )
    _save(fig, path, dpi=110)
    return path


def plot_convergence(
    name: str, terms: Sequence[int], Omega: dict[str, np.ndarray], path: Path
) -> Path:
    """Fig. 3 / Fig. 5 style: Omega of the first elastic modes against n, one line per basis.

    Parameters
    ----------
    Omega : dict
        Basis name -> array (len(terms), modes) of nondimensional frequencies;
        NaN where the basis failed (singular mass matrix).
    """
    fig = Figure(figsize=(7.5, 5.5))
    ax = fig.subplots()
    styles = {"qcf": "-o", "legendre": "--s"}
    for basis, values in Omega.items():
        for j in range(values.shape[1]):
            ax.plot(
                terms,
                values[:, j],
                styles.get(basis, "-"),
                ms=4,
                color=f"C{j}",
                label=f"mode {j + 1} ({basis})",
            )
    ax.set_xlabel("number of terms n (per displacement field)")
    ax.set_ylabel(r"frequency parameter $\Omega$ (Eq. 43)")
    ax.set_title(f"{name}: convergence of the first elastic frequencies")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    _save(fig, path, dpi=110)
    return path


def _plotted_branches(res: FlutterResult, count: int) -> list[int]:
    """The ``count`` lowest upper-half branches (sign taken just above q = 0), plus
    every branch with a crossing (e.g. a real root that diverges)."""
    lam = res.sweep.lam[min(1, len(res.sweep.q) - 1)]
    upper = sorted(
        (b for b in range(lam.size) if lam[b].imag >= 0.0), key=lambda b: abs(res.sweep.lam[0, b])
    )[:count]
    return upper + sorted({c.branch for c in res.crossings} - set(upper))


def plot_flutter(
    model: StructuralModel,
    res: FlutterResult,
    x_ref: float,
    folder: Path,
    title: str,
    count: int = 8,
) -> list[Path]:
    """V-g and V-f, root locus and flutter mode shape; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    units = model.aircraft.units
    sw = res.sweep
    lam_a = sw.q * res.lambda_a_per_q
    branches = _plotted_branches(res, count)
    files = []
    fig = Figure(figsize=(8.5, 8.0), layout="constrained")
    ax_g, ax_f = fig.subplots(2, 1, sharex=True)
    for n, b in enumerate(branches):
        lam = sw.lam[:, b]
        mag = np.where(np.abs(lam) > 0, np.abs(lam), np.nan)
        ax_g.plot(
            lam_a, lam.real / mag, "-", color=f"C{n % 10}", label=sw.labels[b].removesuffix(" (-)")
        )
        ax_f.plot(lam_a, np.abs(lam.imag) / (2 * np.pi), "-", color=f"C{n % 10}")
    ax_g.axhline(0.0, color="k", lw=0.8)
    for c in res.crossings:
        mark = "o" if c.kind == "onset" else "s"
        la = c.q * res.lambda_a_per_q
        ax_g.plot(la, 0.0, mark, mfc="none", mec="k", ms=8)
        ax_f.plot(la, abs(c.lam.imag) / (2 * np.pi), mark, mfc="none", mec="k", ms=8)
    if res.q_flutter is not None:
        for ax in (ax_g, ax_f):
            ax.axvline(res.lambda_a, color="r", ls="--", lw=1)
        ax_g.set_title(
            f"{title}: {res.mechanism} flutter at q = {res.q_flutter:.5g} "
            rf"{units.pressure} ($\lambda_a$ = {res.lambda_a:.4g}), "
            f"{res.frequency_hz:.3f} Hz",
            fontsize=10,
        )
    else:
        ax_g.set_title(
            f"{title}: no flutter up to q = {sw.q[-1]:.5g} {units.pressure}", fontsize=10
        )
    ax_g.set_ylabel(r"Re($\lambda$) / |$\lambda$|  (> 0 unstable)")
    ax_f.set_ylabel("frequency Im($\\lambda$)/2$\\pi$ [Hz]")
    ax_f.set_xlabel(r"$\lambda_a$ = 2 q A$^2$ / (E$_{ref}$ t$_{ref}^4$)   (Eq. 44)")
    ax_g.legend(fontsize=7, ncol=2, loc="lower left")
    for ax in (ax_g, ax_f):
        ax.grid(True, alpha=0.3)
    secax = ax_g.secondary_xaxis(
        "top", functions=(lambda v: v / res.lambda_a_per_q, lambda v: v * res.lambda_a_per_q)
    )
    secax.set_xlabel(f"q [{units.pressure}]")
    files.append(folder / "vg_vf.png")
    _save(fig, files[-1], dpi=110)

    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    ax = fig.subplots()
    for n, b in enumerate(branches):
        lam = sw.lam[:, b]
        ax.plot(lam.real, np.abs(lam.imag), "-", color=f"C{n % 10}", lw=1, label=sw.labels[b])
        ax.plot(lam.real[0], abs(lam.imag[0]), "o", color=f"C{n % 10}", ms=4)
    ax.axvline(0.0, color="k", lw=0.8)
    if res.q_flutter is not None:
        ax.plot(0.0, 2 * np.pi * res.frequency_hz, "r*", ms=12, label="flutter")
    ax.set_xlabel(r"Re($\lambda$) [1/s]")
    ax.set_ylabel(r"|Im($\lambda$)| [rad/s]")
    ax.set_title(
        f"{title}: root locus, q from 0 (dots) to {sw.q[-1]:.4g} {units.pressure}", fontsize=10
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    files.append(folder / "root_locus.png")
    _save(fig, files[-1], dpi=110)

    if res.mode is not None:
        pf = model.aircraft.planform
        x, y, w = mode_shape_grid(model, res.mode, x_ref)
        ox, oy = pf.outline()
        fig = Figure(figsize=(10.5, 4.6), layout="constrained")
        axes = fig.subplots(1, 2)
        for ax, part, name in (
            (axes[0], w.real, "in phase"),
            (axes[1], w.imag, "90 deg out of phase"),
        ):
            cs = ax.contourf(y, x, part, levels=np.linspace(-1, 1, 21), cmap="RdBu_r")
            ax.contour(y, x, part, levels=[0.0], colors="k", linewidths=1.0)
            ax.plot(oy, ox, "k-", lw=1)
            ax.set_aspect("equal")
            ax.invert_yaxis()
            ax.set_title(f"w, {name}", fontsize=10)
            ax.set_xlabel(f"y, span [{units.length}]")
            ax.set_ylabel(f"x, aft [{units.length}]")
        fig.colorbar(cs, ax=axes.tolist(), shrink=0.8)
        fig.suptitle(
            f"{title}: flutter mode ({res.mechanism}, {res.frequency_hz:.3f} Hz, "
            f"rigid-body share {res.rigid_participation:.2f})",
            fontsize=10,
        )
        files.append(folder / "flutter_mode.png")
        _save(fig, files[-1], dpi=110)
    return files


def plot_sweep(name: str, key: str, rows: list[dict], path: Path) -> Path:
    """First elastic Omega and flutter lambda_a against the swept input."""
    v = np.array([r["value"] for r in rows], dtype=float)
    om = np.array([r.get("Omega1", np.nan) for r in rows], dtype=float)
    la = np.array(
        [np.nan if r.get("lambda_a") is None else r["lambda_a"] for r in rows], dtype=float
    )
    fig = Figure(figsize=(7.5, 7.0), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    a1.plot(v, om, "-o", ms=4)
    a1.set_ylabel(r"first elastic $\Omega$ (Eq. 43)")
    a1.set_title(f"{name}: sweep of {key}")
    markers = {"body-freedom": "o", "bending-torsion": "s", "divergence": "^"}
    a2.plot(v, la, "-", color="0.6")
    for mech, mk in markers.items():
        sel = np.array([r.get("mechanism") == mech for r in rows])
        if sel.any():
            a2.plot(v[sel], la[sel], mk, label=mech)
    a2.set_ylabel(r"flutter $\lambda_a$ (Eq. 44)")
    a2.set_xlabel(key)
    if any(r.get("mechanism") for r in rows):
        a2.legend(fontsize=8)
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    _save(fig, path, dpi=110)
    return path


def plot_thickness_maps(
    model: StructuralModel,
    p_before: np.ndarray,
    p_after: np.ndarray,
    layers: list[int],
    path: Path,
    title: str,
    points: int = 41,
) -> Path:
    """Thickness of each designed layer over the planform, before and after."""
    pf = model.aircraft.planform
    u = np.linspace(0.0, 1.0, points)
    xi, eta = (a.ravel() for a in np.meshgrid(u, u))
    x, y = pf.to_physical(xi, eta)
    ox, oy = pf.outline()
    fig = Figure(figsize=(10.0, 4.2 * len(layers)), layout="constrained")
    axes = fig.subplots(len(layers), 2, squeeze=False)
    for row, j in zip(axes, layers, strict=True):
        layer = model.aircraft.layers[j - 1]
        sl = model.layout.thickness[j - 1]
        E = layer.field.basis(xi, eta)
        t_b, t_a = E @ p_before[sl], E @ p_after[sl]
        levels = np.linspace(min(t_b.min(), t_a.min()), max(t_b.max(), t_a.max()) + 1e-12, 21)
        for ax, t, when in ((row[0], t_b, "before"), (row[1], t_a, "after")):
            cs = ax.contourf(
                y.reshape(points, points),
                x.reshape(points, points),
                t.reshape(points, points),
                levels=levels,
                cmap="viridis",
            )
            ax.plot(oy, ox, "k-", lw=1)
            ax.set_aspect("equal")
            ax.invert_yaxis()
            ax.set_title(f"layer {j} thickness {when} [{model.aircraft.units.length}]", fontsize=10)
            ax.set_xlabel("y, span")
            ax.set_ylabel("x, aft")
        fig.colorbar(cs, ax=row.tolist(), shrink=0.8)
    fig.suptitle(f"{title}: tailored layers (one side of the midplane)")
    _save(fig, path, dpi=100)
    return path


def plot_history(history: dict[str, list[float]], path: Path, title: str) -> Path:
    """Ipopt's objective and primal/dual infeasibility per iteration."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    it = np.arange(len(history.get("obj", [])))
    a1.plot(it, history.get("obj", []), "-o", ms=3)
    a1.set_ylabel("objective (scaled)")
    a1.set_title(f"{title}: Ipopt iterations")
    for key, label in (("inf_pr", "constraint violation"), ("inf_du", "dual infeasibility")):
        vals = np.maximum(np.asarray(history.get(key, []), dtype=float), 1e-16)
        if len(vals):
            a2.semilogy(it, vals, "-", label=label)
    a2.set_xlabel("iteration")
    a2.legend(fontsize=8)
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    _save(fig, path, dpi=100)
    return path


# ---------------------------------------------------------------- trade-off studies

_MARKERS = {"body-freedom": "o", "bending-torsion": "s", "divergence": "D", "none": "^"}
_COLOURS = {
    "body-freedom": "tab:blue",
    "bending-torsion": "tab:orange",
    "divergence": "tab:green",
    "none": "tab:purple",
}


def plot_tradeoff(
    model: StructuralModel,
    objective: str,
    chains: int,
    points: Sequence[dict[str, Any]],
    designs: Sequence[dict[str, Any]],
    base: dict[str, Any] | None,
    path: Path,
) -> Path:
    """Pareto plot: laminate weight against verified flutter q.

    Converged points are filled, coloured and shaped by mechanism (a dotted
    line marks a mechanism switch); a converged point with no flutter found
    (flutter-free up to ``design.q_cap``) is an upward triangle at its bound
    beta, a lower bound of its flutter q; failed points are grey crosses at
    their final design; the baseline design is a black star; the designs of
    ``selected_designs`` are lettered as in the thickness maps.
    """
    u = model.aircraft.units
    per_q = lambda_a_per_q(model.aircraft)
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    every = sorted(
        (p for p in points if p["status"] == "converged" and _verified_q(p) is not None),
        key=lambda p: p["weight"],
    )
    capped = [p for p in every if p.get("q_flutter") is None]
    conv = [p for p in every if p.get("q_flutter") is not None]
    if conv:
        ax.plot([p["weight"] for p in conv], [p["q_flutter"] for p in conv], "-", c="0.6", lw=1)
    if capped:
        ax.plot(
            [p["weight"] for p in capped],
            [p["beta"] for p in capped],
            "^",
            c="tab:green",
            ms=8,
            label=f"converged at q_cap ({len(capped)}): flutter-free up to it (a lower bound)",
        )
        ax.axhline(capped[0]["beta"], ls="--", c="tab:green", lw=0.8)
    for mech in dict.fromkeys(p["mechanism"] for p in conv):
        sel = [p for p in conv if p["mechanism"] == mech]
        ax.plot(
            [p["weight"] for p in sel],
            [p["q_flutter"] for p in sel],
            _MARKERS.get(mech, "o"),
            c=_COLOURS.get(mech, "tab:red"),
            ms=7,
            label=f"converged: {mech}",
        )
    for a, b in zip(conv, conv[1:], strict=False):
        if a["mechanism"] != b["mechanism"]:
            w = 0.5 * (a["weight"] + b["weight"])
            ax.axvline(w, ls=":", c="k", lw=1)
            ax.annotate(
                f"{a['mechanism']} | {b['mechanism']}",
                (w, 0.02),
                xycoords=("data", "axes fraction"),
                rotation=90,
                fontsize=8,
                ha="right",
                va="bottom",
            )
    failed = [p for p in points if p["status"] != "converged"]
    shown = [p for p in failed if p.get("weight") is not None and p.get("q_flutter") is not None]
    if shown:
        ax.plot(
            [p["weight"] for p in shown],
            [p["q_flutter"] for p in shown],
            "x",
            c="tab:red",
            ms=9,
            mew=2,
            label=f"failed ({len(shown)}): final design, not an optimum",
        )
    # failed without a flutter q: a cross on the bottom axis at its weight (or budget)
    bottom = [
        (p.get("weight") if p.get("weight") is not None else p.get("budget"))
        for p in failed
        if p not in shown
    ]
    if failed and len(shown) < len(failed):
        ax.plot(
            [w for w in bottom if w is not None],
            [0.0] * sum(w is not None for w in bottom),
            "x",
            c="tab:red",
            ms=9,
            mew=2,
            alpha=0.5,
            clip_on=False,
            transform=ax.get_xaxis_transform(),
            label=f"failed ({len(failed) - len(shown)}): no flutter q (on the axis)",
        )
    if base and base.get("q_flutter") is not None:
        ax.plot(
            base["weight"],
            base["q_flutter"],
            "*",
            c="k",
            ms=14,
            label=f"baseline design ({base['mechanism']})",
        )
    for letter, p in zip("ABCDEFGH", designs, strict=False):
        ax.annotate(
            letter,
            (p["weight"], _verified_q(p)),
            textcoords="offset points",
            xytext=(-10, 6),
            fontsize=10,
            weight="bold",
        )
    ax.set_xlabel(f"laminate weight, both wings [{u.force}]")
    ax.set_ylabel(f"flutter q (verified) [{u.pressure}]")
    ax.secondary_yaxis("right", functions=(lambda q: q * per_q, lambda la: la / per_q)).set_ylabel(
        "lambda_a"
    )
    what = "budget" if objective == "max-flutter" else "required flutter q"
    ax.set_title(
        f"{model.aircraft.name}: {objective} trade-off over the {what} "
        f"({len(points)} points, {chains} chain{'s' * (chains > 1)})",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    _save(fig, path)
    return path


def _verified_q(point: dict[str, Any]) -> float | None:
    """A converged trade-off point's flutter q, or its bound beta when it is flutter-free
    up to it (at ``design.q_cap``); None for a point with neither."""
    q = point.get("q_flutter")
    return point.get("beta") if q is None else q


def plot_designs(
    model: StructuralModel,
    space: DesignSpace,
    layers: Sequence[int],
    designs: Sequence[dict[str, Any]],
    base: dict[str, Any] | None,
    path: Path,
) -> Path | None:
    """Small thickness maps of the baseline and the selected designs (one row per layer).

    Each row has one colour scale; titles give the weight, flutter q and any
    designed ply angles. None when no thickness is designed or nothing converged.
    """
    if not layers or not designs:
        return None
    u = model.aircraft.units
    pf = model.aircraft.planform
    m = 31
    s = np.linspace(0.0, 1.0, m)
    xi, eta = (a.ravel() for a in np.meshgrid(s, s))
    x, y = pf.to_physical(xi, eta)
    ox, oy = pf.outline()
    base = base or {}
    q_base = base.get("q_flutter")
    cols = [("baseline", space.x0, base.get("weight"), None if q_base is None else f"{q_base:.4g}")]
    cols += [
        (
            letter,
            np.asarray(p["x"]),
            p["weight"],
            f"{p['q_flutter']:.4g}" if p["q_flutter"] is not None else f">= {p['beta']:.4g} (cap)",
        )
        for letter, p in zip("ABCDEFGH", designs, strict=False)
    ]
    angles = [k for k, un in enumerate(space.units) if un == "rad"]
    aspect = (ox.max() - ox.min()) / (oy.max() - oy.min())
    fig = Figure(
        figsize=(
            2.3 * len(cols) + 0.8,
            (2.3 * aspect + 0.35 * (2 + len(angles))) * len(layers) + 0.3,
        ),
        layout="constrained",
    )
    axes = fig.subplots(len(layers), len(cols), squeeze=False)
    for row, j in zip(axes, layers, strict=True):
        E = model.aircraft.layers[j - 1].field.basis(xi, eta)
        sl = model.layout.thickness[j - 1]
        fields = [E @ space.p(xv)[sl] for _, xv, _, _ in cols]
        lo, hi = min(f.min() for f in fields), max(f.max() for f in fields)
        levels = MaxNLocator(14).tick_values(lo, hi + 1e-12 * max(abs(hi), 1.0))
        for ax, (label, xv, w, q), t in zip(row, cols, fields, strict=True):
            cs = ax.contourf(
                y.reshape(m, m), x.reshape(m, m), t.reshape(m, m), levels=levels, cmap="viridis"
            )
            ax.plot(oy, ox, "k-", lw=0.8)
            ax.set_aspect("equal")
            ax.invert_yaxis()
            ax.set_xticks([])
            ax.set_yticks([])
            title = f"{label}: W {w:.5g}\nq {q}" if w is not None and q is not None else label
            for k in angles:
                title += f"\n{space.names[k]} {math.degrees(xv[k]):+.1f} deg"
            ax.set_title(title, fontsize=8)
        fig.colorbar(cs, ax=row.tolist(), shrink=0.8, label=f"layer {j} [{u.length}]")
    fig.suptitle(
        f"{model.aircraft.name}: designs along the trade-off (W [{u.force}], "
        f"q [{u.pressure}]; root at left, leading edge up)",
        fontsize=9,
    )
    _save(fig, path)
    return path


def _save(fig: Figure, path: Path, dpi: int = 100) -> None:
    """Save a figure atomically (``mdo.files.write_atomic``).

    The figure is not registered with pyplot, so it needs no closing.
    """
    write_atomic(path, lambda f: fig.savefig(f, format=path.suffix[1:], dpi=dpi))


def plot_envelope(
    name: str,
    env: Envelope,
    units: UnitSystem,
    points: Sequence[MachPoint],
    path: Path,
) -> Path:
    """Altitude against Mach: the matched flutter points, the dive line (EAS = dive EAS),
    the required flutter boundary (dive EAS x (1 + margin)), the altitude band, and the
    margin of each Mach number (green: has the required margin, red: lacks it).

    A matched point below altitude_min (no flutter in the envelope) is a downward
    triangle on altitude_min, one above altitude_max (flutters everywhere) an upward
    triangle on altitude_max. ``points``: ``EnvelopeResult.points`` (a problem's
    nominal design) or ``OptimizationResult.envelope`` (an optimum).
    """
    per_alt = ALTITUDE_UNITS[env.altitude_unit]
    h = np.linspace(env.altitude_min, env.altitude_max, 200)
    q_dive = eas_q(env.dive_eas, units)
    m_dive = constant_q_mach(q_dive, h, units)
    m_req = constant_q_mach((1.0 + env.margin) ** 2 * q_dive, h, units)
    lo, hi = min(env.mach), max(env.mach)
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax = fig.subplots()
    inside = np.minimum(m_dive, hi)
    ax.fill_betweenx(
        h / per_alt, lo, inside, where=inside >= lo, color="tab:blue", alpha=0.12, label="envelope"
    )
    dive = env.dive_eas / speed_unit(env.eas_unit, units)
    ax.plot(m_dive, h / per_alt, "k-", lw=1.5, label=f"dive line: EAS {dive:.5g} {env.eas_unit}")
    ax.plot(
        m_req,
        h / per_alt,
        "r--",
        lw=1.2,
        label=f"required flutter boundary: {1.0 + env.margin:.4g} x dive EAS (flutter below it)",
    )
    for alt in (env.altitude_min, env.altitude_max):
        ax.axhline(alt / per_alt, color="0.4", ls=":", lw=1)
    matched = [p for p in points if p.status == MATCHED]
    if matched:
        ax.plot(
            [p.mach for p in matched],
            [p.altitude for p in matched],
            "-",
            color="tab:purple",
            lw=1,
            label="flutter boundary (matched points)",
        )
    for i, p in enumerate(points):
        mark = {MATCHED: "o", NO_FLUTTER: "v"}.get(p.status, "^")
        colour = "tab:green" if p.has_margin else "tab:red"
        ax.plot(p.mach, p.altitude, mark, color=colour, ms=9, mec="k", clip_on=False)
        text = f"{'>' if p.q_flutter is None else ''}{100.0 * p.margin:+.1f} %"
        offset = 12 + 10 * (i % 2)  # neighbours' labels at two heights
        ax.annotate(
            text,
            (p.mach, p.altitude),
            textcoords="offset points",
            xytext=(0, offset if p.status == NO_FLUTTER else -offset - 4),
            ha="center",
            fontsize=8,
            color=colour,
            weight="bold",
        )
    for mark, what in (("o", "matched flutter point"), ("v", NO_FLUTTER), ("^", EVERYWHERE)):
        ax.plot([], [], mark, color="0.6", mec="k", label=what)
    ax.set_xlim(lo - 0.1 * (hi - lo + 1.0), hi + 0.1 * (hi - lo + 1.0))
    span = env.altitude_max - env.altitude_min
    ax.set_ylim(
        (env.altitude_min - 0.06 * span) / per_alt, (env.altitude_max + 0.04 * span) / per_alt
    )
    ax.set_xlabel("Mach number")
    ax.set_ylabel(f"altitude (geopotential) [{env.altitude_unit}]")
    ax.set_title(
        f"{name}: matched-point flutter\nEAS margin (required "
        f"{100.0 * env.margin:.3g} %) at each Mach number",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    _save(fig, path, dpi=110)
    return path


#: Plies dropped beyond which an edge of the ply-drop map is drawn no thicker.
DROP_WIDTH_CAP = 12


def plot_ply_drops(
    aircraft: Aircraft,
    rules: PlyRules,
    panels: Sequence[tuple[str, dict[int, np.ndarray], dict[str, Any]]],
    path: Path,
) -> Path:
    """Ply-drop map: each zone shaded and labelled with its ply count, each zone edge
    drawn as thick as the plies that end across it (the number beside it).

    Parameters
    ----------
    aircraft : Aircraft
        The zoned aircraft (planform, units).
    rules : PlyRules
        Zones and sized groups; one row of panels per group (its first layer).
    panels : sequence of (name, counts, record)
        Per design: the ply counts of each sized layer, (rows, columns), and its
        summary record (``q_flutter``, ``weight``, ``within_budget``,
        ``rules_satisfied``).
    path : Path
        PNG written.
    """
    pf, grid, u = aircraft.planform, rules.grid, aircraft.units
    ox, oy = pf.outline()
    layers = [g.layers[0] for g in rules.groups]
    aspect = (ox.max() - ox.min()) / (oy.max() - oy.min())
    fig = Figure(
        figsize=(6.0 * len(panels) + 1.0, (6.0 * aspect + 1.2) * len(layers)), layout="constrained"
    )
    axes = fig.subplots(len(layers), len(panels), squeeze=False)
    xi_b, eta_b = np.asarray(grid.xi_breaks), np.asarray(grid.eta_breaks)
    for row, j in zip(axes, layers, strict=True):
        top = max(float(np.max(c[j])) for _, c, _ in panels)
        norm = Normalize(0.0, max(top, 1.0))
        for ax, (name, counts, rec) in zip(row, panels, strict=True):
            n = np.asarray(counts[j], dtype=float)
            whole = bool(np.allclose(n, np.rint(n)))
            for i in range(grid.rows):
                for c in range(grid.columns):
                    xi = np.array([xi_b[c], xi_b[c + 1], xi_b[c + 1], xi_b[c]])
                    eta = np.array([eta_b[i], eta_b[i], eta_b[i + 1], eta_b[i + 1]])
                    x, y = pf.to_physical(xi, eta)
                    ax.add_patch(
                        Polygon(np.column_stack([y, x]), color=cm.viridis(norm(n[i, c])), lw=0)
                    )
                    xc, yc = pf.to_physical(np.array([xi.mean()]), np.array([eta.mean()]))
                    ax.text(
                        yc[0],
                        xc[0],
                        f"{n[i, c]:.0f}" if whole else f"{n[i, c]:.1f}",
                        ha="center",
                        va="center",
                        fontsize=9,
                        color="w" if norm(n[i, c]) < 0.6 else "k",
                        in_layout=False,
                    )
            for a, b in grid.adjacent():
                (ia, ca), (ib, cb) = grid.row_col(a), grid.row_col(b)
                if ia == ib:  # chordwise neighbours share the line xi = xi_b[cb]
                    xi, eta = np.full(2, xi_b[cb]), eta_b[[ia, ia + 1]]
                else:  # spanwise neighbours share the chord line eta = eta_b[ib]
                    xi, eta = xi_b[[ca, ca + 1]], np.full(2, eta_b[ib])
                x, y = pf.to_physical(xi, eta)
                drop = abs(float(n.ravel()[a] - n.ravel()[b]))
                width = 0.6 + 0.35 * min(drop, DROP_WIDTH_CAP)
                ax.plot(y, x, "-", color="crimson", lw=width, solid_capstyle="butt")
                if whole and drop >= 0.5:
                    ax.text(
                        y.mean(),
                        x.mean(),
                        f"{drop:.0f}",
                        fontsize=6.5,
                        color="crimson",
                        ha="center",
                        va="center",
                        bbox={"boxstyle": "round,pad=0.1", "fc": "w", "ec": "none", "alpha": 0.8},
                        in_layout=False,
                    )
            ax.plot(oy, ox, "k-", lw=1)
            ax.set_aspect("equal")
            ax.invert_yaxis()
            ax.set_xlabel(f"y, span [{u.length}]")
            ax.set_ylabel(f"x, aft [{u.length}]")
            q = rec.get("q_flutter")
            notes = [] if rec.get("within_budget", True) else ["over budget"]
            notes += [] if rec.get("rules_satisfied", True) else ["rules broken"]
            ax.set_title(
                f"{name}, layer {j} plies\nq_F {q:.4g} {u.pressure}, W {rec['weight']:.5g}"
                f" {u.force}" + (f" ({', '.join(notes)})" if notes else ""),
                fontsize=9,
            )
        fig.colorbar(
            cm.ScalarMappable(norm=norm, cmap="viridis"),
            ax=row.tolist(),
            shrink=0.8,
            label=f"layer {j} plies (one side)",
        )
    fig.suptitle(
        f"{aircraft.name}: ply counts per zone and plies dropped at each zone edge (red);"
        " root at left, leading edge up",
        fontsize=10,
    )
    _save(fig, path, dpi=110)
    return path
