"""The short cuts the compiler takes for the common case, against independent answers.

`safe_diff` returns a derivative without the Derivative/Piecewise clean-up when it has neither (one scan):
checked against sympy's differentiation at random points, on both sides of that test (plain expressions,
Piecewise, Max/Abs). `build_incidence` decides "solvable for v" from the derivative in one scan when it has no
Piecewise or Derivative: checked on equations whose answer is derived by hand.
`atoms` (`acausal.compiler.symbolic`) finds what symengine's `expr.atoms` finds while visiting each distinct
subexpression once: checked against symengine's own call (the same set, iterated in the same order, since
relations and time events are numbered in that order) on expressions that share subexpressions and on every
expression of four bundled models, and, where symengine's call would walk 2**40 paths, against the answer
known by construction.
The BLT (`structure.blt`) and the graphs of flatten and alias elimination (`compiler.graphs`) no longer use
networkx: their blocks, components and breadth-first edges are checked against networkx's on random graphs,
and the alias classes of bundled models against classes computed with networkx. Derivatives 1 and -1 in the
incidence, the printer's numbers and the LLVM level from a bounded operation count: against answers by hand
or the full count. The cache across processes: a second process loads the chain the first stored (the same
source, states and simulation, bit for bit), and an edited component file is a new key. The systems'
records, pickled as columns for the cache entry: every stage of four models through a round trip, field by
field, and the cases that are pickled as they are.
"""

from __future__ import annotations

import numpy as np
import pytest
import symengine as se
import sympy

import acausal as ac

from acausal.compiler.incidence import build_incidence
from acausal.compiler.ir import FlatEquation, FlatSystem, VarInfo
from acausal.compiler.symbolic import atoms, safe_diff

x, y, a = se.symbols("x y a")


@pytest.mark.parametrize("expr", [
    3 * x ** 2 * y - a / x + 7,                      # the plain case (no Piecewise, no Derivative)
    se.sin(a * x) * se.exp(-y * x),
    se.Piecewise((2 * x * y, se.Lt(y, 0)), (x * y + x * y, True)),   # equal branches after diff: tidied
    se.Piecewise((x ** 2, se.Lt(x, a)), (a * x, True)),
    se.Abs(x - y) * a,                               # rewritten as a Piecewise to differentiate
    se.Max(x * a, y) + x,
])
def test_safe_diff_matches_sympy(expr):
    d = safe_diff(expr, x)
    assert d is not None and not d.atoms(se.Derivative)
    real = {n: sympy.Symbol(n, real=True) for n in "xya"}
    sp = sympy.sympify(expr)
    ref = sympy.diff(sp.xreplace({s: real[s.name] for s in sp.free_symbols}), real["x"])
    rng = np.random.default_rng(3)
    for _ in range(12):
        vals = {"x": rng.uniform(-2, 2), "y": rng.uniform(-2, 2), "a": rng.uniform(0.5, 2)}
        got = float(d.subs({se.Symbol(k): v for k, v in vals.items()}))
        want = float(ref.subs({real[k]: v for k, v in vals.items()}))
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_safe_diff_collapses_equal_branches_and_zeroes_foreign_max():
    pw = se.Piecewise((3 * x, se.Lt(y, 0)), (3 * x, True))
    assert safe_diff(pw * y, x) == 3 * y                 # d/dx: both branches 3*y, no Piecewise left
    assert safe_diff(se.Max(y, a) + x, x) == 1           # d Max(y, a)/dx = 0 although x is not in it


def _flat(residuals, names):
    eqs = tuple(FlatEquation(r, f"eq{i}") for i, r in enumerate(residuals))
    variables = {n: VarInfo(n, "variable", "", "", "c") for n in names}
    return FlatSystem("t", eqs, variables, {}, {}, {})


