"""Reduction: apply the structural plan symbolically and obtain x' = f(t, x, u, p, d) plus observed variables.

Equations are differentiated as index reduction asked; every block of the BLT is solved: an equation linear
in its unknown becomes an explicit assignment; an algebraic loop is torn, its inner equations become
assignments in terms of the tear variables, and the tear residuals are solved symbolically when they are
linear in a few tear variables, or numerically at run time otherwise. No large system is ever inverted
symbolically.
"""

from __future__ import annotations

import symengine as se

from ..errors import ModelError, StructurallySingularError
from .ir import Assign, FlatSystem, LinearBlock, NumericBlock, ReducedSystem, StructuralAnalysis
from .symbolic import atoms, tidy

T = se.Symbol("t")
_ZERO = se.Integer(0)
MAX_SYMBOLIC_TEARS = 4










def time_derivative(expr, der_name, inputs_bound: dict, external: set, origin: str):
    """d/dt of expr: unknown s -> der_name(s); bound inputs are replaced by their time functions."""
    syms = expr.free_symbols
    sub = {s: inputs_bound[s.name] for s in syms if s.name in inputs_bound}
    if sub:
        expr = expr.xreplace(sub)
        syms = expr.free_symbols
    out = expr.diff(T) if T in syms else se.Integer(0)
    for s in syms:
        if s == T:
            continue
        if s.name in external:
            raise ModelError(f"Input {s.name} would have to be differentiated to reduce the index of {origin}",
                             hint="bind it to an expression of time (it is differentiated symbolically) or "
                                  "filter it, e.g. through a first-order block")
        d = der_name(s.name)
        if d is None:
            continue                        # parameter or discrete: constant between events
        out = out + expr.diff(s) * se.Symbol(d)
    return out


def _relation_atoms(r, syms):
    """The relations (conditions of a Piecewise) in `r` that contain one of the symbols `syms`."""
    try:
        return [a for a in atoms(r, se.StrictLessThan, se.LessThan, ordered=False) if a.free_symbols & syms]
    except TypeError:
        return []


def _at_zero(r, syms):
    """`r` with the symbols `syms` set to 0 everywhere except inside relations (the conditions of a Piecewise).

    A relation on a continuous variable is a discrete value between events (`relations.Relations`): it does
    not change with the unknowns of the block it is in, so a linear loop's constant term keeps its conditions
    as they are. Setting the unknowns to 0 inside them too evaluated the condition at a point the solution is
    not at (a unit-efficiency LossyGear's driving-side test at tau = 0, which took the wrong loss)."""
    rels = _relation_atoms(r, syms)
    zero = {v: se.Integer(0) for v in syms}
    if not rels:
        return r.xreplace(zero)
    frozen = {a: se.Symbol(f"__frozen_relation{i}") for i, a in enumerate(rels)}
    back = {s: a for a, s in frozen.items()}
    return r.xreplace(frozen).xreplace(zero).xreplace(back)


def _solve_linear(r, v, origin, conditions=True):
    """The explicit solution of r = 0 for v, or None when r is not linear in v or v is in one of r's
    conditions (its value would refer to itself: it is solved at run time, with the relation as a discrete
    value). `conditions` False: the system has no relations (`FlatSystem.conditions`), none to search."""
    a = tidy(r.diff(v))
    if (not isinstance(a, se.Number) and v in a.free_symbols) or (conditions and _relation_atoms(r, {v})):
        return None
    r0 = r.xreplace({v: _ZERO})
    if a == _ZERO:                        # (comparing with the int 0 converts it on every call)
        raise StructurallySingularError(f"Equation {origin} does not determine {v} (its coefficient is 0)")
    return -r0 / a


