"""Components, composites and models.

A `Component` is a class: declarations first (ports, parameters, inputs, outputs, variables), then
`equations()`. Inside `equations()` every declaration is a sympy symbol named locally (`J`, `flange_a.phi`);
flattening prefixes the instance path, so each component class is turned into equations once (a template)
however many instances a model has.

A `Composite` builds sub-components in `build()` and exposes outer ports. A `Model` is the top-level container.
"""

from __future__ import annotations

import copy
import os
import sys
import textwrap

import sympy

from ..errors import ConnectError, ModelError, ParameterError
from . import display
from .connectors import Connector
from .modes import Mode
from .variables import _MISSING, Declaration, Discrete, Input, Option, Output, Parameter, Variable, symbol


class PortSymbols:
    """A port seen from inside a component's equations: its fields as local symbols."""

    __slots__ = ("_name", "_cls")

    def __init__(self, name: str, cls: type[Connector]):
        self._name, self._cls = name, cls

    def __getattr__(self, field):
        if field in self._cls.fields():
            return symbol(f"{self._name}.{field}")
        raise AttributeError(f"connector {self._cls.__name__} has no field {field!r} "
                             f"(fields: {', '.join(self._cls.fields())})")


class PortRef:
    """A port of a component instance, as used in `connect()`."""

    __slots__ = ("component", "name", "connector")

    def __init__(self, component, name: str, connector: type[Connector]):
        self.component, self.name, self.connector = component, name, connector

    @property
    def path(self) -> str:
        return f"{self.component.name}.{self.name}"

    def __getattr__(self, field):
        if field in ("component", "name", "connector"):
            raise AttributeError(field)
        if field in self.connector.fields():
            return f"{self.path}.{field}"
        raise AttributeError(f"port {self.path} ({self.connector.__name__}) has no field {field!r}")

    def __repr__(self):
        return f"<port {self.path}: {self.connector.__name__}>"


class SignalRef:
    """An input or output signal of a component instance, as used in `connect()`."""

    __slots__ = ("component", "name", "decl")

    def __init__(self, component, name: str, decl: Declaration):
        self.component, self.name, self.decl = component, name, decl

    @property
    def path(self) -> str:
        return f"{self.component.name}.{self.name}"

    @property
    def is_output(self) -> bool:
        return isinstance(self.decl, Output)

    def __repr__(self):
        return f"<{'output' if self.is_output else 'input'} {self.path}>"


_SECTIONS = (("Ports", Connector), ("Parameters", Parameter), ("Options", Option), ("Inputs", Input),
             ("Outputs", Output), ("Variables", Variable), ("Discrete variables", Discrete))


def _mode_section(cls) -> str:
    items = [d for d in cls._declarations.values() if isinstance(d, Mode)]
    if not items:
        return ""
    lines = ["Modes", "-----"]
    for d in items:
        lines.append(f"{d.name} : {', '.join(d.labels)}" + (f" (start {d.start})" if d.start else ""))
        lines.append(f"    {d.doc}")
    return "\n".join(lines)


def _generated_doc(cls) -> str:
    """numpydoc sections listing the declarations (generated, so they cannot drift from the code)."""
    parts = []
    for title, kind in _SECTIONS:
        items = [d for d in cls._declarations.values() if isinstance(d, kind)]
        if not items:
            continue
        lines = [title, "-" * len(title)]
        for d in items:
            if isinstance(d, Connector):
                lines.append(f"{d.name} : {type(d).__name__}")
            elif isinstance(d, Option):
                lines.append(f"{d.name} : option" + (f", default {d.default!r}" if d.default is not
                                                      _MISSING else ""))
            else:
                extra = ""
                if isinstance(d, Parameter) and d.has_default:
                    extra = f", default {d.default!r}"
                lines.append(f"{d.name} : [{d.unit}]{extra}")
            lines.append(f"    {d.doc}")
        parts.append("\n".join(lines))
    modes = _mode_section(cls)
    if modes:
        parts.append(modes)
    return "\n\n".join(parts)


