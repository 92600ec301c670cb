"""Compiled-function backends: symengine's LLVM `Lambdify` (no C compiler needed), symengine's interpreter,
and generated numpy code (`NumpyFunction`, the pure-Python fallback), chosen by `ACAUSAL_BACKEND`
(llvm | lambda | numpy). `NumpyPrinter` writes symengine expressions as numpy source (also used for the
observed-variables function).
"""

from __future__ import annotations

import functools

import os
import pickle

import numpy as np
import symengine as se

BACKEND = os.environ.get("ACAUSAL_BACKEND", "llvm")   # llvm | lambda (symengine's interpreter) | numpy


class NumpyFunction:
    """Generated numpy code W -> array of values (the pure-Python fallback backend), with CSE.

    W may be one work vector (n_slots,) or a batch (n_points, n_slots), like symengine's Lambdify."""

    def __init__(self, args, exprs):
        names = {a.name: f"W[..., {i}]" for i, a in enumerate(args)}
        reps, reduced = se.cse(list(exprs))
        pr = NumpyPrinter(_Names(lambda n: names[n]))
        lines = ["def f(W):", "    W = np.asarray(W, dtype=float)"]
        for k, (sym, e) in enumerate(reps):
            names[sym.name] = f"_c{k}"
            code = pr(e)
            lines.extend(pr.take_pre())
            lines.append(f"    _c{k} = {code}")
        outs = [pr(e) for e in reduced]
        lines.extend(pr.take_pre())
        lines.append("    return np.stack(np.broadcast_arrays(" + ", ".join(outs)
                     + ", W[..., 0]), axis=-1)[..., :-1]")
        self.source = "\n".join(lines) + "\n"
        self._f = None

    def __call__(self, W):
        if self._f is None:
            ns = {"np": np}
            exec(compile(self.source, "<acausal numpy backend>", "exec"), ns)
            self._f = ns["f"]
        with np.errstate(all="ignore"):
            return self._f(W)

    def __getstate__(self):
        return {"source": self.source, "_f": None}


def llvm_opt_level(n_outputs: int, n_ops: int) -> int:
    """LLVM optimisation level of a compiled function: `ACAUSAL_LLVM_OPT` (0-3) if set; else 2 for small
    functions and for those of up to 300 outputs (a powertrain's right-hand side with its guards, a torn
    loop's matrix: their operation count before common-subexpression elimination can be large, their compile
    at level 2 still takes a fraction of a second, and they evaluate 1.5-4x faster than at level 0), and 0
    for large ones (the chain of B1 at N = 1000: 2000 outputs take 0.5 s at level 0 and 9.5 s at level 2).
    Measured by `python benchmarks/jit_segments.py --opt-levels`."""
    forced = os.environ.get("ACAUSAL_LLVM_OPT")
    if forced in ("0", "1", "2", "3"):
        return int(forced)
    if n_ops < 8000 or (n_outputs <= 300 and n_ops < 400_000):
        return 2
    return 0


def _op_count(exprs, enough: int) -> int:
    """The operation count of `exprs` (symengine's `count_ops`), summed until it reaches `enough`."""
    n = 0
    for e in exprs:
        n += se.count_ops(e)
        if n >= enough:
            break
    return n


def _lambdify(args, exprs, *, cse=True, opt=None):
    exprs = list(exprs) or [se.Integer(0)]
    if BACKEND == "numpy":
        return NumpyFunction(args, exprs)
    if BACKEND == "llvm":
        if opt is None:
            # `llvm_opt_level` only compares the count with 8000 (more than 300 outputs) or 400 000: the
            # count up to that bound gives the same level
            n_ops = _op_count(exprs, 8000 if len(exprs) > 300 else 400_000) if len(exprs) < 20000 else 10 ** 6
            opt = llvm_opt_level(len(exprs), n_ops)
        try:
            return se.Lambdify(list(args), exprs, backend="llvm", cse=cse, opt_level=opt)
        except (RuntimeError, TypeError, NotImplementedError):
            pass
    return se.Lambdify(list(args), exprs, backend="lambda", cse=cse)


