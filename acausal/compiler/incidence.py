"""The bridge from symbols to integers: which unknowns each equation contains, and how.

For every (equation, unknown) pair the structural passes need to know whether the equation can be solved
for the unknown explicitly: it is *linear* in it, and its coefficient involves which other unknowns. This is
the only symbolic inspection before the structure is fixed; the passes after it see integers only, plus one
number per pair: the partial derivative at a generic point (every symbol set to a fixed pseudo-random value),
with which state selection tells constraints that are independent in structure only (two springs in
parallel: phi_rel1 = phi_b - phi_a and phi_rel2 = phi_b - phi_a) from really independent ones.
"""

from __future__ import annotations

import hashlib
import math
import symengine as se

from .ir import FlatSystem, Incidence
from .symbolic import atoms, tidy

_ZERO = se.Integer(0)
#: the derivatives 1, -1 and 0 (symengine's singleton classes), most of a model's: their generic value; no
#: symbol, Derivative or Piecewise to look for in them
_UNIT_VALUES = {type(se.Integer(1)): 1.0, type(se.Integer(-1)): -1.0, type(_ZERO): 0.0}
_NO_UNKNOWNS = frozenset()


def build_incidence(flat: FlatSystem) -> Incidence:
    names = list(flat.variables)
    index = {n: i for i, n in enumerate(names)}
    der_of = [-1] * len(names)
    # derivative chains: a derivative symbol is itself an unknown
    for v, d in flat.derivatives.items():
        if d not in index:
            index[d] = len(names)
            names.append(d)
            der_of.append(-1)
    for v, d in flat.derivatives.items():
        der_of[index[v]] = index[d]
    unknown_syms = {se.Symbol(n): i for n, i in index.items()}
    varying = {se.Symbol("t")} | {se.Symbol(n) for n in flat.inputs}
    eqs = []
    generic = []
    point: dict = {}
    for eq in flat.equations:
        r = eq.residual
        row = {}
        grow = {}
        syms = [s for s in r.free_symbols if s in unknown_syms]
        for s in syms:
            d = r.diff(s)
            unit = _UNIT_VALUES.get(type(d))
            if unit is not None:               # what the general case below gives for 1, -1 and 0
                grow[unknown_syms[s]] = unit
                row[unknown_syms[s]] = None if unit == 0.0 else _NO_UNKNOWNS
                continue
            special = atoms(d, se.Derivative, se.Piecewise, ordered=False)
            if special:
                zero = {dv: se.Integer(0) for dv in special
                        if isinstance(dv, se.Derivative) and s not in dv.args[0].free_symbols}
                d = d.xreplace(zero) if zero else d
                d = tidy(d)
            g = _generic_value(d, point)
            if g is not None:
                grow[unknown_syms[s]] = g
            dfree = d.free_symbols
            # without a Derivative or a Piecewise (one scan above), the checks below reduce to d == 0
            if s in dfree or (_has_nonpolynomial(d, s) or _may_vanish(d) if special else d == _ZERO):
                row[unknown_syms[s]] = None
            else:
                c = frozenset(unknown_syms[x] for x in dfree if x in unknown_syms)
                if any(x in varying for x in dfree):
                    c = c | {-1}                 # time-varying coefficient (see index_reduction.TIME_VARYING)
                row[unknown_syms[s]] = c
        eqs.append(row)
        generic.append(grow)
    pref = []
    for n in names:
        info = flat.variables.get(n)
        pref.append(bool(info and info.prefer_state))
    return Incidence(tuple(names), tuple(der_of), tuple(eqs), tuple(e.origin for e in flat.equations),
                     tuple(pref), tuple(generic))


def _generic_value(d, point: dict):
    """d at a generic point: every symbol at a fixed pseudo-random value in [0.6, 1.6) (from its name).

    None when d does not evaluate to a finite real number there."""
    if isinstance(d, se.Number):
        try:
            return float(d)
        except (TypeError, RuntimeError):
            return None
    free = d.free_symbols
    for x in free:
        if x not in point:
            h = int(hashlib.sha256(x.name.encode()).hexdigest()[:12], 16)
            point[x] = se.Float(0.6 + (h % 10 ** 9) / 10 ** 9)
    try:
        v = complex(d.xreplace({x: point[x] for x in free}))
    except (TypeError, RuntimeError, ValueError, ZeroDivisionError):
        return None
    if v.imag != 0.0 or not math.isfinite(v.real):
        return None
    return v.real


def _has_nonpolynomial(d, s) -> bool:
    """A derivative that is an unevaluated Derivative object means 'not simply linear'."""
    return isinstance(d, se.Derivative) or bool(atoms(d, se.Derivative, ordered=False))


def _may_vanish(d) -> bool:
    """A coefficient that is zero in some branch of a Piecewise (e.g. in one mode): never divide by it."""
    if d == 0:
        return True
    try:
        pws = atoms(d, se.Piecewise, ordered=False)
    except TypeError:
        return False
    for pw in pws:
        if any(v == 0 for v in pw.args[0::2]):
            return True
    return False
