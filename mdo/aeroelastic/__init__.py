"""Aeroelasticity: piston-theory aerodynamics, the flutter search, the standard atmosphere and
matched-point flutter over an envelope.

This file re-exports nothing: import the modules.
"""
