"""Independent finite-element cross-check of the Ritz model (pyfe3d Mindlin plate elements).

The wing is meshed with the four-node first-order shear-deformation shell
element ``Quad4`` of pyfe3d (selective integration of Hughes et al., 1977:
2 x 2 Gauss points for bending, one point for transverse shear) on an n x n
grid of the mapped coordinates xi = (x - LE(y)) / c(y), eta = y / s of the
trapezoid. Nothing is shared with the Ritz code: from mdo only the loaded
problem (``mdo.problem.load_problem``) is used, and of it only plain data
fields are read. Thickness fields, laminate stiffness (through pyfe3d's own
laminate routine), mass, rigid-body coupling, piston theory and the flutter
search are all rebuilt here.

Model, matching the assumptions of the Ritz model (docs/conventions.md):

- symmetric laminate, layers listed from the midplane outward, each layer
  thickness (one side) a tensor Bernstein polynomial on the mapped square,
  evaluated at each element's centroid (piecewise constant properties);
- fibre angle from x: theta = 90 deg - Lambda_midchord - phi;
- transverse shear stiffness: the constant-strain A44, A45, A55 times the
  problem's shear correction; no rotatory inertia; mass per area
  m = 2 sum rho_j t_j + m_ns (consistent mass matrix);
- root (y = 0) clamped to the rigid fuselage. For a free fuselage the
  coordinates are r = [w_R, psi_R, elastic], absolute motion
  w = w_R + (x - x_R) psi_R + w_e and r_y = -psi_R + r_y,e (pyfe3d's r_y is
  minus the slope dw/dx), where the elastic part is the clamped-root plate.
  The fuselage adds mass m_f at x_cg and pitch inertia I_f about x_cg;
- piston theory: f = -C (w_x + w_t / U), C = (4 q / M)(1 + (gamma + 1)/2 M
  dt_N/dx), t_N the laminate half-thickness, flow along +x; pyfe3d's
  K_A_beta and K_A_gamma supply -int S^T S_x and int S^T S per element,
  scaled here by C / q at the element centroid;
- M r'' + (q / U) H r' + (K + q K_A) r = 0, reduced to the rigid-body
  coordinates plus the lowest clamped-root plate modes (a Craig-Bampton
  reduction with the two fuselage coordinates as interface); the onset is the
  lowest q > 0 at which a root of the state matrix has a positive real part
  (flutter or divergence), bracketed on a grid and refined with brentq.

pyfe3d switches an element to two-point quadrature of the w-gradient shear
terms when the laminate is thicker than sqrt(element area); on the thick OR1
root that switch happens between meshes and makes the convergence erratic
(q of 105.4, 110.2, 107.8 on 20, 40, 60 elements per side), so the one-point
shear rule is used in every element (``shell_property``). Meshes converge
at O(h^2); ``fe_check`` extrapolates the three finest with the observed order
and reports Roache's grid convergence index as the error estimate.

Every length, force, mass and time is in the unit system of the problem file;
frequencies are in Hz and dynamic pressures in force/length^2.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

from mdo.problem import load_problem

#: Degrees of freedom per pyfe3d node (u, v, w, r_x, r_y, r_z) and the bending ones.
NODE_DOF = 6
W, RX, RY = 2, 3, 4

#: Default meshes (elements per side in mapped coordinates) and reduced-basis size.
DEFAULT_MESHES = (20, 40, 60)
DEFAULT_BASIS_MODES = 60

#: The finest mesh's flutter onset is also computed on this many times the basis modes;
#: the relative change is the modal truncation of the FE q (``FECheck.q_flutter_truncation``).
#: Measured (eleventh session): a random AN1 variant that flutters at 80 Hz, above its
#: sixth mode, moves 0.2 % from 60 to 120 modes; OR1 moves 0.001 % (docs/verification.md).
TRUNCATION_CHECK_FACTOR = 2

#: Safety factor of Roache's grid convergence index.
GCI_SAFETY = 1.25


class FELibraryMissing(ImportError):
    """The optional finite-element library (pyfe3d) is not installed."""


def require_pyfe3d() -> ModuleType:
    """Import pyfe3d or raise ``FELibraryMissing`` with the install command."""
    try:
        import pyfe3d
        import pyfe3d.shellprop_utils  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise FELibraryMissing(
            'the finite-element check needs pyfe3d: pip install -e ".[fe]"'
        ) from exc
    return pyfe3d


# ---------------------------------------------------------------------------
# Geometry and thickness fields (own implementation, from the plain data)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Trapezoid:
    """One wing: root chord on y = 0, tip chord on y = s, both parallel to x.

    Attributes
    ----------
    root_chord, tip_chord, semi_span : float
        r, c_t, s [length].
    le_sweep : float
        Leading-edge sweep [rad], positive aft.
    """

    root_chord: float
    tip_chord: float
    semi_span: float
    le_sweep: float

    @property
    def midchord_sweep(self) -> float:
        """Lambda of the midchord line [rad]: tan = tan LE + (c_t - r) / (2 s)."""
        tan_le = math.tan(self.le_sweep)
        return math.atan(tan_le + 0.5 * (self.tip_chord - self.root_chord) / self.semi_span)

    def chord(self, eta: np.ndarray) -> np.ndarray:
        """c at eta = y / s [length]."""
        return self.root_chord + (self.tip_chord - self.root_chord) * np.asarray(eta)

    def physical(self, xi: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of mapped points [length]: x = y tan LE + xi c(y), y = eta s."""
        y = np.asarray(eta) * self.semi_span
        return y * math.tan(self.le_sweep) + np.asarray(xi) * self.chord(eta), y


