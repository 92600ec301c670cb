"""The event loop's work outside the integrator (issue 17) is cut without changing an answer:

* initial values and re-initialisations evaluate a slice of the generated observed-variables function (the
  statements their targets need, `compiler.observed.subset_source`) instead of the whole function: the slice
  gives the full function's values bit for bit (random work matrices, by-hand sources with reassigned
  temporaries), and `initial_state` and whole runs with re-initialisations of non-state variables are
  bit-identical to the same runs on the full function;
* the guard functions of a segment come from a plan memoised per mode signature (`HybridRunner._guard_plan`):
  at every segment of a run, memoised or not, they are the guards the per-guard construction of the earlier
  event loop gives (written out here), with the same offsets and the same values;
* relation values are decided on arrays (`modes.relation_values`): the same values as the scalar rule
  `modes.relation_value` element by element, including zeros of either sign, round-off-sized guards and NaN;
* a segment's guard set-up and its round-off crossing check reuse the event iteration's last evaluation
  where it was taken at the segment's start (same instant, state, modes and time midpoint): whole runs are
  bit-identical to runs where nothing is reused, with fewer evaluations;
* the initial-value solve's plan (free states, their preference, the observed slice) is memoised per model and
  set of given names, the kinds of the x0 names too: the values are still checked at every call, a state given
  in one call and solved for in another gets its own plan, start values that satisfy the targets stay exactly,
  and the Python-float convergence test is numpy's comparison;
* the output assembly, which writes each array once from runs of discrete values and the state pieces less
  the duplicates, gives the arrays of the earlier mask over all points, bit for bit.
"""

from __future__ import annotations

import importlib
import itertools

import numpy as np
import pytest

import acausal as ac
from acausal.cli import simulate_kwargs
from acausal.compiler.observed import _subset_source_ast, statement_table, subset_source
from acausal.simulate import events as events_mod
from acausal.simulate.events import HybridRunner
from acausal.simulate.modes import active_guards, relation_value, relation_values
import b4

initial_mod = importlib.import_module("acausal.simulate.initial")
events_mod = importlib.import_module("acausal.simulate.events")


def _bundled(name):
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    return ac.compile_model(mod.model()), t_end, opts


def _exec(source):
    ns = {"np": np}
    exec(compile(source, "<test observed>", "exec"), ns)
    return ns["observed"]


# -- the observed slice -----------------------------------------------------------------------------------

HAND = """def observed(W, numeric_blocks=None):
    out = {}
    v0 = W[0]
    v1 = W[1]
    _z = v0 + 1.0
    va = _z * 2.0
    _z = v1 - 1.0
    vb = _z * 3.0
    vc = va + vb
    _z = numeric_blocks(('p', 'q'))
    vp = _z[0]
    vq = _z[1]
    out['t'] = v0
    out['a'] = va
    out['b'] = vb
    out['c'] = vc
    out['p'] = vp
    out['q'] = vq
    return out
"""


def test_slice_by_hand_keeps_the_definition_each_use_reads():
    """A temporary assigned three times: each kept use reads the assignment before it, and only that one."""
    a = subset_source(HAND, ["a"])
    assert "_z = v0 + 1.0" in a and "v1 - 1.0" not in a and "numeric_blocks(" not in a
    assert "out['a'] = va" in a and "out['b']" not in a
    b = subset_source(HAND, ["b"])
    assert "v1 - 1.0" in b and "v0 + 1.0" not in b and "v0 = W[0]" not in b
    q = subset_source(HAND, ["q"])
    assert "numeric_blocks(('p', 'q'))" in q and "vp = _z[0]" not in q and "v1 - 1.0" not in q
    W = np.array([[0.5, 2.0], [3.0, -1.0]])
    blocks = lambda names: [np.array([7.0, 8.0]), np.array([9.0, 10.0])]     # noqa: E731
    full = _exec(HAND)(W, blocks)
    for names in (["a"], ["b"], ["c"], ["q"], ["a", "q"], ["t", "c", "p"]):
        got = _exec(subset_source(HAND, names))(W, blocks)
        assert set(got) == set(names)
        for n in names:
            assert np.array_equal(got[n], full[n]), (names, n)
    assert set(_exec(subset_source(HAND, ["a", "not_a_variable"]))(W, blocks)) == {"a"}
    # by hand: a = 2 (t + 1), b = 3 (W[1] - 1), c = a + b
    assert np.array_equal(full["c"], 2.0 * (W[0] + 1.0) + 3.0 * (W[1] - 1.0))


