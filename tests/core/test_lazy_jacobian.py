"""The right-hand side's Jacobian is compiled on its first use (`compiler.backends.LazyFunction`): the
explicit default method never compiles it, an implicit one does, the values are those of an eager compile,
and the model cache's entry is written again with the compiled function so the next load has it. A model just
compiled, the same model from the cache and a pickled copy of it (a sweep worker's) compile the same Jacobian,
bit for bit: the expressions are compiled from the bytes of one pickle, whose sums and products hold their terms
in one order (each pickle round trip of a symengine expression reverses it).
"""

import pickle

import numpy as np
import symengine as se

import acausal as ac
from acausal.compiler.backends import LazyFunction, _lambdify
from acausal.library.rotational import Fixed, Inertia, SpringDamper, Torque


def chain(n=3):
    m = ac.Model(f"lazy_chain_{n}")
    src = m.add(Torque("src", tau=ac.sin(10 * ac.t)))
    prev = src.flange
    for i in range(n):
        j = m.add(Inertia(f"j{i}", J=0.1 * (i + 1)))
        m.connect(prev, j.flange_a)
        sd = m.add(SpringDamper(f"sd{i}", c=100.0 * (i + 1), d=0.5))
        m.connect(j.flange_b, sd.flange_a)
        prev = sd.flange_b
    fixed = m.add(Fixed("fixed"))
    m.connect(prev, fixed.flange)
    return m


def test_lazy_function_compiles_once_and_pickles_either_way():
    x, y = se.symbols("x y")
    f = LazyFunction([x, y], [x * y, x + 2 * y], opt=0)
    calls = []
    f.on_compile = lambda: calls.append(1)
    g = pickle.loads(pickle.dumps(f))                 # pickled before the compile: its expressions
    assert not f.is_compiled and not g.is_compiled and g.on_compile is None
    eager = _lambdify([x, y], [x * y, x + 2 * y], opt=0)
    w = np.array([3.0, -2.0])
    assert np.array_equal(np.asarray(f(w)), np.asarray(eager(w)))
    assert f.is_compiled and calls == [1]
    f(w)
    assert calls == [1]                               # the hook runs once
    h = pickle.loads(pickle.dumps(f))                 # pickled after: the compiled function
    assert h.is_compiled and np.array_equal(np.asarray(h(w)), [-6.0, -1.0])
    assert np.array_equal(np.asarray(g(w)), [-6.0, -1.0])


def test_rk45_never_compiles_the_jacobian_bdf_does(tmp_path):
    cm = ac.compile_model(chain(), cache=True, cache_dir=tmp_path)
    jf = cm.numeric.jac_fun
    assert isinstance(jf, LazyFunction) and not jf.is_compiled
    ac.simulate(cm, 0.2, method="RK45")
    assert not jf.is_compiled
    # the cache entry written by this compile holds the expressions
    again = ac.compile_model(chain(), cache=True, cache_dir=tmp_path)
    assert again.from_cache and not again.numeric.jac_fun.is_compiled
    res = ac.simulate(again, 0.2, method="BDF", rtol=1e-8)
    assert again.numeric.jac_fun.is_compiled
    # the entry was written again on the compile: the next load has the compiled function
    third = ac.compile_model(chain(), cache=True, cache_dir=tmp_path)
    assert third.from_cache and third.numeric.jac_fun.is_compiled
    res3 = ac.simulate(third, 0.2, method="BDF", rtol=1e-8)
    assert np.array_equal(res.x, res3.x) and res.stats["njev"] == res3.stats["njev"] > 0



def test_fresh_cached_and_pickled_models_compile_the_same_jacobian(tmp_path):
    """The hydraulic synchroniser actuation (BDF): its Jacobian's values at random work vectors are the same
    bit for bit whether the model was just compiled, loaded from the cache or its Jacobian sent through
    pickle once more, and so is a whole BDF run of the first two. (Compiled from the expressions themselves, 261 Jacobian values of the hydraulic
    clutch model differed between the first two, and its BDF run took 8084 against 8674 steps.)"""
    from acausal.cli import simulate_kwargs
    from acausal.compiler.backends import compiled_function
    from acausal.models import synchroniser_actuation as mod
    a, x, y = se.symbols("a x y")
    assert list(pickle.loads(pickle.dumps(a + x + y)).args) != list((a + x + y).args)   # the order flips
    fresh = ac.compile_model(mod.model(), cache_dir=tmp_path)
    cached = ac.compile_model(mod.model(), cache_dir=tmp_path)
    assert cached.from_cache and not fresh.from_cache
    copy = pickle.loads(pickle.dumps(cached.numeric.jac_fun))       # not compiled yet: its expressions
    assert not copy.is_compiled
    W = np.random.default_rng(3).uniform(0.5, 2.0, size=(40, fresh.numeric.n_slots))
    jacs = [np.array([compiled_function(f)(w) for w in W]) for f in (fresh.numeric.jac_fun, cached.numeric.jac_fun,
                                                                     copy)]
    assert np.array_equal(jacs[0], jacs[1]) and np.array_equal(jacs[0], jacs[2])
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    runs = [ac.simulate(cm, t_end, **opts) for cm in (fresh, cached)]
    for r in runs[1:]:
        assert r.stats["nsteps"] == runs[0].stats["nsteps"] and np.array_equal(r.t, runs[0].t)
        assert all(np.array_equal(r[s], runs[0][s]) for s in fresh.state_names)