def test_incidence_solvability_by_hand():
    u, v, w = se.symbols("u v w")
    k = se.Symbol("k")                                   # a parameter (not an unknown)
    residuals = [
        k * u + v * w - 1,                               # u: coefficient k (solvable, no unknowns); v: w; w: v
        u ** 2 + v,                                      # u: coefficient 2u contains u -> not solvable
        se.Piecewise((0, se.Lt(v, 0)), (2, True)) * w + u,   # w: coefficient 0 in one branch -> never solved for
        3 * w - u * 0 + v - v,                           # symengine drops u and v: only w, coefficient 3
    ]
    inc = build_incidence(_flat(residuals, ["u", "v", "w"]))
    i = {n: j for j, n in enumerate(inc.var_names)}
    rows = inc.eqs
    assert rows[0] == {i["u"]: frozenset(), i["v"]: frozenset({i["w"]}), i["w"]: frozenset({i["v"]})}
    assert rows[1][i["u"]] is None and rows[1][i["v"]] == frozenset()
    assert rows[2][i["w"]] is None and rows[2][i["u"]] == frozenset()
    assert rows[3] == {i["w"]: frozenset()}
    # the generic values are the derivatives at a point: 2u and 1 in the second equation
    g = inc.generic
    assert g[1][i["v"]] == pytest.approx(1.0)
    assert g[0][i["v"]] > 0.6 and g[0][i["v"]] < 1.6    # w at the generic point, in [0.6, 1.6)


# -- atoms: symengine's atoms without re-walking shared subexpressions ---------------------------------------------

def _nested(levels):
    """e_0 = Piecewise((x, x < a), (y, True)), e_k = Piecewise((e_(k-1) + x, x < k), (e_(k-1) * y, True)): each
    level uses the one below twice, so the expression has `levels + 1` Piecewise nodes but 2**levels paths to
    the innermost one."""
    e = se.Piecewise((x, se.Lt(x, a)), (y, True))
    for k in range(1, levels + 1):
        e = se.Piecewise((e + x, se.Lt(x, k)), (e * y, True))
    return e


_KINDS = [(se.Piecewise,), (se.StrictLessThan, se.LessThan), (se.Derivative, se.Piecewise), (se.Symbol,),
          (se.Abs,), (se.Max, se.Min), (se.Function,), (se.RealDouble,), (se.floor,)]


def test_atoms_of_a_shared_subexpression_by_construction():
    """40 levels: 2**40 paths, which symengine's own atoms walks one by one; the answer is known by construction."""
    e = _nested(40)
    pws = atoms(e, se.Piecewise)
    assert len(pws) == 41
    assert {p.args[1] for p in pws} == {se.Lt(x, a)} | {se.Lt(x, k) for k in range(1, 41)}
    assert atoms(e, se.StrictLessThan, ordered=False) == {se.Lt(x, a)} | {se.Lt(x, k) for k in range(1, 41)}
    assert atoms(e, se.Symbol) == {x, y, a}
    assert atoms(e, se.Abs) == set()


@pytest.mark.parametrize("levels", [0, 3, 9])
def test_atoms_is_symengines_set_in_its_order_on_shared_expressions(levels):
    e = _nested(levels)
    d = e.diff(x)
    for expr in (e, d, se.Max(e, d) + se.Abs(e - y) * se.floor(d)):
        for kinds in _KINDS:
            assert list(atoms(expr, *kinds)) == list(expr.atoms(*kinds))
            assert atoms(expr, *kinds, ordered=False) == expr.atoms(*kinds)


@pytest.mark.parametrize("name", ["msl.backlash", "dct_shift", "clutch_hydraulics", "synchroniser_engagement"])
def test_atoms_is_symengines_set_in_its_order_on_model_expressions(name):
    """Every expression of a bundled model's reduced system (assignments, blocks, guards), every kind the
    compiler searches for: the same set as symengine's atoms, iterated in the same order (the order in which
    relations and time events are numbered)."""
    import importlib

    red = ac.compile_model(importlib.import_module("acausal.models." + name).model()).reduced
    exprs = []
    for it in list(red.rhs_items) + list(red.observed_items):
        exprs += [it.expr] if hasattr(it, "expr") else list(getattr(it, "A", ())) + list(getattr(it, "b", ()))
        exprs += list(getattr(it, "residuals", ()))
    for h in red.hybrid:
        exprs += list(h.guard_expressions())
    exprs = [e for e in exprs if isinstance(e, se.Basic)]
    assert len(exprs) > 20
    for e in exprs:
        for kinds in _KINDS:
            assert list(atoms(e, *kinds)) == list(e.atoms(*kinds))


