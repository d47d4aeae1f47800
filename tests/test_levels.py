"""The tensor trial space and its nested levels (``mdo.structure.basis.tensor_space``,
``mdo.structure.levels``).

Properties checked: the strains of the space are the derivatives of its fields
(central differences in physical coordinates, edge-layer functions included),
the clamped-root conditions, the absence of shear locking on thin and tapered
plates, nesting (Rayleigh-Ritz frequencies fall monotonically along the levels)
and a Gauss rule that has converged at every level.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import PROBLEMS, isotropic, plate

from mdo.problem import load_problem
from mdo.structure import levels
from mdo.structure.aircraft import Aircraft
from mdo.structure.basis import trial_space
from mdo.structure.model import build_structural_model
from mdo.structure.modes import free_vibration

#: Converged thin-plate (Kirchhoff) cantilever square, omega a^2 sqrt(rho h / D)
#: (the values of benchmarks/plate_checks.py, docs/verification.md).
THIN_SQUARE = np.array([3.4710, 8.5063, 21.284, 27.199, 30.955])


def _space(aircraft: Aircraft, xi: np.ndarray, eta: np.ndarray):
    r = aircraft.ritz
    return trial_space(aircraft.planform, r.basis, r.size, xi, eta, r.edge_layers)


def _fields(aircraft: Aircraft, x: np.ndarray, y: np.ndarray, a: np.ndarray) -> dict:
    """w, psi_x, psi_y at physical points for coefficients a over all groups."""
    pf = aircraft.planform
    eta = y / pf.semi_span
    xi = (x - pf.leading_edge(eta)) / pf.chord(eta)
    sp = _space(aircraft, xi, eta)
    off = np.concatenate([[0], np.cumsum([n for _, n in sp.groups])])
    part = {g: a[off[i] : off[i + 1]] for i, (g, _) in enumerate(sp.groups)}

    def field(blocks: dict) -> np.ndarray:
        return sum(mat @ part[g] for g, mat in blocks.items())

    return {
        "w": sp.w.phi @ part["w"],
        "psi_x": field(sp.rotations["psi_x"]),
        "psi_y": field(sp.rotations["psi_y"]),
        "strains": {k: field(v) for k, v in sp.strains.items()},
    }


@pytest.mark.parametrize("name", ["an1.toml", "is1.toml", "pl1.toml"])
def test_tensor_strains_are_the_derivatives_of_the_fields(name: str) -> None:
    """kx = psi_x,x, ky = psi_y,y, kxy = psi_x,y + psi_y,x, gamma = grad w + psi (with edges)."""
    ac = load_problem(PROBLEMS / name).aircraft
    assert ac.ritz.basis == "tensor" and ac.ritz.edge_layers is not None
    pf = ac.planform
    rng = np.random.default_rng(3)
    xi, eta = rng.uniform(0.05, 0.95, 40), rng.uniform(0.05, 0.95, 40)
    x, y = pf.to_physical(xi, eta)
    size = _space(ac, xi[:1], eta[:1]).size
    a = rng.standard_normal(size)
    f0 = _fields(ac, x, y, a)
    h = 1e-5 * pf.semi_span
    fx = [_fields(ac, x + s * h, y, a) for s in (1, -1)]
    fy = [_fields(ac, x, y + s * h, a) for s in (1, -1)]

    def d(f: list, key: str) -> np.ndarray:
        return (f[0][key] - f[1][key]) / (2 * h)

    want = {
        "kx": d(fx, "psi_x"),
        "ky": d(fy, "psi_y"),
        "kxy": d(fy, "psi_x") + d(fx, "psi_y"),
        "gxz": d(fx, "w") + f0["psi_x"],
        "gyz": d(fy, "w") + f0["psi_y"],
    }
    for key, value in want.items():
        got = f0["strains"][key]
        scale = np.max(np.abs(value))
        assert np.max(np.abs(got - value)) < 1e-6 * scale, key


def test_tensor_space_satisfies_the_clamped_root() -> None:
    """w = psi_x = psi_y = 0 on the root for every function (the lift of gamma_y included)."""
    ac = load_problem(PROBLEMS / "an1.toml").aircraft
    xi = np.linspace(0.0, 1.0, 23)
    sp = _space(ac, xi, np.zeros_like(xi))
    assert np.max(np.abs(sp.w.phi)) == 0.0
    for name in ("psi_x", "psi_y"):
        for mat in sp.rotations[name].values():
            assert np.max(np.abs(mat)) < 1e-12


def _thin(chord: float, span: float, h: float, root_chord: float | None = None) -> Aircraft:
    ac = plate(chord, span, h)
    pf = dataclasses.replace(ac.planform, root_chord=root_chord or chord)
    ritz = levels.level(pf, ac.layers, "tensor", 4, None, False, 2e-3)
    return dataclasses.replace(ac, planform=pf, ritz=ritz)


def test_no_shear_locking_on_a_very_thin_square_plate() -> None:
    """a/h = 10^4: the 8 x 8 space gives the Kirchhoff frequencies within 0.1 %."""
    h = 1e-4
    ac = _thin(1.0, 1.0, h)
    omega = free_vibration(build_structural_model(ac)).omega[:5]
    mat = isotropic()
    D = mat.E1 * h**3 / (12 * (1 - mat.nu12**2))
    lam = omega * math.sqrt(mat.density * h / D)
    assert np.max(np.abs(lam / THIN_SQUARE - 1.0)) < 1e-3


def test_no_shear_locking_on_a_tapered_plate() -> None:
    """Thinning a tapered plate 10x changes omega / h by the shear effect only (< 0.1 %).

    In the mapped polynomial space of psi, grad w of a tapered wing is rational,
    so a locking space stiffens as h falls; the shear split cannot lock.
    """
    ratios = []
    for h in (1e-3, 1e-4):
        ac = _thin(0.5, 1.0, h, root_chord=1.0)
        ratios.append(free_vibration(build_structural_model(ac)).omega[:5] / h)
    assert np.max(np.abs(ratios[1] / ratios[0] - 1.0)) < 1e-3


@pytest.mark.parametrize("name", ["or1.toml", "checks/steel_strip.toml"])
def test_levels_nest(name: str) -> None:
    """Each level's frequencies are at or above the next level's (nested Ritz spaces)."""
    ac = load_problem(PROBLEMS / name).aircraft
    prev = None
    for i in range(5):
        ritz = levels.neighbour(ac.planform, ac.layers, ac.ritz, i)
        f = free_vibration(build_structural_model(dataclasses.replace(ac, ritz=ritz)))
        f = f.frequencies_hz[f.rigid : f.rigid + 8]
        if prev is not None:
            assert np.all(f <= prev * (1 + 1e-9)), ritz.label
        prev = f


@pytest.mark.parametrize("name", ["an1.toml", "checks/steel_strip.toml"])
def test_automatic_gauss_rule_has_converged(name: str) -> None:
    """The level's own rule and one 12 points finer each way agree to 1e-7 (edge strips on)."""
    ac = load_problem(PROBLEMS / name).aircraft
    ritz = levels.neighbour(ac.planform, ac.layers, ac.ritz, 3)
    fine = dataclasses.replace(ritz, quadrature=tuple(n + 12 for n in ritz.quadrature))
    out = []
    for r in (ritz, fine):
        m = free_vibration(build_structural_model(dataclasses.replace(ac, ritz=r)))
        out.append(m.frequencies_hz[m.rigid : m.rigid + 8])
    assert np.max(np.abs(out[0] / out[1] - 1.0)) < 1e-7


