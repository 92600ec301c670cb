"""Run-time evaluation of a compiled model: the parameter vector, the input functions, the time events, and
`RhsEvaluator`, which binds the compiled functions to these values and counts evaluations.
"""

from __future__ import annotations

import difflib
import math
from fractions import Fraction

import numpy as np
import symengine as se

from ..compiler.stages import LinearStage
from ..compiler.symbolic import atoms, resolve_dependent
from ..errors import ModelError, ParameterError


def parameter_vector(cm, params: dict | None) -> np.ndarray:
    """Default parameter values with overrides by dotted name, validated against their bounds."""
    red = cm.runtime
    names = list(red.parameters)
    values = np.array([float(v) for v in cm.parameter_defaults], dtype=float)
    if params:
        problems = []
        index = {n: i for i, n in enumerate(names)}
        for k, v in params.items():
            if k in index:
                decl = cm.parameter_decls.get(k)
                why = decl.violation(v) if decl is not None else None
                if why:
                    problems.append(f"{k} {why}")
                    continue
                values[index[k]] = float(v)
            elif k in red.dependent_parameters:
                problems.append(f"{k} is defined by the expression {red.dependent_parameters[k]} and cannot be set")
            else:
                close = difflib.get_close_matches(k, names, n=3)
                problems.append(f"{k} is not a parameter of model '{cm.name}'"
                                + (f" (did you mean {', '.join(close)}?)" if close else ""))
        if problems:
            raise ParameterError(f"Invalid params for model '{cm.name}'", problems=problems,
                                 hint="values are in the declared SI units (temperatures in K, speeds in rad/s, "
                                      "pressures in Pa); the bounds are the component's")
    return values


def input_functions(cm, inputs: dict | None) -> dict:
    num = cm.numeric
    inputs = dict(inputs or {})
    out, problems = {}, []
    for k in list(inputs):
        if k not in cm.runtime.inputs:
            close = difflib.get_close_matches(k, list(cm.runtime.inputs), n=3)
            problems.append(f"{k} is not an external input" + (f" (did you mean {', '.join(close)}?)" if close else
                                                               " (declare it with compile_model(m, inputs=[...]))"))
        elif k not in num.input_names:
            problems.append(f"{k} is bound at construction; declare it with compile_model(m, inputs=[{k!r}]) "
                            "to drive it at run time")
    for k in num.input_names:
        f = inputs.get(k)
        if f is None:
            problems.append(f"external input {k} needs a value: simulate(..., inputs={{{k!r}: f}})")
            continue
        out[k] = f if callable(f) else (lambda c: (lambda t: c))(float(f))
    if problems:
        raise ModelError(f"Inputs of model '{cm.name}'", problems=problems)
    return out


def _exact(v: float):
    """The exact rational a finite double stands for (a symengine number); a non-finite one as it is."""
    if not math.isfinite(v):
        return se.RealDouble(v)
    num, den = float(v).as_integer_ratio()
    return se.Rational(num, den) if den != 1 else se.Integer(num)


def _exact_values(exprs, names, p, model: str) -> list:
    """The values of `exprs` at the parameter values p, exactly: the parameters and the numbers in the
    expressions enter as the exact rationals their doubles stand for, and a value rational in them comes back
    as a `Fraction` (an expression that is not, a function of a parameter, is evaluated in floating point and
    comes back as a float). Exact sums and products do not depend on the order of their terms, which a
    compiled model loaded from the cache holds differently from the model just compiled."""
    subs = {se.Symbol(n): _exact(float(v)) for n, v in zip(names, p)}
    out = []
    for e in exprs:
        floats = atoms(e, se.RealDouble, ordered=False)
        if floats:              # at the same time as the parameters: a double next to an exact number rounds
            v = e.xreplace({**subs, **{f: _exact(float(f)) for f in floats}})
        else:
            v = e.xreplace(subs) if e.free_symbols else e
        if v.is_Rational:
            out.append(Fraction(int(v.p), int(v.q)))
            continue
        try:
            out.append(float(v.evalf()))
        except (RuntimeError, TypeError, ValueError) as exc:
            raise ModelError(f"A time event of model '{model}' has no numeric time: {e} = {v}",
                             hint="a time event's instant must be a number once the parameters are set "
                                  f"({type(exc).__name__}: {exc})") from None
    return out


