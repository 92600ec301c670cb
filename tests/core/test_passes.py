"""Unit tests of the compiler passes, each on a small hand-built input.

flatten -> eliminate_aliases -> build_incidence / analyze_structure (check_balance, pantelides,
dummy derivatives, BLT, tearing) -> reduce_system -> generate, and the on-disk cache.
"""

import hashlib
import pickle

import numpy as np
import pytest
import symengine as se

import acausal as ac
from acausal.compiler import cache as ac_cache
from acausal import Component, Eq, Parameter, Variable, der
from acausal.compiler.aliases import eliminate_aliases
from acausal.compiler.codegen import generate
from acausal.errors import StructurallySingularError, UnbalancedModelError
from acausal.compiler.flatten import flatten
from acausal.compiler.templates import template_of
from acausal.compiler.incidence import build_incidence
from acausal.compiler.ir import Incidence
from acausal.compiler.index_reduction import dummy_derivatives, pantelides
from acausal.compiler.ir import Assign
from acausal.compiler.reduce import reduce_system
from acausal.compiler.structure import analyze_structure, check_balance
from acausal.library.rotational import Fixed, IdealGear, Inertia, SpringDamper, Torque

F = frozenset


def oscillator_model(J=2.0, c=50.0, d=1.5, name="osc_passes"):
    m = ac.Model(name)
    fixed = m.add(Fixed("fixed"))
    sd = m.add(SpringDamper("sd", c=c, d=d))
    body = m.add(Inertia("body", J=J))
    m.connect(fixed.flange, sd.flange_a)
    m.connect(sd.flange_b, body.flange_a)
    return m


@pytest.fixture(scope="module")
def flat():
    return flatten(oscillator_model())


# -- flatten --------------------------------------------------------------------------------------------------
def test_flatten_counts_equations_and_variables(flat):
    # Inertia 5 + SpringDamper (3 compliant + 2 relative states + 2 laws) 7 + Fixed 1 = 13 component equations;
    # two 2-port connection sets: 1 potential + 1 flow each; one free end (body.flange_b): tau = 0
    kinds = [e.kind for e in flat.equations]
    assert len(flat.equations) == 18
    assert kinds.count("component") == 13 and kinds.count("connect") == 4 and kinds.count("free_end") == 1
    # unknowns: Inertia 4 flange + phi, w, a; SpringDamper 4 flange + phi_rel, tau, w_rel, a_rel, loss_power; Fixed 2
    assert len(flat.variables) == 18
    assert set(flat.derivatives) == {"body.phi", "body.w", "sd.phi_rel", "sd.w_rel"}
    assert flat.derivatives["body.phi"] == "der(body.phi)"
    assert set(flat.parameters) == {"body.J", "sd.c", "sd.d", "sd.phi_rel0", "fixed.phi0"}
    assert flat.parameters["sd.c"].value == 50.0 and flat.parameters["sd.c"].unit == "N*m/rad"
    assert flat.variables["body.flange_a.tau"].kind == "flow"
    assert flat.variables["body.flange_a.phi"].kind == "potential"
    assert flat.variables["sd.phi_rel"].prefer_state
    assert flat.components == {"fixed": "Fixed", "sd": "SpringDamper", "body": "Inertia"}
    assert "18 equations" in str(flat)


def test_flatten_origins_and_free_ends(flat):
    assert flat.free_ends == ("body.flange_b",)
    assert "Free ends" in flat.report() and "body.flange_b" in flat.report()
    connect = [e for e in flat.equations if e.kind == "connect"]
    assert all("connect(" in e.origin for e in connect)
    # the origin points at the user's source line
    assert all("test_passes.py:" in e.origin for e in connect)
    assert any("connect(sd.flange_b, body.flange_a)" in e.origin and "sum of tau" in e.origin for e in connect)
    comp = [e for e in flat.equations if e.kind == "component"]
    assert {e.origin for e in comp} >= {"body: Inertia.equations[4]", "sd: SpringDamper.equations[5]",
                                        "fixed: Fixed.equations[0]"}
    free = [e for e in flat.equations if e.kind == "free_end"]
    assert free[0].origin == "free end body.flange_b (tau = 0)" and free[0].residual == se.Symbol("body.flange_b.tau")
    assert sorted(map(sorted, flat.connection_sets)) == [["body.flange_a", "sd.flange_b"],
                                                         ["fixed.flange", "sd.flange_a"]]