# -- BLT and graphs: the orders networkx gave ------------------------------------------------------------------
# `structure.blt` and `compiler.graphs` replaced networkx's condensation, topological_sort, connected_components
# and bfs_edges; the blocks, connection equations and alias classes are numbered in the order those visit the
# graph, so the replacements are checked against networkx itself (an independent implementation).

def _blt_networkx(adj, matching_eq_var, unknown):
    """The BLT as it was computed with networkx (the implementation `structure.blt` replaced)."""
    import networkx as nx
    var_eq = {v: e for e, v in matching_eq_var.items()}
    g = nx.DiGraph()
    g.add_nodes_from(matching_eq_var)
    for e in matching_eq_var:
        for v in adj[e]:
            if v in unknown and v != matching_eq_var[e]:
                g.add_edge(var_eq[v], e)
    cond = nx.condensation(g)
    return [sorted(cond.nodes[c]["members"]) for c in nx.topological_sort(cond)]


def test_blt_is_networkx_condensation_in_topological_order():
    """1500 random matchings and dependency graphs: from no edges to dense ones (one large block), with
    unknowns outside the matched set (states) and repeated unknowns in an equation."""
    import random

    from acausal.compiler.structure import blt
    rng = random.Random(17)
    n_blocks = 0
    for _ in range(1500):
        n = rng.randint(1, 40)
        var_of = list(range(n))
        rng.shuffle(var_of)
        eqs = list(range(n))
        rng.shuffle(eqs)                                   # matching dicts in any equation order
        match = {e: var_of[e] for e in eqs}
        p = rng.choice([0.0, 0.03, 0.08, 0.2, 0.5])
        adj = [[v for v in range(n + 3) if rng.random() < p] + [var_of[e]] * rng.randint(1, 2) for e in range(n)]
        for row in adj:
            rng.shuffle(row)
        unknown = set(range(n))                            # n .. n+2: states, not unknowns
        got = blt(adj, match, unknown)
        assert got == _blt_networkx(adj, match, unknown)
        n_blocks += len(got)
    assert n_blocks > 10000                                # many small blocks, not only one big one


def test_graph_components_and_bfs_edges_are_networkx_ones():
    """Random undirected graphs (isolated nodes, repeated edges, self-loops, nodes added in any order): the
    components in the same order, the breadth-first edges from any node in the same order, an edge added
    twice keeping its place and the later data (as networkx's attributes do)."""
    import random

    import networkx as nx

    from acausal.compiler.graphs import Graph
    rng = random.Random(5)
    for _ in range(400):
        n = rng.randint(1, 30)
        nodes = [("p", k) for k in range(n)]
        rng.shuffle(nodes)
        g, h = Graph(), nx.Graph()
        for v in nodes[: rng.randint(0, n)]:               # some nodes first, the others through their edges
            g.add_node(v)
            h.add_node(v)
        for k in range(rng.randint(0, 2 * n)):
            a, b = rng.choice(nodes), rng.choice(nodes)
            g.add_edge(a, b, k)
            h.add_edge(a, b, data=k)
        for v in nodes:
            g.add_node(v)
            h.add_node(v)
        assert list(g.components()) == list(nx.connected_components(h))
        for v in rng.sample(nodes, min(3, n)):
            assert g.bfs_edges(v) == list(nx.bfs_edges(h, v))
        for a, b, data in h.edges(data="data"):
            assert g.adj[a][b] == data and g.adj[b][a] == data
        comp = next(iter(g.components()))
        assert g.incident_edges(comp) == {frozenset(e) for e in h.edges(comp)}


