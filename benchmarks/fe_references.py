"""Converged finite-element reference values of the verification cases (pyfe3d,
``mdo.studies.fecheck``).

For every case of ``CASES`` the script runs ``mdo.studies.fecheck.fe_check`` (pyfe3d ``Quad4``
Mindlin elements on n x n meshes of the mapped trapezoid, Craig-Bampton reduction to the
lowest clamped-root plate modes, piston theory) on the case's three meshes and records

* the first six elastic natural frequencies [Hz] and, when the file has a ``[flight]``
  section, the first instability (lowest q with a root of positive real part): its kind
  (``flutter``, ``divergence`` for a real critical root, ``static`` if unstable from q = 0,
  ``none`` if stable up to the file's q_max), q and frequency;
* the Richardson-extrapolated values (observed order from the three meshes) with their
  error estimate, Roache's grid convergence index (GCI) of the finest mesh, and the
  observed orders;
* the mesh sequence, per-mesh values and wall times;
* a check of the modal truncation of the reduced model: the same coarse mesh
  (``BASIS_CHECK_MESH``) with half the case's basis modes against the full basis, as the
  largest relative change of the frequencies and of the instability q. The GCI does not
  contain this error; the change from half to the full basis bounds it (it falls about
  five-fold per doubling on these cases).

The target is a GCI below ``GCI_TARGET`` (0.05 %) on every value. It is met on every case
but ``square_offaxis``: fibres 24 deg off the span of a clamped plate give a strong
bending-twisting coupling (D16, D26), the clamped-free root corners are then singular and
uniform meshes converge at O(h) instead of O(h^2) (observed order ~1 on f1, f4 and the
divergence q from n = 20 to 240; the same plate with fibres along the span converges at
order 2). Its values carry GCIs of up to ~0.2 % (divergence q); they agree with the
Bardell-function Ritz peer (tests/data/peer_references.json) within those estimates.

``python benchmarks/fe_references.py`` computes and prints the table (about 10 minutes on
one core, one case at a time); ``--write`` also writes ``tests/data/fe_references.json``
(``--cases a,b`` recomputes only those and keeps the other entries of the file);
``--show`` prints the table of the committed file without computing. Needs pyfe3d
(``pip install -e ".[fe]"``); without it the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_FILE = ROOT / "tests" / "data" / "fe_references.json"
PEER_FILE = ROOT / "tests" / "data" / "peer_references.json"

#: Largest GCI (relative) accepted as converged.
GCI_TARGET = 5e-4
#: Elastic natural frequencies recorded.
MODES = 6
#: Mesh of the modal-truncation check (the truncation error hardly depends on the mesh).
BASIS_CHECK_MESH = 40
#: Relative critical-root frequency below which an onset is a divergence (real root).
DIVERGENCE_FREQUENCY = 1e-9


@dataclass(frozen=True)
class Case:
    """One reference case.

    Attributes
    ----------
    problem : str
        Problem file, relative to the repository root.
    meshes : tuple of int
        n of the three n x n meshes, coarse to fine.
    basis_modes : int
        Clamped-root plate modes of the reduced model.
    note : str
        What the case checks, and any convergence caveat.
    """

    problem: str
    meshes: tuple[int, int, int]
    basis_modes: int
    note: str


CASES: dict[str, Case] = {
    "or1": Case(
        "problems/or1.toml",
        (80, 120, 160),
        60,
        "OR1 sandwich wing (core + 4 GE layers), free fuselage",
    ),
    "an1": Case(
        "problems/an1.toml",
        (80, 120, 160),
        120,
        "AN1 sandwich wing, anisotropic skins, linearly varying thickness, free fuselage;"
        " 120 basis modes (60 leave ~1e-4 on q)",
    ),
    "or1_forward_clamped": Case(
        "problems/paper/or1_forward_clamped.toml",
        (80, 120, 160),
        120,
        "OR1 swept 30 deg forward (midchord), clamped root; 120 basis modes",
    ),
    "an1_aft30_clamped": Case(
        "problems/checks/an1_aft30_clamped.toml",
        (80, 120, 160),
        60,
        "AN1 swept 30 deg aft (midchord), clamped root",
    ),
    "steel_strip": Case(
        "problems/checks/steel_strip.toml",
        (120, 170, 220),
        60,
        "steel strip 145 x 29 x 0.5 in, clamped short edge (elements of aspect ratio 5:"
        " finer meshes for f6)",
    ),
    "square_offaxis": Case(
        "problems/checks/square_offaxis.toml",
        (120, 180, 240),
        60,
        "GE square plate, fibres 24 deg off the span, clamped; NOT converged to 0.05 %:"
        " singular clamped-free corners of the strongly anisotropic plate, observed order"
        " ~1 on f1, f4 and q (order 2 with fibres along the span)",
    ),
    "ge_swept_tapered": Case(
        "problems/checks/ge_swept_tapered.toml",
        (80, 120, 160),
        60,
        "single-layer GE plate, root 40 in, tip 20 in, span 80 in, LE sweep 30 deg, clamped",
    ),
    "t300_pm45": Case(
        "problems/checks/t300_pm45.toml",
        (80, 120, 160),
        60,
        "T300/5208 [45/-45/-45/45]s plate 6 x 3 x 0.04 in, clamped on the 3-in edge",
    ),
    "pl1": Case(
        "problems/pl1.toml",
        (80, 120, 160),
        60,
        "PL1 steel plate 72.5 x 29 x 0.5 in, clamped root",
    ),
}


def _sig(value: float | None, digits: int = 10) -> float | None:
    """Round to ``digits`` significant digits (None and non-finite values give None)."""
    if value is None or not math.isfinite(value):
        return None
    return float(f"{value:.{digits}g}")


def _sigs(values: list[float], digits: int = 10) -> list[float | None]:
    return [_sig(v, digits) for v in values]


def instability_kind(q: float | None, frequency_hz: float | None, scale_hz: float) -> str:
    """``none``, ``static`` (unstable from q = 0), ``divergence`` (real root) or ``flutter``."""
    if q is None:
        return "none"
    if q == 0.0:
        return "static"
    if frequency_hz is None or frequency_hz <= DIVERGENCE_FREQUENCY * scale_hz:
        return "divergence"
    return "flutter"


def basis_check(path: Path, basis_modes: int) -> dict[str, Any]:
    """Largest relative change of frequencies and onset q from basis_modes / 2 to basis_modes."""
    from mdo.problem import load_problem
    from mdo.studies.fecheck import analyse_mesh

    prob = load_problem(path)
    half, full = (
        analyse_mesh(prob.aircraft, prob.flight, BASIS_CHECK_MESH, MODES, b)
        for b in (basis_modes // 2, basis_modes)
    )
    df = max(
        abs(a - b) / abs(b) for a, b in zip(half.frequencies_hz, full.frequencies_hz, strict=True)
    )
    dq = None
    if half.q_flutter and full.q_flutter:
        dq = abs(half.q_flutter - full.q_flutter) / full.q_flutter
    return {
        "mesh": BASIS_CHECK_MESH,
        "basis_modes": [basis_modes // 2, basis_modes],
        "frequency_change": _sig(df, 3),
        "q_change": _sig(dq, 3),
    }


def run_case(name: str, case: Case) -> dict[str, Any]:
    """FE check of one case, as its JSON record."""
    from mdo.problem import load_problem
    from mdo.studies.fecheck import fe_check

    path = ROOT / case.problem
    start = time.perf_counter()
    check = fe_check(path, meshes=case.meshes, modes=MODES, basis_modes=case.basis_modes)
    flight = load_problem(path).flight
    record: dict[str, Any] = {
        "problem": case.problem,
        "name": check.name,
        "note": case.note,
        "boundary": check.boundary,
        "units": check.units,
        "meshes": list(case.meshes),
        "basis_modes": case.basis_modes,
        "frequencies_hz": _sigs(check.frequencies_hz),
        "frequency_errors": _sigs(check.frequency_errors, 3),
        "frequency_orders": _sigs(check.frequency_orders, 3),
        "first_instability": None,
    }
    errors = list(check.frequency_errors)
    if flight is not None:
        kind = instability_kind(
            check.q_flutter, check.flutter_frequency_hz, max(check.frequencies_hz)
        )
        kinds = {
            instability_kind(m.q_flutter, m.flutter_frequency_hz, max(m.frequencies_hz))
            for m in check.meshes
        }
        inst = {
            "kind": kind if len(kinds) == 1 else "mixed: " + ", ".join(sorted(kinds)),
            "q": _sig(check.q_flutter),
            "q_error": _sig(check.q_flutter_error, 3),
            "q_order": _sig(check.q_flutter_order, 3),
            "frequency_hz": 0.0 if kind == "divergence" else _sig(check.flutter_frequency_hz),
            "frequency_error": None
            if kind == "divergence"
            else _sig(check.flutter_frequency_error, 3),
            "q_max": _sig(flight.q_max),
        }
        record["first_instability"] = inst
        if kind in ("flutter", "divergence"):
            errors.append(check.q_flutter_error)
        if kind == "flutter":
            errors.append(check.flutter_frequency_error)
    finite = [e for e in errors if e is not None and math.isfinite(e)]
    record["max_error"] = _sig(max(finite), 3) if finite else None
    record["converged"] = bool(finite) and len(finite) == len(errors) and max(finite) < GCI_TARGET
    record["per_mesh"] = [
        {
            "elements": m.elements,
            "dofs": m.dofs,
            "frequencies_hz": _sigs(m.frequencies_hz),
            "q": _sig(m.q_flutter),
            "frequency_hz": _sig(m.flutter_frequency_hz),
            "seconds": round(m.seconds, 2),
        }
        for m in check.meshes
    ]
    record["basis_check"] = basis_check(path, case.basis_modes)
    record["seconds"] = round(time.perf_counter() - start, 1)
    return record


def _pct(err: float | None) -> str:
    return "-" if err is None else f"{100 * err:.4f}"


def print_case(name: str, rec: dict[str, Any], peer: dict[str, Any]) -> None:
    """One case: the reference values with their GCI, per-mesh values, truncation check."""
    inst = rec["first_instability"]
    print(
        f"\n=== {name}: {rec['problem']} ({rec['name']}, {rec['boundary']}); meshes "
        f"{', '.join(map(str, rec['meshes']))}; {rec['basis_modes']} basis modes;"
        f" {rec['seconds']:.0f} s"
    )
    print(f"    {rec['note']}")
    print(f"{'quantity':<16} {'FE reference':>14} {'GCI [%]':>9} {'order':>6} {'peer - FE':>12}")
    ref = peer.get(name, {})
    peer_f = ref.get("frequencies_hz", [])
    for i, (f, e, p) in enumerate(
        zip(rec["frequencies_hz"], rec["frequency_errors"], rec["frequency_orders"], strict=True)
    ):
        pf = f"{100 * (peer_f[i] - f) / f:+.4f} %" if i < len(peer_f) else ""
        print(f"{'f' + str(i + 1) + ' [Hz]':<16} {f:14.8g} {_pct(e):>9} {p:6.2f} {pf:>12}")
    if inst is not None:
        if inst["q"] is None:
            print(f"first instability: none up to q = {inst['q_max']:g}")
        else:
            pq = ref.get("first_instability", {}).get("q")
            pqs = f"{100 * (pq - inst['q']) / inst['q']:+.4f} %" if pq else ""
            order = "-" if inst["q_order"] is None else f"{inst['q_order']:.2f}"
            print(
                f"{'q (' + inst['kind'] + ')':<16} {inst['q']:14.8g} {_pct(inst['q_error']):>9}"
                f" {order:>6} {pqs:>12}"
            )
            if inst["kind"] == "flutter":
                print(
                    f"{'  at f [Hz]':<16} {inst['frequency_hz']:14.8g}"
                    f" {_pct(inst['frequency_error']):>9}"
                )
    status = "converged" if rec["converged"] else "NOT converged"
    print(f"largest GCI {_pct(rec['max_error'])} % ({status} to {100 * GCI_TARGET:g} %)")
    for m in rec["per_mesh"]:
        q = "-" if m["q"] is None else f"{m['q']:.8g}"
        freqs = " ".join(f"{v:.7g}" for v in m["frequencies_hz"])
        print(f"  n={m['elements']:<4} dofs {m['dofs']:>6}  f {freqs}  q {q}  {m['seconds']:.1f} s")
    b = rec["basis_check"]
    qc = "-" if b["q_change"] is None else f"{100 * b['q_change']:.4f} %"
    print(
        f"  basis {b['basis_modes'][0]} -> {b['basis_modes'][1]} modes (n={b['mesh']}):"
        f" frequencies {100 * b['frequency_change']:.5f} %, q {qc}"
    )


def summary(records: dict[str, dict[str, Any]]) -> None:
    """One line per case."""
    print(f"\n{'case':<20} {'f1':>10} {'f6':>10} {'instability':>11} {'q':>11} {'max GCI %':>9}")
    for name, rec in records.items():
        inst = rec["first_instability"] or {"kind": "-", "q": None}
        q = "-" if inst["q"] is None else f"{inst['q']:.6g}"
        print(
            f"{name:<20} {rec['frequencies_hz'][0]:10.6g} {rec['frequencies_hz'][-1]:10.6g}"
            f" {inst['kind']:>11} {q:>11} {_pct(rec['max_error']):>9}"
        )


def write_references(records: dict[str, dict[str, Any]]) -> None:
    """Write (or update) tests/data/fe_references.json atomically."""
    from importlib import metadata

    from mdo.files import write_atomic

    cases: dict[str, Any] = {}
    if REFERENCE_FILE.exists():
        cases = json.loads(REFERENCE_FILE.read_text()).get("cases", {})
    cases.update(records)
    cases = {k: cases[k] for k in sorted(cases, key=lambda k: list(CASES).index(k))}
    doc = {
        "source": (
            f"mdo.studies.fecheck with pyfe3d {metadata.version('pyfe3d')} (Quad4 Mindlin elements,"
            " selective integration, one-point shear in every element), "
            "benchmarks/fe_references.py"
        ),
        "units": "each case's units (in-lbf-s here: frequencies Hz, q lbf/in^2)",
        "model": (
            "FSDT with the file's shear correction, no rotatory inertia, piecewise-constant"
            " laminate per element, root y = 0 clamped to the (rigid, free or fixed) fuselage;"
            " reduced to the rigid-body coordinates plus the lowest clamped-root plate modes;"
            " first-order piston theory with the thickness term, flow along +x, aerodynamic"
            " damping; first instability = lowest q with a root of positive real part"
        ),
        "error_estimate": (
            "Richardson extrapolation over the three n x n meshes with the observed order;"
            " errors are Roache's GCI of the finest mesh (safety factor 1.25), relative;"
            " basis_check: change from half to the full reduced basis on one coarse mesh"
            " (not in the GCI)"
        ),
        "gci_target": GCI_TARGET,
        "cases": cases,
    }
    text = json.dumps(doc, indent=2) + "\n"
    write_atomic(REFERENCE_FILE, lambda f: f.write(text.encode()))
    print(f"\nwrote {REFERENCE_FILE.relative_to(ROOT)}")


def main(argv: list[str] | None = None) -> int:
    """Parse options, run (or show) the cases, optionally write the JSON; returns the status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--write", action="store_true", help=f"write {REFERENCE_FILE.name}")
    parser.add_argument(
        "--show", action="store_true", help=f"print the committed {REFERENCE_FILE.name} only"
    )
    args = parser.parse_args(argv)
    names = [n for n in args.cases.split(",") if n]
    unknown = sorted(set(names) - set(CASES))
    if unknown:
        parser.error(f"unknown cases {unknown}; choose from {list(CASES)}")
    peer = json.loads(PEER_FILE.read_text())["plates"] if PEER_FILE.exists() else {}
    if args.show:
        stored = json.loads(REFERENCE_FILE.read_text())["cases"]
        records = {n: stored[n] for n in names if n in stored}
        for name, rec in records.items():
            print_case(name, rec, peer)
        summary(records)
        return 0
    from mdo.studies.fecheck import FELibraryMissing, require_pyfe3d

    try:
        require_pyfe3d()
    except FELibraryMissing as exc:
        print(f"fe_references: {exc}; skipping.")
        return 0
    start = time.perf_counter()
    records = {}
    with threadpool_limits(limits=1):
        for name in names:
            records[name] = run_case(name, CASES[name])
            print_case(name, records[name], peer)
            sys.stdout.flush()
    summary(records)
    print(f"\ntotal {time.perf_counter() - start:.0f} s")
    if args.write:
        write_references(records)
    return 0


if __name__ == "__main__":
    sys.exit(main())
