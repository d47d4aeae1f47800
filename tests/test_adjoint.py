"""The adjoint design derivatives (``mdo.optimization.adjoint``) and linked +/- angles.

The adjoint damping Jacobian against the complex-step derivatives of every
matrix (``DesignDamping(..., derivatives="complex-step")``, exact to rounding
too) on free aircraft with the mass centre as reference point and the
thickness term of piston theory (OR1, AN1), a fixed reference point and a
clamped wing; against central differences along random directions for several
layer fields and a +theta/-theta pair; the frequency Jacobian; the signed
links of the design space and their input errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import COARSE, PROBLEMS

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.cli import main
from mdo.optimization.optimize import damping_spec
from mdo.optimization.sensitivities import (
    DesignDamping,
    DesignFrequencies,
    MatrixDerivatives,
    elastic_frequencies,
    least_damped,
    root_vectors,
)
from mdo.problem import ProblemError
from mdo.run import prepare

#: Several layer fields and the linked +45/-45 pair of OR1 (layer 3 at +theta, layer 2 at -theta).
LINKED = {
    "design.variables": [
        {"kind": "thickness", "layers": [4], "lower": 0.005, "upper": 0.25, "degree": [2, 2]},
        {"kind": "thickness", "layers": [5], "lower": 0.005, "upper": 0.25, "degree": [2, 2]},
        {"kind": "angle", "layers": [3, -2], "lower": 15.0, "upper": 75.0},
        {"kind": "angle", "layers": [5], "lower": -40.0, "upper": 20.0},
    ]
}


def _damping(job, derivatives: str = "adjoint") -> tuple[DesignDamping, float]:
    model, space = job.model, job.space
    base = analyse_flutter(model, space.p(space.x0))
    spec = damping_spec(model, job.spec, base.omega_1)
    return DesignDamping(model, space, spec, derivatives), base.q_flutter


def _compare_with_complex_step(job, beta_fraction: float) -> float:
    """Largest |adjoint - complex step| over the largest entry, dg/dx and dg/dbeta."""
    adjoint, q_f = _damping(job)
    reference = DesignDamping(adjoint.model, adjoint.space, adjoint.spec, "complex-step")
    x = job.space.x0 + 0.1 * (job.space.upper - job.space.x0) * np.linspace(0, 1, job.space.size)
    beta = beta_fraction * q_f
    g, Jx, Jb = adjoint.values(x, beta, True)
    g_ref, Jx_ref, Jb_ref = reference.values(x, beta, True)
    np.testing.assert_array_equal(g, g_ref)
    return max(
        np.abs(Jx - Jx_ref).max() / np.abs(Jx_ref).max(),
        np.abs(Jb - Jb_ref).max() / np.abs(Jb_ref).max(),
    )


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("or1_tailoring.toml", {}),
        ("or1_tailoring.toml", LINKED),
        ("an1_tailoring.toml", {}),
        ("or1_tailoring.toml", {"fuselage.reference_point": 10.0}),
        ("is1_clamped_divergence.toml", {}),
    ],
    ids=["or1", "or1-linked", "an1", "fixed-reference-point", "clamped"],
)
def test_adjoint_damping_jacobian_equals_the_complex_step(name: str, overrides: dict) -> None:
    """Measured (2026-12-17), at 0.5 and 0.95 of q_F: or1 8.4e-13, 1.8e-13; or1-linked
    1.9e-12, 4.1e-13; an1 1.4e-13, 1.5e-14; fixed reference point 1.9e-12, 1.3e-13;
    clamped 2.2e-13, 6.9e-15. The two paths share the roots and eigenvectors, so only
    rounding separates them."""
    job = prepare(PROBLEMS / name, {**COARSE, **overrides})
    for fraction in (0.5, 0.95):
        assert _compare_with_complex_step(job, fraction) < 1e-10


def test_the_shipped_problems_differentiate_what_the_adjoint_must_handle() -> None:
    """OR1 and AN1 take the mass centre as reference point (x_R moves with the design)
    and the thickness term of piston theory (C/q moves with the thickness slope)."""
    for name in ("or1_tailoring.toml", "an1_tailoring.toml"):
        problem = prepare(PROBLEMS / name, COARSE).problem
        assert problem.aircraft.reference_point is None
        assert problem.flight.thickness_term


def test_linked_damping_jacobian_matches_central_differences() -> None:
    """Two layer fields, the +theta/-theta pair and an angle: J d against a Richardson-
    extrapolated central difference of g along three random directions (unit length in
    scaled variables), at 0.7 of the baseline flutter q.

    Measured (2026-12-17), largest error over the largest entry: 2.3e-8 ... 8.5e-8 at
    h = 1e-3 (the plain central difference: 3e-7 ... 7e-5); 2e-7 ... 4e-7 at 3e-4
    (round-off); at 3e-3 one direction crosses a change of the order of two roots
    (the constraint's kink) and is off by 5e-3.
    """
    job = prepare(PROBLEMS / "or1_tailoring.toml", {**COARSE, **LINKED})
    damping, q_f = _damping(job)
    space = job.space
    x, beta = space.x0, 0.7 * q_f
    _, J, _ = damping.values(x, beta, True)
    rng = np.random.default_rng(5)

    def g(t: float, d: np.ndarray) -> np.ndarray:
        return damping.values(x + t * d, beta, False)[0]

    def richardson(d: np.ndarray, h: float) -> np.ndarray:
        def central(step: float) -> np.ndarray:
            return (g(step, d) - g(-step, d)) / (2 * step)

        return (4.0 * central(h / 2) - central(h)) / 3.0

    for _ in range(3):
        u = rng.standard_normal(space.size)
        d = u / np.linalg.norm(u) * space.scale
        fd = richardson(d, 1e-3)
        assert np.abs(J @ d - fd).max() < 1e-6 * np.abs(fd).max()


def test_adjoint_frequency_jacobian_equals_the_complex_step() -> None:
    """df/dx of the first two elastic frequencies: the adjoint against the symmetric
    eigenvalue derivative applied to the complex-step matrix derivatives."""
    job = prepare(PROBLEMS / "or1_tailoring.toml", {**COARSE, **LINKED})
    model, space = job.model, job.space
    x = space.x0
    f, J = DesignFrequencies(model, space, 2).values(x, True)
    mats = model.evaluate(space.p(x))
    f_ref, J_mat = elastic_frequencies(mats["M"], mats["Kc"], model.rigid, 2, True)
    m2 = mats["M"].size
    dv = MatrixDerivatives(model, space).jacobian(x)[: 2 * m2]  # vec(M), vec(Kc)
    np.testing.assert_array_equal(f, f_ref)
    J_ref = J_mat @ dv
    assert np.abs(J - J_ref).max() < 1e-10 * np.abs(J_ref).max()


def test_a_linked_pair_shares_one_variable_with_opposite_signs() -> None:
    job = prepare(PROBLEMS / "or1_tailoring.toml", {**COARSE, **LINKED})
    space, layout = job.space, job.model.layout
    k = space.names.index("layer3.angle")
    assert space.P[layout.angle[2], k] == 1.0 and space.P[layout.angle[1], k] == -1.0
    assert np.degrees(space.x0[k]) == pytest.approx(45.0)  # signed mean of +45 and -(-45)
    p = space.p(space.x0 + 0.1 * np.eye(space.size)[k])
    assert p[layout.angle[2]] == pytest.approx(-p[layout.angle[1]], rel=1e-15)


def test_the_large_problem_has_a_realistic_design_space() -> None:
    job = prepare(PROBLEMS / "or1_tailoring_large.toml", COARSE)
    assert job.space.size >= 150
    assert (job.space.P == -1.0).sum() == 1  # the +45/-45 pair


@pytest.mark.parametrize(
    "variable, reason",
    [
        ({"kind": "thickness", "layers": [4, -5]}, "for angle variables only"),
        ({"kind": "angle", "layers": [-2, 3]}, "must be positive"),
        ({"kind": "angle", "layers": [3, -3]}, "layer 3 is listed twice"),
        ({"kind": "angle", "layers": [0]}, "numbered from 1"),
        ({"kind": "angle", "layers": [3, -9]}, "layer 9 does not exist"),
    ],
)
def test_bad_links_are_one_line_errors(tmp_path, capsys, variable: dict, reason: str) -> None:
    text = (PROBLEMS / "or1_tailoring.toml").read_text()
    start = text.index("[[design.variables]]")
    end = text.index("[design.damping]")
    layers = ", ".join(str(j) for j in variable["layers"])
    block = (
        f'[[design.variables]]\nkind = "{variable["kind"]}"\nlayers = [{layers}]\n'
        "lower = 0.005\nupper = 0.25\n\n"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text[:start] + block + text[end:])
    with pytest.raises(ProblemError, match=reason) as err:
        prepare(path)
    assert err.value.field == "design.variables[1].layers"
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert lines[0].startswith(f"error: {path}: design.variables[1].layers: ")


#: IS1 with the mass centre further forward and less pitch inertia: its free aircraft
#: diverges statically (a real root through zero, beside the exact climb root).
DIVERGING_IS1 = """
[design]
objective = "min-weight"
q_required = 100.0

[[design.variables]]
kind = "thickness"
layers = [3]
lower = 0.005
upper = 0.2
degree = [1, 1]
"""


def test_a_free_aircraft_diverging_statically_has_exact_damping_gradients(tmp_path) -> None:
    """At its static divergence q the free aircraft has a real root at zero, next to the
    climb root: T(lambda) is nearly singular in the plunge too, and its null vector loses
    the mode (the damping gradient was 4.97 x too small). The state-space vectors
    (``RootVectors`` from ``Aeroelastic.derivative_vectors``) give the adjoint and the
    complex-step Jacobians, which match central differences along three random
    directions (1e-6)."""
    text = (PROBLEMS / "is1.toml").read_text(encoding="utf-8")
    text = text.replace("pitch_inertia = 5.0e7", "pitch_inertia = 2.0e7")
    text = text.replace("cg_root_chord_fraction = -0.25", "cg_root_chord_fraction = -0.2")
    path = tmp_path / "is1_diverging.toml"
    path.write_text(text + DIVERGING_IS1, encoding="utf-8")
    job = prepare(path, {**COARSE, "design.ipopt.print_level": 0})
    space, x = job.space, job.space.x0
    fr = analyse_flutter(job.model, space.p(x))
    static = [c for c in fr.crossings if c.kind == "onset" and abs(c.lam.imag) < 1e-9]
    assert static, f"no static onset in {[(c.q, c.lam) for c in fr.crossings]}"
    q_d = static[0].q
    spec = damping_spec(job.model, job.spec, fr.omega_1)
    spec = type(spec)((1.0,), 2, spec.airspeed, spec.free, spec.omega_ref)
    adjoint = DesignDamping(job.model, space, spec)
    g, J, _ = adjoint.values(x, q_d, True)
    assert abs(g[0]) < 1e-6  # the constrained root is the one at zero
    mats = job.model.evaluate(space.p(x))
    lam = least_damped(spec, *(mats[k] for k in ("M", "Kc", "KA", "H")), q_d)[1][0].lam
    vec = root_vectors(*(mats[k] for k in ("M", "Kc", "KA", "H")), spec.airspeed, q_d, lam)
    assert vec.mass is not None  # the state-space vectors, not T's null vectors
    _, J_cs, _ = DesignDamping(job.model, space, spec, "complex-step").values(x, q_d, True)
    assert J == pytest.approx(J_cs, rel=1e-8, abs=1e-10 * np.abs(J).max())
    rng = np.random.default_rng(5)
    for _ in range(3):
        d = rng.standard_normal(space.size) * space.scale

        def g_along(t: float, d=d) -> np.ndarray:
            return adjoint.values(x + t * d, q_d, False)[0]

        h = 1e-4
        fd = (8 * (g_along(h / 2) - g_along(-h / 2)) - (g_along(h) - g_along(-h))) / (6 * h)
        assert J @ d == pytest.approx(fd, rel=1e-6, abs=1e-6 * np.abs(fd).max())
