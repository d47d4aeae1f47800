"""The plate model: planform, materials and laminate, zoned laminates, trial functions,
discretisation levels, quadrature, assembly, the parametrised model and free vibration.

This file re-exports nothing: import the modules.
"""
