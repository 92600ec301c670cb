"""The event loop: integrate between events, locate them, switch modes, iterate, restart.

Time events (discontinuities in time such as a `Step`) are integration boundaries computed in advance.
State events come from the guards of components with modes: each guard is a zero-crossing function
compiled with the right-hand side. At an event the modes are re-decided at the same instant until they
settle (event iteration, capped); too many events in a tiny window raise `ChatteringError`.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..compiler.stages import LinearStage
from ..errors import ChatteringError, SimulationError
from .bdf import BDF
from .crossings import LazyDense, first_crossing, guard_vector
from .evaluator import time_event_times
from .compiled import _ProcessLocal, _canonical
from .initial import gauss_newton, observed_subset
from .jit import JitSegments, _is_bdf
from .modes import active_guards, decide, keeps, mode_history, relation_value, relation_values, rest_candidate
from .results import Event
from .segment import STALL_STEPS, SegmentResult, stalled

MAX_ITER = 20          # event iterations at one instant
BLOWUP = 1e12          # |state| / nominal beyond which a run is declared to blow up
#: RK45 segments in the compiled kernel toggle relations at their crossings inside the kernel, the event loop
#: then checks each toggle with its own decisions (`HybridRunner._take_toggles`); False: every crossing ends a
#: kernel call (the results are the same bit for bit, tests/core/test_kernel_toggles.py)
KERNEL_TOGGLES = True
#: the compiled kernels also pass the time stops inside (a time event where no mode or relation changes is
#: then no kernel call of its own); False: every time stop ends a kernel call (same results bit for bit)
KERNEL_TIME_STOPS = True
MAX_KERNEL_TOGGLES = 64          # toggles in one kernel call, at most
FEW_TOGGLED_RELATIONS = 64      # toggles x relations up to which `_toggled_relations` runs in Python floats
_NO_STOPS = np.zeros(0)
RECORD_TOGGLE_GUARDS = False     # the kernel keeps the guard arrays after each toggle (for tests)


@dataclass
class RunOutput:
    t: np.ndarray
    x: np.ndarray
    discrete: np.ndarray           # shape (n_discrete, n_points)
    t_mid: np.ndarray              # per point: middle of its integration segment
    events: list
    modes: dict
    nsteps: int
    n_segments: int
    success: bool
    message: str


def solver_options(method, cm, ev):
    """The solve_ivp method and its Jacobian options for a compiled model.

    "BDF" is acausal's own BDF (`acausal.simulate.bdf.BDF`: same NDF formulas and step control as scipy's, band/sparse
    Newton matrices), fed the compiled Jacobian as values on its pattern (through run-time solved blocks by
    the implicit function theorem), or grouped finite differences on that pattern when some derivative has
    no closed form. Other implicit methods get the Jacobian as a matrix (or its sparsity); an `OdeSolver`
    class passes through and is treated the same way.
    """
    from scipy.integrate import BDF as ScipyBDF, LSODA, Radau
    num = cm.numeric
    if method == "BDF":
        method = BDF
    if isinstance(method, type) and issubclass(method, BDF):
        if num.jac_rows is None:
            return method, {}
        pattern = (num.jac_rows, num.jac_cols)
        if num.jac_fun is not None:
            return method, {"jac_pattern": pattern, "jac_values": ev.jac_values}
        return method, {"jac_pattern": pattern}
    implicit = method in ("Radau", "LSODA") or (isinstance(method, type) and issubclass(method, (ScipyBDF, Radau, LSODA)))
    if not implicit:
        return method, {}
    if num.jac_fun is not None:
        return method, {"jac": ev.jac}
    if num.jac_rows is not None and num.n_states > 8 and not (method == "LSODA" or method is LSODA):
        from scipy import sparse
        return method, {"jac_sparsity": sparse.csc_matrix((np.ones(len(num.jac_rows)), (num.jac_rows, num.jac_cols)),
                                                          shape=(num.n_states, num.n_states))}
    return method, {}


def integrate(fun, t_span, y0, *, method, rtol, atol, max_step, events, t_eval, sample_guards=False, **options):
    """scipy.integrate.solve_ivp for the event loop's use: every event function with `terminal` set ends the
    run at its first crossing (located as solve_ivp does: brentq on the dense output, xtol = rtol = 4 eps);
    the others are called once at the start and once per step (a step counter, the progress bar).

    With `sample_guards` the terminal functions are also evaluated inside every step, and a crossing is
    reported just past it (acausal.simulate.crossings explains why). Each step costs one more evaluation of
    [x' | guards], more only where a guard bends towards 0.

    Returns an object with solve_ivp's fields t, y, status, message, t_events, y_events, nfev, njev, nlu."""
    from scipy.integrate._ivp.ivp import METHODS
    from types import SimpleNamespace
    t0, tf = map(float, t_span)
    solver_cls = METHODS.get(method, method) if isinstance(method, str) else method
    solver = solver_cls(fun, t0, np.asarray(y0, dtype=float), tf, rtol=rtol, atol=atol, max_step=max_step,
                        vectorized=False, **options)
    term = [i for i, e in enumerate(events) if getattr(e, "terminal", False)]
    others = [e for e in events if not getattr(e, "terminal", False)]      # called one by one
    tevents = [events[i] for i in term]
    direction = np.array([float(getattr(e, "direction", 0.0)) for e in tevents])
    vector = guard_vector(tevents)            # the terminal functions' values, one evaluation per point
    for e in others:
        e(t0, solver.y)
    g = vector(t0, solver.y) if tevents else None
    ts, ys = ([t0], [solver.y.copy()]) if t_eval is None else ([], [])
    t_eval_i = 0
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
    t_events = [[] for _ in events]
    y_events = [[] for _ in events]
    status, message = None, None
    n_steps = 0
    name = getattr(solver_cls, "__name__", str(method))
    while status is None:
        message = solver.step()
        if solver.status == "finished":
            status = 0
        elif solver.status == "failed":
            status = -1
            break
        n_steps += 1
        if n_steps % STALL_STEPS == 0:
            why = stalled(n_steps, t0, solver.t, tf, name, max_step)
            if why:
                status, message = -1, why
                break
        t_old, t, y = solver.t_old, solver.t, solver.y
        sol = None
        for e in others:
            e(t, y)
        if tevents:
            g_new = vector(t, y)
            sol = LazyDense(solver.dense_output)
            hit = first_crossing(tevents, direction, t_old, g, t, g_new, sol, sample_guards, vector)
            if hit is not None:
                k, t = term[hit[0]], hit[1]
                y = sol(t)
                t_events[k].append(t)
                y_events[k].append(y)
                status = 1
            g = g_new
        if t_eval is None:
            ts.append(t)
            ys.append(y.copy())
        else:
            t_eval_i_new = np.searchsorted(t_eval, t, side="right")
            step = t_eval[t_eval_i:t_eval_i_new]
            if step.size:
                if sol is None:
                    sol = LazyDense(solver.dense_output)
                ts.append(step)
                pts = np.array(sol(step), dtype=float)          # (states, points)
                if step[-1] == t and pts.ndim == 2:
                    pts[:, -1] = y           # a point at the step's end is its state (see segment.solve_segment)
                ys.append(pts)
                t_eval_i = t_eval_i_new
    if t_eval is None:
        T, Y = np.array(ts), np.vstack(ys).T
    elif ts:
        T, Y = np.hstack(ts), np.hstack(ys)
    else:
        T, Y = np.array([]), np.zeros((len(y0), 0))
    return SimpleNamespace(t=T, y=Y, status=status, message=message or "ok", success=status >= 0,
                           t_events=[np.asarray(v) for v in t_events],
                           y_events=[np.asarray(v) for v in y_events],
                           nfev=solver.nfev, njev=solver.njev, nlu=solver.nlu)


class _StepCounter:
    """An event function that never fires: solve_ivp calls it once at the start and once after every step."""

    terminal = False
    direction = 0.0

    def __init__(self):
        self.calls = 0

    def __call__(self, t, x):
        self.calls += 1
        return 1.0


def _vector_evaluator(full, guards, *, slots=None, v0s=None, zeros=None):
    """values(t, x) -> array: the values of `guards` (with attributes `slot`, `v0`, `zero`, as
    `HybridRunner._guard_functions` makes them; or given as the arrays `slots`, `v0s`, `zeros`) from one call of
    full(t, x): full[slot] - v0, and `zero` where that is exactly 0 — each guard's own arithmetic, element by
    element (IEEE subtraction of the same two doubles; a zero offset is not subtracted, which changes no
    value: v - 0.0 == v)."""
    if guards is not None:
        slots = np.array([g.slot for g in guards], dtype=np.intp)
        v0s = np.array([g.v0 for g in guards], dtype=float)
        zeros = np.array([g.zero for g in guards], dtype=float)
    offset = bool(np.any(v0s != 0.0))

    def values(t, x):
        v = full(t, x)[slots]
        if offset:
            v -= v0s
        z = v == 0.0
        if z.any():
            v[z] = zeros[z]
        return v
    values.size = len(slots)
    values.slots, values.v0s, values.zeros = slots, v0s, zeros
    return values


def _canonical_expr(e):
    """`e` rebuilt with the terms of every sum and product in the canonical order of the CasADi conversion
    (`compiled._canonical`: by hash), so that it evaluates in the same order (and to the same round-off)
    whichever way it was built: symengine's own order of the terms reverses on every pickle round trip, so a
    re-initialisation such as E_impact = pre(E_impact) + m v^2 / 2 would otherwise differ in its last bits
    between a model just compiled and the same model from the cache. A node that cannot be rebuilt from its
    arguments is kept as it is."""
    if not e.args:
        return e
    args = [_canonical_expr(a) for a in e.args]
    if type(e).__name__ in ("Add", "Mul"):
        args = _canonical(args)
    try:
        return e.func(*args)
    except (TypeError, ValueError, RuntimeError):
        return e


def _fired_index(sol):
    """The index of the event function that ended a segment (the compiled segments say it; else the first
    with an event instant), None if none."""
    k = getattr(sol, "fired_index", None)
    if k is None:
        k = next((i for i, tt in enumerate(sol.t_events) if len(tt)), None)
    return k


_Questions = dict        # the event iteration's memo of the questions components answered "no change" to


def _abs_max_1(a) -> float:
    """max(1.0, float(np.max(np.abs(a)))) of a non-empty array, in Python floats for a few values (1.0 where a
    value is not a number, as numpy's maximum then is)."""
    if len(a) > 32:
        return max(1.0, float(np.max(np.abs(a))))
    m = 1.0
    for v in a.tolist():
        v = abs(v)
        if v > m:
            m = v
        elif v != v:
            return 1.0
    return m


def _computed_entries(h, params) -> tuple:
    """Positions, among the guards and probes of the component of `h` (a HybridSpec), of the values computed
    from the model's variables: every guard, and the probes that are not given by parameters alone
    (`params`: the model's parameter names). A probe such as a clutch's fn_scale = fn_max or a one-way
    clutch's w_small says how large a value may get, not how large the values are that a guard is computed
    from, so it is no measure of a guard's round-off (`HybridRunner._band`)."""
    n_g = len(h.guards)
    return tuple(range(n_g)) + tuple(
        n_g + i for i, (_, e) in enumerate(h.probes)
        if any(s_.name not in params for s_ in e.free_symbols))


def all_finite(a) -> bool:
    """np.isfinite(a).all() of a 1-d float array; for a few values from their sum in Python floats (finite
    only where every value is; where it is not, or overflows, the element-wise test decides)."""
    return (len(a) <= 64 and math.isfinite(sum(a.tolist()))) or bool(np.isfinite(a).all())


def _same(a, b) -> bool:
    """np.array_equal for two float arrays: same shape and every element equal (NaN differs from itself).
    A few values are compared as Python floats (numpy's reduction costs microseconds on arrays of a few
    elements; `tolist` makes new float objects, so a NaN is never identical to itself and compares unequal,
    as in numpy)."""
    if a.shape != b.shape:
        return False
    if a.ndim == 1 and a.size <= 64:
        return a.tolist() == b.tolist()
    return bool((a == b).all())


class _Guard:
    """One terminal event function of a segment: g(t, x) = full(t, x)[slot] - v0, or `zero` where that is
    exactly 0 (a guard resting at 0 has not crossed it). `h`, `j`: the component index and guard number, or
    "rel" and the relation number; `values`, `pos`: the shared evaluator of the segment's guards and the
    position in it (see `HybridRunner._guard_functions`)."""

    __slots__ = ("_full", "slot", "v0", "zero", "direction", "h", "j", "values", "pos")
    terminal = True

    def __init__(self, full, slot, v0, zero, direction, h, j, values, pos):
        self._full, self.slot, self.v0, self.zero, self.direction = full, slot, v0, zero, direction
        self.h, self.j, self.values, self.pos = h, j, values, pos

    def __call__(self, t, x):
        v = self._full(t, x)[self.slot] - self.v0
        return v if v != 0.0 else self.zero


class _GuardSet:
    """The terminal event functions of one segment (`HybridRunner._guard_functions`), followed by any
    non-terminal ones (`others`: step counters, the progress probe). A sequence of event functions for the
    Python solvers, whose `_Guard` objects are built only when one is asked for; and the same guards as the
    arrays `arrays` = (slots, v0s, zeros, directions), int64 / float64, which the compiled segment kernels
    read directly (`jit.JitSegments`). `h`, `j`: each guard's component index and guard number (or "rel"
    and the relation number); `values`: their shared evaluator (`_vector_evaluator`), given, or built by
    `make_values()` when first asked for (the compiled kernels never ask)."""

    __slots__ = ("_full", "arrays", "h", "j", "_values", "_make_values", "others", "_n", "_items", "toggle")

    def __init__(self, full, arrays, h, j, values, others=(), make_values=None, toggle=None):
        self._full, self.arrays, self.h, self.j = full, arrays, h, j
        self._values, self._make_values = values, make_values
        self.toggle = toggle             # what the compiled kernel needs to toggle relations (`jit._kernel`)
        self.others = list(others)
        self._n = len(arrays[0])
        self._items = None

    @property
    def values(self):
        if self._values is None and self._make_values is not None:
            self._values = self._make_values()
        return self._values

    @property
    def n_terminal(self) -> int:
        return self._n

    def _guard(self, i):
        k, v0, z, dr = (a[i] for a in self.arrays)
        return _Guard(self._full, int(k), float(v0), float(z), float(dr), self.h[i], self.j[i], self.values, i)

    def _list(self):
        if self._items is None:
            self._items = [self._guard(i) for i in range(self._n)] + self.others
        return self._items

    def __len__(self):
        return self._n + len(self.others)

    def __iter__(self):
        return iter(self._list())

    def __getitem__(self, i):
        if self._items is None and isinstance(i, int) and 0 <= i < self._n:
            return self._guard(i)
        return self._list()[i]

    def __add__(self, more):
        """The same guards (the same objects, where they were built) with the event functions `more`
        appended to `others`."""
        out = _GuardSet(self._full, self.arrays, self.h, self.j, self._values, self.others + list(more),
                        make_values=self._make_values)          # (no kernel toggles with other event functions)
        if self._items is not None:
            out._items = self._items[:self._n] + out.others
        return out


class HybridRunner:
    """Runs one simulation of a compiled model (see simulate.simulate)."""

    segment_solver = None       # a solve_ivp stand-in for the segments (simulation sets it), else solve_ivp

    def __init__(self, cm, ev, p, *, method, rtol, atol, max_step, t_eval, max_events, chatter_window,
                 chatter_count, progress=False):
        self.cm, self.ev, self.p = cm, ev, p
        self.method, self.rtol, self.atol, self.max_step = method, rtol, atol, max_step
        self.t_eval = t_eval
        self.max_events = max_events
        self.chatter_window, self.chatter_count = chatter_window, chatter_count
        self.hybrid = list(cm.runtime.hybrid)
        self.n = cm.numeric.n_states
        num = cm.numeric
        self.n_rel = num.n_relations
        layout = cm._memo.get("runner_layout")
        if layout is None:
            ngs = [len(h.guard_expressions()) for h in self.hybrid]     # guards and probes per component
            offsets = [sum(ngs[:i]) for i in range(len(ngs))]
            params = set(num.param_names)
            computed = tuple(_computed_entries(h, params) for h in self.hybrid)
            rel_slots = list(range(len(num.discrete_names) - self.n_rel, len(num.discrete_names)))
            nom = np.asarray(cm.runtime.state_nominal, dtype=float)
            layout = cm._memo["runner_layout"] = (
                tuple(ngs), tuple(offsets), sum(ngs), tuple(rel_slots),
                [list(num.discrete_names).index(h.mode_var) for h in self.hybrid],
                all(isinstance(s_, LinearStage) for s_ in num.stages), np.where(nom > 0, nom, 1.0), computed)
        ngs, offsets, self.n_guards, rel_slots, mode_k, direct, scale, self._computed = layout
        self._ng, self.guard_offsets = list(ngs), list(offsets)
        self.rel_offset = self.n + num.n_guards                     # in the full output vector
        self.rel_slots = list(rel_slots)
        self._rel_slots = np.asarray(self.rel_slots, dtype=np.intp)
        self._gscale = np.zeros(self.n_rel)        # largest |guard| seen, per relation (its round-off scale)
        self.progress = progress
        self.solver_njev = 0       # Jacobian evaluations (analytic or finite differences) and LU factorisations
        self.solver_nlu = 0
        self._has_time_conditions = bool(cm.numeric.time_events or cm.runtime.time_events)
        self._settled = None             # the event iteration's last evaluation, where it is still valid
        self._mode_k = list(mode_k)
        self._direct_stages = direct
        self.scale = scale                          # (read only)
        self._scale_list = None

    # -- discrete state --------------------------------------------------------------------------------
    def _relations(self, full, d, skip=None):
        """Relation values from the signs of their guards (`modes.relation_values`, all at once), the largest
        |guard| seen per relation updated first (the relation `skip` keeps its value and its scale)."""
        num = self.ev.num
        new = d.copy()
        slots = self._rel_slots
        g = full[self.rel_offset:self.rel_offset + self.n_rel]
        if self.n_rel <= 16:
            return self._relations_few(g, d, new, skip, num)
        a = np.abs(g)
        scale = np.asarray(self._gscale, dtype=float)
        grown = np.where(a > scale, a, scale)          # max(scale, |g|) as Python's max takes it (NaN: scale)
        if skip is not None:
            grown[skip] = scale[skip]
        self._gscale = grown
        strict = num.relation_strict if self._init else False      # only the start reads it
        vals = relation_values(g, d[slots], strict, initial=self._init, scale=grown)
        if skip is not None:
            vals[skip] = d[slots[skip]]
        new[slots] = vals
        return new

    def _relations_few(self, g, d, new, skip, num):
        """`_relations` in Python floats, for the few relations most models have (numpy's elementwise calls
        cost microseconds each on arrays of a few elements): `modes.relation_value` element by element, the
        comparisons the array path makes (NaN included)."""
        g = g.tolist()
        scale = self._gscale.tolist() if isinstance(self._gscale, np.ndarray) else self._gscale    # (read only)
        grown = [a if a > s_ else s_ for a, s_ in zip(map(abs, g), scale)]      # NaN: the old scale
        if skip is not None:
            grown[skip] = scale[skip]
        self._gscale = grown                # (a list: its readers take either form)
        slots = self.rel_slots
        init = self._init
        strict = num.relation_strict if init else None
        for i, (gi, si) in enumerate(zip(g, grown)):
            cur = float(d[slots[i]])
            new[slots[i]] = cur if i == skip else relation_value(gi, cur, init and strict[i], initial=init,
                                                                   scale=si)
        return new

    def _decide(self, t, x, d, initial: bool, fired=None, history=None):
        """Event iteration at one instant, then the mixed-system candidate of the elements at rest.

        The iteration re-decides every component's mode until none changes (`_iterate`). After it, every
        component that is still in its mode from before the instant and is at rest in it (a friction element
        sliding at zero speed at its torque limit, held by another element) offers its rest mode
        (`rest_mode`, stuck): all of them at once. If the iteration started there settles on other modes and
        the elements that took their rest mode hold in it (`_holds`), that combination is taken; otherwise
        the first result (docs/modes_and_events.md, "Coupled friction elements"). `history`: {component index:
        guard numbers} of the guards that have fired at this time (`_event_instant`), in both iterations.

        Returns (discrete values, state after re-initialisations, events)."""
        d0 = d
        d, x, changes = self._iterate(t, x, d, initial, fired, history)
        if initial or not self.hybrid:
            return d, x, changes
        names = list(self.ev.num.discrete_names)
        self.ev.set_discrete(d)
        # the iteration's last evaluation is at this (t, x) in these modes (`_iterate` keeps it only then)
        full = self._settled if self._settled is not None else self.ev.full(t, x)
        guards = full[self.n:]
        cand, offered = d.copy(), []
        for h, off, ng, k in zip(self.hybrid, self.guard_offsets, self._ng, self._mode_k):
            if d[k] != d0[k]:
                continue                       # it switched at this instant: its own decision stands
            new = rest_candidate(h, guards[off:off + ng], d, names, k)
            if new is not None:
                cand[k] = h.labels.index(new)
                offered.append(Event(t, h.component, h.labels[int(round(d[k]))], new, "at rest"))
        if not offered:
            return d, x, changes
        try:
            d2, x2, ch2 = self._iterate(t, x, cand, False, None, history)
        except (ChatteringError, SimulationError):
            self.ev.set_discrete(d)
            return d, x, changes
        try:
            holds = self._holds(t, x2, d2, offered, names)
        except SimulationError:
            holds = False
        if np.array_equal(d2, d) or not holds:
            self.ev.set_discrete(d)
            return d, x, changes
        return d2, x2, changes + offered + ch2

    def _holds(self, t, x, d, offered, names):
        """Whether the elements that took their rest mode stay in it: each of their active guards is inside
        (below 0 beyond round-off) or, on its switching surface, moving inside over the next instant (a
        stuck element at exactly its capacity holds only when its share is falling)."""
        comps = {e.component for e in offered}
        self.ev.set_discrete(d)
        f0 = self.ev.full(t, x)
        h = 1e-7 * max(1.0, abs(t))
        f1 = self.ev.full(t + h, x + h * f0[:self.n])
        for hi, (hs, off) in enumerate(zip(self.hybrid, self.guard_offsets)):
            if hs.component not in comps:
                continue
            k = names.index(hs.mode_var)
            if hs.labels[int(round(d[k]))] not in {e.to_mode for e in offered if e.component == hs.component}:
                continue
            ng = len(hs.guard_expressions())
            g0, g1 = f0[self.n + off:self.n + off + ng], f1[self.n + off:self.n + off + ng]
            scale = _abs_max_1(g0)
            for j, active in enumerate(active_guards(hs, d, names)):
                if active and g0[j] > -1e-9 * scale and not g1[j] < g0[j]:
                    return False
        return True

    def _iterate(self, t, x, d, initial: bool, fired=None, history=None):
        """Event iteration at one instant: re-decide every component's mode until none changes.

        `fired`: the guard that ended the segment; `history`: {component index: guard numbers} of the guards
        that have fired at this time, this one included (`ModeValues.fired_at_t`).

        Returns (discrete values, state after re-initialisations, events)."""
        changes = []
        names = list(self.ev.num.discrete_names)
        x = x.copy()
        self._init = initial
        self._settled = None
        skip = None
        toggled = set()                  # relations that changed during the iteration (for the error message)
        moved = set()                    # components whose mode changed in this iteration
        d_start = d.copy()
        if fired is not None and fired[0] == "rel":
            d = d.copy()
            d[self.rel_slots[fired[1]]] = 1.0 - d[self.rel_slots[fired[1]]]     # the crossing relation toggles
            skip = fired[1]
            fired = None
        visited = {}                     # combination -> solves (True), fails (False), offered as "candidate"
        fresh = {d.tobytes()} if initial else set()     # the default start modes: nobody decided on them
        forced = set()                   # components moved off a combination that does not solve
        # a component that kept its mode in an iteration keeps it again when it is asked the same question:
        # the same mode, guard and probe values, fired guard and start flag (`decide` and the component's
        # own decide() are functions of these), so it is not asked again; component -> that question
        kept = _Questions()
        for it in range(MAX_ITER):
            d, full, switched = self._solvable(t, x, d, visited, names, fresh)
            changes.extend(switched)
            forced.update(e.component for e in switched)
            guards = full[self.n:]
            new_d = self._relations(full, d, skip if it == 0 else None) if self.n_rel else d.copy()
            reinits = {}
            for hi, (h, off, ng, k) in enumerate(zip(self.hybrid, self.guard_offsets, self._ng, self._mode_k)):
                vals = guards[off:off + ng]
                # the guard that fired speaks for its component for the whole iteration, unless the component
                # has come back to the mode it fired in (then its other conditions sent it back: they decide)
                back = hi in moved and d[k] == d_start[k]
                f = fired[1] if (fired is not None and fired[0] == hi and not back) else None
                init = initial and h.component not in forced       # its start mode was not solvable
                # (`first` matters only for a fired guard's self-transition)
                question = (d[k], vals.tobytes(), f, init, it == 0 if f is not None else None)
                if kept.get(hi) == question:
                    continue
                decided = decide(h, t, vals, d, new_d, init, names, f, first=it == 0, k=k,
                                 history=history.get(hi, ()) if history else ())
                if not decided:
                    kept[hi] = question
                    continue
                kept.pop(hi, None)
                for event, reinit in decided:
                    changes.append(event)
                    reinits.update(reinit)
                    if event.from_mode != event.to_mode:
                        moved.add(hi)
            if reinits and visited.get(new_d.tobytes(), True) is not False:     # not into one that fails
                try:
                    x, new_d = self._reinit(t, x, new_d, reinits)
                except SimulationError as exc:
                    if not getattr(exc, "unknowns", None):
                        raise
                    visited[new_d.tobytes()] = False    # the next iteration moves on to a candidate
            if _same(new_d, d):
                # the evaluation of this last iteration is the one at (t, x) in modes d where nothing was
                # re-initialised and the stages are direct solves (a Newton block starts from the last
                # solution, so another evaluation could differ by its tolerance)
                self._settled = full if not reinits and getattr(self, "_direct_stages", False) else None
                if self._settled is not None:       # where it was taken: the next segment's start can use it
                    self._settled_key = (t, float(self.ev.W[1]), x.tobytes(), d.tobytes())
                return d, x, changes
            if self.n_rel:
                if self.n_rel <= 16:
                    toggled.update(i for i, s_ in enumerate(self.rel_slots) if new_d[s_] != d[s_])
                else:
                    toggled.update(np.flatnonzero(new_d[self._rel_slots] != d[self._rel_slots]).tolist())
            d = new_d
            initial = False
        comps = sorted({c.component for c in changes[-2 * len(self.hybrid):]})
        found = self._consistent_combination(t, x, d_start, {e.component for e in changes}, names)
        if found is not None:
            d, x, events = found
            return d, x, changes + events
        raise ChatteringError(f"Event iteration at t = {t:.9g} s did not settle after {MAX_ITER} iterations",
                              hint="switching back and forth: " + ", ".join(
                                  [f"{c} ({' -> '.join(e.to_mode for e in changes if e.component == c)})"
                                   for c in comps]
                                  + [f"relation {self.ev.num.relation_texts[k]}" for k in sorted(toggled)]), t=t)

    def _consistent_combination(self, t, x, d_start, comps, names, limit=256):
        """When the event iteration does not settle (it changes one element at a time, and each change makes
        another element's mode inconsistent), the mixed system is solved as a whole: every combination of
        the modes of the elements that switched, the relations on continuous variables settled in each (their
        values from their guards' signs), is evaluated, and the first in which every one of these elements
        keeps its mode (`modes.keeps`) is taken. Order: fewest mode changes from the modes before the
        instant, then model order and declaration order. Returns (discrete values, state, events) or None."""
        import itertools
        hs = [(h, off) for h, off in zip(self.hybrid, self.guard_offsets) if h.component in comps]
        if not hs:
            return None
        ks = [names.index(h.mode_var) for h, _ in hs]
        combos = list(itertools.product(*[range(len(h.labels)) for h, _ in hs]))
        if len(combos) > limit:
            return None
        combos.sort(key=lambda c: sum(int(j != int(round(d_start[k]))) for j, k in zip(c, ks)))
        self._init = False
        for combo in combos:
            cand = d_start.copy()
            reinits = {}
            for (h, _), k, j in zip(hs, ks, combo):
                m = int(round(d_start[k]))
                cand[k] = j
                for a, b, g, r, n in h.transitions:
                    if a == m and b == j:
                        reinits.update(r)
                        break
            xc = x.copy()
            try:
                if reinits:
                    xc, cand = self._reinit(t, xc, cand, reinits)
                full = None
                for _ in range(2 * self.n_rel + 2):          # settle the relations in this combination
                    self.ev.set_discrete(cand)
                    full = self._evaluate_finite(t, xc)
                    new = self._relations(full, cand) if self.n_rel else cand
                    if np.array_equal(new, cand):
                        break
                    cand = new
                else:
                    continue
            except SimulationError:
                continue
            guards = full[self.n:]
            if all(keeps(h, guards[off:off + len(h.guard_expressions())], h.labels[j])
                   for (h, off), j in zip(hs, combo)):
                events = [Event(t, h.component, h.labels[int(round(d_start[k]))], h.labels[j], "mixed system")
                          for (h, _), k, j in zip(hs, ks, combo) if j != int(round(d_start[k]))]
                return cand, xc, events
        self.ev.set_discrete(d_start)
        return None

    def _solvable(self, t, x, d, visited, names, fresh=frozenset()):
        """Evaluate the combination `d`; when its algebraic loop is singular and contradictory (an element
        stuck against a prescribed motion cannot stay stuck) the next candidate: of the components whose
        unknowns are in that loop, in model order, each other mode in declaration order, the first combination
        not yet visited at this instant that solves. Returns (combination, evaluation, events)."""
        self.ev.set_discrete(d)
        try:
            full = self._evaluate_finite(t, x)
            visited.setdefault(d.tobytes(), True)
            return d, full, []
        except SimulationError as exc:
            unknowns = getattr(exc, "unknowns", None)
            if not unknowns:
                raise
            visited[d.tobytes()] = False
            failure = exc
        # The candidates: of the components in the failing loop, in model order, each other mode in
        # declaration order; those not evaluated at this instant before those that solved but were left (the
        # element decided to move on from them; `fresh` combinations, such as the default start modes, count
        # as not evaluated). A candidate that fails in turn adds its own loop's components (breadth first:
        # a clutch and a lossy gear both stuck against a speed source). The first candidate in which its
        # component would stay (`modes.keeps`: a gear held by a speed source at w = 0 slides in the direction
        # of the prescribed acceleration) is taken, else the first that solves.
        first, queue, budget = None, [(d, unknowns)], 64
        while queue and budget > 0:
            base, unk = queue.pop(0)
            for untried in (True, False):
                for h, off in zip(self.hybrid, self.guard_offsets):
                    if not any(u.startswith(h.component + ".") for u in unk):
                        continue
                    k = names.index(h.mode_var)
                    for j, label in enumerate(h.labels):
                        cand = base.copy()
                        cand[k] = j
                        key = cand.tobytes()
                        seen = visited.get(key)
                        if seen in (False, "candidate") or (untried and seen is not None and key not in fresh) \
                                or (not untried and (seen is None or key in fresh)) or budget <= 0:
                            continue          # fails, offered already, or not in this round
                        budget -= 1
                        self.ev.set_discrete(cand)
                        try:
                            full = self._evaluate_finite(t, x)
                        except SimulationError as exc:
                            visited[key] = False
                            if getattr(exc, "unknowns", None):
                                queue.append((cand, exc.unknowns))
                            continue
                        from_mode = h.labels[int(round(d[k]))]
                        event = Event(t, h.component, from_mode, label, "inconsistent loop")
                        changed = [Event(t, hh.component, hh.labels[int(round(d[kk]))],
                                         hh.labels[int(round(cand[kk]))], "inconsistent loop")
                                   for hh in self.hybrid for kk in [names.index(hh.mode_var)]
                                   if cand[kk] != d[kk]] or [event]
                        g = full[self.n + off:self.n + off + len(h.guard_expressions())]
                        if keeps(h, g, label):
                            visited[key] = "candidate"
                            return cand, full, changed
                        if first is None:
                            first = (cand, full, changed)
        if first is not None:
            visited[first[0].tobytes()] = "candidate"
            self.ev.set_discrete(first[0])
            return first[0], first[1], first[2]
        raise failure

    def _evaluate_finite(self, t, x):
        """[x' | guards] at (t, x) in the modes set; a SimulationError naming the components whose guards
        or probes are not finite (a stuck element against a prescribed motion: its constraint torque is a
        division by zero where the loop has no tear to be singular in) is a combination that does not solve."""
        full = self.ev.full(t, x)
        if all_finite(full):
            return full
        g = full[self.n:]
        bad = [h.component for h, off in zip(self.hybrid, self.guard_offsets)
               if not np.isfinite(g[off:off + len(h.guard_expressions())]).all()]
        if not bad:
            return full
        exc = SimulationError(f"Non-finite guards or probes of {', '.join(bad)} at t = {t:.9g} s", t=t)
        exc.unknowns = [f"{c}.guards" for c in bad]
        raise exc

    def _reinit(self, t, x, d, reinits):
        """Set variables at a transition: a state directly; any other variable by the least change of the
        states that satisfies it (Gauss-Newton on the observed equations)."""
        num = self.ev.num
        names = self.cm._memo.get("reinit_names")
        if names is None:
            names = self.cm._memo["reinit_names"] = ({n: i for i, n in enumerate(num.state_names)},
                                                     {n: i for i, n in enumerate(num.discrete_names)})
        index, dindex = names
        self.ev.set_discrete(d)
        # every value is computed from the values before the event (pre), then all are applied
        values = {name: self._value_of(t, x, d, expr) for name, expr in reinits.items()}
        d = d.copy()
        targets = {}
        for name, val in values.items():
            if name in index:
                x[index[name]] = val
            elif name in dindex:
                d[dindex[name]] = val             # a discrete variable, held until the next event
            else:
                targets[name] = val
        if not targets:
            return x, d
        names = list(targets)
        goal = np.array([targets[n] for n in names])
        obs = observed_subset(self.cm, names)
        tm = np.array([self.ev.W[1]])

        def g(X):                                  # X: (n_states, n_cols)
            Wm = self.ev.work_matrix(np.full(X.shape[1], t), X.T, np.repeat(d[:, None], X.shape[1], 1),
                                     np.full(X.shape[1], tm[0]))
            with np.errstate(divide="ignore", invalid="ignore"):     # other observed values of a mode
                o = obs(Wm, None)                                   # that does not solve may be inf
            return np.array([np.broadcast_to(o[n], (X.shape[1],)) for n in names]) - goal[:, None]

        # to the round-off of the states (8 eps of the largest, a few terms' worth), and never to more than the
        # absolute 1e-13: a slip speed set to 0 at a stick that is the difference of two states of 6e-4 rad/s
        # was left at 5.7e-15 rad/s by |r| <= 1e-13 alone, and the stuck element crept under its constraint
        # torque (a loss power tau * w_rel of the wrong sign); at speeds of 100 rad/s 1e-13 is their round-off
        tol = min(1e-13, 8 * np.finfo(float).eps * max(float(np.max(np.abs(x), initial=0.0)),
                                                        float(np.max(np.abs(goal)))))
        x = gauss_newton(g, x, goal, max_iter=8, tol=tol)
        return x, d

    def _value_of(self, t, x, d, expr) -> float:
        """The value of the re-initialisation expression `expr` at (t, x) in modes d, from the values there."""
        numbers = self.cm._memo.get("reinit_numbers")
        if numbers is None:
            numbers = self.cm._memo["reinit_numbers"] = {}      # a number's value: float(expr) once
        v = numbers.get(expr)
        if v is not None:
            return v
        if expr.is_Number:
            v = numbers[expr] = float(expr)
            return v
        import symengine as se
        Wm = self.ev.work_matrix(np.array([t]), x[None, :], d[:, None], np.array([self.ev.W[1]]))
        # compiled, not substituted: symengine leaves sign(atan2(number, number)) unevaluated, and it
        # evaluates x / |x| as x * |x|^-1, which is not exactly +-1
        memo = self.cm._memo.setdefault("reinit_functions", {})     # expression -> (symbols, function)
        fn = memo.get(expr)
        if fn is None:
            syms = sorted(expr.free_symbols, key=lambda s_: s_.name)
            fn = memo[expr] = (syms, se.Lambdify(syms or [se.Symbol("_")], [_canonical_expr(expr)],
                                                 backend="lambda"))
        syms, f = fn
        with np.errstate(divide="ignore", invalid="ignore"):
            obs = observed_subset(self.cm, [s_.name for s_ in syms])(Wm, None)
        args = [float(np.asarray(obs[s_.name]).ravel()[0]) for s_ in syms] or [0.0]
        return float(np.asarray(f(args)).ravel()[0])

    # -- main loop -------------------------------------------------------------------------------------
    def run(self, t0, t1, x):
        """Integrate from t0 to t1 from state x: segments between events, event iterations at their ends."""
        ev = self.ev
        d = np.array(ev.W[ev.ds], dtype=float)
        self._events, self._recent, self._stalls, self._last_stall_t = [], [], 0, None
        self._moved = set()                           # components whose mode changed at the last event instant
        self._history, self._history_t = {}, None     # guards that fired at the last event time (`_event_instant`)
        # times, states (points x states), discrete values (runs: rows of values and how many points hold
        # each), segment midpoints, one piece per record
        # (the discrete values: their rows and how many points hold each; the segment midpoints: the same)
        self._out = ([], [], ([], []), ([], []))
        self._nsteps = self._nseg = 0
        if self.hybrid or self.n_rel:
            d, x, _ = self._decide(t0, x, d, True)      # the start modes (recorded in res.modes, not as events)
        stops = list(time_event_times(self.cm, self.p, t0, t1)) + [t1]
        self._later = self._later_memo = None
        solver = solver_options(self.method, self.cm, ev) + (ev.rhs_function(),)
        t, stop_i = t0, 0
        while t < t1:
            while stop_i < len(stops) and stops[stop_i] <= t:
                stop_i += 1
            seg_end = stops[stop_i] if stop_i < len(stops) else t1
            if self._later is None or len(self._later) != len(stops) - stop_i - 1:
                self._later = stops[stop_i + 1:]      # the time stops after it (`_later_stops`)
                self._seg_end = seg_end
            t, x, d, fired, tmid = self._segment(t, seg_end, x, d, solver, t0, t1)
            if t >= t1:
                break
            if self.hybrid or self.n_rel:              # an event instant: re-decide modes
                d, x = self._event_instant(t, x, d, fired, tmid, stops, t1)
        if self.progress:
            sys.stderr.write("\n")
        return self._assemble(t0, x, d)

    def _segment(self, t, seg_end, x, d, solver, t0, t1):
        """Integrate one segment (no time event inside) until its end or a guard crossing; record its points.
        Relations the compiled kernel toggled inside the segment, and the time stops after seg_end it passed
        (`_kernel_toggles`), are events of their own, checked and recorded here (`_take_toggles`); the
        segment's last part then starts at the last of them.

        Returns (time reached, state there, discrete values of the last part, the guard that fired or None,
        the last part's time midpoint)."""
        method, opts, rhs = solver
        ev = self.ev
        ev.set_discrete(d)
        tmid = 0.5 * (t + seg_end)
        ev.set_time_mid(tmid)
        te = None
        if self.t_eval is not None:
            # the segment end is always an output point: the state there starts the next segment
            te = np.union1d(self.t_eval[(self.t_eval >= t) & (self.t_eval <= seg_end)], [seg_end])
        hold = None
        for attempt in (0, 1):
            gfuns = self._guard_functions(d, t, x) if hold is None else self._guard_functions(d, t, x, hold=hold)
            if self.progress:
                gfuns = gfuns + [self._progress_probe(t0, t1)]
            counter = None
            if te is not None:
                counter = _StepCounter()           # with output points, len(sol.t) does not count steps
                gfuns = gfuns + [counter]
            sample = gfuns.n_terminal > 0          # every step is also sampled inside (acausal.simulate.crossings)
            sol = (self.segment_solver or integrate)(rhs, (t, seg_end), x, method=method, rtol=self.rtol,
                                                     atol=self.atol, max_step=self.max_step, events=gfuns,
                                                     t_eval=te, sample_guards=sample, **opts)
            self._nseg += 1
            toggles = getattr(sol, "toggles", None)
            if toggles is not None and len(toggles[0]):
                sol, d, tmid, taken = self._take_toggles(sol, toggles, gfuns, d, tmid, seg_end)
                if taken:
                    break          # the last part starts at a relation event: no component has just moved
            # a guard that crossed inside its round-off band: the segment again, with it measured from the edge
            hold = self._spurious_crossing(sol, gfuns, d, t, x) if attempt == 0 and sol.status == 1 else None
            if hold is None:
                break
        if sol.status == 0 and gfuns.toggle is not None and len(gfuns.toggle[6]) and len(sol.t):
            t_end = float(sol.t[-1])
            if t_end < float(gfuns.toggle[6][-1]):     # a kernel call passing time stops ended at one
                self.segment_solver.refuse(t_end)
        self.solver_njev += int(getattr(sol, "njev", 0) or 0)
        self.solver_nlu += int(getattr(sol, "nlu", 0) or 0)
        if not isinstance(sol.y, np.ndarray) or sol.y.ndim != 2:      # no output point in this segment
            sol.y = np.zeros((len(x), 0))
            sol.t = np.zeros(0)
        self._nsteps += max(len(sol.t) - 1, 0) if counter is None else max(counter.calls - 1, 0)
        if sol.status == -1:
            raise self._failure(sol, d)
        xl = sol.y[:, -1] if sol.y.size else x
        # not finite (the largest scaled magnitude is then NaN or inf), or beyond the blow-up bound
        if len(xl) and not self._bounded(xl):
            raise self._blowup(float(sol.t[-1]), xl)
        ts, xs = sol.t, sol.y.T
        fired = None
        if sol.status == 1:
            # terminal event: the crossing point
            k_ev = _fired_index(sol)
            t_hit = float(sol.t_events[k_ev][0])
            fired = (gfuns.h[k_ev], gfuns.j[k_ev])
            if te is not None:
                keep = ts < t_hit
                ts, xs = ts[keep], xs[keep]
            n_pts = len(ts)                # (the crossing point appended: the same values as a concatenation)
            ts_, xs_ = np.empty(n_pts + 1), np.empty((n_pts + 1, len(x)))
            ts_[:n_pts], ts_[n_pts] = ts, t_hit
            xs_[:n_pts], xs_[n_pts] = xs, sol.y_events[k_ev][0]
            ts, xs = ts_, xs_
        self._record(ts, xs, d, tmid)
        t, x = float(ts[-1]), xs[-1].copy()
        if self.progress:
            self._draw_progress(t, t0, t1)
        return t, x, d, fired, tmid

    def _take_toggles(self, sol, toggles, gfuns, d, tmid, seg_end):
        """The toggles the compiled kernel made inside a segment (`jit.JitSegments._kernel`, `_bdf_kernel`):
        relation crossings and time stops, taken in order as the event loop would have taken the events: each
        is kept when this instant's event iteration would have done nothing but toggle that relation (at a
        time stop: nothing at all), decided on the kernel's evaluation after the toggle with the event loop's
        own rules: the relation values from their guards' signs with the round-off scale (`_relations`, for
        all toggles at once: `_toggled_relations`), every component's `decide` and `rest_candidate`
        (`_only_toggles`), as the first iteration of `_iterate` and `_decide` run them; then the blow-up check
        at the crossing, the records of the part before it and of the event point (a time stop where nothing
        changes records none: the next part starts there, as the next segment would), and the chatter check,
        as `_segment` and `_event_instant` make them. At the first toggle it would not have made, the kernel's
        run after that toggle is dropped and the crossing or time stop ends the segment (the ordinary event
        iteration takes it).

        Returns (the last part as a segment result, its discrete values, its time midpoint, toggles kept)."""
        rows, rels, times, states, fulls, nfevs, samples, _, mids, counts, runner = toggles
        names = list(self.ev.num.discrete_names)
        t_all, y_all = sol.t, sol.y
        n_tog = len(rows)
        rels = rels.astype(np.intp)
        after, scales, rel_ok = self._toggled_relations(d, rels, fulls)
        D = np.repeat(d[None, :], n_tog + 1, axis=0)          # D[j]: the discrete values after toggle j - 1
        D[1:, self._rel_slots] = after
        starts = np.concatenate(([0], rows[:-1])).astype(np.intp)
        ends = rows.astype(np.intp)
        kept = 0
        for j in range(n_tog):
            t_j = float(times[j])
            r = int(rels[j])
            if not rel_ok[j] or not self._only_toggles(t_j, fulls[j], D[j + 1], r, names):
                break
            if ends[j] > starts[j] and not self._bounded(y_all[:, ends[j] - 1]):
                raise self._blowup(float(t_all[ends[j] - 1]), y_all[:, ends[j] - 1].copy())
            self._check_chatter(t_j, [], ("rel", r) if r >= 0 else None)
            kept = j + 1
        tmids = np.concatenate(([tmid], mids))      # tmids[j]: part j's time midpoint
        if kept:
            self._gscale = scales[kept - 1]
            self._moved = set()
            # parts 0 .. kept-1: each with its crossing point, then the event point in the new values; a part
            # that ends at a time stop ends with that point among its own
            lens = ends[:kept] - starts[:kept]
            self._nsteps += int(np.maximum(lens - 1, 0).sum())
            self._nseg += kept
            T, X, which, num, m_vals, m_counts = [], [], [], [], [], []
            for j in range(kept):
                a, b = starts[j], ends[j]
                if rels[j] >= 0:
                    T += [t_all[a:b], times[j:j + 1], times[j:j + 1]]
                    X += [y_all[:, a:b], states[j][:, None], states[j][:, None]]
                    which += [j, j + 1]
                    num += [b - a + 1, 1]
                    m_vals.append(float(tmids[j]))
                    m_counts.append(b - a + 2)
                else:
                    T.append(t_all[a:b])
                    X.append(y_all[:, a:b])
                    which.append(j)
                    num.append(b - a)
                    m_vals.append(float(tmids[j]))
                    m_counts.append(b - a)
            T_out, X_out, D_out, M_out = self._out
            T_out.append(np.concatenate(T))
            X_out.append(np.concatenate(X, axis=1).T)
            D_out[0].append(D[np.array(which, dtype=np.intp)])
            D_out[1].extend(num)
            M_out[0].extend(m_vals)
            M_out[1].extend(m_counts)
        d, tmid, start = D[kept], float(tmids[kept]), int(starts[kept]) if kept < n_tog else int(ends[-1])
        if kept < n_tog:
            # the kernel's run after toggle `kept` is not taken: its crossing or time stop ends the segment
            j = kept
            runner.ev.nfev -= int(sol.nfev) - int(nfevs[j])
            runner.stats["samples"] -= int(runner._last_samples) - int(samples[j])
            t_events = [np.zeros(0)] * len(sol.t_events)
            y_events = [np.zeros((0, len(states[j])))] * len(sol.t_events)
            if rels[j] >= 0:
                k = gfuns.n_terminal - self.n_rel + int(rels[j])
                t_events[k], y_events[k] = np.array([float(times[j])]), states[j][None, :].copy()
                last = SegmentResult(t_all[start:ends[j]], y_all[:, start:ends[j]], t_events, y_events, 1,
                                     "A termination event occurred.", int(nfevs[j]))
            else:
                k = None
                last = SegmentResult(t_all[start:ends[j]], y_all[:, start:ends[j]], t_events, y_events, 0,
                                     "The solver successfully reached the end of the integration interval.",
                                     int(nfevs[j]))
            last.fired_index = k
            if hasattr(sol, "njev"):
                last.njev, last.nlu = int(counts[j, 0]), int(counts[j, 1])
            self.ev.set_discrete(d)
            self.ev.set_time_mid(tmid)
        else:
            last = SegmentResult(t_all[start:], y_all[:, start:], sol.t_events, sol.y_events, sol.status,
                                 sol.message, sol.nfev)
            last.fired_index = getattr(sol, "fired_index", None)
            if hasattr(sol, "njev"):
                last.njev, last.nlu = sol.njev, sol.nlu
        runner.stats["kernel"] += kept            # one kernel call per part, as without toggles
        return last, d, tmid, kept

    def _toggled_relations(self, d, rels, fulls):
        """`_relations` at each toggle instant in turn, all at once: the relations' values after each toggle
        (`after`, toggles x relations), the round-off scale after each (`scales`: the largest |guard| seen,
        the toggled relation's own not updated at its instant, as `_relations(..., skip)` keeps it; at a time
        stop, rel -1, every relation's is), and
        whether the relation values from the guards' signs are those values (`ok`), i.e. the event iteration's
        first pass would change no relation but the toggled one; also False where the evaluation is not
        finite. The same elementwise comparisons as `_relations` (`modes.relation_values`), on rows."""
        n_tog = len(rels)
        if n_tog * self.n_rel <= FEW_TOGGLED_RELATIONS:
            return self._toggled_relations_few(d, rels, fulls)
        on = np.flatnonzero(rels >= 0)                # the relation toggles (the others are time stops)
        flips = np.zeros((n_tog, self.n_rel))
        flips[on, rels[on]] = 1.0
        odd = (np.cumsum(flips, axis=0) % 2.0) == 1.0
        before = d[self._rel_slots]
        after = np.where(odd, 1.0 - before, before)
        g = fulls[:, self.rel_offset:self.rel_offset + self.n_rel]
        a = np.abs(g)
        a[on, rels[on]] = 0.0           # the toggled relation keeps its scale at its own instant
        scales = np.maximum.accumulate(np.vstack([np.asarray(self._gscale, dtype=float)[None, :], a]), axis=0)[1:]
        vals = relation_values(g, after, False, initial=False, scale=scales)
        vals[on, rels[on]] = after[on, rels[on]]
        ok = np.all(vals == after, axis=1) & np.isfinite(fulls).all(axis=1)
        return after, scales, ok

    def _toggled_relations_few(self, d, rels, fulls):
        """`_toggled_relations` in Python floats, for a few toggles of a few relations (numpy's calls on such
        small arrays cost microseconds each): `modes.relation_value` element by element, with the
        comparisons of the array path (NaN included: |NaN| never raises a scale and keeps a relation's
        value)."""
        n_rel = self.n_rel
        cur = d[self._rel_slots].tolist()
        scale = np.asarray(self._gscale, dtype=float).tolist()
        lo = self.rel_offset
        after, scales, ok = [], [], []
        for r, full in zip(rels.tolist(), fulls):
            if r >= 0:
                cur[r] = 1.0 - cur[r]
            g = full[lo:lo + n_rel].tolist()
            good = all_finite(full)
            for i in range(n_rel):
                if i == r:
                    continue                   # the toggled relation keeps its value and its scale
                gi, si = g[i], scale[i]
                a = abs(gi)
                if a > si:
                    si = scale[i] = a
                if good and relation_value(gi, cur[i], False, initial=False, scale=si) != cur[i]:
                    good = False
            after.append(list(cur))
            scales.append(np.array(scale))
            ok.append(good)
        return np.array(after).reshape(len(after), n_rel), scales, np.array(ok, dtype=bool)

    def _only_toggles(self, t, full, d_new, r, names) -> bool:
        """Whether, after relation r's crossing at instant t (discrete values d_new, the evaluation `full`
        there), no component's mode decision or rest mode changes anything (as `_iterate`'s first iteration
        and `_decide` decide them; the relations are `_toggled_relations`')."""
        self._init = False
        guards = full[self.n:]
        scratch = d_new.copy()
        for h, off, ng, k in zip(self.hybrid, self.guard_offsets, self._ng, self._mode_k):
            vals = guards[off:off + ng]
            if decide(h, t, vals, d_new, scratch, False, names, None, first=True, k=k):
                return False
            if rest_candidate(h, vals, d_new, names, k) is not None:
                return False
        return True

    def _band(self, hi, values) -> float:
        """The round-off band of the mode guards of component `hi`: 1e-12 of max(1, the largest magnitude of
        its guards and computed probes), `values` being all its guard and probe values (`_computed_entries`:
        a parameter probe is left out; with a clutch's fn_scale = fn_max = 32 N the band was 3.2e-11 N, as
        large as a normal force of amplitude 1e-12 fn_max, whose zero crossing after the engagement was then
        taken for round-off and the clutch slid on with fn < 0, producing energy)."""
        return 1e-12 * _abs_max_1(np.take(values, self._computed[hi]))

    def _spurious_crossing(self, sol, gfuns, d, t, x):
        """{guard index: band} when the guard that ended the segment crossed 0 without leaving the round-off
        band of its component, else None. Only a mode guard of a component that changed mode at the instant
        the segment starts from is looked at, and only when it starts within 1e-12 of its component's guard
        and computed probe values (`_band`: max(1, their largest magnitude)) of 0: a gear between springs
        that barely turn has a speed that is the difference of much larger states, so its value is their
        round-off and its sign is noise; a crossing of that noise is no event. The guard's values at the
        segment's points (the steps or output points up to the crossing) decide: all within the band, the
        crossing is spurious, unless the states do not move the guard at the crossing (`_moved_by_states`):
        a guard that is a function of time alone (a clutch's normal force from a signal) holds no round-off
        of the states, so its crossing is an event however small the guard is (a normal force of amplitude
        1e-12 N next to a slip speed of 20 rad/s: the band, 2e-11, is set by the speed)."""
        moved = getattr(self, "_moved", ())
        k = _fired_index(sol) if moved else None
        if not moved or k is None or k >= gfuns.n_terminal or gfuns.h[k] not in moved:
            return None
        hi, j = gfuns.h[k], gfuns.j[k]
        off = self.guard_offsets[hi]
        ng = self._ng[hi]
        slot = self.n + off + j
        self.ev.set_discrete(d)
        start = gfuns._full(t, x)           # the guard set-up's evaluation at the segment's start
        band = self._band(hi, start[self.n + off:self.n + off + ng])
        if abs(start[slot]) > band:
            return None
        t_hit = float(sol.t_events[k][0])
        ts, ys = np.asarray(sol.t), np.asarray(sol.y)
        n_pts = ys.shape[1] if ys.ndim == 2 else 0
        # the segment's first point is its start (t, x) when every step is output: its value was read above
        first = 1 if n_pts and ts[0] == t and _same(ys[:, 0], x) else 0
        for i in range(first, n_pts):
            if ts[i] > t_hit:
                break
            if abs(self.ev.full(float(ts[i]), ys[:, i])[slot]) > band:
                return None
        y_hit = np.asarray(sol.y_events[k][0])
        at_hit = self.ev.full(t_hit, y_hit)[slot]
        if abs(at_hit) > band or not self._moved_by_states(t_hit, y_hit, slot, at_hit):
            return None
        return {k: band}

    def _moved_by_states(self, t, x, slot, value) -> bool:
        """Whether entry `slot` of [x' | guards] (`value` at (t, x)) changes when the states move: evaluated
        again with every state moved by 1e-6 of its magnitude plus its nominal value, by factors of either
        sign between 0.5 and 1.5 that differ from state to state (so a difference of states does not stay
        exactly the same). True where that evaluation fails or is not a number."""
        n = self.n
        if not n:
            return False
        i = np.arange(n)
        factors = (0.5 + (i * 0.6180339887498949) % 1.0) * np.where(i % 2 == 0, 1.0, -1.0)
        moved = x + 1e-6 * (np.abs(x) + self.scale) * factors
        W = self.ev.W.copy()                # (the probe leaves the work vector, a Newton block's start, as it was)
        try:
            other = float(self.ev.full(t, moved)[slot])
        except SimulationError:
            return True
        finally:
            self.ev.W[:] = W
        return not other == value

    def _record(self, ts, xs, d, tmid):
        T_out, X_out, D_out, M_out = self._out
        T_out.append(ts)
        X_out.append(xs)
        D_out[0].append(d[None, :].copy())
        D_out[1].append(len(ts))
        M_out[0].append(tmid)
        M_out[1].append(len(ts))

    def _event_instant(self, t, x, d, fired, tmid, stops, t1):
        """Event iteration at the end of a segment; the event point is recorded again with the new values."""
        if fired is not None and fired[0] == "rearm":
            self._moved = set()          # a guard held at its round-off band left it: watched from 0 again
            return d, x
        if fired is None:
            # a time event: conditions on time now take their values of the next segment
            nxt = next((s_ for s_ in stops if s_ > t), t1)
            tmid = 0.5 * (t + nxt)
            self.ev.set_time_mid(tmid)
        x_before = x.copy()
        # Guards that cross at one instant are reported one per event instant (the first in the guards'
        # order), each at that same time: two clutches whose normal forces rise from exactly 0 at t = 0. Every
        # component is told which of its guards have fired at this time (`ModeValues.fired_at_t`), so that a
        # decision at a later instant at this time can tell a normal force that rose from 0 here from one
        # that is 0 (the clutch engaged first otherwise went free again at fn = 0 when the second one's guard
        # fired, and the two chattered free <-> stuck: 51 events at t = 0).
        if self._history_t != t:
            self._history, self._history_t = {}, t
        if fired is not None and fired[0] != "rel":
            seen = self._history.setdefault(fired[0], ())
            if fired[1] not in seen:
                self._history[fired[0]] = seen + (fired[1],)
        d_new, x, ch = self._decide(t, x, d, False, fired, self._history)
        self._events.extend(ch)
        # for the next segment: the components whose mode changed at this instant, also those that changed and
        # came back (stuck and broke away again in one iteration: re-initialised onto their switching surface,
        # held there by other elements, so their guard's round-off is no crossing either)
        switched = {e.component for e in ch if e.from_mode != e.to_mode}
        self._moved = {hi for hi, (h, k) in enumerate(zip(self.hybrid, self._mode_k))
                       if d_new[k] != d[k] or h.component in switched}
        same_x, same_d = _same(x, x_before), _same(d_new, d)
        if fired is not None and not ch and same_x and same_d:
            self._check_stall(t, d, fired)
        self._check_chatter(t, ch, fired)
        if not same_d or not same_x:
            self._record(np.array([t]), x[None, :], d_new, tmid)
        return d_new, x

    def _bounded(self, x) -> bool:
        """Whether every |x_i| / nominal_i is at most BLOWUP (False where one is not a number): in Python floats
        for the few states most models have (numpy's reduction costs microseconds), the same divisions and
        comparisons either way."""
        if len(x) > 32:
            return bool((np.abs(x) / self.scale).max() <= BLOWUP)
        sc = self._scale_list
        if sc is None:
            sc = self._scale_list = self.scale.tolist()
        return all(abs(v) / s_ <= BLOWUP for v, s_ in zip(x.tolist(), sc))

    def _check_stall(self, t, d, fired):
        """A guard that keeps firing at one instant without changing anything: a ChatteringError."""
        self._stalls = self._stalls + 1 if t == self._last_stall_t else 1
        self._last_stall_t = t
        if self._stalls <= 3:
            return
        num = self.ev.num
        if fired[0] == "rel":
            raise ChatteringError(f"At t = {t:.9g} s the relation {num.relation_texts[fired[1]]} keeps switching",
                                  hint="a relation on a continuous variable that is zero on both sides", t=t)
        h = self.hybrid[fired[0]]
        name = next((n for a, b, g, r, n in h.transitions if g == fired[1]), "?")
        raise ChatteringError(
            f"At t = {t:.9g} s the guard '{name}' of {h.component} keeps firing but no mode changes",
            hint=f"{h.component}.decide() does not accept the transition its guard announces "
                 f"(mode {h.labels[int(round(d[list(num.discrete_names).index(h.mode_var)]))]})", t=t)

    def _check_chatter(self, t, ch, fired):
        """Too many events in a short window, or in all: a ChatteringError naming what switched."""
        recent = self._recent
        recent.extend((t, c.component) for c in ch)
        if fired is not None and fired[0] == "rel":
            recent.append((t, "relation " + self.ev.num.relation_texts[fired[1]]))
        self._recent = recent = [r for r in recent if t - r[0] <= self.chatter_window]
        if len(recent) <= self.chatter_count and len(self._events) <= self.max_events:
            return
        comps = sorted({c.component for c in ch})
        rels = sorted({src for _, src in recent if src.startswith("relation ")})
        involved = [f"{c} (modes {', '.join(sorted({e.from_mode for e in ch if e.component == c} | {e.to_mode for e in ch if e.component == c}))})"
                    for c in comps] + rels
        raise ChatteringError(
            f"Chattering: {len(recent)} events within {self.chatter_window:g} s around t = {t:.9g} s"
            if len(recent) > self.chatter_count else
            f"More than {self.max_events} events before t = {t:.9g} s",
            hint="involved: " + (", ".join(involved) or "?") + "; a mode change or relation that "
            "immediately undoes itself usually means a guard that is zero on both sides of a switch "
            "(or a tolerance too tight for the model's round-off)", t=t)

    def _assemble(self, t0, x, d) -> RunOutput:
        """The recorded points as arrays, without the exact duplicates that restarts produce (event
        duplicates stay: their discrete values or time conditions differ). A point is dropped when it equals
        the one before it in time, state, discrete values and (where conditions on time exist) segment
        midpoint, the same element-wise comparisons as point by point; only a point at the same time as the
        one before can be one, so the rest is compared there. The discrete values are recorded as runs (a
        row of values and how many points hold it) and written out once, at the end."""
        T_out, X_out, D_out, M_out = self._out
        if not T_out:                                  # nothing recorded: the start point alone
            T_out, X_out, D_out, M_out = [np.array([t0])], [x[None, :]], ([d[None, :]], [1]), ([t0], [1])
        T = np.concatenate(T_out)
        M = np.repeat(np.array(M_out[0], dtype=float), np.array(M_out[1], dtype=np.intp))
        rows = np.concatenate(D_out[0], axis=0)              # (runs, discrete values)
        counts = np.array(D_out[1], dtype=np.intp)
        X = np.concatenate(X_out, axis=0)
        cand = np.flatnonzero(T[1:] == T[:-1])
        if len(cand):
            run_of = np.repeat(np.arange(len(counts)), counts)           # the run of each point
            dup = (np.all(X[cand + 1] == X[cand], axis=1)
                   & np.all(rows[run_of[cand + 1]] == rows[run_of[cand]], axis=1))
            if self._has_time_conditions:
                dup &= M[cand + 1] == M[cand]
            drop = cand[dup] + 1
            if len(drop):
                keep = np.ones(len(T), dtype=bool)
                keep[drop] = False
                T, X, M = T[keep], X[keep], M[keep]
                np.subtract.at(counts, run_of[drop], 1)
        D = np.repeat(rows.T, counts, axis=1)
        modes = {}
        for h, k in zip(self.hybrid, self._mode_k):
            modes.update(mode_history(h, D, self.cm.numeric.discrete_names, k))
        return RunOutput(T, X, D, M, self._events, modes, self._nsteps, self._nseg, True, "ok")

    def _guard_plan(self, d):
        """What the guard functions of a segment in modes `d` are, as data (memoised on the compiled model per
        mode signature, i.e. per bytes of `d`: modes and relation values): the active mode guards' slots in
        [x' | guards | relations], their component and guard numbers and the slot range of their component's
        guards; then every relation's slot, side and direction. Only the offsets (`v0`) depend on the
        segment's start."""
        memo = self.cm._memo.get("guard_plans")
        if memo is None:
            memo = self.cm._memo["guard_plans"] = _ProcessLocal()
        key = d.tobytes()
        plan = memo.get(key)
        if plan is not None:
            return plan
        n, names = self.n, self.ev.num.discrete_names
        slots, hs, js, groups = [], [], [], []
        for hi, (h, off) in enumerate(zip(self.hybrid, self.guard_offsets)):
            ng = len(h.guard_expressions())
            for j, active in enumerate(active_guards(h, d, names)):
                if active:
                    slots.append(n + off + j)
                    hs.append(hi)
                    js.append(j)
                    groups.append((n + off, n + off + ng))
        n_mode = len(slots)
        rel_slots = [self.rel_offset + k for k in range(self.n_rel)]
        true_side = np.array([d[s_] == 1.0 for s_ in self.rel_slots], dtype=bool)   # holds: guard < 0, watch it rise
        plan = {
            "n_mode": n_mode, "groups": groups,
            "slots": np.array(slots + rel_slots, dtype=np.intp),
            "h": hs + ["rel"] * self.n_rel, "j": js + list(range(self.n_rel)),
            "zero": np.concatenate([np.full(n_mode, -1e-300), np.where(true_side, -1e-300, 1e-300)]),
            "direction": np.concatenate([np.ones(n_mode), np.where(true_side, 1.0, -1.0)]),
            "true_side": true_side, "true_side_list": true_side.tolist(),
        }
        plan["slots64"] = plan["slots"].astype(np.int64)
        memo[key] = plan
        return plan

    def _guard_functions(self, d, t0=None, x0=None, hold=None):
        """The terminal event functions of one segment in modes d (a `_GuardSet`): every active mode guard,
        then every relation's guard, each g(t, x) -> float reading one entry of the model's
        [x' | guards | relations] vector (`ev.full`); the compiled kernels read the same guards as arrays
        (`_GuardSet.arrays`), and no function object is made unless a Python solver asks for it.

        Each function (a `_Guard`) carries what it computes as data: `slot` (its index into that vector), `v0`
        (the offset subtracted from it), `zero` (what it returns where its value is exactly 0), `direction`,
        `terminal`, and `h`, `j` (the component index and guard number, or "rel" and the relation number).
        All of them share one evaluator `values(t, x)` (attribute `values`, their position in it `pos`):
        one evaluation of the vector gives every guard's value, as each guard alone would compute it
        (`crossings.guard_vector` uses it). (t0, x0): the segment's start, where the offsets are measured.
        Which guards these are is memoised per mode signature (`_guard_plan`)."""
        ev = self.ev
        cache = {"t": None, "key": None, "val": None}
        seen: dict = {}                 # t -> [x' | guards]: the last few step ends of this segment

        def full(t, x):
            # solve_ivp tests a step's end for a sign change with the step's state, then root-finds on the
            # dense output, which at the same instant may differ by round-off: a guard exactly at 0 there
            # would change sign between the two and the root bracket would fail. One value per instant.
            hit = seen.get(t)
            if hit is not None:
                return hit
            # the kept evaluation (the solver's last right-hand side, or this function's last one) is reused
            # at the same (t, x); the bytes of x are compared only when t matches
            val = None
            lk = ev.last_key
            xb = None
            if lk is not None and lk[0] == t:
                xb = x.tobytes()
                if lk[1] == xb:
                    val = ev.last_full
            if val is None and cache["t"] == t:
                if xb is None:
                    xb = x.tobytes()
                if cache["key"] == xb:
                    val = cache["val"]
            if val is None:
                val = ev.full(t, x)
                cache["t"], cache["key"], cache["val"] = t, (x.tobytes() if xb is None else xb), val
            if len(seen) >= 4:
                del seen[next(iter(seen))]
            seen[t] = val
            return val

        plan = self._guard_plan(d)
        slots, n_mode = plan["slots"], plan["n_mode"]
        v0s = np.zeros(len(slots))
        rearm = []
        if (self.n_rel or self.hybrid) and x0 is not None:
            settled = getattr(self, "_settled", None)
            if settled is not None and self._settled_key == (t0, float(ev.W[1]), x0.tobytes(), d.tobytes()):
                seen[t0] = settled              # the event iteration's last evaluation is at this start
            start = full(t0, x0)
            sv = start[slots]
            # a mode guard that starts the segment a round-off above 0 (a stuck element held at exactly its
            # capacity) is measured from there: it fires when it keeps rising, not never
            svm = sv[:n_mode].tolist()
            for i, v in enumerate(svm):
                if v > 0.0:
                    a, b = plan["groups"][i]
                    if v <= 1e-9 * _abs_max_1(start[a:b]):
                        v0s[i] = v
            # a mode guard of a component that changed mode at the instant this segment starts from, exactly
            # at 0 there and still exactly there over the next instant (a friction element that broke away
            # but slides at zero speed at its limit, held at rest by another element of a rank-deficient
            # stuck group), is measured from a round-off above 0: the dense output's round-off (1e-20) is not
            # a crossing, a real motion is
            moved = getattr(self, "_moved", ())
            rest = [i for i, v in enumerate(svm) if v == 0.0 and plan["h"][i] in moved] if moved else ()
            if rest:
                h = 1e-7 * max(1.0, abs(t0))
                later = ev.full(t0 + h, x0 + h * start[:self.n])
                for i in rest:
                    if later[slots[i]] == 0.0:
                        a, b = plan["groups"][i]
                        v0s[i] = self._band(plan["h"][i], start[a:b])
            # a guard that crossed 0 in an earlier run of this segment without leaving the round-off band of
            # its component (`_spurious_crossing`) is measured from the band's edge, and a second guard on the
            # same value re-arms it (ends the segment, no decision) when it leaves the band on the other side
            for i, band in (hold or {}).items():
                v0s[i] = band
                rearm.append((i, band))
            # A relation toggled at its crossing can start the segment a round-off away on the side it just
            # left. Measured from that start value, a guard that keeps moving the wrong way crosses at once
            # (so a sliding mode shows up as chattering instead of passing unnoticed).
            if self.n_rel:
                s0 = sv[n_mode:]
                ts = plan["true_side"]
                if self.n_rel <= 16:          # (the same comparisons in Python floats)
                    v0s[n_mode:] = [v if (v > 0.0 if t_ else v < 0.0) else 0.0
                                    for v, t_ in zip(s0.tolist(), plan["true_side_list"])]
                else:
                    v0s[n_mode:] = np.where((ts & (s0 > 0.0)) | (~ts & (s0 < 0.0)), s0, 0.0)
        arrays, hs, js = (plan["slots64"], v0s, plan["zero"], plan["direction"]), plan["h"], plan["j"]
        if rearm:
            idx = [i for i, _ in rearm]
            arrays = (np.concatenate([arrays[0], arrays[0][idx]]), np.concatenate([v0s, [-b for _, b in rearm]]),
                      np.concatenate([arrays[2], np.full(len(idx), 1e-300)]),
                      np.concatenate([arrays[3], np.full(len(idx), -1.0)]))
            hs, js = list(hs) + ["rearm"] * len(idx), list(js) + idx
            slots, v0s, zeros = arrays[0].astype(np.intp), arrays[1], arrays[2]
        else:
            zeros = plan["zero"]
        toggle = None
        later = self._later_stops()
        if not rearm and (self.n_rel or len(later)) and x0 is not None and self._kernel_toggles():
            toggle = plan.get("toggle")
            if toggle is None:
                groups = plan["groups"]
                toggle = plan["toggle"] = (
                    n_mode, np.asarray([ev.ds.start + s_ for s_ in self.rel_slots], dtype=np.int64),
                    np.asarray([a for a, _ in groups], dtype=np.int64),
                    np.asarray([b for _, b in groups], dtype=np.int64))
            toggle = toggle + (MAX_KERNEL_TOGGLES, RECORD_TOGGLE_GUARDS, later)
        return _GuardSet(full, arrays, hs, js, None,
                         make_values=lambda: _vector_evaluator(full, None, slots=slots, v0s=v0s, zeros=zeros),
                         toggle=toggle)

    def _kernel_toggles(self) -> bool:
        """Whether the compiled kernels toggle relations and pass time stops inside (`KERNEL_TOGGLES`): RK45
        and BDF segments on the compiled kernels, without output points or a progress bar (whose event
        functions the kernel does not know), in models whose torn loops are all linear blocks. A Newton block
        starts from its last solution, and the event loop solves it at an instant more often than the kernel's
        one evaluation there, so the next part would start from other round-off."""
        return (KERNEL_TOGGLES and (self.method == "RK45" or _is_bdf(self.method)) and self.t_eval is None
                and not self.progress and self._direct_stages and isinstance(self.segment_solver, JitSegments))

    def _later_stops(self):
        """The time stops after the segment being set up, up to the run's end (an increasing float array;
        empty when it ends at the run's end, or where the kernels do not pass them: `KERNEL_TIME_STOPS`,
        models with no mode or relation, whose segments the event loop does not stop at). They end at the
        first stop where an earlier run of this model ended a kernel call (`JitSegments.refused`: a mode
        changed there, as the schedules' switching instants do), and there are none after a segment that
        ends at such a stop: passing it would only cost the toggling kernel's set-up. Results are the same
        either way; only the work differs."""
        later = getattr(self, "_later", None)
        if not later or not KERNEL_TIME_STOPS or not (self.hybrid or self.n_rel):
            return _NO_STOPS
        got = getattr(self, "_later_memo", None)
        if got is None or got[0] is not later:
            # (the run's stops increase strictly: `time_event_times` sorts and merges them, all before t1)
            stops = (np.array(later, dtype=float) if all(a < b for a, b in zip(later, later[1:]))
                     else np.unique(np.asarray(later, dtype=float)))
            refused = getattr(self.segment_solver, "refused", ())
            if refused:
                if self._seg_end in refused:
                    stops = _NO_STOPS
                else:
                    hit = [i for i, s_ in enumerate(stops.tolist()) if s_ in refused]
                    if hit:
                        stops = stops[:hit[0] + 1]
            got = self._later_memo = (later, stops)
        return got[1]

    def _draw_progress(self, t, t0, t1):
        frac = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        sys.stderr.write(f"\r  t = {t:.4g} / {t1:.4g} s  [{'#' * int(40 * frac):<40}]")
        sys.stderr.flush()

    def _progress_probe(self, t0, t1):
        """An event function that never fires: solve_ivp calls it after every step, so it draws the bar."""
        state = {"last": t0}

        def probe(t, x):
            if t - state["last"] >= (t1 - t0) / 50:
                state["last"] = t
                self._draw_progress(t, t0, t1)
            return 1.0
        probe.terminal = False
        probe.direction = 0.0
        return probe

    def _failure(self, sol, d):
        t = float(sol.t[-1]) if len(sol.t) else float("nan")
        x = sol.y[:, -1] if sol.y.size else None
        names = self.cm.numeric.state_names
        detail = ""
        if x is not None:
            f = self.ev.full(t, x)[:self.n]
            bad = [names[i] for i in range(self.n) if not np.isfinite(f[i]) or not np.isfinite(x[i])]
            if bad:
                detail = "non-finite derivatives of: " + ", ".join(bad[:10])
            else:
                order = np.argsort(-np.abs(f) / self.scale)[:5]
                detail = "fastest-changing states: " + ", ".join(f"{names[i]} (x' = {f[i]:.3g})" for i in order)
        name = self.method if isinstance(self.method, str) else getattr(self.method, "__name__", str(self.method))
        implicit = name in ("BDF", "Radau", "LSODA")
        hint = ("the model may be singular or blowing up there, or have a non-smooth equation (a kink or jump in "
                "a state derivative that no event marks); try method='Radau', which copes better with kinks, "
                "or another rtol" if implicit else
                "the model may be stiff (try method='BDF' or 'Radau'), singular, or blowing up")
        return SimulationError(f"Solver {name} failed at t = {t:.9g} s: {sol.message}; {detail}", hint=hint, t=t)

    def _blowup(self, t, x):
        names = self.cm.numeric.state_names
        order = np.argsort(-np.abs(x) / self.scale)[:5]
        return SimulationError(
            f"The solution blows up at t = {t:.6g} s: " + ", ".join(f"{names[i]} = {x[i]:.3g}" for i in order),
            hint="check signs and units of stiffnesses and dampers, and for an unstable feedback", t=t)