def _index_reduced_residuals(flat: FlatSystem, sa: StructuralAnalysis) -> list:
    """The residual of every equation of the structural analysis, differentiated as often as index reduction
    asked."""
    names, der_of = sa.var_names, sa.der_of
    der_name_of = {names[v]: names[der_of[v]] for v in range(len(names)) if der_of[v] >= 0}
    unknown_names = set(names)
    bound = {k: i.binding for k, i in flat.inputs.items() if i.binding is not None}
    external = {k for k, i in flat.inputs.items() if i.binding is None}

    def der_name(n):
        if n in der_name_of:
            return der_name_of[n]
        if n in unknown_names:
            raise AssertionError(f"no derivative variable for {n}")
        return None

    residuals = []
    for src, k in sa.equations:
        r = flat.equations[src].residual
        for _ in range(k):
            r = time_derivative(r, der_name, bound, external, flat.equations[src].origin)
        residuals.append(r)
    return residuals


def _torn_loop(b, names, residuals, origin_of) -> list:
    """The items of a torn algebraic loop: inner assignments in terms of the tear variables, and the tear
    residuals solved symbolically (small linear loops), as a LinearBlock (mode-dependent linear loops) or
    as a NumericBlock (Newton at run time)."""
    inner, sub = [], {}
    for e, v in b.inner:
        sym = se.Symbol(names[v])
        sol = _solve_linear(residuals[e], sym, origin_of(e))
        if sol is None:
            if not _relation_atoms(residuals[e], {sym}):
                raise AssertionError("tearing chose a non-solvable equation")
            # an inner unknown in a condition of its own equation: the whole loop is solved at run time
            return [NumericBlock(tuple(names[u] for u in b.vars), tuple(residuals[k] for k in b.eqs), (),
                                 tuple(origin_of(k) for k in b.eqs))]
        inner.append(Assign(names[v], sol, origin_of(e)))
        m = {s: sub[s] for s in sol.free_symbols if s in sub}
        sub[sym] = sol.xreplace(m) if m else sol
    tears = [se.Symbol(names[v]) for v in b.tear_vars]
    res = []
    for e in b.residual_eqs:
        r = residuals[e]
        m = {s: sub[s] for s in r.free_symbols if s in sub}
        res.append(r.xreplace(m) if m else r)
    origins = tuple(origin_of(e) for e in b.residual_eqs)
    solved = None
    lin = _linear_system(res, tears) if len(tears) == len(res) else None
    mode_dependent = lin is not None and any(atoms(e, se.Piecewise, ordered=False) for e in lin[0])
    # a tear in a condition: a symbolic solution would refer to itself; the run-time linear solve reads the
    # relation's value instead
    in_conditions = any(_relation_atoms(r, set(tears)) for r in res)
    if lin is not None and not in_conditions and (
            len(tears) == 1 or (len(tears) <= MAX_SYMBOLIC_TEARS and not mode_dependent)):
        solved = _solve_linear_system(res, tears)
    if solved is None and lin is not None:
        return [LinearBlock(tuple(t.name for t in tears), tuple(lin[0]), tuple(lin[1]), tuple(inner), origins)]
    if solved is not None:
        return [Assign(tv.name, sol, "tearing of " + "; ".join(origins)) for tv, sol in zip(tears, solved)] + inner
    return [NumericBlock(tuple(t.name for t in tears), tuple(res), tuple(inner), origins)]


def _solve_blocks(sa: StructuralAnalysis, residuals, origin_of, conditions=True) -> list:
    """Every block of the BLT as assignments and run-time solved blocks, in solving order (`conditions`: see
    `_solve_linear`)."""
    names = sa.var_names
    items = []
    for b in sa.blocks:
        if len(b.eqs) > 1:
            items.extend(_torn_loop(b, names, residuals, origin_of))
            continue
        e, v = b.eqs[0], b.vars[0]
        sol = _solve_linear(residuals[e], se.Symbol(names[v]), origin_of(e), conditions) if b.solvable else None
        if sol is not None:
            items.append(Assign(names[v], sol, origin_of(e)))
        else:
            items.append(NumericBlock((names[v],), (residuals[e],), (), (origin_of(e),)))
    return items


