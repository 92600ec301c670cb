"""Initial values and re-initialisations: states set by name directly, any other variable by the least
change of the states that satisfies it (Gauss-Newton on the observed equations, `gauss_newton`).

`initial_state` is called once per simulation (and by `linearize` for an operating point given as values);
`events.HybridRunner` calls `gauss_newton` when a transition re-initialises a variable that is not a state.
"""

from __future__ import annotations

import difflib
import math

import numpy as np

from ..errors import ModelError
from ..compiler.ir import Assign, LinearBlock
from ..compiler.observed import statement_table, subset_source
from ..compiler.stages import _small_solve
from .compiled import _ProcessLocal
from .evaluator import blocks_fn


def observed_subset(cm, names):
    """observed(W, numeric_blocks=None) -> dict of the variables `names` only: the generated observed-variables
    function cut down to the statements these need (`compiler.observed.subset_source`: the same statements, so
    the same values as the full function gives for them, at a cost that grows with what they depend on, not
    with the model). Memoised on the compiled model per set of names."""
    memo = cm._memo.get("observed_subsets")
    if memo is None:
        memo = cm._memo["observed_subsets"] = _ProcessLocal()
    key = frozenset(names)
    fn = memo.get(key)
    if fn is None:
        num = cm.numeric
        if "table" not in memo:
            memo["table"] = statement_table(num.obs_source)         # once per model: the lines, read once
        ns = {"np": np}
        src = subset_source(num.obs_source, key, memo["table"])
        exec(compile(src, f"<acausal observed {num.name} (subset)>", "exec"), ns)
        fn = memo[key] = ns["observed"]
    return fn


def _within(r, tol, scale) -> bool:
    """All |r_i| <= tol * scale_i; in Python floats for the few values an initial-value solve has (numpy's
    reductions cost microseconds each on arrays of a few elements), the same comparisons either way."""
    if len(r) > 16:
        return bool(np.all(np.abs(r) <= tol * scale))
    return all(abs(a) <= tol * b for a, b in zip(r.tolist(), scale.tolist()))


def _one_by_one(J, r) -> bool:
    """Whether the 1 x 1 least-squares step may be taken in closed form: J finite and nonzero, r finite (else
    `np.linalg.lstsq` decides: rank 0, or its error)."""
    j, v = float(J[0, 0]), float(r[0])
    return j != 0.0 and math.isfinite(j) and math.isfinite(v)


SMALL_SQUARE = 4         # square steps up to this size: Gaussian elimination in Python floats (`_square_solve`)


def _square_solve(J, r):
    """The solution s of J s = -r for a small square J by the stages' Gaussian elimination with partial
    pivoting in Python floats (`compiler.stages._small_solve`; numpy's least-squares solve costs 15 us of
    set-up on a 2 x 2), or None where J is not clearly regular (a pivot at most 1e-10 of the largest entry,
    or a value that is not finite): the least-squares solve then gives its minimum-norm step. For a regular
    J both are the one solution, up to round-off; elimination leaves the zeros of a triangular J's solution
    exact (the least-squares solve left 1e-15 where a start value was exact, and a further evaluation put
    it back)."""
    v = J.ravel().tolist() + [-x for x in r.tolist()]
    if not all(map(math.isfinite, v)):
        return None
    big = max(map(abs, v[:J.size]))
    if big == 0.0:
        return None
    z = _small_solve(v, len(r), tiny=1e-10 * big)
    return None if z is None else np.array(z)


