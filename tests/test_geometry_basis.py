"""Planform, Table 1 selection order, trial functions and the thickness fields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mdo.structure.basis import evaluate_basis, families, selection_order
from mdo.structure.laminate import ThicknessField, bernstein_1d, plane_control_values
from mdo.structure.planform import Planform
from mdo.structure.quadrature import trapezoid_quadrature

TABLE_1 = [  # rows k = 1..7, columns l = 1..7 (Table 1 of the paper)
    [1, 3, 6, 10, 15, 21, 28],
    [2, 5, 9, 14, 20, 27],
    [4, 8, 13, 19, 26],
    [7, 12, 18, 25],
    [11, 17, 24],
    [16, 23],
    [22],
]


def test_selection_order_reproduces_table_1() -> None:
    order = selection_order(28)
    for k, row in enumerate(TABLE_1, start=1):
        for lf, f in enumerate(row, start=1):
            assert order[f - 1] == (k, lf)


def test_paper_planform_pl2_is_a_square_and_an1_sweeps() -> None:
    pl2 = Planform.from_paper(20000.0, 2.0, 1.0, 0.0)
    assert pl2.root_chord == pytest.approx(100.0)
    assert pl2.semi_span == pytest.approx(100.0)
    an1 = Planform.from_paper(40320.0, 3.0, 1.0 / 3.0, math.radians(-20.0))
    assert 2.0 * an1.area == pytest.approx(40320.0)
    assert an1.aspect_ratio == pytest.approx(3.0)
    assert an1.taper_ratio == pytest.approx(1.0 / 3.0)
    assert math.degrees(an1.midchord_sweep) == pytest.approx(-20.0)
    # edges: LE and TE slopes straddle the midchord slope by (c_t - r) / (2 s)
    half = (an1.tip_chord - an1.root_chord) / (2.0 * an1.semi_span)
    assert an1.tan_le == pytest.approx(math.tan(an1.midchord_sweep) - half)
    assert an1.tan_te == pytest.approx(math.tan(an1.midchord_sweep) + half)


def test_quadrature_integrates_area_and_moments() -> None:
    pf = Planform(3.0, 1.0, 4.0, math.radians(25.0))
    q = trapezoid_quadrature(pf, 6, 6)
    assert q.weight.sum() == pytest.approx(pf.area, rel=1e-13)
    # centroid x of a trapezoid by decomposition into LE triangle strips: exact formula
    r, ct, s, t = pf.root_chord, pf.tip_chord, pf.semi_span, pf.tan_le
    x_c = (r * r + r * ct + ct * ct + s * t * (r + 2.0 * ct)) / (3.0 * (r + ct))
    assert (q.weight * q.x).sum() / pf.area == pytest.approx(x_c, rel=1e-12)


def _inverse_map(pf: Planform, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    eta = y / pf.semi_span
    return (x - pf.leading_edge(eta)) / pf.chord(eta), eta


@pytest.mark.parametrize("basis", ["qcf", "legendre"])
def test_basis_derivatives_match_finite_differences(basis: str) -> None:
    pf = Planform(3.0, 1.2, 4.0, math.radians(30.0))
    rng = np.random.default_rng(0)
    xi, eta = rng.uniform(0.1, 0.9, 7), rng.uniform(0.1, 0.9, 7)
    x, y = pf.to_physical(xi, eta)
    bv = evaluate_basis(pf, basis, 20, xi, eta)
    h = 1e-6
    for dx, dy, ref in ((h, 0.0, bv.phi_x), (0.0, h, bv.phi_y)):
        plus = evaluate_basis(pf, basis, 20, *_inverse_map(pf, x + dx, y + dy)).phi
        minus = evaluate_basis(pf, basis, 20, *_inverse_map(pf, x - dx, y - dy)).phi
        np.testing.assert_allclose((plus - minus) / (2 * h), ref, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("basis", ["qcf", "legendre"])
def test_every_trial_function_vanishes_at_the_root(basis: str) -> None:
    pf = Planform(3.0, 1.2, 4.0, math.radians(-20.0))
    xi = np.linspace(0.0, 1.0, 9)
    assert np.all(evaluate_basis(pf, basis, 30, xi, np.zeros_like(xi)).phi == 0.0)


def test_qcf_with_six_terms_is_eq_42() -> None:
    """Eq. (42): the n = 6 series on a rectangular planform (x / r = xi)."""
    pf = Planform(2.0, 2.0, 5.0, 0.0)
    xi, eta = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 5))
    xi, eta = xi.ravel(), eta.ravel()
    x, y = pf.to_physical(xi, eta)
    r, s = pf.root_chord, pf.semi_span
    expected = np.column_stack(
        [
            y / s * np.sin(math.pi * y / (2 * s)),
            x * y / (r * s) * np.sin(math.pi * y / (2 * s)),
            y / s * np.sin(3 * math.pi * y / (2 * s)),
            (y / s) ** 2,
            x / r * (y / s) ** 2,
            (y / s) ** 2.5,
        ]
    )
    assert families("qcf", 6)[3:] == [("power", 1, 1), ("power", 2, 1), ("power", 1, 2)]
    np.testing.assert_allclose(evaluate_basis(pf, "qcf", 6, xi, eta).phi, expected, atol=1e-14)


def test_plane_thickness_is_exactly_bilinear_bernstein() -> None:
    pf = Planform(174.0, 58.0, 174.0, math.radians(18.0))
    ctrl = plane_control_values(pf, 3.284, 0.682, 1.006)
    field = ThicknessField(1, 1)
    rng = np.random.default_rng(1)
    xi, eta = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50)
    x, y = pf.to_physical(xi, eta)
    b = (0.682 - 3.284) / pf.root_chord
    c = (1.006 - 3.284 - b * pf.leading_edge(1.0)) / pf.semi_span
    np.testing.assert_allclose(
        field.basis(xi, eta) @ ctrl.ravel(), 3.284 + b * x + c * y, rtol=1e-12
    )


def test_bernstein_partition_of_unity_and_bounds() -> None:
    u = np.linspace(0, 1, 11)
    B = bernstein_1d(4, u)
    np.testing.assert_allclose(B.sum(axis=1), 1.0)
    assert np.all(B >= 0.0)
    field = ThicknessField(3, 2)
    rng = np.random.default_rng(2)
    ctrl = rng.uniform(0.02, 0.3, field.size)
    t = field.basis(rng.uniform(0, 1, 200), rng.uniform(0, 1, 200)) @ ctrl
    assert t.min() >= ctrl.min() and t.max() <= ctrl.max()
