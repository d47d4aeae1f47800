"""Gauss-Legendre quadrature over the trapezoid, through the unit square.

integral over the wing of f dx dy = sum_g W_g f(x_g, y_g) with
W_g = w_g * s * c(y_g), w_g the tensor Gauss weights on [0, 1]^2.
"""

from __future__ import annotations

from dataclasses import dataclass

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


def gauss_unit(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1]."""
    u, w = np.polynomial.legendre.leggauss(order)
    return 0.5 * (u + 1.0), 0.5 * w


#: Gauss points on each edge strip of a graded rule.
EDGE_POINTS = 10


def graded_unit(order: int, low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss rule on [0, 1]: ``EDGE_POINTS`` on [0, low] and on [1 - high, 1],
    ``order`` points in between (no strip where the width is 0)."""
    pieces = []
    for a, b, n in (
        (0.0, low, EDGE_POINTS),
        (low, 1.0 - high, order),
        (1.0 - high, 1.0, EDGE_POINTS),
    ):
        if b > a:
            u, w = gauss_unit(n)
            pieces.append((a + (b - a) * u, (b - a) * w))
    return np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])


def trapezoid_quadrature(
    planform: Planform, order_xi: int, order_eta: int, edges: tuple[float, float] = (0.0, 0.0)
) -> Quadrature:
    """Tensor Gauss rule with order_xi chordwise and order_eta spanwise points.

    ``edges`` = (a, b) adds graded strips of mapped width a along the leading
    and trailing edges and b along the tip, for the edge-layer functions.
    """
    u, wu = graded_unit(order_xi, edges[0], edges[0])
    v, wv = graded_unit(order_eta, 0.0, edges[1])
    xi, eta = (a.ravel() for a in np.meshgrid(u, v))
    w = (wv[:, None] * wu[None, :]).ravel()
    x, y = planform.to_physical(xi, eta)
    return Quadrature(xi, eta, x, y, w * planform.jacobian(eta), (len(v), len(u)))
