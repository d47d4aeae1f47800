"""Design variables: which entries of the parameter vector p the optimizer moves.

A design variable is either one Bernstein control value of a thickness field
or a ply angle; linked layers share one variable, and a ply angle may be
linked with the opposite sign (a +theta/-theta pair: layer -j gets minus the
variable). p = p_fixed + P x with a constant matrix P of entries 0, 1 and
(angles only) -1, x in problem units (length, rad). Bounds on control
values bound the thickness everywhere (convex hull), so the minimum gauge
holds over the whole planform, not only at control points. The laminate weight
is linear in x and evaluated exactly (the Gauss rule integrates the
polynomial thickness fields exactly).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mdo.structure.aircraft import Aircraft
from mdo.structure.laminate import Layer, ThicknessField
from mdo.structure.model import ParameterLayout, StructuralModel


@dataclass(frozen=True)
class VariableGroup:
    """One declared group of design variables.

    Attributes
    ----------
    kind : str
        ``"thickness"`` (every control value of the layers' fields) or ``"angle"``.
    layers : tuple of int
        Layers (from 1 at the midplane) that share these variables; -j (angles
        only, not first) links layer j with the opposite sign: its ply angle is
        minus the variable.
    lower, upper : float
        Bounds [length] or [rad].
    degree : tuple of int or None
        Bernstein degree (xi, eta) the thickness field is raised to first.
    """

    kind: str
    layers: tuple[int, ...]
    lower: float
    upper: float
    degree: tuple[int, int] | None = None


@dataclass(frozen=True)
class DesignSpace:
    """The affine map x -> p and the bounds of x.

    Attributes
    ----------
    names : tuple of str
        Name of each variable (the parameter name of its first layer).
    units : tuple of str
        Unit of each variable.
    P : np.ndarray
        (len(p), len(x)) matrix of 0, 1 and -1 (angles linked with the opposite sign).
    p_fixed : np.ndarray
        p with the design entries zeroed.
    x0, lower, upper : np.ndarray
        Start and bounds.
    scale : np.ndarray
        Typical magnitude of each variable (the NLP works on x / scale).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    P: np.ndarray
    p_fixed: np.ndarray
    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    scale: np.ndarray

    def p(self, x: np.ndarray) -> np.ndarray:
        """Parameter vector of design x."""
        return self.p_fixed + self.P @ x

    @property
    def size(self) -> int:
        """Number of design variables."""
        return len(self.x0)


def elevate(control: np.ndarray, degree_xi: int, degree_eta: int) -> np.ndarray:
    """Exact Bernstein degree elevation of a control array to (degree_xi, degree_eta)."""
    c = np.asarray(control, dtype=float)
    for axis, target in ((1, degree_xi), (0, degree_eta)):
        while c.shape[axis] - 1 < target:
            p = c.shape[axis] - 1
            c = np.moveaxis(c, axis, 0)
            i = np.arange(p + 2)[:, None] / (p + 1)
            pad = np.zeros((1, c.shape[1]))
            c = i * np.vstack([pad, c]) + (1 - i) * np.vstack([c, pad])
            c = np.moveaxis(c, 0, axis)
        if c.shape[axis] - 1 > target:
            raise ValueError(f"cannot lower the degree of a thickness field to {target}")
    return c


def prepare_aircraft(aircraft: Aircraft, groups: list[VariableGroup]) -> Aircraft:
    """Raise the thickness fields of designed layers to the requested degree (exactly)."""
    layers = list(aircraft.layers)
    for g in groups:
        if g.kind != "thickness" or g.degree is None:
            continue
        for j in g.layers:
            layer = layers[j - 1]
            ctrl = elevate(layer.control, *g.degree)
            layers[j - 1] = Layer(layer.material, ThicknessField(*g.degree), ctrl, layer.angle)
    return dataclasses.replace(aircraft, layers=tuple(layers))


def design_space(
    aircraft: Aircraft, layout: ParameterLayout, p0: np.ndarray, groups: list[VariableGroup]
) -> DesignSpace:
    """Build the map x -> p for ``groups`` (linked layers must have equal field shapes).

    A linked variable starts at the signed mean of its entries, x0 = mean(sign_i p0_i),
    and its bounds are those of the first layer's value: a layer linked with the
    opposite sign lies in [-upper, -lower].
    """
    columns, signs, names, units, x0, lo, hi, scale = [], [], [], [], [], [], [], []
    length = aircraft.units.length
    for g in groups:
        if g.kind == "thickness":
            if min(g.layers) < 1:
                raise ValueError("thickness variables link layers with the same sign only")
            slices = [layout.thickness[j - 1] for j in g.layers]
            sizes = {sl.stop - sl.start for sl in slices}
            if len(sizes) != 1:
                raise ValueError(
                    f"linked layers {list(g.layers)} have thickness fields of different shapes"
                )
            for k in range(sizes.pop()):
                idx = [sl.start + k for sl in slices]
                columns.append(idx)
                signs.append([1.0] * len(idx))
                names.append(layout.names[idx[0]])
                units.append(length)
                start = float(np.mean(p0[idx]))
                x0.append(start)
                scale.append(max(abs(start), g.upper, 1e-12))
                lo.append(g.lower)
                hi.append(g.upper)
        else:
            idx = [layout.angle[abs(j) - 1] for j in g.layers]
            sign = [1.0 if j > 0 else -1.0 for j in g.layers]
            columns.append(idx)
            signs.append(sign)
            names.append(layout.names[idx[0]])
            units.append("rad")
            x0.append(float(np.mean(np.array(sign) * p0[idx])))
            scale.append(1.0)
            lo.append(g.lower)
            hi.append(g.upper)
    flat = [i for idx in columns for i in idx]
    if len(flat) != len(set(flat)):
        twice = next(i for i in flat if flat.count(i) > 1)
        raise ValueError(f"parameter {layout.names[twice]} is in two design variables")
    P = np.zeros((len(p0), len(columns)))
    for c, (idx, sign) in enumerate(zip(columns, signs, strict=True)):
        P[idx, c] = sign
    p_fixed = p0 * (np.abs(P).sum(axis=1) == 0)
    return DesignSpace(
        tuple(names),
        tuple(units),
        P,
        p_fixed,
        np.array(x0),
        np.array(lo),
        np.array(hi),
        np.array(scale),
    )


def laminate_weight_vector(model: StructuralModel, g: float) -> np.ndarray:
    """w with laminate weight of both wings = w . p (thickness entries; exact).

    Weight = 2 wings x g x 2 sum_j rho_j int t_j dA (both halves of each stack).
    """
    quad = model.quadrature
    w = np.zeros(model.layout.size)
    for layer, sl in zip(model.aircraft.layers, model.layout.thickness, strict=True):
        E = layer.field.basis(quad.xi, quad.eta)
        w[sl] = 2.0 * g * 2.0 * layer.material.density * (quad.weight @ E)
    return w


@dataclass(frozen=True)
class Move:
    """A small change of a design that keeps its laminate weight and its bounds.

    Attributes
    ----------
    label : str
        What moves, e.g. ``"layer5.t[0,1] off its bound"``.
    kind : str
        ``"angle"`` (one ply angle, either way), ``"between"`` (one free thickness
        variable against another, either way) or ``"off bound"`` (a thickness variable at
        a bound into the interior, against the first free one).
    dx : np.ndarray
        The change of x [problem units].
    """

    label: str
    kind: str
    dx: np.ndarray


def weight_neutral_moves(
    space: DesignSpace, x: np.ndarray, weights: np.ndarray, step: float, angle_step: float
) -> list[Move]:
    """The moves of a derivative-free check of an optimum x: each changes one variable
    by ``step`` [length] (thickness) or ``angle_step`` [rad] (angle) and, for a thickness,
    a free thickness variable by what keeps the weight ``weights @ x``
    (``weights`` = dW/dx, ``P^T laminate_weight_vector``).

    At a local optimum whose only active flutter constraint is the onset's, none of
    them raises the flutter q (docs/optimization.md). A variable within 1e-6 of its
    range from a bound counts as at the bound; with no free thickness variable there
    are no thickness moves.
    """
    room = 1e-6 * (space.upper - space.lower)
    low, up = x <= space.lower + room, x >= space.upper - room
    angle = np.array([u == "rad" for u in space.units])
    free = np.flatnonzero(~low & ~up & ~angle)
    moves = []
    for i in np.flatnonzero(angle):
        for sign in (1.0, -1.0):
            if not (up[i] if sign > 0 else low[i]):
                dx = np.zeros(space.size)
                dx[i] = sign * angle_step
                moves.append(Move(f"{space.names[i]} {sign:+g} step", "angle", dx))
    for a in free:
        for b in free[free > a]:
            for sign in (1.0, -1.0):
                dx = np.zeros(space.size)
                dx[a], dx[b] = sign * step, -sign * step * weights[a] / weights[b]
                label = f"{space.names[a]} {sign:+g} step against {space.names[b]}"
                moves.append(Move(label, "between", dx))
    for i in np.flatnonzero((low | up) & ~angle) if free.size else ():
        dx = np.zeros(space.size)
        sign = 1.0 if low[i] else -1.0
        dx[i], dx[free[0]] = sign * step, -sign * step * weights[i] / weights[free[0]]
        moves.append(Move(f"{space.names[i]} off its bound", "off bound", dx))
    return moves
