"""Problem files: declarative TOML, validated on load, turned into an Aircraft.

Every error names the file, the field and the reason in one line
(``ProblemError``). Layers are numbered from 1 at the midplane, as in the
paper, also in error messages (``layers[1]`` is the innermost layer).
Whole-aircraft weights and inertias are halved onto the one-wing model
(docs/conventions.md).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from mdo.aeroelastic.aerodynamics import Flight
from mdo.aeroelastic.atmosphere import ALTITUDE_RANGE, ALTITUDE_UNITS, SPEED_UNITS, speed_unit
from mdo.structure import levels
from mdo.structure.aircraft import Aircraft, Fuselage, RitzOptions, lambda_a_per_q
from mdo.structure.basis import BASES
from mdo.structure.laminate import Layer, ThicknessField, plane_control_values
from mdo.structure.levels import QCF_MAX_TERMS
from mdo.structure.materials import Material
from mdo.structure.planform import Planform
from mdo.structure.zones import PlyRules, SizingGroup, ZoneGrid, tiling_error, zoned_layer
from mdo.units import UNIT_SYSTEMS

#: Level an ``auto`` file starts from (the coarser ones are pre-asymptotic).
AUTO_START = 1


class ProblemError(ValueError):
    """A problem file is invalid: ``file: field: reason``."""

    def __init__(self, path: str | Path, field: str, reason: str) -> None:
        self.path, self.field, self.reason = str(path), field, reason
        super().__init__(f"{path}: {field}: {reason}")

    def __reduce__(self) -> tuple:
        """Pickle with all three parts (errors cross process boundaries in studies)."""
        return (ProblemError, (self.path, self.field, self.reason))


#: Magnitudes beyond which the arithmetic of the model over- or underflows (squares,
#: fourth powers and products of several inputs must stay inside double precision).
MAGNITUDE = 1e30


def _not_tiny(v: float) -> float:
    if 0.0 < v < 1.0 / MAGNITUDE:
        raise ValueError(
            f"must be at least {1.0 / MAGNITUDE:g} (got {v:g}; smaller values underflow"
            " the arithmetic of the model)"
        )
    return v


Finite = Annotated[float, Field(ge=-MAGNITUDE, le=MAGNITUDE, allow_inf_nan=False)]
Positive = Annotated[
    float, Field(gt=0.0, le=MAGNITUDE, allow_inf_nan=False), AfterValidator(_not_tiny)
]
NonNegative = Annotated[
    float, Field(ge=0.0, le=MAGNITUDE, allow_inf_nan=False), AfterValidator(_not_tiny)
]
SweepAngle = Annotated[float, Field(gt=-80.0, lt=80.0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


def _exactly_one(obj: BaseModel, groups: dict[str, tuple[str, ...]]) -> str:
    """Name of the one complete group of fields given; raises ValueError otherwise."""
    given = {k for k in type(obj).model_fields if getattr(obj, k) is not None}
    complete = [g for g, keys in groups.items() if set(keys) <= given]
    used = [g for g, keys in groups.items() if set(keys) & given]
    if len(complete) == 1 and len(used) == 1:
        return complete[0]
    forms = "; or ".join(", ".join(keys) for keys in groups.values())
    raise ValueError(f"give exactly one complete set of: {forms}")


class PlanformIn(_Strict):
    wing_area: Positive | None = None
    aspect_ratio: Positive | None = None
    taper_ratio: Positive | None = None
    midchord_sweep_deg: SweepAngle | None = None
    root_chord: Positive | None = None
    tip_chord: Positive | None = None
    semi_span: Positive | None = None
    le_sweep_deg: SweepAngle | None = None

    @model_validator(mode="after")
    def _one_form(self) -> PlanformIn:
        _exactly_one(self, PLANFORM_FORMS)
        return self


PLANFORM_FORMS = {
    "paper": ("wing_area", "aspect_ratio", "taper_ratio", "midchord_sweep_deg"),
    "direct": ("root_chord", "tip_chord", "semi_span", "le_sweep_deg"),
}


class MaterialIn(_Strict):
    E1: Positive
    E2: Positive
    nu12: Finite
    G12: Positive
    G13: Positive
    G23: Positive
    weight_density: Positive | None = None
    mass_density: Positive | None = None

    @model_validator(mode="after")
    def _physical(self) -> MaterialIn:
        _exactly_one(self, {"weight": ("weight_density",), "mass": ("mass_density",)})
        if self.nu12 * self.nu12 * self.E2 / self.E1 >= 1.0:
            raise ValueError("nu12 * nu21 = nu12^2 E2 / E1 must be < 1 (positive stiffness)")
        return self


class ThicknessIn(_Strict):
    root_le: Positive | None = None
    root_te: Positive | None = None
    tip_le: Positive | None = None
    bernstein: list[list[Positive]] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> ThicknessIn:
        form = _exactly_one(self, THICKNESS_FORMS)
        if form == "bernstein":
            rows = self.bernstein or []
            if not rows or not rows[0] or any(len(r) != len(rows[0]) for r in rows):
                raise ValueError("bernstein must be a non-empty rectangular array of rows")
        return self


THICKNESS_FORMS = {"plane": ("root_le", "root_te", "tip_le"), "bernstein": ("bernstein",)}


class LayerIn(_Strict):
    material: str
    angle_deg: Finite = 0.0
    thickness: ThicknessIn


class FuselageIn(_Strict):
    boundary: Literal["free", "clamped"]
    nonwing_weight: Positive | None = None
    nonwing_mass: Positive | None = None
    pitch_inertia: Positive | None = None
    pitch_inertia_basis: Literal["weight", "mass"] | None = None
    cg_root_chord_fraction: Finite | None = None
    reference_point: Literal["mass-centre"] | Finite = "mass-centre"

    @model_validator(mode="after")
    def _complete(self) -> FuselageIn:
        if self.boundary == "free":
            _exactly_one(self, {"weight": ("nonwing_weight",), "mass": ("nonwing_mass",)})
            for key in ("pitch_inertia", "pitch_inertia_basis", "cg_root_chord_fraction"):
                if getattr(self, key) is None:
                    raise ValueError(f"{key} is required when boundary = 'free'")
        return self


class NonstructuralIn(_Strict):
    fuel_weight: NonNegative = 0.0
    structure_weight: NonNegative = 0.0
    distribution: Literal["uniform"] = "uniform"


class ReferenceIn(_Strict):
    material: str


#: Largest explicit ``ritz.terms``.
MAX_TERMS = 1000


class RitzIn(_Strict):
    terms: Any = "auto"
    basis: Literal[BASES] = "tensor"  # type: ignore[valid-type]
    # below 0.1 % the error estimate's floor (0.05 %, mdo.refinement) dominates
    tolerance: Annotated[float, Field(ge=1e-3, le=0.1, allow_inf_nan=False)] = 2e-3
    edge_layers: bool = True
    quadrature: (
        Literal["auto"]
        | Annotated[list[Annotated[int, Field(ge=4, le=120)]], Field(min_length=2, max_length=2)]
    ) = "auto"

    @field_validator("terms", mode="before")
    @classmethod
    def _terms(cls, v: Any) -> Any:
        if isinstance(v, str) and v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError(f"must be 'auto' or a valid integer (got {v!r})")
        if not 4 <= v <= MAX_TERMS:
            raise ValueError(
                f"must be 'auto' or an integer greater than or equal to 4 and at most"
                f" {MAX_TERMS} (got {v})"
            )
        return v


class FlightIn(_Strict):
    mach: Annotated[float, Field(gt=1.0, allow_inf_nan=False)]
    speed_of_sound: Positive | None = None
    airspeed: Positive | None = None
    gamma: Annotated[float, Field(gt=1.0, allow_inf_nan=False)] = 1.4
    thickness_term: bool = True
    q_max: Positive | None = None
    lambda_a_max: Positive | None = None
    q_points: Annotated[int, Field(ge=3, le=5000)] = 11

    @model_validator(mode="after")
    def _complete(self) -> FlightIn:
        _exactly_one(self, {"speed": ("speed_of_sound",), "airspeed": ("airspeed",)})
        _exactly_one(self, {"q": ("q_max",), "lambda": ("lambda_a_max",)})
        return self


class EnvelopeIn(_Strict):
    """``[envelope]``: Mach numbers, an altitude band and a dive line of constant EAS."""

    mach: Annotated[list[Annotated[float, Field(gt=1.0, allow_inf_nan=False)]], Field(min_length=1)]
    altitude_unit: Literal[tuple(ALTITUDE_UNITS)]  # type: ignore[valid-type]
    altitude_min: Finite
    altitude_max: Finite
    dive_eas: Positive
    dive_eas_unit: Literal[tuple(SPEED_UNITS)]  # type: ignore[valid-type]
    margin: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)] = 0.15

    @field_validator("mach")
    @classmethod
    def _increasing(cls, v: list[float]) -> list[float]:
        if any(b <= a for a, b in zip(v, v[1:], strict=False)):
            raise ValueError(f"must be strictly increasing (got {v})")
        return v

    @field_validator("altitude_min", "altitude_max")
    @classmethod
    def _tabulated(cls, v: float, info: ValidationInfo) -> float:
        unit = info.data.get("altitude_unit")
        if unit is not None:
            lo, hi = (h / ALTITUDE_UNITS[unit] for h in ALTITUDE_RANGE)
            if not lo <= v <= hi:
                raise ValueError(
                    f"must be within the ICAO standard atmosphere, {lo:.6g} ... {hi:.6g}"
                    f" {unit} (got {v:g})"
                )
        if info.field_name == "altitude_max" and "altitude_min" in info.data:
            if not v > info.data["altitude_min"]:
                raise ValueError(f"must be above altitude_min = {info.data['altitude_min']:g}")
        return v


class VariableIn(_Strict):
    kind: Literal["thickness", "angle"]
    layers: Annotated[list[int], Field(min_length=1)]
    lower: Finite
    upper: Finite
    degree: (
        Annotated[list[Annotated[int, Field(ge=0, le=8)]], Field(min_length=2, max_length=2)] | None
    ) = None

    @field_validator("layers")
    @classmethod
    def _linked(cls, v: list[int], info: ValidationInfo) -> list[int]:
        """Layers from 1; -j (angles, not first) links layer j with the opposite sign."""
        if 0 in v:
            raise ValueError("layers are numbered from 1 (got 0)")
        negative = [j for j in v if j < 0]
        if negative and info.data.get("kind") != "angle":
            raise ValueError(
                f"a negative layer (minus the variable) is for angle variables only (got"
                f" {negative[0]})"
            )
        if v[0] < 0:
            raise ValueError(
                f"the first layer carries the variable and its bounds and must be positive"
                f" (got {v[0]}; list the + layer first, e.g. [{-v[0]}, ...])"
            )
        twice = [j for j in v if [abs(k) for k in v].count(abs(j)) > 1]
        if twice:
            raise ValueError(f"layer {abs(twice[0])} is listed twice")
        return v

    @model_validator(mode="after")
    def _bounds(self) -> VariableIn:
        if self.kind == "thickness" and not self.lower > 0.0:
            raise ValueError(f"lower (the minimum gauge) must be > 0 (got {self.lower})")
        if not self.lower < self.upper:
            raise ValueError(
                f"lower ({self.lower}) must be below upper ({self.upper}): the "
                "bounds exclude every design"
            )
        if self.kind == "angle" and self.degree is not None:
            raise ValueError("degree applies to thickness variables only")
        return self


class DampingIn(_Strict):
    levels: Annotated[int, Field(ge=2, le=60)] = 10
    modes: Annotated[int, Field(ge=1, le=40)] = 6
    margin: Annotated[float, Field(ge=0.0, lt=0.5, allow_inf_nan=False)] = 0.002


class FrequencyIn(_Strict):
    min_first_hz: Positive | None = None
    min_separation_hz: Positive | None = None


class DesignIn(_Strict):
    objective: Literal["max-flutter", "min-weight"]
    weight_budget: Positive | None = None
    weight_budget_ratio: Positive | None = None
    q_required: Positive | None = None
    lambda_a_required: Positive | None = None
    q_cap: Positive | None = None
    envelope_margin: bool = False
    solver: Literal["ipopt", "scp"] = "ipopt"
    variables: Annotated[list[VariableIn], Field(min_length=1)]
    damping: DampingIn = DampingIn()
    frequency: FrequencyIn = FrequencyIn()
    ipopt: dict[str, Annotated[float, Field(allow_inf_nan=False)] | int | str] = {}

    @model_validator(mode="after")
    def _objective(self) -> DesignIn:
        if self.objective == "max-flutter":
            _exactly_one(self, {"budget": ("weight_budget",), "ratio": ("weight_budget_ratio",)})
            if self.q_required is not None or self.lambda_a_required is not None:
                raise ValueError(
                    "q_required / lambda_a_required belong to objective = 'min-weight'"
                )
            if self.envelope_margin:
                raise ValueError("envelope_margin belongs to objective = 'min-weight'")
        else:
            if self.q_cap is not None:
                raise ValueError("q_cap belongs to objective = 'max-flutter'")
            if self.envelope_margin:
                if self.q_required is not None or self.lambda_a_required is not None:
                    raise ValueError(
                        "give q_required, lambda_a_required or envelope_margin = true, not"
                        " several: envelope_margin sets the required q at each Mach number"
                    )
                if self.solver == "scp":
                    raise ValueError("envelope_margin is supported with solver = 'ipopt' only")
            else:
                _exactly_one(self, {"q": ("q_required",), "lambda": ("lambda_a_required",)})
            if self.weight_budget is not None or self.weight_budget_ratio is not None:
                raise ValueError("a weight budget belongs to objective = 'max-flutter'")
        return self


class ZonesIn(_Strict):
    """``[manufacturing.zones]``: ``rows`` or ``span_breaks`` (eta, root to tip) and
    ``columns`` or ``chord_breaks`` (xi, leading to trailing edge), docs/plies.md."""

    rows: Annotated[int, Field(ge=1, le=40)] | None = None
    columns: Annotated[int, Field(ge=1, le=40)] | None = None
    span_breaks: Annotated[list[Finite], Field(max_length=41)] | None = None
    chord_breaks: Annotated[list[Finite], Field(max_length=41)] | None = None

    @field_validator("span_breaks", "chord_breaks")
    @classmethod
    def _tiles(cls, v: list[float] | None) -> list[float] | None:
        why = None if v is None else tiling_error(v)
        if why is not None:
            raise ValueError(f"the zones do not tile the planform: the breaks {why}")
        return v

    @model_validator(mode="after")
    def _one_each(self) -> ZonesIn:
        for count, breaks, what in (
            ("rows", "span_breaks", "spanwise"),
            ("columns", "chord_breaks", "chordwise"),
        ):
            if (getattr(self, count) is None) == (getattr(self, breaks) is None):
                raise ValueError(f"give exactly one of {count} or {breaks} (the {what} zones)")
        return self

    def grid(self) -> ZoneGrid:
        """The zone grid."""
        uniform = ZoneGrid.uniform(self.rows or 1, self.columns or 1)
        xi = tuple(self.chord_breaks) if self.chord_breaks else uniform.xi_breaks
        eta = tuple(self.span_breaks) if self.span_breaks else uniform.eta_breaks
        return ZoneGrid(xi, eta)


class PlyGroupIn(_Strict):
    """One ``[[manufacturing.groups]]``: layers sized together (one count per zone)."""

    layers: Annotated[list[Annotated[int, Field(ge=1)]], Field(min_length=1)]
    min_plies: Annotated[int, Field(ge=0, le=10_000)] = 1
    max_plies: Annotated[int, Field(ge=1, le=10_000)]

    @model_validator(mode="after")
    def _range(self) -> PlyGroupIn:
        if self.min_plies > self.max_plies:
            raise ValueError(
                f"infeasible: min_plies ({self.min_plies}) exceeds max_plies"
                f" ({self.max_plies}), so no integer ply count satisfies the rules"
            )
        return self


#: Two numbers from 1: a balance pair of layers, or a zone (row, column).
_Pair = Annotated[list[Annotated[int, Field(ge=1)]], Field(min_length=2, max_length=2)]


class ManufacturingIn(_Strict):
    """``[manufacturing]``: plies, zones, sized layer groups and layup rules (docs/plies.md)."""

    ply_thickness: Annotated[dict[str, Positive], Field(min_length=1)]
    zones: ZonesIn
    groups: Annotated[list[PlyGroupIn], Field(min_length=1)]
    balance: list[_Pair] = []
    max_drop: Annotated[int, Field(ge=0, le=10_000)] | None = None
    continuity: Literal["nested", "monotone"] = "nested"
    key_zone: _Pair = [1, 1]


def build_manufacturing(spec: ProblemIn, path: str | Path) -> PlyRules | None:
    """The ``PlyRules`` of ``[manufacturing]`` (None without one); cross-field checks.

    Groups linked by a balance pair are merged (one count per zone for all their
    layers, the tighter of their bounds); a rule set that no integer design can
    satisfy (disjoint bounds of a balance pair) is an error naming the rule.
    """
    m = spec.manufacturing
    if m is None:
        return None
    where = "manufacturing"
    for name in m.ply_thickness:
        if name not in spec.materials:
            raise ProblemError(path, f"{where}.ply_thickness.{name}", f"unknown material {name!r}")
    owner: dict[int, int] = {}
    for i, g in enumerate(m.groups, start=1):
        field = f"{where}.groups[{i}].layers"
        for j in g.layers:
            if j > len(spec.layers):
                raise ProblemError(
                    path, field, f"layer {j} does not exist (the file has {len(spec.layers)})"
                )
            if j in owner:
                raise ProblemError(path, field, f"layer {j} is already in groups[{owner[j]}]")
            owner[j] = i
            mat = spec.layers[j - 1].material
            if mat not in m.ply_thickness:
                raise ProblemError(
                    path,
                    f"{where}.ply_thickness",
                    f"no ply thickness for material {mat!r} of the sized layer {j}",
                )
        if len({m.ply_thickness[spec.layers[j - 1].material] for j in g.layers}) > 1:
            raise ProblemError(path, field, "the layers of a group need one ply thickness")
    parent = {i: i for i in range(1, len(m.groups) + 1)}

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for k, (a, b) in enumerate(m.balance, start=1):
        field = f"{where}.balance[{k}]"
        for j in (a, b):
            if j not in owner:
                raise ProblemError(path, field, f"layer {j} is not in a sized group")
        la, lb = spec.layers[a - 1], spec.layers[b - 1]
        if a == b or la.material != lb.material or abs(la.angle_deg + lb.angle_deg) > 1e-9:
            raise ProblemError(
                path,
                field,
                f"layers {a} and {b} ({la.material} at {la.angle_deg:g} deg, {lb.material} at"
                f" {lb.angle_deg:g} deg) are not a balance pair: two layers of one material"
                " at +theta and -theta",
            )
        parent[root(owner[b])] = root(owner[a])
    groups = []
    for r in sorted({root(i) for i in parent}):
        members = [i for i in parent if root(i) == r]
        lo = max(m.groups[i - 1].min_plies for i in members)
        hi = min(m.groups[i - 1].max_plies for i in members)
        layers = tuple(sorted(j for i in members for j in m.groups[i - 1].layers))
        if lo > hi:
            k = next(
                k
                for k, pair in enumerate(m.balance, start=1)
                if owner[pair[0]] in members and owner[pair[1]] in members
            )
            raise ProblemError(
                path,
                f"{where}.balance[{k}]",
                f"infeasible: layers {list(layers)} must hold equal ply counts but their groups"
                f" allow no common count (min_plies {lo} > max_plies {hi})",
            )
        t = m.ply_thickness[spec.layers[layers[0] - 1].material]
        groups.append(SizingGroup(layers, t, lo, hi, f"{where}.groups[{members[0]}]"))
    grid = m.zones.grid()
    key = (m.key_zone[0] - 1, m.key_zone[1] - 1)
    if not (key[0] < grid.rows and key[1] < grid.columns):
        raise ProblemError(
            path,
            f"{where}.key_zone",
            f"zone {m.key_zone} is outside the {grid.rows} x {grid.columns} zone grid",
        )
    balance = tuple((a, b) for a, b in m.balance)
    return PlyRules(grid, tuple(groups), balance, m.max_drop, m.continuity, key)


def _zoned_layers(rules: PlyRules | None, planform: Planform, layers: list[Layer]) -> list[Layer]:
    """The layers with each sized one's thickness replaced by its zone averages."""
    if rules is None:
        return layers
    sized = set(rules.layers)
    return [
        zoned_layer(layer, rules.grid, planform) if j in sized else layer
        for j, layer in enumerate(layers, start=1)
    ]


