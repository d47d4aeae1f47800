"""Discretisation error estimates and automatic level selection (``terms = "auto"``).

The levels of a basis nest (``mdo.structure.levels``), so a quantity f (a natural
frequency, the flutter q) computed on levels with N_0 < N_1 < ... w functions
converges as a sequence. Ritz solutions of plates with re-entrant stress
fields (the clamped-free root corners, the shear layers along free edges)
converge algebraically, |f_k - f_inf| = C N_k^-a. The estimator assumes
a = A_DEFAULT = 0.75 (the slowest tail rate measured against the
independent references is 0.8, on the swept tapered orthotropic plate; the
level-to-level changes are too irregular, as p and q grow in uneven steps, to
trust a fitted higher rate), and a lower rate where the last
three levels show one (d_k = |f_k - f_{k-1}| / |f_k|):

    d_k / d_{k-1} = (N_{k-1}^-a - N_k^-a) / (N_{k-2}^-a - N_{k-1}^-a),

a = min(A_DEFAULT, max(A_MIN, fitted a)). Then

    e_k = d_k / ((N_k / N_{k-1})^a - 1)              (level k, the finest known)
    e_k = d_{k+1} rho^a / (rho^a - 1), rho = N_{k+1} / N_k   (one finer known),

times ``SAFETY`` = 1.25 (the factor of Roache's grid convergence index for three or
more grids), never less than the last change itself, nor than ``FLOOR``: errors
common to all levels (the modal truncation of the flutter matrices, the fixed decay
lengths of the edge-layer functions, quadrature) do not show in level-to-level
changes; measured against the independent references they stay below 0.03 %.

Where the last three levels oscillate (their two changes of opposite sign), the
estimate is at least half their range, as for oscillatory convergence in Stern et
al., "Comprehensive approach to verification and validation of CFD simulations",
J. Fluids Eng. 123 (2001) 793-802: there the last change can be small by chance.
Measured on 35 random variants of OR1 and AN1 (sweep, taper, aspect ratio, ply
angles) against the level three steps finer, the tail estimate alone missed five:
the flutter q of an OR1 variant went 102.60, 102.07, 102.10 (its last change implied
0.11 %, the true error was 0.16 %), and slow tails came out 1.15-1.45 times the
estimate (docs/verification.md, "The estimate on random designs"). A last change of
the flutter q below ``STALL`` = 0.1 times the one before is treated the same way: the
algebraic model cannot shrink a change that fast, so that change is small by chance,
errors of opposite sign cancelling as in an oscillation (the natural frequencies, which
decrease monotonically with the level, have no such rule; an OR1 variant went
54.81, 54.68, 54.680 on 6x7, 7x9 and 8x10+edge, its last change 0.002 % after 0.23 %,
and converges to 54.649: 0.057 % off, against the floor's 0.05 %).

The flutter q's estimate is at least that of the natural frequencies of the elastic
modes its mechanism names (``flutter_values``, ``flutter_estimate``): the q of a random
swept GE plate changed by 0.017 % from 7x9 to 8x10+edge, an estimate of 0.11 %, while
the first frequency was still 0.35 % off and the q 0.22 % (FE 4.6254, 8x10 4.6355).
Errors of opposite sign can cancel in q, not in the frequencies it is made of.

An ``auto`` analysis starts at the file's level and refines until the
estimate of the first elastic frequencies (or of the flutter q) is within the
tolerance, after at least ``MIN_LEVELS`` levels, and reports the finest level it
computed. An explicit level is
analysed as given, its estimate from the next coarser and finer levels.
``tests/test_refinement.py`` checks that the estimate bounds the true error
against converged independent references.

The flutter levels that only feed the estimate are not searched from q = 0
(``refined_flutter``, a ``Continuation``): the first level's onset is continued onto
them (``mdo.aeroelastic.analysis.continued_onset``), and the reported level is
searched in full; where its search contradicts the continuation, every level is
searched (docs/conventions.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar

import numpy as np

from mdo.aeroelastic.aerodynamics import Flight
from mdo.files import json_number
from mdo.structure import levels
from mdo.structure.aircraft import Aircraft, RitzOptions
from mdo.structure.model import StructuralModel, build_structural_model
from mdo.structure.modes import AnalysisError, Modes, free_vibration
from mdo.structure.planform import Planform

if TYPE_CHECKING:  # the flutter search (and SciPy's optimizers) load only for flutter
    from mdo.aeroelastic.analysis import Onset
    from mdo.aeroelastic.flutter import FlutterResult

#: Lowest fitted convergence exponent a (in the number of w functions).
A_MIN = 0.5

#: Highest exponent the estimate credits (also used when only two levels are known).
A_DEFAULT = 0.75

#: Smallest relative error an estimate reports (module docstring).
FLOOR = 5e-4

#: Factor on the implied tail error (module docstring): the factor of Roache's grid
#: convergence index for three or more grids (P. J. Roache, "Perspective: a method for
#: uniform reporting of grid refinement studies", J. Fluids Eng. 116, 1994, 405-413).
SAFETY = 1.25

#: Ratio of two consecutive level-to-level changes below which the last one counts as
#: small by chance, and the estimate is at least half the range of the three levels, as
#: for an oscillation (module docstring). At the level steps of the sequences (1.2-1.6x
#: the w functions) the algebraic model with a <= A_DEFAULT shrinks a change by 0.6-0.85
#: per level at equal steps (0.36 at a 1.5x step followed by a 1.2x one); a ratio of 0.1
#: takes a rate of N^-5 at 1.5x steps, faster at smaller ones. Random OR1 variants
#: stalled at 0.01-0.06 with true errors 1.15-1.34 times the estimate of their last
#: change (docs/verification.md, "The stall rule").
STALL = 0.1

#: Levels ``terms = "auto"`` computes at least before it may stop. The first levels of
#: the sequence can be pre-asymptotic: an OR1 variant's flutter q went 116.83, 116.76,
#: 116.78 on 5x5, 6x6 and 7x7+edge (an estimate of 0.098 %), then 116.62 on 8x8, and
#: converges to 116.56 (the 7x7 value 0.19 % off; benchmarks/random_designs.py).
MIN_LEVELS = 4

#: Elastic frequencies an estimate covers (the issue's "first six").
FREQUENCY_COUNT = 6

R = TypeVar("R")
S = TypeVar("S")


@dataclass(frozen=True)
class Estimate:
    """Estimated relative discretisation error of the reported quantities.

    Attributes
    ----------
    error : np.ndarray
        Relative error estimate of each quantity (inf where it could not be
        estimated, e.g. flutter found on one level and not on the next).
    tolerance : float
        The target.
    levels : tuple of str
        The levels computed, coarse to fine (``RitzOptions.label``).
    history : tuple of np.ndarray
        The quantities on each of those levels.
    reported : str
        The level whose values are reported.
    stopped : str
        Why the estimate is above the tolerance although refining was the remedy: the
        level sequence ends there, the next level failed, or an explicit level is off
        the nested sequence ("" otherwise, and where the estimate is within the
        tolerance).
    continued : tuple of str
        The levels whose quantities were continued from a neighbouring level
        (``Continuation``: the flutter onset followed onto them) instead of analysed in
        full; the reported level never is.
    """

    error: np.ndarray
    tolerance: float
    levels: tuple[str, ...]
    history: tuple[np.ndarray, ...]
    reported: str
    stopped: str = ""
    continued: tuple[str, ...] = ()

    @property
    def worst(self) -> float:
        """Largest relative error estimate (0 when there is no quantity)."""
        return float(np.max(self.error)) if self.error.size else 0.0

    @property
    def within_tolerance(self) -> bool:
        """True when every estimate is at or below the tolerance."""
        return self.worst <= self.tolerance

    def warning(self, what: str) -> str | None:
        """One line for the user when the estimate exceeds the tolerance, else None."""
        if self.within_tolerance:
            return None
        worst = "unknown" if not math.isfinite(self.worst) else f"{100 * self.worst:.2g} %"
        advice = self.stopped or "raise ritz.terms or use terms = 'auto'"
        return (
            f"warning: estimated discretisation error of the {what} is {worst}, above the"
            f" tolerance {100 * self.tolerance:.2g} % (level {self.reported}); {advice}"
        )

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "relative": [json_number(e) for e in self.error],
            "worst": json_number(self.worst),
            "tolerance": self.tolerance,
            "within_tolerance": self.within_tolerance,
            "reported_level": self.reported,
            "levels": list(self.levels),
            "history": [[json_number(v) for v in h] for h in self.history],
            "stopped": self.stopped,
            "continued_levels": list(self.continued),
        }


def _changes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|b - a| / |b| elementwise; 0 where equal or both missing, inf where one is missing."""
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.abs(b - a) / np.abs(b)
    same = (np.isnan(a) & np.isnan(b)) | (a == b)  # both missing, or equal (e.g. q = 0)
    d = np.where(same, 0.0, d)
    return np.where(np.isnan(d), np.inf, d)


