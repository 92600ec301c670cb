"""Code generation: from a ReducedSystem to fast numerical functions (a NumericModel).

The right-hand side, its sparse Jacobian and the hybrid guards are compiled with symengine's LLVM backend
(`Lambdify(..., backend="llvm", cse=True)`, no C compiler needed), or with symengine's interpreter as a
fallback (`backends`). Observed variables are evaluated by generated numpy code that follows the BLT
assignments one by one, vectorised over time points (`observed`), so chains of assignments never blow up
into huge expressions. Run-time solved blocks become stages (`stages`), their Jacobian comes from the
implicit function theorem (`jacobian`), conditions become time events or switched relations (`relations`).

`generate` runs these steps in order: `_knowns` (dependent parameters and bound inputs as expressions of the
free parameters and time), `_substitute` (the rhs items in terms of the slots of the work vector), the
relations, `_make_stages`, `_rhs_jacobian`, and the observed-variables source.
"""

from __future__ import annotations

import numpy as np
import symengine as se

from .backends import BACKEND, LazyFunction, _lambdify
from .hoist import hoist
from .ir import Assign, LinearBlock, NumericBlock, NumericModel, ReducedSystem
from .jacobian import _stage_jacobian, _Zeros
from .observed import _observed_source
from .relations import _REL, TMID, Relations, segment_time, segment_time_of
from .stages import LinearStage, NewtonStage
from .symbolic import atoms, resolve_dependent, safe_diff

_ZERO = se.Integer(0)


def _knowns(red: ReducedSystem, keep: set) -> dict:
    """Dependent parameters and bound inputs (unless kept as inputs) as expressions of free parameters and
    time: symbol -> expression."""
    base = {se.Symbol(k): e for k, e in resolve_dependent(red.dependent_parameters).items()}
    for k, e in red.input_bindings.items():
        if k in keep:
            continue
        m = {s: base[s] for s in e.free_symbols if s in base}
        base[se.Symbol(k)] = e.xreplace(m) if m else e
    return base


def has_conditions(red: ReducedSystem) -> bool:
    """Whether any expression of the model holds a relation or floor() (what `segment_time` and `Relations`
    rewrite). Checked once on the model's own (small) expressions: substitution cannot create one, so a model
    without them skips the scan of every substituted, larger expression (a third of codegen's time on a
    chain of 1000 spring-dampers). A system whose flat equations, parameters and bindings hold none
    (`ReducedSystem.conditions` False, see `FlatSystem.conditions`) has none: no scan."""
    if not red.conditions:
        return False
    exprs = list(red.dependent_parameters.values()) + list(red.input_bindings.values())
    exprs += [e for _, e in red.aliases]
    for it in list(red.rhs_items) + list(red.observed_items):
        if isinstance(it, Assign):
            exprs.append(it.expr)
            continue
        exprs += list(getattr(it, "A", ())) + list(getattr(it, "b", ())) + list(getattr(it, "residuals", ()))
        exprs += [a.expr for a in it.inner]
    for h in red.hybrid:
        exprs += h.guard_expressions()
    for e in exprs:
        if not isinstance(e, se.Basic):
            continue
        try:
            if atoms(e, *_REL, se.floor, ordered=False):
                return True
        except TypeError:
            return True                    # cannot tell: assume it has
    return False


