"""Independent checks of the assembled M, K and K_c against the energies of the paper.

The references below are direct quadratures of the kinetic energy, Eq. (3), and
of the strain energy, Eq. (11), written here without ``mdo.structure.assembly``,
``mdo.structure.laminate``, ``mdo.structure.materials`` or ``mdo.structure.quadrature``:

* own Gauss rule on the unit square, mapped to the trapezoid with formulas
  written here (x = LE(y) + xi c(y), dx dy = s c(y) dxi deta);
* own Bernstein evaluation of the thickness control values taken from p;
* own ply-angle conversion, from the direction of the midchord line;
* own Qbar, by rotating the strain tensor (Eqs. 5-8);
* Eq. (11) literally: layers j = -k..k of both halves, with the
  (1/3)(z_j^3 - z_{j-1}^3) bending and (z_j - z_{j-1}) shear factors.

Only the trial functions come from ``mdo.structure.basis`` (``evaluate_basis`` for the
legendre and qcf bases; for the tensor basis the values of w, psi_x, psi_y from
``trial_space``, with the rotation derivatives taken here by central
differences in physical coordinates, so its analytic second derivatives of w and
the shear-split strains are checked too), at the own points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import PROBLEMS

from mdo.problem import load_problem
from mdo.structure.aircraft import Aircraft
from mdo.structure.basis import evaluate_basis, trial_space
from mdo.structure.materials import Material
from mdo.structure.model import build_structural_model
from mdo.structure.planform import Planform

#: Gauss order of both the model and the independent quadrature.
ORDER = 30

#: A 3 x 4 (eta x xi) Bernstein thickness field for the outer layer of the
#: variant wing: degree 3 chordwise, 2 spanwise, far from a plane.
BERNSTEIN_OUTER = [[0.07, 0.03, 0.09, 0.05], [0.04, 0.08, 0.02, 0.06], [0.05, 0.02, 0.04, 0.03]]

#: Problem variants. The shipped files use the Legendre basis; "an1_qcf" uses the
#: paper's quasi-comparison functions. "an1_fwd20_bernstein_kappa" sweeps AN1
#: forward by 20 deg, gives two layers non-planar Bernstein thickness fields, a
#: shear correction factor other than 1 and graphite epoxy distinct transverse
#: shear moduli (Table 3 has G13 = G23, which would hide any error in the
#: 44/45/55 terms).
LEGENDRE = {"ritz.basis": "legendre", "ritz.terms": 20}
TENSOR = {"ritz.basis": "tensor", "ritz.terms": 30, "ritz.edge_layers": False}
CASES = {
    "an1": LEGENDRE,
    "an1_qcf": {"ritz.basis": "qcf", "ritz.terms": 20},
    "an1_tensor": TENSOR,
    "an1_fwd20_bernstein_kappa": {
        **LEGENDRE,
        "planform.midchord_sweep_deg": -20.0,
        "layers[5].thickness": {"bernstein": BERNSTEIN_OUTER},
        "layers[1].thickness": {"bernstein": [[3.0, 1.0], [2.0, 0.5], [1.2, 0.4]]},
        "shear_correction": 5.0 / 6.0,
        "materials.GE.G23": 4.0e5,  # G13 != G23: Qbar_45 and A_45 non-zero
    },
    "an1_fwd20_bernstein_tensor": {
        **TENSOR,
        "planform.midchord_sweep_deg": -20.0,
        "layers[5].thickness": {"bernstein": BERNSTEIN_OUTER},
        "layers[1].thickness": {"bernstein": [[3.0, 1.0], [2.0, 0.5], [1.2, 0.4]]},
        "shear_correction": 5.0 / 6.0,
        "materials.GE.G23": 4.0e5,
    },
    "is1": LEGENDRE,
    "is1_tensor": TENSOR,
    "pl1_clamped": LEGENDRE,
    "pl1_tensor": TENSOR,
}
FILES = {
    "an1": "an1.toml",
    "an1_qcf": "an1.toml",
    "an1_tensor": "an1.toml",
    "an1_fwd20_bernstein_tensor": "an1.toml",
    "is1_tensor": "is1.toml",
    "pl1_tensor": "pl1.toml",
    "an1_fwd20_bernstein_kappa": "an1.toml",
    "is1": "is1.toml",
    "pl1_clamped": "pl1.toml",
}


# ---------------------------------------------------------------------------
# independent ingredients
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Points:
    """Own quadrature points on the wing.

    Attributes
    ----------
    xi, eta : np.ndarray
        Mapped coordinates in [0, 1].
    x, y : np.ndarray
        Physical coordinates [length].
    weight : np.ndarray
        dx dy weights, w_xi w_eta s c(y) [length^2].
    """

    xi: np.ndarray
    eta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    weight: np.ndarray


def own_points(pf: Planform, order: int) -> Points:
    """Tensor Gauss-Legendre rule of ``order`` x ``order`` points mapped to the trapezoid.

    Parameters
    ----------
    pf : Planform
        Only the defining attributes root_chord, tip_chord, semi_span, le_sweep are used.
    order : int
        Points per direction.

    Returns
    -------
    Points
        The rule; its weights integrate f(x, y) dx dy over the wing.
    """
    u, wu = np.polynomial.legendre.leggauss(order)
    u, wu = 0.5 * (u + 1.0), 0.5 * wu
    xi, eta = (a.ravel() for a in np.meshgrid(u, u, indexing="xy"))
    w = np.outer(wu, wu).ravel()
    s, r, ct = pf.semi_span, pf.root_chord, pf.tip_chord
    chord = r + (ct - r) * eta
    x = s * eta * math.tan(pf.le_sweep) + xi * chord
    return Points(xi, eta, x, s * eta, w * s * chord)


def bernstein_field(control: np.ndarray, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Tensor Bernstein polynomial with control[i_eta, i_xi] at the points.

    Parameters
    ----------
    control : np.ndarray
        Control values, rows along the span (root first), columns along the chord.
    xi, eta : np.ndarray
        Points in the unit square.

    Returns
    -------
    np.ndarray
        Field values at the points.
    """
    ne, nx = control.shape[0] - 1, control.shape[1] - 1
    total = np.zeros_like(xi)
    for i in range(ne + 1):
        be = math.comb(ne, i) * eta**i * (1.0 - eta) ** (ne - i)
        for k in range(nx + 1):
            bx = math.comb(nx, k) * xi**k * (1.0 - xi) ** (nx - k)
            total += control[i, k] * be * bx
    return total


