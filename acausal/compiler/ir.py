"""The intermediate representations (IR) of the compiler, in pipeline order.

Every pass is a function from one of these frozen values to the next; passes import their input and output
types from here, never from each other. Each class says which pass makes it and which passes read it.

    Model --flatten--> FlatSystem --eliminate_aliases--> FlatSystem --build_incidence--> Incidence
          --analyze_structure (pantelides, dummy_derivatives: PantelidesResult)--> StructuralAnalysis
          --reduce_system--> ReducedSystem --generate--> NumericModel
"""

from __future__ import annotations

from dataclasses import dataclass, field

from operator import attrgetter

import numpy as np
import symengine as se
import sympy
from scipy import sparse


# -- pickling: many small records as columns -----------------------------------------------------------
# A compiled model's cache entry holds tens of thousands of equations, variable records, assignments and
# blocks (a chain of 1000 elements: 18 000 FlatEquation, 16 000 VarInfo, 12 000 Assign, 12 000 Block).
# Pickled one by one, each record costs a class reference, an empty argument tuple and a dict of its fields;
# the systems that hold them (FlatSystem, StructuralAnalysis, ReducedSystem) pickle them instead as one
# tuple per field ("columns") and rebuild the same records (same class, same field values in the same
# order, as unpickling would) when loaded: a third of the time of writing the cache entry. A sequence or dict
# of anything else (a subclass, mixed types, a record with extra attributes) is pickled as it is.
_FIELDS: dict = {}


def _field_names(cls) -> tuple:
    names = _FIELDS.get(cls)
    if names is None:
        names = _FIELDS[cls] = tuple(cls.__dataclass_fields__)
    return names


def _pack(records, cls):
    """`records` (a sequence) as ("columns", n, columns) if every one is exactly a `cls` with just its
    fields, else ("plain", records)."""
    names = _field_names(cls)
    n = len(names)
    if records and (set(map(type, records)) != {cls} or set(map(len, map(vars, records))) != {n}):
        return ("plain", records)
    rows = list(map(attrgetter(*names), records)) if n > 1 else [(getattr(r, names[0]),) for r in records]
    return ("columns", len(rows), tuple(zip(*rows)) if rows else ())


def _unpack(packed, cls) -> list:
    if packed[0] == "plain":
        return packed[1]
    _, count, columns = packed
    names = _field_names(cls)
    new = object.__new__
    out = []
    for row in (zip(*columns) if count else ()):
        r = new(cls)
        r.__dict__.update(zip(names, row))
        out.append(r)
    return out


def _pack_dict(d: dict, cls):
    packed = _pack(tuple(d.values()), cls)
    return ("plain", d) if packed[0] == "plain" else (tuple(d), packed)


def _unpack_dict(packed, cls) -> dict:
    if packed[0] == "plain":
        return packed[1]
    keys, records = packed
    return dict(zip(keys, _unpack(records, cls)))


def _rebuild(cls, state: dict, packed: dict):
    """A system pickled by `_reduce`: its attributes (in their order), the packed ones unpacked ("seq": a
    tuple of records, "dict": a dict of records)."""
    for name, (kind, rcls, value) in packed.items():
        state[name] = tuple(_unpack(value, rcls)) if kind == "seq" else _unpack_dict(value, rcls)
    obj = object.__new__(cls)
    obj.__dict__.update(state)
    return obj


def _reduce(obj, seqs: dict, dicts: dict):
    """`__reduce__` of a system: the attributes named in `seqs` (tuples of records of the given class) and in
    `dicts` (dicts of such records) as columns, the others as they are."""
    state = dict(obj.__dict__)
    packed = {}
    for name, rcls in seqs.items():
        value = state[name]
        p = _pack(value, rcls) if type(value) is tuple else ("plain",)
        if p[0] != "plain":
            packed[name] = ("seq", rcls, p)
            state[name] = None                  # (its place in the attribute order; filled in by _rebuild)
    for name, rcls in dicts.items():
        value = state[name]
        p = _pack_dict(value, rcls) if type(value) is dict else ("plain",)
        if p[0] != "plain":
            packed[name] = ("dict", rcls, p)
            state[name] = None
    return (_rebuild, (type(obj), state, packed))


# -- flatten ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FlatEquation:
    """One scalar equation `residual = 0` and where it came from.

    Made by `flatten` (and kept or rewritten by `eliminate_aliases`); read by `build_incidence`, `reduce_system` and inspection.
    """

    residual: se.Basic
    origin: str
    kind: str = "component"      # component | connect | free_end | signal

    def to_sympy(self):
        return sympy.sympify(self.residual)


