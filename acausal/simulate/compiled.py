"""The compiled integration path: SUNDIALS CVODES through CasADi, the whole step loop in compiled code.

The reduced system is turned into one CasADi SX expression graph (`_system`), assignment by assignment in
BLT order, so shared subexpressions stay shared and the graph is linear in the size of the model.
Parameters, discrete values and the segment's middle time are symbolic inputs of the graph: a parameter
change or a sweep point never rebuilds it, only the numbers passed to the integrator change. CVODES (BDF for
method="CVODES", Adams-Moulton for method="compiled"; Newton with a sparse direct solver on the Jacobian that
CasADi derives by algorithmic differentiation) integrates it; the integrators are kept per model (in this
process) for each set of options and output grid.

It applies to models without guards (modes), relations on continuous variables, run-time Newton blocks or
external inputs (`applicability` names what stops it); time events (a `Step`, the end of a ramp) are
integration boundaries, as on the Python path. Everything else runs on the Python path
(`acausal.simulate.simulation`), which method="compiled" falls back to.
"""

from __future__ import annotations

import sys
import time as _time

import numpy as np
import symengine as se

from ..compiler.ir import Assign, LinearBlock, NumericBlock
from ..compiler.relations import TMID
from ..compiler.symbolic import resolve_dependent
from ..errors import ModelError, SimulationError
from .memo import ProcessLocal as _ProcessLocal

_DEFAULT_POINTS = 501


def _memo(cm) -> dict:
    memo = cm._memo.get("casadi")
    if memo is None:
        memo = cm._memo["casadi"] = _ProcessLocal()
    return memo


class _Unsupported(Exception):
    """An expression (or a model feature) the CasADi graph cannot represent."""


def casadi_available() -> bool:
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


def applicability(cm) -> str | None:
    """None if the compiled path can integrate `cm`, else the reason it cannot (for messages)."""
    if not casadi_available():
        return "casadi is not installed (pip install casadi)"
    num = cm.numeric
    if num.n_states == 0:
        return "the model has no states"
    if num.n_guards or cm.runtime.hybrid:
        return "the model has modes (guards located by the event loop)"
    if num.n_relations:
        return "the model has relations on continuous variables (switched at their zero crossings)"
    if num.input_names:
        return "the model has external inputs"
    got = _system(cm)
    if isinstance(got, str):
        return got
    return None


# -- symengine -> CasADi ------------------------------------------------------------------------------

def _canonical(args) -> list:
    """The terms of a sum or product in a canonical order: by hash (the same in every process and after a
    pickle round trip), terms with equal hashes by their text."""
    keyed = sorted(((hash(a), a) for a in args), key=lambda p: p[0])
    if any(keyed[i][0] == keyed[i + 1][0] for i in range(len(keyed) - 1)):
        keyed.sort(key=lambda p: (p[0], str(p[1])))
    return [a for _, a in keyed]