def split_parameters(aircraft: Aircraft, p: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Thickness control arrays and ply angles of each layer from p.

    Parameters
    ----------
    aircraft : Aircraft
        Supplies the number of layers and their control-array shapes.
    p : np.ndarray
        Control values layer by layer (row-major), then one ply angle per layer.

    Returns
    -------
    controls : list of np.ndarray
        One (degree_eta + 1, degree_xi + 1) array per layer [length].
    angles : np.ndarray
        Ply angles from the midchord line, positive aft [rad].
    """
    controls, at = [], 0
    for layer in aircraft.layers:
        shape = layer.control.shape
        size = shape[0] * shape[1]
        controls.append(np.asarray(p[at : at + size], dtype=float).reshape(shape))
        at += size
    angles = np.asarray(p[at:], dtype=float)
    assert len(angles) == len(aircraft.layers)
    return controls, angles


def fibre_angle(pf: Planform, ply_angle: float) -> float:
    """Angle from x to the fibre axis 1 of a ply at ``ply_angle`` aft of the midchord line.

    Parameters
    ----------
    pf : Planform
        The wing; the midchord line joins the root and tip mid-chord points.
    ply_angle : float
        Positive when the outboard end of the fibre is turned aft (+x) [rad].

    Returns
    -------
    float
        theta of Eq. (8) [rad].
    """
    s = pf.semi_span
    x_root_mid = 0.5 * pf.root_chord
    x_tip_mid = s * math.tan(pf.le_sweep) + 0.5 * pf.tip_chord
    midchord = math.atan2(s, x_tip_mid - x_root_mid)
    return midchord - ply_angle  # turning the outboard end towards +x lowers the angle


def qbar_plate(mat: Material, theta: float) -> np.ndarray:
    """Qbar (engineering strains, [x, y, yz, xz, xy]) from the strain-energy invariance.

    Parameters
    ----------
    mat : Material
        Lamina engineering constants.
    theta : float
        Angle from x to the fibre axis 1 [rad].

    Returns
    -------
    np.ndarray
        Te^T Q Te with Q of Eq. (6) and Te the engineering-strain rotation.
    """
    nu21 = mat.nu12 * mat.E2 / mat.E1
    den = 1.0 - mat.nu12 * nu21
    q = np.diag([mat.E1 / den, mat.E2 / den, mat.G23, mat.G13, mat.G12])
    q[0, 1] = q[1, 0] = mat.nu12 * mat.E2 / den
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    te = np.zeros((5, 5))
    for col, (i, j) in enumerate([(0, 0), (1, 1), (1, 2), (0, 2), (0, 1)]):
        eps = np.zeros((3, 3))
        eps[i, j] = eps[j, i] = 1.0 if i == j else 0.5  # unit engineering strain
        e = rot @ eps @ rot.T
        te[:, col] = [e[0, 0], e[1, 1], 2.0 * e[1, 2], 2.0 * e[0, 2], 2.0 * e[0, 1]]
    return te.T @ q @ te


@dataclass(frozen=True)
class Reference:
    """Independent wing data at the own points.

    Attributes
    ----------
    pts : Points
        Quadrature.
    fields : dict
        ``"w"``, ``"w_x"``, ``"w_y"``, ``"px"``, ``"px_x"``, ``"px_y"``, ``"py"``,
        ``"py_x"``, ``"py_y"``: w, psi_x, psi_y and their x, y derivatives as
        (npts, ndof) matrices over the elastic coordinates of the model.
    n_w : int
        Number of w coordinates (the first ones).
    sizes : list of int
        Sizes of the coordinate groups ([w, psi_x or gamma_x, psi_y or gamma_y]).
    m : np.ndarray
        Mass per unit area incl. non-structural mass [mass/length^2].
    z : list of np.ndarray
        Interface heights z_{-k} < ... < z_k of the full stack, each (npts,).
    qbar : list of np.ndarray
        5x5 Qbar of the layer between z[i] and z[i+1], bottom to top.
    kappa : float
        Shear correction factor.
    """

    pts: Points
    fields: dict[str, np.ndarray]
    n_w: int
    sizes: list[int]
    m: np.ndarray
    z: list[np.ndarray]
    qbar: list[np.ndarray]
    kappa: float


def polynomial_fields(aircraft: Aircraft, pts: Points) -> tuple[dict[str, np.ndarray], list[int]]:
    """legendre / qcf: the same n functions for w, psi_x, psi_y (Eq. 19)."""
    n = aircraft.ritz.terms
    bv = evaluate_basis(aircraft.planform, aircraft.ritz.basis, n, pts.xi, pts.eta)
    zero = np.zeros_like(bv.phi)
    out = {}
    for k, (name, d) in enumerate((("w", ""), ("px", ""), ("py", ""))):
        for suffix, mat in (("", bv.phi), ("_x", bv.phi_x), ("_y", bv.phi_y)):
            blocks = [zero, zero, zero]
            blocks[k] = mat
            out[name + d + suffix] = np.hstack(blocks)
    return out, [n, n, n]


def to_mapped(pf: Planform, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Own inverse of the trapezoid map: (x, y) -> (xi, eta)."""
    eta = y / pf.semi_span
    chord = pf.root_chord + (pf.tip_chord - pf.root_chord) * eta
    return (x - y * math.tan(pf.le_sweep)) / chord, eta


def tensor_fields(aircraft: Aircraft, pts: Points) -> tuple[dict[str, np.ndarray], list[int]]:
    """tensor: values from ``trial_space``; rotation derivatives by central differences."""
    pf, ritz = aircraft.planform, aircraft.ritz

    def at(x: np.ndarray, y: np.ndarray):
        xi, eta = to_mapped(pf, x, y)
        sp = trial_space(pf, ritz.basis, ritz.size, xi, eta, ritz.edge_layers)
        index = {g: i for i, (g, _) in enumerate(sp.groups)}
        sizes = [n for _, n in sp.groups]
        offsets = np.concatenate([[0], np.cumsum(sizes)])

        def full(blocks: dict[str, np.ndarray]) -> np.ndarray:
            out = np.zeros((len(x), offsets[-1]))
            for g, mat in blocks.items():
                out[:, offsets[index[g]] : offsets[index[g] + 1]] = mat
            return out

        w = {
            "w": full({"w": sp.w.phi}),
            "w_x": full({"w": sp.w.phi_x}),
            "w_y": full({"w": sp.w.phi_y}),
        }
        return w, full(sp.rotations["psi_x"]), full(sp.rotations["psi_y"]), sizes

    w, px, py, sizes = at(pts.x, pts.y)
    h = 1e-5 * pf.semi_span
    fields = dict(w, px=px, py=py)
    for axis, (dx, dy) in (("x", (h, 0.0)), ("y", (0.0, h))):
        _, px_p, py_p, _ = at(pts.x + dx, pts.y + dy)
        _, px_m, py_m, _ = at(pts.x - dx, pts.y - dy)
        fields[f"px_{axis}"] = (px_p - px_m) / (2 * h)
        fields[f"py_{axis}"] = (py_p - py_m) / (2 * h)
    return fields, sizes


def reference(aircraft: Aircraft, p: np.ndarray, order: int = ORDER) -> Reference:
    """Build the independent data of ``aircraft`` at parameters p.

    Parameters
    ----------
    aircraft : Aircraft
        The model input.
    p : np.ndarray
        Design parameters (layout of ``mdo.structure.model``).
    order : int
        Gauss points per direction.

    Returns
    -------
    Reference
        Quadrature, basis tables, mass per area and the through-thickness stack.
    """
    pf = aircraft.planform
    pts = own_points(pf, order)
    if aircraft.ritz.basis == "tensor":
        fields, sizes = tensor_fields(aircraft, pts)
    else:
        fields, sizes = polynomial_fields(aircraft, pts)
    controls, angles = split_parameters(aircraft, p)
    t = [bernstein_field(c, pts.xi, pts.eta) for c in controls]  # one side, midplane outward
    mats = [layer.material for layer in aircraft.layers]
    m = sum(2.0 * mat.density * tj for mat, tj in zip(mats, t, strict=True))
    m = m + aircraft.nonstructural_mass_per_area
    upper = [np.zeros_like(pts.xi)]
    for tj in t:
        upper.append(upper[-1] + tj)
    z = [-zj for zj in upper[:0:-1]] + upper  # z_{-k} .. z_0 = 0 .. z_k
    q_half = [qbar_plate(mat, fibre_angle(pf, a)) for mat, a in zip(mats, angles, strict=True)]
    qbar = q_half[::-1] + q_half  # layers bottom to top, mirrored
    assert len(z) == len(qbar) + 1
    return Reference(pts, fields, sizes[0], sizes, m, z, qbar, aircraft.shear_correction)


def strain_energy_eq11(ref: Reference, a: np.ndarray) -> np.ndarray:
    """V of Eq. (11) for elastic coefficients a (columns: cases) of the model's coordinates.

    Parameters
    ----------
    ref : Reference
        Independent wing data.
    a : np.ndarray
        Coefficients, shape (ndof, ncases).

    Returns
    -------
    np.ndarray
        Strain energy of each case, shape (ncases,).
    """
    f = {k: v @ a for k, v in ref.fields.items()}
    # Eq. (4): eps = z [psi_x,x, psi_y,y, psi_x,y + psi_y,x] in-plane, gammas transverse
    bend = {0: f["px_x"], 1: f["py_y"], 4: f["px_y"] + f["py_x"]}
    shear = {2: f["w_y"] + f["py"], 3: f["w_x"] + f["px"]}
    density = np.zeros((len(ref.pts.weight), a.shape[1]))
    for j, qb in enumerate(ref.qbar):
        lo, hi = ref.z[j][:, None], ref.z[j + 1][:, None]
        cube = (hi**3 - lo**3) / 3.0
        lin = hi - lo
        for i, ei in bend.items():
            for k, ek in bend.items():
                density += cube * qb[i, k] * ei * ek
        for i, ei in shear.items():
            for k, ek in shear.items():
                density += ref.kappa * lin * qb[i, k] * ei * ek
        # Qbar has no in-plane/transverse coupling for a rotation about z
        assert np.all(qb[np.ix_([0, 1, 4], [2, 3])] == 0.0)
    return 0.5 * ref.pts.weight @ density


def mass_properties(aircraft: Aircraft, ref: Reference) -> tuple[float, float]:
    """Wing mass and system mass centre x_C from the own quadrature.

    Parameters
    ----------
    aircraft : Aircraft
        Supplies the fuselage.
    ref : Reference
        Independent wing data.

    Returns
    -------
    wing_mass, x_cm : float
        Mass of the one wing and x of fuselage + wing mass centre.
    """
    fus = aircraft.fuselage
    wing = float(ref.pts.weight @ ref.m)
    first = float(ref.pts.weight @ (ref.m * ref.pts.x))
    return wing, (fus.mass * fus.x_cg + first) / (fus.mass + wing)


def kinetic_energy_eq3(
    aircraft: Aircraft, ref: Reference, x_ref: float, rdot: np.ndarray
) -> np.ndarray:
    """T of Eq. (3) about the reference point x_R, for rates [w_R', psi_R', a_w'] (columns).

    Parameters
    ----------
    aircraft : Aircraft
        Supplies the fuselage mass, pitch inertia about its own c.g. and c.g. position.
    ref : Reference
        Independent wing data.
    x_ref : float
        x_R [length].
    rdot : np.ndarray
        Rates, shape (n + 2, ncases) for a free root or (n, ncases) when clamped.

    Returns
    -------
    np.ndarray
        Kinetic energy of each case.
    """
    fus = aircraft.fuselage
    x = ref.pts.x[:, None]
    if fus.boundary == "free":
        wr, pr, aw = rdot[0], rdot[1], rdot[2:]
        t_fus = 0.5 * (fus.mass * (wr + (fus.x_cg - x_ref) * pr) ** 2 + fus.pitch_inertia * pr**2)
        vel = wr[None, :] + (x - x_ref) * pr[None, :] + ref.fields["w"][:, : ref.n_w] @ aw
    else:
        t_fus = np.zeros(rdot.shape[1])
        vel = ref.fields["w"][:, : ref.n_w] @ rdot
    return t_fus + 0.5 * (ref.pts.weight * ref.m) @ vel**2


def block_patterns(sizes: list[int], rng: np.random.Generator, per: int = 2) -> np.ndarray:
    """Random vectors over the three coordinate groups supported on each union of groups.

    Parameters
    ----------
    sizes : list of int
        Sizes of the groups [w, psi_x or gamma_x, psi_y or gamma_y].
    rng : np.random.Generator
        Random source.
    per : int
        Vectors per pattern.

    Returns
    -------
    np.ndarray
        Shape (sum(sizes), 7 per): groups {1}, {2}, {3}, {1,2}, {1,3}, {2,3}, all.
    """
    cols = []
    for mask in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, 1, 1]):
        for _ in range(per):
            v = rng.standard_normal(sum(sizes))
            cols.append(v * np.repeat(mask, sizes))
    return np.column_stack(cols)


