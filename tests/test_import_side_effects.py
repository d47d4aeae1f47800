"""Importing mdo changes no process-wide state a library user owns (issue 13 item 2).

One fresh interpreter imports matplotlib, NumPy, SciPy, CasADi and threadpoolctl,
records the global state, imports every module of the package (found with
``pkgutil``) and records it again; each kind of state is one test. The state that
CasADi and SciPy set when they are imported (warning filters) is theirs, not mdo's,
so it is in the first record. The interpreter runs with ``MPLBACKEND=svg``, a
user's choice that is not mdo's Agg, so that switching the backend shows.
"""

from __future__ import annotations

import json
import os
import pkgutil
import subprocess
import sys
from typing import Any

import pytest

import mdo

MODULES = ["mdo", *sorted(m.name for m in pkgutil.walk_packages(mdo.__path__, "mdo."))]

#: Run as ``python -c PROBE MODULE...``; prints {"before": state, "after": state}.
PROBE = r"""
import importlib
import json
import logging
import os
import sys
import warnings

import casadi  # adds a "default" filter for its DeprecationWarnings
import matplotlib
import numpy as np
import scipy.linalg  # loads SciPy's BLAS (if it bundles one) before the first record
import scipy.sparse  # adds an "ignore" filter for the np.matrix PendingDeprecationWarning
import scipy.special  # adds an "always" filter for SpecialFunctionWarning
import threadpoolctl


def blas_threads():
    return {lib["filepath"]: lib["num_threads"] for lib in threadpoolctl.threadpool_info()}


def state():
    root = logging.getLogger()
    return {
        # first: matplotlib.get_backend() would import pyplot to resolve an automatic backend
        "pyplot imported": "matplotlib.pyplot" in sys.modules,
        "matplotlib backend": matplotlib.get_backend(),
        "matplotlib rcParams": {k: str(v) for k, v in matplotlib.rcParams.items()},
        "numpy print options": {k: str(v) for k, v in np.get_printoptions().items()},
        "numpy floating-point errors": np.geterr(),
        "warnings filters": [repr(f) for f in warnings.filters],
        "root logger handlers": [repr(h) for h in root.handlers],
        "root logger level": root.level,
        "environment": dict(os.environ),
        "BLAS threads": blas_threads(),
    }


before = state()
for name in sys.argv[1:]:
    importlib.import_module(name)
after = state()
# libraries that only mdo's dependencies load have no user setting to change
loaded = before["BLAS threads"]
after["BLAS threads"] = {k: v for k, v in after["BLAS threads"].items() if k in loaded}
print(json.dumps({"before": before, "after": after}))
"""

CHECKS = [
    "pyplot imported",
    "matplotlib backend",
    "matplotlib rcParams",
    "numpy print options",
    "numpy floating-point errors",
    "warnings filters",
    "root logger handlers",
    "root logger level",
    "environment",
    "BLAS threads",
]


@pytest.fixture(scope="module")
def states() -> dict[str, dict[str, Any]]:
    """The recorded state before and after importing every mdo module."""
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *MODULES],
        env={**os.environ, "MPLBACKEND": "svg"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_every_module_is_imported() -> None:
    assert {"mdo.cli", "mdo.plots", "mdo.run", "mdo.studies.tradeoff"} <= set(MODULES)


def test_the_probe_records_every_check(states: dict[str, dict[str, Any]]) -> None:
    assert list(states["before"]) == CHECKS
    assert states["before"]["matplotlib backend"] == "svg"
    assert not states["before"]["pyplot imported"]


@pytest.mark.parametrize("check", CHECKS)
def test_importing_mdo_leaves_unchanged(states: dict[str, dict[str, Any]], check: str) -> None:
    before, after = states["before"][check], states["after"][check]
    if isinstance(before, dict):
        changed = {
            k: (before.get(k), after.get(k))
            for k in sorted(before.keys() | after.keys())
            if before.get(k) != after.get(k)
        }
        assert not changed, f"{check} changed (key: (before, after)): {changed}"
    else:
        assert after == before, f"{check} changed"
