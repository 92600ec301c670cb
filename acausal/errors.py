"""The error hierarchy of acausal.

Every modelling mistake is reported as one of these, with what went wrong, where (dotted paths and the
origin of the equations involved), how many, the likely culprit and a hint. Problems are collected and
raised once.

    ModelError(ValueError)
        ConnectError              connecting incompatible connectors, foreign or duplicate components
        ParameterError            a parameter outside its bounds, NaN, or missing
        UnbalancedModelError      more unknowns than equations, or more equations than unknowns
        StructurallySingularError balanced counts, but some equations cannot determine their unknowns
    SimulationError(RuntimeError)
        ChatteringError           too many events in a tiny time window
"""

from __future__ import annotations


class ModelError(ValueError):
    """A mistake in the model: the message says what, where, and how to fix it."""

    def __init__(self, message: str, *, hint: str | None = None, problems: list[str] | None = None):
        self.hint = hint
        self.problems = list(problems or [])
        text = message
        if self.problems:
            text += "\n" + "\n".join(f"  {p}" for p in self.problems)
        if hint:
            text += f"\n  Hint: {hint}"
        super().__init__(text)


class ConnectError(ModelError):
    """Ports that cannot be connected (different connector classes, foreign component, ...)."""


class ParameterError(ModelError):
    """A parameter value that is missing, NaN, or outside its declared bounds."""


class UnbalancedModelError(ModelError):
    """The number of equations differs from the number of unknowns."""


class StructurallySingularError(ModelError):
    """Equations and unknowns balance in number, but not in structure."""


SINGULAR_HINT = ("the equations may be singular for these parameter values (two rigid couplings fixing the "
                 "same motion, a gear of ratio 1 in parallel with a compliant element, a zero inertia or "
                 "stiffness) or at this initial state")


class SimulationError(RuntimeError):
    """The numerical solution failed: the message gives the time and the offending states."""

    def __init__(self, message: str, *, hint: str | None = None, t: float | None = None):
        self.hint = hint
        self.t = t
        text = message + (f"\n  Hint: {hint}" if hint else "")
        super().__init__(text)


class ChatteringError(SimulationError):
    """Too many events inside a tiny time window (a Zeno or chattering situation)."""


__all__ = ["ModelError", "ConnectError", "ParameterError", "UnbalancedModelError",
           "StructurallySingularError", "SimulationError", "ChatteringError"]