def test_flatten_multi_port_connection_set():
    """A node of 3 ports: 2 potential equations (spanning tree) and one flow sum of 3 terms."""
    m = ac.Model("node3")
    j1, j2, j3 = (m.add(Inertia(f"j{i}", J=1.0)) for i in (1, 2, 3))
    m.connect(j1.flange_b, j2.flange_a, j3.flange_a)
    fl = flatten(m)
    conn = [e for e in fl.equations if e.kind == "connect"]
    flows = [e for e in conn if "sum of tau" in e.origin]
    assert len(conn) == 3 and len(flows) == 1
    assert flows[0].residual.free_symbols == {se.Symbol("j1.flange_b.tau"), se.Symbol("j2.flange_a.tau"),
                                               se.Symbol("j3.flange_a.tau")}
    assert set(fl.free_ends) == {"j1.flange_a", "j2.flange_b", "j3.flange_b"}


def test_flatten_templates_are_shared_and_renamed():
    a, b = Inertia("a", J=1.0), Inertia("b", J=3.0)
    assert template_of(a) is template_of(b)
    m = ac.Model("two_bodies")
    m.add(a)
    m.add(b)
    fl = flatten(m)
    names = {s.name for e in fl.equations for s in e.residual.free_symbols}
    assert {"a.J", "b.J", "der(a.w)", "der(b.w)"} <= names
    assert not any(n in names for n in ("J", "w", "phi"))         # only dotted names after flattening
    assert fl.parameters["b.J"].value == 3.0


def test_flatten_classifies_inputs():
    m = ac.Model("inputs")
    bound = m.add(Torque("bound", tau=10 * ac.sin(ac.t)))
    ext = m.add(Torque("ext"))
    j = m.add(Inertia("j", J=1.0))
    m.connect(bound.flange, j.flange_a)
    m.connect(ext.flange, j.flange_b)
    fl = flatten(m, ["ext.tau"])
    assert fl.inputs["ext.tau"].external and fl.inputs["ext.tau"].binding is None
    assert not fl.inputs["bound.tau"].external
    assert fl.inputs["bound.tau"].binding == 10 * se.sin(se.Symbol("t"))
    assert "ext.tau" not in fl.variables and "External inputs: ext.tau" in fl.report()
    with pytest.raises(TypeError):
        flatten("not a model")


# -- alias elimination ----------------------------------------------------------------------------------------
def test_eliminate_aliases_removes_aliases_and_keeps_them_observed(flat):
    n_eq, n_var = len(flat.equations), len(flat.variables)
    out = eliminate_aliases(flat)
    # pure: the input is untouched
    assert len(flat.equations) == n_eq and len(flat.variables) == n_var and flat.observed == ()
    observed = dict(out.observed)
    removed = set(flat.variables) - set(out.variables)
    assert removed and removed <= set(observed)
    assert len(flat.equations) - len(out.equations) == len(removed)
    # every differentiated variable survives (the states are chosen among them)
    assert set(out.derivatives) == set(flat.derivatives)
    # concrete aliases of the connection and the free end
    assert observed["body.flange_a.phi"] == se.Symbol("body.phi")
    assert observed["sd.flange_b.phi"] == se.Symbol("body.phi")
    assert observed["body.flange_b.tau"] == 0
    assert observed["fixed.flange.phi"] == se.Symbol("fixed.phi0")      # fixed by a parameter
    assert observed["sd.flange_a.tau"] == -se.Symbol("sd.tau")
    # observed expressions only use what is left (unknowns, parameters)
    allowed = set(out.variables) | set(out.derivatives.values()) | set(out.parameters)
    for name, expr in out.observed:
        assert {s.name for s in expr.free_symbols} <= allowed, name
    # no remaining equation mentions an eliminated variable
    for e in out.equations:
        assert not ({s.name for s in e.residual.free_symbols} & removed)