# ---------------------------------------------------------------------------
# fixtures
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """A model evaluated at perturbed parameters, with its independent reference."""

    aircraft: Aircraft
    p: np.ndarray
    out: dict
    ref: Reference


@pytest.fixture(scope="module", params=list(CASES))
def case(request: pytest.FixtureRequest) -> Case:
    """Model output at random thicknesses (+-25 %) and ply angles, and the reference."""
    overrides = {"ritz.quadrature": [ORDER, ORDER], **CASES[request.param]}
    aircraft = load_problem(PROBLEMS / FILES[request.param], overrides=overrides).aircraft
    model = build_structural_model(aircraft)
    rng = np.random.default_rng(100 + list(CASES).index(request.param))
    controls, _ = split_parameters(aircraft, model.p0)
    thick = np.concatenate([c.ravel() for c in controls])
    thick = thick * rng.uniform(0.75, 1.25, thick.size)
    angles = rng.uniform(-0.5 * math.pi, 0.5 * math.pi, len(aircraft.layers))
    p = np.concatenate([thick, angles])
    return Case(aircraft, p, model.evaluate(p), reference(aircraft, p))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


# ---------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------


def test_strain_energy_matches_eq11(case: Case) -> None:
    """1/2 q^T K q equals the direct quadrature of Eq. (11) for block-wise random q."""
    free = case.aircraft.fuselage.boundary == "free"
    rng = np.random.default_rng(11)
    a = block_patterns(case.ref.sizes, rng)
    K = case.out["K"]
    if free:
        q = np.vstack([rng.standard_normal((2, a.shape[1])), a])  # rigid part: no strain
        assert np.all(K[:2, :] == 0.0) and np.all(K[:, :2] == 0.0)  # Eq. (23a)
    else:
        q = a
    got = 0.5 * np.einsum("ic,ij,jc->c", q, K, q)
    want = strain_energy_eq11(case.ref, a)
    assert _rel(got, want) < (1e-12 if case.aircraft.ritz.basis != "tensor" else 1e-7)


