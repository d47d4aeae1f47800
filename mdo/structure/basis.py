"""Ritz trial functions phi_f(x, y), f = 1..n, used alike for w, psi_x, psi_y.

Two bases:

* ``qcf``: the quasi-comparison functions of the paper (Eqs. 32-42): n/2
  products of the sine family (Eqs. 35-36) followed by n/2 of the power family
  (Eqs. 37-38), each family in the selection order of Table 1 (Eqs. 33-34).
  Chordwise power exponent INT((k+3)/2) of Eq. (37) (Eq. 41j's INT((k+1)/2)
  makes k = 4 a combination of k = 1..3), spanwise exponent N = (l+3)/2 of
  Eqs. (41h), (42f) (Eq. 38's INT repeats exponents); docs/conventions.md.
* ``legendre``: P_{k-1}(2 xi - 1) * eta * P_{l-1}(2 eta - 1) in the mapped
  coordinates, in the same (k, l) order: orthogonal polynomials times a factor
  that vanishes at the root; better conditioned.
* ``tensor`` (the default): a tensor product of p chordwise and q spanwise
  Legendre degrees for w, and the "bending plus shear" split of the rotations,
  psi = gamma - grad w, with the transverse shear strains gamma as the
  independent fields (``tensor_space``). It cannot lock: the Kirchhoff limit
  gamma -> 0 is in the space for every planform, whereas psi and grad w of the
  mapped polynomials live in different (rational) spaces on a tapered wing.

Every function vanishes at the root (eta = 0), the only geometric boundary
condition of the wing. ``trial_space`` gives, for any basis, the strain
matrices the stiffness assembly needs over the degrees of freedom grouped as
[w, rotation or shear groups...]; the mass and aerodynamic matrices need w only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.polynomial import legendre as npleg

from mdo.structure.planform import Planform

BASES = ("tensor", "legendre", "qcf")


@dataclass(frozen=True)
class BasisValues:
    """Trial functions and their physical derivatives at points, each (npts, n)."""

    phi: np.ndarray
    phi_x: np.ndarray
    phi_y: np.ndarray


def selection_order(count: int) -> list[tuple[int, int]]:
    """Chordwise and spanwise indices (k_f, l_f), f = 1..count (Eqs. 33-34, Table 1).

    d = NINT(sqrt(2 f)), l_f = f - (d^2 - d)/2, k_f = 1 + d - l_f (the printed
    ``1 - d - l_f`` is a sign misprint: it gives k_f <= 0).
    """
    order = []
    for f in range(1, count + 1):
        d = math.floor(math.sqrt(2 * f) + 0.5)
        lf = f - (d * d - d) // 2
        order.append((1 + d - lf, lf))
    return order


def _chordwise(
    planform: Planform, family: str, k: int, xi: np.ndarray, eta: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X_k and its x and y derivatives (Eqs. 35, 37, 39-40)."""
    c = planform.chord(eta)
    if family != "legendre" and k == 1:
        one = np.ones_like(xi)
        return one, 0.0 * one, 0.0 * one
    if family != "legendre" and k == 2:
        x, _ = planform.to_physical(xi, eta)
        r = planform.root_chord
        return x / r, np.full_like(xi, 1.0 / r), np.zeros_like(xi)
    if family == "sine":
        ck = math.pi * (k - 1.5)
        X = np.sin(0.75 * math.pi + ck * xi)
        X_xi = ck * np.cos(0.75 * math.pi + ck * xi)
    elif family == "power":
        S = (k + 3) // 2
        if k % 2:
            X, X_xi = xi**S, S * xi ** (S - 1)
        else:
            X, X_xi = (1.0 - xi) ** S, -S * (1.0 - xi) ** (S - 1)
    else:
        coef = np.zeros(k)
        coef[-1] = 1.0
        X = npleg.legval(2.0 * xi - 1.0, coef)
        X_xi = 2.0 * npleg.legval(2.0 * xi - 1.0, npleg.legder(coef))
    return X, X_xi / c, X_xi * planform.dxi_dy(xi, eta)


