"""Simulation: scipy `solve_ivp` between events, with time events located exactly and hybrid mode switching.

Between events the compiled right-hand side is integrated; discontinuities in time (a `Step`, a `Pulse`)
are integration boundaries. Components with modes add guards (zero-crossing functions); the event loop in
`events.py` locates them, applies transitions, iterates until the modes settle and restarts the integrator.
"""

from __future__ import annotations

import difflib
import math
import time as _time

import numpy as np

from .errors import SINGULAR_HINT, ModelError, ParameterError, SimulationError
from .results import SimulationResult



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


def _input_functions(cm, inputs: dict | None) -> dict:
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
    import symengine as se
    red = cm.runtime
    specs = [(s.start, s.period, s.offsets) for s in red.time_events]
    specs += [(a, b, (se.Integer(0),)) for a, b in cm.numeric.time_events]
    if not specs:
        return []
    times = set()
    key = "_time_event_fn"
    fn = cm._lin_cache.get(key)
    if fn is None:
        dep = dict(red.dependent_parameters)
        for _ in range(10):
            dep = {k: e.xreplace({se.Symbol(n): dep[n] for n in dep if se.Symbol(n) in e.free_symbols})
                   for k, e in dep.items()}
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
        cm._lin_cache[key] = fn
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

    def num(e):
        return float(e)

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
        self.input_fns = [input_fns[k] for k in num.input_names]
        self.nfev = 0
        self.njev = 0
        self.out = np.zeros(self.n + num.n_guards + num.n_relations)
        self.fast = not num.stages and hasattr(num.final, "unsafe_real")
        self.keep_last = bool(num.n_guards or num.n_relations)
        self.dense_jac = False
        self.last_key, self.last_full = None, None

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
        W = self.load(t, x)
        if self.fast:
            self.num.final.unsafe_real(W, self.out)
            return self.out.copy()
        return self.num.evaluate(W)

    def __call__(self, t, x):
        self.nfev += 1
        W = self.load(t, x)
        if self.fast:
            self.num.final.unsafe_real(W, self.out)
            full = self.out
        else:
            full = self.num.evaluate(W)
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
        W = self.load(t, x)
        if self.num.stages:
            self.num.evaluate(W)
        return self.num.jac_fun(W)

    def jac(self, t, x):
        self.njev += 1
        W = self.load(t, x)
        if self.num.stages:
            self.num.evaluate(W)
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
            from .codegen import LinearStage
            if all(isinstance(s, LinearStage) for s in self.num.stages):
                for s in self.num.stages:
                    s.run_batch(Wm)
            else:
                for k in range(n_pts):
                    col = Wm[:, k].copy()
                    self.num.evaluate(col)
                    Wm[self.zs, k] = col[self.zs]
        return Wm