def test_slice_of_a_statement_over_several_lines_parses_the_source():
    """A source with a statement written over two lines is not read line by line (no table): the slice
    then comes from its syntax tree, with the same result as for the same statement on one line."""
    split = HAND.replace("    vc = va + vb\n", "    vc = (va +\n          vb)\n")
    assert statement_table(HAND) is not None and statement_table(split) is None
    W = np.array([[0.5, 2.0], [3.0, -1.0]])
    for names in (["c"], ["a"], ["b", "t"]):
        one, two = _exec(subset_source(HAND, names))(W), _exec(subset_source(split, names))(W)
        assert one.keys() == two.keys() == set(names)
        assert all(np.array_equal(one[n], two[n]) for n in names)
    assert "vb)" in subset_source(split, ["c"]) and "vb)" not in subset_source(split, ["a"])


@pytest.mark.parametrize("name", ["dct_shift", "msl.coupled_clutches", "b4"])
def test_slice_gives_the_full_functions_values(name):
    """Random subsets of the variables of a model, on the work matrix of a real run: the slice's values are
    the full function's, bit for bit, and the slice of a few variables is a small part of the source."""
    if name == "b4":
        cm, t_end, opts = b4.stick_slip(), 1.0, dict(x0=b4.X0, rtol=1e-6, atol=1e-8)
    else:
        cm, t_end, opts = _bundled(name)
    res = ac.simulate(cm, t_end, **opts)
    W = res._W
    num = cm.numeric
    full = num.observed_function()(W, None)
    names = list(num.obs_names)
    rng = np.random.default_rng(17)
    for size in (1, 2, 5, 20):
        pick = list(rng.choice(names, size=min(size, len(names)), replace=False))
        src = subset_source(num.obs_source, pick)
        got = _exec(src)(W, None)
        assert set(got) == set(pick)
        for n in pick:
            assert np.array_equal(np.broadcast_to(got[n], np.shape(full[n])), full[n]), n
        if size <= 2:
            assert len(src.splitlines()) < len(num.obs_source.splitlines()) / 2
        assert src == _subset_source_ast(num.obs_source, pick)       # line by line = by the syntax tree
    # every variable at once: the slice is the whole function
    got = _exec(subset_source(num.obs_source, names))(W, None)
    assert list(got) == list(full)
    assert all(np.array_equal(got[n], full[n]) for n in names)


def _full_observed(monkeypatch):
    """Make initial values and re-initialisations use the full observed function (the earlier path); count
    the calls that go through it."""
    calls = {"n": 0}

    def full(cm, names):
        calls["n"] += 1
        return cm.numeric.observed_function()
    monkeypatch.setattr(initial_mod, "observed_subset", full)
    monkeypatch.setattr(events_mod, "observed_subset", full)
    return calls


@pytest.mark.parametrize("name", ["b4", "dct_shift", "msl.coupled_clutches", "dct_shift_control"])
def test_initial_state_equals_the_full_function_path(monkeypatch, name):
    if name == "b4":
        cm, x0 = b4.stick_slip(), b4.X0
    else:
        cm, _, opts = _bundled(name)
        x0 = opts["x0"]
    num = cm.numeric
    from acausal.simulate.evaluator import RhsEvaluator, input_functions, parameter_vector
    p = parameter_vector(cm, None)
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])

    def solve():
        ev = RhsEvaluator(cm, p, input_functions(cm, None), d0)
        with np.errstate(all="ignore"):
            return initial_mod.initial_state(cm, ev, x0, 0.0)
    assert any(k not in num.state_names for k in x0)          # a target that is not a state: solved for
    sliced = solve()
    with monkeypatch.context() as mp:
        cm._memo.pop("initial_plans", None)          # the solve's plan holds the observed function it took
        calls = _full_observed(mp)
        reference = solve()
        assert calls["n"] >= 1
    assert np.array_equal(sliced, reference)
    assert not np.array_equal(sliced, np.array(cm.runtime.state_start, dtype=float))