# -- incidence and structure on hand-built inputs ------------------------------------------------------------
def make_incidence(names, der_of, rows, prefer=None):
    return Incidence(tuple(names), tuple(der_of), tuple(rows), tuple(f"eq{i}" for i in range(len(rows))),
                     tuple(prefer or (False,) * len(names)))


def test_build_incidence_marks_linear_and_nonlinear_occurrences(flat):
    inc = build_incidence(eliminate_aliases(flat))
    idx = {n: i for i, n in enumerate(inc.var_names)}
    for k, o in enumerate(inc.eq_origins):
        if o == "body: Inertia.equations[4]":         # J*a - flange_a.tau - flange_b.tau (aliased: J*a + sd.tau)
            row = inc.eqs[k]
            assert row[idx["body.a"]] == F() and row[idx["sd.tau"]] == F()
        if o == "sd: SpringDamper.equations[6]":      # loss_power = d * w_rel^2: nonlinear in w_rel
            row = inc.eqs[k]
            assert row[idx["sd.w_rel"]] is None and row[idx["sd.loss_power"]] == F()
    assert inc.der_of[idx["body.w"]] == idx["der(body.w)"]
    assert inc.prefer_state[idx["sd.phi_rel"]] and not inc.prefer_state[idx["body.phi"]]


def test_analyze_structure_of_a_small_ode():
    # x' = -x ; y = x^2 ; z^3 + z = y   (unknowns x, y, z, der(x))
    inc = make_incidence(["x", "y", "z", "der(x)"], [3, -1, -1, -1],
                         [{3: F(), 0: F()}, {1: F(), 0: None}, {2: None, 1: F()}])
    sa = analyze_structure(inc, "ode")
    assert sa.state_names == ["x"] and sa.dummies == () and sa.n_differentiated == 0 and sa.index == 1
    assert all(len(b.eqs) == 1 for b in sa.blocks) and len(sa.blocks) == 3
    assert sa.matching == {0: 3, 1: 1, 2: 2}
    order = [b.vars[0] for b in sa.blocks]
    assert order.index(1) < order.index(2)                      # z needs y
    by_var = {b.vars[0]: b for b in sa.blocks}
    assert by_var[3].solvable and by_var[1].solvable          # linear in their unknowns: explicit
    assert not by_var[2].solvable                             # z^3 + z = y: solved numerically


def test_analyze_structure_tears_an_algebraic_loop():
    # u + v = x ; u - v = 0 ; x' = -u   ->  one 2x2 block for (u, v), solved after the state x
    inc = make_incidence(["x", "u", "v", "der(x)"], [3, -1, -1, -1],
                         [{1: F(), 2: F(), 0: F()}, {1: F(), 2: F()}, {3: F(), 1: F()}])
    sa = analyze_structure(inc, "loop")
    assert sa.state_names == ["x"]
    loops = [b for b in sa.blocks if len(b.eqs) > 1]
    assert len(loops) == 1
    blk = loops[0]
    assert set(blk.vars) == {1, 2} and set(blk.eqs) == {0, 1}
    assert len(blk.tear_vars) == 1 and len(blk.residual_eqs) == 1 and len(blk.inner) == 1
    order = [b.vars for b in sa.blocks]
    assert order.index(blk.vars) < order.index((3,))            # der(x) needs u
    assert "1 algebraic loops" in str(sa) and "tear variables" in sa.report()


