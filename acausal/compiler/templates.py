"""Templates: a component class (with its options) turned into equations over local names, once.

`flatten` renames a template for every instance, so a model with a hundred inertias differentiates and
checks the `Inertia` equations once. Templates are cached in `_TEMPLATES`, keyed by (component class,
`Component.structure_key()`): the class and its options determine the equations completely (parameter values
never enter a template). `_SOURCE_HASH` caches, per class, a hash of its source (and its bases'), which goes
into the template's signature and so into the compile-cache key.
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from pathlib import Path

import symengine as se
import sympy

from ..errors import ModelError
from ..lang.components import Component, local_view
from ..lang.connectors import Connector
from ..lang.symbolic import as_equation, der, pre, t as t_sym
from ..lang.variables import Discrete, Input, Output, Parameter, Variable
from .hybrid import mode_declaration, mode_residuals
from .ir import Template
from .symbolic import holds_conditions

#: (component class, structure key) -> Template
_TEMPLATES: dict = {}
#: component class -> hash of its source and its bases' sources
_SOURCE_HASH: dict = {}
_MODULE_HASH: dict = {}


def _local_variables(comp: Component) -> dict:
    """Local name -> (kind, unit, doc, start, prefer_state, nominal, role) of every unknown of the component."""
    out = {}
    for k, d in comp.declarations().items():
        if isinstance(d, Connector):
            if comp.port_enabled(k):
                for f, fd in type(d).fields().items():
                    kind = "potential" if type(fd).__name__ == "Potential" else "flow"
                    out[f"{k}.{f}"] = (kind, fd.unit, fd.doc, None, False, None, None)
        elif isinstance(d, Variable):
            out[k] = ("variable", d.unit, d.doc, d.start, d.prefer_state, d.nominal, d.role)
        elif isinstance(d, Output):
            out[k] = ("output", d.unit, d.doc, None, False, None, None)
        elif isinstance(d, Input):
            out[k] = ("input", d.unit, d.doc, None, False, None, None)
    return out


def _der_symbol(name: str) -> sympy.Symbol:
    return sympy.Symbol(f"der({name})", real=True)


def _expand_der(expr, known: set):
    """Replace der(...) by derivative symbols, applying the chain rule to expressions."""

    def chain(arg):
        if isinstance(arg, sympy.Symbol):
            if arg.name in known or arg.name.startswith("der("):
                return _der_symbol(arg.name)
            if arg == t_sym:
                return sympy.Integer(1)
            return sympy.Integer(0)          # a parameter: constant
        out = sympy.diff(arg, t_sym) if arg.has(t_sym) else sympy.Integer(0)
        for s in arg.free_symbols:
            if s != t_sym and (s.name in known or s.name.startswith("der(")):
                out += sympy.diff(arg, s) * _der_symbol(s.name)
        return out

    if not expr.has(der):
        return expr
    return expr.replace(lambda e: isinstance(e, der), lambda e: chain(e.args[0]))


def full_name(local: str, path: str) -> str:
    """`der(x)` local to component `path` -> `der(path.x)`."""
    depth = 0
    while local.startswith("der("):
        local, depth = local[4:-1], depth + 1
    return "der(" * depth + f"{path}.{local}" + ")" * depth


def _module_source_hash(module_name: str) -> str | None:
    """Hash of the source file of an imported module (read once per process), None when it has no `.py` file
    (a class defined in a notebook cell or at the prompt)."""
    if module_name in _MODULE_HASH:
        return _MODULE_HASH[module_name]
    h = None
    path = getattr(sys.modules.get(module_name), "__file__", None)
    if path and path.endswith(".py"):
        try:
            h = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:
            h = None
    _MODULE_HASH[module_name] = h
    return h


def _class_source_hash(cls) -> str:
    """Hash of the source of a component class and its bases (time events, decide logic, declarations): for
    a class from a module file, the whole file's text and the class's name (any edit of the file, its helper
    functions included, gives a new hash; reading a file costs less than `inspect.getsource`, which parses the
    module to find the class); else the class's own source, where Python can find it."""
    h = _SOURCE_HASH.get(cls)
    if h is None:
        m = hashlib.sha256()
        for k in cls.__mro__:
            if k.__module__.startswith(("acausal.lang", "builtins")):
                continue
            file_hash = _module_source_hash(k.__module__)
            if file_hash is not None:
                m.update(f"{k.__module__}:{k.__qualname__}:{file_hash}".encode())
                continue
            try:
                m.update(inspect.getsource(k).encode())
            except (OSError, TypeError):
                m.update(k.__qualname__.encode())
        h = _SOURCE_HASH[cls] = m.hexdigest()[:16]
    return h


def _residual(e, cls, comp, origin, known, allowed):
    """One equation of the component as a residual over local names, checked for undeclared names."""
    try:
        eq = as_equation(e)
    except TypeError as exc:
        raise ModelError(f"{cls.__name__} '{comp.name}': {origin} is not an equation ({exc})") from None
    res = eq.lhs - eq.rhs
    if res.has(pre):
        # between events a discrete variable equals its pre value; continuous variables are continuous
        res = res.replace(lambda a: isinstance(a, pre), lambda a: a.args[0])
    res = _expand_der(res, known)
    bad = sorted(s.name for s in res.free_symbols if s.name not in allowed and not s.name.startswith("der("))
    if bad:
        raise ModelError(f"{cls.__name__} '{comp.name}': {origin} uses undeclared name(s) {', '.join(bad)}",
                         hint="declare them as Parameter, Variable, Input or Output of the class")
    return res


def template_of(comp: Component) -> Template:
    """The (cached) template of a leaf component."""
    key = (type(comp), comp.structure_key())
    tpl = _TEMPLATES.get(key)
    if tpl is not None:
        return tpl
    cls = type(comp)
    variables = _local_variables(comp)
    params = tuple(k for k, d in comp.declarations().items() if isinstance(d, Parameter))
    discrete = tuple(k for k, d in comp.declarations().items() if isinstance(d, Discrete))
    mode = mode_declaration(comp)
    if mode is not None and mode[0] not in discrete:
        discrete = discrete + (mode[0],)
    known = set(variables)
    allowed = known | set(params) | set(discrete) | {"t"}
    view = local_view(comp)
    raw = list(view.equations()) + mode_residuals(view)
    eqs, texts, dvars = [], [], set()
    for i, e in enumerate(raw):
        res = _residual(e, cls, comp, f"{cls.__name__}.equations[{i}]", known, allowed)
        for s in res.free_symbols:
            n = s.name
            while n.startswith("der("):
                n = n[4:-1]
                dvars.add(n)
        eqs.append(se.sympify(res))
        texts.append(sympy.srepr(res))
    meta = repr(sorted(variables.items())) + repr(params) + repr(discrete) + _class_source_hash(cls)
    tpl = Template(cls.__qualname__, tuple(eqs), variables, frozenset(dvars), params, discrete,
                   f"{cls.__module__}.{cls.__qualname__}{comp.structure_key()}:{meta}:" + "|".join(texts),
                   holds_conditions(eqs))
    _TEMPLATES[key] = tpl
    return tpl
