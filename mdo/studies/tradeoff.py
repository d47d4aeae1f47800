"""Weight-versus-flutter trade-off: one optimization per weight budget or required flutter q.

Each point solves ``mdo.optimization.optimize.optimize`` with the problem's own settings and
one number changed: ``weight_budget`` (max-flutter, ``--budgets``) or
``q_required`` (min-weight, ``--q-required``). The points, in the order given,
are split into contiguous *chains*; along a chain every point starts from the
optimum of the last converged point before it (``optimize`` projects a start
that violates the new budget onto it), the first point of a chain from the
nominal design. A point's result is a function of its *inputs* alone (the
problem file's SHA-256, the overrides, the objective, the value and the start
vector), so every executor that respects the chains gives the same numbers:
serially in this process, or on a Dask cluster, where each point is one future
that depends on its predecessor's future (Dask runs the chains in parallel).

Every finished point is written at once to ``tradeoff_points/point_NNN.json``
through a temporary file and ``os.replace``, so a point file is complete or
absent. A rerun reuses every point file whose recorded inputs equal the inputs
the point would be computed from, so a killed study resumes where it stopped
and a changed problem, range or chaining recomputes exactly what it changes.
Workers rebuild the model from the problem file path (checked against the
hash), never receive CasADi objects.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import functools
import hashlib
import io
import json
import logging
import math
import shutil
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mdo import __version__, plots
from mdo.files import json_number, write_atomic
from mdo.optimization.convex import BudgetError, check_budget
from mdo.optimization.design import laminate_weight_vector
from mdo.optimization.optimize import OptimizationResult, OptimizationSpec, optimize_converged
from mdo.problem import ProblemError
from mdo.run import Job, prepare
from mdo.structure.modes import AnalysisError
from mdo.threads import single_blas_thread

#: Folder (inside the results folder) of the one-file-per-point records.
POINTS_DIR = "tradeoff_points"

#: Version of the point computation (start policy, record fields); part of every
#: point's inputs, so a change recomputes old point files instead of reusing them.
POINT_FORMAT = 2

#: Record fields that depend on the machine, not on the inputs (left out of comparisons).
TIMING_FIELDS = ("seconds",)

#: Objective of each range flag.
OBJECTIVES = {"--budgets": "max-flutter", "--q-required": "min-weight"}

# One optimization at a time per process: a Dask worker with several threads
# must not run two Ipopt/MUMPS solves (or build the cached model) concurrently.
_LOCK = threading.Lock()


class StudyError(ValueError):
    """A trade-off argument is invalid (range, chains, executor); one line for the user."""


@dataclass(frozen=True)
class Study:
    """What a trade-off computes; everything a worker needs, picklable and small.

    Attributes
    ----------
    path : str
        Absolute path of the problem file (workers rebuild the model from it).
    sha256 : str
        Hash of the file's bytes; a worker that reads a different file refuses.
    overrides : tuple of (str, value)
        Dotted-key overrides of the problem file, sorted.
    objective : str
        ``"max-flutter"`` (values are weight budgets) or ``"min-weight"``
        (values are required flutter q).
    values : tuple of float
        The budgets [force] or required q [force/length^2], in chain order.
    chains : int
        Number of contiguous chains the values are split into.
    """

    path: str
    sha256: str
    overrides: tuple[tuple[str, Any], ...]
    objective: str
    values: tuple[float, ...]
    chains: int

    @property
    def value_name(self) -> str:
        """``"budget"`` or ``"q_required"``."""
        return "budget" if self.objective == "max-flutter" else "q_required"

    def chain_indices(self) -> list[list[int]]:
        """Point indices of each chain: contiguous blocks whose sizes differ by at most one."""
        blocks = np.array_split(np.arange(len(self.values)), self.chains)
        return [[int(i) for i in b] for b in blocks]


@dataclass
class TradeoffResult:
    """Outcome of ``run_tradeoff``.

    Attributes
    ----------
    study : Study
        The study.
    points : list of dict
        One record per value (see ``solve_point``), in the order of ``study.values``.
    computed, reused : int
        Points optimized in this run and points taken from their files.
    seconds : float
        Wall time of this run.
    executor : str
        ``"serial"`` or a description of the Dask cluster.
    """

    study: Study
    points: list[dict[str, Any]]
    computed: int
    reused: int
    seconds: float
    executor: str


def parse_range(text: str, flag: str) -> list[float]:
    """``'A:B:COUNT'`` -> COUNT evenly spaced values from A to B (A to B order kept).

    Raises
    ------
    StudyError
        When the text is not two finite numbers and a positive count giving
        distinct values.
    """
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, count = float(parts[0]), float(parts[1]), int(parts[2])
        if not (math.isfinite(a) and math.isfinite(b)) or count < 1:
            raise ValueError
        if count == 1 and a != b or count > 1 and a == b:
            raise ValueError
    except ValueError:
        raise StudyError(
            f"{flag}: expected START:STOP:COUNT with finite numbers and a positive integer "
            f"COUNT giving distinct values (COUNT 1 needs START = STOP) (got {text!r})"
        ) from None
    if count == 1:
        return [a]
    return [a + (b - a) * i / (count - 1) for i in range(count)]


def check_values(job: Job, path: str | Path, flag: str, values: Sequence[float]) -> None:
    """Reject budgets below the least weight the gauges allow, non-positive values, and
    a file whose requirement is its envelope (``design.envelope_margin``)."""
    u = job.model.aircraft.units
    if job.spec.conditions:
        raise StudyError(
            f"{path}: design.envelope_margin: a trade-off varies one required q or budget;"
            " the envelope sets the required q at each Mach number (use mdo run)"
        )
    if flag == "--budgets":
        w_vec = laminate_weight_vector(job.model, u.g)
        try:
            check_budget(job.space, w_vec, min(values), u.force)
        except BudgetError as exc:
            raise StudyError(f"{path}: {flag}: {exc}") from None
    elif min(values) <= 0.0:
        raise StudyError(
            f"{path}: {flag}: every required flutter q must be positive "
            f"(got {min(values):.6g} {u.pressure})"
        )


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def make_study(
    path: str | Path,
    objective: str,
    values: Sequence[float],
    overrides: dict[str, Any] | None = None,
    chains: int = 1,
) -> Study:
    """A ``Study`` of a problem file; ``chains`` is clipped to the number of values."""
    if objective not in OBJECTIVES.values():
        raise StudyError(f"objective must be one of {sorted(OBJECTIVES.values())}")
    if chains < 1:
        raise StudyError(f"--chains: must be a positive integer (got {chains})")
    if not values:
        raise StudyError("a trade-off needs at least one value")
    p = Path(path).resolve()
    try:
        sha = file_sha256(p)
    except OSError as exc:
        raise ProblemError(path, "(file)", f"cannot read: {exc.strerror or exc}") from None
    return Study(
        str(p),
        sha,
        tuple(sorted((overrides or {}).items())),
        objective,
        tuple(float(v) for v in values),
        min(chains, len(values)),
    )


def point_inputs(
    study: Study, value: float, x_start: list[float] | None, terms: int | None = None
) -> dict[str, Any]:
    """Everything a point's result depends on (a point file is reused only if these match)."""
    return {
        "method": f"mdo {__version__}, point format {POINT_FORMAT}",
        "problem_sha256": study.sha256,
        "overrides": json.loads(json.dumps(dict(study.overrides), sort_keys=True)),
        "objective": study.objective,
        "value": float(value),
        "x_start": None if x_start is None else [float(v) for v in x_start],
        "start_terms": terms,
    }