def _check_zoned_design(spec: ProblemIn, path: str | Path) -> None:
    """[design] thickness variables of zoned layers have one value per zone (no degree)."""
    if spec.manufacturing is None or spec.design is None:
        return
    sized = {j for g in spec.manufacturing.groups for j in g.layers}
    for i, var in enumerate(spec.design.variables, start=1):
        zoned = sorted(sized & {abs(j) for j in var.layers})
        if var.kind == "thickness" and var.degree is not None and zoned:
            raise ProblemError(
                path,
                f"design.variables[{i}].degree",
                f"layer {zoned[0]} is zoned by [manufacturing]: its thickness has one value"
                " per zone, not a Bernstein degree",
            )


#: A problem name: it names the results folder, so a plain file name.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


class ProblemIn(_Strict):
    name: str
    title: str = ""
    units: Literal["in-lbf-s", "SI"]
    planform: PlanformIn
    materials: dict[str, MaterialIn]
    layers: Annotated[list[LayerIn], Field(min_length=1)]
    shear_correction: Positive = 1.0
    fuselage: FuselageIn
    nonstructural: NonstructuralIn = NonstructuralIn()
    reference: ReferenceIn
    ritz: RitzIn = RitzIn()
    flight: FlightIn | None = None
    envelope: EnvelopeIn | None = None
    design: DesignIn | None = None
    manufacturing: ManufacturingIn | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not NAME_PATTERN.fullmatch(v):
            raise ValueError(
                f"must be a plain file name of at most 100 letters, digits, '_', '-' or '.',"
                f" starting with a letter or digit (it names the results folder; got {v!r})"
            )
        return v


