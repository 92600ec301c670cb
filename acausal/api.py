"""The public entry points, and the only place where the compiler passes are chained.

    Model --flatten--> FlatSystem --eliminate_aliases--> FlatSystem --build_incidence/analyze_structure-->
    StructuralAnalysis --reduce_system--> ReducedSystem --generate--> NumericModel --simulate--> SimulationResult
"""

from __future__ import annotations

import time as _time
from dataclasses import replace


from . import cache as _cache
from .aliases import eliminate_aliases
from .codegen import generate
from .components import Model
from .errors import ModelError
from .flatten import flatten, parameter_values, template_signature
from .incidence import build_incidence
from .reduce import ReducedSystem, reduce_system
from .structure import analyze_structure


class CompiledModel:
    """A model compiled to an ODE: holds every stage, for simulation and inspection.

    Attributes
    ----------
    flat : FlatSystem
        The flattened equations (before alias elimination).
    flat_aliased : FlatSystem
        After alias elimination.
    structure : StructuralAnalysis
    reduced : ReducedSystem
    numeric : NumericModel
    runtime : ReducedSystem
        The parts of `reduced` that simulation needs (without the equation lists).
    timings : dict
        Seconds spent in each pass (or in loading from the cache).
    from_cache : bool

    From the cache only `numeric` and `runtime` are loaded; the other stages are read on first access.
    """

    def __init__(self, name, flat, flat_aliased, structure, reduced, numeric, parameter_defaults, parameter_decls,
                 timings=None, from_cache=False, runtime=None, loader=None):
        self.name = name
        self._stages = {"flat": flat, "flat_aliased": flat_aliased, "structure": structure, "reduced": reduced}
        self._loader = loader
        self.numeric = numeric
        self.runtime = runtime if runtime is not None else _runtime_of(reduced)
        self.parameter_defaults = parameter_defaults
        self.parameter_decls = parameter_decls
        self.timings = dict(timings or {})
        self.from_cache = from_cache
        self._lin_cache = {}

    def _stage(self, key):
        if self._stages[key] is None:
            stages = self._loader() if self._loader is not None else None
            if stages is None:
                raise RuntimeError(f"the cached stages of '{self.name}' could not be read; recompile with "
                                   "compile_model(m, cache=False)")
            self._stages.update(stages)
            self._loader = None
        return self._stages[key]

    flat = property(lambda self: self._stage("flat"))
    flat_aliased = property(lambda self: self._stage("flat_aliased"))
    structure = property(lambda self: self._stage("structure"))
    reduced = property(lambda self: self._stage("reduced"))

    @property
    def state_names(self) -> list:
        return list(self.numeric.state_names)

    def __str__(self):
        return (f"CompiledModel '{self.name}': {len(self.reduced.states)} states "
                f"({', '.join(self.reduced.states[:8])}{', ...' if len(self.reduced.states) > 8 else ''}), "
                f"{len(self.flat.equations)} flat equations, backend {self.numeric.backend}"
                + (" (from cache)" if self.from_cache else ""))

    def report(self) -> str:
        return "\n".join([str(self), self.flat.report(), self.structure.report(), self.reduced.report()])

    def equations(self, stage: str = "flat"):
        """The equations of one compiler stage, each with its origin (see `acausal.inspect`)."""
        from .inspection import equations
        return equations(self, stage)

    def to_latex(self, stage: str = "reduced") -> str:
        from .inspection import equations
        return equations(self, stage).to_latex()

    def explore(self, path="model.html"):
        from .explorer import write_explorer
        return write_explorer(self, path)

    def _repr_html_(self):
        from .inspection import model_html
        return model_html(self)

    def _repr_latex_(self):
        from .inspection import model_latex
        return model_latex(self)


def _runtime_of(red: ReducedSystem) -> ReducedSystem:
    """The ReducedSystem without its equation lists (what simulation needs)."""
    return replace(red, rhs_items=(), observed_items=(), equations=(), aliases=())


def _parameter_defaults(model: Model, reduced: ReducedSystem):
    values = parameter_values(model)
    defaults, decls = [], {}
    for n in reduced.parameters:
        v, decl = values[n]
        defaults.append(float(v))
        decls[n] = decl
    return tuple(defaults), decls