def next_start(prev: dict[str, Any] | None) -> list[float] | None:
    """Start of the point after ``prev``: its optimum if it converged, else its own start."""
    if prev is None:
        return None
    if prev["status"] == "converged" and prev.get("x") is not None:
        return list(prev["x"])
    return prev["inputs"]["x_start"]


def next_terms(prev: dict[str, Any] | None) -> int | None:
    """Ritz level (``ritz.terms``) the point after ``prev`` starts on: the level ``prev``'s
    optimum was confirmed on when it converged, else ``prev``'s own start level.

    A chain continues where the finer-level confirmation left it: a warm start on
    the coarser level can lead Ipopt to a local optimum the finer level does not
    have (AN1 at 950 lbf from the 900-lbf optimum: q 197 on 8x10, the cap on 10x13).
    """
    if prev is None:
        return None
    if prev["status"] == "converged" and prev.get("terms") is not None:
        return int(prev["terms"])
    return prev["inputs"].get("start_terms")


def point_spec(spec: OptimizationSpec, objective: str, value: float) -> OptimizationSpec:
    """The problem's spec with the objective and its one number set to this point's."""
    if objective == "max-flutter":
        return dataclasses.replace(spec, objective=objective, weight_budget=value)
    return dataclasses.replace(spec, objective=objective, q_required=value, weight_budget=None)