def test_runs_with_reinitialisations_equal_the_full_function_path(monkeypatch):
    """dct_shift re-initialises variables that are not states at its clutch transitions (Gauss-Newton on the
    observed equations at the event): the whole run is bit-identical on the full function."""
    cm, t_end, opts = _bundled("dct_shift")
    sliced = ac.simulate(cm, t_end, **opts)
    reinit_targets = []
    original = HybridRunner._reinit

    def recording(self, t, x, d, reinits):
        reinit_targets.extend(n for n in reinits if n not in self.ev.num.state_names)
        return original(self, t, x, d, reinits)
    with monkeypatch.context() as mp:
        cm._memo.pop("initial_plans", None)
        calls = _full_observed(mp)
        mp.setattr(HybridRunner, "_reinit", recording)
        reference = ac.simulate(cm, t_end, **opts)
    assert reinit_targets and calls["n"] >= 2            # the start and at least one re-initialisation
    assert np.array_equal(sliced.t, reference.t) and np.array_equal(sliced.x, reference.x)
    assert [(e.t, e.component, e.from_mode, e.to_mode, e.guard) for e in sliced.events] == \
        [(e.t, e.component, e.from_mode, e.to_mode, e.guard) for e in reference.events]
    for k in sliced.modes:
        assert np.array_equal(sliced.modes[k], reference.modes[k])


# -- memoised guard plans ---------------------------------------------------------------------------------

def _reference_guards(runner, d, t0, x0):
    """The guards of a segment built one by one as the event loop did before the plans were memoised (with
    the offset of a guard held at rest, which came after): (slot, v0, zero, direction, h, j) per active mode
    guard, then per relation."""
    ev, n = runner.ev, runner.n
    names = ev.num.discrete_names
    start = ev.full(t0, x0)
    h = 1e-7 * max(1.0, abs(t0))
    later = ev.full(t0 + h, x0 + h * start[:n])
    out = []
    for hi, (h, off) in enumerate(zip(runner.hybrid, runner.guard_offsets)):
        ng = len(h.guard_expressions())
        for j, active in enumerate(active_guards(h, d, names)):
            if not active:
                continue
            k = n + off + j
            v0 = 0.0
            scale = max(1.0, float(np.max(np.abs(start[n + off:n + off + ng]))))
            if start[k] > 0.0 and start[k] <= 1e-9 * scale:
                v0 = float(start[k])
            elif start[k] == 0.0 and later[k] == 0.0 and hi in runner._moved:   # held at rest (test_held_at_rest.py)
                v0 = 1e-12 * scale
            out.append((k, v0, -1e-300, 1.0, hi, j))
    for k in range(runner.n_rel):
        kk = runner.rel_offset + k
        true_side = d[runner.rel_slots[k]] == 1.0
        s0 = start[kk]
        v0 = float(s0) if (true_side and s0 > 0.0) or (not true_side and s0 < 0.0) else 0.0
        out.append((kk, v0, -1e-300 if true_side else 1e-300, 1.0 if true_side else -1.0, "rel", k))
    return out, start