def time_event_times(cm, p: np.ndarray, t0: float, t1: float) -> list:
    """Times of the model's time events in (t0, t1): declared by components and found in conditions.

    Each instant (start + k period + offset) is computed exactly from the parameters' doubles
    (`_exact_values`) and rounded once to the nearest double, so it does not depend on how the expressions
    hold their terms (a model from the cache gives the instants of the model just compiled, bit for bit;
    docs/modes_and_events.md, "Time events"). Memoised per parameter vector and interval."""
    red = cm.runtime
    specs = cm._memo.get("time_event_specs")
    if specs is None:
        specs = [(s.start, s.period, s.offsets) for s in red.time_events]
        specs += [(a, b, (se.Integer(0),)) for a, b in cm.numeric.time_events]
        cm._memo["time_event_specs"] = specs
    if not specs:
        return []
    seen = cm._memo.setdefault("time_event_instants", {})
    mkey = (np.asarray(p, dtype=float).tobytes(), float(t0), float(t1))
    got = seen.get(mkey)
    if got is not None:
        return list(got)
    key = "time_event_exprs"
    flat_exprs = cm._memo.get(key)
    if flat_exprs is None:
        dep = resolve_dependent(red.dependent_parameters)
        flat_exprs = []
        for start, period, offsets in specs:
            flat_exprs += [start, period if period is not None else se.Integer(-1)] + list(offsets)
        flat_exprs = [se.sympify(e) for e in flat_exprs]
        flat_exprs = [e.xreplace({se.Symbol(k): v for k, v in dep.items() if se.Symbol(k) in e.free_symbols})
                      for e in flat_exprs]
        cm._memo[key] = flat_exprs
    values = _exact_values(flat_exprs, list(red.parameters), p, cm.name)
    times = set()
    pos = 0
    for start, period, offsets in specs:
        n = 2 + len(offsets)
        start, period_v, offs = values[pos], values[pos + 1], values[pos + 2:pos + n]
        pos += n
        if period is None:
            for o in offs:
                times.add(float(start + o))
        elif period_v > 0:
            k = int(math.floor((t0 - start) / period_v)) - 1
            while start + k * period_v <= t1:
                for o in offs:
                    times.add(float(start + k * period_v + o))
                k += 1
    scale = max(1.0, abs(t1))
    out = sorted(x for x in times if t0 + 1e-13 * scale < x < t1 - 1e-13 * scale)
    merged = []
    for x in out:
        if not merged or x - merged[-1] > 1e-13 * scale:
            merged.append(x)
    if len(seen) >= 64:
        seen.clear()
    seen[mkey] = tuple(merged)
    return merged


