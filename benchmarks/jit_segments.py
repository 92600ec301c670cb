"""The compiled segments (acausal.simulate.jit: RK45 and BDF) against the Python segments, on every bundled model
whose RUN method is RK45 (the default) or BDF, with its RUN settings.

Per model: solver steps and events on both paths, the largest difference of the final states (relative to
the larger of the state's nominal value and its magnitude), the largest difference of the event instants,
the warm wall time of each path (second run in the process, best of --repeat), their ratio and the real-time
factor on the compiled path. Then, per model, the cost of one evaluation of [x' | guards | relations]
(with the torn linear loops) called from the kernel, with and without the parameter-only terms hoisted
(acausal.compiler.hoist), when --eval is given.

    python benchmarks/jit_segments.py [--repeat 2] [--eval] [--only dct_shift msl.coupled_clutches]
    python benchmarks/jit_segments.py --first-call      # the kernels' one-time compile, and loading them
    python benchmarks/jit_segments.py --bdf-size        # BDF on the B1 chain: Python vs kernel by size
    python benchmarks/jit_segments.py --opt-levels [--only ...]   # LLVM level 0 vs the default policy
    python benchmarks/jit_segments.py --versus Radau --only clutch_hydraulics   # RUN method vs another
    python benchmarks/jit_segments.py --per-step --only dct_shift dct_driveline    # a kernel step's cost
    python benchmarks/jit_segments.py --eval-parts --only dct_shift    # one evaluation: stages, final function

``--per-step``: the kernel call of the model's longest segment (its RUN settings; RK45 or BDF kernel),
repeated alone on copies of its inputs: the least CPU time per accepted step and per evaluation, with the
segment's guards and with none (the guard arrays emptied, so the kernel integrates on without looking for
crossings), and the cost of one evaluation of [x' | guards | relations] in a loop of the kernel's own
`evaluate` at the segment's start.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def bundled():
    import acausal.models as models
    for info in pkgutil.walk_packages(models.__path__, "acausal.models."):
        if info.ispkg or ".params" in info.name:
            continue
        mod = importlib.import_module(info.name)
        if hasattr(mod, "model") and hasattr(mod, "RUN"):
            yield info.name.split(".", 2)[-1], mod


def compare(name, mod, repeat):
    import acausal as ac
    from acausal.cli import simulate_kwargs
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    method = opts.get("method", "RK45")
    if method not in ("RK45", "BDF"):
        print(f"{name:30s} RUN method {method}: the compiled segments are RK45 and BDF only", flush=True)
        return
    cm = ac.compile_model(mod.model())
    out = {}
    for jit in ("0", "1"):
        os.environ["ACAUSAL_JIT"] = jit
        ac.simulate(cm, t_end, **opts)
        best, res = np.inf, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = ac.simulate(cm, t_end, **opts)
            best = min(best, time.perf_counter() - t0)
        out[jit] = (res, best)
    os.environ.pop("ACAUSAL_JIT", None)
    (a, wa), (b, wb) = out["0"], out["1"]
    names = cm.numeric.state_names
    fa = np.array([a[n][-1] for n in names])
    fb = np.array([b[n][-1] for n in names])
    scale = np.maximum(np.abs(fa), np.asarray(cm.runtime.state_nominal, dtype=float))
    ea, eb = [e.t for e in a.events], [e.t for e in b.events]
    dt = max([abs(x - y) for x, y in zip(ea, eb)], default=0.0)
    span = t_end - opts.get("t_start", 0.0)
    print(f"{name:24s} {method:5s} steps {a.stats['nsteps']:7d} / {b.stats['nsteps']:7d}  events {len(ea):4d} / {len(eb):4d}"
          f"  d(event t) {dt:8.1e}  d(x end) {np.max(np.abs(fa - fb) / scale):8.1e}"
          f"  wall {wa:7.3f} / {wb:7.3f} s  {wa / wb:5.1f}x  rtf {span / wb:8.1f}x"
          f"  segments compiled {b.stats.get('segments_compiled')}, Python {b.stats.get('segments_python')}",
          flush=True)


def _evaluation_us(cm, n=20000):
    """Microseconds per kernel evaluation of [x' | guards | relations] (torn loops included) at the nominal
    state, or None where the kernels do not apply."""
    from numba import njit
    from acausal.simulate import _jit_kernels as K
    from acausal.simulate.evaluator import RhsEvaluator, parameter_vector
    from acausal.simulate.jit import JitSegments, applicability
    if applicability(cm) is not None:
        return None

    @njit
    def loop(n, W, fin, st, st_k, st_off, st_slots, buf, out, y):
        for _ in range(n):
            K.evaluate(0.1, y, W, fin, st, st_k, st_off, st_slots, buf, out)

    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, parameter_vector(cm, None), {}, d0)
    j = JitSegments(cm, ev)
    y = np.asarray(cm.runtime.state_nominal, dtype=float).copy()
    args = (ev.W, j.fin, j.st, j.st_k, j.st_off, j.st_slots, np.zeros(j.fin[3]), np.zeros(j.fin[2]), y)
    loop(10, *args)
    t0 = time.perf_counter()
    loop(n, *args)
    return (time.perf_counter() - t0) / n * 1e6


def evaluation_cost(name, mod):
    """Microseconds per evaluation of [x' | guards] from the kernel, with and without hoisting."""
    import acausal as ac
    from acausal.compiler import codegen

    real = codegen.hoist
    figs = []
    for label, fn in (("hoisted", real), ("not hoisted", lambda lists, params: (lists, []))):
        codegen.hoist = fn
        try:
            cm = ac.compile_model(mod.model(), cache=False)
        finally:
            codegen.hoist = real
        us = _evaluation_us(cm)
        if us is None:
            return
        figs.append(f"{label} {us:6.2f} us ({len(cm.numeric.hoisted_names)} terms)")
    print(f"  {name:28s} one evaluation: " + ", ".join(figs), flush=True)


def versus(name, mod, other, repeat):
    """The model's RUN settings on its RUN method and on `other`: warm wall time, steps, events and the largest
    difference of the final states (relative to the larger of nominal value and magnitude)."""
    import acausal as ac
    from acausal.cli import simulate_kwargs
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    cm = ac.compile_model(mod.model())
    out = []
    for method in (opts.get("method", "RK45"), other):
        kw = dict(opts, method=method)
        ac.simulate(cm, t_end, **kw)
        best, res = np.inf, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = ac.simulate(cm, t_end, **kw)
            best = min(best, time.perf_counter() - t0)
        out.append((method, res, best))
    (ma, a, wa), (mb, b, wb) = out
    names = cm.numeric.state_names
    fa = np.array([a[n][-1] for n in names])
    fb = np.array([b[n][-1] for n in names])
    scale = np.maximum(np.abs(fa), np.asarray(cm.runtime.state_nominal, dtype=float))
    span = t_end - opts.get("t_start", 0.0)
    print(f"{name:24s} {ma} {wa:.4f} s (rtf {span / wa:.3g}x, {a.stats['nsteps']} steps, {len(a.events)} events) vs "
          f"{mb} {wb:.4f} s (rtf {span / wb:.3g}x, {b.stats['nsteps']} steps, {len(b.events)} events): "
          f"d(x end) {np.max(np.abs(fa - fb) / scale):.1e}", flush=True)


def opt_levels(name, mod):
    """Compile CPU time and one kernel evaluation of [x' | guards | relations] with every function at LLVM
    level 0 (ACAUSAL_LLVM_OPT=0) and with the default policy (acausal.compiler.backends.llvm_opt_level)."""
    import acausal as ac

    figs = []
    for label, level in (("level 0", "0"), ("default", None)):
        if level is None:
            os.environ.pop("ACAUSAL_LLVM_OPT", None)
        else:
            os.environ["ACAUSAL_LLVM_OPT"] = level
        try:
            c0 = time.process_time()
            cm = ac.compile_model(mod.model(), cache=False)
            compile_cpu = time.process_time() - c0
        finally:
            os.environ.pop("ACAUSAL_LLVM_OPT", None)
        us = _evaluation_us(cm)
        if us is None:
            return
        figs.append(f"{label}: compile {compile_cpu:6.2f} s CPU, evaluation {us:6.2f} us")
    print(f"  {name:28s} " + "; ".join(figs), flush=True)


FIRST = """
import time
t0 = time.perf_counter()
import acausal as ac
from acausal.library.rotational import Damper, Fixed, Inertia, Torque
m = ac.Model("first_call")
src, j1 = m.add(Torque("src", tau=1.0)), m.add(Inertia("j1", J=0.01))
d, g = m.add(Damper("d", d=0.05)), m.add(Fixed("g"))
m.connect(src.flange, j1.flange_a); m.connect(j1.flange_b, d.flange_a); m.connect(d.flange_b, g.flange)
cm = ac.compile_model(m)
t1 = time.perf_counter()
res = ac.simulate(cm, 1.0, x0={"j1.w": 0.0})
t2 = time.perf_counter()
assert res.stats["segments_compiled"] > 0
res = ac.simulate(cm, 1.0, x0={"j1.w": 0.0}, method="BDF")
t3 = time.perf_counter()
assert res.stats["segments_compiled"] > 0
print(f"{t1 - t0:.2f} {t2 - t1:.2f} {t3 - t2:.2f}")
"""


def first_call():
    """Wall time of the first simulation in a fresh process with an empty numba cache (the kernels are
    compiled), then in a second fresh process with that cache (they are loaded)."""
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp, ACAUSAL_CACHE_DIR=tmp)
        for label in ("empty numba cache", "numba cache from the run before"):
            out = subprocess.run([sys.executable, "-c", FIRST], env=env, capture_output=True, text=True,
                                 check=True).stdout.split()
            print(f"first simulation of a process, {label}: RK45 {float(out[1]):.2f} s, then BDF "
                  f"{float(out[2]):.2f} s (import and compile of a 2-state model before them: {float(out[0]):.2f} s)",
                  flush=True)


def bdf_size(sizes=(10, 50, 100, 200)):
    """Warm wall time of method="BDF" on the B1 chain (rtol 1e-6, atol 1e-8, 1 s) on the Python BDF (band LU)
    and on the compiled segments (dense Newton matrix), lifting the kernel's size limit for the comparison."""
    import acausal as ac
    from acausal.simulate import jit, simulation
    from benchmarks.chain import build_chain
    limit = simulation.BDF_MAX_STATES
    simulation.BDF_MAX_STATES = 10 ** 9
    try:
        for n in sizes:
            cm = ac.compile_model(build_chain(n))
            row = []
            for flag in ("0", "1"):
                os.environ["ACAUSAL_JIT"] = flag
                ac.simulate(cm, 1.0, method="BDF", rtol=1e-6, atol=1e-8)
                t0 = time.perf_counter()
                res = ac.simulate(cm, 1.0, method="BDF", rtol=1e-6, atol=1e-8)
                row.append((time.perf_counter() - t0, res.stats["nsteps"]))
            os.environ.pop("ACAUSAL_JIT", None)
            (wa, sa), (wb, sb) = row
            print(f"chain N = {n:4d} ({2 * n:4d} states): Python BDF {wa:.4f} s ({sa} steps), compiled {wb:.4f} s "
                  f"({sb} steps), {wa / wb:.1f}x", flush=True)
    finally:
        simulation.BDF_MAX_STATES = limit
    print(f"(the compiled BDF runs up to {jit.BDF_MAX_STATES} states)")


def per_step(name, mod, repeat=20):
    """CPU time per step of the kernel on the model's longest segment, with its guards and without."""
    import acausal as ac
    from numba import njit
    from acausal.cli import simulate_kwargs
    from acausal.simulate import _jit_bdf, _jit_kernels
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    bdf = run.get("method", "RK45") == "BDF"
    kmod, kname = (_jit_bdf, "bdf_segment") if bdf else (_jit_kernels, "segment")
    names = list(__import__("inspect").signature(getattr(kmod, kname).py_func).parameters)
    ix = {n: i for i, n in enumerate(names)}
    cm = ac.compile_model(mod.model())
    calls, kernel = [], getattr(kmod, kname)

    def spy(*a):
        calls.append([x.copy() if isinstance(x, np.ndarray) else x for x in a])
        return kernel(*a)
    setattr(kmod, kname, spy)
    try:
        ac.simulate(cm, t_end, **run)
    finally:
        setattr(kmod, kname, kernel)
    if not calls:
        print(f"{name:24s} no kernel segment ran")
        return None
    a = max(calls, key=lambda c: c[ix["t_bound"]] - c[ix["t0"]])

    def timed(args):
        best, steps, fev = float("inf"), 0, 0
        for _ in range(repeat):
            b = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
            c0 = time.process_time()
            r = kernel(*b)
            best = min(best, time.process_time() - c0)
        if bdf:
            steps, fev = int(b[ix["C"]][3]), int(b[ix["C"]][0])
        else:
            steps, fev = int(r[5]), int(r[4])
        return best, steps, fev, int(b[ix["t_hit"]][1])

    bare = list(a)
    for k in ("gk", "gv0", "gz", "gdir") + (("g_old",) if bdf else ()):
        bare[ix[k]] = bare[ix[k]][:0]
    rows = {}
    for label, args in (("guards", a), ("no guards", bare)):
        rows[label] = timed(args)

    @njit
    def loop(count, t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
        for _ in range(count):
            _jit_kernels.evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out)
    fin = a[ix["fin"]]
    buf, out = np.zeros(int(max(fin[3], 1))), np.zeros(int(fin[2]))
    ev_args = (a[ix["t0"]], a[ix["y0"]].copy(), a[ix["W"]].copy(), fin, a[ix["st"]], a[ix["st_k"]],
               a[ix["st_off"]], a[ix["st_slots"]], buf, out)
    loop(10, *ev_args)
    c0 = time.process_time()
    loop(20000, *ev_args)
    one = (time.process_time() - c0) / 20000
    n_guards = len(a[ix["gk"]])
    print(f"{name:24s} {'BDF' if bdf else 'RK45':4s} {len(cm.state_names):3d} states {n_guards:3d} guards; "
          f"segment {a[ix['t0']]:.4f}..{a[ix['t_bound']]:.4f} s; one evaluation {one * 1e6:.3f} us")
    for label, (best, steps, fev, samples) in rows.items():
        print(f"    {label:10s} {best * 1e6:9.1f} us  {steps:5d} steps  {fev:6d} evaluations  {samples:5d} samples"
              f"  {best / max(steps, 1) * 1e6:7.2f} us/step  {best / max(fev + samples, 1) * 1e6:6.3f} us/evaluation")
    return {"evaluation": one, **rows}


def eval_parts(name, mod, count=100000):
    """One evaluation of [x' | guards | relations] split into its parts, in numba loops at the state where the
    model's longest kernel segment starts (the kernels' own work vector): each run-time stage's function
    (a linear loop's [A | b], a nonlinear loop's residual) and the final function, each called alone, and
    the kernels' whole `evaluate` (stages solved, then the final function). CPU microseconds per call."""
    import acausal as ac
    from numba import njit
    from acausal.cli import simulate_kwargs
    from acausal.simulate import _jit_bdf, _jit_kernels as K
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    bdf = run.get("method", "RK45") == "BDF"
    kernels = [(_jit_bdf, "bdf_segment")] if bdf else [(K, "segment"), (K, "segment_toggling")]
    cm = ac.compile_model(mod.model())
    calls = []

    def spy_of(kernel):
        names = list(__import__("inspect").signature(kernel.py_func).parameters)

        def spy(*a):
            calls.append(({n: i for i, n in enumerate(names)},
                          [x.copy() if isinstance(x, np.ndarray) else x for x in a]))
            return kernel(*a)
        return spy
    saved = [(m, k, getattr(m, k)) for m, k in kernels]
    for m, k, kernel in saved:
        setattr(m, k, spy_of(kernel))
    try:
        ac.simulate(cm, t_end, **run)
    finally:
        for m, k, kernel in saved:
            setattr(m, k, kernel)
    if not calls:
        print(f"{name:24s} no kernel segment ran")
        return None
    ix, a = max(calls, key=lambda c: c[1][c[0]["t_bound"]] - c[1][c[0]["t0"]])
    W = a[ix["W"]].copy()
    W[0] = a[ix["t0"]]
    y0 = a[ix["y0"]]
    W[2:2 + y0.size] = y0
    fin, st = a[ix["fin"]], a[ix["st"]]

    @njit
    def one(count, fp, fu, out, W):
        for _ in range(count):
            K.call_llvm(fp, out, W, fu)

    @njit
    def whole(count, t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
        for _ in range(count):
            K.evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out)

    def cpu(fn, *args):
        fn(10, *args)
        c0 = time.process_time()
        fn(count, *args)
        return (time.process_time() - c0) / count * 1e6

    parts = []
    for s_, stage in zip(st, cm.numeric.stages):
        buf = np.zeros(int(max(fin[3], 1)))
        kind = "linear [A | b]" if type(stage).__name__ == "LinearStage" else "Newton residual"
        parts.append((f"stage {', '.join(stage.names)} ({kind})", cpu(one, int(s_[0]), int(s_[1]), buf, W.copy())))
    out = np.zeros(int(fin[2]))
    parts.append((f"final function ({int(fin[2])} outputs)", cpu(one, int(fin[0]), int(fin[1]), out, W.copy())))
    total = cpu(whole, a[ix["t0"]], y0.copy(), W.copy(), fin, st, a[ix["st_k"]], a[ix["st_off"]], a[ix["st_slots"]],
                np.zeros(int(max(fin[3], 1))), out)
    powers = _powers_by_function(mod, [len(s_.slots) for s_ in cm.numeric.stages])
    print(f"{name:24s} one evaluation (kernels' evaluate) {total:.3f} us at t = {a[ix['t0']]:.4f} s")
    for (label, us), pw in zip(parts, powers):
        print(f"    {label:60s} {us:.3f} us;  distinct powers with a non-integer exponent (libm pow): "
              + (", ".join(f"{n} x ^{k}" for k, n in sorted(pw.items(), key=lambda kv: -kv[1])) if pw else "none"))
    return {"evaluate": total, "parts": parts, "powers": powers}


def _powers_by_function(mod, stage_sizes):
    """For each run-time stage of `mod`'s model (in order) and its final function: {exponent: count} of the
    distinct powers with a non-integer exponent in the expressions compiled (each a libm `pow` call per
    evaluation), from a compile without the cache that records what codegen hands to symengine's Lambdify:
    the hoisted parameter terms, then each stage's [A | b] (k*k + k outputs) or residual (k), then the final
    function, then the Jacobians."""
    import importlib
    import symengine as se
    import acausal as ac
    codegen = importlib.import_module("acausal.compiler.codegen")
    seen, original = [], codegen._lambdify

    def recording(args, exprs, **kw):
        seen.append(list(exprs))
        return original(args, exprs, **kw)
    codegen._lambdify = recording
    try:
        ac.compile_model(mod.model(), cache=False)
    finally:
        codegen._lambdify = original

    def powers(exprs):
        count, done, stack = {}, set(), list(exprs)
        while stack:
            e = stack.pop()
            if e in done:
                continue
            done.add(e)
            if isinstance(e, se.Pow) and not e.args[1].is_integer:
                k = str(e.args[1])
                count[k] = count.get(k, 0) + 1
            stack.extend(e.args)
        return count
    out, i = [], 0
    for k in stage_sizes:
        while i < len(seen) and len(seen[i]) not in (k * k + k, k):
            i += 1
        out.append(powers(seen[i]) if i < len(seen) else {})
        i += 1
    out.append(powers(seen[i]) if i < len(seen) else {})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--eval", action="store_true", help="also the cost of one evaluation, hoisted or not")
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--first-call", action="store_true",
                    help="only the first simulation of a fresh process, with an empty and a warm numba cache")
    ap.add_argument("--bdf-size", action="store_true", help="only BDF on the B1 chain by size, Python vs kernel")
    ap.add_argument("--versus", metavar="METHOD", help="only the RUN method against METHOD on the --only models")
    ap.add_argument("--per-step", action="store_true",
                    help="only a kernel step's CPU time on each model's longest segment, with and without guards")
    ap.add_argument("--eval-parts", action="store_true",
                    help="only one evaluation split into its stages and final function, per model")
    ap.add_argument("--opt-levels", action="store_true",
                    help="only compile time and evaluation cost at LLVM level 0 and with the default policy")
    args = ap.parse_args(argv)
    from acausal.simulate.jit import numba_available
    if not numba_available():
        print("numba is not installed: nothing to compare")
        return 0
    if args.first_call:
        first_call()
        return 0
    if args.bdf_size:
        bdf_size()
        return 0
    mods = [(n, m) for n, m in bundled() if not args.only or n in args.only]
    if args.versus:
        for name, mod in mods:
            versus(name, mod, args.versus, args.repeat)
        return 0
    if args.per_step:
        for name, mod in mods:
            per_step(name, mod, max(args.repeat, 5))
        return 0
    if args.eval_parts:
        for name, mod in mods:
            eval_parts(name, mod)
        return 0
    if args.opt_levels:
        print("LLVM optimisation level: every function at level 0, then the default policy")
        for name, mod in mods:
            opt_levels(name, mod)
        return 0
    print("model                    method steps Python / compiled, events, largest differences, warm wall "
          "Python / compiled")
    for name, mod in mods:
        compare(name, mod, args.repeat)
    if args.eval:
        for name, mod in mods:
            evaluation_cost(name, mod)
    return 0


if __name__ == "__main__":
    sys.exit(main())