@pytest.mark.parametrize("name", ["dct_shift", "msl.coupled_clutches", "synchroniser_actuation", "held_pair"])
def test_memoised_guards_equal_freshly_built_ones(monkeypatch, name):
    if name == "held_pair":
        from test_held_at_rest import pair
        cm, t_end, opts = pair(), 0.1, dict(x0={"j0.w": 1.0, "j1.w": 0.0}, rtol=1e-7, atol=1e-9)
    else:
        cm, t_end, opts = _bundled(name)
    original = HybridRunner._guard_functions
    stats = {"segments": 0, "hits": 0, "offsets": 0}

    def checked(self, d, t0=None, x0=None):
        hit = d.tobytes() in cm._memo.get("guard_plans", {})
        funs = original(self, d, t0, x0)
        memo = cm._memo.pop("guard_plans")
        fresh = original(self, d, t0, x0)                 # built from scratch, the memo set aside
        cm._memo["guard_plans"] = memo
        ref, start = _reference_guards(self, d, t0, x0)
        for gs in (funs, fresh):
            assert [(g.slot, g.v0, g.zero, g.direction, g.h, g.j) for g in gs] == ref
            assert all(g.terminal for g in gs)
            # the values: each guard alone and the shared vector, at the start and at a point beside it
            x1 = x0 * (1.0 + 1e-3) + 1e-6
            for t, x in ((t0, x0), (t0 + 1e-4, x1)):
                f = self.ev.full(t, x)
                one = [f[k] - v0 for k, v0, *_ in ref]
                one = [v if v != 0.0 else z for v, (_, _, z, *_) in zip(one, ref)]
                assert [g(t, x) for g in gs] == one
                assert np.array_equal(gs[0].values(t, x), np.array(one))
        stats["segments"] += 1
        stats["hits"] += hit
        stats["offsets"] += sum(r[1] != 0.0 for r in ref)
        return funs
    cm._memo.pop("guard_plans", None)
    with monkeypatch.context() as mp:
        mp.setattr(HybridRunner, "_guard_functions", checked)
        # every segment built by the event loop (a relation toggled inside the kernel starts none: those are
        # tests/core/test_kernel_toggles.py's)
        mp.setattr(events_mod, "KERNEL_TOGGLES", False)
        first = ac.simulate(cm, t_end, **opts)
        second = ac.simulate(cm, t_end, **opts)             # every plan from the memo
    assert stats["segments"] == first.stats["n_segments"] + second.stats["n_segments"]
    assert stats["hits"] >= second.stats["n_segments"]
    assert np.array_equal(first.x, second.x)
    if name in ("dct_shift", "held_pair"):
        assert stats["offsets"] > 0              # segments that start a round-off off a switching surface,
                                                 # or held at rest on it


# -- relation values on arrays ----------------------------------------------------------------------------

def test_relation_values_equal_the_scalar_rule():
    gs = [-1.0, -1e-13, -5e-324, -0.0, 0.0, 5e-324, 1e-13, 1.0, np.inf, -np.inf, np.nan]
    cases = list(itertools.product(gs, [0.0, 1.0], [False, True], [0.0, 1.0, 10.0, np.inf]))
    g = np.array([c[0] for c in cases])
    cur = np.array([c[1] for c in cases])
    strict = np.array([c[2] for c in cases])
    scale = np.array([c[3] for c in cases])
    for initial in (False, True):
        got = relation_values(g, cur, strict, initial=initial, scale=scale)
        want = [relation_value(a, c, s, initial=initial, scale=sc) for a, c, s, sc in cases]
        assert got.tolist() == want, initial
    # by hand: away from the start a guard within 1e-12 of its scale keeps the value; at the start < is
    # false and <= true at an exact zero
    assert relation_values(np.array([1e-13, -1e-13]), np.array([1.0, 0.0]), [False, False], initial=False,
                           scale=np.array([1.0, 1.0])).tolist() == [1.0, 0.0]
    assert relation_values(np.array([0.0, 0.0]), np.array([1.0, 1.0]), [True, False], initial=True,
                           scale=np.zeros(2)).tolist() == [0.0, 1.0]


