"""Flattening: a `Model` becomes a `FlatSystem` of equations over dotted names.

Each component class (with its options) is turned into equations once, with local names (a template, see
`templates`); every instance is then a renaming of its template. Connections are grouped into connection sets
(connected components of the port graph, `graphs.Graph`): potentials become equal along a spanning tree of the
set, flows sum to zero, and an unconnected port is a free end whose flows are zero. Every equation keeps its
origin. Components with modes also give a `HybridSpec` (`hybrid.build_spec`). The flat system records whether
any expression can hold a relation or floor() (`FlatSystem.conditions`).

The steps, in order: `_Flattener.components` walks the component tree (parameters, ports, signals, the
renamed template equations, time events, hybrid specs), `connections` builds the port and signal graphs,
`port_sets` writes the connection equations, `signal_sets` classifies every input (connected, bound or
external).
"""

from __future__ import annotations

import symengine as se
from symengine.lib.symengine_wrapper import DictBasic
import sympy

from ..errors import ConnectError, ModelError, ParameterError
from ..lang.components import Composite, Model, PortRef, SignalRef
from ..lang.symbolic import t as t_sym
from ..lang.variables import Discrete, Input, Output, Parameter, Variable
from .graphs import Graph
from .hybrid import build_spec
from .ir import DiscreteInfo, FlatEquation, FlatSystem, InputInfo, ParamInfo, TimeEventSpec, VarInfo
from .symbolic import holds_conditions
from .templates import full_name, template_of


def _walk(container, prefix: str):
    """Yield (path, component, container, container_prefix) depth first."""
    for name, comp in container._components.items():
        path = prefix + name
        yield path, comp, container, prefix
        if isinstance(comp, Composite):
            yield from _walk(comp, path + ".")


def _prefix_expr(expr, prefix: str, where: str):
    """Turn an expression over a container's local names into one over dotted names."""
    if isinstance(expr, (int, float)):
        return se.Float(float(expr)) if not float(expr).is_integer() else se.Integer(int(expr))
    if isinstance(expr, SignalRef):
        raise ModelError(f"{where}: a signal cannot be used as a value", hint="connect it instead")
    e = sympy.sympify(expr)
    m = {s: sympy.Symbol(prefix + s.name, real=True) for s in e.free_symbols if s != t_sym and prefix}
    return se.sympify(e.xreplace(m) if m else e)


def _kind_of(field_decl) -> str:
    return "potential" if type(field_decl).__name__ == "Potential" else "flow"


