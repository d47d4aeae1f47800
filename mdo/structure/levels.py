"""Nested discretisation levels: the sequence of trial spaces that ``terms = "auto"`` walks.

Each level is a ``RitzOptions``. Consecutive levels of one basis nest (every
trial function of a level is one of the next), so Rayleigh-Ritz frequencies
fall monotonically along the sequence and the change between two levels
measures the discretisation error (``mdo.refinement``).

* ``tensor``: chordwise and spanwise numbers of w functions (p, q) grow with a
  base degree d over ``TENSOR_DEGREES``; the longer side of the wing gets more,
  q / p = (s / c_mean)^0.6 (a 5:1 strip takes 4 x 11, a square 8 x 8). The
  shear-strain fields use the same (p, q).
* ``legendre``, ``qcf``: n over ``POLYNOMIAL_TERMS`` (qcf stops at 30, where its
  power family becomes linearly dependent).

The Gauss rule follows the level unless the problem file fixes it: p + 4 plus
1.5 times the highest thickness-field degree chordwise (the bending stiffness
is cubic in the thickness), q + 4 plus the same spanwise, which integrates the
polynomial part of every stiffness and mass integrand exactly and leaves margin
for the rational terms of the trapezoid map (``tests/test_levels.py`` checks
the rule against a much finer one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mdo.structure.aircraft import RitzOptions
from mdo.structure.basis import EdgeLayers
from mdo.structure.laminate import Layer, fibre_angle_from_x, stiffness_fields
from mdo.structure.planform import Planform
from mdo.structure.quadrature import EDGE_POINTS

#: Base degrees d of the tensor levels.
TENSOR_DEGREES = (4, 5, 6, 7, 8, 10, 12, 14, 17, 20, 24)

#: Exponent of the planform's span / mean-chord ratio in q / p.
ASPECT_EXPONENT = 0.6

#: Levels of the legendre and qcf bases (n, even).
POLYNOMIAL_TERMS = (12, 16, 20, 26, 34, 44, 56, 72, 90, 110)

#: Highest n of the qcf basis (linearly dependent beyond, docs/conventions.md).
QCF_MAX_TERMS = 30

#: Highest tensor degree (w functions p q <= 24 x 41 on the most elongated wings):
#: Legendre products stay well conditioned far beyond; the limit is cost.
MAX_TENSOR_DEGREE = 41


#: Edges whose shear layer is wider than this fraction of the chord (leading and
#: trailing edges) or of the semi-span (tip) are left to the polynomials.
LAYER_LIMIT = 0.05

#: Width of a graded quadrature strip in decay lengths (e^-12 = 6e-6 at its end).
STRIP_LAYERS = 12.0

#: Widest graded strip (mapped coordinates).
MAX_STRIP = 0.25

#: Growth of an edge strip's Gauss points with the ratio of its width to the thinnest
#: decay length along it, and its points beyond half the degree across it
#: (``strip_points``).
STRIP_POINTS_EXPONENT = 0.3
STRIP_POINTS_OVER_HALF_DEGREE = 3


def edge_layers(
    planform: Planform, layers: Sequence[Layer], shear_correction: float
) -> tuple[EdgeLayers, tuple[float, float]]:
    """Free-edge shear-layer lengths l = sqrt(D66 / A_nn) of the nominal laminate.

    A_nn is A44 along the leading and trailing edges (normal x) and A55 along
    the tip (normal y), evaluated at the ends of each edge; an edge is enriched
    when l is below ``LAYER_LIMIT`` of the chord (semi-span) at both ends.
    Returns the layers and the widths of the graded quadrature strips.
    """
    xi = np.array([0.0, 0.0, 1.0, 1.0])
    eta = np.array([0.0, 1.0, 0.0, 1.0])
    t = [layer.field.basis(xi, eta) @ layer.control.ravel() for layer in layers]
    thetas = [fibre_angle_from_x(layer.angle, planform.midchord_sweep) for layer in layers]
    D, A = stiffness_fields([layer.material for layer in layers], thetas, t, shear_correction)
    l_x = np.sqrt(D["66"] / A["44"])  # root LE, tip LE, root TE, tip TE
    l_y = np.sqrt(D["66"] / A["55"])
    chord = planform.chord(eta)
    s = planform.semi_span

    def pair(values: np.ndarray, scale: np.ndarray) -> tuple[float, float] | None:
        ok = bool(np.all(values / scale < LAYER_LIMIT))
        return (float(values[0]), float(values[1])) if ok else None

    lead = pair(l_x[[0, 1]], chord[[0, 1]])
    trail = pair(l_x[[2, 3]], chord[[2, 3]])
    tip = pair(l_y[[1, 3]], np.array([s, s]))
    chordwise = [max(v) / planform.tip_chord for v in (lead, trail) if v is not None]
    strips = (
        min(MAX_STRIP, STRIP_LAYERS * max(chordwise)) if chordwise else 0.0,
        min(MAX_STRIP, STRIP_LAYERS * max(tip) / s) if tip is not None else 0.0,
    )
    return EdgeLayers(lead, trail, tip), strips


def strip_points(
    planform: Planform,
    layers: EdgeLayers | None,
    strips: tuple[float, float],
    degrees: tuple[int, int] | None,
) -> tuple[int, int]:
    """Gauss points of the leading- and trailing-edge strips and of the tip strip.

    A strip is ``STRIP_LAYERS`` decay lengths wide for the thickest layer along its edges,
    and ``EDGE_POINTS`` integrate that layer next to low-degree polynomials. A strip
    gets more points for two reasons:
    - a thinner layer in the same strip is steeper there: the decay length varies along
      an edge, and the leading and trailing edges share one width. This asks for
      ceil(EDGE_POINTS (r / STRIP_LAYERS)^0.3) points, r the largest ratio of the strip's
      physical width to a decay length at the ends of its edges;
    - the w functions of degree p across the strip (the chordwise degree for the
      leading- and trailing-edge strips, the spanwise one for the tip strip) ask for
      ceil(p / 2) + 3.

    The strip takes the larger count. Measured against 24 points in the eleventh session:
    - with 10 points, AN1's first frequencies were 2e-5 off (r = 62: its trailing-edge
      layer at the tip is 16 times thinner than its leading-edge one at the root);
    - with 10 points, the flutter q of a random AN1 variant was 2.9e-4 off at 10x13 and
      3.2e-3 at 24x31, and that of the off-axis square (r = 12) 1e-5 at 24x24;
    - with 10 points, OR1 at 12x15 was within 1e-8.

    That error is common to all levels, so no level-to-level estimate sees it
    (``tests/test_levels.py``).
    """

    def count(ratios: list[float], degree: int) -> int:
        growth = (max(ratios, default=STRIP_LAYERS) / STRIP_LAYERS) ** STRIP_POINTS_EXPONENT
        steep = math.ceil(EDGE_POINTS * growth - 1e-9)
        return max(EDGE_POINTS, steep, math.ceil(degree / 2) + STRIP_POINTS_OVER_HALF_DEGREE)

    if layers is None:
        return EDGE_POINTS, EDGE_POINTS
    p, q = degrees or (0, 0)
    chord = planform.chord(np.array([0.0, 1.0]))
    chordwise = [
        strips[0] * chord[k] / edge[k]
        for edge in (layers.leading, layers.trailing)
        if edge is not None
        for k in (0, 1)
    ]
    tip = [strips[1] * planform.semi_span / length for length in layers.tip or ()]
    return count(chordwise, p), count(tip, q)


def tensor_degrees(planform: Planform, d: int) -> tuple[int, int]:
    """(p, q) of base degree d: d along the shorter side, more along the longer one."""
    ratio = planform.semi_span / (0.5 * (planform.root_chord + planform.tip_chord))
    longer = min(MAX_TENSOR_DEGREE, max(d, round(d * max(ratio, 1.0 / ratio) ** ASPECT_EXPONENT)))
    return (d, longer) if ratio >= 1.0 else (longer, d)


def auto_quadrature(layers: Sequence[Layer], p: int, q: int) -> tuple[int, int]:
    """Gauss points (chordwise, spanwise) for p x q w functions (module docstring)."""
    dx = max(layer.field.degree_xi for layer in layers)
    de = max(layer.field.degree_eta for layer in layers)
    return (p + 4 + math.ceil(1.5 * dx), q + 4 + math.ceil(1.5 * de))


def polynomial_degree(n: int) -> int:
    """Highest total degree of n functions in the Table 1 triangle."""
    return math.ceil((math.sqrt(8 * n + 1) - 1) / 2)


def level(
    planform: Planform,
    layers: Sequence[Layer],
    basis: str,
    index: int,
    quadrature: tuple[int, int] | None,
    auto: bool,
    tolerance: float,
    edges: tuple[EdgeLayers, tuple[float, float]] | None = None,
) -> RitzOptions:
    """Level ``index`` of ``basis``; ``quadrature`` None chooses the Gauss rule.

    ``edges`` is the output of ``edge_layers`` (``tensor`` only).
    """
    if basis == "tensor":
        p, q = tensor_degrees(planform, TENSOR_DEGREES[index])
        quad = quadrature or auto_quadrature(layers, p, q)
        layers_, strips = edges if edges is not None else (None, (0.0, 0.0))
        degrees = ((p, q), (p, q))
        return RitzOptions(
            p * q, basis, quad, degrees, auto, tolerance, quadrature is None, layers_, strips
        )
    return polynomial_options(layers, basis, POLYNOMIAL_TERMS[index], quadrature, auto, tolerance)


def polynomial_options(
    layers: Sequence[Layer],
    basis: str,
    n: int,
    quadrature: tuple[int, int] | None,
    auto: bool,
    tolerance: float,
) -> RitzOptions:
    """legendre / qcf with n terms (on the sequence or not); ``quadrature`` None chooses it."""
    d = polynomial_degree(n)
    quad = quadrature or auto_quadrature(layers, d + 2, d + 2)
    return RitzOptions(n, basis, quad, None, auto, tolerance, quadrature is None)


def count(basis: str) -> int:
    """Number of levels of ``basis``."""
    if basis == "tensor":
        return len(TENSOR_DEGREES)
    if basis == "qcf":
        return sum(1 for n in POLYNOMIAL_TERMS if n <= QCF_MAX_TERMS)
    return len(POLYNOMIAL_TERMS)


def index_for_terms(planform: Planform, basis: str, terms: int) -> int:
    """The smallest level with at least ``terms`` w functions (the last one if none)."""
    for i in range(count(basis)):
        if _size(planform, basis, i) >= terms:
            return i
    return count(basis) - 1


def sizes(planform: Planform, basis: str) -> list[int]:
    """Numbers of w functions of the levels of ``basis``, coarse to fine."""
    return [_size(planform, basis, i) for i in range(count(basis))]


def _size(planform: Planform, basis: str, index: int) -> int:
    """Number of w functions of level ``index``."""
    if basis == "tensor":
        p, q = tensor_degrees(planform, TENSOR_DEGREES[index])
        return p * q
    return POLYNOMIAL_TERMS[index]


def refined(planform: Planform, layers: Sequence[Layer], ritz: RitzOptions) -> RitzOptions | None:
    """The next level after ``ritz`` (None at the end of the sequence)."""
    i = index_of(planform, ritz)
    if i is None or i + 1 >= count(ritz.basis):
        return None
    return neighbour(planform, layers, ritz, i + 1)


def neighbour(
    planform: Planform, layers: Sequence[Layer], ritz: RitzOptions, index: int
) -> RitzOptions:
    """Level ``index`` of the sequence ``ritz`` belongs to (same quadrature rule and edges)."""
    quad = None if ritz.auto_quadrature else ritz.quadrature
    edges = None if ritz.edge_layers is None else (ritz.edge_layers, ritz.edge_strips)
    return level(planform, layers, ritz.basis, index, quad, ritz.auto, ritz.tolerance, edges)


def index_of(planform: Planform, ritz: RitzOptions) -> int | None:
    """Position of ``ritz`` in its basis's sequence (None when it is off the sequence)."""
    for i in range(count(ritz.basis)):
        if _size(planform, ritz.basis, i) != ritz.terms:
            continue
        if ritz.basis != "tensor" or (
            ritz.degrees is not None
            and ritz.degrees[0] == tensor_degrees(planform, TENSOR_DEGREES[i])
        ):
            return i
    return None
