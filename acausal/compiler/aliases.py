"""Alias elimination: remove the `a = b`, `a = -b` and `a = known` equations that connections leave.

Aliased variables are grouped into classes; each class keeps one representative (a differentiated variable
if there is one, then a preferred state, then a declared component variable), and every other member becomes
an observed equation `member = +-representative`. A class fixed by an equation `x = known` (a parameter
expression, an input, time) is eliminated entirely, unless a member is differentiated. Redundant or
contradicting alias equations are kept as equations, so the structural check can report them.
"""

from __future__ import annotations

from dataclasses import replace

import symengine as se

from .graphs import Graph
from .ir import FlatEquation, FlatSystem

_KIND_RANK = {"variable": 0, "output": 1, "input": 2, "potential": 3, "flow": 3}


_SYMBOL = type(se.Symbol("x"))
_MINUS_ONE = type(se.Integer(-1))


def _signed_unknown(term, unknown):
    """(name, sign) if term is +-x for an unknown x, else None."""
    if type(term) is _SYMBOL or isinstance(term, se.Symbol):
        name = term.name
        return (name, 1) if name in unknown else None
    if isinstance(term, se.Mul):
        args = term.args                      # (a new tuple of new objects on every access: read once)
        if len(args) != 2:
            return None
        a, b = args
        if isinstance(b, se.Number):
            a, b = b, a
        if isinstance(a, se.Number) and isinstance(b, se.Symbol):
            name = b.name
            if name not in unknown:
                return None
            if type(a) is _MINUS_ONE:         # the usual coefficient: -1 (a product never has 1)
                return (name, -1)
            fa = float(a)
            if abs(fa) == 1.0:
                return (name, 1 if fa > 0 else -1)
    return None


def _classify(r, unknown):
    """('var', a, b, s) for a + s*b = 0 ... ('const', a, expr) for a = expr ... or None."""
    terms = r.args if isinstance(r, se.Add) else (r,)
    unk_terms, rest = [], []
    for term in terms:
        su = _signed_unknown(term, unknown)
        if su is not None:
            unk_terms.append(su)
        else:
            if any(s.name in unknown for s in term.free_symbols):
                return None
            rest.append(term)
    if len(unk_terms) == 2 and not rest:
        (a, sa), (b, sb) = unk_terms
        if a == b:
            return None
        return ("var", a, b, -sa * sb)              # sa*a + sb*b = 0  ->  a = -(sb/sa) b
    if len(unk_terms) == 1:
        a, sa = unk_terms[0]
        value = -se.Add(*rest) * sa if rest else se.Integer(0)
        return ("const", a, value)
    return None


def _alias_graph(flat: FlatSystem, unknown: set, der_of: dict):
    """The graph of `a = +-b` equations (edges with sign and equation index) and the `a = known` equations
    (var -> [(value, equation index)])."""
    g = Graph()
    consts: dict = {}
    for i, eq in enumerate(flat.equations):
        c = _classify(eq.residual, unknown)
        if c is None:
            continue
        if c[0] == "var":
            _, a, b, s = c
            if a in der_of or b in der_of:
                continue              # derivative aliases follow from their variables
            g.add_edge(a, b, (s, i))            # (sign, equation); a repeated pair keeps the last
        else:
            _, a, value = c
            if a not in der_of:
                consts.setdefault(a, []).append((value, i))
    return g, consts


def _classes(flat: FlatSystem, g, differentiated: set):
    """Alias classes along spanning trees: member -> representative, member -> sign, equations used.

    Alias equations on non-tree edges are not used: they stay equations, and the structural check reports them
    (redundant or contradicting)."""
    def rank(v):
        info = flat.variables.get(v)
        return (0 if v in differentiated else 1, 0 if (info and info.prefer_state) else 1,
                _KIND_RANK.get(info.kind, 4) if info else 4, v.count("."), len(v), v)

    root_of, sign_of, used = {}, {}, set()
    for nodes in g.components():
        root = min(nodes, key=rank)
        sign_of[root], root_of[root] = 1, root
        for a, b in g.bfs_edges(root):
            sign, eq = g.adj[a][b]
            sign_of[b] = sign_of[a] * sign
            root_of[b] = root
            used.add(eq)
    return root_of, sign_of, used


def _constant_roots(consts, root_of, sign_of, differentiated, used) -> dict:
    """Representative -> value for the classes fixed by an `x = known` equation (none with a differentiated
    member); a second fixing equation stays an equation (reported as redundant)."""
    const_root = {}
    members_of: dict = {}
    for m, r in root_of.items():
        members_of.setdefault(r, []).append(m)
    for v, lst in consts.items():
        r = root_of.get(v, v)
        members = members_of[r] if v in root_of else [v]
        if any(m in differentiated for m in members) or r in const_root:
            continue
        value, i = lst[0]
        const_root[r] = value * sign_of.get(v, 1)     # r = s * v ... v = value -> r = value * s
        used.add(i)
    return const_root


def eliminate_aliases(flat: FlatSystem) -> FlatSystem:
    """Return a new FlatSystem without alias equations; eliminated variables become observed."""
    unknown = set(flat.variables) | set(flat.derivatives.values())
    differentiated = set(flat.derivatives)
    der_of = {d: v for v, d in flat.derivatives.items()}
    g, consts = _alias_graph(flat, unknown, der_of)
    root_of, sign_of, used = _classes(flat, g, differentiated)
    const_root = _constant_roots(consts, root_of, sign_of, differentiated, used)

    subst, observed, removed = {}, [], set()
    sign_expr = {1: se.Integer(1), -1: se.Integer(-1)}      # what `* s` converts the int s to, made once
    for v, r in root_of.items():
        if v == r and r not in const_root:
            continue
        s = sign_of[v]
        expr = const_root[r] * sign_expr[s] if r in const_root else se.Symbol(r) * sign_expr[s]
        subst[se.Symbol(v)] = expr
        removed.add(v)
        observed.append((v, expr))
        if v in flat.derivatives:
            dv = flat.derivatives[v]
            if r in const_root:
                raise AssertionError("differentiated variable eliminated by a constant")
            dexpr = se.Symbol(flat.derivatives[r]) * sign_expr[s]
            subst[se.Symbol(dv)] = dexpr
            observed.append((dv, dexpr))
    for v in consts:
        if v not in root_of and v not in removed and v in const_root:
            subst[se.Symbol(v)] = const_root[v]
            removed.add(v)
            observed.append((v, const_root[v]))

    new_eqs = []
    for i, eq in enumerate(flat.equations):
        if i in used:
            continue
        r = eq.residual
        m = {s: subst[s] for s in r.free_symbols if s in subst}
        new_eqs.append(FlatEquation(r.xreplace(m), eq.origin, eq.kind) if m else eq)

    variables = {k: v for k, v in flat.variables.items() if k not in removed}
    derivatives = {k: v for k, v in flat.derivatives.items() if k not in removed}
    hybrid = tuple(h.substitute(subst) for h in flat.hybrid) if flat.hybrid else ()
    return replace(flat, equations=tuple(new_eqs), variables=variables, derivatives=derivatives,
                   observed=flat.observed + tuple(observed), hybrid=hybrid)
