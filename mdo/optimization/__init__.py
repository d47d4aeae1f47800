"""Optimization: eigenvalue sensitivities, design variables, convex subproblems, the flutter NLP,
the weight-allocation LP and the ply-count sizing (MILP).

This file re-exports nothing: import the modules.
"""
