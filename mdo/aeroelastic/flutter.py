"""Flutter search: the roots tracked over the dynamic pressure, their crossings, the
mechanism.

``flutter_search`` sweeps q on one set of matrices (``mdo.aeroelastic.roots``), follows
every branch with step control from the exact eigenvalue derivatives, refines each
damping sign change (including humps and hidden coalescences between samples), and
labels the mechanism from the critical branch and its coalescence partner.
``mdo.aeroelastic.analysis`` runs it on a modal reduction of a model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from mdo.aeroelastic.roots import (
    INVERSE_ITERATIONS,
    Aeroelastic,
    Roots,
    eigenvalue_near,
    mac,
    refined_near,
    root_near,
    seeded_start,
    solve_roots,
)
from mdo.files import json_number
from mdo.structure.modes import AnalysisError, definite_eigh


@dataclass(frozen=True)
class Crossing:
    """A sign change of the damping of one branch.

    Attributes
    ----------
    q : float
        Refined dynamic pressure of the crossing.
    kind : str
        ``"onset"`` (becomes unstable) or ``"restabilisation"``.
    branch : int
        Index of the branch.
    label : str
        The branch's mode at q = 0.
    lam : complex
        Root at the crossing.
    """

    q: float
    kind: str
    branch: int
    label: str
    lam: complex


@dataclass(frozen=True)
class Sweep:
    """Tracked roots over a grid of dynamic pressures.

    Attributes
    ----------
    q : np.ndarray
        Grid (ascending, from 0).
    lam : np.ndarray
        Roots, shape (len(q), branches), columns follow the tracked branches.
    dlam_dq : np.ndarray
        Their exact q-derivatives.
    labels : list of str
        Mode of each branch at q = 0.
    """

    q: np.ndarray
    lam: np.ndarray
    dlam_dq: np.ndarray
    labels: list[str]


#: |lambda| / omega_1 below which a root counts as zero (the rigid roots at q = 0).
ZERO_ROOT = 1e-6


def _labels(lam0: np.ndarray, omega_ref: float) -> list[str]:
    """Name the q = 0 roots: rigid (near zero) or elastic mode j by frequency."""
    zero = np.abs(lam0) < ZERO_ROOT * omega_ref
    freqs = np.array(
        sorted({round(abs(v.imag), 9) for v, z in zip(lam0, zero, strict=True) if not z})
    )
    # the nearest distinct frequency of each root (the first of equally near ones)
    distance = np.abs(np.abs(lam0.imag)[:, None] - freqs[None, :]) if freqs.size else zero[:, None]
    nearest = np.argmin(distance, axis=1)
    labels = []
    for v, z, j in zip(lam0, zero, nearest, strict=True):
        if z:
            labels.append("rigid pitch")
        else:
            labels.append(f"elastic mode {j + 1}" + (" (-)" if v.imag < 0 else ""))
    return labels


def _name(label: str) -> str:
    """Branch label without the lower-half-plane marker."""
    return label.removesuffix(" (-)")


def _assign(
    prev: Roots, pred: np.ndarray, new: Roots, scale: float, leaving: np.ndarray | None = None
) -> tuple[np.ndarray, float]:
    """Permutation of the new roots onto the branches (globally optimal assignment).

    Cost = (1 - MAC of the state eigenvectors) + |lambda_pred - lambda_new| / scale,
    lambda_pred the prediction of ``_advance``. Rows ``leaving`` (the rigid roots
    leaving zero at q = 0) cost the distance alone: the eigenvectors of the defective
    zero root are displacements only, those of the roots leaving it have a rate part
    |lambda| times larger, so their MAC measures |lambda| in 1/s, not the branch.
    Returns the permutation and the worst cost of an assigned pair.
    """
    shape = 1.0 - mac(prev.right, new.right)
    if leaving is not None:
        shape[leaving] = 0.0
    cost = shape + np.abs(pred[:, None] - new.lam[None, :]) / scale
    cols = assignment(cost)
    return cols, float(cost[np.arange(cols.size), cols].max())


#: Conflicting rows up to which ``assignment`` completes the choice itself: in the
#: extreme-input sweeps of the suite (order 66) 90 % of the conflicts have 1-4 rows,
#: and a few steps 60 or more, where the Hungarian steps in NumPy took 2-3 ms each.
HUNGARIAN_ROWS = 8


def assignment(cost: np.ndarray) -> np.ndarray:
    """Column of each row in the minimum-cost assignment of a square cost matrix.

    When every row's cheapest column is a different one, that choice is the
    minimum (each row pays its own lower bound) and no search is needed, which
    is every step of a well-resolved sweep. Otherwise the rows that share a
    cheapest column are added by the Hungarian method (``_augment``) to the
    others' choice, which already is a minimum-cost matching of those rows with
    the row minima as dual values. (SciPy's ``linear_sum_assignment`` gives the
    same assignment, ``tests/test_flutter.py`` checks it, but ``scipy.optimize``
    costs a quarter of a second to import, the command line's startup, and some
    sweeps meet a few conflicts.) More than HUNGARIAN_ROWS rows without their own
    cheapest column (a step of a sweep that is not resolved yet) go to SciPy's, whose
    compiled loop is faster than this one's NumPy steps there.
    """
    cols = np.argmin(cost, axis=1)
    conflicts = cols.size - np.unique(cols).size
    if conflicts == 0:
        return cols
    if conflicts > HUNGARIAN_ROWS:
        import scipy.optimize

        rows, lsap = scipy.optimize.linear_sum_assignment(cost)
        return lsap[np.argsort(rows)]
    n = cost.shape[0]
    # column j + 1 of the padded arrays is column j; index 0 is the method's free slot
    row_of = np.zeros(n + 1, dtype=int)  # 1 + the row matched to each column, 0 if none
    unmatched = []
    for i, j in enumerate(cols):
        if row_of[j + 1] == 0:
            row_of[j + 1] = i + 1
        else:
            unmatched.append(i)
    u = np.concatenate([[0.0], cost.min(axis=1)])  # row duals (padded)
    v = np.zeros(n + 1)  # column duals
    padded = np.zeros((n + 1, n + 1))
    padded[1:, 1:] = cost
    for i in unmatched:
        _augment(padded, u, v, row_of, i + 1)
    out = np.empty(n, dtype=int)
    out[row_of[1:] - 1] = np.arange(n)
    return out


def _augment(a: np.ndarray, u: np.ndarray, v: np.ndarray, row_of: np.ndarray, i: int) -> None:
    """Match row i (1-based) by a shortest augmenting path of the Hungarian method
    (Kuhn-Munkres with potentials, O(n^2) for the row), keeping the duals u, v feasible
    and every matched pair tight; ``row_of`` and the duals are updated in place."""
    n1 = a.shape[0]
    row_of[0] = i
    j0 = 0
    minv = np.full(n1, np.inf)
    way = np.zeros(n1, dtype=int)
    used = np.zeros(n1, dtype=bool)
    while True:
        used[j0] = True
        i0 = row_of[j0]
        free = ~used
        free[0] = False
        cur = a[i0] - u[i0] - v
        better = free & (cur < minv)
        minv[better] = cur[better]
        way[better] = j0
        j1 = int(np.flatnonzero(free)[np.argmin(minv[free])])
        delta = minv[j1]
        u[row_of[used]] += delta
        v[used] -= delta
        minv[~used] -= delta
        j0 = j1
        if row_of[j0] == 0:
            break
    while j0:
        j1 = way[j0]
        row_of[j0] = row_of[j1]
        j0 = j1


#: An assignment whose worst pair costs more than this is retried on a halved step.
TRACK_COST = 0.5

#: A step is accepted when, for every branch away from zero, the first-order
#: prediction of Re(lambda) from each end (exact derivative) misses the other end's
#: by at most this fraction of the larger |Re(lambda)| (plus the round-off floor).
TRACK_PREDICTION = 0.5

#: Steps shorter than this fraction of q are accepted as they are (at a coalescence
#: the roots have a square-root branch point and no step predicts them).
TRACK_MIN_STEP = 1e-4

#: Re(lambda) / max|lambda| below which a root counts as neutral: eigenvalues carry
#: round-off of ~1e-13 max|lambda| times their condition, so a smaller real part
#: has no sign (also the floor of d Re(lambda)/dq relative to max|d lambda/dq|).
ROUNDOFF = 1e-9

#: Solves allowed in one sweep before the search gives up with an AnalysisError.
MAX_SOLVES = 3000


def _predicted(
    prev: Roots,
    new: Roots,
    omega_ref: float,
    rigid: tuple[np.ndarray, np.ndarray] | None = None,
) -> bool:
    """Whether the predictions from both ends give every branch's damping.

    ``new`` is already assigned to the branches of ``prev``. The prediction from
    each end is first order with the exact derivative there, except for the rows of
    ``rigid`` = (mask, roots): the rigid roots leaving zero at q = 0 like sqrt(q),
    whose derivative is unbounded there (and whose first-order prediction back to
    q = 0 from the other end misses by half of their value), are predicted from
    q = 0 alone, by the rigid aircraft (``Aeroelastic.rigid_roots``, exact to
    leading order in q), and they must stay below the lowest elastic frequency (the
    rigid and elastic frequencies do not swap order inside the step, so the
    hidden-coalescence search sees every such swap). Rigid roots still at zero at
    both ends are not held to it.
    """
    h = new.q - prev.q
    away = np.abs(new.lam) > ZERO_ROOT * omega_ref
    moving = (np.abs(prev.lam) > ZERO_ROOT * omega_ref) & away
    floor = ROUNDOFF * max(np.max(np.abs(prev.lam)), np.max(np.abs(new.lam)))
    if rigid is not None:
        mask, roots = rigid
        la, lb = prev.lam[mask], new.lam[mask]
        miss = np.abs((lb - roots).real)
        scale = np.maximum(np.abs(la.real), np.abs(lb.real)) + floor
        check = away[mask]
        if np.any(miss[check] > TRACK_PREDICTION * scale[check]):
            return False
        elastic = new.lam[~mask]
        if elastic.size and np.max(np.abs(lb.imag)) >= np.min(np.abs(elastic.imag)):
            return False
    if not np.any(moving):
        return True
    la, lb = prev.lam[moving], new.lam[moving]
    miss = np.maximum(
        np.abs((lb - la - h * prev.dlam_dq[moving]).real),
        np.abs((la - lb + h * new.dlam_dq[moving]).real),
    )
    scale = np.maximum(np.abs(la.real), np.abs(lb.real)) + floor
    return bool(np.all(miss <= TRACK_PREDICTION * scale))


def _advance(
    ae: Aeroelastic,
    hist: list[Roots],
    q: float,
    omega_ref: float,
    new: Roots | None = None,
) -> None:
    """Append the roots at q, assigned to the branches, halving the step until the
    assignment is unambiguous and the derivatives predict the damping of every
    branch (``_predicted``), or the step is below TRACK_MIN_STEP of q."""
    prev = hist[-1]
    new = solve_roots(ae, q) if new is None else new
    # a root at zero (rigid) has an unbounded derivative there: predicted to stay put,
    # or, the two rigid roots of a free aircraft at q = 0, by the rigid aircraft
    at_zero = np.abs(prev.lam) <= ZERO_ROOT * omega_ref
    pred = np.where(at_zero, prev.lam, prev.lam + prev.dlam_dq * (q - prev.q))
    rigid = None
    if ae.free and prev.q == 0.0 and np.count_nonzero(at_zero) == 2:
        rigid = (at_zero, ae.rigid_roots(q))
        pred[at_zero] = rigid[1]
    perm, worst = _assign(prev, pred, new, omega_ref, None if rigid is None else at_zero)
    new = new.take(perm)
    if q - prev.q > TRACK_MIN_STEP * q and not (
        worst <= TRACK_COST and _predicted(prev, new, omega_ref, rigid)
    ):
        if len(hist) > MAX_SOLVES:
            raise AnalysisError(
                f"flutter sweep did not resolve the roots near q = {prev.q:g} in {MAX_SOLVES} steps"
            )
        _advance(ae, hist, 0.5 * (prev.q + q), omega_ref)
        _advance(ae, hist, q, omega_ref, new)
        return
    hist.append(new)


def track(ae: Aeroelastic, q_grid: np.ndarray, omega_ref: float) -> Sweep:
    """Solve along the grid and follow each root from one q to the next.

    Each grid interval is halved until every step is resolved (``_advance``): the
    samples below a crossing are set by the roots, not by the grid, so the first
    onset does not depend on the range searched.
    """
    return _tracked(ae, q_grid, omega_ref)[0]


def _tracked(ae: Aeroelastic, q_grid: np.ndarray, omega_ref: float) -> tuple[Sweep, list[Roots]]:
    """``track`` and the roots of every sample with their vectors, in the sweep's order."""
    hist = [solve_roots(ae, float(q_grid[0]))]
    labels = _labels(hist[0].lam, omega_ref)
    for q in q_grid[1:]:
        _advance(ae, hist, float(q), omega_ref)
    sweep = Sweep(
        np.array([r.q for r in hist]),
        np.array([r.lam for r in hist]),
        np.array([r.dlam_dq for r in hist]),
        labels,
    )
    return sweep, hist


