"""Print the plate verification tables quoted in docs/verification.md.

Thin isotropic square cantilever plate (nu = 0.3): omega a^2 sqrt(rho h / D)
against the converged Kirchhoff values, for both bases, several n and two
thickness ratios; and a long strip against the Euler-Bernoulli beam.

Run: python benchmarks/plate_checks.py
"""

from __future__ import annotations

import math

import numpy as np

from mdo.structure.aircraft import Aircraft, Fuselage, RitzOptions
from mdo.structure.laminate import Layer, ThicknessField
from mdo.structure.materials import Material
from mdo.structure.model import build_structural_model
from mdo.structure.modes import AnalysisError, free_vibration
from mdo.structure.planform import Planform
from mdo.units import UNIT_SYSTEMS

REFERENCE = np.array([3.4710, 8.5063, 21.284, 27.199, 30.955])
NU = 0.3
MAT = Material("iso", 1e7, 1e7, NU, 1e7 / 2.6, 1e7 / 2.6, 1e7 / 2.6, 1.0)


def plate_parameter(span: float, h: float, n: int, basis: str) -> np.ndarray:
    """omega L^2 sqrt(rho h / D) of a clamped plate with chord 1 and length ``span``."""
    layer = Layer(MAT, ThicknessField(0, 0), np.array([[0.5 * h]]), 0.0)
    ac = Aircraft(
        "plate",
        UNIT_SYSTEMS["SI"],
        Planform(1.0, 1.0, span, 0.0),
        (layer,),
        1.0,
        0.0,
        Fuselage("clamped", 0, 0, 0),
        None,
        MAT,
        RitzOptions(n, basis, (24, 24)),
    )
    D = MAT.E1 * h**3 / (12 * (1 - NU**2))
    return free_vibration(build_structural_model(ac)).omega * span**2 * math.sqrt(h / D)


def main() -> None:
    """Print both tables."""
    print("square cantilever plate, error of omega a^2 sqrt(rho h/D) vs", REFERENCE)
    for a_h in (100.0, 1000.0):
        for basis in ("legendre", "qcf"):
            for n in (20, 30, 40):
                try:
                    lam = plate_parameter(1.0, 1.0 / a_h, n, basis)[:5]
                except AnalysisError as exc:
                    print(f"  a/h={a_h:6.0f} {basis:>9} n={n}: {exc}")
                    continue
                err = " ".join(f"{e:+7.2f}%" for e in 100 * (lam / REFERENCE - 1))
                print(f"  a/h={a_h:6.0f} {basis:>9} n={n}: {np.round(lam, 4)}  {err}")
    beam = 1.875104068711961**2 * math.sqrt(1 - NU**2)
    print(f"strip (chord 1, L/h = 500), first mode vs beam 3.516 sqrt(1-nu^2) = {beam:.4f}")
    for L in (10.0, 20.0, 40.0):
        lam = plate_parameter(L, L / 500.0, 30, "legendre")[0]
        print(f"  L/c = {L:4.0f}: {lam:.4f} ({100 * (lam / beam - 1):+.2f}%)")


if __name__ == "__main__":
    main()
