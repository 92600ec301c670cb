"""Parameter terms evaluated once per run instead of on every right-hand-side call.

After substitution, the right-hand side, the guards and the matrices of the torn loops hold many
subexpressions that depend on parameters alone: the oil viscosity at the oil temperature (an exponential),
a drag coefficient built from gap, radii and viscosity, a square root of a stiffness ratio. Compiled as
they are, they are computed again on every call. `hoist` replaces each largest such subexpression that
costs a function call or a few operations by a new work-vector slot, and returns the expressions of those
slots; the simulator evaluates them once when the parameters are set (`NumericModel.prepare`). Modelica
tools do the same ("parameter evaluation" at initialisation).

Only real-valued terms are hoisted (never a condition), and a term depends on parameters only, not on the
modes (discrete values change at events) or time.
"""

from __future__ import annotations

import symengine as se
from symengine.lib.symengine_wrapper import Boolean

MIN_OPS = 4           # a parameter-only term with fewer operations and no function call stays in place
PREFIX = "__p"


def _heavy(e) -> bool:
    """A node that costs a library call (exp, log, sqrt, a trigonometric function, a power with a
    non-integer exponent, Piecewise, Abs/Max/Min)."""
    if isinstance(e, se.Pow):
        b, x = e.args
        return b == se.E or not isinstance(x, se.Integer)
    return isinstance(e, se.Function)


def hoist(expr_lists, params: set, start: int = 0):
    """Replace the costly parameter-only terms of every expression in `expr_lists` (a list of lists).

    Returns (new expr_lists, [(symbol, expression)]): the new symbols are named __p<k>, k from `start`, and
    each expression depends on the symbols of `params` only."""
    info: dict = {}          # node -> (parameter-only, heavy, operations)
    done: dict = {}          # node -> rewritten node
    slots: dict = {}         # hoisted term -> symbol
    order: list = []

    def slot(e):
        s = slots.get(e)
        if s is None:
            s = se.Symbol(f"{PREFIX}{start + len(order)}")
            slots[e] = s
            order.append((s, e))
        return s

    def worth(e):
        po, heavy, ops = info[e]
        return po and not e.is_Atom and not isinstance(e, Boolean) and (heavy or ops >= MIN_OPS)

    def rewrite(e, args):
        """e (not parameter-only, arguments `args`) with its costly parameter-only parts replaced by slots."""
        if isinstance(e, (se.Add, se.Mul)):
            const = [a for a in args if info[a][0]]
            others = [a for a in args if not info[a][0]]
            rest = [done[a] for a in others]
            if len(const) > 1:
                group = e.func(*const)          # the parameter-only terms of a sum or product, together
                walk(group, False)
                if worth(group):
                    return e.func(*([slot(group)] + rest))
            # rebuilt even when no term changes: the parameter-only terms first, then the others, is the term
            # order the compiled code evaluates (and rounds) in, the same whichever terms got a slot
            return e.func(*([slot(a) if worth(a) else a for a in const] + rest))
        new_args = [slot(a) if worth(a) else done[a] for a in args]
        if all(n is a for n, a in zip(new_args, args)):
            return e
        return e.func(*new_args)

    def walk(e, rewriting):
        """A post-order walk of e: info of every node (parameter-only, heavy, operations) and, `rewriting`,
        every node that is not parameter-only rewritten once its arguments are (a parameter-only node is
        hoisted or kept by its parent). A node's arguments are read once (`args` makes new Python objects
        on every access) and kept on the stack."""
        if e in info:
            return
        stack = [(e, None)]
        while stack:
            node, args = stack.pop()
            if args is None:
                if node in info:
                    continue
                args = node.args
                if not args:                     # an atom: a number, a constant or a symbol
                    info[node] = ((not isinstance(node, se.Symbol)) or node in params, False, 0)
                    done[node] = node
                    continue
                stack.append((node, args))
                stack.extend((a, None) for a in args if a not in info)
                continue
            if node in info:
                continue
            po, heavy, ops = True, False, 1
            for a in args:                       # the arguments' info, in one pass
                i = info[a]
                if not i[0]:
                    po = False
                if i[1]:
                    heavy = True
                ops += i[2]
            info[node] = (po, heavy or _heavy(node), min(ops, 10 ** 6))
            if rewriting:
                done[node] = node if po else rewrite(node, args)

    def visit(e):
        walk(e, True)
        return slot(e) if worth(e) else done[e]

    out = [[visit(e) for e in exprs] for exprs in expr_lists]
    return out, order