def test_check_balance_diagnoses_missing_and_extra_equations():
    # 3 unknowns, 2 equations
    inc = make_incidence(["a", "b", "c"], [-1, -1, -1], [{0: F(), 1: F()}, {1: F()}])
    with pytest.raises(UnbalancedModelError) as ei:
        check_balance(inc, "under", free_ends=("x.flange",))
    msg = str(ei.value)
    assert "'under' has 2 equations for 3 unknowns (1 missing)" in msg
    assert "c" in ei.value.problems[0] and "Free ends" in msg and "x.flange" in msg
    # 1 unknown, 2 equations
    inc = make_incidence(["a"], [-1], [{0: F()}, {0: F()}])
    with pytest.raises(UnbalancedModelError) as ei:
        check_balance(inc, "over")
    assert "(1 too many)" in str(ei.value) and ("eq0" in str(ei.value) or "eq1" in str(ei.value))
    # balanced counts, singular structure: b appears nowhere
    inc = make_incidence(["a", "b"], [-1, -1], [{0: F()}, {0: None}])
    with pytest.raises(StructurallySingularError) as ei:
        check_balance(inc, "singular")
    assert "b" in ei.value.problems[0] and "eq" in str(ei.value)
    # x and der(x) count as one unknown (Modelica counting)
    inc = make_incidence(["x", "der(x)"], [1, -1], [{1: F(), 0: F()}])
    assert check_balance(inc, "ode") is None


def pendulum_incidence():
    # x' = vx ; y' = vy ; vx' = -T x ; vy' = -T y - g ; x^2 + y^2 = L^2
    names = ["x", "y", "vx", "vy", "T", "der(x)", "der(y)", "der(vx)", "der(vy)"]
    x, y, vx, vy, T, dx, dy, dvx, dvy = range(9)
    rows = [{dx: F(), vx: F()}, {dy: F(), vy: F()},
            {dvx: F(), T: F({x}), x: F({T})}, {dvy: F(), T: F({y}), y: F({T})},
            {x: None, y: None}]
    return make_incidence(names, [dx, dy, dvx, dvy, -1, -1, -1, -1, -1], rows)


def test_pantelides_on_the_pendulum():
    inc = pendulum_incidence()
    pr = pantelides(inc)
    diffs = {}
    for src, k in pr.equations:
        diffs[src] = max(diffs.get(src, 0), k)
    # the constraint twice, the two velocity definitions once, nothing else (classic result)
    assert diffs == {0: 1, 1: 1, 2: 0, 3: 0, 4: 2}
    assert len(pr.equations) == 9
    assert {"der(der(x))", "der(der(y))"} <= set(pr.var_names)
    dd = dummy_derivatives(pr, inc.prefer_state)
    assert len(dd) == 4                     # one per differentiated equation
    sa = analyze_structure(inc, "pendulum")
    assert sa.index == 3 and sa.n_differentiated == 4
    assert len(sa.states) == 2             # one degree of freedom: an angle-like and a speed-like state
    names = set(sa.state_names)
    assert len(names & {"x", "y"}) == 1 and len(names & {"vx", "vy"}) == 1


def gear_incidence(prefer_b=False):
    # two inertias through a rigid gear:
    # pa' = wa ; Ja wa' = Tsrc + ta ; pb' = wb ; Jb wb' = tb ; pa = r pb ; r ta + tb = 0
    names = ["pa", "wa", "pb", "wb", "ta", "tb", "der(pa)", "der(wa)", "der(pb)", "der(wb)"]
    pa, wa, pb, wb, ta, tb, dpa, dwa, dpb, dwb = range(10)
    rows = [{dpa: F(), wa: F()}, {dwa: F(), ta: F()}, {dpb: F(), wb: F()}, {dwb: F(), tb: F()},
            {pa: F(), pb: F()}, {ta: F(), tb: F()}]
    prefer = [False] * 10
    if prefer_b:
        prefer[pb] = prefer[wb] = True
    return make_incidence(names, [dpa, dwa, dpb, dwb, -1, -1, -1, -1, -1, -1], rows, prefer)