@dataclass(frozen=True)
class VarInfo:
    """A declared variable of the flat model.

    Made by `flatten`; read by `eliminate_aliases` (representative choice), `reduce_system` (starts, nominals),
    the simulator (initial values) and `linearize` (the roles of variables)."""

    name: str
    kind: str                    # variable | output | input | potential | flow
    unit: str
    doc: str
    component: str
    start: float | None = None
    prefer_state: bool = False
    nominal: float | None = None
    role: str | None = None      # what the variable means physically (see acausal.lang.variables.ROLES)


@dataclass(frozen=True)
class ParamInfo:
    """A parameter of the flat model.

    Made by `flatten`; read by `reduce_system` (free and dependent parameters) and `linearize` (roles)."""

    name: str
    value: object                # float, or a symengine expression of other parameters
    unit: str
    doc: str
    component: str
    decl: object = None          # the Parameter declaration (bounds, role)


@dataclass(frozen=True)
class InputInfo:
    """An input that is a known function of time: bound at construction, or external.

    Made by `flatten`; read by `build_incidence` (time-varying coefficients) and `reduce_system`.
    """

    name: str
    binding: se.Basic | None     # expression of t and parameters, or None
    external: bool
    unit: str
    component: str


@dataclass(frozen=True)
class DiscreteInfo:
    """A discrete variable (a mode or a held value) of the flat model.

    Made by `flatten` (and `build_spec` for mode variables); read by `reduce_system`."""

    name: str
    start: float
    unit: str
    doc: str
    component: str
    labels: tuple = ()           # mode names, for a mode variable


@dataclass(frozen=True)
class TimeEventSpec:
    """Times at which the model has a discontinuity in time: start + k*period + offset.

    Made by `flatten` from the components' time events; read by the simulator (`time_event_times`).
    """

    component: str
    start: se.Basic
    period: se.Basic | None = None
    offsets: tuple = (0,)


@dataclass(frozen=True)
class FlatSystem:
    """The flattened model: equations over dotted names, with variables, parameters and inputs.

    Made by `flatten`, rewritten by `eliminate_aliases`; read by `build_incidence`, `reduce_system`,
    inspection.
    """

    name: str
    equations: tuple
    variables: dict              # name -> VarInfo (unknowns, not including derivatives)
    derivatives: dict            # variable name -> name of its derivative symbol
    parameters: dict             # name -> ParamInfo
    inputs: dict                 # name -> InputInfo (known functions of time)
    discrete: dict = field(default_factory=dict)   # name -> DiscreteInfo
    free_ends: tuple = ()
    connection_sets: tuple = ()
    observed: tuple = ()         # (name, expression) eliminated by alias elimination
    time_events: tuple = ()
    hybrid: tuple = ()           # per-component hybrid specs (modes, transitions), see events.py
    components: dict = field(default_factory=dict)   # path -> class name
    # False only if no expression can hold a relation or floor(): none in the component equations, the
    # parameter expressions and the input bindings, no modes and no time events (see `flatten`). Alias
    # elimination, differentiation and solving make none, so the later passes skip their searches.
    conditions: bool = True

    @property
    def unknowns(self) -> list:
        return list(self.variables) + [self.derivatives[v] for v in self.variables if v in self.derivatives]

    def __str__(self):
        return (f"FlatSystem '{self.name}': {len(self.equations)} equations, {len(self.variables)} variables "
                f"({len(self.derivatives)} differentiated), {len(self.parameters)} parameters, "
                f"{len(self.inputs)} inputs, {len(self.observed)} observed, {len(self.free_ends)} free ends")

    def __reduce__(self):
        return _reduce(self, {"equations": FlatEquation}, {"variables": VarInfo, "parameters": ParamInfo})

    def report(self) -> str:
        lines = [str(self)]
        if self.free_ends:
            lines.append("Free ends (through-variables set to 0): " + ", ".join(self.free_ends))
        ext = [k for k, v in self.inputs.items() if v.external]
        if ext:
            lines.append("External inputs: " + ", ".join(ext))
        return "\n".join(lines)



# -- templates -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Template:
    """A component class turned into equations with local names.

    Made by `templates.template_of`; read by `flatten` (renamed per instance) and the cache signature.
    """

    cls_name: str
    equations: tuple             # symengine residuals over local names
    variables: dict              # local name -> (kind, unit, doc, start, prefer_state, nominal, role)
    derivatives: frozenset       # local names that appear differentiated
    parameters: tuple            # local parameter names
    discrete: tuple              # local discrete names
    signature: str               # text of the equations, for hashing
    conditions: bool = True      # whether an equation holds a relation or floor() (symbolic.holds_conditions)



