"""Independent checks of the lamina stiffnesses, Eqs. (5)-(8) of Meirovitch & Seitz.

The reference values are built here from first principles and never from
``mdo.structure.materials``:

* Q of Eq. (6) is written out from the engineering constants, and checked
  against the inverse of the (symmetric) compliance matrix;
* Qbar is built from the paper's matrix form T^-1 Q T^-T, Eq. (8b), with T of
  Eq. (8a) written out below, and, by a second route, from the strain-energy
  density 1/2 sigma.eps, computed in material axes after rotating a random
  strain tensor with the 3x3 rotation matrix.

Component order of 5-vectors: plate axes [x, y, yz, xz, xy], material axes
[1, 2, 23, 13, 12], as in Eqs. (5) and (8c-f).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mdo.structure.materials import Material, transformed_stiffness

#: Graphite epoxy, Table 3 (psi; weight density lb/in^3 divided by g in in/s^2).
GE = Material("GE", 2.1e7, 1.7e6, 0.21, 6.5e5, 6.5e5, 6.5e5, 0.054 / 386.088)
#: Low-stiffness core, Table 3.
CORE = Material("C", 100.0, 100.0, 0.3, 30.0, 30.0, 30.0, 0.00116 / 386.088)
#: A made-up orthotropic lamina with three distinct shear moduli, so that the
#: 44/55 swap and the 45 coupling are not trivially satisfied.
GENERIC = Material("X", 1.8e11, 1.1e10, 0.28, 6.0e9, 4.5e9, 3.2e9, 1600.0)

MATERIALS = [GE, CORE, GENERIC]

#: Index of each Qbar key in the 5x5 plate-axes matrix [x, y, yz, xz, xy].
PLATE_INDEX = {"1": 0, "2": 1, "4": 2, "5": 3, "6": 4}
#: Keys that transformed_stiffness returns (the others vanish by Eq. 8).
QBAR_KEYS = ("11", "12", "22", "16", "26", "66", "44", "45", "55")


def q_matrix_eq6(mat: Material) -> np.ndarray:
    """Reduced stiffness Q of Eqs. (5)-(6) as a 5x5 matrix in [1, 2, 23, 13, 12].

    Parameters
    ----------
    mat : Material
        Lamina constants (only E1, E2, nu12, G12, G13, G23 are used).

    Returns
    -------
    np.ndarray
        Q with engineering shear strains, shape (5, 5).
    """
    nu21 = mat.nu12 * mat.E2 / mat.E1
    den = 1.0 - mat.nu12 * nu21
    q = np.zeros((5, 5))
    q[0, 0] = mat.E1 / den
    q[1, 1] = mat.E2 / den
    q[0, 1] = q[1, 0] = mat.nu12 * mat.E2 / den
    q[2, 2] = mat.G23
    q[3, 3] = mat.G13
    q[4, 4] = mat.G12
    return q


def t_matrix_eq8a(theta: float) -> np.ndarray:
    """Stress transformation T of Eq. (8a): sigma'' (material) = T sigma' (plate).

    Rows are [1, 2, 23, 13, 12], columns [x, y, yz, xz, xy]; it maps tensor
    components, so it also maps the half-engineering strain vectors of
    Eqs. (8e)-(8f).

    Parameters
    ----------
    theta : float
        Angle from the plate x axis to the material axis 1 [rad].

    Returns
    -------
    np.ndarray
        Shape (5, 5).
    """
    c, s = math.cos(theta), math.sin(theta)
    s2, c2 = math.sin(2.0 * theta), math.cos(2.0 * theta)
    return np.array(
        [
            [c * c, s * s, 0.0, 0.0, s2],
            [s * s, c * c, 0.0, 0.0, -s2],
            [0.0, 0.0, c, -s, 0.0],
            [0.0, 0.0, s, c, 0.0],
            [-0.5 * s2, 0.5 * s2, 0.0, 0.0, c2],
        ]
    )


def qbar_matrix(mat: Material, theta: float) -> np.ndarray:
    """Qbar of ``mdo.structure.materials.transformed_stiffness`` as a symmetric 5x5 matrix.

    Parameters
    ----------
    mat : Material
        Lamina.
    theta : float
        Angle from x to the fibre axis 1 [rad].

    Returns
    -------
    np.ndarray
        Qbar in plate axes [x, y, yz, xz, xy]; entries not returned by the
        code (in-plane/transverse couplings) are zero.
    """
    qbar = transformed_stiffness(mat, theta)
    assert set(qbar) == set(QBAR_KEYS)
    out = np.zeros((5, 5))
    for key in QBAR_KEYS:
        i, j = PLATE_INDEX[key[0]], PLATE_INDEX[key[1]]
        out[i, j] = out[j, i] = float(qbar[key])
    return out


def engineering_to_tensor(eps: np.ndarray) -> np.ndarray:
    """3x3 strain tensor from engineering strains [e_x, e_y, g_yz, g_xz, g_xy] (e_z = 0).

    Parameters
    ----------
    eps : np.ndarray
        Engineering strains, shape (5,).

    Returns
    -------
    np.ndarray
        Symmetric tensor, shape (3, 3).
    """
    ex, ey, gyz, gxz, gxy = eps
    return np.array(
        [
            [ex, 0.5 * gxy, 0.5 * gxz],
            [0.5 * gxy, ey, 0.5 * gyz],
            [0.5 * gxz, 0.5 * gyz, 0.0],
        ]
    )


def strains_in_material_axes(eps_plate: np.ndarray, theta: float) -> np.ndarray:
    """Rotate engineering strains from plate to material axes through the strain tensor.

    Parameters
    ----------
    eps_plate : np.ndarray
        [e_x, e_y, g_yz, g_xz, g_xy].
    theta : float
        Angle from x to axis 1, counter-clockwise about +z [rad].

    Returns
    -------
    np.ndarray
        [e_1, e_2, g_23, g_13, g_12] (engineering shear strains).
    """
    c, s = math.cos(theta), math.sin(theta)
    rows = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # e_1, e_2, e_3 in xyz
    e = rows @ engineering_to_tensor(eps_plate) @ rows.T
    return np.array([e[0, 0], e[1, 1], 2.0 * e[1, 2], 2.0 * e[0, 2], 2.0 * e[0, 1]])


ANGLES_DEG = [0.0, 17.0, -38.0, 45.0, 90.0, 123.4, -161.0, 250.0]
ANGLES = pytest.mark.parametrize(
    "theta", [math.radians(a) for a in ANGLES_DEG], ids=[f"{a:g}deg" for a in ANGLES_DEG]
)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.name)
@ANGLES
def test_qbar_equals_matrix_form_eq8b(mat: Material, theta: float) -> None:
    """Explicit Qbar equals T^-1 Q T^-T of Eq. (8b), T from Eq. (8a)."""
    T = t_matrix_eq8a(theta)
    Tinv = np.linalg.inv(T)
    reference = Tinv @ q_matrix_eq6(mat) @ Tinv.T
    got = qbar_matrix(mat, theta)
    scale = np.abs(reference).max()
    np.testing.assert_allclose(got, reference, rtol=0.0, atol=1e-13 * scale)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.name)
@ANGLES
def test_qbar_preserves_strain_energy_density(mat: Material, theta: float) -> None:
    """1/2 eps^T Qbar eps in plate axes equals 1/2 eps''^T Q eps'' in material axes.

    The quadratic form of random engineering strains fixes the symmetric Qbar,
    so the matrix rebuilt from the material-axes energy must equal Qbar too.
    """
    rng = np.random.default_rng(1234)
    q = q_matrix_eq6(mat)
    qbar = qbar_matrix(mat, theta)
    for eps in rng.standard_normal((20, 5)):
        eps_mat = strains_in_material_axes(eps, theta)
        u_material = 0.5 * eps_mat @ q @ eps_mat
        u_plate = 0.5 * eps @ qbar @ eps
        assert u_plate == pytest.approx(u_material, rel=1e-12)
    # Qbar = Te^T Q Te, Te the engineering-strain rotation (columns: unit strains).
    Te = np.column_stack([strains_in_material_axes(e, theta) for e in np.eye(5)])
    np.testing.assert_allclose(qbar, Te.T @ q @ Te, rtol=0.0, atol=1e-13 * np.abs(q).max())


@ANGLES
def test_stress_rotation_eq7a(theta: float) -> None:
    """sigma' = T^-1 sigma'' (Eq. 7a) with T of Eq. (8a) is the tensor rotation of stress."""
    rng = np.random.default_rng(7)
    c, s = math.cos(theta), math.sin(theta)
    rows = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    for sig5 in rng.standard_normal((5, 5)):
        sx, sy, tyz, txz, txy = sig5
        sig = np.array([[sx, txy, txz], [txy, sy, tyz], [txz, tyz, 0.0]])
        m = rows @ sig @ rows.T
        sig_mat = np.array([m[0, 0], m[1, 1], m[1, 2], m[0, 2], m[0, 1]])
        np.testing.assert_allclose(t_matrix_eq8a(theta) @ sig5, sig_mat, atol=1e-14)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.name)
