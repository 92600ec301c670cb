"""Symbolic helpers of the compiler, in one place: clean-up after differentiation (`tidy`), the rewrite of
non-smooth functions as Piecewise (`nonsmooth_rewrite`) and differentiation that goes through them
(`safe_diff`). Used by incidence, reduce, codegen and linearisation.
"""

from __future__ import annotations

import symengine as se

from ..errors import ParameterError


def atoms(expr, *types, ordered: bool = True) -> set:
    """The subexpressions of `expr` (itself included) that are instances of `types`: the set symengine's
    `expr.atoms(*types)` returns, in the same iteration order (with `ordered=False`, for a caller that only
    tests or maps what it finds, in any order), without visiting a shared subexpression more than once.

    symengine's own `atoms` recurses into every argument of every node, so it visits a subexpression as
    often as it is used. An expression that reuses large pieces (a shift controller's torque map, substituted
    into every command that reads it) can be a few hundred distinct nodes that print as 300 kB of text
    (benchmarks/README.md, "Cold compile: session 9"). One walk over the distinct nodes finds the matches; the order of the set matters to callers
    that number what they find (relations, time events), so with two or more matches the set is built as
    symengine builds it: symengine's own call where no node is shared (then it visits each node once too),
    else the same construction memoised per node (`_ordered_atoms`)."""
    if not isinstance(expr, se.Basic):
        return expr.atoms(*types)          # not a symengine expression: its own atoms, as before
    args = expr.args
    if not args:                           # a number or a symbol
        return {expr} if isinstance(expr, types) else set()
    seen, found, stack = {expr}, ({expr} if isinstance(expr, types) else set()), list(args)
    shared = False
    while stack:
        x = stack.pop()
        if x in seen:
            shared = True
            continue
        seen.add(x)
        if isinstance(x, types):
            found.add(x)
        stack.extend(x.args)
    if len(found) < 2 or not ordered:
        return found
    return _ordered_atoms(expr, types) if shared else expr.atoms(*types)


def _ordered_atoms(expr, types) -> set:
    """symengine's `atoms` construction (a node's set: the node if it is of `types`, then each argument's set
    added in order), computed once per distinct node."""
    memo = {}
    stack = [(expr, False)]
    while stack:
        x, ready = stack.pop()
        if x in memo:
            continue
        if ready:
            found = set()
            if isinstance(x, types):
                found.add(x)
            for a in x.args:
                found.update(memo[a])
            memo[x] = found
        else:
            stack.append((x, True))
            stack.extend((a, False) for a in x.args if a not in memo)
    return memo[expr]


#: what makes an expression hold conditions (`codegen.has_conditions`): relations, the conditions of a
#: Piecewise, and floor()
CONDITION_TYPES = (se.StrictLessThan, se.LessThan, se.Equality, se.Unequality, se.floor)


def holds_conditions(exprs) -> bool:
    """Whether any of `exprs` holds a relation or floor() (an object that is neither a number nor a symbolic
    expression counts as holding one: it cannot be searched)."""
    for e in exprs:
        if isinstance(e, (int, float)):
            continue
        if not isinstance(e, se.Basic):
            return True
        try:
            if atoms(e, *CONDITION_TYPES, ordered=False):
                return True
        except TypeError:
            return True
    return False


def tidy(e):
    """Collapse Piecewise expressions whose branches are all equal (symengine's diff leaves them), to a
    fixed point (nested ones too)."""
    if isinstance(e, se.Number):          # nothing to collapse (the common derivatives 1, -1, ...): no scan
        return e
    for _ in range(10):
        new = _tidy_once(e)
        if new is e or new == e:          # `_tidy_once` returns e itself when it has nothing to collapse
            return new
        e = new
    return e


def _tidy_once(e):
    try:
        pws = atoms(e, se.Piecewise, ordered=False)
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
        for a in atoms(expr, se.Abs, ordered=False):
            u = a.args[0]
            rew[a] = se.Piecewise((u, se.Ge(u, 0)), (-u, True))
        for a in atoms(expr, se.Max, se.Min, ordered=False):
            if len(a.args) == 2:
                u, v = a.args
                rel = se.Ge(u, v) if isinstance(a, se.Max) else se.Le(u, v)
                rew[a] = se.Piecewise((u, rel), (v, True))
        if sign:
            for a in atoms(expr, se.Function, ordered=False):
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
    if isinstance(d, se.Number):          # no Derivative or Piecewise in a number: no scan
        return d
    special = atoms(d, se.Derivative, se.Piecewise, ordered=False)
    if not special:
        return d                          # the common case: nothing to zero, rewrite or tidy (one scan)
    derivatives = [a for a in special if isinstance(a, se.Derivative)]
    if derivatives:
        # symengine leaves d/dz of Max/Min unevaluated even where z does not occur: those are 0
        zero = {dv: se.Integer(0) for dv in derivatives if sym not in dv.args[0].free_symbols}
        if zero:
            d = d.xreplace(zero)
            derivatives = atoms(d, se.Derivative, ordered=False)
    if derivatives:
        d = nonsmooth_rewrite(expr, sign=through_sign).diff(sym)
        if atoms(d, se.Derivative, ordered=False):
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