def _converter(ca, env):
    """A memoised symengine -> CasADi SX conversion over the symbols bound in `env` (name -> SX).

    Nodes are made with `SX.binary` / `SX.unary` and operation codes: the overloaded Python operators of
    CasADi cost about 70 us each (argument conversion), these about 10 us, which is most of the build time
    of a large model."""
    memo, const = {}, {}
    binary, unary_op = ca.SX.binary, ca.SX.unary
    unary = {"sin": ca.OP_SIN, "cos": ca.OP_COS, "tan": ca.OP_TAN, "asin": ca.OP_ASIN, "acos": ca.OP_ACOS,
             "atan": ca.OP_ATAN, "sinh": ca.OP_SINH, "cosh": ca.OP_COSH, "tanh": ca.OP_TANH,
             "asinh": ca.OP_ASINH, "acosh": ca.OP_ACOSH, "atanh": ca.OP_ATANH, "log": ca.OP_LOG,
             "Abs": ca.OP_FABS, "sign": ca.OP_SIGN, "floor": ca.OP_FLOOR, "ceiling": ca.OP_CEIL}
    # (operation, swap the arguments)
    relational = {"StrictLessThan": (ca.OP_LT, False), "LessThan": (ca.OP_LE, False),
                  "StrictGreaterThan": (ca.OP_LT, True), "GreaterThan": (ca.OP_LE, True),
                  "Equality": (ca.OP_EQ, False), "Unequality": (ca.OP_NE, False)}
    nary = {"Add": ca.OP_ADD, "Mul": ca.OP_MUL, "Max": ca.OP_FMAX, "Min": ca.OP_FMIN, "And": ca.OP_AND,
            "Or": ca.OP_OR}

    def number(v):
        out = const.get(v)
        if out is None:
            out = const[v] = ca.SX(v)
        return out

    def conv(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        kind = type(e).__name__
        if kind == "Symbol":
            if e.name not in env:
                raise _Unsupported(f"symbol {e.name} has no value")
            out = env[e.name]
        elif e.is_Number:
            out = number(float(e))
        elif kind in nary:
            op = nary[kind]
            # in the order of the terms' hashes: symengine's own order of a sum's terms reverses on every
            # pickle round trip (a model from the cache), their hashes do not, so the graph and its round-off
            # are the same for a model just compiled and the same model from the cache
            terms = [conv(a) for a in _canonical(e.args)]
            out = terms[0]
            for a in terms[1:]:
                out = binary(op, out, a)
        elif kind == "Pow":
            b, x = e.args
            if b == se.E:
                out = unary_op(ca.OP_EXP, conv(x))
            elif x == se.Rational(1, 2):
                out = unary_op(ca.OP_SQRT, conv(b))
            elif x.is_Number and float(x) == int(float(x)):
                out = binary(ca.OP_CONSTPOW, conv(b), number(float(x)))
            else:
                out = binary(ca.OP_POW, conv(b), conv(x))
        elif kind in unary:
            out = unary_op(unary[kind], conv(e.args[0]))
        elif kind == "atan2":
            out = binary(ca.OP_ATAN2, conv(e.args[0]), conv(e.args[1]))
        elif kind in relational:
            op, swap = relational[kind]
            a, b = conv(e.args[0]), conv(e.args[1])
            out = binary(op, b, a) if swap else binary(op, a, b)
        elif kind == "Not":
            out = unary_op(ca.OP_NOT, conv(e.args[0]))
        elif kind == "BooleanTrue":
            out = number(1.0)
        elif kind == "BooleanFalse":
            out = number(0.0)
        elif kind == "Piecewise":
            pairs = list(e.args)
            out = None
            for k in range(len(pairs) - 2, -2, -2):
                val, cond = conv(pairs[k]), pairs[k + 1]
                if out is None:
                    if type(cond).__name__ != "BooleanTrue":
                        raise _Unsupported("Piecewise without an otherwise branch")
                    out = val
                else:
                    out = ca.if_else(conv(cond), val, out)
        elif kind in ("Pi", "Exp1", "EulerGamma", "GoldenRatio", "Catalan"):
            out = number(float(e))
        else:
            raise _Unsupported(f"function {kind} ({str(e)[:60]})")
        memo[e] = out
        return out
    return conv


def _system(cm):
    """(x, P, t, dx) CasADi SX of the model, memoised on the compiled model, or the reason it cannot be
    built (a string). P = [parameters | discrete values | the time at which conditions on time are
    evaluated: the middle of the integration segment, as on the Python path]."""
    got = _memo(cm).get("system")
    if got is not None:
        return got
    import casadi as ca
    num = cm.numeric
    try:
        red = cm.reduced
    except RuntimeError as exc:
        got = f"the reduced system is not readable ({exc})"
        _memo(cm)["system"] = got
        return got
    n = num.n_states
    x = ca.SX.sym("x", n)
    npar, nd = len(num.param_names), len(num.discrete_names)
    P = ca.SX.sym("p", npar + nd + 1)               # [parameters | discrete values | segment middle time]
    t = ca.SX.sym("t")
    env = {"t": t, TMID.name: ca.vertsplit(P)[npar + nd]}
    xs, Ps = ca.vertsplit(x), ca.vertsplit(P)
    env.update(zip(num.state_names, xs))
    env.update(zip(num.param_names, Ps[:npar]))
    env.update(zip(num.discrete_names, Ps[npar:npar + nd]))
    conv = _converter(ca, env)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 20000))
    try:
        for k, e in resolve_dependent(red.dependent_parameters).items():
            env[k] = conv(e)
        for k, e in red.input_bindings.items():
            env[k] = conv(e)
        for it in red.rhs_items:
            if isinstance(it, Assign):
                env[it.var] = conv(it.expr)
                continue
            if isinstance(it, NumericBlock):
                raise _Unsupported("an algebraic loop solved by Newton's method at run time")
            k = len(it.vars)
            A = ca.SX(k, k)
            for i in range(k):
                for j in range(k):
                    A[i, j] = conv(it.A[i * k + j])
            b = ca.vertcat(*[conv(v) for v in it.b])
            z = ca.solve(A, b)
            for j, v in enumerate(it.vars):
                env[v] = z[j]
            for a in it.inner:
                env[a.var] = conv(a.expr)
        dx = ca.vertcat(*[conv(se.Symbol(d)) for d in red.state_derivatives])
    except (_Unsupported, RecursionError) as exc:
        got = f"the equations cannot be expressed for CasADi: {exc}"
    else:
        got = (x, P, t, dx)
    finally:
        sys.setrecursionlimit(limit)
    _memo(cm)["system"] = got
    return got