def test_strain_energy_quadrature_converged(case: Case) -> None:
    """Eq. (11) with a finer own rule (order 40) agrees: K at order 30 is converged."""
    sizes = case.ref.sizes
    a = block_patterns(sizes, np.random.default_rng(12), per=1)
    fine = reference(case.aircraft, case.p, order=40)
    K = case.out["K"][-sum(sizes) :, -sum(sizes) :]
    got = 0.5 * np.einsum("ic,ij,jc->c", a, K, a)
    tol = 1e-10 if case.aircraft.ritz.basis != "tensor" else 1e-7
    assert _rel(got, strain_energy_eq11(fine, a)) < tol


def test_kinetic_energy_matches_eq3(case: Case) -> None:
    """1/2 rdot^T M rdot equals the quadrature of Eq. (3) (fuselage + wing) about x_R."""
    n = case.ref.n_w
    free = case.aircraft.fuselage.boundary == "free"
    rng = np.random.default_rng(13)
    cases = []
    for mask in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, 1, 1]):
        v = rng.standard_normal(n + 2) * np.repeat(mask, [1, 1, n])
        v[1] /= case.aircraft.planform.root_chord  # pitch rate scaled to a comparable speed
        cases.append(v if free else v[2:])
    if not free:
        cases = [c for c in cases if np.any(c)]
    rdot = np.column_stack(cases)
    _, x_cm = mass_properties(case.aircraft, case.ref)
    x_ref = x_cm if case.aircraft.reference_point is None else case.aircraft.reference_point
    M = case.out["M"]
    got = 0.5 * np.einsum("ic,ij,jc->c", rdot, M, rdot)
    want = kinetic_energy_eq3(case.aircraft, case.ref, x_ref, rdot)
    assert _rel(got, want) < 1e-12