# -- hybrid spec (flatten) ------------------------------------------------------------------------
@dataclass
class HybridSpec:
    """The flattened hybrid part of one component instance.

    Made by `build_spec` (during `flatten`), substituted by `eliminate_aliases`; read by `reduce_system`,
    `generate` (guards) and, at run time, `acausal.simulate.modes` (mode decisions).
    """

    component: str
    instance: object                   # the Component (its decide() is called at events)
    labels: tuple
    start: str | None
    mode_var: str                      # full dotted name of the discrete mode variable
    transitions: tuple                 # (from index, to index, guard index, reinit {full name: expr}, name)
    guards: tuple                      # symengine expressions (full names)
    probes: tuple                      # (local name, symengine expression) values passed to decide()
    discrete: dict = field(default_factory=dict)

    def guard_expressions(self):
        return list(self.guards) + [e for _, e in self.probes]

    def needed_symbols(self) -> set:
        out = set()
        for e in self.guard_expressions():
            out |= {s.name for s in e.free_symbols}
        for tr in self.transitions:
            for e in tr[3].values():
                out |= {s.name for s in e.free_symbols}
        return out

    def substitute(self, subst: dict) -> "HybridSpec":
        def sub(e):
            m = {s: subst[s] for s in e.free_symbols if s in subst}
            return e.xreplace(m) if m else e
        trs = tuple((a, b, g, {k: sub(v) for k, v in r.items()}, n) for a, b, g, r, n in self.transitions)
        return HybridSpec(self.component, self.instance, self.labels, self.start, self.mode_var, trs,
                          tuple(sub(g) for g in self.guards), tuple((k, sub(e)) for k, e in self.probes),
                          self.discrete)


# -- incidence -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Incidence:
    """Integer view of a FlatSystem.

    Made by `build_incidence`; read by `analyze_structure` and `pantelides`/`dummy_derivatives`.

    var_names[i] is the name of unknown i; der_of[i] the index of its derivative (or -1); eqs[k] maps unknown
    index -> coefficient unknowns (a frozenset of indices) if equation k is linear in it, or None if not.
    """

    var_names: tuple
    der_of: tuple
    eqs: tuple
    eq_origins: tuple
    prefer_state: tuple
    generic: tuple = ()      # eq -> {unknown: d residual / d unknown at a generic point (float)}; may be empty


# -- structure ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PantelidesResult:
    """The equations and variables after Pantelides' differentiations.

    Made by `index_reduction.pantelides`; read by `dummy_derivatives` and `analyze_structure`."""

    var_names: list
    der_of: list          # var -> derivative var or -1
    base_of: list         # var -> (base var, order)
    eq_rows: list         # eq -> {var: coefficient set or None}
    equations: list       # eq -> (original eq, differentiation count)
    eq_der: list          # eq -> differentiated eq or -1
    eq_pred: list         # eq -> the equation it is the derivative of, or -1


@dataclass(frozen=True)
class Block:
    """A strongly connected block of the BLT: `eqs[i]` determines `vars[i]` (after tearing).

    Made by `structure.analyze_structure`; read by `reduce_system`.

    For a block of one equation, `tear_vars` is empty and `solvable` says whether the equation is linear
    in its unknown (explicit assignment) or must be solved numerically. For a larger block, `inner` is the
    ordered list of (equation, variable) solved explicitly once the tear variables are known, and
    `residual_eqs` are the equations left to determine the tear variables.
    """

    eqs: tuple
    vars: tuple
    tear_vars: tuple = ()
    residual_eqs: tuple = ()
    inner: tuple = ()
    solvable: bool = True