class _Flattener:
    """The state of one flattening; each method is one step (see the module docstring)."""

    def __init__(self, model: Model, external_inputs):
        self.model = model
        self.external = set(external_inputs)
        self.equations: list = []
        self.variables: dict = {}
        self.derivatives: dict = {}
        self.parameters: dict = {}
        self.discrete: dict = {}
        self.time_events: list = []
        self.hybrid: list = []
        self.components: dict = {}
        self.param_problems: list = []
        self.input_bindings: dict = {}     # full input name -> expression
        self.comp_inputs: dict = {}        # full input name -> (unit, component)
        self.port_graph = Graph()
        self.port_info: dict = {}          # node -> (full port path, side, connector class)
        self.sig_graph = Graph()
        self.sig_info: dict = {}           # node -> (full signal path, role: driver|driven)
        self.edge_origin: dict = {}
        self.composite_connections: list = []
        self.free_ends: list = []
        self.sets: list = []
        self._connector_fields: dict = {}  # connector class -> (potentials, flows), once per flattening
        self._template_symbols: dict = {}  # id(template) -> (template, its local symbols), see _local_symbols
        self.template_conditions = False   # whether a leaf's equations hold a relation or floor()

    # -- step 1: the component tree ------------------------------------------------------------------
    def components_step(self):
        for path, comp, container, cprefix in _walk(self.model, ""):
            self.components[path] = type(comp).__name__
            self._parameters(comp, path, cprefix)
            self._ports(comp, path)
            self._signals(comp, path, cprefix)
            if isinstance(comp, Composite):
                self._composite(comp, path)
            else:
                self._leaf(comp, path)

    def _parameters(self, comp, path, cprefix):
        for k, d in comp.declarations(Parameter).items():
            full = f"{path}.{k}"
            v = comp._values[k]
            if isinstance(v, sympy.Basic) and not v.is_number:
                val = _prefix_expr(v, cprefix, full)
            else:
                val = float(v)
                why = d.violation(val)
                if why:
                    self.param_problems.append(f"{full} {why}  ({type(comp).__name__} '{path}': {d.doc})")
            self.parameters[full] = ParamInfo(full, val, d.unit, d.doc, path, d)

    def _ports(self, comp, path):
        sides = ("in", "out") if isinstance(comp, Composite) else ("in",)
        for pname, pcls in comp.ports().items():
            for side in sides:
                node = (f"{path}.{pname}", side)
                self.port_graph.add_node(node)
                self.port_info[node] = (node[0], side, pcls)

    def _signals(self, comp, path, cprefix):
        for k, d in comp.declarations((Input, Output)).items():
            full = f"{path}.{k}"
            is_out = isinstance(d, Output)
            self.sig_graph.add_node((full, "in"))
            self.sig_info[(full, "in")] = (full, "driver" if is_out else "driven")
            if isinstance(comp, Composite):
                self.sig_graph.add_node((full, "out"))
                self.sig_info[(full, "out")] = (full, "driven" if is_out else "driver")
            if isinstance(d, Input):
                self.comp_inputs[full] = (d.unit, path)
                if k in comp._bindings:
                    b = comp._bindings[k]
                    if isinstance(b, SignalRef):
                        raise ModelError(f"{path}.{k} is bound to signal {b.path}",
                                         hint=f"connect it: connect({b.path}, {path}.{k})")
                    self.input_bindings[full] = _prefix_expr(b, cprefix, full)

    def _composite(self, comp, path):
        # the parts are walked after their composite: connect them once every port exists
        self.composite_connections.extend((refs, origin, f"{path}.", comp) for refs, origin in comp._connections)
        for pname, pcls in comp.ports().items():       # an outer port joins its outside and inside sets
            for f, fd in pcls.fields().items():
                name = f"{path}.{pname}.{f}"
                self.variables[name] = VarInfo(name, _kind_of(fd), fd.unit, fd.doc, path)
        for k, d in comp.declarations(Output).items():
            self.variables[f"{path}.{k}"] = VarInfo(f"{path}.{k}", "output", d.unit, d.doc, path)
        for k in comp.declarations(Variable):
            raise ModelError(f"Composite {type(comp).__name__} declares Variable {k}",
                             hint="a composite gets its behaviour from its parts; move it into a part")

    def _local_symbols(self, tpl):
        """The local symbols of a template, in renaming order: (variables, derivatives, parameters and
        discretes), each a list of (local name, symbol); made once per template and flattening (every
        instance renames the same ones)."""
        got = self._template_symbols.get(id(tpl))
        if got is None:
            got = self._template_symbols[id(tpl)] = (
                tpl,
                [(local, se.Symbol(local)) for local in tpl.variables],
                [(local, se.Symbol(f"der({local})")) for local in tpl.derivatives],
                [(local, se.Symbol(local)) for local in tpl.parameters + tpl.discrete])
        return got[1:]

    def _leaf(self, comp, path):
        tpl = template_of(comp)
        self.template_conditions = self.template_conditions or tpl.conditions
        ren = {}
        variables, derivatives, others = self._local_symbols(tpl)
        tvars = tpl.variables
        for local, sym in variables:
            kind, unit, doc, start, pref, nom, role = tvars[local]
            full = f"{path}.{local}"
            ren[sym] = se.Symbol(full)
            if kind == "input":
                continue           # classified by signal_sets (connected, bound or external)
            self.variables[full] = VarInfo(full, kind, unit, doc, path, start, pref, nom, role)
        for local, sym in derivatives:
            full = full_name(local, path)
            self.derivatives[full] = f"der({full})"
            ren[sym] = se.Symbol(f"der({full})")
        for local, sym in others:
            ren[sym] = se.Symbol(f"{path}.{local}")
        cls_name = type(comp).__name__
        # symengine converts a Python dict into its own map on every xreplace call: once per component
        ren_map = DictBasic(ren)
        for i, r in enumerate(tpl.equations):
            self.equations.append(FlatEquation(r.xreplace(ren_map), f"{path}: {cls_name}.equations[{i}]"))
        for start, period, offsets in getattr(comp, "time_events", lambda: [])():
            self.time_events.append(TimeEventSpec(
                path, _prefix_expr(start, path + ".", path),
                None if period is None else _prefix_expr(period, path + ".", path),
                tuple(_prefix_expr(o, path + ".", path) for o in offsets)))
        spec = build_spec(comp, path, ren)
        if spec is not None:
            self.hybrid.append(spec)
            self.discrete.update(spec.discrete)
        for k, d in comp.declarations(Discrete).items():
            full = f"{path}.{k}"
            self.discrete.setdefault(full, DiscreteInfo(full, float(d.start), d.unit, d.doc, path))

    # -- step 2: the connection graphs ---------------------------------------------------------------
    def connections_step(self):
        for refs, origin, prefix, container in self.composite_connections:
            self._add_connection(refs, origin, prefix, container)
        for refs, origin in self.model._connections:
            self._add_connection(refs, origin, "", self.model)
        if self.param_problems:
            raise ParameterError(f"Model '{self.model.name}': {len(self.param_problems)} parameter value(s) out "
                                 "of bounds", problems=self.param_problems, hint="fix the values passed to the "
                                 "components")

    def _add_connection(self, refs, origin, prefix, container):
        nodes = []
        for r in refs:
            side = "out" if r.component is container else "in"
            path = prefix + (r.name if side == "out" else f"{r.component.name}.{r.name}")
            nodes.append((path, side))
        if prefix:                         # name the ports by their full dotted paths
            loc = origin.split(" at ", 1)[1] if " at " in origin else ""
            origin = "connect(" + ", ".join(n[0] for n in nodes) + ")" + (f" at {loc}" if loc else "")
        g = self.port_graph if isinstance(refs[0], PortRef) else self.sig_graph
        for a, b in zip(nodes, nodes[1:]):
            for n in (a, b):
                if n not in g:
                    raise ConnectError(f"{origin}: {n[0]} is not a port of the model", hint="is the port disabled?")
            g.add_edge(a, b)
            self.edge_origin[frozenset((a, b))] = origin

    # -- step 3: physical connection sets ------------------------------------------------------------
    def _fields_of(self, cls):
        """(potentials, flows) of a connector class (each class's fields walk its MRO: once per flattening)."""
        pf = self._connector_fields.get(cls)
        if pf is None:
            pf = self._connector_fields[cls] = (cls.potentials(), cls.flows())
        return pf

    def port_sets_step(self):
        g = self.port_graph
        for nodes in g.components():
            nodes = sorted(nodes)
            cls = self.port_info[nodes[0]][2]
            potentials, flows = self._fields_of(cls)
            if len(nodes) == 1:
                pth, side, _ = self.port_info[nodes[0]]
                for f in flows:
                    self.equations.append(FlatEquation(se.Symbol(f"{pth}.{f}"), f"free end {pth} ({f} = 0)",
                                                       "free_end"))
                if side == "in":
                    self.free_ends.append(pth)
                continue
            self.sets.append(tuple(f"{n[0]}" + ("" if n[1] == "in" else " (inside)") for n in nodes))
            # `nodes` is a whole connected component: searching the graph itself visits the same edges in the
            # same order as its subgraph would
            for a, b in g.bfs_edges(nodes[0]):
                org = self.edge_origin.get(frozenset((a, b)), "connect")
                for f in potentials:
                    self.equations.append(FlatEquation(se.Symbol(f"{a[0]}.{f}") - se.Symbol(f"{b[0]}.{f}"), org,
                                                       "connect"))
            origins = sorted({self.edge_origin.get(e, "connect") for e in g.incident_edges(nodes)})
            for f in flows:
                terms = [se.Symbol(f"{n[0]}.{f}") * (1 if n[1] == "in" else -1) for n in nodes]
                self.equations.append(FlatEquation(se.Add(*terms), "; ".join(origins) + f" (sum of {f})",
                                                   "connect"))

    # -- step 4: signal connection sets and the inputs ------------------------------------------------
    def signal_sets_step(self) -> dict:
        problems, inputs, connected = [], {}, set()
        for nodes in self.sig_graph.components():
            nodes = sorted(nodes)
            if len(nodes) == 1:
                continue
            drivers = [n for n in nodes if self.sig_info[n][1] == "driver"]
            driven = [n for n in nodes if self.sig_info[n][1] == "driven"]
            origins = sorted({self.edge_origin.get(e, "connect")
                              for e in self.sig_graph.incident_edges(nodes)})     # a whole component: its edges
            connected.update(n[0] for n in driven)
            if len(drivers) != 1:
                what = "no output drives" if not drivers else f"{len(drivers)} outputs drive"
                problems.append(f"{what} the signal set {{{', '.join(n[0] for n in nodes)}}}  [{'; '.join(origins)}]")
                continue
            for n in driven:
                self.equations.append(FlatEquation(se.Symbol(n[0]) - se.Symbol(drivers[0][0]), "; ".join(origins),
                                                   "signal"))
        for full, (unit, path) in self.comp_inputs.items():
            bound, ext = full in self.input_bindings, full in self.external
            if full in connected:
                if bound or ext:
                    problems.append(f"input {full} is connected and also {'bound' if bound else 'declared external'}")
                    continue
                self.variables[full] = VarInfo(full, "input", unit, "", path)
            elif bound or ext:
                inputs[full] = InputInfo(full, self.input_bindings.get(full), ext, unit, path)
            else:
                problems.append(f"input {full} ({self.components[path]} '{path}') is not connected, bound or external")
        unknown_ext = sorted(self.external - set(self.comp_inputs))
        if unknown_ext:
            problems.append(f"inputs=[...] names unknown input(s): {', '.join(unknown_ext)}")
        if problems:
            first = next((p for p in problems if "not connected" in p), None)
            hint = None
            if first:
                name = first.split()[1]
                hint = (f"connect {name} to a signal source, bind it at construction, or pass "
                        f"inputs=[\"{name}\"] to compile_model and a function to simulate")
            raise ModelError(f"Model '{self.model.name}': {len(problems)} signal problem(s)", problems=problems,
                             hint=hint)
        return inputs


