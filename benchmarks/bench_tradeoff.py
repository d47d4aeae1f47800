"""Time of a 16-point weight-vs-flutter trade-off, serially and on 2 local Dask workers.

OR1 tailoring (16 thickness variables), budgets 800 to 1200 lbf. Runs:

- serial, 1 chain (the default of ``mdo tradeoff``: every point warm-started);
- serial, 2 chains (the chaining a 2-worker cluster uses);
- Dask ``LocalCluster`` with 2 worker processes, 2 chains, timed with and
  without starting the cluster.

Prints wall times, total Ipopt iterations, the serial / Dask ratio for the
same chaining, and whether the Dask points equal the serial ones exactly.
Every run recomputes (``force``) into a temporary folder.

Run: python benchmarks/bench_tradeoff.py
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import mdo.studies.tradeoff as tr

ROOT = Path(__file__).resolve().parents[1]
FILE = ROOT / "problems" / "or1_tailoring.toml"
BUDGETS = tr.parse_range("800:1200:16", "--budgets")


def _run(label: str, out: Path, chains: int, client: object | None = None) -> tr.TradeoffResult:
    study = tr.make_study(FILE, "max-flutter", BUDGETS, chains=chains)
    res = tr.run_tradeoff(study, out, client, force=True, progress=False)
    its = sum(p["iterations"] for p in res.points)
    ok = sum(p["status"] == "converged" for p in res.points)
    print(
        f"{label:>34} {res.seconds:>9.2f} {its:>11} {ok:>3}/{len(res.points)}  "
        f"{sum(p['seconds'] for p in res.points):>9.2f}"
    )
    return res


def main() -> None:
    """Print the timing table."""
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} (other work on the "
        f"machine slows the parallel run); {len(BUDGETS)} budgets "
        f"{BUDGETS[0]:g}..{BUDGETS[-1]:g} lbf"
    )
    print(f"{'run':>34} {'wall [s]':>9} {'iterations':>11} {'ok':>7} {'sum [s]':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        _run("serial, 1 chain", base / "s1", 1)
        serial = _run("serial, 2 chains", base / "s2", 2)
        t0 = time.perf_counter()
        with tr.dask_client(workers=2) as client:
            startup = time.perf_counter() - t0
            dask = _run("dask, 2 workers, 2 chains", base / "d2", 2, client)
        total = time.perf_counter() - t0
    print(f"{'cluster start-up + shut-down':>34} {total - dask.seconds:>9.2f}  ({startup:.2f} up)")
    same = [tr.without_timing(p) for p in dask.points] == [
        tr.without_timing(p) for p in serial.points
    ]
    print(
        f"ratio serial / dask (2 chains): {serial.seconds / dask.seconds:.2f} on the study, "
        f"{serial.seconds / total:.2f} including the cluster; Dask points equal the "
        f"serial ones exactly: {same}"
    )


if __name__ == "__main__":
    main()