@dataclass(frozen=True)
class Envelope:
    """The ``[envelope]`` of a problem in model units (docs/envelope.md).

    Attributes
    ----------
    mach : tuple of float
        Mach numbers, ascending.
    altitude_min, altitude_max : float
        Altitude band [m, geopotential].
    dive_eas : float
        Dive line: the largest equivalent airspeed [length/s].
    margin : float
        Required flutter margin on EAS (0.15: flutter EAS >= 1.15 dive EAS).
    altitude_unit, eas_unit : str
        Units of the file, used to report (``ALTITUDE_UNITS``, ``SPEED_UNITS``).
    gamma : float
        Ratio of specific heats of the piston theory (from ``[flight]``, else 1.4).
    thickness_term : bool
        Piston-theory thickness term (from ``[flight]``, else on).
    q_points : int
        Seed points of each flutter sweep (from ``[flight]``, else 11).
    """

    mach: tuple[float, ...]
    altitude_min: float
    altitude_max: float
    dive_eas: float
    margin: float
    altitude_unit: str
    eas_unit: str
    gamma: float
    thickness_term: bool
    q_points: int


@dataclass(frozen=True)
class Problem:
    """A loaded problem.

    Attributes
    ----------
    path : Path
        The file.
    spec : ProblemIn
        The validated content.
    aircraft : Aircraft
        The model input in consistent units.
    flight : Flight or None
        The flight condition of the flutter sweep, when the file has one.
    warnings : tuple of str
        Values that are valid but implausible (``plausibility_warnings``).
    envelope : Envelope or None
        The flight envelope of ``mdo envelope``, when the file has one.
    manufacturing : PlyRules or None
        The zones and layup rules of ``[manufacturing]`` (``mdo plies``); its sized
        layers are zoned in ``aircraft``.
    """

    path: Path
    spec: ProblemIn
    aircraft: Aircraft
    flight: Flight | None
    warnings: tuple[str, ...] = ()
    envelope: Envelope | None = None
    manufacturing: PlyRules | None = None