def test_mass_properties(case: Case) -> None:
    """wing_mass = integral of m; x_cm = mass-weighted centre; x_R = x_C; Eq. (21a-b, f)."""
    wing, x_cm = mass_properties(case.aircraft, case.ref)
    out = case.out
    assert out["wing_mass"] == pytest.approx(wing, rel=1e-12)
    assert out["x_cm"] == pytest.approx(x_cm, rel=1e-12)
    assert case.aircraft.reference_point is None
    assert out["x_ref"] == pytest.approx(x_cm, rel=1e-12)
    fus = case.aircraft.fuselage
    if fus.boundary != "free":
        return
    M = out["M"]
    w, x, m = case.ref.pts.weight, case.ref.pts.x, case.ref.m
    total = fus.mass + wing
    i_c = fus.pitch_inertia + fus.mass * (fus.x_cg - x_cm) ** 2 + w @ (m * (x - x_cm) ** 2)
    assert M[0, 0] == pytest.approx(total, rel=1e-12)  # M_C, Eq. (21a)
    assert M[1, 1] == pytest.approx(i_c, rel=1e-12)  # I_C, Eq. (21f)
    assert abs(M[0, 1]) < 1e-12 * math.sqrt(M[0, 0] * M[1, 1])  # Eq. (21b) about C