class Component:
    """Base of all components. Subclasses declare ports, parameters, signals and variables, and
    implement `equations()` (always starting with `*super().equations()`)."""

    _declarations: dict = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        decls = {}
        for klass in reversed(cls.__mro__):
            for k, v in vars(klass).items():
                if isinstance(v, (Declaration, Connector)):
                    decls[k] = v
                elif k in decls and not isinstance(v, (Declaration, Connector)):
                    del decls[k]              # a subclass may remove an inherited declaration
        cls._declarations = decls
        own = cls.__dict__.get("__doc__") or ""
        cls._own_doc = textwrap.dedent(own).strip() if own else ""
        cls.__doc__ = (cls._own_doc + "\n\n" + _generated_doc(cls)).strip()

    def __init__(self, name: str, **kwargs):
        if not isinstance(name, str) or not name.isidentifier():
            raise ModelError(f"Component name {name!r} is not a valid identifier",
                             hint="use letters, digits and underscores, e.g. 'clutch1'")
        self.name = name
        self._parent = None
        self._local_symbols = False         # True only on a local_view (see there)
        self._options, self._values, self._bindings = {}, {}, {}
        cls = type(self)
        decls = cls._declarations
        unknown = [k for k in kwargs if k not in decls or not isinstance(decls[k], (Parameter, Option, Input))]
        if unknown:
            allowed = [k for k, d in decls.items() if isinstance(d, (Parameter, Option, Input))]
            raise ModelError(f"{cls.__name__} '{name}' got unknown argument(s): {', '.join(unknown)}",
                             hint=f"{cls.__name__} accepts: {', '.join(allowed) or 'no arguments'}")
        missing = []
        for k, d in decls.items():
            if isinstance(d, Option):
                if k in kwargs:
                    self._options[k] = kwargs[k]
                elif d.default is not _MISSING:
                    self._options[k] = d.default
                else:
                    missing.append(k)
        for k, d in decls.items():
            if isinstance(d, Parameter):
                if k in kwargs:
                    self._values[k] = _as_value(kwargs[k], f"{name}.{k}")
                elif d.has_default:
                    self._values[k] = d.default
                else:
                    missing.append(k)
            elif isinstance(d, Input) and k in kwargs:
                self._bindings[k] = kwargs[k]
        if missing:
            raise ParameterError(
                f"{cls.__name__} '{name}' is missing required argument(s): {', '.join(missing)}",
                problems=[decls[k].describe() for k in missing],
                hint=f"physical parameters have no default; pass e.g. {cls.__name__}('{name}', "
                     f"{missing[0]}=...)")
        self.setup()

    # -- extension points ------------------------------------------------------------------------------
    def setup(self):
        """Called at the end of construction (composites build their parts here)."""

    def equations(self) -> list:
        """The component's always-active equations (local symbols)."""
        return []

    def mode_equations(self, mode: str) -> list:
        """Equations valid in `mode` (components with a Mode): the same number in every mode."""
        return []

    def transitions(self) -> list:
        """Mode transitions (components with a Mode); each fires when its guard rises through zero."""
        return []

    def probes(self) -> dict:
        """Values (local name -> expression) that `decide()` needs at events."""
        return {}

    #: True where `decide()` returns None whenever `initial` is False (it only chooses the start mode): the
    #: event loop then takes the declared transitions after the start without asking it
    decides_at_start_only = False

    def decide(self, mode: str, values: dict, initial: bool):
        """Mode after an event (or at the start when `initial`), from the probe values; None means: use the
        declared transitions (the first whose guard is positive fires)."""
        return None

    def in_mode(self, label: str):
        """The condition 'this component is in mode `label`' (for use in equations)."""
        (name, decl), = [(k, d) for k, d in type(self)._declarations.items() if isinstance(d, Mode)]
        return sympy.Eq(symbol(name), decl.index(label))

    def structure_key(self) -> tuple:
        """What, besides the class, changes this component's equations (its options)."""
        return tuple(sorted((k, repr(v)) for k, v in self._options.items()))

    # -- declarations seen from outside and inside ----------------------------------------------------
    def _symbol(self, name: str):
        decl = type(self)._declarations[name]
        if not self._local_symbols and isinstance(decl, (Input, Output)):
            return SignalRef(self, name, decl)
        return symbol(name)

    def _port(self, name: str):
        decl = type(self)._declarations[name]
        if not self.port_enabled(name):
            raise ModelError(f"Port {self.name}.{name} is disabled",
                             hint=f"it exists only when {decl.enabled_by}=True")
        if self._local_symbols:
            return PortSymbols(name, type(decl))
        return PortRef(self, name, type(decl))

    def port_enabled(self, name: str) -> bool:
        decl = type(self)._declarations[name]
        return decl.enabled_by is None or bool(self._options.get(decl.enabled_by))

    def ports(self) -> dict:
        """Enabled ports: name -> connector class."""
        return {k: type(d) for k, d in type(self)._declarations.items()
                if isinstance(d, Connector) and self.port_enabled(k)}

    def declarations(self, kind=None) -> dict:
        return {k: d for k, d in type(self)._declarations.items() if kind is None or isinstance(d, kind)}

    def value(self, name: str):
        """The numeric (or expression) value given to parameter `name`."""
        return self._values[name]

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"


def local_view(comp: Component) -> Component:
    """A shallow copy of `comp` on which declarations read as local symbols: ports as `PortSymbols`, inputs and
    outputs as symbols (on the component itself they are `PortRef`s and `SignalRef`s, for `connect`).

    The compiler calls `equations()`, `mode_equations()`, `transitions()` and `probes()` on this view, so
    compiling never changes the user's component."""
    view = copy.copy(comp)
    view._local_symbols = True
    return view