def gauss_newton(g, x, goal, *, max_iter: int, tol: float, weights=None, step_tol: float | None = None,
                 accept=None):
    """Least-change solution of g(x) = 0 near `x` by Gauss-Newton with forward-difference Jacobians.

    `g(X)` takes states as columns (n, k) and returns the residuals (m, k); `goal` scales the convergence test
    |r| <= tol (1 + |goal|). With `weights` w the step is w * argmin |J diag(w) s + r|: a state with weight 0
    does not move, and its column of J is not computed (one evaluation column per moving state, so the cost
    is that of g over k + 1 columns, k the number of states with nonzero weight). `step_tol` ends the
    iteration when the step is negligible. `accept(r)`, if given, is asked about the residual at the start
    point (from the first iteration's evaluation, so it costs no evaluation of its own): if it says yes, `x`
    is returned unchanged.

    The few-unknown solves of initial values cost microseconds of numpy overhead per operation, so the
    iteration keeps its index arrays and skips the products with weights of one (exact either way)."""
    x = np.array(x, dtype=float)
    n = len(x)
    if weights is None:
        move = np.arange(n)
        w_move = None                           # every weight one: the products would be exact copies
    else:
        w = np.asarray(weights, dtype=float)
        wl = w.tolist()
        move = np.array([i for i, v in enumerate(wl) if v != 0.0], dtype=np.intp)     # np.flatnonzero(w)
        w_move = w[move]
        if all(wl[i] == 1.0 for i in move.tolist()):
            w_move = None
    k = len(move)
    scale = 1.0 + np.abs(goal)
    cols = np.arange(1, k + 1)
    step = np.zeros(n)
    for it in range(max_iter):
        # forward-difference steps of about 1e-7 (1 + |x|), rounded down to a power of two and divided by the
        # difference they make in x: for a residual linear in the states with coefficients such as 1 or -1
        # (a speed that is a sum of relative speeds) the differences are then exact, so is the Jacobian, and
        # one step solves (with the step 1e-7 (1 + |x|) itself the Jacobian was off by its round-off, 1e-7,
        # and the solve took a third evaluation)
        if k <= 16:                # (math's frexp and ldexp: the same values as numpy's, without its overhead)
            h = np.array([math.ldexp(1.0, math.frexp(1e-7 * (1.0 + abs(v)))[1] - 1) for v in x[move].tolist()])
        else:
            h = np.ldexp(1.0, np.frexp(1e-7 * (1.0 + np.abs(x[move])))[1] - 1)
        X = np.repeat(x[:, None], k + 1, axis=1)
        X[move, cols] += h
        h = X[move, cols] - x[move]
        G = g(X)
        r = G[:, 0]
        if it == 0 and accept is not None and accept(r):
            break
        if _within(r, tol, scale):
            break
        if not k:
            break
        J = (G[:, 1:] - r[:, None]) / h
        if w_move is not None:
            J = J * w_move
        step_s = None
        if J.shape == (1, 1) and _one_by_one(J, r):
            # one target, one moving state: LAPACK's least-squares solve of a 1 x 1 system is -r * (1 / J) to
            # the bit (its SVD is |J| with signs of one); without its microseconds of set-up
            step_s = np.array([-float(r[0]) * (1.0 / float(J[0, 0]))])
        elif J.shape[0] == J.shape[1] <= SMALL_SQUARE:
            step_s = _square_solve(J, r)
        if step_s is None:
            step_s = np.linalg.lstsq(J, -r, rcond=None)[0]
        if w_move is not None:
            step_s = w_move * step_s
        step[move] = step_s
        x = x + step
        if step_tol is not None and _within(step, step_tol, 1.0 + np.abs(x)):
            break
    return x


def _state_dependencies(cm, names) -> set | None:
    """The states the variables `names` depend on, through the assignments, blocks and aliases of the
    reduced system (a graph search from each name, linear in the size of the model); None if unknown."""
    graph = cm._memo.get("initial_dependency_graph")
    if graph is None:
        red = cm.reduced
        graph = {}

        def syms(exprs):
            out = set()
            for e in exprs:
                out |= {s.name for s in getattr(e, "free_symbols", ())}
            return out
        for it in list(red.rhs_items) + list(red.observed_items):
            if isinstance(it, Assign):
                graph[it.var] = syms([it.expr])
                continue
            exprs = list(it.A) + list(it.b) if isinstance(it, LinearBlock) else list(it.residuals)
            deps = syms(exprs) - set(it.vars)
            for v in it.vars:
                graph[v] = deps
            for a in it.inner:
                graph[a.var] = syms([a.expr])
        for k, e in red.aliases:
            graph[k] = syms([e])
        for k, e in red.input_bindings.items():
            graph.setdefault(k, syms([e]))
        cm._memo["initial_dependency_graph"] = graph
    states = set(cm.numeric.state_names)
    found, seen = set(), set()
    stack = list(names)
    while stack:
        v = stack.pop()
        if v in seen:
            continue
        seen.add(v)
        if v in states:
            found.add(v)
        elif v in graph:
            stack.extend(graph[v] - seen)
    return found