@pytest.mark.parametrize("name", ["msl.coupled_clutches", "dct_shift", "clutch_hydraulics"])
def test_alias_classes_are_the_networkx_ones_on_models(name):
    """Alias elimination's classes (representative, sign, equations used) on a bundled model's flat system,
    against the same classes computed on a networkx graph (the implementation before `compiler.graphs`)."""
    import importlib

    import networkx as nx

    from acausal.compiler import aliases
    from acausal.compiler.flatten import flatten
    flat = flatten(importlib.import_module("acausal.models." + name).model())
    unknown = set(flat.variables) | set(flat.derivatives.values())
    der_of = {d: v for v, d in flat.derivatives.items()}
    g, _ = aliases._alias_graph(flat, unknown, der_of)
    differentiated = set(flat.derivatives)
    got = aliases._classes(flat, g, differentiated)
    h = nx.Graph()
    for i, eq in enumerate(flat.equations):
        c = aliases._classify(eq.residual, unknown)
        if c is not None and c[0] == "var" and c[1] not in der_of and c[2] not in der_of:
            h.add_edge(c[1], c[2], sign=c[3], eq=i)

    def rank(v):                                       # the representative choice of `aliases._classes`
        info = flat.variables.get(v)
        return (0 if v in differentiated else 1, 0 if (info and info.prefer_state) else 1,
                aliases._KIND_RANK.get(info.kind, 4) if info else 4, v.count("."), len(v), v)
    root_of, sign_of, used = {}, {}, set()
    for nodes in nx.connected_components(h):
        root = min(nodes, key=rank)
        sign_of[root], root_of[root] = 1, root
        for a, b in nx.bfs_edges(h, root):
            sign_of[b] = sign_of[a] * h.edges[a, b]["sign"]
            root_of[b] = root
            used.add(h.edges[a, b]["eq"])
    assert len(root_of) > 20
    assert list(got[0].items()) == list(root_of.items()) and got[1] == sign_of and got[2] == used


# -- incidence, printing, LLVM level: short cuts with the same answers ---------------------------------------

def test_incidence_of_unit_derivatives_by_hand():
    """Derivatives 1 and -1 (taken from their type, without the scans): generic value exactly +-1, solvable
    with a coefficient free of unknowns; next to them a parameter coefficient and a nonlinear term."""
    u, v, w = se.symbols("u v w")
    k = se.Symbol("k")
    inc = build_incidence(_flat([u - v, w - u + k * v, v * w + 1], ["u", "v", "w"]))
    i = {n: j for j, n in enumerate(inc.var_names)}
    assert inc.eqs[0] == {i["u"]: frozenset(), i["v"]: frozenset()}
    assert inc.generic[0] == {i["u"]: 1.0, i["v"]: -1.0}
    assert inc.eqs[1] == {i["w"]: frozenset(), i["u"]: frozenset(), i["v"]: frozenset()}
    assert inc.generic[1][i["w"]] == 1.0 and inc.generic[1][i["u"]] == -1.0
    assert 0.6 <= inc.generic[1][i["v"]] < 1.6            # k at the generic point
    assert inc.eqs[2] == {i["v"]: frozenset({i["w"]}), i["w"]: frozenset({i["v"]})}


def test_numpy_printer_number_texts():
    """Numbers printed by the observed-variables printer: integers and rationals (their text is kept per
    printer) and doubles, 0.0 and -0.0 kept apart (equal numbers, different texts); then the printed source
    evaluated against the same arithmetic in floats."""
    from acausal.compiler.backends import NumpyPrinter
    names = {"x": "X", "y": "Y"}
    pr = NumpyPrinter(names)
    for _ in range(2):                                     # the second time from the printer's memory
        assert pr(se.Integer(-1)) == "-1.0" and pr(se.Integer(0)) == "0.0" and pr(se.Integer(7)) == "7.0"
        assert pr(se.Rational(1, 4)) == "0.25"
        assert pr(se.RealDouble(-0.0)) == "-0.0" and pr(se.RealDouble(0.0)) == "0.0"
        assert pr(se.RealDouble(0.0)) == "0.0" and pr(se.RealDouble(-0.0)) == "-0.0"
    e = -x + se.Rational(2, 3) * y - 3 * x * y + 7
    text = pr(e)
    X, Y = 0.7, -1.3
    assert eval(text, {"X": X, "Y": Y}) == pytest.approx(-X + 2 / 3 * Y - 3 * X * Y + 7, rel=1e-15)