def _integrator(cm, t0, grid, rtol, atol_vec, max_step, multistep="bdf"):
    """A CVODES integrator for the model on `grid`, kept per model and options (never per parameter set).

    `multistep`: "bdf" (backward differentiation formulas, for stiff models) or "adams" (Adams-Moulton, for
    non-stiff ones), both with Newton iterations on the AD Jacobian.

    CasADi takes one scalar absolute tolerance: with one atol per state the states are scaled by
    atol_i / atol_min, so that the scalar tolerance atol_min on the scaled states is atol_i on each state."""
    import casadi as ca
    scale = atol_vec / np.min(atol_vec) if np.min(atol_vec) > 0 else np.ones_like(atol_vec)
    uniform = bool(np.all(scale == 1.0))
    key = ("casadi_integrator", float(t0), grid.tobytes(), float(rtol), float(np.min(atol_vec)),
           None if uniform else scale.tobytes(), float(max_step), multistep)
    store = _memo(cm).setdefault("integrators", {})
    F = store.get(key)
    if F is not None:
        return F, scale
    x, P, t, dx = _system(cm)
    if uniform:
        dae = {"x": x, "p": P, "t": t, "ode": dx}
    else:
        xs = ca.SX.sym("xs", x.shape[0])
        s = ca.DM(scale)
        ode = ca.substitute(dx, x, s * xs) / s
        dae = {"x": xs, "p": P, "t": t, "ode": ode}
    opts = {"reltol": float(rtol), "abstol": float(np.min(atol_vec)) if np.min(atol_vec) > 0 else 1e-300,
            "max_num_steps": 10 ** 7, "disable_internal_warnings": True, "print_stats": False,
            "linear_multistep_method": multistep}
    if np.isfinite(max_step):
        opts["max_step_size"] = float(max_step)
    F = ca.integrator("acausal_cvodes", "cvodes", dae, float(t0), list(map(float, grid)), opts)
    if len(store) > 16:                      # a long-running study with many grids: keep the newest few
        store.pop(next(iter(store)))
    store[key] = F
    return F, scale