@dataclass(frozen=True)
class StructuralAnalysis:
    """Result of the structural passes (integers and names only).

    Made by `structure.analyze_structure`; read by `reduce_system`, inspection and `linearize`.
    """

    var_names: tuple             # all variables, including derivatives created by index reduction
    der_of: tuple                # var -> its derivative var, or -1
    equations: tuple             # (original equation index, number of differentiations)
    eq_der: tuple                # eq -> its differentiated eq, or -1
    states: tuple                # indices of state variables
    dummies: tuple               # derivative variables turned algebraic (dummy derivatives)
    matching: dict               # eq -> var
    blocks: tuple                # Blocks in solving order
    n_differentiated: int
    origins: tuple = ()

    @property
    def state_names(self) -> list:
        return [self.var_names[i] for i in self.states]

    def __reduce__(self):
        return _reduce(self, {"blocks": Block}, {})

    @property
    def index(self) -> int:
        """Differentiation index bound: 1 + the most times an equation was differentiated (1 for an ODE)."""
        return 1 + max((d for _, d in self.equations), default=0)

    def __str__(self):
        big = sum(1 for b in self.blocks if len(b.eqs) > 1)
        return (f"StructuralAnalysis: {len(self.equations)} equations ({self.n_differentiated} from index "
                f"reduction), {len(self.states)} states, {len(self.dummies)} dummy derivatives, "
                f"{len(self.blocks)} blocks ({big} algebraic loops)")

    def report(self) -> str:
        lines = [str(self), "States: " + ", ".join(self.state_names)]
        if self.dummies:
            lines.append("Dummy derivatives: " + ", ".join(self.var_names[i] for i in self.dummies))
        for b in self.blocks:
            if len(b.eqs) > 1:
                lines.append(f"Algebraic loop of {len(b.eqs)} equations, tear variables: "
                             + ", ".join(self.var_names[v] for v in b.tear_vars))
        return "\n".join(lines)


# -- reduce ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Assign:
    """`var := expr` (expr over knowns and earlier assignments).

    Made by `reduce_system`; read by `generate`, `linearize` and inspection.
    """

    var: str
    expr: se.Basic
    origin: str


@dataclass(frozen=True)
class NumericBlock:
    """Unknowns `vars` solved at run time from `residuals` = 0 (Newton); `inner` assignments follow.

    Made by `reduce_system`; read by `generate` (a Newton stage), `linearize` and inspection.
    """

    vars: tuple
    residuals: tuple
    inner: tuple                  # Assign items in terms of vars
    origins: tuple


@dataclass(frozen=True)
class LinearBlock:
    """Unknowns `vars` from the linear system A x = b solved numerically at run time (entries are

    Made by `reduce_system`; read by `generate` (a linear stage), `linearize` and inspection.
    expressions; a torn loop whose coefficients depend on discrete modes); `inner` assignments follow."""

    vars: tuple
    A: tuple                      # row-major k*k expressions
    b: tuple
    inner: tuple
    origins: tuple

    @property
    def residuals(self):
        k = len(self.vars)
        xs = [se.Symbol(v) for v in self.vars]
        return tuple(se.Add(*[self.A[i * k + j] * xs[j] for j in range(k)]) - self.b[i] for i in range(k))


@dataclass(frozen=True)
class ReducedSystem:
    """The explicit ODE and everything needed to evaluate any variable.

    Made by `reduce_system`; read by `generate`, `linearize`, inspection and (without its equation lists,
    as `CompiledModel.runtime`) the simulator.
    """

    name: str
    states: tuple                 # state names
    state_derivatives: tuple      # names of their derivatives (assigned in `rhs_items`)
    rhs_items: tuple              # Assign / NumericBlock needed for the derivatives, in order
    observed_items: tuple         # the other assignments (algebraic variables not needed by the rhs)
    aliases: tuple                # (name, expr) from alias elimination
    parameters: tuple             # parameter names in vector order
    parameter_values: tuple       # default values (float) or expressions of other parameters
    dependent_parameters: dict    # name -> expression over free parameters
    inputs: tuple                 # input names (bound or external)
    input_bindings: dict          # input name -> expression of t and parameters (bound inputs)
    discrete: tuple               # discrete variable names
    discrete_start: tuple
    state_start: tuple            # default initial values of the states
    state_nominal: tuple
    equations: tuple              # (text origin, residual) of the index-reduced system, for inspection
    hybrid: tuple = ()
    time_events: tuple = ()
    variables: dict = field(default_factory=dict)   # name -> VarInfo of every original variable
    conditions: bool = True       # FlatSystem.conditions of the system it was reduced from

    def __str__(self):
        nb = sum(1 for i in self.rhs_items if isinstance(i, NumericBlock))
        return (f"ReducedSystem '{self.name}': {len(self.states)} states, {len(self.rhs_items)} rhs assignments"
                f" ({nb} numeric blocks), {len(self.observed_items)} observed, {len(self.aliases)} aliases, "
                f"{len(self.parameters)} parameters, {len(self.inputs)} inputs")

    def report(self) -> str:
        return str(self) + "\nStates: " + ", ".join(self.states)

    def __reduce__(self):
        return _reduce(self, {"rhs_items": Assign, "observed_items": Assign}, {"variables": VarInfo})


