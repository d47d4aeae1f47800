"""mdo: aeroelastic tailoring of low-aspect-ratio composite plate wings.

The public API (``mdo.api``; docs/examples/ has runnable scripts)::

    mdo.load(path, overrides)               -> Problem
    mdo.analyse_modes(problem_or_path)      -> ModesAnalysis  (.elastic_frequencies_hz, .estimate)
    mdo.analyse_flutter(problem_or_path)    -> FlutterAnalysis (.q_flutter, .mechanism, .estimate)
    mdo.run_optimization(path, overrides)   -> Optimum  (.status, .q_flutter, .weight, .design)
    mdo.run_tradeoff(path, out_dir, budgets=... | q_required=...) -> TradeoffResult

(``mdo.modes``, ``mdo.flutter``, ``mdo.optimize`` and ``mdo.tradeoff`` are the modules.)

Every result has ``to_dict()``, the record the command line writes as JSON.

The package is layered; imports run one way, from the command line down to the
physics::

    cli -> api -> studies / plots / tradeoff -> run -> optimize -> flutter / modes
        -> model -> assembly -> basis, quadrature, laminate -> materials, planform, units

The names above are looked up in ``mdo.api`` on first use (PEP 562), so
``import mdo`` loads nothing else and no module imports this package's names.
"""

from typing import Any

__version__ = "0.1.0"

__all__ = ["analyse_flutter", "analyse_modes", "load", "run_optimization", "run_tradeoff"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from mdo import api

        return getattr(api, name)
    raise AttributeError(f"module 'mdo' has no attribute {name!r}")