class LazyFunction:
    """A function of the work vector compiled on its first use (`_lambdify(args, exprs, opt=opt)`), not
    when the model is compiled: the right-hand side's Jacobian, which only the implicit methods and
    linearisation evaluate. At N = 1000 on the chain of benchmark B1 its LLVM compile is about as long as
    the right-hand side's (0.5 s); the default RK45 never needs it.

    It pickles as its compiled function once compiled, else as its expressions (the model cache and
    dask workers): `on_compile`, if set (not pickled), is called after the compile, so the compiled model's
    cache entry can be written again with the compiled function in it (`acausal.api`).

    The expressions are held as the bytes of their pickle, made once, and compiled from those bytes: a
    symengine sum or product holds its terms in an order that changes with every pickle round trip (and
    the compiled function's round-off with it), so a model just compiled, the same model from the cache and
    a copy sent to a sweep worker would otherwise compile three different Jacobians (on clutch_hydraulics,
    261 of the values at random points differed, and BDF took 8084 steps fresh and 8674 from the cache)."""

    def __init__(self, args, exprs, *, opt=None):
        self._spec = (list(args), pickle.dumps(list(exprs), protocol=pickle.HIGHEST_PROTOCOL), opt)
        self._fun = None
        self.on_compile = None

    @property
    def is_compiled(self) -> bool:
        return self._fun is not None

    def compiled(self):
        """The compiled function (compiled now if it is not yet)."""
        if self._fun is None:
            args, blob, opt = self._spec
            self._fun = _lambdify(args, pickle.loads(blob), opt=opt)
            self._spec = None
            hook, self.on_compile = self.on_compile, None
            if hook is not None:
                hook()
        return self._fun

    def __call__(self, *a, **k):
        f = self._fun
        return (f if f is not None else self.compiled())(*a, **k)

    def __getstate__(self):
        return {"fun": self._fun, "spec": self._spec}

    def __setstate__(self, state):
        self._fun, self._spec, self.on_compile = state["fun"], state["spec"], None


def compiled_function(f):
    """`f` itself, or the compiled function of a `LazyFunction` (compiled now if need be)."""
    return f.compiled() if isinstance(f, LazyFunction) else f


_FUNCS = {"sin": "np.sin", "cos": "np.cos", "tan": "np.tan", "exp": "np.exp", "log": "np.log",
          "asin": "np.arcsin", "acos": "np.arccos", "atan": "np.arctan", "sinh": "np.sinh", "cosh": "np.cosh",
          "tanh": "np.tanh", "Abs": "np.abs", "sign": "np.sign", "floor": "np.floor", "ceiling": "np.ceil",
          "atan2": "np.arctan2", "asinh": "np.arcsinh", "acosh": "np.arccosh", "atanh": "np.arctanh"}


_SYMBOL, _ADD, _MUL, _INTEGER, _REAL = (type(se.Symbol("x")), type(se.Symbol("x") + se.Symbol("y")),
                                        type(se.Symbol("x") * se.Symbol("y")), type(se.Integer(2)),
                                        type(se.RealDouble(0.5)))


#: the exact types of symengine's integers (1, -1 and 0 have their own) and rationals: equal values, equal
#: texts (not doubles: 0.0 and -0.0 are equal, their texts are not)
_NUMBER_TYPES = frozenset(type(x) for x in (se.Integer(2), se.Integer(1), se.Integer(-1), se.Integer(0),
                                            se.Rational(1, 3)))