@pytest.mark.parametrize("name", ["b4", "msl.coupled_clutches", "synchroniser_actuation"])
def test_reusing_the_event_iterations_evaluation_changes_nothing(name, monkeypatch):
    if name == "b4":
        cm, t_end, opts = b4.stick_slip(), 1.0, dict(x0=b4.X0, rtol=1e-6, atol=1e-8)
    else:
        cm, t_end, opts = _bundled(name)
    calls = {"n": 0}
    from acausal.simulate.evaluator import RhsEvaluator
    plain_full = RhsEvaluator.full

    def counted(self, t, x):
        calls["n"] += 1
        return plain_full(self, t, x)
    monkeypatch.setattr(RhsEvaluator, "full", counted)
    reused = ac.simulate(cm, t_end, **opts)
    n_reused = calls["n"]
    iterate = HybridRunner._iterate

    def forgetful(self, *a, **k):
        out = iterate(self, *a, **k)
        self._settled_key = None             # nothing to reuse
        return out
    monkeypatch.setattr(HybridRunner, "_iterate", forgetful)
    calls["n"] = 0
    plain = ac.simulate(cm, t_end, **opts)
    assert np.array_equal(reused.t, plain.t)
    for s in cm.state_names:
        assert np.array_equal(reused[s], plain[s])
    assert [str(e) for e in reused.events] == [str(e) for e in plain.events]
    assert n_reused < calls["n"]


# -- the initial-value solve's memoised plan and its cheaper checks ------------------------------------------

def _two_mass_gear():
    from acausal.library.rotational import IdealGear, Inertia, SpringDamper, Fixed
    m = ac.Model("initial_plan")
    j1 = m.add(Inertia("j1", J=0.1))
    gear = m.add(IdealGear("gear", ratio=4.0))
    j2 = m.add(Inertia("j2", J=2.0))
    s = m.add(SpringDamper("s", c=50.0, d=0.5))
    g = m.add(Fixed("g"))
    m.connect(j1.flange_b, gear.flange_a)
    m.connect(gear.flange_b, j2.flange_a)
    m.connect(j2.flange_b, s.flange_a)
    m.connect(s.flange_b, g.flange)
    return ac.compile_model(m, cache=False)


def test_x0_errors_after_the_names_are_memoised():
    """The kinds of the x0 names are memoised per model; the values are still checked at every call, and a
    wrong name still gets the full error."""
    cm = _two_mass_gear()
    res = ac.simulate(cm, 0.01, x0={"j1.w": 8.0})
    assert res["j1.w"][0] == pytest.approx(8.0) and res["j2.w"][0] == pytest.approx(2.0)
    with pytest.raises(ac.ModelError, match=r"j1\.w = nan is not finite"):
        ac.simulate(cm, 0.01, x0={"j1.w": float("nan")})
    with pytest.raises(ac.ModelError, match=r"j1\.w = 'fast' is not a number"):
        ac.simulate(cm, 0.01, x0={"j1.w": "fast"})
    with pytest.raises(ac.ModelError, match=r"j1\.ww is not a variable.*did you mean j1\.w"):
        ac.simulate(cm, 0.01, x0={"j1.ww": 8.0})
    with pytest.raises(ac.ModelError, match=r"s\.c is a parameter"):
        ac.simulate(cm, 0.01, x0={"s.c": 8.0})
    # the same names as the first call, other values: solved again, not taken from the first solve
    res = ac.simulate(cm, 0.01, x0={"j1.w": -4.0})
    assert res["j1.w"][0] == pytest.approx(-4.0) and res["j2.w"][0] == pytest.approx(-1.0)