def error_bound(
    history: list[np.ndarray],
    sizes: list[int],
    index: int,
    stall: float | np.ndarray | None = STALL,
) -> np.ndarray:
    """Relative error estimate of ``history[index]`` from its neighbours (module docstring).

    ``history`` holds the quantities of consecutive nested levels, coarse to
    fine, all of one length, and ``sizes`` their numbers of w functions; NaN
    marks a missing quantity (no flutter found). ``stall``: the ratio of the last two
    changes below which the last one counts as small by chance, one for all quantities
    or one each (None or 0: never, for quantities that converge monotonically,
    ``refined_modes``).
    """
    if len(history) < 2:
        return np.full(len(history[index]), np.inf)
    d = [None] + [_changes(history[i - 1], history[i]) for i in range(1, len(history))]
    k = index + 1 if index + 1 < len(history) else index  # the last change used
    a = np.full(len(d[k]), A_DEFAULT)
    if k >= 2:
        a = np.minimum(a, _exponent(d[k - 1], d[k], sizes[k - 2], sizes[k - 1], sizes[k]))
    growth = (sizes[k] / sizes[k - 1]) ** a
    tail = d[k] / (growth - 1.0) * (growth if k > index else 1.0)
    est = np.maximum(FLOOR, np.maximum(d[k], SAFETY * tail))
    if k < 2:
        return est
    with np.errstate(invalid="ignore"):  # inf * 0 where a change is missing
        stalls = np.zeros(len(d[k]), bool) if stall is None else d[k] < stall * d[k - 1]
    return np.maximum(est, _unsettled(history[k - 2 : k + 1], stalls, index - k + 2))


