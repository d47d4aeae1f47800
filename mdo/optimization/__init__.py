"""Optimization: eigenvalue sensitivities, design variables, convex subproblems, the flutter NLP
and the weight-allocation LP.

This file re-exports nothing: import the modules.
"""
