"""Symbolic helpers of the compiler, in one place: clean-up after differentiation (`tidy`), the rewrite of
non-smooth functions as Piecewise (`nonsmooth_rewrite`) and differentiation that goes through them
(`safe_diff`). Used by incidence, reduce, codegen and linearisation.
"""

from __future__ import annotations

import symengine as se

from ..errors import ParameterError


def tidy(e):
    """Collapse Piecewise expressions whose branches are all equal (symengine's diff leaves them), to a
    fixed point (nested ones too)."""
    for _ in range(10):
        new = _tidy_once(e)
        if new is e or new == e:          # `_tidy_once` returns e itself when it has nothing to collapse
            return new
        e = new
    return e


def _tidy_once(e):
    try:
        pws = e.atoms(se.Piecewise)
    except TypeError:
        return e
    m = {}
    for pw in pws:
        vals = pw.args[0::2]
        if all(v == vals[0] for v in vals[1:]):
            m[pw] = vals[0]
    return e.xreplace(m) if m else e


def nonsmooth_rewrite(expr, *, sign: bool = False, max_depth: int = 8):
    """Abs, Max, Min (and, with `sign=True`, sign) rewritten as Piecewise, nested ones too, so that symbolic
    differentiation applies (almost everywhere: |u|' = sign(u) u' away from u = 0)."""
    for _ in range(max_depth):
        rew = {}
        for a in expr.atoms(se.Abs):
            u = a.args[0]
            rew[a] = se.Piecewise((u, se.Ge(u, 0)), (-u, True))
        for a in expr.atoms(se.Max, se.Min):
            if len(a.args) == 2:
                u, v = a.args
                rel = se.Ge(u, v) if isinstance(a, se.Max) else se.Le(u, v)
                rew[a] = se.Piecewise((u, rel), (v, True))
        if sign:
            for a in expr.atoms(se.Function):
                if type(a).__name__ == "sign":
                    u = a.args[0]
                    rew[a] = se.Piecewise((se.Integer(1), se.Gt(u, 0)), (se.Integer(-1), se.Lt(u, 0)),
                                          (se.Integer(0), True))
        if not rew:
            break
        expr = expr.xreplace(rew)
    return expr


def safe_diff(expr, sym, *, through_sign: bool = False):
    """d expr / d sym, or None when it has no closed form (symengine leaves an unevaluated Derivative).

    Non-smooth functions are rewritten by `nonsmooth_rewrite` first when needed; `through_sign` also
    differentiates sign() (to 0 almost everywhere)."""
    d = expr.diff(sym)
    if not d.atoms(se.Derivative, se.Piecewise):
        return d                          # the common case: nothing to zero, rewrite or tidy (one scan)
    if d.atoms(se.Derivative):
        # symengine leaves d/dz of Max/Min unevaluated even where z does not occur: those are 0
        zero = {dv: se.Integer(0) for dv in d.atoms(se.Derivative) if sym not in dv.args[0].free_symbols}
        if zero:
            d = d.xreplace(zero)
    if d.atoms(se.Derivative):
        d = nonsmooth_rewrite(expr, sign=through_sign).diff(sym)
        if d.atoms(se.Derivative):
            return None
    return tidy(d)


def resolve_dependent(dependent: dict) -> dict:
    """Dependent parameters (name -> expression over parameters) as expressions of the free parameters only,
    by substitution to a fixed point (a chain of n dependencies needs at most n passes)."""
    dep = dict(dependent)
    for _ in range(len(dep) + 1):
        changed = False
        for k, e in dep.items():
            m = {s: dep[s.name] for s in e.free_symbols if s.name in dep}
            if m:
                dep[k] = e.xreplace(m)
                changed = True
        if not changed:
            return dep
    cyclic = sorted(k for k, e in dep.items() if any(s.name in dep for s in e.free_symbols))
    raise ParameterError(f"Parameters defined in terms of each other: {', '.join(cyclic)}",
                         hint="give one of them a number")
