"""A model loaded from the cache runs as the model just compiled, bit for bit.

symengine holds the terms of a sum or product in an order that reverses on every pickle round trip, so
whatever is evaluated from the expressions at run time (not from the compiled functions, which the cache
stores as compiled code) must not depend on that order: the time events (`test_time_events_exact.py`), the
lazily compiled Jacobian (`test_lazy_jacobian.py`), the CasADi graph (`test_compiled.py`) and the values of
re-initialisations, checked here."""

import pickle

import numpy as np
import symengine as se

import acausal as ac
from acausal.cli import simulate_kwargs
from acausal.simulate.events import _canonical_expr


def _structure(e):
    return (type(e).__name__, tuple(_structure(a) for a in e.args)) if e.args else str(e)


def test_canonical_expression_is_the_same_after_a_pickle_round_trip():
    a, b, c, d = se.symbols("a b c d")
    e = se.Piecewise((a + b * c + 0.25, a > 0), (se.sin(a + d) * c, True)) + a * b
    back = pickle.loads(pickle.dumps(e))
    assert _structure(back) != _structure(e)                       # the order of the terms has changed
    assert _structure(_canonical_expr(back)) == _structure(_canonical_expr(e))
    assert _canonical_expr(e) == e                                 # the same expression


def test_a_sum_evaluates_the_same_after_a_pickle_round_trip_once_canonical():
    """The evaluation (symengine's interpreter, as for re-initialisations) of a + b + c at 0.1, 0.2, 0.3
    follows the stored order of the terms: 0.6 one way, 0.6000000000000001 after a pickle round trip. The
    canonical form gives one value for both."""
    a, b, c = se.symbols("a b c")
    e = a + b + c
    back = pickle.loads(pickle.dumps(e))

    def value(expr):
        return float(se.Lambdify([a, b, c], [expr], backend="lambda")([0.1, 0.2, 0.3])[0])
    assert value(e) != value(back)
    assert value(_canonical_expr(e)) == value(_canonical_expr(back))


def test_synchroniser_impact_energy_from_the_cache_is_the_fresh_one(tmp_path):
    """The synchroniser's impact energy is re-initialised as pre(E_impact) + m v^2 / 2 at each impact (a sum of
    two terms, whose order does not change its value: this run guards the whole path, the test above the
    order)."""
    from acausal.models import synchroniser_engagement as mod
    fresh = ac.compile_model(mod.model(), cache_dir=tmp_path)
    cached = ac.compile_model(mod.model(), cache_dir=tmp_path)
    assert cached.from_cache and not fresh.from_cache
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    r1, r2 = (ac.simulate(cm, t_end, **opts) for cm in (fresh, cached))
    assert np.array_equal(r1.t, r2.t)
    for name in list(fresh.state_names) + ["sync.E_impact"]:
        assert np.array_equal(r1[name], r2[name]), name
    assert r1["sync.E_impact"][-1] > 0
    assert [str(e) for e in r1.events] == [str(e) for e in r2.events]