def _split_rhs(flat: FlatSystem, items, sderivs):
    """(items the derivatives and guards need, the other items), by a backward closure over the symbols."""
    needed = set(sderivs)
    for h in flat.hybrid:
        needed |= h.needed_symbols()
    rhs_flags = [False] * len(items)
    for idx in range(len(items) - 1, -1, -1):
        it = items[idx]
        produced = {it.var} if isinstance(it, Assign) else set(it.vars) | {a.var for a in it.inner}
        if produced & needed:
            rhs_flags[idx] = True
            exprs = [it.expr] if isinstance(it, Assign) else list(it.residuals) + [a.expr for a in it.inner]
            if isinstance(it, LinearBlock):
                exprs += list(it.A) + list(it.b)
            for ex in exprs:
                needed |= {s.name for s in ex.free_symbols}
    return (tuple(it for it, f in zip(items, rhs_flags) if f),
            tuple(it for it, f in zip(items, rhs_flags) if not f))


def reduce_system(flat: FlatSystem, sa: StructuralAnalysis) -> ReducedSystem:
    """Apply the structural plan `sa` to the flat equations: the explicit ODE and the observed variables."""
    residuals = _index_reduced_residuals(flat, sa)
    eq_text = tuple((flat.equations[src].origin + (f" [d/dt x{k}]" if k else ""), residuals[i])
                    for i, (src, k) in enumerate(sa.equations))

    def origin_of(e):
        src, k = sa.equations[e]
        return flat.equations[src].origin + (f" (differentiated {k}x)" if k else "")

    items = _solve_blocks(sa, residuals, origin_of, flat.conditions)
    states = [sa.var_names[v] for v in sa.states]
    sderivs = [sa.var_names[sa.der_of[v]] for v in sa.states]
    rhs_items, observed_items = _split_rhs(flat, items, sderivs)

    # parameters: free ones form the run-time vector, the rest are expressions of them
    free_params = [k for k, p in flat.parameters.items() if not (isinstance(p.value, se.Basic) and not p.value.is_Number)]
    free_set = set(free_params)
    dependent = {k: p.value for k, p in flat.parameters.items() if k not in free_set}
    start, nominal = [], []
    for s in states:
        info = flat.variables.get(s)
        start.append(float(info.start) if info is not None and info.start is not None else 0.0)
        nominal.append(float(info.nominal) if info is not None and info.nominal is not None else 1.0)
    bound = {k: i.binding for k, i in flat.inputs.items() if i.binding is not None}
    discrete = tuple(flat.discrete)
    return ReducedSystem(
        flat.name, tuple(states), tuple(sderivs), rhs_items, observed_items, tuple(flat.observed),
        tuple(free_params), tuple(flat.parameters[k].value for k in free_params), dependent,
        tuple(flat.inputs), bound, discrete, tuple(flat.discrete[d].start for d in discrete),
        tuple(start), tuple(nominal), eq_text, tuple(flat.hybrid), tuple(flat.time_events),
        dict(flat.variables), flat.conditions)


def _linear_system(res, tears):
    """(A row-major, b) if res(tears) = A tears - b with A free of the tears, else None."""
    tset = set(tears)
    A, b = [], []
    for r in res:
        for tv in tears:
            a = tidy(r.diff(tv))
            if a.free_symbols & tset:
                return None
            A.append(a)
        b.append(-_at_zero(r, tset))
    return A, b


def _solve_linear_system(res, tears):
    """Solve res(tears) = 0 symbolically if it is linear in the tears, else None."""
    tset = set(tears)
    n = len(tears)
    A = [[None] * n for _ in range(n)]
    b = []
    for i, r in enumerate(res):
        for j, tv in enumerate(tears):
            a = tidy(r.diff(tv))
            if a.free_symbols & tset:
                return None
            A[i][j] = a
        b.append(-_at_zero(r, tset))
    if n == 1:
        if A[0][0] == 0:
            return None
        return [b[0] / A[0][0]]
    M = se.DenseMatrix(A)
    try:
        x = M.LUsolve(se.DenseMatrix(n, 1, b))
    except Exception:
        return None
    return [x[i, 0] for i in range(n)]