def test_plans_are_per_set_of_given_names():
    """The states given by name decide which states the solve may move: each set of names has its own plan
    (states s.phi_rel, s.w_rel; j2.w = s.w_rel up to sign, j1.w = 4 j2.w)."""
    cm = _two_mass_gear()
    assert set(cm.numeric.state_names) == {"s.phi_rel", "s.w_rel"}
    b = ac.simulate(cm, 1e-3, x0={"j1.w": 12.0})                       # s.w_rel is solved for
    assert b["j1.w"][0] == pytest.approx(12.0) and b["j2.w"][0] == pytest.approx(3.0)
    w_rel = float(b["s.w_rel"][0])
    a = ac.simulate(cm, 1e-3, x0={"s.w_rel": w_rel, "j1.w": 12.0})     # given, and consistent with j1.w
    assert np.array_equal(a.x[0], b.x[0])
    with pytest.raises(ac.ModelError, match=r"(?s)Conflicting initial values.*j1\.w = 12 \(reached 24\)"):
        ac.simulate(cm, 1e-3, x0={"s.w_rel": 2.0 * w_rel, "j1.w": 12.0})   # given: s.w_rel cannot move
    c = ac.simulate(cm, 1e-3, x0={"j1.w": 12.0})                       # the first plan again
    assert np.array_equal(c.x[0], b.x[0])


def test_start_values_that_already_satisfy_the_targets_stay_exactly():
    """The solve's first evaluation is at the start values: when they satisfy the targets, nothing moves
    (the same as testing them before the solve, without the extra evaluation); a target off them moves them."""
    cm = _two_mass_gear()
    start = ac.simulate(cm, 1e-3)
    w1 = float(start["j1.w"][0])
    res = ac.simulate(cm, 1e-3, x0={"j1.w": w1})
    assert np.array_equal(res.x[0], start.x[0])
    res = ac.simulate(cm, 1e-3, x0={"j1.w": w1 + 1.0})
    assert res["j1.w"][0] == pytest.approx(w1 + 1.0)


@pytest.mark.parametrize("size", [1, 3, 16, 17, 40])
def test_within_is_numpys_comparison(size):
    rng = np.random.default_rng(size)
    for _ in range(50):
        r = rng.normal(size=size) * 10.0 ** rng.integers(-14, 2, size=size)
        scale = 1.0 + np.abs(rng.normal(size=size))
        if size > 2:
            r[rng.integers(size)] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0])
        for tol in (1e-12, 1e-8, 1.0):
            assert initial_mod._within(r, tol, scale) == bool(np.all(np.abs(r) <= tol * scale))


# -- output assembly --------------------------------------------------------------------------------------

def _assemble_point_by_point(runner, t0, x, d):
    """The assembly as the event loop did it before it wrote each array once: every piece's discrete values
    expanded, everything stacked, then the duplicates dropped by a mask over all points."""
    T_out, X_out, D_out, M_out = runner._out
    T = np.concatenate(T_out)
    X = np.vstack(X_out)
    rows, counts = D_out                          # rows of discrete values, how many points hold each
    D = np.hstack([np.asarray(r).T for r in rows])
    D = np.hstack([np.repeat(D[:, i:i + 1], c, axis=1) for i, c in enumerate(counts)])
    mids, mid_counts = M_out                      # segment midpoints, how many points hold each
    M = np.concatenate([np.full(c, m) for m, c in zip(mids, mid_counts)])
    dup = (T[1:] == T[:-1]) & np.all(X[1:] == X[:-1], axis=1) & np.all(D[:, 1:] == D[:, :-1], axis=0)
    if runner._has_time_conditions:
        dup &= M[1:] == M[:-1]
    keep = np.ones(len(T), dtype=bool)
    keep[1:] = ~dup
    return T[keep], X[keep], D[:, keep], M[keep], int(dup.sum())


@pytest.mark.parametrize("name", ["b4", "dct_shift", "clutch_hydraulics", "msl.coupled_clutches"])
def test_output_assembly_equals_the_point_by_point_one(monkeypatch, name):
    """The arrays of a run (times, states, discrete values, segment midpoints) are those of the mask over all
    points, bit for bit, with the same points dropped (restarts and kernel toggles make duplicates)."""
    if name == "b4":
        cm, t_end, opts = b4.stick_slip(), 1.0, dict(x0=b4.X0)
    else:
        cm, t_end, opts = _bundled(name)
    seen = []
    original = HybridRunner._assemble

    def both(self, t0, x, d):
        out = original(self, t0, x, d)
        seen.append((out, _assemble_point_by_point(self, t0, x, d)))
        return out
    monkeypatch.setattr(HybridRunner, "_assemble", both)
    ac.simulate(cm, t_end, **opts)
    (out, (T, X, D, M, n_dropped)), = seen
    assert n_dropped > 0                         # the run had duplicates to drop
    for got, want in ((out.t, T), (out.x, X), (out.discrete, D), (out.t_mid, M)):
        assert got.shape == want.shape and np.array_equal(got, want)
    assert out.x.flags["C_CONTIGUOUS"] and out.discrete.flags["C_CONTIGUOUS"]