class RhsEvaluator:
    """Binds the compiled model to parameter, input and discrete values; counts evaluations."""

    def __init__(self, cm, p, input_fns, d):
        num = cm.numeric
        self.num = num
        self.n = num.n_states
        self.W = np.zeros(num.n_slots)
        self.xs, self.us, self.ps, self.ds, self.zs = num.slices()
        self.W[self.ps] = p
        self.W[self.ds] = d
        num.prepare(self.W)                      # the parameter-only terms, once
        self.input_fns = [input_fns[k] for k in num.input_names]
        self.nfev = 0
        self.njev = 0
        self.out = np.zeros(self.n + num.n_guards + num.n_relations)
        self.fast = not num.stages and hasattr(num.final, "unsafe_real")
        self.keep_last = bool(num.n_guards or num.n_relations)
        self.dense_jac = False
        self.last_key, self.last_full = None, None
        self._kfull = None                       # the stages and final function in one machine-code call

    def attach_kernel(self, cm):
        """Evaluate the torn loops and the final function in one call of the compiled kernel
        (`acausal.simulate.jit.kernel_evaluator`) instead of the Python stages; for models with run-time
        stages where the compiled segments apply."""
        if self.num.stages and not self.input_fns:
            from .jit import kernel_evaluator
            self._kfull = kernel_evaluator(cm, self.W)

    def _evaluate(self, t, x):
        """[x' | guards] at (t, x), W loaded (the kernel's buffer or the Python stages' new array)."""
        if self._kfull is not None:
            out = self._kfull(t, x)
            if out is not None:
                return out
        return self.num.evaluate(self.load(t, x))

    def set_discrete(self, d):
        self.W[self.ds] = d
        self.last_key = None                     # the kept evaluation belongs to other modes

    def set_time_mid(self, tmid):
        """The time at which conditions on time are evaluated (the middle of the integration segment)."""
        self.W[1] = tmid
        self.last_key = None

    def load(self, t, x):
        W = self.W
        W[0] = t
        W[self.xs] = x
        if self.input_fns:
            W[self.us] = [f(t) for f in self.input_fns]
        return W

    def full(self, t, x):
        """[x' | guards] at (t, x)."""
        if self.fast:
            W = self.load(t, x)
            self.num.final.unsafe_real(W, self.out)
            return self.out.copy()
        return self._evaluate(t, x).copy()

    def __call__(self, t, x):
        self.nfev += 1
        if self.fast:
            W = self.load(t, x)
            self.num.final.unsafe_real(W, self.out)
            full = self.out
        else:
            full = self._evaluate(t, x)
        if self.keep_last:                       # guards at the same point reuse this evaluation
            self.last_key = (t, x.tobytes())
            self.last_full = full.copy()
        return full[:self.n].copy()

    def rhs_function(self):
        """The right-hand side for the solver: a lean closure when nothing else has to happen per call
        (compiled LLVM function, no run-time blocks, no inputs, no guards to share the evaluation with)."""
        if not (self.fast and not self.input_fns and not self.keep_last):
            return self
        W, xs, out, n = self.W, self.xs, self.out, self.n
        fn = self.num.final.unsafe_real
        ev = self

        def rhs(t, x):
            ev.nfev += 1
            W[0] = t
            W[xs] = x
            fn(W, out)
            return out[:n].copy()
        return rhs

    def jac_values(self, t, x):
        """The compiled Jacobian's values on its pattern (num.jac_rows, num.jac_cols)."""
        self.njev += 1
        if self.num.stages:
            self._evaluate(t, x)                 # the loops' unknowns into W
        W = self.load(t, x)
        return self.num.jac_fun(W)

    def jac(self, t, x):
        self.njev += 1
        if self.num.stages:
            self._evaluate(t, x)                 # the loops' unknowns into W
        W = self.load(t, x)
        J = self.num.jacobian(W)
        if self.dense_jac and hasattr(J, "toarray"):
            J = J.toarray()                     # LSODA takes dense matrices only
        return J

    def work_matrix(self, t, X, discrete_rows=None, t_mid=None):
        """W for many points: shape (n_slots, n_points)."""
        n_pts = len(t)
        Wm = np.repeat(self.W[:, None], n_pts, axis=1)
        Wm[0] = t
        Wm[1] = t if t_mid is None else t_mid
        Wm[self.xs] = X.T
        if self.input_fns:
            Wm[self.us] = np.array([[f(tt) for tt in t] for f in self.input_fns])
        if discrete_rows is not None:
            Wm[self.ds] = discrete_rows
        if self.num.z_names:
            if all(isinstance(s, LinearStage) for s in self.num.stages):
                for s in self.num.stages:
                    s.run_batch(Wm)
            else:
                # a Newton block starts from the last solution: each point from the one before it, as along
                # the integration (from a solution far away, at a kink of a friction law, it can end at a
                # point of the wrong branch)
                for k in range(n_pts):
                    col = Wm[:, k].copy()
                    if k:
                        col[self.zs] = Wm[self.zs, k - 1]
                    self.num.evaluate(col)
                    Wm[self.zs, k] = col[self.zs]
        return Wm


def blocks_fn(ev, Wm):
    num = ev.num

    def blocks(vars_):
        idx = [num.z_names.index(v) for v in vars_]
        zs = ev.zs
        return [Wm[zs][i] for i in idx]
    return blocks


