"""The event loop reads the guards of a segment as one vector per point (`HybridRunner._guard_functions`
attaches a shared evaluator `values`, `crossings.guard_vector` finds it) instead of calling one Python
function per guard, each with its own dense-output evaluation. That must change no answer.

The reference is the per-guard path: the same runs with the shared evaluator taken off the guard functions
(`guard_vector` then calls every guard in turn, as the event loop did before). Both paths must give
bit-identical results (times, states, discrete values, events, modes, counters) on the stick-slip clutch of
benchmark B4 (on the lean RK45 segments and on scipy's RK45 through `events.integrate`), on `dct_shift`
(mode guards and relations, RK45), on `msl.backlash` (relations only, RK45), on `clutch_hydraulics`
(relations, Radau) and on `synchroniser_actuation` (mode guards and relations, Radau). These run the Python
segment integrators (the compiled RK45 segments of acausal.simulate.jit switched off).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from scipy.integrate import RK45

import acausal as ac
from acausal.cli import simulate_kwargs
from acausal.simulate import crossings
from acausal.simulate.events import HybridRunner, _vector_evaluator
import b4
from b4 import stick_slip


# -- the pieces -----------------------------------------------------------------------------------------

def _guard(slot, v0, zero):
    def g(t, x):
        v = x[slot] - v0
        return v if v != 0.0 else zero
    g.slot, g.v0, g.zero, g.terminal, g.direction = slot, v0, zero, True, 1.0
    return g


def test_vector_evaluator_by_hand():
    """full = [0, 1, 3, 0.5, -2]: guards on slots 0 (no offset, exactly 0 -> -1e-300), 2 (3 - 0 = 3),
    3 (0.5 - 0.5 = 0 -> +1e-300, a false relation's side) and 4 (-2 - (-0.25) = -1.75)."""
    full_vec = np.array([0.0, 1.0, 3.0, 0.5, -2.0])
    guards = [_guard(0, 0.0, -1e-300), _guard(2, 0.0, -1e-300), _guard(3, 0.5, 1e-300), _guard(4, -0.25, -1e-300)]
    values = _vector_evaluator(lambda t, x: x, guards)
    out = values(0.0, full_vec)
    assert out.tolist() == [-1e-300, 3.0, 1e-300, -1.75]
    assert full_vec.tolist() == [0.0, 1.0, 3.0, 0.5, -2.0]          # the model's vector is not written to
    # without any offset the subtraction is skipped: still the hand values (-0.0 is a zero, too)
    values = _vector_evaluator(lambda t, x: x, guards[:2] + [_guard(4, 0.0, 1e-300), _guard(1, 0.0, 1e-300)])
    assert values(0.0, np.array([-0.0, 1.0, 3.0, 0.5, -2.0])).tolist() == [-1e-300, 3.0, -2.0, 1.0]


def test_guard_vector_uses_the_shared_evaluator_or_calls_each():
    guards = [_guard(k, 0.0, -1e-300) for k in range(4)]
    calls = []

    def shared(t, x):
        calls.append(t)
        return np.asarray(x, dtype=float)[:4] * 10.0        # deliberately not the guards' own values
    shared.size = 4
    for i, g in enumerate(guards):
        g.values, g.pos = shared, i
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert crossings.guard_vector(guards) is shared                               # all, in order
    assert crossings.guard_vector([guards[3], guards[1]])(0.0, x).tolist() == [40.0, 20.0]   # a subset
    # guards without (or with different) shared evaluators are called one by one
    lone = _guard(4, 1.0, -1e-300)
    assert crossings.guard_vector(guards[:2] + [lone])(0.5, x).tolist() == [1.0, 2.0, 4.0]
    assert crossings.guard_vector([lone])(0.5, x).tolist() == [4.0]
    assert calls == [0.0]


def test_crossing_rule_is_solve_ivps():
    """The sign-change rule `first_crossing` applies (its short form for nonzero directions, and the general
    one) against scipy's own `find_active_events` (solve_ivp's rule, an independent implementation), on
    values with exact zeros of both signs, the +-1e-300 of guards at rest, infinities and NaN, and
    directions of either sign, of other sizes than 1, and 0."""
    from scipy.integrate._ivp.ivp import find_active_events
    rng = np.random.default_rng(17)
    pool = np.array([-2.0, -1e-300, -0.0, 0.0, 1e-300, 5e-324, 3.0, np.inf, -np.inf, np.nan])
    for trial in range(400):
        m = int(rng.integers(1, 12))
        g, g_new = rng.choice(pool, m), rng.choice(pool, m)
        dirs = [1.0, -1.0] if trial % 2 else [1.0, -1.0, 0.0, 2.5, -0.5, 1e-300]
        direction = rng.choice(dirs, m)
        expected = find_active_events(g, g_new, direction)
        assert np.array_equal(crossings.active(g, g_new, direction), expected)
        if np.all(direction != 0):
            sign = np.sign(direction)
            got = crossings._active_signed(sign * g, sign * g_new)
            assert np.array_equal(got, expected), (g, g_new, direction)


# -- same answers on whole runs -------------------------------------------------------------------------

def _run(monkeypatch, cm, t_end, per_guard, **kw):
    """simulate(), recording every segment's guard functions; per_guard: with their shared evaluator
    removed (the per-guard reference path). Returns (result, [guard lists], shared-evaluator calls)."""
    original = HybridRunner._guard_functions
    made, calls = [], [0]

    def patched(self, d, t0=None, x0=None):
        funs = original(self, d, t0, x0)
        if per_guard:
            for g in funs:
                del g.values, g.pos
        elif funs:
            inner = funs[0].values

            def counted(t, x):
                calls[0] += 1
                return inner(t, x)
            counted.size = inner.size
            for g in funs:
                g.values = counted
        made.append(funs)
        return funs
    with monkeypatch.context() as mp:
        mp.setattr(HybridRunner, "_guard_functions", patched)
        res = ac.simulate(cm, t_end, **kw)
    return res, made, calls[0]


def _assert_identical(a, b):
    assert np.array_equal(a.t, b.t)
    assert np.array_equal(a.x, b.x)
    assert a._discrete.keys() == b._discrete.keys()
    for k in a._discrete:
        assert np.array_equal(a._discrete[k], b._discrete[k]), k
    assert [(e.t, e.component, e.from_mode, e.to_mode, e.guard) for e in a.events] == \
        [(e.t, e.component, e.from_mode, e.to_mode, e.guard) for e in b.events]
    assert a.modes.keys() == b.modes.keys()
    for k in a.modes:
        assert np.array_equal(a.modes[k], b.modes[k]), k
    for k in ("nfev", "njev", "nlu", "nsteps", "n_events", "n_segments"):
        assert a.stats[k] == b.stats[k], k


def _compare(monkeypatch, cm, t_end, **kw):
    monkeypatch.setenv("ACAUSAL_JIT", "0")       # the Python segments (test_jit.py compares the compiled ones)
    ref, ref_guards, ref_calls = _run(monkeypatch, cm, t_end, True, **kw)
    new, new_guards, new_calls = _run(monkeypatch, cm, t_end, False, **kw)
    assert ref_calls == 0 and not any(hasattr(g, "values") for fs in ref_guards for g in fs)
    assert new_calls > new.stats["nsteps"]               # step ends and inner samples went through it
    _assert_identical(ref, new)
    return new, new_guards


@pytest.mark.parametrize("n_points", [None, 201])
@pytest.mark.parametrize("method", ["RK45", RK45])
def test_stick_slip_b4_identical(monkeypatch, method, n_points):
    """B4 on the lean RK45 segments (default) and on scipy's RK45 class (events.integrate), with and
    without output points (which add a non-terminal step counter to the event functions): identical to
    the per-guard path, and still the benchmark's six clutch switches and final speed (benchmarks/README)."""
    res, guards = _compare(monkeypatch, stick_slip(), 1.0, method=method, x0={"j1.w": 100.0, "j2.w": 0.0},
                           rtol=1e-6, atol=1e-8, n_points=n_points)
    if n_points:
        assert len(res.t) >= n_points
    switches = sorted({round(float(e.t), 5) for e in res.events if e.component == "clutch" and e.t > 0})
    assert np.allclose(switches, b4.SWITCHES, atol=2e-5)
    assert abs(res["j1.w"][-1] - b4.W_END) / b4.W_END < 1e-5
    # the data the guards carry is what they compute: slot into [x' | guards | relations], direction up
    num = res._compiled.numeric
    for funs in guards:
        for g in funs:
            assert g.h == 0 and g.terminal and g.direction == 1.0 and g.zero == -1e-300
            assert num.n_states <= g.slot < num.n_states + num.n_guards


def _bundled(name, t_end):
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    opts.pop("t_end")
    return ac.compile_model(mod.model()), t_end, opts


@pytest.mark.parametrize("name, t_end", [
    ("dct_shift", 0.3),                    # 28 mode guards + 67 relations, RK45 (lean segments)
    ("msl.backlash", 0.5),                 # relations only, RK45
    ("clutch_hydraulics", 0.05),           # relations only, Radau (events.integrate)
    ("synchroniser_actuation", 0.25),      # mode guards and relations, Radau
])
def test_bundled_models_identical(monkeypatch, name, t_end):
    cm, t_end, opts = _bundled(name, t_end)
    res, guards = _compare(monkeypatch, cm, t_end, **opts)
    assert len(guards) == res.stats["n_segments"] >= 2              # segments ended at crossings
    num = cm.numeric
    n = num.n_states
    rel = [g for funs in guards for g in funs if g.h == "rel"]
    if num.n_relations:
        assert rel and all(n + num.n_guards <= g.slot < n + num.n_guards + num.n_relations for g in rel)
        assert {g.zero for g in rel} <= {-1e-300, 1e-300}
        # the zero value is the side the relation is on: -1e-300 watching a true relation rise, +1e-300 a
        # false one fall
        assert all((g.direction > 0) == (g.zero < 0) for g in rel)
