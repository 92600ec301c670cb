"""Run-time mode decisions: a component's mode at an event instant from its guards and probes, and the
values of relations on continuous variables from the signs of their guards.

`HybridSpec` (made by the compiler, see `acausal.compiler.ir`) is data; these functions act on it. The event
loop (`events`) iterates them at an event instant until nothing changes; `linearize` uses them to decide the
modes at an operating point as at the start of a simulation.
"""

from __future__ import annotations

import numpy as np

from .results import Event


class ModeValues(dict):
    """Local name -> float, for `Component.decide()`; also exposes the guards by position (`.guards`), the
    name of the transition whose guard fired (`.fired`) and the names of the transitions whose guards have
    fired at this time, at this event instant or an earlier one (`.fired_at_t`, a frozenset): guards that
    cross at one instant are reported one per event instant, all at that time."""


def active_guards(spec, d, discrete_names) -> list:
    """Which guards of `spec` are watched in the mode held in `d`."""
    m = int(round(float(d[discrete_names.index(spec.mode_var)])))
    active = [False] * (len(spec.guards) + len(spec.probes))
    for a, b, g, r, n in spec.transitions:
        if a == m:
            active[g] = True
    return active


def _spec_info(spec) -> tuple:
    """(probe names, number of guards, guard index -> name of the first transition it belongs to) of `spec`,
    read from it once (kept on the spec: plain data, which does not change after the compile)."""
    info = spec.__dict__.get("_decide_info")
    if info is None:
        fired_names = {}
        for a, b, g, r, n in spec.transitions:
            fired_names.setdefault(g, n)
        info = spec.__dict__["_decide_info"] = (tuple(name for name, _ in spec.probes), len(spec.guards),
                                                 fired_names)
    return info


def _start_only(spec) -> bool:
    """Whether the component of `spec` decides only its start mode: it does not override `decide()`, or
    declares `decides_at_start_only` (its decide() returns None whenever `initial` is False)."""
    flag = spec.__dict__.get("_start_only")
    if flag is None:
        flag = spec.__dict__["_start_only"] = start_only_class(type(spec.instance))
    return flag


def start_only_class(cls) -> bool:
    """Whether component class `cls` decides only its start mode: it does not override `Component.decide`,
    or `decides_at_start_only` is True and declared by the class that defines its `decide()` or by a subclass
    of it (a subclass that overrides `decide()` without declaring it again is asked at every event)."""
    from ..lang.components import Component
    if cls.decide is Component.decide:
        return True
    owner = next(c for c in cls.__mro__ if "decide" in c.__dict__)
    declared = next((c for c in cls.__mro__ if "decides_at_start_only" in c.__dict__), None)
    return bool(declared is not None and declared.__dict__["decides_at_start_only"] and issubclass(declared, owner))


def _values(spec, vals) -> ModeValues:
    """The guard and probe values `vals` as `decide()` takes them (Python floats)."""
    probe_names, ng, _ = _spec_info(spec)
    vals = vals.tolist() if isinstance(vals, np.ndarray) else [float(x) for x in vals]
    values = ModeValues(zip(probe_names, vals[ng:]))
    values.guards = vals[:ng]
    values.fired = None
    values.fired_at_t = frozenset()
    return values


def decide(spec, t, vals, d, new_d, initial, discrete_names, fired=None, first=True, k=None, history=()) -> list:
    """Decide the mode of `spec`'s component at an event instant (writes it into `new_d`).

    `vals` are the component's guard and probe values, `fired` the index of the guard that crossed (if any),
    `k` the position of its mode variable in `discrete_names` (looked up when not given), `history` the
    indices of its guards that have fired at this time (`ModeValues.fired_at_t`).
    Returns [(Event, reinit dict)]: empty when the mode stays."""
    if k is None:
        k = discrete_names.index(spec.mode_var)
    m = int(round(float(d[k])))
    label = spec.labels[m]
    values = None
    if not initial and _start_only(spec):
        # its decide() has nothing to say after the start (`Component.decides_at_start_only`): the declared
        # transitions decide, on the guard values alone
        guards = vals.tolist()[:_spec_info(spec)[1]] if isinstance(vals, np.ndarray) else \
            [float(x) for x in vals][:_spec_info(spec)[1]]
    else:
        values = _values(spec, vals)
        if fired is not None:
            values.fired = _spec_info(spec)[2].get(fired)
        if history:
            names = _spec_info(spec)[2]
            values.fired_at_t = frozenset(names[g] for g in history if g in names)
        guards = values.guards
    if fired is not None:
        guards[fired] = max(guards[fired], 0.0) + 1e-300
    new = None if values is None else spec.instance.decide(label, values, initial)
    taken = None
    if new is None:
        new = label
        if initial and spec.start is not None:
            new = spec.start
        for a, b, g, r, n in spec.transitions:
            if a == m and guards[g] > 0:
                new, taken = spec.labels[b], (g, r, n)
                break
    if new == label:
        if fired is not None and not initial and first:
            for a, b, g, r, n in spec.transitions:
                if g == fired and a == b == m:          # a self-transition: re-initialisation only
                    return [(Event(t, spec.component, label, label, n), r)]
        return []
    j = spec.labels.index(new)
    new_d[k] = j
    reinit, gname = {}, "initial" if initial else ""
    for a, b, g, r, n in spec.transitions:
        if a == m and b == j:
            reinit, gname = r, (gname or n)
            break
    if taken is not None:
        gname, reinit = taken[2], taken[1]
    return [(Event(t, spec.component, label, new, gname or "decide"), reinit)]


