"""Structural analysis on integers: balance, matching, index reduction, state selection, BLT and tearing.

Input is an `Incidence` (unknown indices per equation, with linearity flags); output a `StructuralAnalysis`
that says which equations are differentiated how often, which variables are states, which equation
determines which unknown, and in which order the blocks are solved. Nothing here touches symbols.
"""

from __future__ import annotations

from ..errors import StructurallySingularError, UnbalancedModelError
from .ir import Block, Incidence, StructuralAnalysis
from .index_reduction import dummy_derivatives, pantelides
from .matching import max_matching






# -- diagnosis -------------------------------------------------------------------------------------------
def _alternating_reach(starts, out_edges, matched):
    """What alternating paths reach from `starts`: any edge out (`out_edges[x]`), then the matched edge back
    (`matched[y]`). Returns (nodes of the starts' side, nodes of the other side)."""
    side_a, side_b = set(starts), set()
    stack = list(starts)
    while stack:
        x = stack.pop()
        for y in out_edges[x]:
            if y in side_b:
                continue
            side_b.add(y)
            z = matched.get(y)
            if z is not None and z not in side_a:
                side_a.add(z)
                stack.append(z)
    return side_a, side_b


def _diagnose(adj, n_vars, match_var, var_label, eq_label):
    """Dulmage-Mendelsohn style: unknowns and equations reachable from unmatched ones by alternating paths."""
    match_eq = {e: v for v, e in match_var.items()}
    var_adj = [[] for _ in range(n_vars)]
    for e, vs in enumerate(adj):
        for v in vs:
            var_adj[v].append(e)
    # under-determined part: from unmatched variables, var -> eq (any edge) -> matched var of eq
    under_v, _ = _alternating_reach([v for v in range(n_vars) if v not in match_var], var_adj, match_eq)
    # over-determined part: from unmatched equations, eq -> var (any edge) -> matched eq of var
    over_e, _ = _alternating_reach([e for e in range(len(adj)) if e not in match_eq], adj, match_var)
    unmatched_v = [v for v in range(n_vars) if v not in match_var]
    unmatched_e = [e for e in range(len(adj)) if e not in match_eq]
    problems = []
    if unmatched_v:
        problems.append("Unknowns no equation could be matched to (heuristic guess): "
                        + ", ".join(var_label(v) for v in unmatched_v[:20])
                        + (" ..." if len(unmatched_v) > 20 else ""))
        extra = sorted(under_v - set(unmatched_v))
        if extra:
            problems.append("Under-determined part also involves: "
                            + ", ".join(var_label(v) for v in extra[:20]) + (" ..." if len(extra) > 20 else ""))
    if unmatched_e:
        problems.append(f"Equations left without an unknown ({len(unmatched_e)}):")
        problems.extend("    " + eq_label(e) for e in unmatched_e[:20])
        extra = sorted(over_e - set(unmatched_e))
        if extra:
            problems.append(f"Over-determined part (these {len(extra)} equations compete for the same unknowns):")
            problems.extend("    " + eq_label(e) for e in extra[:20])
    return problems


