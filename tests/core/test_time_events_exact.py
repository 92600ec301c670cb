"""Time events at sums of parameters land on the same double however the sum's terms are ordered: a model
compiled now and the same model loaded from the cache (whose expressions can hold their terms in another
order) switch at the same instant and give the same trajectory, bit for bit.

The oracle is Python's exact rational arithmetic (`fractions.Fraction`), independent of symengine."""

from fractions import Fraction

import numpy as np
import symengine as se

import acausal as ac
from acausal import Component, Eq, Parameter, Piecewise, Variable, der, t
from acausal.simulate.evaluator import _exact_values, time_event_times, parameter_vector

A, B, C = 0.1, 0.2, 0.3
EXACT = float(Fraction(A) + Fraction(B) + Fraction(C))


def test_sum_of_parameters_is_exact_in_either_order():
    a, b, c = se.symbols("a b c")
    # left to right in floating point the two orders differ: (0.1 + 0.2) + 0.3 != (0.3 + 0.2) + 0.1
    assert (A + B) + C != (C + B) + A
    one = _exact_values([se.Add(se.Add(a, b), c)], ["a", "b", "c"], [A, B, C], "m")
    other = _exact_values([se.Add(se.Add(c, b), a)], ["a", "b", "c"], [A, B, C], "m")
    assert one == other == [Fraction(A) + Fraction(B) + Fraction(C)]


def test_numbers_in_the_expression_are_exact_too():
    a = se.Symbol("a")
    got = _exact_values([a + 0.2, se.Integer(2) * a - 0.5, a / 3], ["a"], [A], "m")
    assert got == [Fraction(A) + Fraction(0.2), 2 * Fraction(A) - Fraction(0.5), Fraction(A) / 3]


def test_a_function_of_a_parameter_is_evaluated_in_floating_point():
    a = se.Symbol("a")
    assert _exact_values([se.sqrt(a)], ["a"], [2.0], "m") == [np.sqrt(2.0)]


class _Switch(Component):
    """x' = 1 from t = t_a + t_b + t_c on."""

    t_a = Parameter(default=A)
    t_b = Parameter(default=B)
    t_c = Parameter(default=C)
    x = Variable(start=0.0)

    def equations(self):
        return [Eq(der(self.x), Piecewise((0, t < self.t_a + self.t_b + self.t_c), (1, True)))]


def _model():
    m = ac.Model("exact_time_event")
    m.add(_Switch("s"))
    return m


def test_fresh_and_cached_models_switch_at_the_same_instant(tmp_path):
    fresh = ac.compile_model(_model(), cache=False)
    ac.compile_model(_model(), cache_dir=tmp_path)             # stores the entry
    cached = ac.compile_model(_model(), cache_dir=tmp_path)
    assert cached.from_cache
    for cm in (fresh, cached):
        assert time_event_times(cm, parameter_vector(cm, None), 0.0, 1.0) == [EXACT]
    r1, r2 = (ac.simulate(cm, 1.0, rtol=1e-8) for cm in (fresh, cached))
    assert np.array_equal(r1.t, r2.t) and np.array_equal(r1["s.x"], r2["s.x"])
    # x = t - (t_a + t_b + t_c) after the switch: the instant is where the slope starts
    assert abs(r1["s.x"][-1] - (1.0 - EXACT)) < 1e-12


def test_periodic_instants_are_the_nearest_doubles_to_the_exact_ones():
    """The pulse of the block library: every instant t_s + k T + offset rounded once from its exact value
    (a float sum of the rounded offset would put t_s + on at 0.22000000000000003, not 0.22)."""
    from acausal.library.blocks import Pulse
    from acausal.library.rotational import Inertia, Torque
    m = ac.Model("pulse_instants")
    blk = m.add(Pulse("blk", amplitude=1.0, width=30.0, period=0.4, start_time=0.1))
    src = m.add(Torque("src"))
    body = m.add(Inertia("body", J=1.0))
    m.connect(blk.y, src.tau)
    m.connect(src.flange, body.flange_a)
    cm = ac.compile_model(m)
    got = time_event_times(cm, parameter_vector(cm, None), 0.0, 1.0)
    t_s, T, on = Fraction(0.1), Fraction(0.4), Fraction(30.0) * Fraction(0.4) / 100
    want = sorted({float(t_s + k * T + o) for k in range(3) for o in (0, on)} - {float(t_s + 2 * T + on)})
    assert got == [w for w in want if 0 < w < 1.0] and 0.22 in got