def flatten(model: Model, external_inputs=()) -> FlatSystem:
    """Flatten `model` into a `FlatSystem`. `external_inputs` lists dotted input names supplied at run time."""
    if not isinstance(model, Model):
        raise TypeError(f"flatten() expects a Model, got {type(model).__name__}")
    f = _Flattener(model, external_inputs)
    f.components_step()
    f.connections_step()
    f.port_sets_step()
    inputs = f.signal_sets_step()
    # connection, free-end and signal equations are sums of symbols: conditions can only come from the
    # components' equations, the parameter expressions, the input bindings, modes and time events
    conditions = (f.template_conditions or bool(f.hybrid) or bool(f.time_events)
                  or holds_conditions(p.value for p in f.parameters.values())
                  or holds_conditions(i.binding for i in inputs.values() if i.binding is not None))
    return FlatSystem(model.name, tuple(f.equations), f.variables, f.derivatives, f.parameters, inputs, f.discrete,
                      tuple(f.free_ends), tuple(f.sets), (), tuple(f.time_events), tuple(f.hybrid), f.components,
                      conditions)


def template_signature(model: Model, external_inputs=()) -> str:
    """A text that determines the flat equations (for the compile cache), built without flattening."""
    parts = [model.name, "ext:" + ",".join(sorted(external_inputs))]
    for path, comp, container, cprefix in _walk(model, ""):
        parts.append(f"C {path} {type(comp).__module__}.{type(comp).__qualname__} {comp.structure_key()}")
        for k, v in comp._values.items():
            if isinstance(v, sympy.Basic) and not v.is_number:
                parts.append(f"P {path}.{k}={sympy.srepr(v)}")
        for k, b in comp._bindings.items():
            parts.append(f"B {path}.{k}={sympy.srepr(sympy.sympify(b)) if not isinstance(b, SignalRef) else b.path}")
        if isinstance(comp, Composite):
            parts.extend(f"K {path} {o.split(' at ')[0]}" for _, o in comp._connections)
        else:
            parts.append("T " + template_of(comp).signature)
    parts.extend(f"K {o.split(' at ')[0]}" for _, o in model._connections)
    return "\n".join(parts)


def parameter_values(model: Model) -> dict:
    """Full parameter name -> (value, declaration) for every component (cheap: builds no equation)."""
    out = {}
    for path, comp, container, cprefix in _walk(model, ""):
        for k, d in comp.declarations(Parameter).items():
            out[f"{path}.{k}"] = (comp._values[k], d)
    return out