def _substitute(red: ReducedSystem, base: dict, constant: set, tspecs: list, conditions: bool = True):
    """The rhs items with every assignment substituted: (block specs, derivatives, guards).

    A spec is ("linear"|"newton", item, expressions over the work-vector slots). `conditions` False (the
    model has no relation or floor(), `has_conditions`) skips `segment_time`."""
    val = dict(base)
    pending = set(base) if conditions else set()     # known values (bound inputs) not yet made final

    def sub(e):
        free = e.free_symbols                       # (a new set on every call: asked for once)
        if pending:
            for s_ in free & pending:
                val[s_] = segment_time(val[s_], constant, tspecs)
                pending.discard(s_)
        m = {s: val[s] for s in free if s in val}
        if not conditions:
            return e.xreplace(m) if m else e
        # The substituted values are final (their own conditions on time already rewritten), so only the
        # conditions written in e itself can become new conditions on time: search e, not e substituted.
        try:
            own = atoms(e, *_REL, se.floor)
        except TypeError:
            return segment_time(e.xreplace(m) if m else e, constant, tspecs)
        e2 = e.xreplace(m) if m else e
        return segment_time_of(e2, {a.xreplace(m) for a in own} if m else own, constant, tspecs)

    specs = []
    for it in red.rhs_items:
        if isinstance(it, Assign):
            val[se.Symbol(it.var)] = sub(it.expr)
            continue
        if isinstance(it, LinearBlock):
            specs.append(("linear", it, [sub(a) for a in it.A] + [sub(b) for b in it.b]))
        else:
            specs.append(("newton", it, [sub(r) for r in it.residuals]))
        for a in it.inner:
            val[se.Symbol(a.var)] = sub(a.expr)
    dx = [val.get(se.Symbol(d), se.Symbol(d)) for d in red.state_derivatives]
    guards = [sub(g) for h in red.hybrid for g in h.guard_expressions()]
    return specs, dx, guards


def _make_stages(specs, slots, W_syms) -> list:
    """One run-time stage per solved block. A Newton stage whose residual has no closed-form derivative
    (sign, floor, ...) takes its Jacobian by finite differences."""
    stages = []
    for kind, it, exprs in specs:
        idx = np.array([slots.index(v) for v in it.vars])
        if kind == "linear":
            stages.append(LinearStage(idx, _lambdify(W_syms, exprs), it.vars, it.origins))
            continue
        zs = [se.Symbol(v) for v in it.vars]
        jac = [safe_diff(r, z) for r in exprs for z in zs]
        jac_fun = None if any(j is None for j in jac) else _lambdify(W_syms, jac)
        stages.append(NewtonStage(idx, _lambdify(W_syms, exprs), jac_fun, it.vars, it.origins))
    return stages


def _dependencies(e, state_index, zdeps) -> set:
    deps = set()
    for sym in e.free_symbols:
        if sym in state_index:
            deps.add(state_index[sym])
        elif sym.name in zdeps:
            deps |= zdeps[sym.name]
    return deps


def _rhs_jacobian(red, specs, stages, dx, z_names, W_syms, dx_free=None):
    """(rows, cols, function) of d x'/d x: through the stages by the implicit function theorem, or compiled
    directly; the function is None when some derivative has no closed form (grouped differences on the
    pattern are used then). `dx_free`: the free symbols of each derivative, if the caller has them."""
    if dx_free is None:
        dx_free = [e.free_symbols for e in dx]
    state_index = {se.Symbol(s_): j for j, s_ in enumerate(red.states)}
    if stages:
        zdeps = {}
        for kind, it, exprs in specs:
            deps = set()
            for e in exprs:
                deps |= _dependencies(e, state_index, zdeps)
            for v in it.vars:
                zdeps[v] = deps
        rows, cols = [], []
        for i, e in enumerate(dx):
            deps = _dependencies(e, state_index, zdeps)
            rows += [i] * len(deps)
            cols += sorted(deps)
        rows, cols = np.array(rows, dtype=int), np.array(cols, dtype=int)
        return rows, cols, _stage_jacobian(specs, dx, red.states, z_names, W_syms, rows, cols)
    rows, cols, vals = [], [], []
    for i, e in enumerate(dx):
        for s in dx_free[i]:
            j = state_index.get(s)
            if j is None:
                continue
            d = safe_diff(e, s)
            if d is None:
                # some derivative has no closed form (sign, floor, ...): keep the structure for differences
                rows, cols = [], []
                for k, ek in enumerate(dx):
                    deps = sorted({state_index[s_] for s_ in dx_free[k] if s_ in state_index})
                    rows += [k] * len(deps)
                    cols += deps
                return np.array(rows, dtype=int), np.array(cols, dtype=int), None
            if d != _ZERO:                   # (comparing with the int 0 converts it on every call)
                rows.append(i)
                cols.append(j)
                vals.append(d)
    # the Jacobian is evaluated once per few steps: not worth LLVM optimisation time; compiled on its first
    # use (the explicit methods never evaluate it)
    fun = LazyFunction(W_syms, vals, opt=0) if vals else _Zeros()
    return np.array(rows, dtype=int), np.array(cols, dtype=int), fun