@pytest.mark.parametrize("prefer_b", [False, True])
def test_pantelides_on_a_rigid_gear(prefer_b):
    inc = gear_incidence(prefer_b)
    pr = pantelides(inc)
    diffs = {}
    for src, k in pr.equations:
        diffs[src] = max(diffs.get(src, 0), k)
    assert diffs == {0: 1, 1: 0, 2: 1, 3: 0, 4: 2, 5: 0}
    sa = analyze_structure(inc, "gear")
    assert sa.index == 3 and len(sa.states) == 2 and len(sa.dummies) == 4
    names = set(sa.state_names)
    assert len(names & {"pa", "pb"}) == 1 and len(names & {"wa", "wb"}) == 1
    if prefer_b:
        assert names == {"pb", "wb"}       # prefer_state is honoured


# -- reduce and codegen ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def osc_compiled():
    return ac.compile_model(oscillator_model(), cache=False)


def test_reduce_and_codegen_states_and_doc(osc_compiled):
    cm = osc_compiled
    assert set(cm.reduced.states) == {"sd.phi_rel", "sd.w_rel"}       # MSL: relative states preferred
    assert list(cm.reduced.states) == cm.structure.state_names == list(cm.numeric.state_names) == cm.state_names
    doc = cm.numeric.doc
    assert f"States (2): {', '.join(cm.numeric.state_names)}" in doc
    assert "model 'osc_passes'" in doc and "body.J" in doc
    assert cm.numeric.n_states == 2 and cm.numeric.input_names == ()
    # every assignment points back to user code
    assert all(isinstance(it, Assign) for it in cm.reduced.rhs_items)
    assert all(it.origin for it in cm.reduced.rhs_items + cm.reduced.observed_items)


def _work_vector(cm, t, x, params):
    num = cm.numeric
    W = np.zeros(num.n_slots)
    xs, us, ps, ds, zs = num.slices()
    W[0] = W[1] = t
    W[xs] = x
    W[ps] = [params.get(n, v) for n, v in zip(num.param_names, cm.parameter_defaults)]
    return W


def test_generated_rhs_and_jacobian_match_the_hand_derived_ode(osc_compiled):
    """J phi'' = -c (phi - phi_rel0) - d phi'  with phi = sd.phi_rel (flange_a is fixed at 0)."""
    cm = osc_compiled
    num = cm.numeric
    i_phi, i_w = num.state_names.index("sd.phi_rel"), num.state_names.index("sd.w_rel")
    rng = np.random.default_rng(1)
    for _ in range(5):
        J, c, d, p0 = rng.uniform(0.5, 3), rng.uniform(10, 100), rng.uniform(0, 5), rng.uniform(-0.1, 0.1)
        phi, w = rng.normal(size=2)
        x = np.zeros(2)
        x[i_phi], x[i_w] = phi, w
        W = _work_vector(cm, 0.3, x, {"body.J": J, "sd.c": c, "sd.d": d, "sd.phi_rel0": p0})
        dx = num.evaluate(W.copy())[:2]
        assert dx[i_phi] == pytest.approx(w, rel=1e-13, abs=1e-13)
        assert dx[i_w] == pytest.approx(-(c * (phi - p0) + d * w) / J, rel=1e-12)
        Jac = num.jacobian(W.copy())
        expected = np.zeros((2, 2))
        expected[i_phi, i_w] = 1.0
        expected[i_w, i_phi], expected[i_w, i_w] = -c / J, -d / J
        np.testing.assert_allclose(Jac, expected, rtol=1e-12, atol=1e-14)


def test_observed_function_gives_every_declared_variable(osc_compiled):
    cm = osc_compiled
    obs = cm.numeric.observed_function()
    W = np.repeat(_work_vector(cm, 0.0, np.array([0.0, 0.0]), {})[:, None], 3, axis=1)
    W[2 + cm.numeric.state_names.index("sd.phi_rel")] = [0.0, 0.1, -0.2]
    out = obs(W)
    for name in cm.flat.variables:
        assert name in out, name
    # physics of the observed values: body angle = relative angle (fixed at 0), torque into body = -c phi
    np.testing.assert_allclose(out["body.phi"], [0.0, 0.1, -0.2])
    np.testing.assert_allclose(out["body.flange_a.tau"], [0.0, -5.0, 10.0])
    np.testing.assert_allclose(out["body.a"], [0.0, -2.5, 5.0])