_UNION_TAGS = ("function-after", "bool", "float", "constrained-float", "int", "str")


def _field_name(loc: tuple[Any, ...], data: Any = None) -> str:
    """('layers', 0, 'thickness') -> 'layers[1].thickness' (layers counted from 1).

    Pydantic puts union-member tags (``float``, ``literal['mass-centre']``) in
    ``loc``; they are dropped unless they are keys of the input ``data`` (a
    material may be called ``float`` or ``T300[ud]``).
    """
    out, node = "", data
    for item in loc:
        if isinstance(item, int):
            out += f"[{item + 1}]"
            node = node[item] if isinstance(node, list) and 0 <= item < len(node) else None
            continue
        if isinstance(node, dict) and item in node:
            node = node[item]
        elif item in _UNION_TAGS or "[" in str(item):
            continue
        else:
            node = None
        out += ("." if out else "") + str(item)
    return out or "(file)"


def set_value(data: dict[str, Any], key: str, value: Any) -> None:
    """Set a dotted key (``layers[5].angle_deg``, layers counted from 1) in raw data.

    Missing tables are created, as TOML dotted keys do, so optional tables such
    as ``[ritz]`` can be overridden; validation then rejects unknown names.
    """
    target: Any = data
    parts = key.replace("]", "").replace("[", ".").split(".")
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(target, list):
            idx = int(part) - 1
            if not 0 <= idx < len(target):
                raise KeyError(key)
            if last:
                target[idx] = value
            target = target[idx]
        elif isinstance(target, dict):
            if last:
                target[part] = value
            else:
                target = target.setdefault(part, {})
        else:
            raise KeyError(key)