def _spanwise(
    planform: Planform, family: str, lf: int, eta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Y_l and its y derivative (Eqs. 36, 38 with N of Eq. 41h)."""
    s = planform.semi_span
    if family == "sine":
        a = (2 * lf - 1) * math.pi / 2.0
        return eta * np.sin(a * eta), (np.sin(a * eta) + a * eta * np.cos(a * eta)) / s
    if family == "power":
        N = (lf + 3) / 2.0
        return eta**N, N * eta ** (N - 1.0) / s
    coef = np.zeros(lf)
    coef[-1] = 1.0
    p = npleg.legval(2.0 * eta - 1.0, coef)
    dp = 2.0 * npleg.legval(2.0 * eta - 1.0, npleg.legder(coef))
    return eta * p, (p + eta * dp) / s


def families(basis: str, n: int) -> list[tuple[str, int, int]]:
    """(family, k_f, l_f) of each of the n trial functions."""
    if basis == "qcf":
        half = selection_order(n // 2)
        return [("sine", k, lf) for k, lf in half] + [("power", k, lf) for k, lf in half]
    if basis == "legendre":
        return [("legendre", k, lf) for k, lf in selection_order(n)]
    raise ValueError(f"families() lists the legendre and qcf bases, not {basis!r}")


def evaluate_basis(
    planform: Planform, basis: str, n: int, xi: np.ndarray, eta: np.ndarray
) -> BasisValues:
    """Values and x, y derivatives of the n trial functions at (xi, eta)."""
    xi = np.asarray(xi, dtype=float)
    eta = np.asarray(eta, dtype=float)
    cols = []
    for family, k, lf in families(basis, n):
        X, X_x, X_y = _chordwise(planform, family, k, xi, eta)
        Y, Y_y = _spanwise(planform, family, lf, eta)
        cols.append((X * Y, X_x * Y, X_y * Y + X * Y_y))
    phi, phi_x, phi_y = (np.column_stack([c[i] for c in cols]) for i in range(3))
    return BasisValues(phi, phi_x, phi_y)


#: Strains of Eqs. (4), (14): curvatures kx = psi_x,x, ky = psi_y,y,
#: kxy = psi_x,y + psi_y,x and shear strains gyz = w,y + psi_y, gxz = w,x + psi_x.
STRAIN_NAMES = ("kx", "ky", "kxy", "gyz", "gxz")

#: A strain (or field) as a sum over dof groups: group name -> (points, group size).
Blocks = dict[str, np.ndarray]


@dataclass(frozen=True, eq=False)
class Product:
    """Trial-function columns U_i(xi) V_k(eta) at points, column k p + i (i fastest).

    Attributes
    ----------
    U : np.ndarray
        (points, p): values of p functions of xi alone.
    V : np.ndarray
        (points, q): values of q functions of eta alone.

    On a tensor grid of points the integrals of products of two such column
    sets factor into one-dimensional sums (``assembly.gram``).
    """

    U: np.ndarray
    V: np.ndarray

    @property
    def width(self) -> int:
        """Number of columns, p q."""
        return self.U.shape[1] * self.V.shape[1]

    def dense(self) -> np.ndarray:
        """The columns at the points, (points, p q)."""
        return _outer(self.U, self.V)


@dataclass(frozen=True, eq=False)
class Dense:
    """Trial-function columns given by their values at the points, (points, m)."""

    B: np.ndarray

    @property
    def width(self) -> int:
        """Number of columns."""
        return self.B.shape[1]

    def dense(self) -> np.ndarray:
        """The columns at the points."""
        return self.B


Columns = Product | Dense


@dataclass(frozen=True)
class Term:
    """factor(point) * columns, placed in ``group`` from column ``offset`` on.

    A strain (or a field) is a sum of terms: reference derivatives of the trial
    functions (``columns``, shared between strains) times the coefficients of
    the map to physical derivatives (``factor``: a float or one value per point).
    """

    group: str
    offset: int
    columns: Columns
    factor: float | np.ndarray

    @property
    def key(self) -> tuple[str, int, int]:
        """Identity of the columns and their place (terms with equal keys share an integral)."""
        return (self.group, self.offset, id(self.columns))


Terms = tuple[Term, ...]


def _terms(group: str, offset: int, *pairs: tuple[Columns, float | np.ndarray]) -> Terms:
    """Terms of one group from (columns, factor) pairs."""
    return tuple(Term(group, offset, cols, f) for cols, f in pairs)


def _scaled(terms: Terms, k: float) -> Terms:
    """The terms times a constant."""
    return tuple(Term(t.group, t.offset, t.columns, k * t.factor) for t in terms)


def dense_blocks(terms: Terms, sizes: dict[str, int], points: int) -> Blocks:
    """The sum of ``terms`` at the points, one (points, group size) block per group."""
    out: Blocks = {}
    for t in terms:
        block = out.setdefault(t.group, np.zeros((points, sizes[t.group])))
        cols = t.columns.dense()
        factor = np.reshape(t.factor, (-1, 1)) if np.ndim(t.factor) else t.factor
        block[:, t.offset : t.offset + cols.shape[1]] += factor * cols
    return out


@dataclass(frozen=True)
class EdgeLayers:
    """Decay lengths l = sqrt(D66 / A_nn) of the free-edge shear layers [length].

    Attributes
    ----------
    leading, trailing : (float, float) or None
        l at the root and at the tip of the leading / trailing edge (linear in
        between); None where the polynomials resolve the layer.
    tip : (float, float) or None
        l at the leading and trailing ends of the tip.
    """

    leading: tuple[float, float] | None
    trailing: tuple[float, float] | None
    tip: tuple[float, float] | None

    @property
    def any(self) -> bool:
        """True when at least one edge is enriched."""
        return any(v is not None for v in (self.leading, self.trailing, self.tip))


@dataclass(frozen=True)
class TrialSpace:
    """Trial functions of one discretisation at a set of points.

    Attributes
    ----------
    groups : tuple of (str, int)
        Degree-of-freedom groups in coordinate order, w first: ``("w", n_w)``
        then ``("px", n), ("py", n)`` (legendre, qcf: psi_x, psi_y) or
        ``("gx", n_g), ("gy", n_g)`` (tensor: the shear strains gxz, gyz).
    w_terms : dict
        ``"phi"``, ``"w_x"``, ``"w_y"`` -> terms over the group ``"w"``: w and its
        physical x, y derivatives.
    strain_terms : dict
        Strain name (``STRAIN_NAMES``) -> terms over the groups: the strain at
        the points is the sum of the terms applied to the coordinates.
    rotation_terms : dict
        ``"psi_x"``, ``"psi_y"`` -> terms: the rotation fields.
    points : int
        Number of points.
    description : str
        Human-readable size, e.g. ``"tensor 6 x 8"``.
    memo : dict
        Tables that assembly derives once from the space (e.g. its stiffness plan).
    """

    groups: tuple[tuple[str, int], ...]
    w_terms: dict[str, Terms]
    strain_terms: dict[str, Terms]
    rotation_terms: dict[str, Terms]
    points: int
    description: str
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_w(self) -> int:
        """Number of w functions (the coordinates kept after condensation)."""
        return self.groups[0][1]

    @property
    def size(self) -> int:
        """Number of elastic degrees of freedom before condensation."""
        return sum(n for _, n in self.groups)

    def blocks(self, terms: Terms) -> Blocks:
        """``terms`` at the points as dense blocks over the groups."""
        return dense_blocks(terms, dict(self.groups), self.points)

    @cached_property
    def w(self) -> BasisValues:
        """w functions and their physical x, y derivatives at the points, (points, n_w)."""
        return BasisValues(*(self.blocks(self.w_terms[k])["w"] for k in ("phi", "w_x", "w_y")))

    @cached_property
    def strains(self) -> dict[str, Blocks]:
        """Strain name -> dense blocks over the groups (sum_g blocks[g] @ a_g)."""
        return {k: self.blocks(v) for k, v in self.strain_terms.items()}

    @cached_property
    def rotations(self) -> dict[str, Blocks]:
        """``"psi_x"``, ``"psi_y"`` -> dense blocks over the groups."""
        return {k: self.blocks(v) for k, v in self.rotation_terms.items()}


def _polynomial_space(
    planform: Planform, basis: str, n: int, xi: np.ndarray, eta: np.ndarray
) -> TrialSpace:
    """legendre / qcf: the same n functions for w, psi_x and psi_y (Eq. 19)."""
    bv = evaluate_basis(planform, basis, n, xi, eta)
    f, f_x, f_y = Dense(bv.phi), Dense(bv.phi_x), Dense(bv.phi_y)
    strains = {
        "kx": _terms("px", 0, (f_x, 1.0)),
        "ky": _terms("py", 0, (f_y, 1.0)),
        "kxy": _terms("px", 0, (f_y, 1.0)) + _terms("py", 0, (f_x, 1.0)),
        "gyz": _terms("w", 0, (f_y, 1.0)) + _terms("py", 0, (f, 1.0)),
        "gxz": _terms("w", 0, (f_x, 1.0)) + _terms("px", 0, (f, 1.0)),
    }
    w = {"phi": _terms("w", 0, (f, 1.0)), "w_x": _terms("w", 0, (f_x, 1.0))}
    w["w_y"] = _terms("w", 0, (f_y, 1.0))
    rotations = {"psi_x": _terms("px", 0, (f, 1.0)), "psi_y": _terms("py", 0, (f, 1.0))}
    groups = (("w", n), ("px", n), ("py", n))
    return TrialSpace(groups, w, strains, rotations, len(xi), f"{basis} n = {n}")


def _legendre_1d(count: int, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P_0..P_{count-1} at 2u - 1 and their first and second u derivatives, (points, count).

    Evaluated at the distinct values of u only (a tensor rule repeats each
    coordinate on every row or column) and all degrees in one call each of
    ``legval`` / ``legder`` (the columns of the identity as coefficient vectors):
    the same Clenshaw steps as one series per degree, the leading zero coefficients
    adding exact zeros, so the same numbers to the bit.
    """
    t, where = np.unique(2.0 * u - 1.0, return_inverse=True)
    unit = np.eye(count)
    vals = npleg.legval(t, unit)
    d1 = 2.0 * npleg.legval(t, npleg.legder(unit))
    d2 = 4.0 * npleg.legval(t, npleg.legder(unit, 2))
    return vals.T[where], d1.T[where], d2.T[where]


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise outer product: (points, na), (points, nb) -> (points, na * nb), a fastest."""
    return (b[:, :, None] * a[:, None, :]).reshape(len(a), -1)


Pairs = tuple[tuple[Columns, float | np.ndarray], ...]


def _edge_layer_terms(
    planform: Planform,
    layers: EdgeLayers,
    Xg: tuple[np.ndarray, np.ndarray],
    Yg: tuple[np.ndarray, np.ndarray],
    xi: np.ndarray,
    eta: np.ndarray,
) -> dict[str, list[tuple[int, Pairs, Pairs, Pairs]]]:
    """Shear-layer functions and their physical x, y derivatives, per enriched gamma.

    gamma_y gets eta P_k(2 eta - 1) E(xi, eta), E = exp(-d / l), along the
    leading and trailing edges (d the distance from the edge), gamma_x gets
    P_i(2 xi - 1) eta E along the tip; ``Xg``, ``Yg`` are (values, derivative)
    of the chordwise P_i and of eta P_k. Each is a tensor product times the
    point factor E, so that it integrates by sum factorisation like the
    polynomials. Returns, per group, (width, value, x-derivative, y-derivative)
    as (columns, factor) pairs.
    """
    s, e = planform.semi_span, planform.e
    c = planform.chord(eta)
    xi_y = planform.dxi_dy(xi, eta)
    ones = np.ones((len(xi), 1))
    out: dict[str, list[tuple[int, Pairs, Pairs, Pairs]]] = {"gx": [], "gy": []}
    for side, ell in (("leading", layers.leading), ("trailing", layers.trailing)):
        if ell is None:
            continue
        (l0, l1), u = ell, (xi if side == "leading" else 1.0 - xi)
        ell_eta = l0 + (l1 - l0) * eta
        kappa = c / ell_eta  # chord / decay length
        kappa_eta = (e * s * ell_eta - c * (l1 - l0)) / ell_eta**2
        E = np.exp(-u * kappa)
        E_xi = (-kappa if side == "leading" else kappa) * E
        E_eta = -u * kappa_eta * E
        Y0, Y1 = Product(ones, Yg[0]), Product(ones, Yg[1])
        out["gy"].append(
            (
                Y0.width,
                ((Y0, E),),
                ((Y0, E_xi / c),),
                ((Y0, E_xi * xi_y + E_eta / s), (Y1, E / s)),
            )
        )
    if layers.tip is not None:
        l0, l1 = layers.tip
        ell_xi = l0 + (l1 - l0) * xi
        mu = s / ell_xi
        mu_xi = -s * (l1 - l0) / ell_xi**2
        F = np.exp(-(1.0 - eta) * mu)
        E = eta * F  # eta times the layer
        E_xi = -(1.0 - eta) * mu_xi * E
        E_eta = (1.0 + eta * mu) * F
        X0, X1 = Product(Xg[0], ones), Product(Xg[1], ones)
        out["gx"].append(
            (
                X0.width,
                ((X0, E),),
                ((X1, E / c), (X0, E_xi / c)),
                ((X1, E * xi_y), (X0, E_xi * xi_y + E_eta / s)),
            )
        )
    return out


def tensor_space(
    planform: Planform,
    degrees: tuple[int, int],
    shear_degrees: tuple[int, int],
    xi: np.ndarray,
    eta: np.ndarray,
    edge_layers: EdgeLayers | None = None,
) -> TrialSpace:
    """The lock-free tensor-product space of the ``tensor`` basis.

    w = sum a_ik X_i(xi) Y_k(eta) with X_i = P_i(2 xi - 1), i < p, and
    Y_k = eta P_k(2 eta - 1), k < q (w = 0 at the root); the shear strains
    gamma_x = gxz, gamma_y = gyz are independent fields
    eta P_i(2 xi - 1) P_k(2 eta - 1) of degrees ``shear_degrees``, and the
    rotations follow as psi = gamma - grad w. The clamped root needs psi = 0
    there: psi_x = 0 holds since gamma_x and w_,x vanish on eta = 0, and
    psi_y = 0 needs gamma_y = w_,y on the root, which a lift adds to gamma_y for
    each w function: L_ik = X_i(xi) Y_k'(0) / s (constant in eta).
    The curvatures then contain the second derivatives of w, through the
    trapezoid map x = LE(y) + xi c(y), y = s eta:

        w_,x = f_xi / c,   w_,y = f_xi xi_y + f_eta / s,   w_,xx = f_xixi / c^2,
        w_,xy = (f_xixi xi_y + f_xieta / s) / c - f_xi e / c^2,
        w_,yy = f_xixi xi_y^2 + 2 f_xieta xi_y / s + f_xi xi_yy + f_etaeta / s^2,

    each reference derivative f_.. a tensor product (``Product``) and each
    coefficient a function of the point, so that every strain is a short sum
    of ``Term`` s.

    A Mindlin plate has a boundary layer along each free edge, of width
    l = sqrt(D66 / A_nn) (h / sqrt(12 kappa) for an isotropic plate), in which
    the twisting moment relaxes to zero; no polynomial of moderate degree
    resolves it on a thin plate, and the plate is then too stiff in torsion
    (0.4 % on a 58:1 steel strip). ``edge_layers`` adds, for each edge that
    has one, the layer functions themselves (``_edge_layer_terms``), after
    the polynomial columns of the gamma they enrich.

    Parameters
    ----------
    planform : Planform
        The wing.
    degrees : (int, int)
        (p, q): chordwise and spanwise numbers of w functions; n_w = p q.
    shear_degrees : (int, int)
        The same for each of gamma_x, gamma_y.
    xi, eta : np.ndarray
        Mapped coordinates of the points.
    edge_layers : EdgeLayers or None
        Decay lengths of the free-edge shear layers to enrich gamma with.
    """
    xi = np.asarray(xi, dtype=float)
    eta = np.asarray(eta, dtype=float)
    p, q = degrees
    s, e = planform.semi_span, planform.e
    c = planform.chord(eta)
    xi_y = planform.dxi_dy(xi, eta)
    xi_yy = -2.0 * e * xi_y / c
    # w: X(xi) Y(eta), Y = eta Q(2 eta - 1)
    X, X1, X2 = _legendre_1d(p, xi)
    Q, Q1, Q2 = _legendre_1d(q, eta)
    e_ = eta[:, None]
    Y, Y1, Y2 = e_ * Q, Q + e_ * Q1, 2.0 * Q1 + e_ * Q2
    f, f_xi, f_eta = Product(X, Y), Product(X1, Y), Product(X, Y1)
    f_xixi, f_xieta, f_etaeta = Product(X2, Y), Product(X1, Y1), Product(X, Y2)
    w_x = _terms("w", 0, (f_xi, 1.0 / c))
    w_y = _terms("w", 0, (f_xi, xi_y), (f_eta, 1.0 / s))
    w_xx = _terms("w", 0, (f_xixi, 1.0 / c**2))
    w_xy = _terms("w", 0, (f_xixi, xi_y / c), (f_xieta, 1.0 / (s * c)), (f_xi, -e / c**2))
    w_yy = _terms(
        "w", 0, (f_xixi, xi_y**2), (f_xieta, 2.0 * xi_y / s), (f_xi, xi_yy), (f_etaeta, 1 / s**2)
    )
    # lift of gamma_y: Y_k'(0) = Q_k(-1) = (-1)^k
    sign = np.ones((len(eta), 1)) * np.array([(-1.0) ** k for k in range(q)])[None, :]
    lift, lift_xi = Product(X, sign), Product(X1, sign)
    L = _terms("w", 0, (lift, 1.0 / s))
    L_x = _terms("w", 0, (lift_xi, 1.0 / (s * c)))
    L_y = _terms("w", 0, (lift_xi, xi_y / s))
    # shear strain functions: eta P_i(2 xi - 1) P_k(2 eta - 1)
    pg, qg = shear_degrees
    Xg, Xg1, _ = _legendre_1d(pg, xi)
    Qg, Qg1, _ = _legendre_1d(qg, eta)
    Yg, Yg1 = e_ * Qg, Qg + e_ * Qg1
    g, g_xi, g_eta = Product(Xg, Yg), Product(Xg1, Yg), Product(Xg, Yg1)
    layers = _edge_layer_terms(
        planform, edge_layers or EdgeLayers(None, None, None), (Xg, Xg1), (Yg, Yg1), xi, eta
    )
    gamma: dict[str, dict[str, Terms]] = {}
    widths = {}
    for name in ("gx", "gy"):
        v = _terms(name, 0, (g, 1.0))
        v_x = _terms(name, 0, (g_xi, 1.0 / c))
        v_y = _terms(name, 0, (g_xi, xi_y), (g_eta, 1.0 / s))
        offset = g.width
        for width, b, b_x, b_y in layers[name]:
            v += _terms(name, offset, *b)
            v_x += _terms(name, offset, *b_x)
            v_y += _terms(name, offset, *b_y)
            offset += width
        gamma[name] = {"v": v, "x": v_x, "y": v_y}
        widths[name] = offset
    gx, gy = gamma["gx"], gamma["gy"]
    strains = {
        "kx": _scaled(w_xx, -1.0) + gx["x"],
        "ky": L_y + _scaled(w_yy, -1.0) + gy["y"],
        "kxy": L_x + _scaled(w_xy, -2.0) + gx["y"] + gy["x"],
        "gyz": L + gy["v"],
        "gxz": gx["v"],
    }
    rotations = {"psi_x": _scaled(w_x, -1.0) + gx["v"], "psi_y": L + _scaled(w_y, -1.0) + gy["v"]}
    return TrialSpace(
        (("w", p * q), ("gx", widths["gx"]), ("gy", widths["gy"])),
        {"phi": _terms("w", 0, (f, 1.0)), "w_x": w_x, "w_y": w_y},
        strains,
        rotations,
        len(xi),
        f"tensor {p} x {q} (shear {pg} x {qg})",
    )


def trial_space(
    planform: Planform,
    basis: str,
    size: int | tuple[tuple[int, int], tuple[int, int]],
    xi: np.ndarray,
    eta: np.ndarray,
    edge_layers: EdgeLayers | None = None,
) -> TrialSpace:
    """The trial space of ``basis`` at the points (xi, eta).

    ``size`` is n for ``legendre`` and ``qcf``, and ((p, q), (p_g, q_g)) for
    ``tensor`` (with the optional ``edge_layers``).
    """
    if basis == "tensor":
        if isinstance(size, int):
            raise ValueError("the tensor basis takes ((p, q), (p_g, q_g)) degrees")
        return tensor_space(planform, size[0], size[1], xi, eta, edge_layers)
    if not isinstance(size, int):
        raise ValueError(f"the {basis} basis takes an integer number of terms")
    return _polynomial_space(planform, basis, size, xi, eta)