def check_balance(inc: Incidence, model_name: str, free_ends=()):
    """Raise UnbalancedModelError or StructurallySingularError with a diagnosis, or return None.

    The check contracts each variable with its derivatives (x and der(x) are one unknown), as the
    Modelica equation count does.
    """
    n = len(inc.var_names)
    group = list(range(n))
    for v, d in enumerate(inc.der_of):
        if d >= 0:
            # d belongs to v's group
            root = group[v]
            stack = [d]
            while stack:
                x = stack.pop()
                group[x] = root
                if inc.der_of[x] >= 0:
                    stack.append(inc.der_of[x])
    # canonical group ids
    roots = sorted(set(group[v] for v in range(n)))
    gid = {r: i for i, r in enumerate(roots)}
    adj = [sorted({gid[group[v]] for v in row}) for row in inc.eqs]
    n_groups = len(roots)
    match_var = max_matching(adj)
    n_eq = len(adj)
    if len(match_var) == n_eq == n_groups:
        return
    label_of_group = {}
    for v in range(n):
        g = gid[group[v]]
        if g not in label_of_group or len(inc.var_names[v]) < len(label_of_group[g]):
            label_of_group[g] = inc.var_names[v]

    def eq_label(e):
        return inc.eq_origins[e]

    problems = _diagnose(adj, n_groups, match_var, lambda g: label_of_group[g], eq_label)
    if free_ends:
        problems.append("Free ends (through-variable set to 0): " + ", ".join(free_ends))
    if n_eq != n_groups:
        diff = n_groups - n_eq
        what = f"{abs(diff)} {'missing' if diff > 0 else 'too many'}"
        raise UnbalancedModelError(
            f"Model '{model_name}' has {n_eq} equations for {n_groups} unknowns ({what})", problems=problems,
            hint=("an input or port may be unconnected, or a component lacks an equation" if diff > 0 else
                  "a variable may be fixed twice (e.g. two sources on one flange, or a loop of rigid elements)"))
    raise StructurallySingularError(
        f"Model '{model_name}' is structurally singular: {n_eq} equations and {n_groups} unknowns, but only "
        f"{len(match_var)} equations can be matched to distinct unknowns", problems=problems,
        hint="some equations determine the same unknowns while others are determined by none; "
             "check the components named above")


# -- BLT and tearing -------------------------------------------------------------------------------------
def blt(adj, matching_eq_var: dict, unknown: set):
    """Strongly connected components of the equation dependency graph, in solving order.

    Equation e depends on equation f when e contains the unknown that f is matched to. The components come
    from Tarjan's algorithm (R. Tarjan, SIAM J. Comput. 1 (1972) 146-160, doi:10.1137/0201010), run
    iteratively: the depth-first search starts from the equations in matching order and follows each
    equation's dependants in the order they were found; a component is complete when its root's search
    ends. The components are then ordered by Kahn's algorithm, one generation (the components whose
    predecessors are all placed) at a time, each generation in the order the components were completed;
    each component's equations are sorted. This is the order networkx's `condensation` and
    `topological_sort` give for the same graph (the implementation before this one, checked against it in
    tests/core/test_compile_fast_paths.py), in a fraction of their time: no graph objects are built."""
    var_eq = {v: e for e, v in matching_eq_var.items()}
    succ = {e: {} for e in matching_eq_var}         # dicts as ordered sets: an edge is kept once, first seen
    for e, m in matching_eq_var.items():
        for v in adj[e]:
            if v in unknown and v != m:
                succ[var_eq[v]][e] = None
    comp_of: dict = {}                               # equation -> component number (completion order)
    members: list = []
    order: dict = {}                                 # equation -> depth-first visit number
    low: dict = {}
    stack: list = []                                 # Tarjan's stack of visited, unassigned equations
    for root in succ:
        if root in order:
            continue
        order[root] = low[root] = len(order)
        stack.append(root)
        work = [(root, iter(succ[root]))]
        while work:
            e, it = work[-1]
            for f in it:
                if f not in order:
                    order[f] = low[f] = len(order)
                    stack.append(f)
                    work.append((f, iter(succ[f])))
                    break
                if f not in comp_of and order[f] < low[e]:
                    low[e] = order[f]
            else:
                work.pop()
                if work:
                    p = work[-1][0]
                    if low[e] < low[p]:
                        low[p] = low[e]
                if low[e] == order[e]:
                    c = len(members)
                    group = []
                    while True:
                        f = stack.pop()
                        comp_of[f] = c
                        group.append(f)
                        if f == e:
                            break
                    members.append(group)
    n = len(members)
    csucc = [{} for _ in range(n)]
    indeg = [0] * n
    for e, out in succ.items():
        ce = comp_of[e]
        for f in out:
            cf = comp_of[f]
            if cf != ce and cf not in csucc[ce]:
                csucc[ce][cf] = None
                indeg[cf] += 1
    generation = [c for c in range(n) if indeg[c] == 0]
    ordered = []
    while generation:
        ordered.extend(generation)
        nxt = []
        for c in generation:
            for d in csucc[c]:
                indeg[d] -= 1
                if indeg[d] == 0:
                    nxt.append(d)
        generation = nxt
    return [sorted(members[c]) for c in ordered]


