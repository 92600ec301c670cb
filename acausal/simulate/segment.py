"""A lean RK45 segment integrator for the event loop: `solve_ivp(method="RK45")`'s results without its overhead.

The event loop (`events.HybridRunner`) integrates each continuous segment, between events, up to the next
guard crossing. `solve_segment` does what `scipy.integrate.solve_ivp(..., method="RK45", events=...)` does
for it, with the same arithmetic: the Dormand-Prince 5(4) pair and its step-size control (Hairer, Norsett,
Wanner, "Solving ODEs I", sec. II.4 and II.5; the coefficients and the control constants SAFETY = 0.9,
MIN_FACTOR = 0.2, MAX_FACTOR = 10, exponent -1/5 are scipy's), scipy's initial step
(`select_initial_step`: Hairer et al. sec. II.4), the quartic dense output, zero crossings of the event
functions detected at step ends with scipy's direction rule and located by Brent's method on the dense
output (xtol = rtol = 4 eps), terminal events ending the segment at the earliest root, and output on
`t_eval`. What it leaves out is the generic machinery around that arithmetic (argument wrappers and
validation, the solver object's bookkeeping, per-step list building), which is most of the time of a small
hybrid model: the right-hand side and the guards it calls are the compiled LLVM function of the model.

Same arithmetic means the same steps: on the stick-slip clutch (benchmark B4) the states, event instants
and mode sequence agree with the `solve_ivp` path to round-off (tests/core/test_segment.py compares them).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .crossings import first_crossing, guard_vector

_EPS = np.finfo(float).eps

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 5.0                     # -1 / (error estimator order + 1)

#: A segment is given up as stalled when, after STALL_STEPS steps, the rate it advances at would need more than
#: STALL_PROJECTED steps to reach its end: an explicit method held at its stability limit by a stiff model (a
#: damper of 1e30 N*m*s/rad takes steps of ~1e-30 s) would otherwise run, and fill memory, for ever.
STALL_STEPS = 100_000
STALL_PROJECTED = 1e9


def stalled(steps: int, t0: float, t: float, t1: float, method: str = "RK45",
            max_step: float = math.inf) -> str | None:
    """The failure message of a segment from t0 that has taken `steps` steps to reach t on its way to t1, or
    None while the projected number of steps stays below STALL_PROJECTED or the steps are as long as the
    caller's max_step allows (a run asked for with max_step = 1e-12 s is not stalled)."""
    if steps < STALL_STEPS:
        return None
    done = t - t0
    projected = steps * (t1 - t0) / done if done > 0 else math.inf
    if projected <= STALL_PROJECTED or done >= 0.5 * max_step * steps:
        return None
    return (f"{method} took {steps} steps of {done / steps:.3g} s on average from t = {t0:.9g} s to {t:.9g} s; at "
            f"that rate reaching t = {t1:.9g} s needs {projected:.3g} steps")


# Dormand-Prince 5(4), as scipy.integrate.RK45 states it
C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
_A_ROWS = [A[s, :s].copy() for s in range(6)]
_C = [float(c) for c in C]                # Python floats: t + c h has the same value, computed faster


class SegmentResult:
    """What `solve_ivp` returns, for the fields the event loop reads (t, y, t_events, y_events, status,
    message, nfev; njev = nlu = 0)."""

    def __init__(self, t, y, t_events, y_events, status, message, nfev):
        self.t, self.y, self.t_events, self.y_events = t, y, t_events, y_events
        self.status, self.message, self.nfev = status, message, nfev
        self.success = status >= 0
        self.njev = self.nlu = 0


class _Dense:
    """The quartic dense output of one step (scipy's RkDenseOutput)."""

    __slots__ = ("t_old", "h", "Q", "y_old")

    def __init__(self, t_old, h, Q, y_old):
        self.t_old, self.h, self.Q, self.y_old = t_old, h, Q, y_old

    def __call__(self, t):
        if isinstance(t, float):
            x = (t - self.t_old) / self.h
            x2 = x * x
            x3 = x2 * x                    # the products np.cumprod forms, in its order
            return self.h * np.dot(self.Q, np.array((x, x2, x3, x3 * x))) + self.y_old
        x = (t - self.t_old) / self.h
        p = np.cumprod(np.tile(x, (4, 1)), axis=0)
        return self.h * np.dot(self.Q, p) + self.y_old[:, None]