def _x0_kinds(cm, keys: tuple) -> tuple | None:
    """For the names of an `x0`: which are states (set directly) and which are other variables (solved for),
    or None if some name is neither (then `_sort_x0` says which). Memoised per model and tuple of names."""
    memo = cm._memo.get("x0_kinds")
    if memo is None:
        memo = cm._memo["x0_kinds"] = _ProcessLocal()
    kinds = memo.get(keys)
    if kinds is None and keys not in memo:
        num = cm.numeric
        index = {n: i for i, n in enumerate(num.state_names)}
        known_names = set(num.obs_names)
        dependent = cm.runtime.dependent_parameters
        out = []
        for k in keys:
            if k in num.param_names or k in dependent:
                out = None
                break
            if k in index:
                out.append("state")
            elif k in known_names:
                out.append("target")
            else:
                out = None
                break
        kinds = memo[keys] = None if out is None else tuple(out)
    return kinds


def _sort_x0(cm, x0: dict):
    """Split `x0` into state values (direct) and values of other variables (targets); collect problems."""
    kinds = _x0_kinds(cm, tuple(x0))
    if kinds is not None:
        direct, targets = {}, {}
        for (k, v), kind in zip(x0.items(), kinds):
            try:
                v = float(v)
            except (TypeError, ValueError):
                break
            if not math.isfinite(v):
                break
            (direct if kind == "state" else targets)[k] = v
        else:
            return direct, targets
    num = cm.numeric
    index = {n: i for i, n in enumerate(num.state_names)}
    direct, targets, problems = {}, {}, []
    known_names = set(num.obs_names)
    for k, v in x0.items():
        try:
            v = float(v)
        except (TypeError, ValueError):
            problems.append(f"{k} = {v!r} is not a number")
            continue
        if not math.isfinite(v):
            problems.append(f"{k} = {v!r} is not finite")
        elif k in num.param_names or k in cm.runtime.dependent_parameters:
            problems.append(f"{k} is a parameter, not a variable: set it with params={{{k!r}: ...}}")
        elif k in index:
            direct[k] = float(v)
        elif k in known_names:
            targets[k] = float(v)
        else:
            close = difflib.get_close_matches(k, list(known_names), n=3)
            problems.append(f"{k} is not a variable of model '{cm.name}'"
                            + (f" (did you mean {', '.join(close)}?)" if close else ""))
    if problems:
        raise ModelError(f"Invalid x0 for model '{cm.name}'", problems=problems)
    return direct, targets


def _solve_plan(cm, direct: tuple, names: tuple):
    """What the solve for the targets `names` with the states `direct` given needs, from the model alone:
    (state index, free states, their preferred flags, observed function of the targets, the free states'
    rows of the work vector). Memoised per model
    and pair of name tuples."""
    memo = cm._memo.get("initial_plans")
    if memo is None:
        memo = cm._memo["initial_plans"] = _ProcessLocal()
    key = (direct, names)
    plan = memo.get(key)
    if plan is None:
        num = cm.numeric
        index = {n: i for i, n in enumerate(num.state_names)}
        try:
            deps = _state_dependencies(cm, names)
        except (AttributeError, RuntimeError):          # stages not readable: every free state may matter
            deps = None
        # only the states the targets depend on can move (the least-change step is zero for the others), so
        # the Jacobian has one column per such state, not one per state of the model
        given = set(direct)
        free = [i for i, n in enumerate(num.state_names) if n not in given and (deps is None or n in deps)]
        variables = cm.runtime.variables
        pref = np.array([bool(variables.get(num.state_names[i]) is not None
                              and variables[num.state_names[i]].prefer_state) for i in free], dtype=bool)
        rows = np.arange(num.n_slots)[num.slices()[0]][free]     # the free states' rows of the work vector
        plan = memo[key] = (index, free, pref, observed_subset(cm, list(names)), rows)
    return plan