def test_qbar_at_zero_is_q_eq6(mat: Material) -> None:
    """At theta = 0 Qbar is Q of Eq. (6); Material.Q() is Eq. (6) too."""
    q = q_matrix_eq6(mat)
    np.testing.assert_allclose(qbar_matrix(mat, 0.0), q, rtol=1e-15, atol=0.0)
    got = mat.Q()
    for key, (i, j) in {
        "11": (0, 0),
        "12": (0, 1),
        "22": (1, 1),
        "44": (2, 2),
        "55": (3, 3),
        "66": (4, 4),
    }.items():
        assert got[key] == pytest.approx(q[i, j], rel=1e-15)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.name)
@pytest.mark.parametrize("quarter", [1, -1, 3])
def test_qbar_at_ninety_degrees_swaps(mat: Material, quarter: int) -> None:
    """At theta = +-90 deg the 11/22 and 44/55 entries swap; 12, 66 stay, couplings vanish."""
    q = mat.Q()
    qbar = transformed_stiffness(mat, quarter * 0.5 * math.pi)
    tol = 1e-12 * q["11"]
    assert qbar["11"] == pytest.approx(q["22"], abs=tol)
    assert qbar["22"] == pytest.approx(q["11"], abs=tol)
    assert qbar["12"] == pytest.approx(q["12"], abs=tol)
    assert qbar["66"] == pytest.approx(q["66"], abs=tol)
    assert qbar["44"] == pytest.approx(q["55"], abs=tol)
    assert qbar["55"] == pytest.approx(q["44"], abs=tol)
    for key in ("16", "26", "45"):
        assert abs(qbar[key]) < tol


