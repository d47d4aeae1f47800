"""Studies built on the analyses and the optimizer: parameter sweeps, trade-offs, regression
references and the finite-element cross-check.

This file re-exports nothing: import the modules.
"""