def _unsettled(three: list[np.ndarray], stalls: np.ndarray, index: int) -> np.ndarray:
    """Half the range of three consecutive levels where they oscillate (the two changes of
    opposite sign) or ``stalls``, relative to level ``index`` of the three; 0 elsewhere
    (module docstring)."""
    f0, f1, f2 = three
    with np.errstate(invalid="ignore", divide="ignore"):
        swings = (f2 - f1) * (f1 - f0) < 0.0
        half = 0.5 * (np.fmax(np.fmax(f0, f1), f2) - np.fmin(np.fmin(f0, f1), f2))
        return np.where(swings | stalls, half / np.abs(three[index]), 0.0)


def _exponent(d_coarse: np.ndarray, d_fine: np.ndarray, n0: int, n1: int, n2: int) -> np.ndarray:
    """Fitted a of C N^-a from two consecutive changes (elementwise), at most A_DEFAULT.

    A faster fitted rate is not credited, so the root is only sought below A_DEFAULT
    (and SciPy's root finder is loaded only then).
    """

    def ratio(a: float) -> float:
        return (n1**-a - n2**-a) / (n0**-a - n1**-a)

    out = np.empty(len(d_fine))
    for i, (dc, df) in enumerate(zip(d_coarse, d_fine, strict=True)):
        if not (np.isfinite(dc) and np.isfinite(df)) or dc <= 0.0:
            out[i] = A_MIN if df > 0.0 else A_DEFAULT
            continue
        r = df / dc
        if r >= ratio(A_MIN):
            out[i] = A_MIN
        elif r <= ratio(A_DEFAULT):
            out[i] = A_DEFAULT
        else:
            import scipy.optimize

            out[i] = scipy.optimize.brentq(lambda a, r=r: ratio(a) - r, A_MIN, A_DEFAULT)
    return out


@dataclass(frozen=True)
class Refined(Generic[R]):
    """An analysis on the reported level, with its error estimate.

    Attributes
    ----------
    model : StructuralModel
        The model of the reported level.
    result : Modes or FlutterResult
        The analysis on that level.
    estimate : Estimate
        Its discretisation error.
    """

    model: StructuralModel
    result: R
    estimate: Estimate


