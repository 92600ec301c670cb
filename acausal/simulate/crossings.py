"""Zero crossings of the guards inside one solver step, shared by the event loop's two segment integrators
(`events.integrate` around any scipy OdeSolver, `segment.solve_segment` for RK45).

A guard can cross 0 and come back within one step, where its values at the step's ends have the same sign:
the states' error control, not the guards, sets the step size (a normal force of a few mN barely moves the
state, so the steps grow longer than its half period; a backlash contact begins and ends within one step of
a motion that RK45 integrates exactly). So each step with guards is also sampled inside (`inner_samples`),
and a crossing is located by Brent's method on the dense output between the first pair of samples whose
signs differ, then reported just past the crossing (`past_crossing`), as SUNDIALS' root finding does.

The guards of one segment are read from one evaluation of the model's [x' | guards | relations] vector
(`events.HybridRunner._guard_functions` gives them a shared `values(t, x)`); `guard_vector` finds it, so
every sample point costs one dense-output evaluation and one vector, not one of each per guard. Guards
without a shared evaluator are called one by one, with the same values.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

EPS = np.finfo(float).eps
REFINE_DEPTH = 5        # halvings of a solver step when looking for a guard's crossing inside it


def active(g, g_new, direction):
    """Indices of the event functions whose sign changed (in their direction) from g to g_new (as
    scipy.integrate.solve_ivp decides it)."""
    g, g_new = np.asarray(g), np.asarray(g_new)
    up = (g <= 0) & (g_new >= 0)
    down = (g >= 0) & (g_new <= 0)
    return np.nonzero(up & (direction > 0) | down & (direction < 0) | (up | down) & (direction == 0))[0]


def _active_signed(sg, sg_new):
    """`active` for event functions whose directions are all nonzero, from their values times the signs
    of their directions (sg = sign * g, sg_new = sign * g_new, sign = +1 or -1): a crossing in the
    function's direction is sg <= 0 and sg_new >= 0 (the same comparisons as `active`'s: multiplying by +1
    or -1 only flips the sign, exactly)."""
    return np.nonzero((sg <= 0) & (sg_new >= 0))[0]


def curved(ga, gm, gb):
    """Whether a guard may cross 0 and come back between three samples without a sign change among them:
    its midpoint value departs from the chord by more than a quarter of its smallest distance to 0. Only the
    guard's own values decide (no absolute tolerance): a guard of size 1e-3 is treated as one of size 1e3."""
    ga, gm, gb = (np.asarray(v, dtype=float) for v in (ga, gm, gb))
    dev = np.abs(gm - 0.5 * (ga + gb))
    near = np.minimum(np.minimum(np.abs(ga), np.abs(gm)), np.abs(gb))
    return bool((dev > 0.25 * near).any())


def inner_samples(evaluate, a, ga, b, gb, depth=REFINE_DEPTH):
    """[(t, guard values)] inside (a, b), in time order: the midpoint, and recursively the samples of each
    half while the guards are `curved` there (at most `depth` halvings)."""
    m = 0.5 * (a + b)
    if not a < m < b:
        return []
    gm = evaluate(m)
    if depth <= 1 or not curved(ga, gm, gb):
        return [(m, gm)]
    return (inner_samples(evaluate, a, ga, m, gm, depth - 1) + [(m, gm)]
            + inner_samples(evaluate, m, gm, b, gb, depth - 1))


def past_crossing(f, root, a, b, k, direction, max_ulps=64):
    """The root moved by at most `max_ulps` floating-point steps towards b until the guard has crossed
    (above 0 for an upward crossing, below for a downward one), as SUNDIALS' root finding reports it: at
    the returned instant the guard's sign has changed, so every element that reads the same quantity (two
    clutches on one normal force) sees the new side, not a round-off of the old one."""
    r = root
    if root == a:
        return root             # on the step's start (a guard resting at 0 that rises): that instant
    for _ in range(max_ulps):
        v = f(r, k)
        if (direction > 0 and v > 0) or (direction < 0 and v < 0) or direction == 0 or r >= b:
            return r
        r = float(np.nextafter(r, b))
    return root


def guard_vector(guards):
    """The values of `guards` (functions g(t, y)) as one function (t, y) -> array, in the order of `guards`.

    Guards that carry one shared evaluator (attribute `values`, with their position `pos` in its result, as
    `events.HybridRunner._guard_functions` attaches them) are read from one call of it; otherwise (or when
    they come from different evaluators) each guard is called in turn. Both give the same values: the
    shared evaluator is each guard's arithmetic done on the vector."""
    guards = list(guards)
    values = getattr(guards[0], "values", None) if guards else None
    if values is not None and all(getattr(g, "values", None) is values for g in guards):
        pos = [g.pos for g in guards]
        if pos == list(range(getattr(values, "size", -1))):
            return values                                  # all of them, in their order: no indexing
        idx = np.array(pos, dtype=np.intp)
        return lambda t, y: values(t, y)[idx]
    return lambda t, y: np.array([g(t, y) for g in guards], dtype=float)


class LazyDense:
    """The step's dense output, built on first use (`make()` returns a callable t -> y)."""

    def __init__(self, make):
        self._make, self._sol = make, None

    def __call__(self, t):
        if self._sol is None:
            self._sol = self._make()
        return self._sol(t)


def first_crossing(guards, direction, a, ga, b, gb, dense, sample=True, vector=None):
    """The earliest crossing of `guards` (functions g(t, y)) in the step (a, b]: (index into guards,
    instant) or None. ga, gb: their values at the step's ends; dense: t -> y on [a, b]; sample: also look
    inside the step (`inner_samples`): one dense(t) and one vector of guard values per sample point
    (`vector`, by default `guard_vector(guards)`). The bracket's ends keep the values that found the sign
    change (the dense output may differ from the step's state by round-off there); Brent's method calls
    the one guard it locates."""
    direction = np.asarray(direction, dtype=float)
    sign = np.sign(direction)
    signed = bool(sign.all())                   # no direction 0: the cheaper form of the same rule
    points, values = [b], [gb]
    if sample and b > a:
        if vector is None:
            vector = guard_vector(guards)
        inner = inner_samples(lambda tt: vector(tt, dense(tt)), a, ga, b, gb)
        points = [p for p, _ in inner] + [b]
        values = [v for _, v in inner] + [gb]
    sa = sign * ga if signed else None
    for pb, vb in zip(points, values):
        if signed:
            sb = sign * vb
            act = _active_signed(sa, sb)
            sa = sb
        else:
            act = active(ga, vb, direction)
        if act.size:
            def f(tt, k, a=a, b=pb, ga=ga, gb=vb):
                return ga[k] if tt == a else gb[k] if tt == b else guards[k](tt, dense(tt))
            roots = [past_crossing(f, brentq(f, a, pb, args=(k,), xtol=4 * EPS, rtol=4 * EPS), a, pb, k,
                                   direction[k]) for k in act]
            first = int(np.argmin(roots))
            return int(act[first]), float(roots[first])
        a, ga = pb, vb
    return None
