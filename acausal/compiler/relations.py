"""Conditions in the equations: conditions on time become time events evaluated at the segment midpoint
(`segment_time`); relations on continuous variables become discrete values switched at the zero crossings of
their guards (`Relations`).
"""

from __future__ import annotations

import symengine as se

from .symbolic import atoms

T = se.Symbol("t")
TMID = se.Symbol("__t_mid")      # middle of the current integration segment (no time event inside it)


_REL = (se.StrictLessThan, se.LessThan, se.Equality, se.Unequality)


def segment_time(expr, constant: set, specs: list):
    """Evaluate conditions on time (and floor() of time) at the segment midpoint, and record their events.

    A relation or floor() whose symbols are time and segment constants (parameters, discrete values) is
    constant between time events; it is rewritten with TMID. Linear ones give their switching instants
    (appended to `specs` as (start, period) pairs of expressions), so they become time events.
    """
    try:
        found = atoms(expr, *_REL, se.floor)
    except TypeError:
        return expr
    return segment_time_of(expr, found, constant, specs)


def segment_time_of(expr, atoms, constant: set, specs: list):
    """`segment_time` for the relations and floor() calls `atoms` of expr (a caller that knows which of
    expr's atoms can be new saves the search through the whole expression)."""
    if not atoms:
        return expr
    m = {}
    for a in atoms:
        fs = a.free_symbols
        if T not in fs or not (fs - {T, TMID}) <= constant:
            continue
        m[a] = a.xreplace({T: TMID})
        if isinstance(a, se.floor):
            arg = a.args[0]
            c = arg.diff(T)
            if c.free_symbols <= constant and T not in c.free_symbols and TMID not in arg.free_symbols and c != 0:
                b = arg.xreplace({T: se.Integer(0)})
                specs.append((-b / c, se.Abs(1 / c)))
        else:
            d = a.args[0] - a.args[1]
            if TMID in d.free_symbols:
                continue
            c = d.diff(T)
            if c.free_symbols <= constant and T not in c.free_symbols and c != 0:
                b = d.xreplace({T: se.Integer(0)})
                specs.append((-b / c, None))
    return expr.xreplace(m) if m else expr


class Relations:
    """Replaces relations on continuous variables by discrete 0/1 values, with their guards lhs - rhs.

    Between events such a relation keeps its value (Modelica semantics); the simulator switches it when its
    guard crosses zero, so piecewise laws (contact, backlash, end stops) switch exactly.
    """

    def __init__(self, constant):
        self.constant = constant | {T, TMID}
        self.map = {}
        self._by_guard = {}
        self.names, self.strict, self.texts, self._g = [], [], [], []

    def __call__(self, e):
        try:
            found = atoms(e, *_REL)
        except TypeError:
            return e
        m = {}
        for a in found:
            if isinstance(a, (se.Equality, se.Unequality)) or a.free_symbols <= self.constant:
                continue
            if a not in self.map:
                g = a.args[0] - a.args[1]
                k = self._by_guard.get(g)
                if k is not None:                  # the same relation written again (< or <=)
                    self.map[a] = se.Eq(se.Symbol(self.names[k]), se.Integer(1))
                elif self._by_guard.get(-g) is not None:   # its complement: b < a is not(a <= b)
                    self.map[a] = se.Eq(se.Symbol(self.names[self._by_guard[-g]]), se.Integer(0))
                else:
                    name = f"__rel{len(self.names)}"
                    self._by_guard[g] = len(self.names)
                    self.map[a] = se.Eq(se.Symbol(name), se.Integer(1))
                    self.names.append(name)
                    self.strict.append(isinstance(a, se.StrictLessThan))
                    self.texts.append(str(a))
                    self._g.append(g)
            m[a] = self.map[a]
        return e.xreplace(m) if m else e

    def guards(self):
        out, k = [], 0
        while k < len(self._g):          # guards may contain relations themselves
            out.append(self(self._g[k]))
            k += 1
        return out
