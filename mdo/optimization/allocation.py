"""Where the next unit of laminate weight should go: the budget-allocation LP at a design.

The exact gradient of the flutter q (``optimize.flutter_gradient``) and the
weight of each design variable define a linear program (``convex.allocate``):
the steps within a trust region that spend ``extra`` weight for the largest
predicted gain in q.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mdo.aeroelastic.analysis import analyse_flutter
from mdo.optimization.convex import Allocation, allocate, weight_coefficients
from mdo.optimization.design import laminate_weight_vector
from mdo.optimization.optimize import flutter_gradient
from mdo.problem import ProblemError
from mdo.run import Job
from mdo.structure.modes import AnalysisError

#: Extra weight allocated by default, as a fraction of the designed layers' weight.
DEFAULT_EXTRA = 0.01


@dataclass(frozen=True)
class WeightAllocation:
    """The allocation LP at the start design of a job.

    Attributes
    ----------
    q_flutter : float
        Flutter q of the design [force/length^2].
    extra : float
        Weight allocated [force].
    radius : float
        Trust radius, as a fraction of each variable's scale.
    gradient : np.ndarray
        d q_F / dx of each variable.
    weight_per_unit : np.ndarray
        d W / dx of each variable [force per unit of the variable].
    allocation : Allocation
        Steps, their predicted gains and weights.
    names, units : tuple of str
        Of the variables.
    """

    q_flutter: float
    extra: float
    radius: float
    gradient: np.ndarray
    weight_per_unit: np.ndarray
    allocation: Allocation
    names: tuple[str, ...]
    units: tuple[str, ...]

    def rows(self) -> list[dict[str, Any]]:
        """One record per variable."""
        a = self.allocation
        return [
            {
                "name": n,
                "unit": u,
                "dq_dx": float(gq),
                "weight_per_unit": float(ci),
                "dq_per_weight": float(gq / ci) if ci else None,
                "step": float(d),
                "dq": float(gain),
                "dweight": float(dw),
            }
            for n, u, gq, ci, d, gain, dw in zip(
                self.names,
                self.units,
                self.gradient,
                self.weight_per_unit,
                a.dx,
                a.gain,
                a.weight,
                strict=True,
            )
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "q_flutter": self.q_flutter,
            "extra_weight": self.extra,
            "predicted_dq": self.allocation.predicted,
            "rows": self.rows(),
        }


def weight_allocation(job: Job, extra: float | None, radius: float) -> WeightAllocation:
    """The allocation LP at ``job``'s start design (``extra`` default: DEFAULT_EXTRA of
    the designed weight); raises AnalysisError when the design has no flutter q and
    ProblemError when the requirement is an envelope (``design.envelope_margin``)."""
    if job.spec.conditions:
        raise ProblemError(
            job.problem.path,
            "design.envelope_margin",
            "mdo allocate differentiates the flutter q at one flight condition ([flight]);"
            " this file's requirement is its envelope",
        )
    model, space = job.model, job.space
    x = space.x0
    res = analyse_flutter(model, space.p(x))
    if res.q_flutter is None or res.q_flutter == 0.0:
        raise AnalysisError("the design has no positive flutter q to differentiate")
    grad = flutter_gradient(model, space, x, res)
    w_vec = laminate_weight_vector(model, model.aircraft.units.g)
    c, _ = weight_coefficients(space, w_vec)
    extra = DEFAULT_EXTRA * float(c @ x) if extra is None else extra
    alloc = allocate(space, w_vec, x, grad, extra, radius)
    return WeightAllocation(
        res.q_flutter, extra, radius, grad, c, alloc, tuple(space.names), tuple(space.units)
    )