def at_level(aircraft: Aircraft, ritz: RitzOptions) -> Aircraft:
    """The same aircraft discretised on another level."""
    return dataclasses.replace(aircraft, ritz=ritz)


def finer(aircraft: Aircraft) -> Aircraft | None:
    """The aircraft on the next finer level (None at the end of the sequence)."""
    nxt = levels.refined(aircraft.planform, aircraft.layers, aircraft.ritz)
    return None if nxt is None else at_level(aircraft, nxt)


def coarser(aircraft: Aircraft) -> Aircraft | None:
    """The aircraft on the next coarser level (None at the start or off the sequence)."""
    ritz = aircraft.ritz
    i = levels.index_of(aircraft.planform, ritz)
    if i is None or i == 0:
        return None
    return at_level(aircraft, levels.neighbour(aircraft.planform, aircraft.layers, ritz, i - 1))


@dataclass(frozen=True)
class Continuation(Generic[R, S]):
    """A cheaper way to the quantities of a neighbouring level than analysing it afresh.

    Attributes
    ----------
    seed : callable
        Result of a full analysis -> the state to continue (None: nothing to continue).
    step : callable
        (model of another level, state) -> the state continued onto that model (None when
        it cannot be: that level is then analysed in full).
    values : callable
        State -> the 1-D array of quantities the estimate covers.
    """

    seed: Callable[[R], S | None]
    step: Callable[[StructuralModel, S], S | None]
    values: Callable[[S], np.ndarray]


@dataclass(frozen=True)
class _Run(Generic[R, S]):
    """One level: its aircraft and model, the full result (None where continued), the
    quantities and the state a continuation carries on from."""

    aircraft: Aircraft
    model: StructuralModel
    result: R | None
    values: np.ndarray
    state: S | None


#: Relative difference within which a continued quantity is the full analysis's: both
#: are refined to 1e-12 (``refine_crossing``), so anything larger is another crossing.
SAME_QUANTITY = 1e-8