def _as_value(v, where: str):
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, sympy.Basic):
        return v
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"Parameter {where} = {v!r} is not a number or a sympy expression") from None


def _caller_location() -> str:
    f = sys._getframe(2)
    while f is not None and f.f_globals.get("__name__", "").startswith("acausal.lang.components"):
        f = f.f_back
    if f is None:
        return ""
    return f"{os.path.basename(f.f_code.co_filename)}:{f.f_lineno}"


class _Container:
    """What Model and Composite share: adding components and connecting their ports."""

    def _init_container(self):
        self._components: dict[str, Component] = {}
        self._connections: list[tuple[tuple, str]] = []

    @property
    def components(self) -> dict:
        return dict(self._components)

    def add(self, component: Component) -> Component:
        """Add a component and return it."""
        if not isinstance(component, Component):
            raise ModelError(f"{self._label()}.add() expects a Component, got {component!r}",
                             hint="construct it first, e.g. m.add(Inertia('j1', J=0.1))")
        if component.name in self._components:
            raise ModelError(f"{self._label()} already has a component named '{component.name}'",
                             hint="instance names must be unique within a model or composite")
        if component._parent is not None and component._parent is not self:
            raise ModelError(f"Component '{component.name}' already belongs to {component._parent._label()}")
        component._parent = self
        self._components[component.name] = component
        return component

    def connect(self, a, b, *more):
        """Connect two or more ports of the same connector class (or an output to inputs)."""
        refs = (a, b) + more
        loc = _caller_location()
        text = "connect(" + ", ".join(getattr(r, "path", repr(r)) for r in refs) + ")"
        origin = text + (f" at {loc}" if loc else "")
        problems = []
        for r in refs:
            if not isinstance(r, (PortRef, SignalRef)):
                problems.append(f"{r!r} is not a port or signal (use e.g. j1.flange_a)")
                continue
            owner = r.component
            if owner is not self and self._components.get(owner.name) is not owner:
                problems.append(f"{r.path}: component '{owner.name}' is not in {self._label()} "
                                f"(add it with {self._label_var()}.add(...) first)")
        if problems:
            raise ConnectError(f"Cannot {text}", problems=problems)
        kinds = {type(r) for r in refs}
        if len(kinds) > 1:
            raise ConnectError(f"Cannot {text}: a physical port cannot be connected to a signal",
                               problems=[f"{r.path}: {'port' if isinstance(r, PortRef) else 'signal'}"
                                         for r in refs])
        if isinstance(a, PortRef):
            classes = {r.connector for r in refs}
            if len(classes) > 1:
                raise ConnectError(f"Cannot {text}: connectors of different classes",
                                   problems=[f"{r.path}: {r.connector.__name__} ({r.connector.domain})"
                                             for r in refs],
                                   hint="only ports of one connector class (one physical domain) can be joined")
        seen = set()
        for r in refs:
            key = (id(r.component), r.name)
            if key in seen:
                raise ConnectError(f"Cannot {text}: {r.path} appears twice")
            seen.add(key)
        self._connections.append((refs, origin))

    def _label(self) -> str:
        return f"{'model' if isinstance(self, Model) else type(self).__name__} '{self.name}'"

    def _label_var(self) -> str:
        return "m" if isinstance(self, Model) else "self"


class Composite(_Container, Component):
    """A component built from sub-components, with its own outer ports.

    Subclasses declare outer ports/parameters like any component and implement `build()`, using
    `self.add(...)` and `self.connect(self.flange_a, part.flange_a)`. Inside `build()`, `self.<parameter>` is a
    symbol that can be passed to the parts (`IdealGear("gear", ratio=self.ratio)`).
    """

    def setup(self):
        self._init_container()
        self.build()

    def build(self):
        """Add and connect the parts."""

    def _symbol(self, name: str):
        decl = type(self)._declarations[name]
        if isinstance(decl, (Input, Output)) and not self._local_symbols:
            return SignalRef(self, name, decl)
        return symbol(name)


class Model(_Container):
    """A model: components and their connections. `Model(name)` then `add` and `connect`."""

    def __init__(self, name: str):
        if not isinstance(name, str) or not name:
            raise ModelError(f"Model name {name!r} must be a non-empty string")
        self.name = name
        self._init_container()

    def __repr__(self):
        return f"Model({self.name!r}: {len(self._components)} components, {len(self._connections)} connections)"

    def _repr_html_(self):
        return display.show("model_html", self)

    def diagram(self, path=None, **kwargs):
        """Draw the component topology (see `acausal.inspection.diagram.draw_diagram`)."""
        return display.show("diagram", self, path, **kwargs)


__all__ = ["Component", "Composite", "Model", "PortRef", "SignalRef", "local_view"]