def test_llvm_level_from_the_bounded_operation_count():
    """`_lambdify` sums operation counts only up to the bound `llvm_opt_level` compares with: the same level
    as from the full count, for sizes around both bounds (300 outputs; 8000 and 400 000 operations)."""
    from acausal.compiler.backends import _op_count, llvm_opt_level
    z = se.Symbol("z")
    big = se.Add(*[se.Symbol(f"s{j}") * z for j in range(1000)])        # about 2000 operations
    for n_out, n_big in [(10, 0), (10, 5), (301, 0), (301, 3), (301, 4), (300, 5), (200, 210), (5, 250)]:
        exprs = [z + 1] * n_out + [big] * n_big
        full = sum(se.count_ops(e) for e in exprs)
        bounded = _op_count(exprs, 8000 if len(exprs) > 300 else 400_000)
        assert llvm_opt_level(len(exprs), bounded) == llvm_opt_level(len(exprs), full), (n_out, n_big)


# -- the cache across processes ------------------------------------------------------------------------------

_CHILD = r"""
import hashlib, json, sys
sys.path[:0] = [{root!r}, {extra!r}]
import numpy as np
import acausal as ac
{build}
cm = ac.compile_model(model, cache=True, cache_dir={cache!r})
res = ac.simulate(cm, 0.02, n_points=11)
h = lambda b: hashlib.sha1(b).hexdigest()
num = cm.numeric
print(json.dumps({{"from_cache": cm.from_cache, "obs": h(num.obs_source.encode()), "states": list(num.state_names),
                  "x": h(np.ascontiguousarray(res.x).tobytes()), "t": h(np.ascontiguousarray(res.t).tobytes())}}))
"""