@functools.lru_cache(maxsize=4)
def _job(path: str, sha256: str, overrides: str) -> Job:
    """The prepared problem of one process (quiet Ipopt unless the file asks otherwise)."""
    job = prepare(path, json.loads(overrides))
    quiet = {"print_level": 0, "sb": "yes"}
    ipopt = {**quiet, **job.spec.ipopt}
    return dataclasses.replace(job, spec=dataclasses.replace(job.spec, ipopt=ipopt))


def study_job(study: Study, terms: int | None = None) -> Job:
    """The (per-process cached) prepared problem of a study, after checking the file's hash;
    on the Ritz level ``terms`` when given (the level a chain's previous point ended on)."""
    if file_sha256(study.path) != study.sha256:
        raise ProblemError(
            study.path,
            "(file)",
            "changed since the trade-off started (or differs on this worker)",
        )
    overrides = dict(study.overrides) | ({} if terms is None else {"ritz.terms": terms})
    return _job(study.path, study.sha256, json.dumps(overrides, sort_keys=True))


def solve_point(
    study: Study,
    index: int,
    prev: dict[str, Any] | None,
    stored: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Optimize one point of a study (the task a worker runs).

    Parameters
    ----------
    study : Study
        The study.
    index : int
        Index of the point in ``study.values``.
    prev : dict or None
        Record of the previous point of the chain (None for a chain's first point);
        its optimum is the start (``next_start``).
    stored : dict, optional
        The point's record from an earlier run; returned unchanged when its inputs
        equal this point's (no optimization).

    Returns
    -------
    dict
        JSON-ready record: ``index``, ``chain``, ``position``, ``inputs``, the
        value (``budget`` or ``q_required``), ``status`` and ``reason`` (from
        ``optimize``'s verification), ``q_flutter``, ``lambda_a``,
        ``frequency_hz``, ``mechanism`` of the verified optimum, the NLP bound
        ``beta``, ``weight``, design vector ``x``, solver status and
        iterations, active constraints, the ``baseline`` design's weight and
        flutter, ``cold_retry`` (None, or the warm start's failure and the
        status of the retry from the nominal design, whose result is kept
        when it converged) and ``seconds``.
    """
    value = study.values[index]
    chain, position = next(
        (c, k)
        for c, ids in enumerate(study.chain_indices())
        for k, i in enumerate(ids)
        if i == index
    )
    x_start, terms = next_start(prev), next_terms(prev)
    inputs = point_inputs(study, value, x_start, terms)
    if stored is not None and stored.get("inputs") == inputs:
        return stored
    record: dict[str, Any] = {
        "index": index,
        "chain": chain,
        "position": position,
        "inputs": inputs,
        "objective": study.objective,
        study.value_name: value,
    }
    with _LOCK, single_blas_thread():
        job = study_job(study, terms)
        spec = point_spec(job.spec, study.objective, value)
        t0 = time.perf_counter()
        outcome = _optimize(job, spec, x_start)
        record["cold_retry"] = None
        if outcome["status"] != "converged" and x_start is not None:
            # a warm start can strand Ipopt (OR1 above 1250 lbf: Infeasible_Problem_Detected
            # from the neighbour's optimum, converged from the nominal design): retry cold
            cold = _optimize(job, spec, None)
            record["cold_retry"] = {
                "warm_start_reason": outcome["reason"],
                "status": cold["status"],
            }
            if cold["status"] == "converged":
                outcome = cold
        record.update(outcome)
        record["seconds"] = time.perf_counter() - t0
    return record


def _optimize(job: Job, spec: OptimizationSpec, x_start: list[float] | None) -> dict[str, Any]:
    """One ``optimize`` call as record fields (an analysis error is a failed point)."""
    try:
        model, res = optimize_converged(
            job.model,
            job.space,
            spec,
            x_start=None if x_start is None else np.asarray(x_start, dtype=float),
        )
    except AnalysisError as exc:
        return _failed(f"analysis failed: {exc}")
    return {**_outcome(res), "terms": model.aircraft.ritz.terms}


#: The keys of a flutter result (``FlutterResult.to_dict``) a trade-off point keeps.
FLUTTER_KEYS = ("q_flutter", "lambda_a", "frequency_hz", "mechanism")


def _flutter(fr: Any) -> dict[str, Any]:
    record = {} if fr is None else fr.to_dict()
    return {k: record.get(k) for k in FLUTTER_KEYS}


def _outcome(res: OptimizationResult) -> dict[str, Any]:
    return {
        "status": res.status,
        "reason": res.reason,
        **_flutter(res.optimum),
        "beta": json_number(res.beta),
        "weight": json_number(res.weight),
        "x": [float(v) for v in res.x],
        "solver": res.solver,
        "solver_status": res.solver_status,
        "iterations": int(res.iterations),
        "exchange_rounds": res.exchanges,
        "start_projected": bool(res.projection and res.projection.moved),
        "active": list(res.active),
        "baseline": {"weight": json_number(res.weight0), **_flutter(res.baseline)},
        "level": res.level,
        "finer_level": res.finer.level if res.finer else None,
        "error_estimate": json_number(res.finer.change) if res.finer else None,
    }


def _failed(reason: str) -> dict[str, Any]:
    return {
        "status": "failed",
        "reason": reason,
        **_flutter(None),
        "beta": None,
        "weight": None,
        "x": None,
        "solver": None,
        "solver_status": "error",
        "iterations": 0,
        "exchange_rounds": 0,
        "start_projected": False,
        "active": [],
        "baseline": None,
    }


#: Keys every stored point record has (converged or failed); a file without one of
#: them (edited or truncated by hand) is recomputed.
POINT_KEYS = frozenset(_failed("")) | {
    "index",
    "chain",
    "position",
    "inputs",
    "objective",
    "cold_retry",
    "seconds",
}


def without_timing(record: dict[str, Any]) -> dict[str, Any]:
    """A record without its machine-dependent fields (for exact comparisons)."""
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


# ---------------------------------------------------------------- files


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON through a temporary file in the same folder and ``os.replace`` it."""
    write_atomic(path, lambda f: f.write(json.dumps(obj, indent=1).encode("utf-8")))


def point_path(points_dir: Path, index: int) -> Path:
    """File of one point's record."""
    return points_dir / f"point_{index:03d}.json"


def read_point(path: Path) -> dict[str, Any] | None:
    """A point record, or None if the file is missing, unreadable or incomplete (then
    it is recomputed)."""
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and POINT_KEYS <= rec.keys() else None


# ---------------------------------------------------------------- execution


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client on a new local cluster (``workers``) or an existing one, else None.

    The local cluster has ``workers`` processes of one thread each, no dashboard,
    and workers that inherit this process's environment (see below).
    """
    if workers is None and scheduler is None:
        yield None
        return
    if workers is not None and scheduler is not None:
        raise StudyError("--workers and --scheduler exclude each other")
    if workers is not None and workers < 1:
        raise StudyError(f"--workers: must be a positive integer (got {workers})")
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise StudyError(f"--scheduler: cannot connect to {scheduler}: {exc}") from None
        with client:
            yield client
        return
    # Dask's nanny sets OMP/MKL/OPENBLAS_NUM_THREADS=1 in new workers. OpenBLAS started
    # that way rounds differently (last bits, 1e-12 relative in flutter q) from one limited
    # to one thread at run time (threadpoolctl, as here and in solve_point), so the workers
    # would not reproduce a serial run exactly: they inherit this process's environment.
    environ = {"MALLOC_TRIM_THRESHOLD_": 65536}
    with (
        dask.config.set({"distributed.nanny.pre-spawn-environ": environ}),
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def cluster_workers(client: Any) -> int:
    """Number of workers of a Dask cluster (the default chain count on it)."""
    return max(1, len(client.scheduler_info().get("workers", {})))


def run_tradeoff(
    study: Study,
    out_dir: Path,
    client: Any | None = None,
    force: bool = False,
    progress: bool = True,
) -> TradeoffResult:
    """Compute (or resume) a study; every finished point goes to its file at once.

    Parameters
    ----------
    study : Study
        The study.
    out_dir : Path
        Results folder; point files go to ``out_dir / POINTS_DIR``.
    client : distributed.Client, optional
        Run the points on this Dask cluster (one future per point, each depending
        on its chain predecessor's); default: serially in this process.
    force : bool
        Delete the point files first and recompute every point.
    progress : bool
        Progress bar (tqdm, stderr, only on a terminal) and one status line per
        finished point on stderr.
    """
    t0 = time.perf_counter()
    points_dir = _points_dir(out_dir, force)
    n = len(study.values)
    stored = {i: r for i in range(n) if (r := read_point(point_path(points_dir, i))) is not None}
    done, todo = plan_resume(study, stored)
    executor = "serial" if client is None else f"dask ({cluster_workers(client)} workers)"
    log = _Progress(study, points_dir, stored, done, executor, progress)
    try:
        if client is None:
            for prev, rest in todo:
                for i in rest:
                    prev = solve_point(study, i, prev, stored.get(i))
                    log.finish(prev)
        else:
            _run_dask(client, study, todo, stored, log.finish)
    finally:
        log.bar.close()
    for stale in points_dir.glob("point_*.json"):  # from an earlier, longer study
        if stale.stem.removeprefix("point_").isdigit() and int(stale.stem[6:]) >= n:
            stale.unlink(missing_ok=True)
    points = [done[i] for i in range(n)]
    return TradeoffResult(
        study, points, log.computed, log.reused, time.perf_counter() - t0, executor
    )


def _points_dir(out_dir: Path, force: bool) -> Path:
    """The point-file folder, emptied with ``force``, without a killed write's leftovers."""
    points_dir = out_dir / POINTS_DIR
    if force and points_dir.exists():
        shutil.rmtree(points_dir)
    points_dir.mkdir(parents=True, exist_ok=True)
    for tmp in points_dir.glob(".point_*.tmp"):  # left by a kill between write and rename
        tmp.unlink(missing_ok=True)
    return points_dir


Plan = list[tuple[dict[str, Any] | None, list[int]]]


def plan_resume(
    study: Study, stored: dict[int, dict[str, Any]]
) -> tuple[dict[int, dict[str, Any]], Plan]:
    """Points to reuse and chains to compute.

    A stored point is reused while its chain's points before it were too and its
    inputs (value, warm start) are those this study would give it. Returns the
    reused records by index and, per chain with work left, (the record it
    starts from, the indices to compute in order).
    """
    done: dict[int, dict[str, Any]] = {}
    todo: Plan = []
    for chain in study.chain_indices():
        prev, k = None, 0
        while k < len(chain):
            rec = stored.get(chain[k])
            inputs = point_inputs(study, study.values[chain[k]], next_start(prev))
            if rec is None or rec.get("inputs") != inputs:
                break
            done[chain[k]] = prev = rec
            k += 1
        if k < len(chain):
            todo.append((prev, chain[k:]))
    return done, todo


class _Progress:
    """Writes each finished point to its file and reports it (tqdm bar, status lines)."""

    def __init__(
        self,
        study: Study,
        points_dir: Path,
        stored: dict[int, dict[str, Any]],
        done: dict[int, dict[str, Any]],
        executor: str,
        progress: bool,
    ) -> None:
        self.study, self.points_dir, self.stored, self.done = study, points_dir, stored, done
        self.progress = progress
        self.computed, self.reused = 0, len(done)
        chains = f"{study.chains} chain{'s' * (study.chains > 1)}"
        self.bar = tqdm(
            total=len(study.values),
            initial=self.reused,
            desc=f"trade-off ({executor}, {chains})",
            unit="point",
            file=sys.stderr,
            disable=None if progress else True,
        )

    def finish(self, rec: dict[str, Any]) -> None:
        """Store (unless unchanged) and report one finished point."""
        i = rec["index"]
        if rec != self.stored.get(i):
            write_json_atomic(point_path(self.points_dir, i), rec)
            self.computed += 1
        else:
            self.reused += 1
        self.done[i] = rec
        failed = sum(r["status"] != "converged" for r in self.done.values())
        self.bar.set_postfix_str(f"{failed} failed", refresh=False)
        self.bar.update(1)
        if self.progress:
            why = f" ({rec['reason'][:100]})" if rec["reason"] else ""
            n = len(self.study.values)
            line = f"  {len(self.done)}/{n} {_short(self.study, rec)}: {rec['status']}{why}"
            self.bar.write(line, sys.stderr)


def _run_dask(
    client: Any,
    study: Study,
    todo: Plan,
    stored: dict[int, dict[str, Any]],
    finish: Callable[[dict[str, Any]], None],
) -> None:
    """One future per point; a chain's futures depend on each other, chains run in parallel."""
    from distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    futures = []
    for prev, rest in todo:
        dep: Any = prev
        for i in rest:
            dep = client.submit(
                solve_point, study, i, dep, stored.get(i), key=f"mdo-tradeoff-{tag}-{i:03d}"
            )
            futures.append(dep)
    try:
        for fut in as_completed(futures):
            finish(fut.result())
    finally:
        client.cancel([f for f in futures if not f.done()])


def _short(study: Study, rec: dict[str, Any]) -> str:
    q = rec.get("q_flutter")
    what = f"q {q:.5g}" if q is not None else "no q"
    return f"{study.value_name} {rec[study.value_name]:.6g} -> {what} ({rec.get('mechanism')})"


# ---------------------------------------------------------------- checks and tables


def monotonicity_violations(points: Sequence[dict[str, Any]], rtol: float = 1e-6) -> list[int]:
    """Converged points that a converged point with a smaller value dominates.

    Max-flutter: more budget never gives a lower verified bound beta (the flutter q,
    or q_cap for a point flutter-free up to it: q above the cap is not sought);
    min-weight: a higher required q never needs less weight. A violation means a
    local optimum.
    """
    conv = [p for p in points if p["status"] == "converged"]
    if not conv:
        return []
    key = "budget" if "budget" in conv[0] else "q_required"
    conv.sort(key=lambda p: p[key])
    metric = "beta" if key == "budget" else "weight"
    out, best = [], -math.inf
    for p in conv:
        v = p[metric]
        if v < best * (1.0 - rtol):
            out.append(p["index"])
        best = max(best, v)
    return sorted(out)


def tradeoff_csv(study: Study, job: Job, points: Sequence[dict[str, Any]]) -> str:
    """CSV: index, chain, value, weight, q, lambda_a, mechanism, status, reason, design vector."""
    u = job.model.aircraft.units
    value_col = (
        f"budget [{u.force}]" if study.objective == "max-flutter" else f"q_required [{u.pressure}]"
    )
    names = [f"{n} [{un}]" for n, un in zip(job.space.names, job.space.units, strict=True)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "index",
            "chain",
            value_col,
            f"weight [{u.force}]",
            f"q_flutter [{u.pressure}]",
            "lambda_a",
            "mechanism",
            "status",
            "reason",
            *names,
        ]
    )
    for p in points:
        x = p.get("x") or [None] * len(names)
        w.writerow(
            [
                p["index"],
                p["chain"],
                _fmt(p[study.value_name]),
                _fmt(p.get("weight")),
                _fmt(p.get("q_flutter")),
                _fmt(p.get("lambda_a")),
                p.get("mechanism") or "",
                p["status"],
                p.get("reason") or "",
                *(_fmt(v) for v in x),
            ]
        )
    return buf.getvalue()


def _fmt(v: Any) -> str:
    return "" if v is None else f"{v:.10g}"


def selected_designs(points: Sequence[dict[str, Any]], count: int = 4) -> list[dict[str, Any]]:
    """Up to ``count`` converged points spread evenly along the curve (ends included)."""
    conv = [p for p in points if p["status"] == "converged" and p.get("x") is not None]
    if len(conv) <= count:
        return conv
    idx = np.unique(np.round(np.linspace(0, len(conv) - 1, count)).astype(int))
    return [conv[i] for i in idx]


def baseline_of(points: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The baseline design's weight and flutter (the same in every point that ran)."""
    return next((p["baseline"] for p in points if p.get("baseline")), None)


# ---------------------------------------------------------------- plots


def plot_tradeoff(study: Study, job: Job, points: Sequence[dict[str, Any]], path: Path) -> Path:
    """Pareto plot of a study (``mdo.plots.plot_tradeoff``)."""
    return plots.plot_tradeoff(
        job.model,
        study.objective,
        study.chains,
        points,
        selected_designs(points),
        baseline_of(points),
        path,
    )


def plot_designs(job: Job, points: Sequence[dict[str, Any]], path: Path) -> Path | None:
    """Thickness maps of the selected designs (``mdo.plots.plot_designs``)."""
    layers = job.thickness_layers
    return plots.plot_designs(
        job.model, job.space, layers, selected_designs(points), baseline_of(points), path
    )


# ---------------------------------------------------------------- results


def write_tradeoff(
    job: Job, result: TradeoffResult, out_dir: Path, plots: bool = True
) -> dict[str, Any]:
    """Write tradeoff.json, tradeoff.csv and, with ``plots``, tradeoff.png and
    tradeoff_designs.png (atomically). Plots of an earlier run that this one does not
    draw are removed, so the folder never shows a plot of other points."""
    study, points = result.study, result.points
    ac = job.model.aircraft
    drawn = _plots(study, job, points, out_dir) if plots else []
    for name in ("tradeoff.png", "tradeoff_designs.png"):
        if out_dir / name not in drawn:
            (out_dir / name).unlink(missing_ok=True)
    csv_path = out_dir / "tradeoff.csv"
    write_atomic(csv_path, lambda f: f.write(tradeoff_csv(study, job, points).encode("utf-8")))
    s = {
        "name": ac.name,
        "problem": study.path,
        "problem_sha256": study.sha256,
        "overrides": dict(study.overrides),
        "objective": study.objective,
        "values": list(study.values),
        "chains": study.chain_indices(),
        "executor": result.executor,
        "units": ac.units.describe(),
        "variables": [
            {"name": n, "unit": un} for n, un in zip(job.space.names, job.space.units, strict=True)
        ],
        "baseline": baseline_of(points),
        "converged": sum(p["status"] == "converged" for p in points),
        "failed": sum(p["status"] != "converged" for p in points),
        "monotonicity_violations": monotonicity_violations(points),
        "computed": result.computed,
        "reused": result.reused,
        "seconds": result.seconds,
        "points": points,
        "table": str(csv_path),
        "plots": [str(p) for p in drawn],
    }
    write_json_atomic(out_dir / "tradeoff.json", s)
    return s


def _plots(study: Study, job: Job, points: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    """Draw the Pareto plot and, when there are designs to show, their thickness maps."""
    drawn = [plot_tradeoff(study, job, points, out_dir / "tradeoff.png")]
    designs = plot_designs(job, points, out_dir / "tradeoff_designs.png")
    return drawn if designs is None else [*drawn, designs]


def tradeoff_report(s: dict[str, Any]) -> str:
    """Short text report of a written trade-off (``write_tradeoff``'s summary)."""
    u = s["units"]
    maxf = s["objective"] == "max-flutter"
    head = f"budget [{u['force']}]" if maxf else f"q required [{u['pressure']}]"
    lines = [
        f"{s['name']}: {s['objective']} trade-off, {len(s['points'])} points in "
        f"{len(s['chains'])} chain(s), {s['executor']}: {s['computed']} computed, "
        f"{s['reused']} reused from {POINTS_DIR}/, {s['seconds']:.1f} s",
        f"  {head:>18} {'weight [' + u['force'] + ']':>14} {'q [' + u['pressure'] + ']':>14} "
        f"{'lambda_a':>9} {'mechanism':>15} status",
    ]
    for p in s["points"]:
        v = p["budget"] if maxf else p["q_required"]
        cells = [
            f"{x:.6g}" if x is not None else "-"
            for x in (p["weight"], p["q_flutter"], p["lambda_a"])
        ]
        if p["status"] == "converged" and p["q_flutter"] is None and p.get("beta"):
            cells[1] = f">={p['beta']:.6g}"  # flutter-free up to the bound (q_cap)
        lines.append(
            f"  {v:>18.6g} {cells[0]:>14} {cells[1]:>14} {cells[2]:>9} "
            f"{p['mechanism'] or '-':>15} {p['status']}"
            + (f" ({p['reason']})" if p["reason"] else "")
        )
    b = s["baseline"]
    if b and b["q_flutter"] is not None:
        lines.append(
            f"  baseline design: weight {b['weight']:.6g} {u['force']}, flutter q "
            f"{b['q_flutter']:.6g} {u['pressure']} ({b['mechanism']})"
        )
    if any(p["status"] == "converged" and p["q_flutter"] is None for p in s["points"]):
        lines.append(
            "  >=: flutter-free up to the bound beta = design.q_cap (no flutter found up to"
            " 1.5 beta); the weight of such a point is not minimised"
        )
    if s["monotonicity_violations"]:
        lines.append(
            "  warning: points "
            + ", ".join(map(str, s["monotonicity_violations"]))
            + " are dominated by a point with a smaller value (local optima)"
        )
    return "\n".join(lines) + "\n"