def load_problem(path: str | Path, overrides: dict[str, Any] | None = None) -> Problem:
    """Read, validate and convert a problem file.

    Parameters
    ----------
    path : str or Path
        TOML problem file.
    overrides : dict, optional
        Dotted keys to replace before validation (e.g. ``{"ritz.terms": 30}``).

    Raises
    ------
    ProblemError
        On unreadable files, TOML syntax, schema or physical-consistency errors.
    """
    path = Path(path)
    try:
        # utf-8-sig: a byte-order mark written by some editors is not TOML
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except OSError as exc:
        raise ProblemError(path, "(file)", f"cannot read: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProblemError(path, "(file)", f"not valid TOML: {exc}") from None
    for key, value in (overrides or {}).items():
        try:
            set_value(data, key, value)
        except (KeyError, ValueError, TypeError):
            raise ProblemError(path, key, "no such field to set") from None
    return problem_from_data(data, path)


def problem_from_data(data: dict[str, Any], path: str | Path = "<data>") -> Problem:
    """Validate parsed TOML data; see ``load_problem``."""
    try:
        spec = ProblemIn.model_validate(data)
    except ValidationError as exc:
        # An unknown key (a typo) explains the "Field required" it usually comes with.
        errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
        field = _field_name(errors[0]["loc"], data)
        # Each member of a union fails separately: "should be 'mass-centre' or a finite number".
        reasons = dict.fromkeys(
            e["msg"].removeprefix("Value error, ")
            for e in errors
            if _field_name(e["loc"], data) == field
        )
        first, *rest = reasons
        msg = first + "".join(f" or {r.removeprefix('Input should be ')}" for r in rest)
        raise ProblemError(path, field, msg) from None
    aircraft = build_aircraft(spec, path)
    flight = build_flight(spec.flight, aircraft)
    if spec.design is not None:
        _check_design(spec, path, flight)
    envelope = build_envelope(spec.envelope, spec.flight, aircraft)
    _check_zoned_design(spec, path)
    rules = build_manufacturing(spec, path)
    warnings = plausibility_warnings(spec, path)
    return Problem(Path(path), spec, aircraft, flight, warnings, envelope, rules)


#: Plausible (lowest, highest) weight density and E1 of a structural material, per
#: unit system: foam cores (~30 kg/m^3, E ~ 10 MPa) to tungsten and boron fibres.
PLAUSIBLE = {
    "SI": {"weight_density": (1e2, 3e6), "E1": (1e6, 1e13)},
    "in-lbf-s": {"weight_density": (3e-4, 1.0), "E1": (1e2, 1e9)},
}

#: Mach numbers where first-order piston theory is used (M^2 >> 1; below real-gas effects).
PISTON_MACH = (1.4, 10.0)


def plausibility_warnings(spec: ProblemIn, path: str | Path) -> tuple[str, ...]:
    """Valid values that no real wing has: materials in the wrong units, or a Mach
    number outside first-order piston theory."""
    out = []
    unit = UNIT_SYSTEMS[spec.units]
    for name, m in spec.materials.items():
        weight = m.weight_density if m.weight_density is not None else m.mass_density * unit.g
        for key, (lo, hi) in PLAUSIBLE[spec.units].items():
            v = weight if key == "weight_density" else m.E1
            if not lo <= v <= hi:
                what = f"{unit.force}/{unit.length}^3" if key == "weight_density" else unit.pressure
                out.append(
                    f"{path}: materials.{name}.{key} = {v:g} {what} is not a plausible"
                    f" structural material in {spec.units} units ({lo:g} ... {hi:g}):"
                    " is the file in the other unit system?"
                )
    machs = [("flight.mach", spec.flight.mach)] if spec.flight is not None else []
    if spec.envelope is not None:
        machs += [(f"envelope.mach[{i}]", m) for i, m in enumerate(spec.envelope.mach, start=1)]
    for key, mach in machs:
        if not PISTON_MACH[0] <= mach <= PISTON_MACH[1]:
            out.append(
                f"{path}: {key} = {mach:g} is outside {PISTON_MACH[0]:g} ..."
                f" {PISTON_MACH[1]:g}, where first-order piston theory describes the airloads"
            )
    return tuple(out)


def _check_design(spec: ProblemIn, path: str | Path, flight: Flight | None) -> None:
    """Cross-field checks of [design]: layers exist, a flight condition is given
    (``[envelope]`` for ``envelope_margin``, else ``[flight]``)."""
    if spec.design.envelope_margin:
        if spec.envelope is None:
            raise ProblemError(
                path,
                "design.envelope_margin",
                "needs an [envelope] section (the Mach numbers, altitudes and dive line)",
            )
    elif flight is None:
        raise ProblemError(path, "design", "optimization needs a [flight] section")
    count = len(spec.layers)
    for i, var in enumerate(spec.design.variables, start=1):
        for j in map(abs, var.layers):
            if j > count:
                raise ProblemError(
                    path,
                    f"design.variables[{i}].layers",
                    f"layer {j} does not exist (the file has {count})",
                )


def build_flight(flight: FlightIn | None, aircraft: Aircraft) -> Flight | None:
    """Flight condition in model units; lambda_a_max is converted with Eq. (44)."""
    if flight is None:
        return None
    speed = flight.airspeed if flight.airspeed is not None else flight.mach * flight.speed_of_sound
    q_max = flight.q_max
    if q_max is None:
        q_max = flight.lambda_a_max / lambda_a_per_q(aircraft)
    return Flight(flight.mach, speed, flight.gamma, flight.thickness_term, q_max, flight.q_points)


def build_envelope(
    envelope: EnvelopeIn | None, flight: FlightIn | None, aircraft: Aircraft
) -> Envelope | None:
    """Envelope in model units: altitudes in metres, the dive EAS in length/s.

    The piston-theory settings (gamma, thickness term, seed points) are those of
    ``[flight]``, or its defaults when the file has none.
    """
    if envelope is None:
        return None
    piston = flight or FlightIn.model_construct()  # its defaults, unvalidated
    metres = ALTITUDE_UNITS[envelope.altitude_unit]
    return Envelope(
        tuple(envelope.mach),
        envelope.altitude_min * metres,
        envelope.altitude_max * metres,
        envelope.dive_eas * speed_unit(envelope.dive_eas_unit, aircraft.units),
        envelope.margin,
        envelope.altitude_unit,
        envelope.dive_eas_unit,
        piston.gamma,
        piston.thickness_term,
        piston.q_points,
    )


def build_aircraft(spec: ProblemIn, path: str | Path) -> Aircraft:
    """Convert validated input to the model's consistent units (whole aircraft halved)."""
    units = UNIT_SYSTEMS[spec.units]
    g = units.g
    planform = _planform(spec.planform, path)
    materials = {
        name: Material(
            name,
            m.E1,
            m.E2,
            m.nu12,
            m.G12,
            m.G13,
            m.G23,
            m.mass_density if m.mass_density is not None else m.weight_density / g,
        )
        for name, m in spec.materials.items()
    }
    layers = []
    for j, layer in enumerate(spec.layers, start=1):
        if layer.material not in materials:
            raise ProblemError(
                path,
                f"layers[{j}].material",
                f"unknown material {layer.material!r}; defined: {', '.join(materials) or 'none'}",
            )
        th = layer.thickness
        if th.bernstein is not None:
            control = np.array(th.bernstein, dtype=float)
        else:
            control = plane_control_values(planform, th.root_le, th.root_te, th.tip_le)
            if control[1, 1] <= 0.0:
                raise ProblemError(
                    path,
                    f"layers[{j}].thickness",
                    "the plane through root_le, root_te and "
                    f"tip_le is {control[1, 1]:.4g} <= 0 at the tip trailing edge",
                )
        field = ThicknessField(control.shape[1] - 1, control.shape[0] - 1)
        layers.append(
            Layer(materials[layer.material], field, control, math.radians(layer.angle_deg))
        )
    if spec.reference.material not in materials:
        raise ProblemError(
            path, "reference.material", f"unknown material {spec.reference.material!r}"
        )
    layers = _zoned_layers(build_manufacturing(spec, path), planform, layers)
    fus = spec.fuselage
    if fus.boundary == "free":
        mass = fus.nonwing_mass if fus.nonwing_mass is not None else fus.nonwing_weight / g
        inertia = (
            fus.pitch_inertia / g if fus.pitch_inertia_basis == "weight" else fus.pitch_inertia
        )
        fuselage = Fuselage(
            "free", 0.5 * mass, 0.5 * inertia, fus.cg_root_chord_fraction * planform.root_chord
        )
    else:
        fuselage = Fuselage("clamped", 0.0, 0.0, 0.0)
    ns = spec.nonstructural
    m_ns = 0.5 * (ns.fuel_weight + ns.structure_weight) / g / planform.area
    ref_point = None if fus.reference_point == "mass-centre" else float(fus.reference_point)
    ritz = _ritz_options(spec.ritz, planform, layers, spec.shear_correction, path)
    return Aircraft(
        spec.name,
        units,
        planform,
        tuple(layers),
        spec.shear_correction,
        m_ns,
        fuselage,
        ref_point,
        materials[spec.reference.material],
        ritz,
    )


def _ritz_options(
    r: RitzIn, planform: Planform, layers: list[Layer], kappa: float, path: str | Path
) -> RitzOptions:
    """The first level of an ``auto`` file, or the level of an explicit ``terms``."""
    if isinstance(r.terms, int) and r.basis != "tensor" and r.terms % 2:
        raise ProblemError(
            path, "ritz.terms", f"must be even for basis {r.basis!r} (got {r.terms})"
        )
    if isinstance(r.terms, int) and r.basis == "qcf" and r.terms > QCF_MAX_TERMS:
        raise ProblemError(
            path,
            "ritz.terms",
            f"{r.terms} > {QCF_MAX_TERMS}: the qcf basis is linearly dependent beyond"
            f" {QCF_MAX_TERMS} terms; use basis = 'tensor'",
        )
    quad = None if r.quadrature == "auto" else (r.quadrature[0], r.quadrature[1])
    auto = r.terms == "auto"
    edges = (
        levels.edge_layers(planform, layers, kappa)
        if r.basis == "tensor" and r.edge_layers
        else None
    )
    if auto:
        return levels.level(planform, layers, r.basis, AUTO_START, quad, True, r.tolerance, edges)
    if r.basis == "tensor":
        i = levels.index_for_terms(planform, r.basis, r.terms)
        return levels.level(planform, layers, r.basis, i, quad, False, r.tolerance, edges)
    return levels.polynomial_options(layers, r.basis, r.terms, quad, False, r.tolerance)


def _planform(p: PlanformIn, path: str | Path) -> Planform:
    if p.wing_area is not None:
        return Planform.from_paper(
            p.wing_area, p.aspect_ratio, p.taper_ratio, math.radians(p.midchord_sweep_deg)
        )
    return Planform(p.root_chord, p.tip_chord, p.semi_span, math.radians(p.le_sweep_deg))
