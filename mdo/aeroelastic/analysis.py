"""Flutter analysis of a model: the search on a modal reduction, its crossings on the
unreduced matrices.

``mdo.aeroelastic.flutter`` tracks the roots of one set of matrices over q and finds
their crossings. This module runs that search on the first ``FLUTTER_MODES``
root-clamped wing modes (``modal_reduction``), so that its state matrices stay small,
and then moves every crossing it lists onto the unreduced matrices
(``onset_on_full``, ``later_crossings_on_full``): each q reported is the unreduced
model's. A crossing they do not have is left out with a note; an onset they cannot
follow, or a near miss of the reduction that is unstable on them
(``near_miss_unstable``), sends the search to twice the modes (docs/flutter.md,
"Modal reduction").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from mdo.aeroelastic.flutter import (
    ROUNDOFF,
    Crossing,
    FlutterResult,
    flutter_search,
    grid,
    hermite_maximum,
    hump_peak,
    is_real_root,
    refine_crossing,
    searchable_range,
    static_crossing,
)
from mdo.aeroelastic.roots import Aeroelastic, check_state, eigenvalue_near
from mdo.structure.aircraft import lambda_a_per_q, omega_scale
from mdo.structure.model import StructuralModel
from mdo.structure.modes import AnalysisError, check_definite_mass, definite_eigh

#: Elastic modes kept by the modal reduction of the flutter matrices. Fewer are not safe:
#: on OR1 with the tailoring ply at 15 deg (tensor 12x15+edge) the unreduced model has a
#: body-freedom onset at 67.53 lbf/in^2 that restabilises 0.8 % later; 32 modes find it
#: (67.52), 24 modes do not (their first onset is the bending-torsion one at 142.7, and no
#: check of the unreduced matrices near that onset can see the window below it). The
#: near-miss check (``near_miss_unstable``) now sends such a search to 48 modes, but it
#: sees only the maxima the sampling resolves; 32 modes keep the margin (their maximum
#: there is +3e-4 1/s, like the unreduced model's).
FLUTTER_MODES = 32

#: Order up to which ``modal_reduction`` computes all modes (LAPACK dsygvd) and keeps
#: the first: measured (one BLAS thread, 32 modes) 0.70 against 1.21 ms for the subset
#: solver dsygvx at order 80, 2.2 against 2.6 ms at 144; the subset is faster from ~170.
FULL_REDUCTION_SOLVE = 160


def modal_reduction(
    M: np.ndarray, Kc: np.ndarray, KA: np.ndarray, H: np.ndarray, free: bool, count: int
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """T and T^T (M, Kc, KA, H) T on the first ``count`` root-clamped wing modes.

    T = diag(I, Phi): the plunge and pitch coordinates (free aircraft) stay
    physical, so w_R still has no stiffness and no load, and the elastic
    coordinates a_w are spanned by the ``count`` lowest modes Phi of the wing
    clamped to a fixed fuselage (K_ee Phi = M_ee Phi Omega^2). The truncation
    is part of the discretisation: its effect is inside the level-to-level
    error estimate, and ``tests/test_flutter.py`` compares it with the full
    matrices.
    """
    k = 2 if free else 0
    n = M.shape[0] - k
    if n <= FULL_REDUCTION_SOLVE:
        _, phi = definite_eigh(Kc[k:, k:], M[k:, k:], check_finite=False)
        phi = phi[:, :count]
    else:
        _, phi = definite_eigh(Kc[k:, k:], M[k:, k:], subset_by_index=[0, count - 1])
    T = np.zeros((k + n, k + count))
    T[:k, :k] = np.eye(k)
    T[k:, k:] = phi
    return T, tuple(T.T @ X @ T for X in (M, Kc, KA, H))


def reduction(ae: Aeroelastic, modes: int) -> Aeroelastic | None:
    """``ae`` reduced to ``modes`` root-clamped wing modes (``modal_reduction``), or None
    when it has no more wing functions than that."""
    if ae.M.shape[0] - (2 if ae.free else 0) <= modes:
        return None
    T, mats = modal_reduction(ae.M, ae.Kc, ae.KA, ae.H, ae.free, modes)
    return Aeroelastic(*mats, ae.U, ae.free, T)


def aeroelastic(
    model: StructuralModel, p: np.ndarray | None = None, modes: int | None = FLUTTER_MODES
) -> Aeroelastic:
    """Numeric aeroelastic matrices of a model built with a flight condition.

    With more than ``modes`` w functions the matrices are reduced to that many
    wing modes (``modal_reduction``); ``modes = None`` keeps them all.
    """
    return _aeroelastic_of(model, _flutter_matrices(model, p), modes)


def _flutter_matrices(model: StructuralModel, p: np.ndarray | None) -> dict[str, Any]:
    """``model.evaluate(p)``; raises AnalysisError when the model has no flight condition."""
    if model.flight is None:
        raise AnalysisError("the problem has no [flight] section: no aerodynamic matrices")
    return model.evaluate(p)


def _aeroelastic_of(model: StructuralModel, mats: dict[str, Any], modes: int | None) -> Aeroelastic:
    """``aeroelastic`` from the evaluated matrices ``mats`` of the model."""
    M, Kc, KA, H = (mats[k] for k in ("M", "Kc", "KA", "H"))
    full = Aeroelastic(M, Kc, KA, H, model.flight.airspeed, model.free)
    return (None if modes is None else reduction(full, modes)) or full


#: Relative band around a reduced model's onset in which the full model must cross.
TRUNCATION_RTOL = 2e-4


def truncation_confirmed(full: Aeroelastic, res: FlutterResult) -> bool:
    """True when the unreduced matrices put the first onset within TRUNCATION_RTOL of res.

    The full model must be stable (every root) just below the reduced onset and
    the critical root unstable just above it. Stable results (no onset up to
    q_max) are confirmed by the full model being stable at q_max. The critical
    root (``eigenvalue_near``) is checked first, above and below; all eigenvalues
    are computed only when it passes (below, it counts as unstable when its real
    part exceeds ROUNDOFF ||B||_1 >= ROUNDOFF max|lambda|, B the balanced state
    matrix, so the answer is that of the all-roots test).
    """
    q = res.q_flutter
    if q is not None and q <= 0.0:
        return True  # a static instability from q = 0 involves no aerodynamics
    q_lo = float(res.sweep.q[-1]) if q is None else q * (1.0 - TRUNCATION_RTOL)
    A, _ = full.state_matrix(q_lo)
    check_state(A, q_lo)
    if q is not None:
        onset = _onset_crossing(res)
        if not eigenvalue_near(full, q * (1.0 + TRUNCATION_RTOL), onset.lam).real > 0.0:
            return False
        bound = ROUNDOFF * np.linalg.norm(full.balanced(q_lo)[2], 1)
        if eigenvalue_near(full, q_lo, onset.lam).real > bound:
            return False
    lam = scipy.linalg.eigvals(A, check_finite=False)
    return not np.max(lam.real) > ROUNDOFF * np.max(np.abs(lam))


#: Farthest relative move of the onset from the reduced to the unreduced matrices that
#: ``onset_on_full`` follows (its steps double from TRUNCATION_RTOL, so the last is
#: 10.24 %); beyond it the reduced basis is enlarged instead. At the committed AN1
#: tailoring optimum (lambda_a 280) 32 modes put the onset 2.6 % high: following it
#: there instead of searching again on 64 modes made that optimization 37 -> 24 s
#: (the same optimum; with 2 % its last step was 1.28 % and it searched again).
TRUNCATION_FOLLOW = 0.2

#: A followed onset that moved by more than this fraction leaves the reduced search's
#: later crossings out (with a note): that far from the unreduced model they are the
#: truncation's (elastic modes 18-26 at 210-255 Hz at the AN1 optimum; none at 64 modes).
#: It is the farthest step of the follow before the sixth session (TRUNCATION_FOLLOW was
#: 0.02), so every result that was followed then lists what it listed then.
TRUNCATION_TRUSTED = 0.0128


def _farthest_step(limit: float) -> float:
    """The farthest relative step of ``_followed_crossing`` within ``limit``."""
    step = TRUNCATION_RTOL
    while 2.0 * step <= limit:
        step *= 2.0
    return step


def _followed_crossing(
    full: Aeroelastic, q_r: float, lam_r: complex, limit: float, onset: bool = True
) -> tuple[float, complex, bool] | None:
    """The crossing of the reduced search at (q_r, lam_r) on the unreduced matrices.

    The root nearest lam_r at q_r (``eigenvalue_near``) is continued in steps doubling
    from TRUNCATION_RTOL of q_r, the last one ``limit`` itself (each guess the secant
    prediction from the last two), towards the side where the crossing lies (lower q
    for an ``onset`` when the root is unstable at q_r, for a restabilisation when it
    is stable there), until its damping changes sign within ``limit`` (relative) of
    q_r, and ``refine_crossing`` refines the sign change. A real root of a clamped
    wing (zero included) goes to ``static_crossing`` first (the divergence q nearest
    q_r, within ``limit``). Returns (q, lambda, up): up when the root is unstable
    above q; None when there is no sign change.
    """
    if not full.free and is_real_root(lam_r):
        q_static = static_crossing(full, q_r, q_r * (1.0 - limit), q_r * (1.0 + limit))
        if q_static is not None:
            above = eigenvalue_near(full, q_static * (1.0 + TRUNCATION_RTOL), 0j)
            return q_static, 0j, above.real > 0.0
    la = eigenvalue_near(full, q_r, lam_r)
    direction = -1.0 if (la.real > 0.0) == onset else 1.0
    qa, step, slope = q_r, min(TRUNCATION_RTOL, limit), 0j
    while True:
        qb = q_r * (1.0 + direction * step)
        lb = eigenvalue_near(full, qb, la + slope * (qb - qa))  # the secant's prediction
        if (lb.real > 0.0) != (la.real > 0.0):
            break
        if step >= limit:
            return None
        qa, la, slope = qb, lb, (lb - la) / (qb - qa)
        step = min(2.0 * step, limit)
    (q0, l0), (q1, l1) = sorted([(qa, la), (qb, lb)], key=lambda t: t[0])
    q_star, lam = refine_crossing(full, q0, l0, q1, l1)
    return q_star, lam, l1.real > 0.0


def onset_on_full(full: Aeroelastic, res: FlutterResult) -> FlutterResult | None:
    """The reduced search's onset moved onto the unreduced matrices, or None.

    The critical root is followed onto ``full`` from the reduced onset
    (``_followed_crossing``, up to the farthest doubling step within
    TRUNCATION_FOLLOW, 10.24 %) and ``truncation_confirmed`` must hold at the
    crossing found. q, lambda_a and the flutter
    frequency are then the unreduced model's; the sweep, the mode shape and the
    mechanism stay those of the reduced search.
    """
    q_r = res.q_flutter
    if q_r is None or q_r <= 0.0:
        return None
    onset = _onset_crossing(res)
    got = _followed_crossing(full, q_r, onset.lam, _farthest_step(TRUNCATION_FOLLOW))
    if got is None:
        return None
    q_star, lam, _ = got
    moved = _with_onset(res, onset, q_star, lam)
    if not truncation_confirmed(full, moved):
        return None
    shift = q_star / q_r - 1.0
    if abs(shift) <= TRUNCATION_TRUSTED:
        return moved
    note = (
        "crossings above the first onset are not listed: the search on the reduced"
        f" (modal) matrices put the onset {100 * (q_r / q_star - 1.0):+.1f} % from the unreduced"
        " model's, so its later crossings are the truncation's"
    )
    return dataclasses.replace(
        moved,
        crossings=[c for c in moved.crossings if c.q <= q_star],
        notes=(*moved.notes, note),
    )


def _crossing_on_full(full: Aeroelastic, c: Crossing, same_branch: list[float]) -> Crossing | None:
    """Crossing ``c`` of the reduced search refined on the unreduced matrices, or None.

    ``_followed_crossing`` from (c.q, c.lam) as far as for the first onset, or less
    where another crossing of the same branch (``same_branch``: their q) lies closer;
    the sign change it finds must go the same way (unstable above an onset, stable
    above a restabilisation).
    """
    gaps = [abs(q / c.q - 1.0) for q in same_branch if q != c.q]
    limit = min([_farthest_step(TRUNCATION_FOLLOW), *(0.5 * g for g in gaps)])
    try:
        got = _followed_crossing(full, c.q, c.lam, limit, c.kind == "onset")
    except AnalysisError:
        return None
    if got is None or got[2] != (c.kind == "onset"):
        return None
    return dataclasses.replace(c, q=got[0], lam=got[1])


def later_crossings_on_full(full: Aeroelastic, res: FlutterResult) -> FlutterResult:
    """``res`` with the crossings above its first onset refined on the unreduced matrices
    (``_crossing_on_full``); those they do not have, the truncation's, are left out with
    a note.

    The reduced search lists every sign change up to q_max; far above the first onset
    the first ``FLUTTER_MODES`` modes no longer span the aerodynamic coupling, and a
    crossing there may be the truncation's (on a 15 % perturbation of the AN1 tailoring
    optimum, 130 w functions searched to 2250 lbf/in^2, 32 modes list onsets of elastic
    modes 18, 24 and 17 at 1391-1996 lbf/in^2 that the unreduced matrices do not have;
    24 modes list one of elastic mode 10 at 1462 on the forward-swept AN1). So every q
    listed is the unreduced model's.
    """
    first = 0.0 if res.q_flutter is None else res.q_flutter
    kept, dropped = [], []
    for c in res.crossings:
        if c.q <= first or c.q <= 0.0:
            kept.append(c)
            continue
        same = [x.q for x in res.crossings if x.branch == c.branch]
        moved = _crossing_on_full(full, c, same)
        (dropped if moved is None else kept).append(c if moved is None else moved)
    if not dropped:
        return dataclasses.replace(res, crossings=sorted(kept, key=lambda c: c.q))
    note = (
        "crossings of the search on the reduced (modal) matrices that the unreduced"
        f" model does not have (followed up to {100 * _farthest_step(TRUNCATION_FOLLOW):.2f} %)"
        " are not listed: q = " + ", ".join(f"{c.q:.6g} ({c.kind}, {c.label})" for c in dropped)
    )
    return dataclasses.replace(
        res, crossings=sorted(kept, key=lambda c: c.q), notes=(*res.notes, note)
    )


def _with_onset(res: FlutterResult, onset: Crossing, q: float, lam: complex) -> FlutterResult:
    """``res`` with its onset crossing at (q, lam) and the values that follow from it."""
    new = dataclasses.replace(onset, q=q, lam=lam)
    found = sorted((new if c is onset else c for c in res.crossings), key=lambda c: c.q)
    omega_f = abs(lam.imag)
    scale = res.Omega / abs(onset.lam.imag) if onset.lam.imag != 0.0 else 0.0
    return dataclasses.replace(
        res,
        q_flutter=q,
        lambda_a=q * res.lambda_a_per_q,
        frequency_hz=omega_f / (2.0 * math.pi),
        Omega=omega_f * scale,
        frequency_ratio=omega_f / res.omega_1,
        crossings=found,
    )


def analyse_flutter(
    model: StructuralModel, p: np.ndarray | None = None, q_max: float | None = None
) -> FlutterResult:
    """Full flutter search of a design from q = 0 to q_max (default: the flight condition's).

    The search runs on the first ``FLUTTER_MODES`` wing modes; its onset is then
    followed onto the unreduced matrices (``onset_on_full``: within 10 %), which
    must confirm it (``truncation_confirmed``), and so is each later crossing
    (``later_crossings_on_full``), so every q reported is the unreduced model's.
    When the onset cannot be followed, or a near miss of the reduced search is
    unstable on the unreduced matrices (``near_miss_unstable``), the basis doubles
    and the search repeats (all w functions at the end). At high dynamic pressure
    the aerodynamic stiffness couples many modes: on the committed AN1 tailoring
    optimum (lambda_a 280) 32 modes put the onset 2.6 % high, and it is followed.
    """
    mats = _flutter_matrices(model, p)  # once: the reduced and the full matrices share it
    flight = model.flight
    q_top = flight.q_max if q_max is None else q_max
    full: Aeroelastic | None = None
    modes: int | None = FLUTTER_MODES
    while True:
        ae = _aeroelastic_of(model, mats, modes)
        q_search, notes = searchable_range(ae, q_top)
        res = flutter_search(
            ae,
            grid(q_search, flight.q_points),
            omega_scale(model.aircraft),
            lambda_a_per_q(model.aircraft),
            notes,
        )
        if ae.basis is None:
            return res
        full = full or _aeroelastic_of(model, mats, None)
        if _has_onset(res):
            on_full = onset_on_full(full, res)
        else:
            on_full = res if truncation_confirmed(full, res) else None
        if on_full is not None and not near_miss_unstable(full, res):
            return later_crossings_on_full(full, on_full)
        modes = 2 * modes if 2 * modes < model.space.n_w else None


#: Order up to which ``natural_hz`` computes every eigenvalue and keeps the first:
#: measured (one BLAS thread, eigenvalues only) 1.95 against 2.97 ms for the subset of
#: 34 at order 182 (OR1 12x15+edge), 12.1 against 11.7 ms at 376 (17x22).
NATURAL_FULL_SOLVE = 400


def natural_hz(M: np.ndarray, Kc: np.ndarray, free: bool) -> np.ndarray:
    """The first FLUTTER_MODES elastic natural frequencies of the unreduced matrices [Hz]
    (the rigid roots of a free aircraft left out; fewer when there are fewer)."""
    k = 2 if free else 0
    n = M.shape[0]
    top = min(n, k + FLUTTER_MODES) - 1
    if n <= NATURAL_FULL_SOLVE:
        lam = definite_eigh(Kc, M, eigvals_only=True, check_finite=False)[: top + 1]
    else:
        lam = definite_eigh(Kc, M, eigvals_only=True, subset_by_index=[0, top])
    return np.sqrt(np.clip(lam[k:], 0.0, None)) / (2.0 * math.pi)


def with_natural_hz(res: FlutterResult, model: StructuralModel) -> FlutterResult:
    """``res``, an analysis of ``model`` at its nominal design, with the natural frequencies
    of its unreduced matrices (``natural_hz``; ``model.evaluate`` keeps the analysis's)."""
    mats = model.evaluate()
    return dataclasses.replace(res, natural_hz=natural_hz(mats["M"], mats["Kc"], model.free))


#: A damping maximum of a branch between two samples of the reduced search that its
#: cubic Hermite estimate puts within this fraction of |lambda| below zero is checked on
#: the unreduced matrices (``near_miss_unstable``). On OR1 with the tailoring ply at
#: 15 deg, 24 modes put the rigid-pitch maximum at -2e-4 1/s (|lambda| 56.8) where the
#: unreduced model is at +3e-4, a window of body-freedom flutter 0.8 % wide.
NEAR_MISS = 1e-3


def near_miss_unstable(full: Aeroelastic, res: FlutterResult) -> bool:
    """True when a near miss of the reduced search is unstable on the unreduced matrices.

    A near miss is a stable interval of one branch whose exact derivatives say its
    damping has a maximum inside (``_humps``) and whose cubic Hermite estimate of that
    maximum lies within NEAR_MISS |lambda| below zero: the truncation can hide a window
    of instability there that no check near the onset sees. The root nearest the
    interpolated one at the estimated maximum is found on ``full``
    (``eigenvalue_near``); ``analyse_flutter`` searches again on more modes when it is
    unstable.
    """
    for hump in _humps(res):
        if hump.peak >= -NEAR_MISS * hump.size:
            if eigenvalue_near(full, hump.q, hump.guess).real > 0.0:
                return True
    return False


@dataclass(frozen=True)
class _Hump:
    """The damping maximum of one branch between two samples of a sweep: its q, its
    cubic Hermite value ``peak`` [1/s], |lambda| there (``size``) and the interpolated
    root (``guess``)."""

    q: float
    peak: float
    size: float
    guess: complex


def _humps(res: FlutterResult) -> list[_Hump]:
    """Every damping maximum of a stable branch strictly between two samples of the sweep
    of ``res`` (d Re/dq > 0 at the lower sample, < 0 at the upper, both stable), from its
    exact derivatives; conjugate branches count once (Im >= 0)."""
    sw, out = res.sweep, []
    for k in range(1, len(sw.q)):
        qa, qb = float(sw.q[k - 1]), float(sw.q[k])
        if qa == 0.0:
            continue
        la, lb = sw.lam[k - 1], sw.lam[k]
        da, db = sw.dlam_dq[k - 1].real, sw.dlam_dq[k].real
        hump = (la.real < 0.0) & (lb.real < 0.0) & (da > 0.0) & (db < 0.0) & (la.imag >= 0.0)
        for b in np.flatnonzero(hump):
            h = qb - qa
            t, peak = hermite_maximum(la[b].real, lb[b].real, da[b] * h, db[b] * h)
            guess = complex(la[b] + t * (lb[b] - la[b]))
            out.append(_Hump(qa + t * h, peak, abs(la[b]), guess))
    return out


#: Stable damping maxima of the first level's search below its onset that come within
#: this fraction of |lambda| of zero are followed onto every continued level
#: (``continued_onset``). Measured on 75 random OR1, AN1 and IS1 variants
#: (docs/conventions.md), such a maximum moves by up to 0.085 |lambda| from one level to
#: the next (AN1: -0.092 on the first level, -0.0067 on the second).
HUMP_WATCH = 0.2

#: Relative half-width in q of the bracket in which a followed maximum is sought on the
#: next level (the rigid-pitch maximum of OR1 with the tailoring ply at 15 deg moves by
#: 0.7 % from 5x6 to 6x8, then by 0.03 %).
HUMP_SPAN = 0.03


@dataclass(frozen=True)
class Onset:
    """A first onset of instability, to continue onto other levels.

    Attributes
    ----------
    q : float
        Its dynamic pressure.
    lam : complex
        Its root [1/s].
    humps : tuple of _Hump
        The stable damping maxima below it that come near instability (HUMP_WATCH).
    modes : tuple of int
        Indices (from 0) of the elastic modes its mechanism names: the q = 0 modes of
        the critical branch and of its coalescence partner, ascending (none for rigid
        pitch).
    natural_hz : np.ndarray or None
        The level's elastic natural frequencies (``natural_hz``) [Hz].
    """

    q: float
    lam: complex
    humps: tuple[_Hump, ...] = ()
    modes: tuple[int, ...] = ()
    natural_hz: np.ndarray | None = None


def elastic_modes(res: FlutterResult) -> tuple[int, ...]:
    """Indices (from 0) of the elastic modes named by the critical and partner modes of
    ``res`` (``elastic mode j`` is index j - 1), ascending."""
    names = (res.critical_mode, res.partner_mode)
    found = {int(n.split()[2]) - 1 for n in names if n.startswith("elastic mode ")}
    return tuple(sorted(found))


def first_onset(res: FlutterResult) -> Onset | None:
    """The first onset of ``res`` at q > 0 with the damping maxima below it within
    HUMP_WATCH of instability (``_humps``); None without one, or from q = 0."""
    if not _has_onset(res):
        return None
    onset = _onset_crossing(res)
    near = (h for h in _humps(res) if h.q < onset.q and h.peak >= -HUMP_WATCH * h.size)
    return Onset(onset.q, onset.lam, tuple(near), elastic_modes(res), res.natural_hz)


def continued_onset(model: StructuralModel, onset: Onset) -> Onset | None:
    """``onset``, found on another level of the same wing, continued onto ``model``'s
    unreduced matrices, or None when it cannot be.

    The root nearest onset.lam at onset.q is followed in q until its damping changes
    sign (``_followed_crossing``, within TRUNCATION_FOLLOW): the same crossing on this
    level, refined to the q of ``refine_crossing``, at the cost of a few shifted
    solves instead of a search from q = 0. It is not a search, so it cannot see another,
    lower onset of this level by itself: the damping maxima of ``onset.humps``, where a
    window of instability can open from one level to the next (OR1 with the tailoring
    ply at 15 deg), are each sought again on this level (``_followed_hump``), and one
    that is unstable here makes this None (the level is then searched). It serves the
    levels whose only use is the level-to-level change of q (``mdo.refinement``); the
    level reported is always searched in full. None also when the root does not cross
    within that range, crosses towards stability, or a solve fails; AnalysisError when
    the mass matrix is not positive definite (as in the full analysis, whose
    eigenproblems see it).
    """
    full = aeroelastic(model, modes=None)
    check_definite_mass(full.M)
    try:
        humps = []
        for hump in onset.humps:
            followed = _followed_hump(full, hump)
            if followed is None:
                return None  # a window of instability below the onset on this level
            humps.append(followed)
        got = _followed_crossing(full, onset.q, onset.lam, _farthest_step(TRUNCATION_FOLLOW))
    except AnalysisError:
        return None
    if got is None or not got[2] or got[0] <= 0.0:
        return None
    natural = natural_hz(full.M, full.Kc, full.free)
    return Onset(got[0], got[1], tuple(humps), onset.modes, natural)


def _followed_hump(full: Aeroelastic, hump: _Hump) -> _Hump | None:
    """The damping maximum of the branch through ``hump`` on ``full``, within HUMP_SPAN of
    its q (``flutter.hump_peak``); None when the branch is unstable there."""
    qa, qb = hump.q * (1.0 - HUMP_SPAN), hump.q * (1.0 + HUMP_SPAN)
    la, lb = eigenvalue_near(full, qa, hump.guess), eigenvalue_near(full, qb, hump.guess)
    q, lam = hump_peak(full, qa, la, qb, lb)
    if max(la.real, lb.real, lam.real) > 0.0:
        return None
    return _Hump(q, lam.real, abs(lam), lam)


def _onset_crossing(res: FlutterResult) -> Crossing:
    """The first onset crossing of ``res`` (which has one: q_flutter is not None)."""
    return next(c for c in res.crossings if c.kind == "onset")


def _has_onset(res: FlutterResult) -> bool:
    """True when the search found a first onset at q > 0 (one the unreduced matrices
    can refine; an instability from q = 0 involves no aerodynamics)."""
    return res.q_flutter is not None and res.q_flutter > 0.0