def initial_state(cm, ev, x0: dict | None, t0: float) -> np.ndarray:
    """Initial state vector: default starts, state values by name, and non-state values fixed by solving.

    The free states move as little as possible: first only the states that are not preferred (relative
    states keep their start values if they can), then all of them if that cannot satisfy the targets."""
    num = cm.numeric
    x = np.array(cm.runtime.state_start, dtype=float)
    if not x0:
        return x
    direct, targets = _sort_x0(cm, x0)
    if not targets:
        index = {n: i for i, n in enumerate(num.state_names)}
        for k, v in direct.items():
            x[index[k]] = v
        return x
    names = tuple(targets)
    index, free, pref, obs, rows = _solve_plan(cm, tuple(direct), names)
    for k, v in direct.items():
        x[index[k]] = v
    goal = np.array([targets[n] for n in names])
    goal_col = goal[:, None]
    scale = 1.0 + np.abs(goal)
    t_cols, tm_cols = {}, {}
    # without run-time blocks W at a point is fixed apart from the free states: one work matrix per column
    # count, copied and its free-state rows set (the same values work_matrix gives, at less cost)
    bases = None if num.z_names else {}
    free_rows = rows if bases is not None else None

    seen = {}                       # residuals at the points already evaluated (column 0 of each call)

    def g(xf_cols):
        c = xf_cols.shape[1]
        if bases is not None:
            base = bases.get(c)
            if base is None:
                base = bases[c] = ev.work_matrix(np.full(c, t0), np.repeat(x[None, :], c, axis=0), None,
                                                 np.full(c, ev.W[1]))
            Wm = base.copy()
            Wm[free_rows] = xf_cols
        else:
            X = np.repeat(x[:, None], c, axis=1)
            X[free] = xf_cols
            if c not in t_cols:
                t_cols[c], tm_cols[c] = np.full(c, t0), np.full(c, ev.W[1])
            Wm = ev.work_matrix(t_cols[c], X.T, None, tm_cols[c])
        o = obs(Wm, blocks_fn(ev, Wm))
        G = np.empty((len(names), c))
        for i, n in enumerate(names):
            G[i] = o[n]                           # a value that does not depend on the states: broadcast
        G -= goal_col
        if len(seen) > 8:
            seen.clear()
        seen[xf_cols[:, 0].tobytes()] = G[:, 0].copy()
        return G

    def residual(xf):
        """g at one point, from an earlier evaluation there if there was one."""
        r = seen.get(np.asarray(xf, dtype=float).tobytes())
        return r if r is not None else g(np.asarray(xf, dtype=float)[:, None])[:, 0]

    def met(xf, tol):
        return _within(residual(xf), tol, scale)

    xf = x[free].copy()
    if free:
        if not pref.all():          # (with every free state preferred nothing could move: go on to all of them)
            xf = gauss_newton(g, xf, goal, max_iter=30, tol=1e-12, weights=np.where(pref, 0.0, 1.0),
                              step_tol=1e-14)
            if not met(xf, 1e-8):
                xf = gauss_newton(g, x[free], goal, max_iter=30, tol=1e-12, weights=np.ones(len(free)),
                                  step_tol=1e-14)
        else:
            # the start values may already satisfy the targets: that test is read from the first evaluation
            # of the solve, which is at the start values
            xf = gauss_newton(g, xf, goal, max_iter=30, tol=1e-12, weights=np.ones(len(free)),
                              step_tol=1e-14, accept=lambda r: _within(r, 1e-8, scale))
        # least-squares round-off: a state the solve moved by a negligible amount keeps its start value
        # (in Python floats: the same comparisons, for the few states a solve has)
        x_start = x[free]
        a, b = xf.tolist(), x_start.tolist()
        band = 1e-10 * max(1.0, float(np.max(np.abs(xf))) if len(a) > 16 or not all(map(math.isfinite, a))
                           else max(map(abs, a)))
        tiny = [abs(u - v) <= band for u, v in zip(a, b)]
        if any(t_ and u != v for t_, u, v in zip(tiny, a, b)):
            trial = np.array([v if t_ else u for t_, u, v in zip(tiny, a, b)])
            if met(trial, 1e-8):
                xf = trial
    r = residual(xf) if len(xf) else g(np.zeros((0, 1)))[:, 0]
    rl, gl = r.tolist(), goal.tolist()
    bad = [f"{n} = {gl[i]:g} (reached {gl[i] + rl[i]:g})" for i, n in enumerate(names)
           if abs(rl[i]) > 1e-8 * (1.0 + abs(gl[i]))]
    if bad:
        raise ModelError(f"Conflicting initial values for model '{cm.name}': the states cannot satisfy",
                         problems=bad + [f"given state values: {', '.join(direct) or 'none'}"],
                         hint="these values over-determine the initial state (they are tied together by "
                              "the model's equations); give fewer of them")
    x[free] = xf
    return x
