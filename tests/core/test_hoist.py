"""Parameter-only terms evaluated once per run (`acausal.compiler.hoist`): the rewritten expressions equal
the originals once the slots hold their terms' values (checked by substitution with random values, and on a
bundled model by compiling it with and without the pass), conditions and mode-dependent terms stay in place,
and a parameter override reaches the hoisted terms."""

from __future__ import annotations

import numpy as np
import pytest
import symengine as se

import acausal as ac
from acausal.compiler import codegen
from acausal.compiler.hoist import hoist
from acausal.simulate.evaluator import RhsEvaluator, parameter_vector


def test_rewrite_is_exact_and_keeps_conditions():
    x, y, d, a, b, T = se.symbols("x y d a b T")
    exprs = [3 * a * se.exp(-T / b) * x + se.sqrt(a / b) * y + a * x,
             se.Piecewise((x * se.log(T), x < se.exp(a)), (y, True)),
             a + b,                                       # cheap: stays
             se.exp(d * a) * x,                           # d is not a parameter (a mode): stays whole
             (a < b) * x]
    (out,), order = hoist([exprs], {a, b, T})
    names = {s.name for s, _ in order}
    assert names and all(n.startswith("__p") for n in names)
    for s, e in order:
        assert e.free_symbols <= {a, b, T}                # a slot depends on parameters only
        assert not isinstance(e, (type(a < b),))
    assert out[2] == a + b and out[3] == exprs[3]
    rng = np.random.default_rng(1)
    for _ in range(20):
        vals = {x: rng.normal(), y: rng.normal(), d: rng.normal(), a: rng.uniform(0.5, 2), b: rng.uniform(1, 5),
                T: rng.uniform(20, 120)}
        sub = dict(vals)
        sub.update({s: e.subs(vals) for s, e in order})
        for o, e in zip(out, exprs):
            assert float(o.subs(sub)) == pytest.approx(float(e.subs(vals)), rel=1e-13, abs=1e-300)


def _full_values(cm, params, d, X):
    p = parameter_vector(cm, params)
    ev = RhsEvaluator(cm, p, {}, d)
    return np.array([ev.full(0.01, x) for x in X])


def test_model_same_right_hand_side_with_and_without(monkeypatch):
    """The synchroniser engagement model (drag from the oil temperature, cone geometry): [x' | guards] at
    random states in every mode row, with the default and an overridden parameter set."""
    from acausal.models import synchroniser_engagement as mod
    cm = ac.compile_model(mod.model(), cache=False)
    assert cm.numeric.hoisted_names
    monkeypatch.setattr(codegen, "hoist", lambda lists, params: (lists, []))
    plain = ac.compile_model(mod.model(), cache=False)
    assert not plain.numeric.hoisted_names
    rng = np.random.default_rng(7)
    nom = np.asarray(cm.runtime.state_nominal, dtype=float)
    X = rng.normal(size=(25, cm.numeric.n_states)) * nom
    name = next(n for n in cm.runtime.parameters if cm.parameter_defaults[list(cm.runtime.parameters).index(n)] > 0)
    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    d1 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.ones(num.n_relations)])
    for params in (None, {name: 1.3 * float(cm.parameter_defaults[list(cm.runtime.parameters).index(name)])}):
        for d in (d0, d1):
            a, b = _full_values(cm, params, d, X), _full_values(plain, params, d, X)
            ok = np.isfinite(b)
            assert np.array_equal(ok, np.isfinite(a)) and ok.mean() > 0.5
            np.testing.assert_allclose(a[ok], b[ok], rtol=1e-10, atol=1e-12 * np.max(np.abs(b[ok])))