def test_generate_is_repeatable(osc_compiled):
    cm = osc_compiled
    again = generate(cm.reduced)
    assert again.state_names == cm.numeric.state_names and again.param_names == cm.numeric.param_names
    W = _work_vector(cm, 0.0, np.array([0.05, -0.3]), {})
    np.testing.assert_array_equal(again.evaluate(W.copy()), cm.numeric.evaluate(W.copy()))


def test_reduce_system_differentiates_the_gear_constraint():
    m = ac.Model("gear_reduce")
    src = m.add(Torque("src", tau=3.0))
    ja, gear, jb = m.add(Inertia("ja", J=0.1)), m.add(IdealGear("gear", ratio=4.0)), m.add(Inertia("jb", J=2.0))
    m.connect(src.flange, ja.flange_a)
    m.connect(ja.flange_b, gear.flange_a)
    m.connect(gear.flange_b, jb.flange_a)
    fa = eliminate_aliases(flatten(m))
    sa = analyze_structure(build_incidence(fa), "gear_reduce")
    assert max(k for _, k in sa.equations) == 2 and len(sa.states) == 2
    red = reduce_system(fa, sa)
    diffed = [o for o, _ in red.equations if "[d/dt x2]" in o]
    assert diffed and all("gear: IdealGear.equations[0]" in o for o in diffed)
    num = generate(red)
    W = np.zeros(num.n_slots)
    xs, us, ps, ds, zs = num.slices()
    defaults = {"ja.J": 0.1, "jb.J": 2.0, "gear.ratio": 4.0}
    W[ps] = [defaults.get(n, 0.0) for n in num.param_names]
    num.prepare(W)                                   # the parameter-only terms of the new parameters
    dx = dict(zip(num.state_names, num.evaluate(W)[:2]))
    speed = [n for n in num.state_names if n.endswith(".w")][0]
    expected = {"jb.w": 4.0 * 3.0 / (0.1 * 16 + 2.0), "ja.w": 16.0 * 3.0 / (0.1 * 16 + 2.0)}[speed]
    assert dx[speed] == pytest.approx(expected, rel=1e-12)


# -- the on-disk cache ----------------------------------------------------------------------------------------
def test_cache_store_load_and_corruption(tmp_path):
    key = ac_cache.key_of("some signature")
    assert key != ac_cache.key_of("another signature") and len(key) == 32
    assert ac_cache.load(key, tmp_path) is None                          # absent
    assert ac_cache.store(key, {"answer": 42}, tmp_path)
    assert ac_cache.load(key, tmp_path)["answer"] == 42
    path = tmp_path / f"{key}.pkl"
    data = bytearray(path.read_bytes())
    data[-5] ^= 0xFF                                                      # flip one payload byte
    path.write_bytes(bytes(data))
    assert ac_cache.load(key, tmp_path) is None and not path.exists()   # detected and removed
    assert ac_cache.store(key, {"answer": 42}, tmp_path)
    path.write_bytes(path.read_bytes()[:40])                              # truncated
    assert ac_cache.load(key, tmp_path) is None and not path.exists()
    path.write_bytes(b"not a cache file at all")                          # bad header
    assert ac_cache.load(key, tmp_path) is None and not path.exists()


def test_cache_rejects_stale_entries(tmp_path):
    """An entry written by another compiler version (valid checksum, other code_version) is not trusted."""
    key = ac_cache.key_of("stale")
    payload = pickle.dumps({"answer": 1, "code_version": "0000000000000000"})
    (tmp_path / f"{key}.pkl").write_bytes(b"ACAUSAL1" + hashlib.sha256(payload).digest() + payload)
    assert ac_cache.load(key, tmp_path) is None
    assert not (tmp_path / f"{key}.pkl").exists()