def initial_state(cm, ev: RhsEvaluator, x0: dict | None, t0: float) -> np.ndarray:
    """Initial state vector: default starts, state values by name, and non-state values fixed by solving."""
    num = cm.numeric
    x = np.array(cm.runtime.state_start, dtype=float)
    if not x0:
        return x
    index = {n: i for i, n in enumerate(num.state_names)}
    direct, targets = {}, {}
    known_names = set(num.obs_names)
    problems = []
    for k, v in x0.items():
        try:
            v = float(v)
        except (TypeError, ValueError):
            problems.append(f"{k} = {v!r} is not a number")
            continue
        if not math.isfinite(v):
            problems.append(f"{k} = {v!r} is not finite")
        elif k in num.param_names or k in cm.runtime.dependent_parameters:
            problems.append(f"{k} is a parameter, not a variable: set it with params={{{k!r}: ...}}")
        elif k in index:
            direct[k] = float(v)
        elif k in known_names:
            targets[k] = float(v)
        else:
            close = difflib.get_close_matches(k, list(known_names), n=3)
            problems.append(f"{k} is not a variable of model '{cm.name}'"
                            + (f" (did you mean {', '.join(close)}?)" if close else ""))
    if problems:
        raise ModelError(f"Invalid x0 for model '{cm.name}'", problems=problems)
    for k, v in direct.items():
        x[index[k]] = v
    if not targets:
        return x
    free = [i for i, n in enumerate(num.state_names) if n not in direct]
    obs = num.observed_function()
    names = list(targets)
    goal = np.array([targets[n] for n in names])

    def g(xf_cols):
        X = np.repeat(x[:, None], xf_cols.shape[1], axis=1)
        X[free] = xf_cols
        Wm = ev.work_matrix(np.full(xf_cols.shape[1], t0), X.T, None, np.full(xf_cols.shape[1], ev.W[1]))
        o = obs(Wm, _blocks_fn(ev, Wm))
        return np.array([np.broadcast_to(o[n], (xf_cols.shape[1],)) for n in names]) - goal[:, None]

    variables = cm.runtime.variables
    pref = np.array([bool(variables.get(num.state_names[i]) is not None and variables[num.state_names[i]].prefer_state)
                     for i in free], dtype=bool)

    def solve(sw):
        xf = x[free].copy()
        for it in range(30):
            h = 1e-7 * (1.0 + np.abs(xf))
            cols = np.column_stack([xf] + [xf + h[j] * np.eye(len(xf))[j] for j in range(len(xf))])
            G = g(cols)
            r = G[:, 0]
            if np.all(np.abs(r) <= 1e-12 * (1.0 + np.abs(goal))):
                break
            J = (G[:, 1:] - r[:, None]) / h[None, :]
            # least change of the weighted states: relative (preferred) states keep their start values if possible
            step_s, *_ = np.linalg.lstsq(J * sw[None, :], -r, rcond=None)
            step = sw * step_s
            xf = xf + step
            if np.all(np.abs(step) <= 1e-14 * (1.0 + np.abs(xf))):
                break
        return xf

    if not len(free):
        xf = x[free].copy()
    else:
        xf = solve(np.where(pref, 0.0, 1.0))
        r = g(xf[:, None])[:, 0]
        if not np.all(np.abs(r) <= 1e-8 * (1.0 + np.abs(goal))):
            xf = solve(np.ones(len(free)))
    # least-squares round-off: a state the solve moved by a negligible amount keeps its start value
    x_start = x[free]
    tiny = np.abs(xf - x_start) <= 1e-10 * max(1.0, float(np.max(np.abs(xf))) if len(xf) else 1.0)
    if np.any(tiny):
        trial = np.where(tiny, x_start, xf)
        if len(xf) and np.all(np.abs(g(trial[:, None])[:, 0]) <= 1e-8 * (1.0 + np.abs(goal))):
            xf = trial
    r = g(xf[:, None] if len(xf) else np.zeros((0, 1)))[:, 0]
    bad = [f"{n} = {goal[i]:g} (reached {goal[i] + r[i]:g})" for i, n in enumerate(names)
           if abs(r[i]) > 1e-8 * (1.0 + abs(goal[i]))]
    if bad:
        raise ModelError(f"Conflicting initial values for model '{cm.name}': the states cannot satisfy",
                         problems=bad + [f"given state values: {', '.join(direct) or 'none'}"],
                         hint="these values over-determine the initial state (they are tied together by "
                              "the model's equations); give fewer of them")
    x[free] = xf
    return x


def _blocks_fn(ev, Wm):
    num = ev.num

    def blocks(vars_):
        idx = [num.z_names.index(v) for v in vars_]
        zs = ev.zs
        return [Wm[zs][i] for i in idx]
    return blocks


_METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")


