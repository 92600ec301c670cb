"""The public entry points, and the only place where the compiler passes are chained.

    Model --flatten--> FlatSystem --eliminate_aliases--> FlatSystem --build_incidence/analyze_structure-->
    StructuralAnalysis --reduce_system--> ReducedSystem --generate--> NumericModel --simulate--> SimulationResult
"""

from __future__ import annotations

import contextlib
import gc
import time as _time

from .compiler import cache as _cache
from .compiler.backends import LazyFunction
from .compiler.aliases import eliminate_aliases
from .compiler.codegen import generate
from .compiler.compiled import CompiledModel, runtime_of
from .compiler.flatten import flatten, parameter_values, template_signature
from .compiler.incidence import build_incidence
from .compiler.ir import ReducedSystem
from .compiler.reduce import reduce_system
from .compiler.structure import analyze_structure
from .errors import ModelError, ParameterError
from .lang.components import Model
from .simulate.simulation import simulate as _simulate


def _parameter_defaults(model: Model, reduced: ReducedSystem):
    values = parameter_values(model)
    defaults, decls = [], {}
    for n in reduced.parameters:
        v, decl = values[n]
        defaults.append(float(v))
        decls[n] = decl
    return tuple(defaults), decls


@contextlib.contextmanager
def _collector_paused():
    """The cyclic garbage collector off for the duration (back on afterwards if it was on).

    The compiler passes allocate millions of small objects (symbolic expressions, graph nodes) that live
    until compilation ends; each full collection walks all of them, so with the collector on the cold
    compile grows faster than the model (chain N = 400 -> 1600: safe_diff, matching and sorting took 10-24x
    the time for 4x the calls; with the collector paused, 4x). Nothing the passes make needs the collector: their reference cycles are
    reclaimed by the first collection after compilation."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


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
    with _collector_paused():
        return _compile(model, inputs, cache, cache_dir)


def _compile(model, inputs, cache, cache_dir) -> CompiledModel:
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
                _restore_when_compiled(key, hit, cache_dir)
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
        main = {"runtime": runtime_of(red), "numeric": num}
        _cache.store(key, main, cache_dir,
                     stages={"flat": flat, "flat_aliased": flat_a, "structure": sa, "reduced": red})
        _restore_when_compiled(key, main, cache_dir)
        timings["cache_store"] = _time.perf_counter() - s
    return CompiledModel(model.name, flat, flat_a, sa, red, num, defaults, decls, timings, False)


def _restore_when_compiled(key, main, cache_dir):
    """A Jacobian compiled on its first use (`compiler.backends.LazyFunction`) writes the cache entry's main
    part again once it is compiled, so the next process loads it compiled."""
    jf = main["numeric"].jac_fun
    if isinstance(jf, LazyFunction) and not jf.is_compiled:
        jf.on_compile = lambda: _cache.store(key, main, cache_dir)


def _check_params(name, decls, defaults, names):
    problems = []
    for n, v in zip(names, defaults):
        d = decls.get(n)
        why = d.violation(v) if d is not None else None
        if why:
            problems.append(f"{n} {why}")
    if problems:
        raise ParameterError(f"Model '{name}': {len(problems)} parameter value(s) out of bounds", problems=problems)


def simulate(compiled: CompiledModel, t_end: float, *, t_start: float = 0.0, x0: dict | None = None,
             params: dict | None = None, inputs: dict | None = None, method="RK45", rtol: float = 1e-6,
             atol=None, max_step: float = float("inf"), t_eval=None, n_points: int | None = None,
             max_events: int = 10000, chatter_window: float = 1e-9, chatter_count: int = 50,
             progress: bool = False):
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
        "RK45" (the default) runs the event loop (`acausal.simulate.events`): between events each segment
        is integrated by `acausal.simulate.segment.solve_segment`, the arithmetic of scipy's RK45
        (Dormand-Prince 5(4), its step control, dense output and event location: the same steps and
        results) on the compiled LLVM right-hand side and guards, without `solve_ivp`'s per-step overhead.
        Pass the class `scipy.integrate.RK45` to run `solve_ivp` itself. Any other `solve_ivp` method name
        runs the event loop with `solve_ivp`; implicit ones get the analytic Jacobian. "BDF" is acausal's
        own `acausal.simulate.bdf.BDF` (the same NDF formulas and step control as scipy's, with band or
        sparse LU of the Newton matrix); `scipy.integrate.BDF` (the class) selects scipy's.

        For "RK45" and "BDF" each segment runs in one call of a compiled kernel (`acausal.simulate.jit`:
        the same formulas, step control, guards and root finding in numba machine code calling the model's
        LLVM functions, the run-time loops included: linear ones solved, nonlinear ones iterated by Newton's
        method) where it applies: LLVM backend, no external inputs, numba installed, no progress bar,
        `ACAUSAL_JIT` not "0". Otherwise the Python segments above run;
        `res.stats` has `segments_compiled` or `jit_fallback` (the reason).

        "CVODES" and "compiled" run SUNDIALS CVODES through CasADi (`acausal.simulate.compiled`): the
        reduced system as one CasADi expression graph with the parameters symbolic (a parameter change
        never rebuilds it), Newton iterations on the sparse AD Jacobian, every step in compiled code; time
        events are integration boundaries; the output is `t_eval` (or `n_points`, default 501 evenly spaced
        points) plus each segment's end (a time event's instant twice, before and after), not every step.
        It applies to models without modes, relations on continuous variables, run-time Newton blocks or
        external inputs. "CVODES" uses BDF formulas (stiff models) and raises `ModelError` naming the reason
        where it does not apply. "compiled" uses Adams-Moulton formulas (non-stiff models: more accurate
        than BDF at the same tolerances on the bundled MSL models, and the one of the two that meets the
        ElasticBearing reference) and, where CVODES does not apply (or with `progress=True`), runs the
        default "RK45" event loop; `res.stats["compiled_fallback"]` says why (also logged at DEBUG level on
        the "acausal.simulate" logger). Neither is the default: at the same rtol/atol a multistep method's
        global error on lightly damped oscillators is larger than RK45's (ElasticBearing, closed-form
        oscillator tests at rtol 1e-10), see docs/solvers.md.
    rtol, atol, max_step, t_eval, n_points
        Passed to the solver (`n_points` makes an evenly spaced `t_eval`); `atol` defaults to `rtol` times each
        state's nominal value.
    max_events : int
        Stop with an error after this many events.
    chatter_window, chatter_count : float, int
        `chatter_count` events within `chatter_window` seconds raise `ChatteringError`.
    progress : bool
        Draw a progress bar on stderr.

    Returns
    -------
    SimulationResult
        `res["name"]` for any variable, `.t`, `.states`, `.events`, `.modes`, `.stats`, `.at(t)`.
    """
    if isinstance(compiled, Model):
        raise TypeError("simulate() expects a CompiledModel: call acausal.compile_model(model) first")
    return _simulate(compiled, t_end, t_start=t_start, x0=x0, params=params, inputs=inputs, method=method,
                     rtol=rtol, atol=atol, max_step=max_step, t_eval=t_eval, n_points=n_points,
                     max_events=max_events, chatter_window=chatter_window, chatter_count=chatter_count,
                     progress=progress)