def test_cache_dir_follows_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("ACAUSAL_CACHE_DIR", str(tmp_path))
    assert ac_cache.cache_dir() == tmp_path
    assert ac_cache.cache_dir(tmp_path / "x") == tmp_path / "x"


def test_compile_cache_hit_and_rebuild_after_corruption(tmp_path):
    c1 = ac.compile_model(oscillator_model(name="cached_osc"), cache=True, cache_dir=tmp_path)
    assert not c1.from_cache
    files = [f for f in tmp_path.glob("*.pkl") if ".stages." not in f.name]   # main part (+ a stages part)
    assert len(files) == 1 and len(list(tmp_path.glob("*.stages.pkl"))) == 1
    c2 = ac.compile_model(oscillator_model(name="cached_osc"), cache=True, cache_dir=tmp_path)
    assert c2.from_cache and "cache_load" in c2.timings and "flatten" not in c2.timings
    # the compiler stages are read from the cache on first access, for inspection
    assert len(c2.flat.equations) == len(c1.flat.equations)
    assert c2.structure.state_names == c1.structure.state_names
    assert c2.state_names == c1.state_names
    # the cached model simulates the same physics (closed form of the undamped case, via params)
    for cm in (c1, c2):
        res = ac.simulate(cm, 1.0, x0={"body.phi": 0.1}, params={"sd.d": 0.0}, n_points=21, rtol=1e-10,
                          atol=1e-12)
        assert np.max(np.abs(res["body.phi"] - 0.1 * np.cos(5.0 * res.t))) <= 1e-8
    # corrupt the entry: the next compile rebuilds (and rewrites a valid entry)
    data = bytearray(files[0].read_bytes())
    data[len(data) // 2] ^= 0xFF
    files[0].write_bytes(bytes(data))
    c3 = ac.compile_model(oscillator_model(name="cached_osc"), cache=True, cache_dir=tmp_path)
    assert not c3.from_cache
    c4 = ac.compile_model(oscillator_model(name="cached_osc"), cache=True, cache_dir=tmp_path)
    assert c4.from_cache


def test_cache_hit_uses_the_new_parameter_values(tmp_path):
    """Parameter values are not part of the key, but a hit must use the values of the model passed in."""
    ac.compile_model(oscillator_model(J=2.0, d=0.0, name="osc_values"), cache_dir=tmp_path)
    cm = ac.compile_model(oscillator_model(J=8.0, d=0.0, name="osc_values"), cache_dir=tmp_path)
    assert cm.from_cache
    res = ac.simulate(cm, 1.0, x0={"body.phi": 0.1}, n_points=21, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["body.phi"] - 0.1 * np.cos(np.sqrt(50.0 / 8.0) * res.t))) <= 1e-8


def test_cache_distinguishes_structure(tmp_path):
    a = ac.compile_model(oscillator_model(name="osc_struct"), cache_dir=tmp_path)
    m = oscillator_model(name="osc_struct")
    m.add(Inertia("extra", J=1.0))                                    # one more (free) body
    b = ac.compile_model(m, cache_dir=tmp_path)
    assert not b.from_cache and len(b.state_names) == len(a.state_names) + 2


def _decay_model(start):
    class CachedDecay(Component):
        """x' = -k x."""

        k = Parameter(unit="1/s", doc="Decay rate")
        x = Variable(unit="1", doc="Decaying quantity", start=start)

        def equations(self):
            return [Eq(der(self.x), -self.k * self.x)]

    m = ac.Model("cached_decay")
    m.add(CachedDecay("dc", k=1.0))
    return m


def test_cache_key_includes_variable_start_values(tmp_path):
    ac.compile_model(_decay_model(1.0), cache_dir=tmp_path)
    cm = ac.compile_model(_decay_model(5.0), cache_dir=tmp_path)
    res = ac.simulate(cm, 1.0, n_points=11, rtol=1e-10, atol=1e-12)
    assert res["dc.x"][0] == 5.0
    assert np.max(np.abs(res["dc.x"] - 5.0 * np.exp(-res.t))) <= 1e-8