def _branch_root(
    ae: Aeroelastic, q: float, qa: float, la: complex, qb: float, lb: complex
) -> complex:
    """Root of the branch through (qa, la) and (qb, lb) at q in between."""
    t = (q - qa) / (qb - qa) if qb != qa else 0.0
    return eigenvalue_near(ae, q, la + t * (lb - la))


#: Iterations of ``refine_crossing`` (Newton and bisection steps) before it gives up.
REFINE_STEPS = 100


def refine_crossing(
    ae: Aeroelastic,
    qa: float,
    la: complex,
    qb: float,
    lb: complex,
    rtol: float = 1e-12,
    floor: float = 0.0,
) -> tuple[float, complex]:
    """The q in [qa, qb] where Re(lambda) of one branch changes sign, and its root there.

    Safeguarded Newton's method (rtsafe) on Re(lambda(q)) with the exact derivative
    (``root_near``: the root nearest the first-order prediction from the previous
    iterate, by inverse iteration), from the secant point of the bracket: a step
    that leaves the bracket, or is not below half the step before the last, is a
    bisection instead. It stops when the next step (Newton's, even where it is
    not taken, or the bisection's) is below ``rtol`` q + 1e-14 max(|qb|, 1)
    [force/length^2]; the q returned is the last one evaluated.

    Where one end's real part is a neutral round-off value of the same sign as
    the other's, the bracket is on Re(lambda) - s, with s the round-off
    ``floor`` kept inside the two ends' values.
    """
    shift = 0.0
    if (la.real < 0.0) == (lb.real < 0.0):
        lo, hi = sorted((la.real, lb.real))
        shift = min(max(floor, lo + 0.01 * (hi - lo)), hi - 0.01 * (hi - lo))
    fa, fb = la.real - shift, lb.real - shift
    if fa == 0.0 or fb == 0.0:
        return (float(qa), la) if fa == 0.0 else (float(qb), lb)
    if (fa < 0.0) == (fb < 0.0):
        raise AnalysisError(f"no sign change of the damping between q = {qa:g} and {qb:g}")
    neg, pos = (qa, qb) if fa < 0.0 else (qb, qa)  # ends with Re(lambda) - s < 0 and > 0
    xtol = 1e-14 * max(abs(qb), 1.0)
    t = fa / (fa - fb)
    q, guess = qa + t * (qb - qa), la + t * (lb - la)
    if shift == 0.0 and not ae.free and is_real_root(la) and is_real_root(lb):
        q_static = static_crossing(ae, q, min(qa, qb), max(qa, qb))
        if q_static is not None:
            return q_static, 0j
    start: tuple[np.ndarray, np.ndarray] | None = None
    step_old = step = abs(qb - qa)
    for _ in range(REFINE_STEPS):
        lam, dlam, start = root_near(ae, q, guess, start)
        f = lam.real - shift
        if f == 0.0:
            return float(q), lam
        neg, pos = (q, pos) if f < 0.0 else (neg, q)
        newton = q - f / dlam.real if dlam.real != 0.0 else math.inf
        if abs(newton - q) <= rtol * abs(q) + xtol:
            return float(q), lam  # Newton's next step is below the tolerance
        inside = min(neg, pos) < newton < max(neg, pos)
        q_next = newton if inside and abs(newton - q) < 0.5 * step_old else 0.5 * (neg + pos)
        step_old, step = step, abs(q_next - q)
        if step <= rtol * abs(q) + xtol:
            return float(q), lam
        guess = lam + dlam * (q_next - q)
        q = q_next
    raise AnalysisError(
        f"damping crossing between q = {qa:g} and {qb:g} not resolved in {REFINE_STEPS} steps"
    )