def generate(red: ReducedSystem, *, keep_inputs=()) -> NumericModel:
    """Compile a ReducedSystem. Bound inputs are substituted unless listed in `keep_inputs`."""
    keep = set(keep_inputs)
    external = tuple(k for k in red.inputs if k not in red.input_bindings or k in keep)
    slots = ["t", TMID.name] + list(red.states) + list(external) + list(red.parameters) + list(red.discrete)
    z_names = [v for it in red.rhs_items if isinstance(it, (NumericBlock, LinearBlock)) for v in it.vars]
    constant = {se.Symbol(n) for n in list(red.parameters) + list(red.discrete)}
    tspecs: list = []
    conditions = has_conditions(red)
    specs, dx, guards = _substitute(red, _knowns(red, keep), constant, tspecs, conditions)

    # relations on continuous variables become discrete values switched at their zero crossings
    rel = Relations(constant)
    if conditions:
        dx = [rel(e) for e in dx]
        guards = [rel(e) for e in guards]
        specs = [(k, it, [rel(e) for e in exprs]) for k, it, exprs in specs]
    rel_guards = rel.guards()
    # parameter-only terms (viscosities, drag coefficients, ...) become slots evaluated once per run
    lists, hoisted = hoist([exprs for _, _, exprs in specs] + [dx, guards, rel_guards],
                           {se.Symbol(n) for n in red.parameters})
    specs = [(k, it, lists[i]) for i, (k, it, _) in enumerate(specs)]
    dx, guards, rel_guards = lists[-3], lists[-2], lists[-1]
    hoisted_names = [s_.name for s_, _ in hoisted]
    slots += list(rel.names) + z_names + hoisted_names
    W_syms = [se.Symbol(n) for n in slots]
    pre = _lambdify(W_syms, [e for _, e in hoisted]) if hoisted else None

    stages = _make_stages(specs, slots, W_syms)
    allowed = set(W_syms)
    dx_free = [e.free_symbols for e in dx]          # for this check and the Jacobian's pattern
    leftover = {s.name for free in dx_free + [e.free_symbols for e in guards + rel_guards] for s in free
                if s not in allowed}
    if leftover:
        raise AssertionError(f"rhs still depends on unknowns: {sorted(leftover)[:10]}")
    final = _lambdify(W_syms, dx + guards + rel_guards)
    jac_rows, jac_cols, jac_fun = _rhs_jacobian(red, specs, stages, dx, z_names, W_syms, dx_free)

    obs_source, obs_names = _observed_source(red, slots, external, keep, constant, tspecs, rel.map, conditions)
    tev = list({(str(a), str(b)): (a, b) for a, b in tspecs}.values())      # first of each, in order
    backend = BACKEND if BACKEND in ("numpy", "lambda") else (
        "llvm" if type(final).__name__ == "LLVMDouble" else "lambda")
    doc = (f"Generated by acausal from model '{red.name}'. Do not edit.\n"
           f"States ({len(red.states)}): {', '.join(red.states)}\n"
           f"External inputs ({len(external)}): {', '.join(external)}\n"
           f"Parameters ({len(red.parameters)}): {', '.join(red.parameters)}")
    return NumericModel(red.name, tuple(red.states), external, tuple(red.parameters),
                        tuple(red.discrete) + tuple(rel.names), tuple(z_names), len(guards), stages, final,
                        jac_rows, jac_cols, jac_fun, obs_source, obs_names, tuple(red.aliases), backend, doc,
                        tuple(tev), tuple(rel.names), tuple(rel.strict), tuple(rel.texts), tuple(hoisted_names), pre)