def tear(block_eqs, block_vars, eq_rows, matching_eq_var):
    """Greedy tearing: choose tear variables so that the other equations are solved one by one.

    Returns (tear_vars, residual_eqs, inner) where inner is [(eq, var)] in solving order.
    """
    bvars = set(block_vars)
    remaining = set(block_eqs)
    known = set()
    inner, tears = [], []

    def unknowns_of(e):
        return [v for v in eq_rows[e] if v in bvars and v not in known]

    def solvable(e, v):
        coef = eq_rows[e][v]
        return coef is not None and not (coef & (bvars - known))

    while remaining:
        progress = True
        while progress:
            progress = False
            for e in sorted(remaining):
                us = unknowns_of(e)
                if len(us) == 1 and solvable(e, us[0]):
                    inner.append((e, us[0]))
                    known.add(us[0])
                    remaining.discard(e)
                    progress = True
        if not remaining:
            break
        if len(known) >= len(bvars) or all(not unknowns_of(e) for e in remaining):
            break
        # tear first an unknown that no remaining equation can be solved for (it must be torn anyway),
        # then the one appearing in most remaining equations
        counts, solvable_in = {}, {}
        for e in remaining:
            for v in unknowns_of(e):
                counts[v] = counts.get(v, 0) + 1
                if eq_rows[e][v] is not None:
                    solvable_in[v] = solvable_in.get(v, 0) + 1
        if not counts:
            break
        v = max(sorted(counts), key=lambda x: (solvable_in.get(x, 0) == 0, counts[x]))
        tears.append(v)
        known.add(v)
    residual = sorted(remaining)
    return tuple(tears), tuple(residual), tuple(inner)


def analyze_structure(inc: Incidence, model_name: str = "model", free_ends=()) -> StructuralAnalysis:
    """Balance check, Pantelides index reduction with dummy derivatives, state selection, BLT, tearing."""
    check_balance(inc, model_name, free_ends)
    pr = pantelides(inc)
    dd = dummy_derivatives(pr, inc.prefer_state, inc.generic, inc.eq_origins)
    n_vars = len(pr.var_names)
    states = [v for v in range(n_vars) if pr.der_of[v] >= 0 and pr.der_of[v] not in dd]
    state_set = set(states)
    unknown = set(range(n_vars)) - state_set
    rows = pr.eq_rows
    adj = [[v for v in row if v in unknown] for row in rows]

    def prefer(e, v):
        c = rows[e][v]
        return c is not None and not (c - state_set - {-1})

    match_var = max_matching(adj, prefer=prefer)
    if len(match_var) != len(rows) or len(unknown) != len(rows):
        def eq_label(e):
            src, k = pr.equations[e]
            return inc.eq_origins[src] + (f" (differentiated {k}x)" if k else "")
        problems = _diagnose(adj, n_vars, {v: e for v, e in match_var.items()},
                             lambda v: pr.var_names[v], eq_label)
        raise StructurallySingularError(
            f"Model '{model_name}': after index reduction {len(rows)} equations cannot be matched to the "
            f"{len(unknown)} unknowns", problems=problems,
            hint="state selection failed; try prefer_state on other variables")
    m_eq = {e: v for v, e in match_var.items()}
    blocks = []
    for comp in blt(adj, m_eq, unknown):
        vars_ = [m_eq[e] for e in comp]
        if len(comp) == 1:
            e, v = comp[0], vars_[0]
            c = rows[e][v]
            blocks.append(Block((e,), (v,), solvable=c is not None))
        else:
            tv, res, inner = tear(comp, vars_, rows, m_eq)
            blocks.append(Block(tuple(comp), tuple(vars_), tv, res, inner, solvable=False))
    n_diff = sum(1 for _, k in pr.equations if k > 0)
    return StructuralAnalysis(tuple(pr.var_names), tuple(pr.der_of), tuple(pr.equations), tuple(pr.eq_der),
                              tuple(states), tuple(sorted(dd)), m_eq, tuple(blocks), n_diff,
                              tuple(inc.eq_origins))