def _check_solver_options(cm, t0, t1, method, rtol, atol, max_step, t_eval, n_points):
    """Solver options checked before anything runs, with the accepted values in the message."""
    from scipy.integrate import OdeSolver
    problems = []
    if isinstance(method, str):
        if method not in _METHODS:
            lower = {m.lower(): m for m in _METHODS}
            close = [lower[c] for c in difflib.get_close_matches(method.lower(), list(lower), n=1, cutoff=0.0)]
            problems.append(f"method {method!r} is not one of {', '.join(_METHODS)} (did you mean {close[0]!r}?)")
    elif not (isinstance(method, type) and issubclass(method, OdeSolver)):
        problems.append(f"method must be a solve_ivp method name or an OdeSolver class, not {method!r}")
    r = np.asarray(rtol, dtype=float) if np.ndim(rtol) == 0 else None
    if r is None or not np.isfinite(r) or r <= 0:
        problems.append(f"rtol = {rtol!r} must be a positive number")
    n = cm.numeric.n_states
    if atol is not None:
        try:
            a = np.asarray(atol, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or (a.ndim and a.shape != (n,)) or not np.all(np.isfinite(a)) or np.any(a < 0):
            problems.append(f"atol must be a non-negative number or one per state ({n}: "
                            f"{', '.join(cm.numeric.state_names[:4])}{', ...' if n > 4 else ''})")
    if not (max_step > 0):
        problems.append(f"max_step = {max_step!r} must be positive")
    if t_eval is not None:
        te = np.asarray(t_eval, dtype=float)
        if te.ndim != 1 or np.any(te < t0) or np.any(te > t1) or np.any(np.diff(te) <= 0):
            problems.append(f"t_eval must be increasing times within [t_start, t_end] = [{t0:g}, {t1:g}]")
    if n_points is not None and not (int(n_points) >= 2):
        problems.append(f"n_points = {n_points!r} must be at least 2")
    if problems:
        raise ModelError(f"Invalid simulation options for model '{cm.name}'", problems=problems,
                         hint="see help(acausal.simulate)")


def _check_finite_start(cm, ev, x, t0):
    """The state derivatives must be finite at the start: a division by zero there means equations that are
    singular at these parameter values. (Observed variables are checked when the result first computes them,
    see SimulationResult._observed.)"""
    num = cm.numeric
    if not num.n_states:
        return
    with np.errstate(all="ignore"):
        f = ev.full(t0, x)[:num.n_states]
    bad = [f"der({num.state_names[i]})" for i in range(num.n_states) if not np.isfinite(f[i])]
    if bad:
        raise SimulationError(
            f"Model '{cm.name}' at t = {t0:g} s: {len(bad)} state derivatives are not finite: " + ", ".join(bad[:12])
            + (" ..." if len(bad) > 12 else ""),
            hint="a division by zero in the solved equations: " + SINGULAR_HINT, t=t0)


def simulate(cm, t_end: float, *, t_start: float = 0.0, x0: dict | None = None, params: dict | None = None,
             inputs: dict | None = None, method: str = "RK45", rtol: float = 1e-6, atol=None,
             max_step: float = np.inf, t_eval=None, n_points: int | None = None,
             max_events: int = 10000, chatter_window: float = 1e-9, chatter_count: int = 50,
             progress: bool = False) -> SimulationResult:
    """Simulate a compiled model from t_start to t_end (see `acausal.api.simulate` for the contract)."""
    from .events import HybridRunner
    wall0 = _time.perf_counter()
    if not (t_end > t_start):
        raise ModelError(f"t_end = {t_end} must be greater than t_start = {t_start}")
    _check_solver_options(cm, t_start, t_end, method, rtol, atol, max_step, t_eval, n_points)
    p = parameter_vector(cm, params)
    input_fns = _input_functions(cm, inputs)
    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, p, input_fns, d0)
    tev0 = time_event_times(cm, p, t_start, t_end)
    ev.W[1] = 0.5 * (t_start + (tev0[0] if tev0 else t_end))
    try:
        with np.errstate(all="ignore"):
            x = initial_state(cm, ev, x0, t_start)
    except np.linalg.LinAlgError as exc:
        raise SimulationError(
            f"Model '{cm.name}': the initial values could not be solved for ({exc})",
            hint=SINGULAR_HINT, t=t_start) from None
    _check_finite_start(cm, ev, x, t_start)
    if atol is None:
        atol = rtol * np.asarray(cm.runtime.state_nominal, dtype=float) if num.n_states else rtol
    if t_eval is None and n_points is not None:
        t_eval = np.linspace(t_start, t_end, int(n_points))
    t_eval = None if t_eval is None else np.asarray(t_eval, dtype=float)
    from scipy.integrate import LSODA
    ev.dense_jac = method == "LSODA" or method is LSODA
    if num.n_states == 0:
        return _algebraic_result(cm, ev, p, t_start, t_end, t_eval, n_points, input_fns, wall0, method)
    runner = HybridRunner(cm, ev, p, method=method, rtol=rtol, atol=atol, max_step=max_step, t_eval=t_eval,
                          max_events=max_events, chatter_window=chatter_window, chatter_count=chatter_count,
                          progress=progress)
    out = runner.run(t_start, t_end, x)
    T, X, Drows = out.t, out.x, out.discrete
    Wm = lambda: ev.work_matrix(T, X, Drows, out.t_mid)    # built when observed values are first needed
    stats = {"nfev": ev.nfev, "njev": max(ev.njev, runner.solver_njev), "nlu": runner.solver_nlu,
             "nsteps": out.nsteps, "n_events": len(out.events),
             "n_segments": out.n_segments,
             "method": method if isinstance(method, str) else getattr(method, "__name__", str(method)), "wall_time": _time.perf_counter() - wall0}
    params_dict = dict(zip(cm.runtime.parameters, p))
    disc = {n: Drows[i] for i, n in enumerate(num.discrete_names) if not n.startswith("__")}
    return SimulationResult(cm, T, X, W=Wm, events=out.events, modes=out.modes, stats=stats,
                            success=out.success, message=out.message,
                            observed_fn=lambda W: num.observed_function()(W, _blocks_fn(ev, W)),
                            params=params_dict,
                            inputs=input_fns, discrete=disc)


def _algebraic_result(cm, ev, p, t0, t1, t_eval, n_points, input_fns, wall0, method):
    """A model without states: every variable is evaluated at the output times."""
    num = cm.numeric
    T = np.asarray(t_eval, dtype=float) if t_eval is not None else np.linspace(t0, t1, int(n_points or 501))
    X = np.zeros((len(T), 0))
    D = np.repeat(ev.W[ev.ds][:, None], len(T), axis=1)
    Wm = ev.work_matrix(T, X, D, T)
    stats = {"nfev": 0, "njev": 0, "nsteps": 0, "n_events": 0, "n_segments": 0, "method": method,
             "wall_time": _time.perf_counter() - wall0}
    return SimulationResult(cm, T, X, W=Wm, events=[], modes={}, stats=stats, success=True,
                            message="no states: variables evaluated at the output times",
                            observed_fn=lambda W: num.observed_function()(W, _blocks_fn(ev, W)),
                            params=dict(zip(cm.runtime.parameters, p)), inputs=input_fns, discrete={})