def keeps(spec, vals, label) -> bool:
    """Whether the component of `spec`, put in mode `label` and evaluated there (`vals`: its guard and probe
    values), would stay in it at an event instant (its `decide`, or else no guard of a transition out of
    `label` above 0): the self-consistency of a candidate mode in the mixed-system search."""
    m = spec.labels.index(label)
    values = _values(spec, vals)
    new = spec.instance.decide(label, values, False)
    if new is None:
        return not any(a == m and a != b and values.guards[g] > 0 for a, b, g, r, n in spec.transitions)
    return new == label


def rest_candidate(spec, vals, d, discrete_names, k=None):
    """The mode a component offers at an event when it is at rest in a mode that its own guards would not
    leave (a friction element sliding at zero speed, at its torque limit, because another element holds the
    body): its `rest_mode(mode, values)` hook, if it has one. None when it offers nothing else. `k`: the
    position of its mode variable in `discrete_names` (looked up when not given)."""
    hook = getattr(spec.instance, "rest_mode", None)
    if hook is None:
        return None
    if k is None:
        k = discrete_names.index(spec.mode_var)
    m = int(round(float(d[k])))
    values = _values(spec, vals)
    label = spec.labels[m]
    new = hook(label, values)
    return None if new is None or new == label else new


def mode_history(spec, D, discrete_names, k=None) -> dict:
    """Component -> array of its mode labels, from the discrete rows `D` of a result (`k`: the row of its mode
    variable, looked up when not given)."""
    row = D[discrete_names.index(spec.mode_var) if k is None else k]
    labels = spec.__dict__.get("_label_array")
    if labels is None:                      # (plain data, which does not change after the compile)
        labels = spec.__dict__["_label_array"] = np.array(spec.labels, dtype=object)
    return {spec.component: labels[np.rint(row).astype(int)]}


def relation_value(g: float, current: float, strict: bool, *, initial: bool, scale: float = 0.0) -> float:
    """The value (1 true, 0 false) of the relation `lhs < rhs` (`<=` when not strict) whose guard
    `g = lhs - rhs` has this value.

    Away from the start, a guard within round-off of zero (|g| <= 1e-12 * the largest |g| seen, `scale`) or
    exactly zero keeps the `current` value: the relation is on its switching surface. At the start an exact
    zero decides by the relation itself (< is false, <= true)."""
    if not initial and abs(g) <= 1e-12 * scale:
        return current
    if g < 0:
        return 1.0
    if g > 0:
        return 0.0
    if initial:
        return 0.0 if strict else 1.0
    return current


def relation_values(g, current, strict, *, initial: bool, scale) -> np.ndarray:
    """`relation_value` for arrays of relations at once (g, current, strict and scale element by element): the
    same comparisons in the same order, so the same values, including for a guard that is not a number (it
    keeps the current value away from the start; at the start it decides as an exact zero does)."""
    g = np.asarray(g, dtype=float)
    current = np.asarray(current, dtype=float)
    if initial:
        tie = np.where(np.asarray(strict, dtype=bool), 0.0, 1.0)
        return np.where(g < 0, 1.0, np.where(g > 0, 0.0, tie))
    return np.where(np.abs(g) <= 1e-12 * np.asarray(scale, dtype=float), current,
                    np.where(g < 0, 1.0, np.where(g > 0, 0.0, current)))


def settle_relations(num, W):
    """Relations on continuous variables take their values at the point in `W` (as at a start): evaluate,
    set the relation slots from the guard signs, until they hold. Returns the last evaluation [x' | guards]."""
    n_rel = num.n_relations
    if not n_rel:
        return num.evaluate(W)
    names = list(num.discrete_names)
    _, _, _, ds, _ = num.slices()
    slots = [ds.start + names.index(r) for r in num.relation_names]
    off = num.n_states + num.n_guards
    for _ in range(2 * n_rel + 2):
        out = num.evaluate(W)
        new = [relation_value(out[off + k], W[slots[k]], num.relation_strict[k], initial=True)
               for k in range(n_rel)]
        if np.array_equal(W[slots], new):
            return out
        W[slots] = new
    return num.evaluate(W)