def test_qbar_swap_is_not_trivial_for_generic() -> None:
    """The 90-degree check can fail: the generic lamina has distinct 11/22 and 44/55."""
    q = GENERIC.Q()
    assert abs(q["11"] - q["22"]) > 0.5 * q["11"]
    assert abs(q["44"] - q["55"]) > 0.1 * q["44"]


def test_qbar_positive_definite_ge() -> None:
    """Qbar of graphite epoxy (Table 3) is positive definite at every angle."""
    for theta in np.linspace(-math.pi, math.pi, 73):
        qbar = qbar_matrix(GE, theta)
        eig = np.linalg.eigvalsh(qbar)
        assert eig.min() > 0.0
        # Tsai-Pagano invariants of the in-plane block do not depend on theta.
        q = GE.Q()
        inv1 = qbar[0, 0] + qbar[1, 1] + 2.0 * qbar[0, 1]
        inv2 = qbar[4, 4] - qbar[0, 1]
        assert inv1 == pytest.approx(q["11"] + q["22"] + 2.0 * q["12"], rel=1e-13)
        assert inv2 == pytest.approx(q["66"] - q["12"], rel=1e-12)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.name)
def test_nu21_reciprocity(mat: Material) -> None:
    """nu21 / E2 = nu12 / E1, so the compliance is symmetric and inverts to Q of Eq. (6)."""
    assert mat.nu21 / mat.E2 == pytest.approx(mat.nu12 / mat.E1, rel=1e-15)
    compliance = np.array([[1.0 / mat.E1, -mat.nu21 / mat.E2], [-mat.nu12 / mat.E1, 1.0 / mat.E2]])
    np.testing.assert_allclose(compliance, compliance.T, rtol=1e-15)
    q = mat.Q()
    np.testing.assert_allclose(
        np.linalg.inv(compliance), [[q["11"], q["12"]], [q["12"], q["22"]]], rtol=1e-12
    )


def test_nu21_matches_table3() -> None:
    """Table 3 lists nu21 = 0.017 for GE and 0.3 for the core (to the printed digits)."""
    assert GE.nu21 == pytest.approx(0.017, abs=5e-4)
    assert CORE.nu21 == pytest.approx(0.3, rel=1e-15)