#: A random AN1 variant (benchmarks/random_designs.py, seed 21, design 6) whose edge layers
#: 10-point strips under-integrated most: its flutter q by 2.9e-4 at 10x13.
AN1_VARIANT = {
    "planform.midchord_sweep_deg": 0.0,
    "layers[2].angle_deg": 29.0,
    "layers[3].angle_deg": 23.0,
    "layers[4].angle_deg": -18.4,
    "layers[5].angle_deg": 14.7,
}


@pytest.mark.parametrize("overrides", [{}, AN1_VARIANT], ids=["an1", "an1_variant"])
def test_the_edge_strips_rule_has_converged(overrides: dict, monkeypatch) -> None:
    """The edge strips of the Gauss rule (``levels.strip_points``: 14 and 17 points here)
    against twice as many points, at AN1's 10x13: the frequencies to 1e-7 and the flutter
    q to 2e-6. With the 10 points used until the eleventh session the errors were 2e-5
    and 2.9e-4, which ``test_automatic_gauss_rule_has_converged`` could not see: it
    refines the rule between the strips."""
    import mdo.structure.model as model_module
    from mdo.aeroelastic.analysis import analyse_flutter

    problem = load_problem(PROBLEMS / "an1.toml", {**overrides, "ritz.terms": 130})
    ritz = problem.aircraft.ritz
    rule = levels.strip_points(
        problem.aircraft.planform, ritz.edge_layers, ritz.edge_strips, ritz.degrees[0]
    )
    assert rule == (14, 17)
    out = []
    for points in (rule, tuple(2 * n for n in rule)):
        monkeypatch.setattr(model_module, "strip_points", lambda *_, points=points: points)
        model = build_structural_model(problem.aircraft, problem.flight)
        modes = free_vibration(model)
        out.append((modes.frequencies_hz[modes.rigid :][:8], analyse_flutter(model).q_flutter))
    (f, q), (f_fine, q_fine) = out
    assert np.max(np.abs(f / f_fine - 1.0)) < 1e-7
    assert abs(q / q_fine - 1.0) < 2e-6


def test_strip_points_follow_the_thinnest_layer_and_the_degree() -> None:
    """OR1's strips are as wide as they were made for (STRIP_LAYERS decay lengths of
    their layer) and its first level's degrees are low: EDGE_POINTS. The swept tapered
    plate's chordwise strip is 24 decay lengths of its thinnest layer (13 points); the
    off-axis square at degree 24 gets ceil(24 / 2) + 3 = 15."""
    for name, terms, rule in (
        ("or1.toml", None, (10, 10)),
        ("checks/ge_swept_tapered.toml", None, (13, 10)),
        ("checks/square_offaxis.toml", 576, (15, 15)),
    ):
        overrides = {} if terms is None else {"ritz.terms": terms}
        aircraft = load_problem(PROBLEMS / name, overrides).aircraft
        ritz = aircraft.ritz
        points = levels.strip_points(
            aircraft.planform, ritz.edge_layers, ritz.edge_strips, ritz.degrees[0]
        )
        assert points == rule, name


def test_tensor_degrees_follow_the_planform() -> None:
    """A 5:1 strip gets more spanwise than chordwise functions, a square the same."""
    strip = load_problem(PROBLEMS / "checks/steel_strip.toml").aircraft.planform
    square = load_problem(PROBLEMS / "checks/square_offaxis.toml").aircraft.planform
    p, q = levels.tensor_degrees(strip, 4)
    assert (p, q) == (4, 11)
    assert levels.tensor_degrees(square, 8) == (8, 8)
    wide = dataclasses.replace(strip, semi_span=strip.root_chord / 5)
    assert levels.tensor_degrees(wide, 4) == (11, 4)
