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
"""

from __future__ import annotations

import numpy as np
import pytest
import symengine as se
import sympy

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

    import acausal as ac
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