def is_real_root(lam: complex) -> bool:
    """A real root: no imaginary part beyond the round-off of one of order |Re lambda|."""
    return abs(lam.imag) <= REAL_ROOT * abs(lam.real)


#: |Im lambda| / |Re lambda| up to which ``refine_crossing`` takes a root for a real one.
REAL_ROOT = 1e-6


def static_crossing(ae: Aeroelastic, q0: float, lo: float, hi: float) -> float | None:
    """The q in [lo, hi] where a real root of a clamped wing passes through zero, or None.

    A real root crosses the imaginary axis at lambda = 0, where T(0) = K_c + q K_A is
    singular: q is a real eigenvalue of K_c x = -q K_A x (static divergence). Inverse
    iteration from the shift q0 (one real factorisation of order m, against a complex
    one of the state matrix's 2m for each Newton step of ``refine_crossing``):
    y = (K_c + q0 K_A)^-1 K_A x = x / (q0 - q) for the eigenvector, so the iterates
    converge to the eigenvalue nearest q0, at the rate |q - q0| / |q' - q0| (q' the
    next nearest). None when it does not settle to 1e-14 q in INVERSE_ITERATIONS steps
    (the nearest eigenvalue is complex, or two are nearly as near), or settles outside
    [lo, hi]: ``refine_crossing`` then iterates on the root itself.
    """
    try:
        lu = scipy.linalg.lu_factor(ae.Kc + q0 * ae.KA, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    x = seeded_start(ae.M.shape[0]).real.copy()
    q_last = math.inf
    for _ in range(INVERSE_ITERATIONS):
        y = scipy.linalg.lu_solve(lu, ae.KA @ x, check_finite=False)
        nu = float(x @ y) / float(x @ x)
        size = float(np.linalg.norm(y))
        if not (np.isfinite(nu) and nu != 0.0 and np.isfinite(size) and size > 0.0):
            return None
        q, x = q0 - 1.0 / nu, y / size
        if abs(q - q_last) <= 1e-14 * abs(q):
            return float(q) if lo <= q <= hi else None
        q_last = q
    return None


def hermite_maximum(ra: float, rb: float, da: float, db: float) -> tuple[float, float]:
    """(t, value) of the maximum on [0, 1] (41 points) of the cubic Hermite interpolant
    with values ra, rb and slopes da, db (per unit t) at t = 0 and 1."""
    t = np.linspace(0.0, 1.0, 41)
    h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
    h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
    values = h00 * ra + h10 * da + h01 * rb + h11 * db
    j = int(np.argmax(values))
    return float(t[j]), float(values[j])


def hump_peak(
    ae: Aeroelastic, qa: float, la: complex, qb: float, lb: complex
) -> tuple[float, complex]:
    """Maximum of Re(lambda) of a branch inside [qa, qb] (bounded scalar search)."""
    import scipy.optimize  # on first need, as in ``assignment``

    res = scipy.optimize.minimize_scalar(
        lambda q: -_branch_root(ae, q, qa, la, qb, lb).real,
        bounds=(qa, qb),
        method="bounded",
        options={"xatol": 1e-10 * max(qb, 1.0)},
    )
    return float(res.x), _branch_root(ae, float(res.x), qa, la, qb, lb)


#: A damping maximum inside a grid interval is searched when its cubic Hermite
#: estimate comes within this fraction of the nearer end's (negative) real part.
HUMP_SEARCH = 0.5


def crossings(ae: Aeroelastic, sw: Sweep, omega_ref: float) -> list[Crossing]:
    """Every damping sign change along the sweep, refined, ordered by q.

    Conjugate partners are reported once (the root with Im >= 0). Inside an
    interval where the exact derivative says Re(lambda) has a maximum but both
    ends are stable, the maximum is searched when its cubic Hermite estimate is
    within HUMP_SEARCH of zero, so a hump between grid points is not missed.
    """
    floor = ROUNDOFF * np.max(np.abs(sw.lam), axis=1)  # per sample: no sign below it
    slope_floor = ROUNDOFF * np.max(np.abs(sw.dlam_dq[0]))
    candidates = _conjugates(sw, _candidate_intervals(sw, floor, slope_floor, omega_ref))
    out = [
        c
        for b, k in zip(*np.nonzero(candidates.T), strict=True)
        for c in _interval_crossings(ae, sw, int(b), int(k) + 1, floor, slope_floor, omega_ref)
    ]
    first = min((c.q for c in out if c.kind == "onset"), default=math.inf)
    out += _hidden_coalescences(ae, sw, omega_ref, first)
    out.sort(key=lambda c: c.q)
    unique: list[Crossing] = []
    for c in out:
        if not any(c.kind == u.kind and abs(c.q - u.q) <= 1e-9 * max(c.q, 1e-300) for u in unique):
            unique.append(c)
    return unique


def _candidate_intervals(
    sw: Sweep, floor: np.ndarray, slope_floor: float, omega_ref: float
) -> np.ndarray:
    """Mask (interval k - 1 .. k, branch) of the intervals where ``_interval_crossings``
    can find a crossing; it finds none in the others, which are not visited.

    Candidates: a rigid root at zero at q = 0 that is unstable at the next sample; a
    damping that changes sign (the q = 0 end counted stable unless its derivative
    says unstable, which is a candidate too); a stable interval whose derivative says
    Re(lambda) has a maximum inside (da > 0 > db, for the hump search).
    """
    la, lb = sw.lam[:-1], sw.lam[1:]
    da, db = sw.dlam_dq[:-1].real, sw.dlam_dq[1:].real
    at_zero = (sw.q[:-1] == 0.0)[:, None]
    unstable_a = (la.real > floor[:-1, None]) & ~at_zero
    unstable_b = lb.real > floor[1:, None]
    elastic = (
        (at_zero & (da > slope_floor))
        | (unstable_a != unstable_b)
        | (~unstable_a & (da > 0.0) & (db < 0.0))
    )
    rigid = np.abs(la) < ZERO_ROOT * omega_ref
    return np.where(rigid, at_zero & unstable_b, elastic)


def _conjugates(sw: Sweep, candidates: np.ndarray) -> np.ndarray:
    """``candidates`` without the lower-half-plane branches whose conjugate is another
    branch at both ends of the interval.

    Their crossings are the conjugates of that branch's (the state matrix is real),
    which ``crossings`` reports; they are not refined.
    """
    out = candidates.copy()
    for k, b in zip(*np.nonzero(candidates), strict=True):
        la, lb = sw.lam[k, b], sw.lam[k + 1, b]
        if la.imag < 0.0 and lb.imag < 0.0:
            twin = (sw.lam[k] == la.conjugate()) & (sw.lam[k + 1] == lb.conjugate())
            out[k, b] = not np.any(twin)
    return out


def _interval_crossings(
    ae: Aeroelastic,
    sw: Sweep,
    b: int,
    k: int,
    floor: np.ndarray,
    slope_floor: float,
    omega_ref: float,
) -> list[Crossing]:
    """The crossings of branch b between samples k - 1 and k (``crossings``)."""
    qa, qb = sw.q[k - 1], sw.q[k]
    la, lb = sw.lam[k - 1, b], sw.lam[k, b]
    name = _name(sw.labels[b])
    if abs(la) < ZERO_ROOT * omega_ref:  # rigid roots: zero at q = 0
        if qa == 0.0 and lb.real > floor[k]:
            q_star, lam = _rigid_onset(ae, qb, lb, floor[k])
            if lam.imag >= 0.0:
                return [Crossing(q_star, "onset", b, name, lam)]
        return []
    da = sw.dlam_dq[k - 1, b].real
    ra, unstable_a = la.real, la.real > floor[k - 1]
    if qa == 0.0:
        # roots at q = 0 are undamped up to round-off: the sign just above
        # zero is that of the exact derivative d Re(lambda)/dq there
        if da > slope_floor:
            return [Crossing(0.0, "onset", b, name, complex(la))] if la.imag >= 0.0 else []
        ra, unstable_a = -abs(ra) - 1e-300, False
    out = []
    for s_qa, s_la, s_qb, s_lb in _sign_segments(ae, sw, b, k, ra, unstable_a, floor[k]):
        start_stable = s_la.real < 0.0 or s_qa == qa and not unstable_a
        q_star, lam = _refine_from(ae, s_qa, s_la, s_qb, s_lb, start_stable, floor[k])
        if lam.imag < -1e-9 * abs(lam):
            continue  # the conjugate partner reports it
        kind = "onset" if start_stable else "restabilisation"
        out.append(Crossing(q_star, kind, b, name, lam))
    return out


def _sign_segments(
    ae: Aeroelastic, sw: Sweep, b: int, k: int, ra: float, unstable_a: bool, floor: float
) -> list[tuple[float, complex, float, complex]]:
    """Sub-intervals (qa, la, qb, lb) of samples k - 1 .. k with one sign change of
    branch b: the interval itself, or the two sides of a hump found inside it."""
    qa, qb = sw.q[k - 1], sw.q[k]
    la, lb = sw.lam[k - 1, b], sw.lam[k, b]
    rb, unstable_b = lb.real, lb.real > floor
    if unstable_a != unstable_b:
        return [(qa, la, qb, lb)]
    da, db = sw.dlam_dq[k - 1, b].real, sw.dlam_dq[k, b].real
    if unstable_a or not da > 0.0 > db:
        return []
    peak = hermite_maximum(ra, rb, da * (qb - qa), db * (qb - qa))[1]
    if peak <= HUMP_SEARCH * max(ra, rb):
        return []
    qm, lm = hump_peak(ae, qa, la, qb, lb)
    return [(qa, la, qm, lm), (qm, lm, qb, lb)] if lm.real > floor else []


#: State-matrix order from which ``_pair_roots`` refines the pair on T(lambda): measured
#: (one BLAS thread, decoupled test systems, guesses on the roots) all eigenvalues 0.08,
#: 0.22, 0.65 and 2.6 ms against 0.10, 0.12, 0.15 and 0.45 ms at orders 20, 40, 68, 100.
PAIR_REFINE_FROM = 32

#: Two roots refined from the two branches of a pair are one root found twice when they
#: agree to this fraction of their modulus (``_two_roots_near``).
SAME_PAIR_ROOT = 1e-6


def _two_roots_near(ae: Aeroelastic, q: float, guesses: np.ndarray) -> list[complex] | None:
    """The roots at q next to the two ``guesses``, each refined on T(lambda), or None.

    ``Quadratic.refine`` (one factorisation of order m each, against all eigenvalues
    of the state matrix of order 2m); None unless both land within NEAR_GUESS of
    their guesses, in the upper half plane, on two different roots.
    """
    T = ae.quadratic(q)
    start = seeded_start(ae.M.shape[0])
    out = []
    for guess in guesses:
        got = refined_near(T, complex(guess), start)
        if got is None or got.imag < 0.0:
            return None
        out.append(got)
    if abs(out[0] - out[1]) <= SAME_PAIR_ROOT * abs(out[0]):
        return None
    return out


def _pair_roots(ae: Aeroelastic, q: float, qa: float, qb: float, pair: np.ndarray) -> list[complex]:
    """The two roots (Im >= 0) of a pair of branches at q, least stable first.

    ``pair`` holds the two branches' roots at qa (row 0) and qb (row 1); each
    branch's root at q is the one next to its linear interpolation. A state matrix
    of order PAIR_REFINE_FROM or more refines those on T(lambda)
    (``_two_roots_near``); otherwise, or when that does not give two roots, all
    eigenvalues give the nearest to each, and when that is one root for both, the
    two nearest the middle of the pair. (Before the seventh session the two
    nearest the middle were always taken; of two branches of like frequency but
    very different damping, that was often a third root lying between them.)
    """
    t = (q - qa) / (qb - qa)
    guesses = pair[0] + t * (pair[1] - pair[0])
    if ae.size >= PAIR_REFINE_FROM:
        near = _two_roots_near(ae, q, guesses)
        if near is not None:
            return sorted(near, key=lambda v: -v.real)
    A, _ = ae.state_matrix(q)
    lam = scipy.linalg.eigvals(A, check_finite=False)
    lam = lam[lam.imag >= 0.0]
    nearest = [int(np.argmin(np.abs(lam - g))) for g in guesses]
    if nearest[0] == nearest[1]:
        nearest = list(np.argsort(np.abs(lam - np.mean(guesses)))[:2])
    return sorted((complex(lam[j]) for j in nearest), key=lambda v: -v.real)


def _pair_damping(ae: Aeroelastic, qa: float, qb: float, pair: np.ndarray):
    """q -> largest real part of the pair's two roots (see ``_pair_roots``)."""
    return lambda q: _pair_roots(ae, q, qa, qb, pair)[0].real


#: Branches (lowest at q = 0, one of each conjugate pair counted twice) searched for
#: hidden coalescences; the higher ones are the well-damped modes of a fine space.
HIDDEN_BRANCHES = 80


def _hidden_coalescences(
    ae: Aeroelastic, sw: Sweep, omega_ref: float, q_limit: float
) -> list[Crossing]:
    """Humps hidden between two samples where two frequencies cross, below ``q_limit``.

    Two modes can coalesce, flutter and separate again inside one interval
    while the damping at both ends shows nothing. Wherever the frequencies of
    two stable branches swap order, the larger real part of their two roots is
    maximised over the interval; if it is positive, both crossings are refined.
    A difference of frequencies within the round-off floor (ROUNDOFF max|lambda|:
    a coalesced pair) has no order and is no swap; at q = 0 the roots count as
    stable (undamped up to round-off). Only intervals starting below ``q_limit``
    (the first onset found otherwise) are searched: above it a hidden hump cannot
    change the first onset, and at high q the frequencies of many stable branches
    cross.
    """
    out: list[Crossing] = []
    n_q, _ = sw.lam.shape
    tiny = 1e-9 * omega_ref
    low = np.zeros(sw.lam.shape[1], dtype=bool)  # the HIDDEN_BRANCHES lowest at q = 0
    low[np.argsort(np.abs(sw.lam[0]))[:HIDDEN_BRANCHES]] = True
    for k in range(1, n_q):
        if sw.q[k - 1] >= q_limit:
            break
        la, lb = sw.lam[k - 1], sw.lam[k]
        stable_a = (la.real < 0) | (sw.q[k - 1] == 0.0)  # undamped at q = 0 up to round-off
        osc = np.nonzero(low & (la.imag > tiny) & (lb.imag > tiny) & stable_a & (lb.real < 0))[0]
        d_a = la.imag[osc][:, None] - la.imag[osc][None, :]
        d_b = lb.imag[osc][:, None] - lb.imag[osc][None, :]
        # a frequency difference within round-off (a coalesced pair) has no order
        ordered = (np.abs(d_a) > ROUNDOFF * np.max(np.abs(la))) & (
            np.abs(d_b) > ROUNDOFF * np.max(np.abs(lb))
        )
        for ii, jj in zip(*np.nonzero(np.triu((d_a * d_b < 0.0) & ordered, 1)), strict=True):
            i, j = osc[ii], osc[jj]
            qa, qb = float(sw.q[k - 1]), float(sw.q[k])
            pair = np.array([[la[i], la[j]], [lb[i], lb[j]]])
            worst = _pair_damping(ae, qa, qb, pair)
            import scipy.optimize  # on first need, as in ``assignment``

            res = scipy.optimize.minimize_scalar(
                lambda q, f=worst: -f(q),
                bounds=(qa, qb),
                method="bounded",
                options={"xatol": 1e-7 * max(qb, 1.0)},
            )
            qm = float(res.x)
            if -res.fun <= ROUNDOFF * np.max(np.abs(lb)):  # res.fun = -worst(qm)
                continue
            for lo, hi, kind in ((qa, qm, "onset"), (qm, qb, "restabilisation")):
                if worst(lo) * worst(hi) > 0.0:
                    continue  # the pair was already unstable at the end (reported there)
                q_star = scipy.optimize.brentq(worst, lo, hi, xtol=1e-14 * max(hi, 1.0), rtol=1e-12)
                lam = _pair_roots(ae, q_star, qa, qb, pair)[0]
                # the branch whose interpolated value is nearer carries the label
                t = (q_star - qa) / (qb - qa)
                guesses = pair[0] + t * (pair[1] - pair[0])
                b = (i, j)[int(np.argmin(np.abs(guesses - lam)))]
                out.append(Crossing(q_star, kind, int(b), _name(sw.labels[b]), lam))
    return out


def _rigid_onset(ae: Aeroelastic, qb: float, lb: complex, floor: float) -> tuple[float, complex]:
    """A rigid-body root unstable at the first grid point: where did it cross?

    The rigid roots leave zero like sqrt(q), so their sign just above q = 0 has
    no derivative to go by. Halving q towards 0 either finds a stable point
    (then ``refine_crossing`` refines the crossing between it and the unstable one) or stays
    unstable down to 1e-9 qb: the aircraft is statically unstable (negative
    static margin), reported as an onset at q = 0.
    """
    q_hi, l_hi = qb, lb
    for _ in range(30):
        q_lo = 0.5 * q_hi
        l_lo = eigenvalue_near(ae, q_lo, l_hi)
        if l_lo.real <= floor:
            return refine_crossing(ae, q_lo, l_lo, q_hi, l_hi, floor=floor)
        q_hi, l_hi = q_lo, l_lo
        if q_hi < 1e-9 * qb:
            return 0.0, l_hi
    return 0.0, l_hi


def _refine_from(
    ae: Aeroelastic,
    qa: float,
    la: complex,
    qb: float,
    lb: complex,
    start_stable: bool,
    floor: float,
) -> tuple[float, complex]:
    """``refine_crossing`` with a start point that may lie on the neutral q = 0 axis."""
    if qa == 0.0 and start_stable and la.real >= 0.0:
        # bracket from just above zero, where the damping has its derivative's sign
        qa = 1e-9 * qb
        la = _branch_root(ae, qa, 0.0, la, qb, lb)
        if la.real >= 0.0:
            return 0.0, la
    return refine_crossing(ae, qa, la, qb, lb, floor=floor)


def rigid_participation(ae: Aeroelastic, a: np.ndarray) -> float:
    """Fraction of |eta|^2 in the rigid-body modes, eta = Phi_0^T M a (q = 0 modes)."""
    if not ae.free:
        return 0.0
    _, phi0 = definite_eigh(ae.Kc, ae.M)
    eta = phi0.T @ ae.M @ a
    return float(np.sum(np.abs(eta[:2]) ** 2) / np.sum(np.abs(eta) ** 2))


#: Rigid-body participation above which a flutter mode is called body-freedom by the
#: legacy rule (``mechanism`` called without branch labels). The labelled rule does
#: not use it: participation is reported, not classified on.
BODY_FREEDOM_PARTICIPATION = 0.2

#: |Im lambda| / omega_1 below which a crossing is static (divergence).
STATIC_CROSSING = 1e-4

#: Label of the rigid-body (short-period / pitch) branches, see ``_labels``.
RIGID_LABEL = "rigid pitch"


def is_rigid(label: str) -> bool:
    """Whether a branch label (its q = 0 mode) is the rigid-body pitch / short-period branch."""
    return _name(label) == RIGID_LABEL


@dataclass(frozen=True)
class Coalescence:
    """The critical branch of an onset and the branch it coalesces with.

    Attributes
    ----------
    critical : str
        q = 0 mode of the critical (destabilised) branch, e.g. ``elastic mode 1``.
    partner : str
        q = 0 mode of its coalescence partner: the other branch (Im lambda >= 0)
        whose frequency is nearest at the onset; ``""`` for a static crossing or
        when there is no other oscillatory branch.
    branch, partner_branch : int or None
        Their column indices in the sweep.
    lam, lam_partner : complex or None
        Their roots at the onset q (the partner is the stable mirror of the
        coalescence: about the same frequency, damping of the opposite sign).
    frequency_gap : float or None
        |Im lam_partner - Im lam| / |Im lam| at the onset (small for a true
        coalescence); None when the critical root is real there.
    """

    critical: str
    partner: str
    branch: int | None = None
    partner_branch: int | None = None
    lam: complex | None = None
    lam_partner: complex | None = None
    frequency_gap: float | None = None


def branch_roots(
    ae: Aeroelastic,
    sw: Sweep,
    q: float,
    omega_ref: float,
    at_q: Roots | None = None,
    samples: list[Roots] | None = None,
) -> np.ndarray:
    """Roots of every tracked branch at q, in the sweep's column order.

    The roots are solved at the grid point next to q (the positive one of the
    bracketing pair nearer q), put in the sweep's order, and tracked to q with
    the sweep's own assignment and step halving.

    Parameters
    ----------
    ae : Aeroelastic
        Matrices of the design.
    sw : Sweep
        The tracked sweep.
    q : float
        Dynamic pressure inside the swept range.
    omega_ref : float
        Frequency scale of the tracking cost (first elastic frequency).
    at_q : Roots or None
        ``solve_roots(ae, q)`` when the caller has it (not solved again).
    samples : list of Roots or None
        The sweep's own roots with their vectors, in its order (``_tracked`` on
        ``ae``), when the caller has them (the grid point is not solved again).
    """
    hit = np.nonzero(sw.q == q)[0]
    if hit.size:
        return sw.lam[int(hit[0])].copy()
    hi = int(np.clip(np.searchsorted(sw.q, q), 1, len(sw.q) - 1))
    lo = hi - 1
    k = lo if sw.q[lo] > 0.0 and q - sw.q[lo] <= sw.q[hi] - q else hi
    if samples is not None:
        hist = [samples[k]]
    else:
        start = solve_roots(ae, float(sw.q[k]))
        hist = [start.take(assignment(np.abs(sw.lam[k][:, None] - start.lam[None, :])))]
    _advance(ae, hist, q, omega_ref, at_q)
    return hist[-1].lam


def coalescence(
    ae: Aeroelastic,
    sw: Sweep,
    onset: Crossing,
    omega_ref: float,
    at_onset: Roots | None = None,
    samples: list[Roots] | None = None,
) -> Coalescence:
    """Critical branch and coalescence partner of an onset (docs/flutter.md).

    The partner is the branch other than the critical one, among those with
    Im lambda >= 0 (the critical root's conjugate excluded), whose frequency is
    nearest the critical root's at the onset q. A static onset (real root, or the
    q = 0 instability of a statically unstable aircraft) has no partner.

    Parameters
    ----------
    ae : Aeroelastic
        Matrices of the design.
    sw : Sweep
        The tracked sweep the onset was found on.
    onset : Crossing
        The onset crossing.
    omega_ref : float
        First elastic natural frequency [rad/s].
    at_onset : Roots or None
        ``solve_roots(ae, onset.q)`` when the caller has it (not solved again).
    samples : list of Roots or None
        The sweep's roots with their vectors (``branch_roots``).
    """
    static = abs(onset.lam.imag) < STATIC_CROSSING * omega_ref
    if static or onset.q <= 0.0:
        return Coalescence(onset.label, "", onset.branch, None, onset.lam)
    lam = branch_roots(ae, sw, onset.q, omega_ref, at_onset, samples)
    c = int(np.argmin(np.abs(lam - onset.lam)))
    tiny = STATIC_CROSSING * omega_ref
    cand = [b for b in range(len(lam)) if b != c and lam[b].imag > -tiny]
    if not cand:
        return Coalescence(onset.label, "", c, None, complex(lam[c]))
    p = min(cand, key=lambda b: abs(lam[b].imag - lam[c].imag))
    # a critical root on the real axis (an extreme input's round-off) has no frequency gap
    size = abs(lam[c].imag)
    gap = float(abs(lam[p].imag - lam[c].imag) / size) if size > 0.0 else None
    partner = _name(sw.labels[p])
    return Coalescence(onset.label, partner, c, p, complex(lam[c]), complex(lam[p]), gap)


def mechanism(
    ae: Aeroelastic,
    lam: complex,
    a: np.ndarray,
    omega_ref: float,
    critical: str | None = None,
    partner: str | None = None,
) -> str:
    """``divergence``, ``body-freedom`` or ``bending-torsion`` of an onset (docs/flutter.md).

    Parameters
    ----------
    ae : Aeroelastic
        Matrices of the design.
    lam : complex
        Root at the onset.
    a : np.ndarray
        Its displacement amplitudes (used only by the legacy rule).
    omega_ref : float
        First elastic natural frequency [rad/s].
    critical, partner : str or None
        q = 0 modes of the critical branch and of its coalescence partner
        (``coalescence``). With them: a real root is divergence; either branch
        being the rigid pitch (short-period) branch is body-freedom; two elastic
        branches are bending-torsion. Without them (legacy): body-freedom when
        the rigid-body participation of ``a`` exceeds BODY_FREEDOM_PARTICIPATION.
    """
    if abs(lam.imag) < STATIC_CROSSING * omega_ref:
        return "divergence"
    if critical is None and partner is None:
        if rigid_participation(ae, a) > BODY_FREEDOM_PARTICIPATION:
            return "body-freedom"
        return "bending-torsion"
    if is_rigid(critical or "") or is_rigid(partner or ""):
        return "body-freedom"
    return "bending-torsion"


def _short(label: str) -> str:
    """``elastic mode 2`` -> ``mode 2`` for one-line descriptions."""
    return _name(label).removeprefix("elastic ")


def grid(q_max: float, points: int) -> np.ndarray:
    """Uniform sweep grid from 0 to q_max."""
    if not (q_max > 0.0 and math.isfinite(q_max)) or points < 3:
        raise AnalysisError(
            f"flutter sweep needs q_max > 0 and >= 3 points (got {q_max}, {points})"
        )
    return np.linspace(0.0, q_max, points)


#: What a first onset at q = 0 means and what to change, for the messages of the commands
#: that cannot go on from it (``mdo run`` max-flutter, ``mdo envelope``).
STATICALLY_UNSTABLE = (
    "the aircraft is statically unstable; move the mass centre forward"
    " (fuselage.cg_root_chord_fraction)"
)


@dataclass(frozen=True)
class FlutterResult:
    """Outcome of a flutter search.

    Attributes
    ----------
    q_flutter : float or None
        First onset of instability [force/length^2]; None when stable up to q_max.
    lambda_a : float or None
        Its nondimensional value, Eq. (44).
    frequency_hz, Omega : float or None
        Flutter frequency [Hz] and its Eq. (43) parameter.
    frequency_ratio : float or None
        Flutter frequency / first elastic natural frequency (Weisshaar's ratio).
    mechanism : str
        ``body-freedom``, ``bending-torsion``, ``divergence`` or ``none``, from
        the branches that coalesce (docs/flutter.md).
    critical_mode : str
        The q = 0 mode of the critical branch.
    rigid_participation : float or None
        Rigid-body share of the flutter mode (modal coordinates of q = 0);
        reported, not used by the classification.
    crossings : list of Crossing
        All damping sign changes up to q_max.
    sweep : Sweep
        The tracked roots.
    mode : np.ndarray or None
        Flutter mode displacement amplitudes over [w_R, psi_R, a_w] (or a_w).
    omega_1 : float
        First elastic natural frequency [rad/s].
    lambda_a_per_q : float
        lambda_a / q [length^2/force].
    partner_mode : str
        The q = 0 mode of the coalescence partner of the critical branch
        (``""`` for a static onset or no flutter).
    coalescence : Coalescence or None
        Critical and partner branches with their roots at the onset.
    notes : tuple of str
        Warnings about the searched range (``searchable_range``).
    natural_hz : np.ndarray or None
        The first elastic natural frequencies of the unreduced matrices at q = 0 [Hz], for
        the error estimate of the flutter q, which covers those of its critical mode and
        partner (set by ``mdo.aeroelastic.analysis.with_natural_hz`` in
        ``mdo.refinement.refined_flutter``; None elsewhere).
    """

    q_flutter: float | None
    lambda_a: float | None
    frequency_hz: float | None
    Omega: float | None
    frequency_ratio: float | None
    mechanism: str
    critical_mode: str
    rigid_participation: float | None
    crossings: list[Crossing]
    sweep: Sweep
    mode: np.ndarray | None
    omega_1: float
    lambda_a_per_q: float
    partner_mode: str = ""
    coalescence: Coalescence | None = None
    notes: tuple[str, ...] = ()
    natural_hz: np.ndarray | None = None

    @property
    def description(self) -> str:
        """Mechanism and branches in one line.

        E.g. ``bending-torsion (mode 1 with mode 2, rigid-body participation 24 %)``.
        """
        if self.q_flutter is None:
            return "none"
        branches = _short(self.critical_mode)
        if self.partner_mode:
            branches += f" with {_short(self.partner_mode)}"
        share = self.rigid_participation
        if share is not None and RIGID_LABEL in self.sweep.labels:
            branches += f", rigid-body participation {100.0 * share:.0f} %"
        return f"{self.mechanism} ({branches})"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (units of the problem file; non-finite numbers as None).

        The one serialisation of a flutter result: the CLI's JSON, summary.json,
        trade-off points and regression records all take theirs from it.
        """
        return {
            "q_max": json_number(self.sweep.q[-1]),
            "q_flutter": json_number(self.q_flutter),
            "lambda_a": json_number(self.lambda_a),
            "frequency_hz": json_number(self.frequency_hz),
            "Omega": json_number(self.Omega),
            "frequency_ratio": json_number(self.frequency_ratio),
            "first_elastic_hz": json_number(self.omega_1 / (2 * math.pi)),
            "mechanism": self.mechanism,
            "description": self.description,
            "critical_mode": self.critical_mode,
            "partner_mode": self.partner_mode,
            "rigid_participation": json_number(self.rigid_participation),
            "notes": list(self.notes),
            "crossings": [
                {
                    "q": json_number(c.q),
                    "lambda_a": json_number(c.q * self.lambda_a_per_q),
                    "kind": c.kind,
                    "mode": c.label,
                    "frequency_hz": json_number(abs(c.lam.imag) / (2 * math.pi)),
                }
                for c in self.crossings
            ],
        }


#: q_max / aerodynamic scale below which the aerodynamic terms change the roots by
#: less than their round-off (``ROUNDOFF``): the search cannot tell stable from unstable.
RESOLVE_LOW = 1e-9

#: q_max / aerodynamic scale above which the roots are aerodynamic and the damping of
#: the elastic branches is below the round-off of the aerodynamic terms: the search
#: stops there.
RESOLVE_HIGH = 1e6


def searchable_range(ae: Aeroelastic, q_max: float) -> tuple[float, tuple[str, ...]]:
    """The top of the search for a requested q_max, and notes when the request is
    outside what the model resolves (below: nothing can be resolved; above: the
    search stops at RESOLVE_HIGH times the aerodynamic scale)."""
    q_s = ae.aerodynamic_scale
    if q_max < RESOLVE_LOW * q_s:
        return q_max, (
            f"q_max = {q_max:.3g} is {q_max / q_s:.1e} of the dynamic pressure at which the"
            f" aerodynamic terms match the structural ones (q = {q_s:.4g}): they change the"
            " roots by less than round-off, so no instability can be resolved below it",
        )
    top = RESOLVE_HIGH * q_s
    if q_max > top:
        return top, (
            f"q_max = {q_max:.3g} is {q_max / q_s:.1e} times the dynamic pressure at which the"
            f" aerodynamic terms match the structural ones (q = {q_s:.4g}): above"
            f" q = {top:.3g} the elastic damping is below the round-off of the aerodynamic"
            f" terms, so the search stopped there",
        )
    return q_max, ()


def flutter_search(
    ae: Aeroelastic,
    q_grid: np.ndarray,
    omega_scale: float,
    lambda_a_per_q: float,
    notes: tuple[str, ...] = (),
) -> FlutterResult:
    """Sweep, find every crossing, refine the first onset and classify it.

    Parameters
    ----------
    ae : Aeroelastic
        Matrices of the design.
    q_grid : np.ndarray
        Ascending dynamic pressures from 0.
    omega_scale : float
        Omega / omega of Eq. (43) [s].
    lambda_a_per_q : float
        lambda_a / q of Eq. (44).
    notes : tuple of str
        Notes on the range (``searchable_range``) to keep with the result.
    """
    lam0 = definite_eigh(ae.Kc, ae.M, eigvals_only=True)
    k = 2 if ae.free else 0
    omega_1 = float(math.sqrt(max(lam0[k], 0.0)))
    if not omega_1 > 0.0:
        raise AnalysisError("first elastic natural frequency is not positive")
    sw, samples = _tracked(ae, q_grid, omega_1)
    found = crossings(ae, sw, omega_1)
    onset = next((c for c in found if c.kind == "onset"), None)
    if onset is None:
        return FlutterResult(
            None,
            None,
            None,
            None,
            None,
            "none",
            "",
            None,
            found,
            sw,
            None,
            omega_1,
            lambda_a_per_q,
            notes=notes,
        )
    # an onset at q = 0 (static instability) is described just above it
    q_mode = onset.q if onset.q > 0.0 else 1e-9 * float(q_grid[1])
    roots = solve_roots(ae, q_mode)
    j = int(np.argmin(np.abs(roots.lam - onset.lam)))
    a = ae.displacement(roots.right[:, j], roots.lam[j], q_mode)
    omega_f = abs(onset.lam.imag)
    co = coalescence(ae, sw, onset, omega_1, roots if q_mode == onset.q else None, samples)
    return FlutterResult(
        q_flutter=onset.q,
        lambda_a=onset.q * lambda_a_per_q,
        frequency_hz=omega_f / (2.0 * math.pi),
        Omega=omega_f * omega_scale,
        frequency_ratio=omega_f / omega_1,
        mechanism=mechanism(ae, onset.lam, a, omega_1, co.critical, co.partner),
        critical_mode=onset.label,
        rigid_participation=rigid_participation(ae, a),
        crossings=found,
        sweep=sw,
        mode=ae.expand(a),
        omega_1=omega_1,
        lambda_a_per_q=lambda_a_per_q,
        partner_mode=co.partner,
        coalescence=co,
        notes=notes,
    )