def simulate_cvodes(cm, ev, p, x, t0, t1, *, rtol, atol, max_step, t_eval, n_points, input_fns, wall0,
                    multistep="bdf"):
    """Integrate with CVODES from (t0, x) to t1, segment by segment between the time events (conditions on
    time are evaluated at each segment's middle, as on the Python path); the result on `t_eval` (or
    `n_points`, default 501, evenly spaced points) plus each segment's end. Observed variables come from the
    same generated function as on the Python path. `multistep`: "bdf" or "adams" (see `_integrator`)."""
    from .evaluator import blocks_fn, time_event_times
    from .results import SimulationResult
    num = cm.numeric
    T_req = np.asarray(t_eval, dtype=float) if t_eval is not None else \
        np.linspace(t0, t1, int(n_points or _DEFAULT_POINTS))
    atol_vec = np.broadcast_to(np.asarray(atol, dtype=float), (num.n_states,)).astype(float)
    bounds = [t0] + list(time_event_times(cm, p, t0, t1)) + [t1]
    base = np.concatenate([np.asarray(p, dtype=float), ev.W[ev.ds]])
    T_out, X_out, M_out = [], [], []
    counts = {"nfevals": 0, "njevals": 0, "nlinsetups": 0, "nsteps": 0}
    for a, b in zip(bounds[:-1], bounds[1:]):
        te = np.union1d(T_req[(T_req >= a) & (T_req <= b)], [b])
        if t_eval is None and a > t0:
            te = np.union1d(te, [a])       # as on the Python path: a time event's row before and after it
        grid = te[te > a]
        F, scale = _integrator(cm, a, grid, rtol, atol_vec, max_step, multistep)
        tmid = 0.5 * (a + b)
        try:
            out = F(x0=x / scale, p=np.append(base, tmid))
        except RuntimeError as exc:
            raise SimulationError(f"Model '{cm.name}': CVODES failed in ({a:g}, {b:g}) s "
                                  f"({str(exc).splitlines()[-1][:200]})",
                                  hint="try method='BDF' (the Python path), a looser rtol or a smaller max_step",
                                  t=a) from None
        Xg = (np.asarray(out["xf"], dtype=float).reshape(num.n_states, -1) * scale[:, None]).T
        if te[0] <= a:
            Xg = np.vstack([x[None, :], Xg])
        if not np.all(np.isfinite(Xg)):
            raise SimulationError(f"Model '{cm.name}': the state is not finite in ({a:g}, {b:g}) s",
                                  hint="try method='BDF' (the Python path)", t=a)
        T_out.append(te)
        X_out.append(Xg)
        M_out.append(np.full(len(te), tmid))
        x = Xg[-1].copy()
        st = F.stats()
        for k in counts:
            counts[k] += int(st.get(k, 0))
    T, X, M = np.concatenate(T_out), np.vstack(X_out), np.concatenate(M_out)
    D = np.repeat(ev.W[ev.ds][:, None], len(T), axis=1)
    Wm = lambda: ev.work_matrix(T, X, D, M)        # noqa: E731  (built when observed values are first needed)
    stats = {"nfev": counts["nfevals"], "njev": counts["njevals"], "nlu": counts["nlinsetups"],
             "nsteps": counts["nsteps"], "n_events": 0, "n_segments": len(bounds) - 1, "method": "CVODES",
             "multistep": multistep,
             "wall_time": _time.perf_counter() - wall0}
    return SimulationResult(cm, T, X, W=Wm, events=[], modes={}, stats=stats, success=True, message="ok",
                            observed_fn=lambda W: num.observed_function()(W, blocks_fn(ev, W)),
                            params=dict(zip(cm.runtime.parameters, p)), inputs=input_fns,
                            discrete={n: D[i] for i, n in enumerate(num.discrete_names)
                                      if not n.startswith("__")})


def not_applicable_error(cm, reason):
    return ModelError(f"method='CVODES' cannot integrate model '{cm.name}': {reason}",
                      hint="use method='compiled' (CVODES where it applies, the Python path otherwise) or a "
                           "solve_ivp method such as 'BDF'")
