"""Time whole ``mdo`` processes, interpreter start included (issue: library).

Prints the median wall time of

* ``python -c pass`` (the interpreter alone),
* the imports no analysis can do without (NumPy, SciPy's linear algebra, CasADi,
  pydantic): the floor a command cannot go below,
* NumPy alone, and NumPy with the submodules that importing ``scipy.linalg`` loads
  through SciPy's vendored array_api_compat (it clones the ``numpy`` namespace, and
  ``from numpy import *`` imports every lazily loaded submodule of ``numpy.__all__``:
  f2py, testing, random, ma, ...): the share of the floor that no import order in mdo
  can avoid,
* ``import mdo.cli``,
* ``mdo modes FILE --json --no-plots`` and ``mdo flutter FILE --json --no-plots``
  on OR1 as whole processes, and the analysis alone in one process,

against the target: a ``modes`` or ``flutter`` command in at most 0.4 s.

Run: python benchmarks/bench_startup.py [repeats]
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "or1.toml"
TARGET_S = 0.4
FLOOR = "import numpy, scipy.linalg, casadi, pydantic"
#: Prints the NumPy submodules that ``import scipy.linalg`` loads beyond ``import numpy``.
SCIPY_LOADS = (
    "import sys, numpy; b = set(sys.modules); import scipy.linalg;"
    " print(' '.join(sorted(m for m in set(sys.modules) - b"
    " if m.startswith('numpy.') and m.count('.') == 1)))"
)
ANALYSIS = (
    "import time, contextlib, io; import mdo.cli as c; t = time.perf_counter();"
    " f = io.StringIO();"
    " contextlib.redirect_stdout(f).__enter__();"
    " c.main(['{command}', r'{path}', '--json', '--no-plots']);"
    " print(time.perf_counter() - t, file=__import__('sys').stderr)"
)


def _median_s(argv: list[str], repeats: int) -> float:
    """Median wall time [s] of running ``argv`` to completion."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _analysis_s(command: str, repeats: int) -> float:
    """Median in-process time [s] of the command's work after its imports."""
    code = ANALYSIS.format(command=command, path=PROBLEM)
    runs = [
        float(
            subprocess.run(
                [sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT
            ).stderr.split()[-1]
        )
        for _ in range(repeats)
    ]
    return statistics.median(runs)


def main() -> None:
    """Print the table."""
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 7
    py = sys.executable
    loaded = subprocess.run(
        [py, "-c", SCIPY_LOADS], check=True, capture_output=True, text=True, cwd=ROOT
    ).stdout.split()
    with_loaded = "import numpy, " + ", ".join(loaded)
    rows = [
        ("python -c pass", _median_s([py, "-c", "pass"], repeats), None),
        (f"python -c '{FLOOR}'", _median_s([py, "-c", FLOOR], repeats), None),
        ("python -c 'import numpy'", _median_s([py, "-c", "import numpy"], repeats), None),
        (
            f"  + the {len(loaded)} numpy submodules scipy.linalg loads",
            _median_s([py, "-c", with_loaded], repeats),
            None,
        ),
        ("import mdo.cli", _median_s([py, "-c", "import mdo.cli"], repeats), None),
    ]
    for command in ("modes", "flutter"):
        argv = [py, "-m", "mdo.cli", command, str(PROBLEM), "--json", "--no-plots"]
        rows.append((f"mdo {command} or1.toml --json --no-plots", _median_s(argv, repeats), True))
        rows.append(
            (
                f"  of which the analysis ({command}, in process)",
                _analysis_s(command, repeats),
                None,
            )
        )
    print(f"median of {repeats} runs; target: a modes/flutter command <= {TARGET_S:g} s")
    print(f"numpy submodules loaded by import scipy.linalg: {' '.join(loaded)}")
    print(f"{'process':<52} {'time [s]':>9}  target")
    for name, t, judged in rows:
        mark = ("met" if t <= TARGET_S else "MISSED") if judged else ""
        print(f"{name:<52} {t:>9.3f}  {mark}")


if __name__ == "__main__":
    main()
