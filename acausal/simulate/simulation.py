"""Simulation: scipy `solve_ivp` between events, with time events located exactly and hybrid mode switching.

Between events the compiled right-hand side is integrated; discontinuities in time (a `Step`, a `Pulse`)
are integration boundaries. Components with modes add guards (zero-crossing functions); the event loop in
`events.py` locates them, applies transitions, iterates until the modes settle and restarts the integrator.
"""

from __future__ import annotations

import difflib
import logging
import time as _time

import numpy as np
from scipy.integrate import LSODA, OdeSolver

from ..errors import SINGULAR_HINT, ModelError, SimulationError
from .compiled import applicability, not_applicable_error, simulate_cvodes
from .evaluator import RhsEvaluator, blocks_fn, input_functions, parameter_vector, time_event_times
from .events import HybridRunner, all_finite, integrate
from .initial import initial_state
from .jit import BDF_MAX_STATES, JitSegments, applicability as jit_applicability
from .segment import solve_segment
from .results import SimulationResult



_log = logging.getLogger("acausal.simulate")

_METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "CVODES", "compiled")
_COMPILED = ("CVODES", "compiled")


def _check_solver_options(cm, t0, t1, method, rtol, atol, max_step, t_eval, n_points):
    """Solver options checked before anything runs, with the accepted values in the message."""
    problems = []
    if isinstance(method, str):
        if method not in _METHODS:
            lower = {m.lower(): m for m in _METHODS}
            close = [lower[c] for c in difflib.get_close_matches(method.lower(), list(lower), n=1, cutoff=0.0)]
            problems.append(f"method {method!r} is not one of {', '.join(_METHODS)} (did you mean {close[0]!r}?)")
    elif not (isinstance(method, type) and issubclass(method, OdeSolver)):
        problems.append(f"method must be a solve_ivp method name or an OdeSolver class, not {method!r}")
    if isinstance(rtol, float):               # (the usual case, without numpy's conversions)
        r = rtol
    else:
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
    if all_finite(f):
        return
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
    wall0 = _time.perf_counter()
    if not (t_end > t_start):
        raise ModelError(f"t_end = {t_end} must be greater than t_start = {t_start}")
    _check_solver_options(cm, t_start, t_end, method, rtol, atol, max_step, t_eval, n_points)
    fallback = None
    if isinstance(method, str) and method in _COMPILED:
        fallback = applicability(cm)
        if fallback is None and progress and method == "compiled":
            fallback = "a progress bar was asked for (the event loop draws it)"
        if fallback is not None and method == "CVODES":
            raise not_applicable_error(cm, fallback)
        if fallback is not None:
            _log.debug("model '%s': method='compiled' runs the event loop: %s", cm.name, fallback)
    p = parameter_vector(cm, params)
    input_fns = input_functions(cm, inputs)
    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, p, input_fns, d0)
    jit_reason = jit_applicability(cm)     # None: the compiled kernels apply (acausal.simulate.jit)
    if num.stages and jit_reason is None:
        ev.attach_kernel(cm)               # torn loops and final function in one machine-code call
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
    if isinstance(method, str) and method in _COMPILED:
        if fallback is None:
            return simulate_cvodes(cm, ev, p, x, t_start, t_end, rtol=rtol, atol=atol, max_step=max_step,
                                   t_eval=t_eval, n_points=n_points, input_fns=input_fns, wall0=wall0,
                                   multistep="adams" if method == "compiled" else "bdf")
        method = "RK45"                    # the event loop, where CVODES cannot run
    ev.dense_jac = method == "LSODA" or method is LSODA
    if num.n_states == 0:
        return _algebraic_result(cm, ev, p, t_start, t_end, t_eval, n_points, input_fns, wall0, method)
    runner = HybridRunner(cm, ev, p, method=method, rtol=rtol, atol=atol, max_step=max_step, t_eval=t_eval,
                          max_events=max_events, chatter_window=chatter_window, chatter_count=chatter_count,
                          progress=progress)
    if method == "RK45":
        runner.segment_solver = solve_segment      # RK45's arithmetic without solve_ivp's overhead
        if progress and jit_reason is None:
            jit_reason = "a progress bar was asked for"
        if jit_reason is None:
            runner.segment_solver = JitSegments(cm, ev)     # the same in machine code
    elif method == "BDF":
        if progress and jit_reason is None:
            jit_reason = "a progress bar was asked for"
        if jit_reason is None and num.n_states > BDF_MAX_STATES:
            jit_reason = (f"{num.n_states} states: the Python BDF's band or sparse LU (the kernel's Newton matrix "
                          f"is dense, up to {BDF_MAX_STATES} states)")
        if jit_reason is None:
            runner.segment_solver = JitSegments(cm, ev, integrate)     # acausal's BDF in machine code
    out = runner.run(t_start, t_end, x)
    if isinstance(runner.segment_solver, JitSegments):
        runner.segment_solver.release()            # its output rows are copied out: the next run's
    T, X, Drows = out.t, out.x, out.discrete
    Wm = lambda: ev.work_matrix(T, X, Drows, out.t_mid)    # built when observed values are first needed
    stats = {"nfev": ev.nfev, "njev": max(ev.njev, runner.solver_njev), "nlu": runner.solver_nlu,
             "nsteps": out.nsteps, "n_events": len(out.events),
             "n_segments": out.n_segments,
             "method": method if isinstance(method, str) else getattr(method, "__name__", str(method)),
             "wall_time": _time.perf_counter() - wall0}
    if fallback is not None:
        stats["compiled_fallback"] = fallback       # why method="compiled" ran the event loop, not CVODES
    if isinstance(runner.segment_solver, JitSegments):
        stats["segments_compiled"] = runner.segment_solver.stats["kernel"]
        stats["segments_python"] = runner.segment_solver.stats["python"]
        stats["guard_samples"] = runner.segment_solver.stats["samples"]     # inner samples of the steps
    elif method in ("RK45", "BDF") and jit_reason is not None:
        stats["jit_fallback"] = jit_reason          # why the RK45 segments ran in Python
    params_dict = dict(zip(cm.runtime.parameters, p))
    disc = {n: Drows[i] for i, n in enumerate(num.discrete_names) if not n.startswith("__")}
    return SimulationResult(cm, T, X, W=Wm, events=out.events, modes=out.modes, stats=stats,
                            success=out.success, message=out.message,
                            observed_fn=lambda W: num.observed_function()(W, blocks_fn(ev, W)),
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
                            observed_fn=lambda W: num.observed_function()(W, blocks_fn(ev, W)),
                            params=dict(zip(cm.runtime.parameters, p)), inputs=input_fns, discrete={})