# -- codegen -----------------------------------------------------------------------------------------
@dataclass
class NumericModel:
    """Compiled functions of a ReducedSystem.

    Made by `codegen.generate`; read by the simulator (`acausal.simulate`) and `linearize`.

    Work vector layout W = [t, t_mid | x | u_external | p | d | z | h], z being the unknowns of numeric blocks,
    h the parameter-only terms (`acausal.compiler.hoist`): after setting p, call `prepare(W)` to fill them.
    `rhs(W)` returns [x' | guards]. The generated docstring lists the state order.
    """

    name: str
    state_names: tuple
    input_names: tuple            # external (run-time supplied) inputs
    param_names: tuple
    discrete_names: tuple
    z_names: tuple
    n_guards: int
    stages: list
    final: object                 # Lambdify: W -> [dx..., guards...]
    jac_rows: np.ndarray | None
    jac_cols: np.ndarray | None
    jac_fun: object | None
    obs_source: str
    obs_names: tuple
    aliases: tuple
    backend: str
    doc: str = ""
    time_events: tuple = ()       # (start, period or None) expressions found in conditions on time
    relation_names: tuple = ()    # discrete slots holding relations on continuous variables (0/1)
    relation_strict: tuple = ()   # True for lhs < rhs, False for lhs <= rhs (guard = lhs - rhs)
    relation_texts: tuple = ()    # the relations, for messages
    hoisted_names: tuple = ()     # slots of parameter-only terms, after z (acausal.compiler.hoist)
    pre: object = None            # Lambdify: W -> their values; `prepare` writes them into W

    @property
    def n_relations(self):
        return len(self.relation_names)
    _obs_fun: object = field(default=None, repr=False)

    @property
    def n_states(self):
        return len(self.state_names)

    @property
    def n_slots(self):
        return 2 + len(self.state_names) + len(self.input_names) + len(self.param_names) + \
            len(self.discrete_names) + len(self.z_names) + len(self.hoisted_names)

    def slices(self):
        n, nu, npar, nd = len(self.state_names), len(self.input_names), len(self.param_names), len(self.discrete_names)
        xs = slice(2, 2 + n)
        us = slice(xs.stop, xs.stop + nu)
        ps = slice(us.stop, us.stop + npar)
        ds = slice(ps.stop, ps.stop + nd)
        zs = slice(ds.stop, ds.stop + len(self.z_names))
        return xs, us, ps, ds, zs

    def prepare(self, W):
        """Write the parameter-only terms into W (its parameter slots set); once per parameter set. The terms
        depend on the parameters alone (`compiler.hoist`), so the values of the last few parameter vectors
        are kept (a run with the parameters of an earlier one reads them back, the same numbers)."""
        if self.pre is not None:
            k = len(self.hoisted_names)
            _, _, ps, _, _ = self.slices()
            key = W[ps].tobytes()
            memo = self.__dict__.setdefault("_prepared", {})
            vals = memo.get(key)
            if vals is None:
                vals = np.asarray(self.pre(W), dtype=float).ravel().copy()
                if len(memo) >= 8:
                    memo.clear()
                memo[key] = vals
            W[self.n_slots - k:] = vals
        return W

    def evaluate(self, W) -> np.ndarray:
        """Run the stages on the work vector W (in place for z) and return [x' | guards]."""
        for s in self.stages:
            s.run(W)
        return np.asarray(self.final(W), dtype=float).ravel()

    def jacobian(self, W):
        """Sparse (CSC) or dense d x'/d x at W (its stages already run), or None when not available."""
        if self.jac_fun is None:
            return None
        vals = np.asarray(self.jac_fun(W), dtype=float).ravel()
        n = self.n_states
        if n <= 60:
            J = np.zeros((n, n))
            np.add.at(J, (self.jac_rows, self.jac_cols), vals)
            return J
        return sparse.csc_matrix((vals, (self.jac_rows, self.jac_cols)), shape=(n, n))

    def observed_function(self):
        if self._obs_fun is None:
            ns = {"np": np}
            exec(compile(self.obs_source, f"<acausal observed {self.name}>", "exec"), ns)
            self._obs_fun = ns["observed"]
        return self._obs_fun

    def __getstate__(self):
        d = dict(self.__dict__)
        d["_obs_fun"] = None
        d.pop("_prepared", None)                # (values of this process's runs)
        return d