class NumpyPrinter:
    """Prints symengine expressions as numpy source over identifiers given by `names`.

    Python's parser refuses more than ~200 nested parentheses, and a long rigid gear train gives deeper
    expressions than that: subexpressions nested deeper than HOIST_DEPTH are printed into temporaries, whose
    assignments collect in `pre` (the caller writes them before the statement that uses the expression)."""

    HOIST_DEPTH = 40

    def __init__(self, names: dict):
        self.names = names
        self.pre: list = []
        self._depth = 0
        self._n_hoisted = 0
        self._numbers: dict = {}       # (type, number) -> its text: the same few numbers recur everywhere

    def __call__(self, e) -> str:
        t = type(e)
        if t is _SYMBOL:               # the most common node, never hoisted: printed without the depth count
            return self.names[e.name]
        if t in _NUMBER_TYPES:         # never hoisted either (no arguments); its text computed once
            key = (t, e)
            text = self._numbers.get(key)
            if text is None:
                text = self._numbers[key] = self._print(e)
            return text
        self._depth += 1
        try:
            if self._depth > self.HOIST_DEPTH and e.args and not isinstance(e, se.Symbol):
                saved, self._depth = self._depth, 0
                try:
                    code = self._print(e)
                finally:
                    self._depth = saved
                name = f"_h{self._n_hoisted}"
                self._n_hoisted += 1
                self.pre.append(f"{name} = {code}")
                return name
            if t is _ADD:              # the same text as `_print`, one call less per node (and per symbol)
                names = self.names
                return "(" + " + ".join([names[a.name] if type(a) is _SYMBOL else self(a) for a in e.args]) + ")"
            if t is _MUL:
                names = self.names
                return "(" + "*".join([names[a.name] if type(a) is _SYMBOL else self(a) for a in e.args]) + ")"
            return self._print(e)
        finally:
            self._depth -= 1

    def take_pre(self, indent="    ") -> list:
        """The temporaries printed since the last call, as source lines."""
        out = [indent + line for line in self.pre]
        self.pre = []
        return out

    def _print(self, e) -> str:
        p = self
        t = type(e)                 # the common nodes first, by exact type (the same text as the checks below)
        if t is _SYMBOL:
            return self.names[e.name]
        if t is _ADD:
            return "(" + " + ".join(p(a) for a in e.args) + ")"
        if t is _MUL:
            return "(" + "*".join(p(a) for a in e.args) + ")"
        if t is _INTEGER:
            return repr(float(int(e)))
        if t is _REAL:
            return repr(float(e))
        if isinstance(e, se.Symbol):
            return self.names[e.name]
        if isinstance(e, se.Integer):
            return repr(float(int(e)))
        if isinstance(e, (se.Rational, se.RealDouble)) or (isinstance(e, se.Number) and e.is_real):
            return repr(float(e))
        if e == se.pi or e == se.E:
            return repr(float(e))
        if isinstance(e, se.Add):
            return "(" + " + ".join(p(a) for a in e.args) + ")"
        if isinstance(e, se.Mul):
            return "(" + "*".join(p(a) for a in e.args) + ")"
        if isinstance(e, se.Pow):
            b, x = e.args
            if x == se.Rational(1, 2):
                return f"np.sqrt({p(b)})"
            return f"({p(b)}**{p(x)})"
        if isinstance(e, se.Piecewise):
            args = e.args
            pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
            out = "np.nan"
            for val, cond in reversed(pairs):
                out = p(val) if cond == se.true else f"np.where({p(cond)}, {p(val)}, {out})"
            return out
        if e == se.true:
            return "True"
        if e == se.false:
            return "False"
        name = type(e).__name__
        if name == "StrictLessThan":
            return f"({p(e.args[0])} < {p(e.args[1])})"
        if name == "LessThan":
            return f"({p(e.args[0])} <= {p(e.args[1])})"
        if name == "Equality":
            return f"({p(e.args[0])} == {p(e.args[1])})"
        if name == "Unequality":
            return f"({p(e.args[0])} != {p(e.args[1])})"
        if name == "And":
            return functools.reduce(lambda a, b: f"np.logical_and({a}, {b})", [p(a) for a in e.args])
        if name == "Or":
            return functools.reduce(lambda a, b: f"np.logical_or({a}, {b})", [p(a) for a in e.args])
        if name == "Not":
            return f"np.logical_not({p(e.args[0])})"
        if name == "Max":
            return functools.reduce(lambda a, b: f"np.maximum({a}, {b})", [p(a) for a in e.args])
        if name == "Min":
            return functools.reduce(lambda a, b: f"np.minimum({a}, {b})", [p(a) for a in e.args])
        fname = e.get_type_name() if hasattr(e, "get_type_name") else name
        for key in (name, fname, fname.lower()):
            if key in _FUNCS:
                return f"{_FUNCS[key]}(" + ", ".join(p(a) for a in e.args) + ")"
        raise NotImplementedError(f"cannot generate numpy code for {name}: {e}")


class _Names(dict):
    def __init__(self, fn):
        super().__init__()
        self.fn = fn

    def __getitem__(self, k):
        return self.fn(k)