def _child(tmp_path, build, extra=""):
    import json
    import subprocess
    import sys
    from pathlib import Path
    root = str(Path(__file__).resolve().parents[2])
    code = _CHILD.format(root=root, extra=extra or root, build=build, cache=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_loads_the_chain_the_first_stored(tmp_path):
    """B1's chain (N = 100): a second process compiles it from the entry the first stored, with the same
    observed-variables source, states and simulation, bit for bit."""
    build = "from benchmarks.chain import build_chain\nmodel = build_chain(100)"
    first = _child(tmp_path, build)
    second = _child(tmp_path, build)
    assert not first["from_cache"] and second["from_cache"]
    assert {k: v for k, v in first.items() if k != "from_cache"} == \
        {k: v for k, v in second.items() if k != "from_cache"}
    assert len(first["states"]) == 200


def test_edited_component_file_gives_a_new_cache_key(tmp_path):
    """A component class from a module file: the same file is found in the cache by a second process; any
    edit of the file (here a comment) is a new key, then found again."""
    mod = tmp_path / "mods"
    mod.mkdir()
    src = ('"""A test component module."""\n# revision 1\nfrom acausal.library.rotational import Inertia\n\n\n'
           'class EditedInertia(Inertia):\n    """An inertia from a file that the test edits."""\n')
    (mod / "edited_component.py").write_text(src)
    build = ("from edited_component import EditedInertia\n"
             "from acausal.library.rotational import Fixed, SpringDamper\n"
             "model = ac.Model('edited')\n"
             "f = model.add(Fixed('f')); sd = model.add(SpringDamper('sd', c=100.0, d=1.0))\n"
             "j = model.add(EditedInertia('j', J=0.5))\n"
             "model.connect(f.flange, sd.flange_a); model.connect(sd.flange_b, j.flange_a)")
    runs = [_child(tmp_path, build, str(mod)), _child(tmp_path, build, str(mod))]
    (mod / "edited_component.py").write_text(src.replace("# revision 1", "# revision 2"))
    runs += [_child(tmp_path, build, str(mod)), _child(tmp_path, build, str(mod))]
    assert [r["from_cache"] for r in runs] == [False, True, False, True]
    assert len({r["x"] for r in runs}) == 1                 # the same physics every time
    assert len(list((tmp_path / "cache").glob("*.stages.pkl"))) == 2


# -- the cache entry: systems pickle their records as columns --------------------------------------------------

def _same_records(a, b, path=""):
    """a and b equal field by field, of the same classes with their attributes in the same order (objects
    without a value equality, component instances and parameter declarations, by class only)."""
    import dataclasses
    assert type(a) is type(b), path
    if dataclasses.is_dataclass(a):
        assert list(a.__dict__) == list(b.__dict__), path
        for k in a.__dict__:
            _same_records(a.__dict__[k], b.__dict__[k], f"{path}.{k}")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (u, w) in enumerate(zip(a, b)):
            _same_records(u, w, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _same_records(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, (se.Basic, str, int, float, bool, type(None), frozenset)):
        assert a == b or a != a, (path, a, b)


@pytest.mark.parametrize("name", ["chain", "dct_shift", "clutch_hydraulics", "synchroniser_engagement"])
def test_systems_pickle_their_records_as_columns_and_load_the_same(name):
    """Every stage of a compiled model through a pickle round trip: the same systems, records and values; the
    records (equations, variable and parameter records, assignments, blocks) went as columns."""
    import importlib
    import pickle

    from acausal.compiler import ir
    if name == "chain":
        from benchmarks.chain import build_chain
        model = build_chain(30)
    else:
        model = importlib.import_module("acausal.models." + name).model()
    cm = ac.compile_model(model, cache=False)
    stages = {"flat": cm.flat, "flat_aliased": cm.flat_aliased, "structure": cm.structure,
              "reduced": cm.reduced, "runtime": cm.runtime}
    back = pickle.loads(pickle.dumps(stages, protocol=pickle.HIGHEST_PROTOCOL))
    for k, v in stages.items():
        _same_records(v, back[k], k)
    _, (cls, state, packed) = cm.flat.__reduce__()
    assert cls is ir.FlatSystem and {"equations", "variables", "parameters"} <= set(packed)
    assert state["equations"] is None and packed["equations"][2][0] == "columns"


class _SubEquation(FlatEquation):
    """A subclass of a record: not pickled as columns (they rebuild the exact class)."""


def test_record_columns_fall_back_to_plain_pickling():
    """A tuple of mixed record types, a record subclass or a record with an extra attribute is pickled as it
    is (and loads as it was); an empty tuple goes as (empty) columns."""
    import pickle
    from dataclasses import replace

    extra = FlatEquation(x - 1, "extra")
    object.__setattr__(extra, "note", "kept")
    for eqs, plain in [((FlatEquation(x, "a"), _SubEquation(y, "b")), True),
                       ((FlatEquation(x, "a"), extra), True), ((), False), ((FlatEquation(y, "c"),), False)]:
        flat = replace(_flat([x + y], ["x", "y"]), equations=eqs)
        _, (_, state, packed) = flat.__reduce__()
        assert ("equations" not in packed and state["equations"] is eqs) if plain else "equations" in packed
        back = pickle.loads(pickle.dumps(flat))
        assert type(back.equations) is tuple
        assert [type(e) for e in back.equations] == [type(e) for e in eqs]
        assert [e.__dict__ for e in back.equations] == [e.__dict__ for e in eqs]


# -- systems without conditions: FlatSystem.conditions ---------------------------------------------------------

class _QuadraticDrag(ac.Component):
    """A drag torque to ground, tau = d |w| w: non-smooth (Abs), no relation."""

    flange = ac.RotationalFlange(doc="Flange")
    d = ac.Parameter(unit="N*m*s**2/rad**2", doc="Drag coefficient", default=0.2)
    w = ac.Variable(unit="rad/s", doc="Speed")

    def equations(self):
        return [ac.Eq(self.w, ac.der(self.flange.phi)), ac.Eq(self.flange.tau, self.d * ac.Abs(self.w) * self.w)]


def _drag_model(tau, J_expr=None):
    from acausal.library.rotational import Inertia, Torque
    m = ac.Model("drag_conditions")
    src = m.add(Torque("src", tau=tau))
    j = m.add(Inertia("j", J=2.0 if J_expr is None else J_expr))
    drag = m.add(_QuadraticDrag("drag"))
    m.connect(src.flange, j.flange_a)
    m.connect(j.flange_b, drag.flange)
    return m


def test_conditions_flag_and_the_searches_it_skips():
    """`FlatSystem.conditions` is False only for a model whose components, parameters and bindings hold no
    relation or floor(): then every expression of its reduced system holds none either (the full search, as
    codegen.has_conditions does it, finds none), and the compiled model is the one compiled with the flag
    forced on (the searches done)."""
    from dataclasses import replace

    from acausal.compiler import codegen
    from acausal.compiler.aliases import eliminate_aliases
    from acausal.compiler.flatten import flatten
    from acausal.compiler.incidence import build_incidence
    from acausal.compiler.reduce import reduce_system
    from acausal.compiler.structure import analyze_structure
    from acausal.compiler.symbolic import holds_conditions
    t = ac.t
    plain = _drag_model(3.0 * ac.sin(2.0 * t))
    assert not flatten(plain).conditions
    # a relation in a binding, in a parameter expression, a floor(): conditions
    assert flatten(_drag_model(ac.if_else(t < 0.5, 3.0, 0.0))).conditions
    assert flatten(_drag_model(3.0 * sympy.floor(2 * t))).conditions
    J = sympy.Symbol("J0", real=True)
    assert flatten(_drag_model(1.0, J_expr=sympy.Piecewise((2.0, J > 1), (3.0, True)))).conditions

    def compiled(flag):
        flat = flatten(plain)
        flat = replace(flat, conditions=flag)
        fa = eliminate_aliases(flat)
        sa = analyze_structure(build_incidence(fa), "drag", flat.free_ends)
        red = reduce_system(fa, sa)
        return red, codegen.generate(red)
    red0, num0 = compiled(False)
    red1, num1 = compiled(True)
    assert not red0.conditions and red1.conditions
    exprs = [it.expr for it in red1.rhs_items + red1.observed_items] + [e for _, e in red1.aliases]
    assert exprs and not holds_conditions(exprs) and not codegen.has_conditions(red1)
    assert [(type(a).__name__, str(a)) for a in red0.rhs_items] == [(type(a).__name__, str(a)) for a in red1.rhs_items]
    assert num0.obs_source == num1.obs_source and num0.relation_texts == num1.relation_texts == ()
    W = np.linspace(0.3, 1.7, num0.n_slots)
    assert np.array_equal(num0.evaluate(W.copy()), num1.evaluate(W.copy()))


@pytest.mark.parametrize("f", [se.Abs, se.sign, se.sin, se.exp, se.sqrt, se.tanh, se.atan, se.log,
                               lambda u: se.Max(u, 2 * x), lambda u: se.Min(u, a), lambda u: se.ceiling(u),
                               lambda u: se.atan2(u, a), lambda u: u ** a])
def test_derivatives_make_no_conditions(f):
    """What `FlatSystem.conditions` relies on: symbolic differentiation (d/dx, d/dt through a chain of
    symbols) of a function without relations gives no relation or floor()."""
    from acausal.compiler.symbolic import holds_conditions
    e = f(x * y + a) * y
    assert not holds_conditions([e])
    assert not holds_conditions([e.diff(x), e.diff(y), e.diff(x).diff(y), e.diff(a).diff(a)])