def bernstein(degree: int, u: np.ndarray) -> np.ndarray:
    """Bernstein polynomials of one degree at points u, shape (len(u), degree + 1)."""
    u = np.atleast_1d(np.asarray(u, dtype=float))[:, None]
    k = np.arange(degree + 1)[None, :]
    coef = np.array([math.comb(degree, i) for i in range(degree + 1)], dtype=float)[None, :]
    return coef * u**k * (1.0 - u) ** (degree - k)


def bernstein_derivative(degree: int, u: np.ndarray) -> np.ndarray:
    """d/du of the Bernstein polynomials, same shape as ``bernstein``."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    if degree == 0:
        return np.zeros((len(u), 1))
    low = bernstein(degree - 1, u)
    pad = np.zeros((len(u), 1))
    return degree * (np.hstack([pad, low]) - np.hstack([low, pad]))


def thickness_at(control: np.ndarray, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Tensor Bernstein field t(xi, eta) [length]; control rows root->tip, columns LE->TE."""
    control = np.asarray(control, dtype=float)
    be = bernstein(control.shape[0] - 1, eta)
    bx = bernstein(control.shape[1] - 1, xi)
    return np.einsum("pi,ij,pj->p", be, control, bx)


def thickness_dxi(control: np.ndarray, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """dt/dxi at fixed eta [length]."""
    control = np.asarray(control, dtype=float)
    be = bernstein(control.shape[0] - 1, eta)
    dbx = bernstein_derivative(control.shape[1] - 1, xi)
    return np.einsum("pi,ij,pj->p", be, control, dbx)


# ---------------------------------------------------------------------------
# Mesh and laminate properties
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Mesh:
    """Structured quadrilateral mesh of the trapezoid.

    Attributes
    ----------
    nx, ny : int
        Elements chordwise and spanwise.
    xy : np.ndarray
        Node coordinates (x, y), shape (nodes, 2) [length]; node i + (nx + 1) j.
    quads : np.ndarray
        Node numbers of each element, counter-clockwise seen from +z, (elements, 4).
    xi_c, eta_c : np.ndarray
        Mapped coordinates of each element's centroid.
    root : np.ndarray
        Boolean mask of the root nodes (y = 0).
    """

    nx: int
    ny: int
    xy: np.ndarray
    quads: np.ndarray
    xi_c: np.ndarray
    eta_c: np.ndarray
    root: np.ndarray


def trapezoid_mesh(geom: Trapezoid, nx: int, ny: int) -> Mesh:
    """Uniform nx x ny mesh in mapped coordinates (straight chordwise and spanwise lines)."""
    xi, eta = np.meshgrid(np.linspace(0.0, 1.0, nx + 1), np.linspace(0.0, 1.0, ny + 1))
    x, y = geom.physical(xi.ravel(), eta.ravel())
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    n1 = (i + (nx + 1) * j).ravel()
    quads = np.column_stack([n1, n1 + 1, n1 + nx + 2, n1 + nx + 1])
    xi_c, eta_c = ((i + 0.5) / nx).ravel(), ((j + 0.5) / ny).ravel()
    return Mesh(nx, ny, np.column_stack([x, y]), quads, xi_c, eta_c, eta.ravel() == 0.0)


@dataclass(frozen=True)
class ElementData:
    """Laminate data at element centroids.

    Attributes
    ----------
    thickness : np.ndarray
        Layer thicknesses, one side of the midplane, shape (elements, layers) [length].
    dtn_dx : np.ndarray
        Slope of the half-thickness t_N = sum_j t_j along x at fixed y [1].
    """

    thickness: np.ndarray
    dtn_dx: np.ndarray


def _zone_values(layer: Any, xi: np.ndarray, eta: np.ndarray) -> np.ndarray | None:
    """A zoned layer's thickness at points (the value of the zone each lies in), or None
    for a Bernstein layer: the zones are rows of eta and columns of xi between the
    breaks of ``layer.field.grid`` (docs/plies.md), looked up here independently."""
    grid = getattr(layer.field, "grid", None)
    if grid is None:
        return None
    col = np.searchsorted(np.asarray(grid.xi_breaks[1:-1]), xi, side="right")
    row = np.searchsorted(np.asarray(grid.eta_breaks[1:-1]), eta, side="right")
    return np.asarray(layer.control, dtype=float)[row, col]


def element_data(aircraft: Any, geom: Trapezoid, mesh: Mesh) -> ElementData:
    """Layer thicknesses and dt_N/dx at the element centroids (a zoned layer: its zone's
    thickness, no slope)."""
    xi, eta = mesh.xi_c, mesh.eta_c
    zoned = [_zone_values(layer, xi, eta) for layer in aircraft.layers]
    t = np.column_stack(
        [
            thickness_at(layer.control, xi, eta) if z is None else z
            for layer, z in zip(aircraft.layers, zoned, strict=True)
        ]
    )
    dt_dxi = sum(
        thickness_dxi(layer.control, xi, eta)
        for layer, z in zip(aircraft.layers, zoned, strict=True)
        if z is None
    )
    return ElementData(t, dt_dxi / geom.chord(eta))


def fibre_angles_deg(aircraft: Any, geom: Trapezoid) -> list[float]:
    """theta_j = 90 deg - Lambda_midchord - phi_j of each layer, from the x axis [deg]."""
    return [
        math.degrees(0.5 * math.pi - geom.midchord_sweep - layer.angle) for layer in aircraft.layers
    ]


def shell_property(
    aircraft: Any, thetas_deg: Sequence[float], thickness: np.ndarray, fe: ModuleType
) -> Any:
    """pyfe3d ShellProp of the symmetric stack with the Ritz model's assumptions.

    Parameters
    ----------
    aircraft : Aircraft
        Supplies materials, shear correction and non-structural mass per area.
    thetas_deg : sequence of float
        Fibre angles from x of the layers, midplane outward [deg].
    thickness : np.ndarray
        Layer thicknesses (one side) [length].
    fe : module
        pyfe3d.

    Returns
    -------
    ShellProp
        A, D from the plies (B = 0), A44/A45/A55 = kappa times the constant-strain
        values, intrho = 2 sum rho_j t_j + m_ns, no rotatory inertia.
    """
    mats = [layer.material for layer in aircraft.layers]
    half = list(range(len(mats)))
    order = half[::-1] + half  # bottom face to top face
    prop = fe.shellprop_utils.laminated_plate(
        stack=[thetas_deg[k] for k in order],
        plyts=[float(thickness[k]) for k in order],
        laminaprops=[(m.E1, m.E2, m.nu12, m.G12, m.G13, m.G23) for m in (mats[k] for k in order)],
        rhos=[mats[k].density for k in order],
        shear_correction=None,
    )
    kappa = aircraft.shear_correction
    prop.A44, prop.A45, prop.A55 = kappa * prop.A44, kappa * prop.A45, kappa * prop.A55
    prop.intrho = prop.intrho + aircraft.nonstructural_mass_per_area
    prop.intrhoz = 0.0
    prop.intrhoz2 = 0.0  # no rotatory inertia
    # One-point transverse-shear quadrature in every element: pyfe3d switches to
    # its "thick" scheme when h exceeds sqrt(element area), which would change
    # the element formulation with the mesh and spoil the extrapolation. h is
    # read only by that switch.
    prop.h = 0.0
    return prop


# ---------------------------------------------------------------------------
# Assembly
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PlateMatrices:
    """Global sparse matrices over every node's 6 pyfe3d DOF.

    Attributes
    ----------
    K, M : scipy.sparse.csc_matrix
        Stiffness [force/length...] and consistent mass [mass...].
    KA, H : scipy.sparse.csc_matrix
        K_A / q = int (C/q) S^T S_x and H / q = int (C/q) S^T S on w [length, length^2].
    mesh : Mesh
        The mesh.
    """

    K: Any
    M: Any
    KA: Any
    H: Any
    mesh: Mesh


def piston_factor(flight: Any, dtn_dx: np.ndarray) -> np.ndarray:
    """C / q = (4 / M)(1 + (gamma + 1)/2 M dt_N/dx) (the thickness term per the flag) [1]."""
    base = np.full_like(dtn_dx, 4.0 / flight.mach)
    if not flight.thickness_term:
        return base
    return base * (1.0 + 0.5 * (flight.gamma + 1.0) * flight.mach * dtn_dx)


def _sparse_buffers(fe: ModuleType, elements: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Row, column and value arrays of each matrix, one block of entries per element."""
    sizes = fe.Quad4Data()
    per = {
        "K": sizes.KC0_SPARSE_SIZE,
        "M": sizes.M_SPARSE_SIZE,
        "KA": sizes.KA_BETA_SPARSE_SIZE,
        "H": sizes.KA_GAMMA_SPARSE_SIZE,
    }
    return {
        key: (
            np.zeros(elements * size, dtype=fe.INT),
            np.zeros(elements * size, dtype=fe.INT),
            np.zeros(elements * size),
        )
        for key, size in per.items()
    }


def _fill_elements(
    fe: ModuleType,
    mesh: Mesh,
    props: list[Any],
    buffers: dict[str, tuple[np.ndarray, ...]],
) -> None:
    """Let every Quad4 write its K, M, K_A_beta and K_A_gamma entries into the buffers."""
    ncoords = np.zeros(3 * len(mesh.xy))
    ncoords[0::3], ncoords[1::3] = mesh.xy[:, 0], mesh.xy[:, 1]
    sizes = fe.Quad4Data()
    probe = fe.Quad4Probe()
    for e, quad in enumerate(mesh.quads):
        elem = fe.Quad4(probe)
        elem.n1, elem.n2, elem.n3, elem.n4 = (int(k) for k in quad)
        elem.c1, elem.c2, elem.c3, elem.c4 = (NODE_DOF * int(k) for k in quad)
        elem.init_k_KC0 = e * sizes.KC0_SPARSE_SIZE
        elem.init_k_M = e * sizes.M_SPARSE_SIZE
        elem.init_k_KA_beta = e * sizes.KA_BETA_SPARSE_SIZE
        elem.init_k_KA_gamma = e * sizes.KA_GAMMA_SPARSE_SIZE
        elem.update_rotation_matrix(ncoords, 1.0, 0.0, 0.0)  # material direction: global x
        elem.update_probe_xe(ncoords)
        elem.update_KC0(*buffers["K"], props[e])
        elem.update_M(*buffers["M"], props[e])
        elem.update_KA_beta(*buffers["KA"])
        elem.update_KA_gamma(*buffers["H"])


def element_properties(aircraft: Any, geom: Trapezoid, data: ElementData) -> list[Any]:
    """ShellProp of every element (shared between elements of equal layer thicknesses)."""
    fe = require_pyfe3d()
    thetas = fibre_angles_deg(aircraft, geom)
    cache: dict[tuple[float, ...], Any] = {}
    props = []
    for t in data.thickness:
        key = tuple(np.round(t, 14))
        if key not in cache:
            cache[key] = shell_property(aircraft, thetas, t, fe)
        props.append(cache[key])
    return props


def assemble(aircraft: Any, flight: Any | None, n: int) -> PlateMatrices:
    """Assemble K, M and the piston-theory matrices of an n x n mesh.

    Parameters
    ----------
    aircraft : Aircraft
        Loaded problem's aircraft.
    flight : Flight or None
        Flight condition; None gives zero aerodynamic matrices.
    n : int
        Elements per side in mapped coordinates.
    """
    fe = require_pyfe3d()
    p = aircraft.planform
    geom = Trapezoid(p.root_chord, p.tip_chord, p.semi_span, p.le_sweep)
    mesh = trapezoid_mesh(geom, n, n)
    data = element_data(aircraft, geom, mesh)
    buffers = _sparse_buffers(fe, len(mesh.quads))
    _fill_elements(fe, mesh, element_properties(aircraft, geom, data), buffers)
    c_hat = piston_factor(flight, data.dtn_dx) if flight is not None else 0.0 * data.dtn_dx
    # pyfe3d's K_A_beta is -int S^T S_x: K_A / q = -(C/q) K_A_beta; H / q = (C/q) K_A_gamma,
    # with C/q constant over each element (its centroid value)
    for key, sign in (("KA", -1.0), ("H", 1.0)):
        values = buffers[key][2]
        values *= sign * np.repeat(c_hat, len(values) // len(c_hat))
    ndof = NODE_DOF * len(mesh.xy)
    mats = {
        key: scipy.sparse.coo_matrix((v, (r, c)), shape=(ndof, ndof)).tocsc()
        for key, (r, c, v) in buffers.items()
    }
    return PlateMatrices(mats["K"], mats["M"], mats["KA"], mats["H"], mesh)


# ---------------------------------------------------------------------------
# Reduction: rigid-body coordinates plus clamped-root plate modes
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ReducedModel:
    """Dense matrices over r = [w_R, psi_R, eta_1..eta_N] (free) or eta (clamped).

    Attributes
    ----------
    M, K, KA, H : np.ndarray
        Mass, stiffness, K_A / q and H / q.
    free : bool
        Plunge and pitch are coordinates.
    airspeed : float
        U [length/s] (nan without a flight condition).
    x_ref : float
        x_R of the rigid-body coordinates [length] (nan when clamped).
    dofs : int
        Free bending DOF of the plate (w, r_x, r_y of the non-root nodes).
    """

    M: np.ndarray
    K: np.ndarray
    KA: np.ndarray
    H: np.ndarray
    free: bool
    airspeed: float
    x_ref: float
    dofs: int


def bending_dofs(mesh: Mesh) -> np.ndarray:
    """Global indices of w, r_x, r_y of the non-root nodes."""
    nodes = np.flatnonzero(~mesh.root)
    return np.concatenate([NODE_DOF * nodes + k for k in (W, RX, RY)])


def clamped_modes(plate: PlateMatrices, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``count`` modes of the clamped-root plate, M-normalised.

    Returns
    -------
    omega2 : np.ndarray
        Squared circular frequencies [1/s^2].
    phi : np.ndarray
        Mode shapes over every global DOF (zero at the root), shape (ndof, count).
    """
    free = bending_dofs(plate.mesh)  # w of every free node first, then r_x, r_y
    K = plate.K[free][:, free].tocsc()
    n_w = int(np.count_nonzero(~plate.mesh.root))
    M_ww = plate.M[free[:n_w]][:, free[:n_w]].tocsc()
    # The rotations carry no inertia: the eigenproblem is posed on w with the
    # exactly condensed stiffness K_c = K_ww - K_wr K_rr^-1 K_rw, applied and
    # inverted through sparse factorisations (K_c^-1 b = first block of K^-1 [b, 0]).
    K_wr, K_rw = K[:n_w, n_w:], K[n_w:, :n_w]
    lu_rr = scipy.sparse.linalg.splu(K[n_w:, n_w:].tocsc())
    lu = scipy.sparse.linalg.splu(K)
    pad = np.zeros(K.shape[0] - n_w)

    def kc(x: np.ndarray) -> np.ndarray:
        return K[:n_w, :n_w] @ x - K_wr @ lu_rr.solve(K_rw @ x)

    def kc_inv(b: np.ndarray) -> np.ndarray:
        return lu.solve(np.concatenate([np.ravel(b), pad]))[:n_w]

    shape = (n_w, n_w)
    count = min(count, n_w - 2)
    omega2, vec = scipy.sparse.linalg.eigsh(
        scipy.sparse.linalg.LinearOperator(shape, matvec=kc, dtype=float),
        k=count,
        M=M_ww,
        sigma=0.0,
        which="LM",
        OPinv=scipy.sparse.linalg.LinearOperator(shape, matvec=kc_inv, dtype=float),
    )
    order = np.argsort(omega2)
    omega2, vec = omega2[order], vec[:, order]
    vec /= np.sqrt(np.einsum("ij,ij->j", vec, M_ww @ vec))
    rot = -lu_rr.solve(np.asarray(K_rw @ vec))
    phi = np.zeros((plate.K.shape[0], count))
    phi[free] = np.vstack([vec, rot])
    return omega2, phi


def rigid_shapes(mesh: Mesh, x_ref: float, ndof: int) -> np.ndarray:
    """Plunge (w = 1) and pitch (w = x - x_R, r_y = -1) of every node, shape (ndof, 2)."""
    t = np.zeros((ndof, 2))
    idx = NODE_DOF * np.arange(len(mesh.xy))
    t[idx + W, 0] = 1.0
    t[idx + W, 1] = mesh.xy[:, 0] - x_ref
    t[idx + RY, 1] = -1.0
    return t


def mass_centre(aircraft: Any, plate: PlateMatrices) -> float:
    """x of the system mass centre: wing (consistent mass) plus fuselage [length]."""
    ndof = plate.M.shape[0]
    t = rigid_shapes(plate.mesh, 0.0, ndof)
    mw = float(t[:, 0] @ (plate.M @ t[:, 0]))
    sw = float(t[:, 0] @ (plate.M @ t[:, 1]))
    fus = aircraft.fuselage
    return (fus.mass * fus.x_cg + sw) / (fus.mass + mw)


def reduce_model(
    aircraft: Any,
    flight: Any | None,
    plate: PlateMatrices,
    modes: tuple[np.ndarray, np.ndarray],
) -> ReducedModel:
    """Project onto [plunge, pitch (free only), clamped modes] and add the fuselage;
    ``modes`` = (omega2, phi) of ``clamped_modes``."""
    omega2, phi = modes
    free = aircraft.fuselage.boundary == "free"
    x_ref = float("nan")
    if free:
        x_ref = aircraft.reference_point
        if x_ref is None:
            x_ref = mass_centre(aircraft, plate)
        T = np.hstack([rigid_shapes(plate.mesh, x_ref, plate.M.shape[0]), phi])
    else:
        T = phi
    M = T.T @ (plate.M @ T)
    K = T.T @ (plate.K @ T)
    k = 2 if free else 0
    scale = float(np.max(omega2))
    if free:
        leak = np.max(np.abs(K[:2, :])) / scale
        if leak > 1e-6:
            raise RuntimeError(f"rigid-body motion strains the FE plate (relative {leak:.1e})")
        K[:2, :], K[:, :2] = 0.0, 0.0  # rigid motion strains nothing (exact)
        fus = aircraft.fuselage
        d = fus.x_cg - x_ref
        M[:2, :2] += np.array(
            [[fus.mass, fus.mass * d], [fus.mass * d, fus.pitch_inertia + fus.mass * d * d]]
        )
    K[k:, k:] = 0.5 * (K[k:, k:] + K[k:, k:].T)
    M = 0.5 * (M + M.T)
    KA = T.T @ (plate.KA @ T)
    H = T.T @ (plate.H @ T)
    if free:
        KA[:, 0] = 0.0  # a uniform plunge has no slope, hence no load
    H = 0.5 * (H + H.T)
    U = float(flight.airspeed) if flight is not None else float("nan")
    return ReducedModel(M, K, KA, H, free, U, x_ref, len(bending_dofs(plate.mesh)))


def natural_frequencies(model: ReducedModel) -> np.ndarray:
    """Elastic natural frequencies [Hz] (the two rigid-body modes of a free aircraft dropped)."""
    w2 = scipy.linalg.eigh(model.K, model.M, eigvals_only=True)
    w2 = np.sort(w2)[2:] if model.free else np.sort(w2)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


# ---------------------------------------------------------------------------
# Flutter
# ---------------------------------------------------------------------------


def state_matrices(model: ReducedModel) -> tuple[np.ndarray, np.ndarray]:
    """(F0, F1) of the state matrix F(q) = F0 + q F1, neutral rigid roots removed.

    Clamped: z = [r, r']. Free: w_R has neither stiffness nor load, so its
    displacement is not a state, z = [psi_R, eta, w_R', psi_R', eta']; the
    steady climb (psi_R = 1, w_R' = -U) is a null vector of F(q) for every q
    and is deflated with an orthogonal change of basis, leaving the other
    eigenvalues exactly.
    """
    m = model.M.shape[0]
    Minv = np.linalg.inv(model.M)
    k = 1 if model.free else 0
    nd = m - k
    F0 = np.zeros((nd + m, nd + m))
    F1 = np.zeros_like(F0)
    F0[:nd, nd + k :] = np.eye(nd)
    F0[nd:, :nd] = -(Minv @ model.K)[:, k:]
    F1[nd:, :nd] = -(Minv @ model.KA)[:, k:]
    F1[nd:, nd:] = -(Minv @ model.H) / model.airspeed
    if not model.free:
        return F0, F1
    z = np.zeros(nd + m)
    z[0], z[nd] = 1.0, -model.airspeed
    Q, _ = np.linalg.qr(z[:, None], mode="complete")
    return (Q.T @ F0 @ Q)[1:, 1:], (Q.T @ F1 @ Q)[1:, 1:]


def roots(F0: np.ndarray, F1: np.ndarray, q: float) -> np.ndarray:
    """Eigenvalues of F0 + q F1 [1/s]."""
    return scipy.linalg.eigvals(F0 + q * F1)


def growth(F0: np.ndarray, F1: np.ndarray, q: float) -> float:
    """Largest real part of the roots at q [1/s]."""
    return float(np.max(roots(F0, F1, q).real))


@dataclass(frozen=True)
class Onset:
    """First instability of the q sweep.

    Attributes
    ----------
    q : float or None
        Dynamic pressure [force/length^2]; None if stable up to q_max, 0.0 if
        unstable from q = 0 (static instability).
    frequency_hz : float or None
        |Im lambda| / (2 pi) of the critical root (0 for divergence) [Hz].
    """

    q: float | None
    frequency_hz: float | None


def flutter_onset(model: ReducedModel, q_max: float, points: int = 200) -> Onset:
    """Lowest q in (0, q_max] with a root of positive real part.

    The largest real part is evaluated on ``points`` equally spaced q and the
    first sign change is refined with brentq; an instability narrower than
    the grid spacing q_max / points can be missed.

    Parameters
    ----------
    model : ReducedModel
        Matrices with a flight condition.
    q_max : float
        End of the sweep [force/length^2].
    points : int
        Grid points of the sweep.
    """
    F0, F1 = state_matrices(model)
    grid = np.linspace(0.0, q_max, points + 1)
    values = [growth(F0, F1, q) for q in grid[1:]]
    unstable = [k for k, g in enumerate(values) if g > 0.0]
    if not unstable:
        return Onset(None, None)
    k = unstable[0]
    lo, hi = grid[k], grid[k + 1]
    if k == 0:
        # at q = 0 the roots are undamped (and the pitch root of a free
        # aircraft double): probe just above instead
        lo = 1e-3 * hi
        if growth(F0, F1, lo) > 0.0:
            return Onset(0.0, 0.0)  # unstable from q = 0: static instability
    q_f = scipy.optimize.brentq(lambda s: growth(F0, F1, s), lo, hi, xtol=1e-12 * hi, rtol=1e-12)
    lam = roots(F0, F1, q_f * (1.0 + 1e-9))
    crit = lam[np.argmax(lam.real)]
    return Onset(float(q_f), float(abs(crit.imag)) / (2.0 * math.pi))


# ---------------------------------------------------------------------------
# Mesh convergence
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Extrapolation:
    """Richardson extrapolation of one quantity over the meshes.

    Attributes
    ----------
    value : float
        Extrapolated value (h -> 0).
    error : float
        Relative error estimate: Roache's grid convergence index of the finest
        mesh, 1.25 |f_fine - f_medium| / ((h_medium / h_fine)^p - 1) / |value|.
    order : float
        Observed order p (2, the element's theoretical order, when it cannot be
        determined from three meshes).
    """

    value: float
    error: float
    order: float


def richardson(elements: Sequence[int], values: Sequence[float]) -> Extrapolation:
    """Extrapolate values on meshes of n x n elements (h = 1/n) to h = 0.

    The observed order comes from the three finest meshes; it falls back to
    p = 2 when the convergence is not monotone or the order is outside [0.5, 6].
    """
    n = np.asarray(elements, dtype=float)
    f = np.asarray(values, dtype=float)
    if len(f) < 2 or not np.all(np.isfinite(f)):
        return Extrapolation(float(f[-1]) if len(f) else float("nan"), float("nan"), float("nan"))
    p = 2.0
    if len(f) >= 3:
        (n1, n2, n3), (f1, f2, f3) = n[-3:], f[-3:]
        r21, r32 = n2 / n1, n3 / n2
        if (f2 - f3) != 0.0 and (f1 - f2) / (f2 - f3) > 0.0:
            ratio = (f1 - f2) / (f2 - f3)

            def mismatch(s: float) -> float:
                return r32**s * (r21**s - 1.0) / (r32**s - 1.0) - ratio

            if mismatch(0.5) < 0.0 < mismatch(6.0):
                p = scipy.optimize.brentq(mismatch, 0.5, 6.0, xtol=1e-12)
    r = n[-1] / n[-2]
    delta = (f[-1] - f[-2]) / (r**p - 1.0)
    value = f[-1] + delta
    err = GCI_SAFETY * abs(delta) / abs(value) if value != 0.0 else float("nan")
    return Extrapolation(float(value), float(err), float(p))


# ---------------------------------------------------------------------------
# The check
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MeshResult:
    """One mesh.

    Attributes
    ----------
    elements : int
        n of the n x n mesh.
    dofs : int
        Free bending DOF of the plate.
    frequencies_hz : list of float
        First elastic natural frequencies [Hz].
    q_flutter : float or None
        First onset of instability [force/length^2].
    flutter_frequency_hz : float or None
        Frequency of the critical root [Hz].
    seconds : float
        Wall time of this mesh [s].
    q_flutter_more_modes : float or None
        The onset on ``TRUNCATION_CHECK_FACTOR`` times the basis modes (the finest mesh
        only).
    """

    elements: int
    dofs: int
    frequencies_hz: list[float]
    q_flutter: float | None
    flutter_frequency_hz: float | None
    seconds: float
    q_flutter_more_modes: float | None = None


@dataclass(frozen=True)
class FECheck:
    """Result of ``fe_check``: per-mesh values and their extrapolation.

    Attributes
    ----------
    problem : str
        Problem file.
    name : str
        Problem name.
    boundary : str
        ``"free"`` or ``"clamped"`` fuselage.
    units : str
        Unit system of the problem (q in its force/length^2).
    meshes : list of MeshResult
        Coarse to fine.
    frequencies_hz : list of float
        Extrapolated elastic frequencies [Hz].
    frequency_errors : list of float
        Relative error estimates of the frequencies (GCI).
    frequency_orders : list of float
        Observed convergence orders.
    q_flutter, q_flutter_error, q_flutter_order : float or None
        Extrapolated onset q [force/length^2], its relative error estimate (the mesh
        extrapolation's plus the modal truncation's) and order.
    q_flutter_truncation : float or None
        |q on TRUNCATION_CHECK_FACTOR x the basis modes / q - 1| on the finest mesh.
    flutter_frequency_hz, flutter_frequency_error : float or None
        Extrapolated frequency of the critical root [Hz] and its relative error.
    basis_modes : int
        Clamped plate modes in the reduced basis.
    seconds : float
        Total wall time [s].
    """

    problem: str
    name: str
    boundary: str
    units: str
    meshes: list[MeshResult]
    frequencies_hz: list[float]
    frequency_errors: list[float]
    frequency_orders: list[float]
    q_flutter: float | None
    q_flutter_error: float | None
    q_flutter_order: float | None
    flutter_frequency_hz: float | None
    flutter_frequency_error: float | None
    basis_modes: int
    seconds: float = field(default=0.0)
    q_flutter_truncation: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: nested lists and numbers, None for missing or NaN values."""
        return _json_ready(asdict(self))


def _json_ready(value: Any) -> Any:
    """Replace NaN and infinities by None, recursively."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def analyse_mesh(
    aircraft: Any,
    flight: Any | None,
    n: int,
    modes: int,
    basis_modes: int,
    more_modes: int | None = None,
) -> MeshResult:
    """Frequencies and flutter onset of one n x n mesh (and the onset on ``more_modes``
    basis modes, when given and there is one)."""
    start = time.perf_counter()
    plate = assemble(aircraft, flight, n)
    omega2, phi = clamped_modes(plate, max(basis_modes, more_modes or 0))  # solved once
    model = reduce_model(aircraft, flight, plate, (omega2[:basis_modes], phi[:, :basis_modes]))
    freqs = natural_frequencies(model)[:modes]
    onset = flutter_onset(model, flight.q_max) if flight is not None else Onset(None, None)
    more = None
    if more_modes is not None and onset.q is not None:
        more = flutter_onset(reduce_model(aircraft, flight, plate, (omega2, phi)), flight.q_max).q
    return MeshResult(
        n,
        model.dofs,
        [float(v) for v in freqs],
        onset.q,
        onset.frequency_hz,
        time.perf_counter() - start,
        more,
    )


def _extrapolate_optional(
    elements: Sequence[int], values: Sequence[float | None]
) -> Extrapolation | None:
    if any(v is None for v in values):
        return None
    return richardson(elements, [float(v) for v in values])


def fe_check(
    problem_path: str | Path,
    meshes: Sequence[int] = DEFAULT_MESHES,
    modes: int = 6,
    *,
    overrides: dict[str, Any] | None = None,
    basis_modes: int = DEFAULT_BASIS_MODES,
) -> FECheck:
    """Finite-element natural frequencies and flutter onset of a problem file.

    Parameters
    ----------
    problem_path : str or Path
        Problem TOML file.
    meshes : sequence of int
        n of the n x n meshes (mapped coordinates), coarse to fine; three or
        more give an observed convergence order.
    modes : int
        Elastic natural frequencies to report.
    overrides : dict, optional
        Passed to ``load_problem``.
    basis_modes : int
        Clamped-root plate modes in the reduced basis (flutter and the coupled
        free-aircraft frequencies).

    Returns
    -------
    FECheck
        Per-mesh values, extrapolations and relative error estimates. Flutter
        fields are None without a ``[flight]`` section or without instability
        up to q_max.

    Raises
    ------
    FELibraryMissing
        pyfe3d is not installed (``pip install -e ".[fe]"``).
    """
    require_pyfe3d()
    start = time.perf_counter()
    prob = load_problem(problem_path, overrides)
    aircraft, flight = prob.aircraft, prob.flight
    ns = sorted(int(n) for n in meshes)
    more = TRUNCATION_CHECK_FACTOR * basis_modes if flight is not None else None
    results = [
        analyse_mesh(aircraft, flight, n, modes, basis_modes, more if n == ns[-1] else None)
        for n in ns
    ]
    count = min(len(r.frequencies_hz) for r in results)
    freq = [richardson(ns, [r.frequencies_hz[i] for r in results]) for i in range(count)]
    qx = _extrapolate_optional(ns, [r.q_flutter for r in results])
    fx = _extrapolate_optional(ns, [r.flutter_frequency_hz for r in results])
    finest = results[-1]
    truncation = (
        abs(finest.q_flutter_more_modes / finest.q_flutter - 1.0)
        if finest.q_flutter and finest.q_flutter_more_modes is not None
        else None
    )
    return FECheck(
        problem=str(problem_path),
        name=aircraft.name,
        boundary=aircraft.fuselage.boundary,
        units=aircraft.units.name,
        meshes=results,
        frequencies_hz=[e.value for e in freq],
        frequency_errors=[e.error for e in freq],
        frequency_orders=[e.order for e in freq],
        q_flutter=qx.value if qx else None,
        q_flutter_error=qx.error + (truncation or 0.0) if qx else None,
        q_flutter_order=qx.order if qx else None,
        flutter_frequency_hz=fx.value if fx else None,
        flutter_frequency_error=fx.error if fx else None,
        basis_modes=basis_modes,
        seconds=time.perf_counter() - start,
        q_flutter_truncation=truncation,
    )


def _rel(a: float | None, b: float | None) -> str:
    if a is None or b is None or b == 0.0:
        return "-"
    return f"{100.0 * (a - b) / b:+.3f} %"


def _num(v: float | None, fmt: str = ".5g") -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def fe_check_table(
    check: FECheck,
    ritz_frequencies_hz: Sequence[float],
    ritz_q_flutter: float | None,
    ritz_flutter_frequency_hz: float | None = None,
    ritz_terms: int | None = None,
) -> str:
    """Ritz against FE side by side, then the FE mesh convergence, as plain text.

    Parameters
    ----------
    check : FECheck
        Result of ``fe_check``.
    ritz_frequencies_hz : sequence of float
        Ritz natural frequencies [Hz], ascending; leading rigid-body zeros
        (free fuselage) are dropped.
    ritz_q_flutter : float or None
        Ritz flutter onset [force/length^2].
    ritz_flutter_frequency_hz : float, optional
        Ritz flutter frequency [Hz].
    ritz_terms : int, optional
        n of the Ritz model, for the header.

    Returns
    -------
    str
        The tables; differences are (Ritz - FE) / FE.
    """
    ritz = [float(v) for v in ritz_frequencies_hz]
    top = max(ritz, default=0.0)
    while ritz and ritz[0] <= 1e-6 * top:
        ritz.pop(0)
    label = f"Ritz (n={ritz_terms})" if ritz_terms else "Ritz"
    lines = [
        f"{check.name}: Ritz vs finite elements (pyfe3d Quad4, meshes "
        f"{', '.join(str(m.elements) for m in check.meshes)}; fuselage {check.boundary}; "
        f"units {check.units})",
        "",
        f"{'quantity':<18} {label:>13} {'FE extrap.':>13} {'FE error':>9} {'Ritz - FE':>11}",
    ]

    def row(name: str, r: float | None, f: float | None, err: float | None) -> str:
        e = "-" if err is None or not math.isfinite(err) else f"{100 * err:.3f} %"
        return f"{name:<18} {_num(r, '13.6g'):>13} {_num(f, '13.6g'):>13} {e:>9} {_rel(r, f):>11}"

    for i, f in enumerate(check.frequencies_hz):
        r = ritz[i] if i < len(ritz) else None
        lines.append(row(f"f{i + 1} [Hz]", r, f, check.frequency_errors[i]))
    lines.append(row("q flutter", ritz_q_flutter, check.q_flutter, check.q_flutter_error))
    lines.append(
        row(
            "flutter f [Hz]",
            ritz_flutter_frequency_hz,
            check.flutter_frequency_hz,
            check.flutter_frequency_error,
        )
    )
    if check.q_flutter_truncation is not None:
        lines.append(
            f"(FE q error: the mesh extrapolation's plus the modal truncation's,"
            f" {100 * check.q_flutter_truncation:.3f} % from {check.basis_modes} to"
            f" {TRUNCATION_CHECK_FACTOR * check.basis_modes} plate modes on the finest mesh)"
        )
    lines += [
        "",
        "FE mesh convergence (n x n elements; inf: Richardson extrapolation, p: observed order):",
    ]
    head = f"{'n':>4} {'dofs':>6} " + " ".join(
        f"{'f' + str(i + 1):>10}" for i in range(len(check.frequencies_hz))
    )
    lines.append(head + f" {'q flutter':>11} {'f flutter':>10} {'time [s]':>8}")
    for m in check.meshes:
        freqs = " ".join(f"{v:10.6g}" for v in m.frequencies_hz[: len(check.frequencies_hz)])
        lines.append(
            f"{m.elements:>4} {m.dofs:>6} {freqs} {_num(m.q_flutter, '11.6g'):>11} "
            f"{_num(m.flutter_frequency_hz, '10.5g'):>10} {m.seconds:8.2f}"
        )
    ext = " ".join(f"{v:10.6g}" for v in check.frequencies_hz)
    lines.append(
        f"{'inf':>4} {'':>6} {ext} {_num(check.q_flutter, '11.6g'):>11} "
        f"{_num(check.flutter_frequency_hz, '10.5g'):>10}"
    )
    orders = " ".join(f"{v:10.2f}" for v in check.frequency_orders)
    lines.append(f"{'p':>4} {'':>6} {orders} {_num(check.q_flutter_order, '11.2f'):>11}")
    return "\n".join(lines)