@pytest.mark.parametrize("n", [0, 1, 3, 64, 65, 200])
def test_same_is_array_equal(n):
    """`events._same` (Python floats for up to 64 values) is np.array_equal, NaN, -0.0 and inf included."""
    from acausal.simulate.events import _same
    rng = np.random.default_rng(n)
    for _ in range(200):
        a = rng.normal(size=n)
        b = a.copy()
        if n and rng.random() < 0.6:
            k = rng.integers(n)
            b[k] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0, np.nextafter(a[k], np.inf)])
        if n and rng.random() < 0.2:
            a[rng.integers(n)] = np.nan
            b = a.copy()                           # NaN in the same place: still not equal
        if n and rng.random() < 0.1:
            a[0], b[0] = 0.0, -0.0                 # equal
        assert _same(a, b) == bool(np.array_equal(a, b))
    assert not _same(np.zeros(3), np.zeros(4)) and not _same(np.zeros((2, 2)), np.zeros(4))


# -- session 11: relations in Python floats, decisions not asked twice, parameter terms kept -----------------

def _relations_array_path(runner, full, d, skip):
    """`HybridRunner._relations` as it was written on arrays (every number of relations)."""
    from acausal.simulate.modes import relation_values as values
    num = runner.ev.num
    new = d.copy()
    slots = runner._rel_slots
    g = full[runner.rel_offset:runner.rel_offset + runner.n_rel]
    a = np.abs(g)
    scale = np.asarray(runner._gscale, dtype=float)
    grown = np.where(a > scale, a, scale)
    if skip is not None:
        grown[skip] = scale[skip]
    strict = num.relation_strict if runner._init else False
    vals = values(g, d[slots], strict, initial=runner._init, scale=grown)
    if skip is not None:
        vals[skip] = d[slots[skip]]
    new[slots] = vals
    return new, grown


def test_few_relations_in_python_floats_equal_the_array_path():
    """`_relations_few` (up to 16 relations) gives the array path's values and scales, bit for bit, for guards
    of either sign, round-off size, zeros of both signs, inf and NaN, at the start and away from it, with and
    without a relation skipped."""
    cm, t_end, opts = _bundled("synchroniser_actuation")     # two relations on the piston's end stops
    from acausal.simulate.evaluator import RhsEvaluator, parameter_vector
    num = cm.numeric
    assert num.n_relations == 2
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, parameter_vector(cm, None), {}, d0)
    runner = HybridRunner(cm, ev, parameter_vector(cm, None), method="BDF", rtol=1e-6, atol=1e-8, max_step=1.0,
                          t_eval=None, max_events=10, chatter_window=1e-9, chatter_count=50)
    rng = np.random.default_rng(11)
    picks = [-1.0, -1e-13, -5e-324, -0.0, 0.0, 5e-324, 1e-13, 1.0, 3.5e5, np.inf, -np.inf, np.nan]
    n_full = num.n_states + num.n_guards + num.n_relations
    for _ in range(400):
        full = rng.normal(size=n_full)
        full[runner.rel_offset:] = rng.choice(picks, size=num.n_relations)
        d = d0.copy()
        d[runner._rel_slots] = rng.choice([0.0, 1.0], size=num.n_relations)
        runner._init = bool(rng.random() < 0.3)
        scale0 = rng.choice([0.0, 1.0, 1e3, np.inf], size=num.n_relations)
        skip = None if rng.random() < 0.5 else int(rng.integers(num.n_relations))
        runner._gscale = scale0.copy()
        want, want_scale = _relations_array_path(runner, full, d, skip)
        runner._gscale = scale0.copy()
        got = runner._relations(full, d, skip)
        assert got.tobytes() == want.tobytes()
        assert np.asarray(runner._gscale).tobytes() == want_scale.tobytes()


