"""Declarations a component class makes: parameters, variables, signals, options and discrete state.

Each declaration is a class attribute with a unit and a one-line doc. On an instance, the attribute gives the
sympy symbol used in equations (named locally, e.g. `J` or `flange_a.phi`; flattening prefixes the instance path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy

_MISSING = object()


#: What a declaration means physically, for the analyses that need to know (the modal energy shares and the
#: physical coordinates of `linearize`): a rigid body declares its inertia, angle and speed; a compliant
#: element its stiffness, damping and deflection. The core never guesses these from names.
ROLES = ("inertia", "angle", "speed", "stiffness", "damping", "deflection")


def _check_role(role):
    if role is not None and role not in ROLES:
        raise ValueError(f"role {role!r} is not one of {', '.join(ROLES)}")
    return role


class Declaration:
    """Base of all declarations: a name (set by the class body), a unit and a doc string."""

    kind = "declaration"

    def __init__(self, unit: str = "1", doc: str = ""):
        self.unit = unit
        self.doc = doc
        self.name: str | None = None

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, instance, owner):
        if instance is None:
            return self
        return instance._symbol(self.name)

    def describe(self) -> str:
        return f"{self.name} [{self.unit}]: {self.doc}"


class Parameter(Declaration):
    """A constant of the model. Stays symbolic through compilation; set at run time without recompiling.

    Physical parameters have no default (the user must give them); numerical knobs may have one.
    `min`/`max` are inclusive bounds checked when the model is compiled and when a value is overridden;
    `min_exclusive`/`max_exclusive` make them strict. `role` (one of `ROLES`: "inertia", "stiffness",
    "damping") says what the parameter means physically, for analyses.
    """

    kind = "parameter"

    def __init__(self, unit: str = "1", doc: str = "", default=_MISSING, min: float | None = None,
                 max: float | None = None, min_exclusive: bool = False, max_exclusive: bool = False,
                 role: str | None = None):
        super().__init__(unit, doc)
        self.role = _check_role(role)
        self.default = default
        self.min, self.max = min, max
        self.min_exclusive, self.max_exclusive = min_exclusive, max_exclusive

    @property
    def has_default(self) -> bool:
        return self.default is not _MISSING

    def violation(self, value: float) -> str | None:
        """Why `value` is not allowed, or None."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            return f"is {value!r}, not a number"
        if math.isnan(v):
            return "is NaN"
        unit = "" if self.unit in ("1", "") else f" {self.unit}"
        if self.min is not None and (v < self.min or (self.min_exclusive and v == self.min)):
            op = ">" if self.min_exclusive else ">="
            return f"= {v:g}{unit} violates {self.name} {op} {self.min:g}{unit}"
        if self.max is not None and (v > self.max or (self.max_exclusive and v == self.max)):
            op = "<" if self.max_exclusive else "<="
            return f"= {v:g}{unit} violates {self.name} {op} {self.max:g}{unit}"
        return None


class Variable(Declaration):
    """A time-varying unknown. `start` is its default initial value (a guess unless it ends up a state),
    `prefer_state` asks state selection to keep it as a state, `nominal` is its typical magnitude, `role`
    (one of `ROLES`: "angle", "speed", "deflection") what it means physically, for analyses."""

    kind = "variable"

    def __init__(self, unit: str = "1", doc: str = "", start: float | None = None, prefer_state: bool = False,
                 nominal: float | None = None, role: str | None = None):
        super().__init__(unit, doc)
        self.role = _check_role(role)
        self.start = start
        self.prefer_state = prefer_state
        self.nominal = nominal


class Input(Declaration):
    """A causal input signal: driven by a connected Output, bound to an expression at construction
    (`Torque("src", tau=10 * ac.sin(ac.t))`), or declared external at compile time."""

    kind = "input"


class Output(Declaration):
    """A causal output signal, defined by the component's equations."""

    kind = "output"


class Discrete(Declaration):
    """A variable that changes only at events (set by transitions); constant between events."""

    kind = "discrete"

    def __init__(self, unit: str = "1", doc: str = "", start: float = 0.0):
        super().__init__(unit, doc)
        self.start = start


class Option(Declaration):
    """A structural constructor argument (changes equations or ports); changing it means recompiling."""

    kind = "option"

    def __init__(self, default=_MISSING, doc: str = ""):
        super().__init__("-", doc)
        self.default = default

    def __get__(self, instance, owner):
        if instance is None:
            return self
        return instance._options[self.name]


@dataclass(frozen=True)
class Potential:
    """Field of a connector: an across variable (equal at a connection node)."""

    unit: str
    doc: str


@dataclass(frozen=True)
class Flow:
    """Field of a connector: a through variable (sums to zero at a connection node; positive into the
    component)."""

    unit: str
    doc: str


def symbol(name: str) -> sympy.Symbol:
    """The sympy symbol for a (local or dotted) variable name; all acausal symbols are real."""
    return sympy.Symbol(name, real=True)


__all__ = ["Parameter", "Variable", "Input", "Output", "Discrete", "Option", "Potential", "Flow"]