def test_kinetic_energy_about_other_reference_point() -> None:
    """With x_R fixed away from C, T of Eq. (3) still matches and M_12 = first moment."""
    overrides = {"ritz.quadrature": [ORDER, ORDER], "fuselage.reference_point": 25.0}
    aircraft = load_problem(PROBLEMS / "an1.toml", overrides=overrides).aircraft
    model = build_structural_model(aircraft)
    out = model.evaluate()
    ref = reference(aircraft, model.p0)
    assert out["x_ref"] == 25.0
    wing, x_cm = mass_properties(aircraft, ref)
    assert out["x_cm"] == pytest.approx(x_cm, rel=1e-12)
    fus = aircraft.fuselage
    first = fus.mass * (fus.x_cg - 25.0) + ref.pts.weight @ (ref.m * (ref.pts.x - 25.0))
    assert out["M"][0, 1] == pytest.approx(first, rel=1e-12)
    assert first == pytest.approx((fus.mass + wing) * (x_cm - 25.0), rel=1e-12)
    n = ref.n_w
    rdot = np.random.default_rng(5).standard_normal((n + 2, 6))
    rdot[1] /= aircraft.planform.root_chord
    got = 0.5 * np.einsum("ic,ij,jc->c", rdot, out["M"], rdot)
    assert _rel(got, kinetic_energy_eq3(aircraft, ref, 25.0, rdot)) < 1e-12


