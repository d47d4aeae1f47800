"""Shared builders for the tests: isotropic plates and shipped problems."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from mdo.structure.aircraft import Aircraft, Fuselage, RitzOptions
from mdo.structure.laminate import Layer, ThicknessField
from mdo.structure.materials import Material
from mdo.structure.planform import Planform
from mdo.units import UNIT_SYSTEMS

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

#: A fixed coarse level and a loose discretisation tolerance, for tests of the
#: optimizer's mechanics (the shipped files' own level is run by the regression test).
COARSE = {"ritz.terms": 20, "ritz.tolerance": 0.05}

#: AN1 at its converged flutter level (tensor 8x10+edge): state order 66 reduced, 162
#: unreduced (the speed tests).
AN1_LEVEL = {"ritz.terms": 80}


def isotropic(E: float = 1.0e7, nu: float = 0.3, rho: float = 1.0) -> Material:
    """Isotropic material with G = E / (2 (1 + nu))."""
    G = E / (2.0 * (1.0 + nu))
    return Material("iso", E, E, nu, G, G, G, rho)


def plate(
    chord: float,
    span: float,
    thickness: float,
    *,
    n: int = 20,
    basis: str = "legendre",
    quadrature: tuple[int, int] = (24, 24),
    material: Material | None = None,
    angle_deg: float = 0.0,
    boundary: str = "clamped",
) -> Aircraft:
    """Single-layer rectangular cantilever plate of total thickness ``thickness``."""
    mat = material or isotropic()
    layer = Layer(mat, ThicknessField(0, 0), np.array([[0.5 * thickness]]), math.radians(angle_deg))
    return Aircraft(
        "plate",
        UNIT_SYSTEMS["SI"],
        Planform(chord, chord, span, 0.0),
        (layer,),
        1.0,
        0.0,
        Fuselage(boundary, 0.0, 0.0, 0.0),
        None,
        mat,
        RitzOptions(n, basis, quadrature),
    )


@pytest.fixture(scope="session")
def problems_dir() -> Path:
    """Folder of the shipped problem files."""
    return PROBLEMS


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    """Every test on one BLAS thread, as the CLI and the library entry points run.

    Set when the first test starts, after collection has loaded every BLAS (a limit
    set when this file is imported missed SciPy's own OpenBLAS: with one process per
    core under pytest-xdist, the threads of two processes competing for two cores made
    the FE check of OR1 160x slower). Tests that compare one and two threads set
    their own limits inside this one.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield
