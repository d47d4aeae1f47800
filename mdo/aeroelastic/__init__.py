"""Aeroelasticity: piston-theory aerodynamics, the state-form roots of one design, the
flutter search over q, its analysis on a modal reduction with every crossing on the
unreduced matrices, the standard atmosphere and matched-point flutter over an envelope.

This file re-exports nothing: import the modules.
"""