def compile_model(model, *, inputs=(), cache: bool = True, cache_dir=None) -> CompiledModel:
    """Compile a Model into a CompiledModel.

    Parameters
    ----------
    model : Model
    inputs : sequence of str
        Dotted names of inputs supplied at run time (`simulate(..., inputs={name: f})`) and kept as
        inputs of `linearize`.
    cache : bool
        Use the on-disk cache (a second compile of the same model skips the symbolic work).
    cache_dir : path, optional
        Cache location (default `$ACAUSAL_CACHE_DIR` or `~/.cache/acausal`).
    """
    if isinstance(model, CompiledModel):
        raise TypeError(f"model '{model.name}' is already compiled; pass the Model, not the CompiledModel")
    if not isinstance(model, Model):
        raise TypeError(f"compile_model() expects an acausal.Model, got {type(model).__name__}")
    inputs = tuple(inputs)
    timings = {}
    t0 = _time.perf_counter()
    key = None
    if cache:
        try:
            sig = template_signature(model, inputs)
            key = _cache.key_of(sig)
        except ModelError:
            key = None
        timings["signature"] = _time.perf_counter() - t0
        if key is not None:
            t1 = _time.perf_counter()
            hit = _cache.load(key, cache_dir)
            if hit is not None:
                runtime = hit["runtime"]
                defaults, decls = _parameter_defaults(model, runtime)
                _check_params(model.name, decls, defaults, runtime.parameters)
                timings["cache_load"] = _time.perf_counter() - t1
                timings["total"] = _time.perf_counter() - t0
                return CompiledModel(model.name, None, None, None, None, hit["numeric"], defaults, decls,
                                     timings, True, runtime=runtime,
                                     loader=lambda: _cache.load(key, cache_dir, part="stages"))

    def timed(name, fn, *a, **k):
        s = _time.perf_counter()
        out = fn(*a, **k)
        timings[name] = _time.perf_counter() - s
        return out

    flat = timed("flatten", flatten, model, inputs)
    flat_a = timed("aliases", eliminate_aliases, flat)
    inc = timed("incidence", build_incidence, flat_a)
    sa = timed("structure", analyze_structure, inc, model.name, flat.free_ends)
    red = timed("reduce", reduce_system, flat_a, sa)
    num = timed("codegen", generate, red)
    defaults, decls = _parameter_defaults(model, red)
    timings["total"] = _time.perf_counter() - t0
    if cache and key is not None:
        s = _time.perf_counter()
        _cache.store(key, {"runtime": _runtime_of(red), "numeric": num}, cache_dir,
                     stages={"flat": flat, "flat_aliased": flat_a, "structure": sa, "reduced": red})
        timings["cache_store"] = _time.perf_counter() - s
    return CompiledModel(model.name, flat, flat_a, sa, red, num, defaults, decls, timings, False)


def _check_params(name, decls, defaults, names):
    from .errors import ParameterError
    problems = []
    for n, v in zip(names, defaults):
        d = decls.get(n)
        why = d.violation(v) if d is not None else None
        if why:
            problems.append(f"{n} {why}")
    if problems:
        raise ParameterError(f"Model '{name}': {len(problems)} parameter value(s) out of bounds", problems=problems)


def simulate(compiled: CompiledModel, t_end: float, **kwargs):
    """Simulate a compiled model.

    Parameters
    ----------
    compiled : CompiledModel
    t_end : float
        Stop time [s].
    t_start : float, default 0
    x0 : dict, optional
        Initial values by dotted name. A state is set directly; any other variable (for example `j1.w` when
        the state is a relative speed) fixes the states through the model's equations.
    params : dict, optional
        Parameter overrides by dotted name (no recompilation).
    inputs : dict, optional
        External inputs: name -> function of time or constant.
    method : str or OdeSolver class, default "RK45"
        Any `scipy.integrate.solve_ivp` method; implicit ones get the analytic Jacobian. "BDF" is acausal's
        own `acausal.bdf.BDF` (the same NDF formulas and step control as scipy's, with band or sparse LU of the
        Newton matrix); `scipy.integrate.BDF` (the class) selects scipy's.
    rtol, atol, max_step, t_eval, n_points
        Passed to the solver (`n_points` makes an evenly spaced `t_eval`).

    Returns
    -------
    SimulationResult
        `res["name"]` for any variable, `.t`, `.states`, `.events`, `.modes`, `.stats`, `.at(t)`.
    """
    from .simulation import simulate as _simulate
    if isinstance(compiled, Model):
        raise TypeError("simulate() expects a CompiledModel: call acausal.compile_model(model) first")
    return _simulate(compiled, t_end, **kwargs)