def refine(
    aircraft: Aircraft,
    flight: Flight | None,
    analyse: Callable[[StructuralModel], R],
    quantities: Callable[[R], np.ndarray],
    continuation: Continuation[R, S] | None = None,
    stall: float | np.ndarray | None = STALL,
    combine: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Refined[R]:
    """Analyse ``aircraft`` on the levels its options ask for and estimate the error.

    Parameters
    ----------
    aircraft : Aircraft
        With ``ritz.auto``: refine from its level until the estimate is within
        ``ritz.tolerance`` (or the sequence ends); otherwise analyse its level
        and estimate from the neighbouring ones.
    flight : Flight or None
        Flight condition of the models.
    analyse : callable
        Model -> result.
    quantities : callable
        Result -> the 1-D array of quantities the estimate covers.
    continuation : Continuation or None
        With one, every level but the reported one is continued from the level below
        (or, for the neighbours of an explicit level, from that level) where it can be.
        An ``auto`` procedure then analyses the level it stops at in full; where that
        analysis does not give the continued quantities (another crossing, say), or
        gives nothing to continue from (``seed`` None), every level is analysed in full
        as without a continuation (each once: those analysed before are kept).
    stall : float, array or None
        ``error_bound``'s stall ratio (None: the quantities converge monotonically).
    combine : callable or None
        Estimates of all the quantities -> the estimates reported (and compared with the
        tolerance); None reports them all.
    """
    reported = combine or (lambda err: err)

    analysed: dict[str, _Run[R, S]] = {}  # the levels analysed in full, by label

    def run(
        ac: Aircraft, start: S | None = None, model: StructuralModel | None = None
    ) -> _Run[R, S]:
        if start is None and ac.ritz.label in analysed:  # the fallback's levels done before
            return analysed[ac.ritz.label]
        model = model or build_structural_model(ac, flight)
        if start is not None and continuation is not None:
            try:
                state = continuation.step(model, start)
            except AnalysisError:
                state = None  # analysed in full below: that says whether the level works
            if state is not None:
                return _Run(ac, model, None, _array(continuation.values(state)), state)
        res = analyse(model)
        seed = None if continuation is None else continuation.seed(res)
        analysed[ac.ritz.label] = _Run(ac, model, res, _array(quantities(res)), seed)
        return analysed[ac.ritz.label]

    if aircraft.ritz.auto:
        runs, stopped = _auto_levels(aircraft, run, continuation is not None, stall, reported)
        last = runs[-1]
        if last.result is None:  # continued: the reported level is analysed in full
            runs[-1] = run(last.aircraft, model=last.model)
            if runs[-1].state is None or not _same(runs[-1].values, last.values):
                runs, stopped = _auto_levels(aircraft, run, False, stall, reported)
        index = len(runs) - 1
    else:
        level = run(aircraft)
        runs, stopped = [], ""
        lower = coarser(aircraft)
        if lower is not None:
            runs.append(run(lower, level.state))
        runs.append(level)
        index = len(runs) - 1
        upper = finer(aircraft)
        if upper is not None:
            try:
                runs.append(run(upper, level.state))
            except AnalysisError as exc:  # e.g. qcf conditioning: estimate from below
                stopped = f"the next level, {upper.ritz.label}, failed ({exc})"
        if levels.index_of(aircraft.planform, aircraft.ritz) is None:  # no neighbours
            stopped = _off_sequence(aircraft.ritz, aircraft.planform)
    history = _aligned([r.values for r in runs])
    err = reported(error_bound(history, _sizes(runs), index, stall))
    est = Estimate(
        err,
        aircraft.ritz.tolerance,
        tuple(r.aircraft.ritz.label for r in runs),
        tuple(history),
        runs[index].aircraft.ritz.label,
        stopped if float(np.max(err, initial=0.0)) > aircraft.ritz.tolerance else "",
        tuple(r.aircraft.ritz.label for r in runs if r.result is None),
    )
    return Refined(runs[index].model, runs[index].result, est)


def _off_sequence(ritz: RitzOptions, planform: Planform) -> str:
    """Why an explicit level off its basis's nested sequence has no error estimate."""
    n = ", ".join(str(k) for k in levels.sizes(planform, ritz.basis))
    return (
        f"{ritz.label} is not a level of the nested sequence of basis '{ritz.basis}'"
        f" ({n} w functions), so no neighbouring level gives an estimate: use one of those"
        " or terms = 'auto'"
    )


def _auto_levels(
    aircraft: Aircraft,
    run: Callable[..., _Run],
    continued: bool,
    stall: float | np.ndarray | None,
    reported: Callable[[np.ndarray], np.ndarray],
) -> tuple[list[_Run], str]:
    """The levels of an ``auto`` procedure from the file's, refined until the estimate of
    the finest is within the tolerance after at least MIN_LEVELS levels (or the sequence
    ends, or the next level fails), and why it stopped above the tolerance ("" if not).
    With ``continued`` each level after the first is continued from the one below;
    ``stall`` is ``error_bound``'s, ``reported`` ``refine``'s ``combine``."""
    runs = [run(aircraft)]
    while True:
        nxt = finer(runs[-1].aircraft)
        if nxt is None:
            return runs, "the level sequence ends there"
        try:
            runs.append(run(nxt, runs[-1].state if continued else None))
        except AnalysisError as exc:
            if len(runs) < 2:
                raise
            # the finest levels of some planforms are ill-conditioned: report the
            # finest level that worked, with its estimate and the reason
            return runs, f"the next level, {nxt.ritz.label}, failed ({exc})"
        history = _aligned([r.values for r in runs])
        err = reported(error_bound(history, _sizes(runs), len(runs) - 1, stall))
        if len(runs) >= MIN_LEVELS and float(np.max(err, initial=0.0)) <= aircraft.ritz.tolerance:
            return runs, ""


def _array(values: np.ndarray) -> np.ndarray:
    return np.asarray(values, dtype=float)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """True when two arrays of quantities agree to SAME_QUANTITY (NaN only with NaN)."""
    return a.shape == b.shape and bool(
        np.allclose(a, b, rtol=SAME_QUANTITY, atol=0.0, equal_nan=True)
    )


def _sizes(runs: list[_Run]) -> list[int]:
    return [r.aircraft.ritz.terms for r in runs]


def _aligned(values: list[np.ndarray]) -> list[np.ndarray]:
    """Trim to the shortest length (coarse levels may have fewer modes)."""
    n = min(len(v) for v in values)
    return [v[:n] for v in values]


def elastic_frequencies(modes: Modes, count: int = FREQUENCY_COUNT) -> np.ndarray:
    """The first ``count`` elastic natural frequencies [Hz]."""
    return modes.frequencies_hz[modes.rigid : modes.rigid + count]


def flutter_values(result: FlutterResult) -> np.ndarray:
    """The quantities of a flutter estimate: [q_flutter, f_a, f_b], f_a and f_b the natural
    frequencies [Hz] of the elastic modes its mechanism names (``elastic_modes``,
    ascending; NaN where it names fewer, and all NaN without an onset)."""
    from mdo.aeroelastic.analysis import elastic_modes

    if result.q_flutter is None:
        return np.full(3, np.nan)
    return _named_values(result.q_flutter, elastic_modes(result), result.natural_hz)


def _named_values(q: float, modes: tuple[int, ...], natural_hz: np.ndarray | None) -> np.ndarray:
    """[q, f_a, f_b] of ``flutter_values`` from the indices of the named modes."""
    f = [np.nan, np.nan]
    for slot, j in enumerate(modes[:2]):
        if natural_hz is not None and j < len(natural_hz):
            f[slot] = float(natural_hz[j])
    return np.array([q, *f])


#: ``error_bound``'s stall ratio for each of ``flutter_values``: the q's (``STALL``), none
#: for the natural frequencies (``refined_modes``).
FLUTTER_STALL = np.array([STALL, 0.0, 0.0])


def flutter_estimate(err: np.ndarray) -> np.ndarray:
    """The reported estimate of ``flutter_values``: [that of q, but at least that of each
    named natural frequency] (module docstring). A frequency estimate that is not finite
    (a mode named on some levels only) is left out; q's own is kept as it is."""
    named = err[1:][np.isfinite(err[1:])]
    return np.array([max(float(err[0]), float(np.max(named, initial=0.0)))])


def refined_modes(aircraft: Aircraft, flight: Flight | None = None) -> Refined[Modes]:
    """Free vibration with the error of the first elastic frequencies estimated.

    Rayleigh-Ritz frequencies on nested spaces decrease monotonically with the level, and
    a small change is no cancellation of errors of opposite sign: no stall rule (``STALL``;
    on 434 random wings the frequency estimates bounded every error without it, the
    largest at 0.69 of its estimate; random clamped plates came up to 1.23 times theirs,
    from irregular sequences that the rule would not catch either: docs/verification.md)."""
    return refine(aircraft, flight, free_vibration, elastic_frequencies, stall=None)


def refined_flutter(
    aircraft: Aircraft,
    flight: Flight,
    q_max: float | None = None,
    *,
    analyse: Callable[[StructuralModel], FlutterResult] | None = None,
    continued: bool = True,
) -> Refined[FlutterResult]:
    """Flutter search with the error of the flutter (or divergence) q estimated: at
    least that of the natural frequencies of the modes its mechanism names
    (``flutter_values``, ``flutter_estimate``).

    ``analyse`` replaces the search of a level (default ``analyse_flutter`` to q_max; either
    way its results get their natural frequencies, ``frequencies_kept``);
    ``continued = False`` searches every level (no ``onset_continuation``).
    """
    from mdo.aeroelastic.analysis import analyse_flutter

    search = analyse or (lambda m: analyse_flutter(m, q_max=q_max))
    return refine(
        aircraft,
        flight,
        frequencies_kept(search),
        flutter_values,
        onset_continuation() if continued else None,
        stall=FLUTTER_STALL,
        combine=flutter_estimate,
    )


def frequencies_kept(
    analyse: Callable[[StructuralModel], FlutterResult],
) -> Callable[[StructuralModel], FlutterResult]:
    """``analyse`` with the natural frequencies that ``flutter_values`` reads attached to
    each result (``with_natural_hz``): only the error estimate needs them, so the other
    flutter analyses (the envelope's altitudes, the optimizer's checks) skip the solve."""
    from mdo.aeroelastic.analysis import with_natural_hz

    return lambda model: with_natural_hz(analyse(model), model)


def onset_continuation() -> Continuation[FlutterResult, Onset]:
    """The ``Continuation`` of ``refined_flutter``: a level's first onset (``first_onset``)
    followed onto another level (``continued_onset``), its quantities those of
    ``flutter_values``."""
    from mdo.aeroelastic.analysis import continued_onset, first_onset

    def values(onset: Onset) -> np.ndarray:
        return _named_values(onset.q, onset.modes, onset.natural_hz)

    return Continuation(first_onset, continued_onset, values)
