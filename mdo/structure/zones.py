"""Zoned laminates: piecewise-constant layer thickness over a grid of planform zones.

A manufacturable laminate is made of plies of one cured thickness, dropped in
steps between zones. The zones are the rectangles of a grid on the mapped unit
square (docs/conventions.md): rows from the root to the tip (breaks in
eta = y / s), columns from the leading to the trailing edge (breaks in
xi = (x - LE(y)) / c(y)). On the planform a row is a spanwise band between two
chords and a column a band between two constant-chord-fraction lines (the
lines a spar or a ply-drop line follows), so every zone is a quadrilateral.

``ZonedField`` is a thickness field with the interface of
``mdo.structure.laminate.ThicknessField``: t(xi, eta) = E(xi, eta) @ control
with E the (points, zones) matrix of zone indicator functions, the control
values the zone thicknesses (rows root to tip, columns LE to TE, row-major as
a Bernstein control array). Inside a zone the thickness is constant, so
dt/dxi = 0 there (``basis_dxi`` is zero): the thickness-slope term of piston
theory (Eq. 16) does not see the steps at the zone edges (docs/plies.md).
The Gauss rule of the model gets the zone edges as break points
(``field_breaks``, ``mdo.structure.quadrature``), so every zone is integrated
by its own Gauss rule and the piecewise-constant fields exactly.

``PlyRules`` are the manufacturing rules of ``[manufacturing]`` (docs/plies.md):
ply counts per zone for groups of layers, a minimum and maximum count per
group, balance pairs, the largest number of plies dropped between adjacent
zones and the ply continuity. ``rule_violations`` checks a design against them
independently of how it was found; ``footprints`` and ``stacking`` read the
counts as nested plies.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mdo.structure.laminate import Layer, ThicknessField
from mdo.structure.planform import Planform

#: Ply continuity rules (docs/plies.md).
CONTINUITY = ("nested", "monotone")

#: Gauss points per direction and zone of the exact zone averages of a Bernstein
#: field (integrates degree 2 * 12 - 1 = 23 exactly: any field a file can give).
AVERAGE_POINTS = 12


def tiling_error(breaks: Sequence[float]) -> str | None:
    """Why the break list of one direction does not tile [0, 1] into zones, or None.

    The breaks must start at 0, end at 1 and increase strictly (every zone has
    a positive width); anything else leaves part of the planform in no zone or
    in two.
    """
    b = [float(v) for v in breaks]
    if len(b) < 2:
        return f"needs at least the two ends 0 and 1 (got {b})"
    if b[0] != 0.0:
        return f"must start at 0 (got {b[0]:g}: the strip below {b[0]:g} is in no zone)"
    if b[-1] != 1.0:
        return f"must end at 1 (got {b[-1]:g}: the strip above {b[-1]:g} is in no zone)"
    for lo, hi in zip(b, b[1:], strict=False):
        if not hi > lo:
            return (
                f"must increase strictly (got {lo:g} then {hi:g}: zones would overlap or"
                " have no width)"
            )
    return None


@dataclass(frozen=True)
class ZoneGrid:
    """A grid of zones on the mapped unit square.

    Attributes
    ----------
    xi_breaks : tuple of float
        Chordwise breaks 0 = xi_0 < ... < xi_C = 1 (columns, leading edge first).
    eta_breaks : tuple of float
        Spanwise breaks 0 = eta_0 < ... < eta_R = 1 (rows, root first).

    Zone (row i, column j) is [xi_j, xi_j+1) x [eta_i, eta_i+1), numbered
    z = i C + j (row-major, as the control values of a thickness field).
    """

    xi_breaks: tuple[float, ...]
    eta_breaks: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("xi_breaks", "eta_breaks"):
            why = tiling_error(getattr(self, name))
            if why is not None:
                raise ValueError(f"{name} {why}")

    @classmethod
    def uniform(cls, rows: int, columns: int) -> ZoneGrid:
        """``rows`` equal spanwise bands times ``columns`` equal chordwise bands."""
        return cls(
            tuple(np.linspace(0.0, 1.0, columns + 1).tolist()),
            tuple(np.linspace(0.0, 1.0, rows + 1).tolist()),
        )

    @property
    def rows(self) -> int:
        """Number of spanwise bands (root to tip)."""
        return len(self.eta_breaks) - 1

    @property
    def columns(self) -> int:
        """Number of chordwise bands (leading to trailing edge)."""
        return len(self.xi_breaks) - 1

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns), the shape of a control array."""
        return self.rows, self.columns

    @property
    def size(self) -> int:
        """Number of zones."""
        return self.rows * self.columns

    @property
    def breaks(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Interior breaks (chordwise, spanwise): the zone edges inside the square."""
        return self.xi_breaks[1:-1], self.eta_breaks[1:-1]

    def locate(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Zone index of each point (half-open zones; xi = 1 or eta = 1 in the last)."""
        col = np.searchsorted(np.asarray(self.xi_breaks[1:-1]), np.asarray(xi), side="right")
        row = np.searchsorted(np.asarray(self.eta_breaks[1:-1]), np.asarray(eta), side="right")
        return np.asarray(row * self.columns + col, dtype=int)

    def row_col(self, zone: int) -> tuple[int, int]:
        """(row, column) of zone number ``zone``."""
        return divmod(int(zone), self.columns)

    def label(self, zone: int) -> str:
        """``R1C2``: row 1 (from the root) and column 2 (from the leading edge), from 1."""
        i, j = self.row_col(zone)
        return f"R{i + 1}C{j + 1}"

    def adjacent(self) -> list[tuple[int, int]]:
        """Pairs (a, b), a < b, of zones sharing an edge: chordwise then spanwise neighbours."""
        R, C = self.shape
        pairs = [(i * C + j, i * C + j + 1) for i in range(R) for j in range(C - 1)]
        return pairs + [(i * C + j, (i + 1) * C + j) for i in range(R - 1) for j in range(C)]

    def away_from(self, key: tuple[int, int]) -> list[tuple[int, int]]:
        """Adjacent pairs (a, b) with b one step farther from zone ``key`` along its row
        or column: the directed edges of the ``monotone`` continuity rule."""
        R, C = self.shape
        r0, c0 = key
        out = []
        for a, b in self.adjacent():
            (ia, ja), (ib, jb) = self.row_col(a), self.row_col(b)
            if ia == ib:  # chordwise neighbours: farther from column c0
                out.append((a, b) if abs(jb - c0) > abs(ja - c0) else (b, a))
            else:
                out.append((a, b) if abs(ib - r0) > abs(ia - r0) else (b, a))
        return out

    def areas(self, planform: Planform) -> np.ndarray:
        """Planform area of each zone [length^2], shape (rows, columns).

        A = int int s c(eta) dxi deta over the zone, c linear in eta: exact.
        """
        xi, eta = np.asarray(self.xi_breaks), np.asarray(self.eta_breaks)
        mid = 0.5 * (eta[1:] + eta[:-1])
        return (
            planform.semi_span
            * (planform.chord(mid) * np.diff(eta))[:, None]
            * np.diff(xi)[None, :]
        )


@dataclass(frozen=True)
class ZonedField:
    """Piecewise-constant thickness over the zones of ``grid`` (module docstring).

    The interface of ``ThicknessField``: ``size``, ``basis``, ``basis_dxi`` and the
    degrees (0: constant within each zone, which is what the automatic Gauss rule
    of ``mdo.structure.levels`` needs per zone).
    """

    grid: ZoneGrid

    degree_xi = 0
    degree_eta = 0

    @property
    def size(self) -> int:
        """Number of control values: one per zone."""
        return self.grid.size

    @property
    def breaks(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The zone edges the Gauss rule must break at (``ZoneGrid.breaks``)."""
        return self.grid.breaks

    def basis(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Zone indicators E, E[g, z] = 1 when point g lies in zone z, shape (npts, zones)."""
        zone = self.grid.locate(np.atleast_1d(xi), np.atleast_1d(eta))
        E = np.zeros((zone.size, self.size))
        E[np.arange(zone.size), zone] = 1.0
        return E

    def basis_dxi(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """dt/dxi inside the zones: zero (the steps at the zone edges are not seen)."""
        return np.zeros((np.atleast_1d(xi).size, self.size))


def field_breaks(layers: Sequence[Layer]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Union of the zone edges (chordwise, spanwise) of every zoned layer: the break
    points of the composite Gauss rule (empty for smooth fields)."""
    xs: set[float] = set()
    es: set[float] = set()
    for layer in layers:
        bx, be = getattr(layer.field, "breaks", ((), ()))
        xs.update(bx)
        es.update(be)
    return tuple(sorted(xs)), tuple(sorted(es))


def zone_averages(
    planform: Planform, field: ThicknessField | ZonedField, control: np.ndarray, grid: ZoneGrid
) -> np.ndarray:
    """Area-weighted mean of a thickness field over each zone [length], (rows, columns).

    t_z = int_z t dA / A_z, by a Gauss rule of ``AVERAGE_POINTS`` per direction
    and zone (exact for a Bernstein field, whose integrand t s c(eta) is a
    polynomial). The zoned laminate of these values weighs what the field weighs,
    zone by zone.
    """
    u, w = np.polynomial.legendre.leggauss(AVERAGE_POINTS)
    u, w = 0.5 * (u + 1.0), 0.5 * w
    out = np.zeros(grid.shape)
    ctrl = np.asarray(control, dtype=float).ravel()
    for i, (e0, e1) in enumerate(zip(grid.eta_breaks, grid.eta_breaks[1:], strict=False)):
        for j, (x0, x1) in enumerate(zip(grid.xi_breaks, grid.xi_breaks[1:], strict=False)):
            xi, eta = (a.ravel() for a in np.meshgrid(x0 + (x1 - x0) * u, e0 + (e1 - e0) * u))
            wt = np.outer(w * (e1 - e0), w * (x1 - x0)).ravel() * planform.jacobian(eta)
            out[i, j] = float(wt @ (field.basis(xi, eta) @ ctrl)) / float(np.sum(wt))
    return out


def zoned_layer(layer: Layer, grid: ZoneGrid, planform: Planform) -> Layer:
    """``layer`` with its thickness field replaced by zone averages on ``grid``."""
    control = zone_averages(planform, layer.field, layer.control, grid)
    return dataclasses.replace(layer, field=ZonedField(grid), control=control)


# --- manufacturing rules ---------------------------------------------------------------


@dataclass(frozen=True)
class SizingGroup:
    """Layers whose ply counts are one variable per zone.

    Attributes
    ----------
    layers : tuple of int
        Layers (from 1 at the midplane) that hold the same number of plies in
        every zone (a declared group, merged with the groups its balance pairs
        link it to).
    ply_thickness : float
        Cured thickness of one ply of their material [length].
    min_plies, max_plies : int
        Bounds on the count in every zone (one side of the midplane).
    source : str
        Field name of the declaration (``manufacturing.groups[1]``), for messages.
    """

    layers: tuple[int, ...]
    ply_thickness: float
    min_plies: int
    max_plies: int
    source: str = ""


@dataclass(frozen=True)
class PlyRules:
    """The manufacturing rules of a zoned laminate (docs/plies.md).

    Attributes
    ----------
    grid : ZoneGrid
        The zones.
    groups : tuple of SizingGroup
        Sized layers; counts are per half-stack (the laminate is symmetric).
    balance : tuple of (int, int)
        Layer pairs whose counts are equal in every zone (+theta / -theta).
    max_drop : int or None
        Largest number of plies (one side of the midplane, summed over the sized
        layers) that may end between two zones sharing an edge; None: no limit.
    continuity : str
        ``"nested"``: counts are read as nested plies (ply k of a layer covers
        every zone with at least k plies), nothing more is required;
        ``"monotone"``: also non-increasing along every row and column away from
        ``key_zone``, so that every ply is one connected piece containing it.
    key_zone : (int, int)
        (row, column) of the thickest zone of the ``monotone`` rule, from 0.
    """

    grid: ZoneGrid
    groups: tuple[SizingGroup, ...]
    balance: tuple[tuple[int, int], ...] = ()
    max_drop: int | None = None
    continuity: str = "nested"
    key_zone: tuple[int, int] = (0, 0)

    @property
    def layers(self) -> list[int]:
        """Every sized layer, ascending."""
        return sorted(j for g in self.groups for j in g.layers)

    def group_of(self, layer: int) -> SizingGroup:
        """The group that sizes ``layer``."""
        return next(g for g in self.groups if layer in g.layers)

    @property
    def key_label(self) -> str:
        """Label of the key zone (``R1C1``)."""
        return self.grid.label(self.key_zone[0] * self.grid.columns + self.key_zone[1])

    def ordered_pairs(self) -> list[tuple[int, int]]:
        """(thicker, thinner) zone pairs the ``monotone`` rule orders (empty for ``nested``)."""
        return self.grid.away_from(self.key_zone) if self.continuity == "monotone" else []


def layer_counts(rules: PlyRules, group_counts: Sequence[np.ndarray]) -> dict[int, np.ndarray]:
    """Per-layer ply counts (rows, columns) from one count array per group."""
    out = {}
    for g, n in zip(rules.groups, group_counts, strict=True):
        for j in g.layers:
            out[j] = np.asarray(n).reshape(rules.grid.shape)
    return out


#: Slack of the rule checks on real-valued counts (LP solutions hold them to ~1e-9).
RULE_SLACK = 1e-6


def rule_violations(rules: PlyRules, counts: dict[int, np.ndarray]) -> list[str]:
    """Every rule a design breaks, one sentence each (empty: all rules hold).

    ``counts`` maps each sized layer to its ply counts (rows, columns). Checked
    directly on the counts: whole plies, each group's bounds, equal counts in a
    group and in each balance pair, at most ``max_drop`` plies ending between
    adjacent zones, and the continuity rule. Real-valued counts (a continuous
    design) are checked as they are, with ``RULE_SLACK``.
    """
    grid = rules.grid
    tol = RULE_SLACK
    flat = {j: np.asarray(n, dtype=float).reshape(-1) for j, n in counts.items()}
    out = [f"layer {j}: no ply counts" for j in rules.layers if j not in flat]
    if out:
        return out
    for j in rules.layers:
        if np.any(np.abs(flat[j] - np.rint(flat[j])) > tol):
            out.append(f"layer {j}: ply counts are not integers")
    for g in rules.groups:
        for j in g.layers:
            n = flat[j]
            for z in np.nonzero((n < g.min_plies - tol) | (n > g.max_plies + tol))[0]:
                out.append(
                    f"layer {j} zone {grid.label(z)}: {n[z]:g} plies outside"
                    f" [{g.min_plies}, {g.max_plies}] ({g.source})"
                )
        for a, b in zip(g.layers, g.layers[1:], strict=False):
            if np.any(np.abs(flat[a] - flat[b]) > tol):
                out.append(f"layers {a} and {b} of one group differ in ply counts")
    for a, b in rules.balance:
        for z in np.nonzero(np.abs(flat[a] - flat[b]) > tol)[0]:
            out.append(
                f"balance pair ({a}, {b}) zone {grid.label(z)}: {flat[a][z]:g} and"
                f" {flat[b][z]:g} plies"
            )
    total = np.array([flat[j] for j in rules.layers])
    for a, b in grid.adjacent() if rules.max_drop is not None else []:
        dropped = float(np.sum(np.abs(total[:, a] - total[:, b])))
        if dropped > rules.max_drop + tol:
            out.append(
                f"{dropped:g} plies end between zones {grid.label(a)} and {grid.label(b)}"
                f" (max_drop {rules.max_drop})"
            )
    key = rules.key_label
    for a, b in rules.ordered_pairs():
        for j in rules.layers:
            if flat[j][b] > flat[j][a] + tol:
                out.append(
                    f"layer {j}: zone {grid.label(b)} holds {flat[j][b]:g} plies, more than"
                    f" {grid.label(a)} ({flat[j][a]:g}) nearer the key zone {key}"
                    " (continuity monotone)"
                )
    return out


def footprints(counts: np.ndarray) -> list[np.ndarray]:
    """The nested-ply reading of one layer's counts: ply k (k = 1, 2, ...) covers the
    zones holding at least k plies; boolean masks of the shape of ``counts``."""
    n = np.rint(np.asarray(counts, dtype=float)).astype(int)
    return [n >= k for k in range(1, int(n.max(initial=0)) + 1)]


def pieces(mask: np.ndarray) -> int:
    """Number of edge-connected pieces of the zones in ``mask`` (rows, columns)."""
    seen = np.zeros_like(mask, dtype=bool)
    R, C = mask.shape
    count = 0
    for start in zip(*np.nonzero(mask), strict=True):
        if seen[start]:
            continue
        count += 1
        stack = [start]
        seen[start] = True
        while stack:
            i, j = stack.pop()
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if 0 <= a < R and 0 <= b < C and mask[a, b] and not seen[a, b]:
                    seen[a, b] = True
                    stack.append((a, b))
    return count


def stacking(
    rules: PlyRules, counts: dict[int, np.ndarray], angles_deg: dict[int, float]
) -> list[dict[str, Any]]:
    """The stacking sequence of each zone, midplane outward (one side; mirrored below).

    Every sized layer lists its plies by name ``L5-k`` (ply k of layer 5 in the
    nested reading, ``footprints``), the longest (k = 1) outermost in the layer
    so that the dropped plies are covered by a continuous one. Unsized layers are
    listed as one entry without plies.
    """
    grid = rules.grid
    out = []
    for z in range(grid.size):
        seq = []
        for j in sorted(angles_deg):
            if j not in counts:
                seq.append({"layer": j, "angle_deg": angles_deg[j], "plies": None})
                continue
            n = int(np.rint(np.asarray(counts[j], dtype=float).reshape(-1)[z]))
            seq.append(
                {
                    "layer": j,
                    "angle_deg": angles_deg[j],
                    "plies": [f"L{j}-{k}" for k in range(n, 0, -1)],
                }
            )
        out.append({"zone": grid.label(z), "sequence": seq})
    return out
