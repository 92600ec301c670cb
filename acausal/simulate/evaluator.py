"""Run-time evaluation of a compiled model: the parameter vector, the input functions, the time events, and
`RhsEvaluator`, which binds the compiled functions to these values and counts evaluations.
"""

from __future__ import annotations

import difflib
import math

import numpy as np
import symengine as se

from ..compiler.stages import LinearStage
from ..compiler.symbolic import resolve_dependent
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
            raise ParameterError(f"Invalid params for model '{cm.name}'", problems=problems)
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


def time_event_times(cm, p: np.ndarray, t0: float, t1: float) -> list:
    """Times of the model's time events in (t0, t1): declared by components and found in conditions."""
    red = cm.runtime
    specs = [(s.start, s.period, s.offsets) for s in red.time_events]
    specs += [(a, b, (se.Integer(0),)) for a, b in cm.numeric.time_events]
    if not specs:
        return []
    times = set()
    key = "time_event_fn"
    fn = cm._memo.get(key)
    if fn is None:
        dep = resolve_dependent(red.dependent_parameters)
        flat_exprs = []
        for start, period, offsets in specs:
            flat_exprs += [start, period if period is not None else se.Integer(-1)] + list(offsets)
        flat_exprs = [e.xreplace({se.Symbol(k): v for k, v in dep.items() if se.Symbol(k) in e.free_symbols})
                      for e in flat_exprs]
        try:
            fn = se.Lambdify([se.Symbol(n) for n in red.parameters] or [se.Symbol("_none")], flat_exprs,
                             backend="lambda")
        except RuntimeError:
            fn = False
        cm._memo[key] = fn
    values = list(np.asarray(fn(p if len(p) else np.zeros(1)), dtype=float).ravel()) if fn else None
    pos = 0
    evaluated = []
    for start, period, offsets in specs:
        if values is None:
            break
        n = 2 + len(offsets)
        chunk = values[pos:pos + n]
        pos += n
        evaluated.append((chunk[0], None if period is None else chunk[1], chunk[2:]))

    specs = evaluated
    for start, period, offsets in specs:
        offs = list(offsets)
        if period is None:
            for o in offs:
                times.add(start + o)
        elif period > 0:
            k = int(math.floor((t0 - start) / period)) - 1
            while start + k * period <= t1:
                for o in offs:
                    times.add(start + k * period + o)
                k += 1
    scale = max(1.0, abs(t1))
    out = sorted(x for x in times if t0 + 1e-13 * scale < x < t1 - 1e-13 * scale)
    merged = []
    for x in out:
        if not merged or x - merged[-1] > 1e-13 * scale:
            merged.append(x)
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
                for k in range(n_pts):
                    col = Wm[:, k].copy()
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