def test_a_component_is_not_asked_the_same_question_twice_and_nothing_changes(monkeypatch):
    """In an event iteration a component that kept its mode is not asked again when its mode, guards,
    probes and flags are the same; the run is bit-identical to one where every component is asked at every
    iteration, with fewer calls of `modes.decide`."""
    cm, t_end, opts = _bundled("synchroniser_actuation")
    calls = {"n": 0}
    real = events_mod.decide

    def counted(*a, **k):
        calls["n"] += 1
        return real(*a, **k)
    monkeypatch.setattr(events_mod, "decide", counted)
    fewer = ac.simulate(cm, t_end, **opts)
    n_fewer = calls["n"]

    class Forgetful(dict):                 # the iteration's memo of questions, holding none
        def get(self, key, default=None):
            return default
    monkeypatch.setattr(events_mod, "_Questions", Forgetful)
    calls["n"] = 0
    every = ac.simulate(cm, t_end, **opts)
    n_every = calls["n"]
    assert np.array_equal(fewer.t, every.t)
    for s in cm.state_names:
        assert np.array_equal(fewer[s], every[s])
    assert [str(e) for e in fewer.events] == [str(e) for e in every.events]
    assert fewer.modes.keys() == every.modes.keys()
    assert all(np.array_equal(fewer.modes[k], every.modes[k]) for k in fewer.modes)
    assert n_fewer < n_every


def test_parameter_terms_follow_the_parameters():
    """The parameter-only terms kept per parameter vector (`NumericModel.prepare`): runs with parameters
    A, B, A give A's, B's and A's results, B's bit for bit those of a model that never ran with A."""
    mod = importlib.import_module("acausal.models.dct_shift")
    opts = simulate_kwargs(mod)
    opts.pop("t_end")
    t_end = 0.3
    cm = ac.compile_model(mod.model())
    name = "drag_brg_input_odd_1.T_oil"              # the oil temperature: in the hoisted viscosity terms
    assert name in cm.numeric.param_names and cm.numeric.hoisted_names
    hot = {name: 393.15}                             # 120 degC
    ra1 = ac.simulate(cm, t_end, **opts)
    rb = ac.simulate(cm, t_end, params=hot, **opts)
    ra2 = ac.simulate(cm, t_end, **opts)
    other = ac.compile_model(mod.model(), cache=False)
    fresh_b = ac.simulate(other, t_end, params=hot, **opts)
    for s in cm.state_names:
        assert np.array_equal(ra1[s], ra2[s])
        assert np.array_equal(rb[s], fresh_b[s])
    # the temperature changes the drag, so B is another run
    assert not all(np.array_equal(ra1[s], rb[s]) for s in cm.state_names)


def test_one_by_one_step_is_lapacks_least_squares_step():
    """The initial solve's 1 x 1 step in closed form, -r * (1 / J), is what `np.linalg.lstsq` gives, bit for
    bit, over twelve decades of J and r and both signs; a zero, infinite or NaN J or r goes to lstsq."""
    rng = np.random.default_rng(17)
    for _ in range(5000):
        J = np.array([[rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-6, 6)]])
        r = np.array([rng.normal() * 10.0 ** rng.uniform(-12, 6)])
        assert initial_mod._one_by_one(J, r)
        want = np.linalg.lstsq(J, -r, rcond=None)[0][0]
        assert -float(r[0]) * (1.0 / float(J[0, 0])) == want
    for j, v in ((0.0, 1.0), (np.inf, 1.0), (np.nan, 1.0), (1.0, np.inf), (1.0, np.nan), (-0.0, 2.0)):
        assert not initial_mod._one_by_one(np.array([[j]]), np.array([v]))