def _rms(v):
    return math.sqrt(v.dot(v)) / v.size ** 0.5        # np.linalg.norm of a real vector: sqrt(v . v)


def _initial_step(fun, t0, y0, t_bound, max_step, f0, rtol, atol):
    """scipy's select_initial_step for an order-4 error estimator, forward in time."""
    if y0.size == 0:
        return np.inf
    length = abs(t_bound - t0)
    if length == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, length)
    f1 = fun(t0 + h0, y0 + h0 * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / 5)
    return min(100 * h0, h1, length, max_step)


def solve_segment(fun, t_span, y0, method="RK45", *, rtol=1e-3, atol=1e-6, max_step=np.inf, events=None,
                  t_eval=None, sample_guards=False):
    """Integrate y' = fun(t, y) over t_span = (t0, t1), t1 > t0, with RK45, as `solve_ivp` would.

    Parameters
    ----------
    fun : callable
        fun(t, y) -> array (n,), the right-hand side.
    t_span : (float, float)
        Start and end time [s].
    y0 : array (n,)
    method : str
        Only "RK45" (a ValueError otherwise: the event loop uses `solve_ivp` for every other method).
    rtol, atol : float or array (n,)
        Tolerances, as in `solve_ivp`.
    max_step : float
        Largest step [s].
    events : list of callables, optional
        Event functions g(t, y) with attributes `terminal` and `direction`, as in `solve_ivp`; each is
        called at the start and after every accepted step. A terminal one ends the integration at its
        root.
    t_eval : array, optional
        Output times (increasing, within t_span); without, every step end is an output point.
    sample_guards : bool
        The event loop's rule for the terminal functions (acausal.simulate.crossings, as
        `events.integrate` applies it to the other methods): they are also sampled inside every step and a
        crossing is reported just past it; their values at each point come as one vector
        (`crossings.guard_vector`: one call of their shared evaluator when they have one); the other
        functions are only called, one by one (no roots recorded). False: solve_ivp's rule.

    Returns
    -------
    SegmentResult
        t, y (n, n_points), t_events, y_events (one list per event function), status (0 reached t1,
        1 terminal event, -1 step size too small), message, nfev.
    """
    if method != "RK45":
        raise ValueError(f"solve_segment integrates with RK45 only, not {method!r}")
    t0, t_bound = float(t_span[0]), float(t_span[1])
    y = np.array(y0, dtype=float)
    n = y.size
    rtol = float(rtol)
    atol = np.asarray(atol, dtype=float)
    nfev = [0]

    def f_eval(t, x):
        nfev[0] += 1
        return np.asarray(fun(t, x), dtype=float)

    rtol = max(rtol, 100 * _EPS)
    t = t0                                 # the calls in solve_ivp's order: solver set-up, then the events
    f = f_eval(t, y)
    h_abs = _initial_step(f_eval, t, y, t_bound, max_step, f, rtol, atol)
    events = list(events or ())
    direction = np.array([float(getattr(g, "direction", 0.0)) for g in events])
    terminal = np.array([bool(getattr(g, "terminal", False)) for g in events])
    t_events = [[] for _ in events]
    y_events = [[] for _ in events]
    term_idx = np.nonzero(terminal)[0]
    term_fns = [events[k] for k in term_idx]
    if sample_guards:
        # the terminal functions as one vector per point (crossings.guard_vector), the others one by one
        others = [g for g in events if not getattr(g, "terminal", False)]
        vector = guard_vector(term_fns)
        term_dir = direction[term_idx]
        for g in others:
            g(t0, y)
        g_old = vector(t0, y) if term_fns else None
    else:
        g_old = np.array([g(t0, y) for g in events]) if events else None
    ts, ys = ([t0], [y]) if t_eval is None else ([], [])
    t_eval_i = 0
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
    K = np.empty((7, n))
    status, message = None, ""
    if t == t_bound:
        status = 0
    n_steps, t_start = 0, t
    while status is None:
        # one accepted step (scipy's RungeKutta._step_impl)
        min_step = 10 * abs(math.nextafter(t, math.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                status, message = -1, "Required step size is less than spacing between numbers."
                break
            t_new = t + h_abs
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, 6):
                K[s] = fun(t + _C[s] * h, y + np.dot(K[:s].T, _A_ROWS[s]) * h)
            y_new = y + h * np.dot(K[:-1].T, B)
            f_new = np.asarray(fun(t + h, y_new), dtype=float)
            K[-1] = f_new
            nfev[0] += 6
            scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
            err = _rms(np.dot(K.T, E) * h / scale)
            if err < 1:
                factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err ** _EXPONENT)
                if rejected:
                    factor = min(1, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** _EXPONENT)
            rejected = True
        if status == -1:
            break
        n_steps += 1
        if n_steps % STALL_STEPS == 0:
            why = stalled(n_steps, t_start, t_new, t_bound, max_step=max_step)
            if why:
                status, message = -1, why
                break
        t_old, y_old = t, y
        t, y, f = t_new, y_new, f_new
        if t == t_bound:
            status = 0
        sol = None
        t_stop = t
        if events and sample_guards:
            for g in others:
                g(t, y)
            if term_fns:
                g_new = vector(t, y)
                sol = _Dense(t_old, t - t_old, K.T.dot(P), y_old)
                hit = first_crossing(term_fns, term_dir, t_old, g_old, t, g_new, sol, True, vector)
                if hit is not None:
                    k, t_stop = int(term_idx[hit[0]]), hit[1]
                    y = sol(t_stop)
                    t_events[k].append(t_stop)
                    y_events[k].append(y)
                    status = 1
                g_old = g_new
        elif events:
            g_new = np.array([g(t, y) for g in events])
            up = (g_old <= 0) & (g_new >= 0)
            down = (g_old >= 0) & (g_new <= 0)
            active = np.nonzero((up & (direction > 0)) | (down & (direction < 0))
                                | ((up | down) & (direction == 0)))[0]
            if active.size:
                sol = _Dense(t_old, t - t_old, K.T.dot(P), y_old)
                roots = np.array([brentq(lambda tt, g=events[k]: g(tt, sol(tt)), t_old, t,
                                         xtol=4 * _EPS, rtol=4 * _EPS) for k in active])
                if np.any(terminal[active]):
                    order = np.argsort(roots)
                    active, roots = active[order], roots[order]
                    first = int(np.nonzero(terminal[active])[0][0])
                    active, roots = active[:first + 1], roots[:first + 1]
                    status = 1
                for k, r in zip(active, roots):
                    t_events[k].append(r)
                    y_events[k].append(sol(r))
                if status == 1:
                    t_stop = roots[-1]
                    y = sol(t_stop)
            g_old = g_new
        if t_eval is None:
            ts.append(t_stop)
            ys.append(y)
        else:
            t_eval_i_new = np.searchsorted(t_eval, t_stop, side="right")
            if t_eval_i_new > t_eval_i:
                if sol is None:
                    sol = _Dense(t_old, t - t_old, K.T.dot(P), y_old)
                ts.append(t_eval[t_eval_i:t_eval_i_new])
                pts = sol(t_eval[t_eval_i:t_eval_i_new])
                if t_eval[t_eval_i_new - 1] == t_stop:
                    # an output point at the step's end is the step's state (the dense output there differs
                    # by round-off), so that output points do not change the run: a segment's last point
                    # starts the next
                    pts[:, -1] = y
                ys.append(pts)
                t_eval_i = t_eval_i_new
        if status == 1:
            t = t_stop
    if t_eval is None:
        T = np.array(ts)
        Y = np.vstack(ys).T if ys else np.zeros((n, 0))
    elif ts:
        T = np.hstack(ts)
        Y = np.hstack(ys)
    else:
        T, Y = np.zeros(0), np.zeros((n, 0))
    if status == 0:
        message = "The solver successfully reached the end of the integration interval."
    elif status == 1:
        message = "A termination event occurred."
    return SegmentResult(T, Y, [np.asarray(v) for v in t_events], [np.asarray(v) for v in y_events], status,
                         message, nfev[0])