def test_condensed_stiffness_is_minimum_over_psi(case: Case) -> None:
    """r^T Kc r = min over psi of q^T K q, the minimiser zeroing the psi gradient.

    Both K_c (LU solve in the model) and the least-squares minimum here carry
    rounding of order eps * cond(K_pp): 1e-10 relative for the Legendre basis,
    about 1e-8 for the paper's QCF basis (scaled cond(K_pp) ~ 4e10), so the
    tolerance is max(1e-10, 1e-16 cond).
    """
    n = case.ref.n_w
    K, Kc = case.out["K"], case.out["Kc"]
    nr = Kc.shape[0]
    assert nr == n + (2 if case.aircraft.fuselage.boundary == "free" else 0)
    n_rot = K.shape[0] - nr
    K_rp, K_pp = K[:nr, nr:], K[nr:, nr:]
    d = 1.0 / np.sqrt(np.diag(K_pp))  # Jacobi scaling for the least-squares solve
    rtol = max(1e-10, 1e-16 * np.linalg.cond(K_pp * np.outer(d, d)))
    rng = np.random.default_rng(17)
    for _ in range(5):
        r = rng.standard_normal(nr)
        rhs = -(K_rp.T @ r)
        y, *_ = np.linalg.lstsq(K_pp * np.outer(d, d), d * rhs, rcond=None)
        psi = d * y
        q = np.concatenate([r, psi])
        e_min = q @ K @ q
        grad = K_pp @ psi - rhs
        assert np.linalg.norm(grad) < 1e-8 * np.linalg.norm(rhs)
        assert r @ Kc @ r == pytest.approx(e_min, rel=rtol)
        # any other psi gives more energy
        for scale in (1e-3, 1e-1):
            kick = scale * np.abs(psi).max() * rng.standard_normal(n_rot)
            other = np.concatenate([r, psi + kick])
            assert other @ K @ other > e_min
