"""Gauss-Legendre quadrature over the trapezoid, through the unit square.

integral over the wing of f dx dy = sum_g W_g f(x_g, y_g) with
W_g = w_g * s * c(y_g), w_g the tensor Gauss weights on [0, 1]^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from mdo.structure.planform import Planform


@dataclass(frozen=True)
class Quadrature:
    """Gauss points of a planform.

    Attributes
    ----------
    xi, eta : np.ndarray
        Mapped coordinates of the points.
    x, y : np.ndarray
        Physical coordinates [length].
    weight : np.ndarray
        Physical weights W_g [length^2]; they sum to the wing area.
    shape : (int, int)
        (spanwise, chordwise) numbers of points of the tensor rule: point
        g = i_eta * n_xi + i_xi, xi fastest.
    """

    xi: np.ndarray
    eta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    weight: np.ndarray
    shape: tuple[int, int]

    @property
    def size(self) -> int:
        """Number of points."""
        return len(self.weight)


@cache
def gauss_unit(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1] (made once per order, read-only:
    NumPy's ``leggauss`` takes 0.5-1 ms, and every model of a level sequence asks
    for the same few orders)."""
    u, w = np.polynomial.legendre.leggauss(order)
    points, weights = 0.5 * (u + 1.0), 0.5 * w
    points.flags.writeable = weights.flags.writeable = False
    return points, weights


#: Gauss points on an edge strip as wide as it was made for (``levels.STRIP_LAYERS``
#: decay lengths of its layer); ``levels.strip_points`` gives more to a strip beside a
#: thinner layer.
EDGE_POINTS = 10


def graded_unit(
    order: int,
    low: float,
    high: float,
    breaks: tuple[float, ...] = (),
    strip: int = EDGE_POINTS,
) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss rule on [0, 1]: ``strip`` points on [0, low] and on [1 - high, 1],
    ``order`` points in between (no strip where the width is 0).

    ``breaks`` (points inside (0, 1), e.g. the zone edges of a zoned laminate) split
    the pieces further: every piece between consecutive break points gets its own
    rule of the same number of points, so a field that is polynomial on each piece
    is integrated as exactly as a polynomial over the whole interval.
    """
    edges = {0.0, 1.0, *(b for b in breaks if 0.0 < b < 1.0)}
    if low > 0.0:
        edges.add(low)
    if high > 0.0:
        edges.add(1.0 - high)
    points = sorted(edges)
    pieces = []
    for a, b in zip(points, points[1:], strict=False):
        if b - a <= 1e-14:
            continue
        in_strip = b <= low + 1e-14 or a >= 1.0 - high - 1e-14
        u, w = gauss_unit(strip if in_strip else order)
        pieces.append((a + (b - a) * u, (b - a) * w))
    return np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])


def trapezoid_quadrature(
    planform: Planform,
    order_xi: int,
    order_eta: int,
    edges: tuple[float, float] = (0.0, 0.0),
    breaks: tuple[tuple[float, ...], tuple[float, ...]] = ((), ()),
    strips: tuple[int, int] = (EDGE_POINTS, EDGE_POINTS),
) -> Quadrature:
    """Tensor Gauss rule with order_xi chordwise and order_eta spanwise points.

    ``edges`` = (a, b) adds graded strips of mapped width a along the leading
    and trailing edges and b along the tip, for the edge-layer functions.
    ``breaks`` = (chordwise, spanwise) break points (the zone edges of zoned
    layers, ``mdo.structure.zones.field_breaks``): the rule is composite, with
    order_xi (order_eta) points between consecutive breaks. ``strips`` = the Gauss points
    of the leading- and trailing-edge strips and of the tip strip
    (``mdo.structure.levels.strip_points``).
    """
    u, wu = graded_unit(order_xi, edges[0], edges[0], tuple(breaks[0]), strips[0])
    v, wv = graded_unit(order_eta, 0.0, edges[1], tuple(breaks[1]), strips[1])
    xi, eta = (a.ravel() for a in np.meshgrid(u, v))
    w = (wv[:, None] * wu[None, :]).ravel()
    x, y = planform.to_physical(xi, eta)
    return Quadrature(xi, eta, x, y, w * planform.jacobian(eta), (len(v), len(u)))
