"""Where the time of a warm simulation goes, against the real-time targets of issues 16 and 17.

For each model (its RUN settings; default: the models the issues set a real-time factor for), the best of
--repeat warm calls split in three, and the real-time factor each share alone would allow:

* ``now``: the whole call (best wall time of the warm calls);
* ``kernels only``: the time inside the compiled kernels (`_jit_kernels.segment`, `segment_toggling`,
  `_jit_bdf.bdf_segment`, `bdf_segment_toggling`), i.e. the factor if everything in Python (event iterations, mode decisions, initial
  values, set-up, output assembly) cost nothing;
* ``evaluations only``: the model's evaluations of [x' | guards | relations] the run makes (`stats["nfev"]`,
  guard samples included) times the cost of one (the kernels' `evaluate` in a loop at the longest segment's
  start, `jit_segments.per_step`'s measurement), i.e. the factor if the integrator's own arithmetic (steps,
  error norms, Newton solves, LU factorisations, root finding) cost nothing too.

A target above the ``evaluations only`` factor cannot be met by faster event handling or a faster integrator
loop at these settings: the step count (RUN's tolerances and max_step) or the cost of one evaluation has to
come down. The script prints which share bounds each target.

    python benchmarks/rtf_budget.py [--repeat 7] [--models dct_shift msl.coupled_clutches ...]
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

# real-time targets: issue 17 (bundled models) and issue 16 (the chapter 10 15-DOF shift)
TARGETS = {"dct_driveline": 1000.0, "dct_shift": 1000.0, "msl.coupled_clutches": 1000.0,
           "clutch_hydraulics": 100.0, "synchroniser_actuation": 100.0, "dct_shift_15dof": 100.0}


def _kernel_entries():
    """The kernels' entry points the event loop calls: (module, name)."""
    from acausal.simulate import _jit_bdf, _jit_kernels
    return ((_jit_kernels, "segment"), (_jit_kernels, "segment_toggling"), (_jit_bdf, "bdf_segment"),
            (_jit_bdf, "bdf_segment_toggling"))


def _span(call):
    """The time span a recorded kernel call covers: to its bound, or to the last of its bounds (a toggling
    call passes time stops up to the last)."""
    end = call["t_bound"] if "t_bound" in call else float(call["bounds"][-1])
    return end - call["t0"]


def _kernel_spies():
    """Wrap the kernels' entry points; returns (list of (name, seconds), undo)."""
    from acausal.simulate import _jit_bdf, _jit_kernels
    rec, undo = [], []
    for mod, name in _kernel_entries():
        fn = getattr(mod, name)

        def spy(*a, _fn=fn, _name=name):
            t0 = time.perf_counter()
            out = _fn(*a)
            rec.append((_name, time.perf_counter() - t0))
            return out
        setattr(mod, name, spy)
        undo.append((mod, name, fn))
    return rec, undo


def _one_evaluation(calls):
    """Seconds per kernel evaluation at the start of the longest recorded kernel call."""
    from numba import njit
    from acausal.simulate import _jit_kernels
    a = max(calls, key=_span)

    @njit
    def loop(count, t, y, W, fin, st, st_k, st_off, st_slots, buf, out):
        for _ in range(count):
            _jit_kernels.evaluate(t, y, W, fin, st, st_k, st_off, st_slots, buf, out)
    fin = a["fin"]
    args = (a["t0"], a["y0"].copy(), a["W"].copy(), fin, a["st"], a["st_k"], a["st_off"], a["st_slots"],
            np.zeros(int(max(fin[3], 1))), np.zeros(int(fin[2])))
    loop(10, *args)
    best = float("inf")
    for _ in range(5):
        c0 = time.process_time()
        loop(20000, *args)
        best = min(best, (time.process_time() - c0) / 20000)
    return best


def budget(name, repeat):
    import inspect
    import acausal as ac
    from acausal.cli import simulate_kwargs
    from acausal.simulate import _jit_bdf, _jit_kernels
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    opts.pop("plot", None)
    t_end = opts.pop("t_end")
    span = t_end - opts.get("t_start", 0.0)
    cm = ac.compile_model(mod.model())
    res = ac.simulate(cm, t_end, **opts)
    # the kernels' inputs of one warm call, for the cost of one evaluation
    calls = []
    for kmod, kname in _kernel_entries():
        names = list(inspect.signature(getattr(kmod, kname).py_func).parameters)
        fn = getattr(kmod, kname)

        def rec(*a, _fn=fn, _names=names):
            calls.append({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in zip(_names, a)})
            return _fn(*a)
        setattr(kmod, kname, rec)
    try:
        ac.simulate(cm, t_end, **opts)
    finally:
        for (modname, kname), fn in _ORIGINALS.items():
            setattr(importlib.import_module(modname), kname, fn)
    if not calls:
        print(f"{name:24s} no kernel segment ran ({res.stats.get('jit_fallback')})")
        return
    one = _one_evaluation(calls)
    walls, kernels = [], []
    rec_, undo = _kernel_spies()
    try:
        for _ in range(repeat):
            rec_.clear()
            t0 = time.perf_counter()
            r = ac.simulate(cm, t_end, **opts)
            walls.append(time.perf_counter() - t0)
            kernels.append(sum(s for _, s in rec_))
    finally:
        for kmod, kname, fn in undo:
            setattr(kmod, kname, fn)
    i = int(np.argmin(walls))
    wall, kern = walls[i], kernels[i]
    nfev = int(r.stats["nfev"]) + int(r.stats.get("guard_samples", 0))
    evals = nfev * one
    target = TARGETS.get(name)
    rtf = (span / wall, span / kern, span / evals)
    if target is None:
        verdict = ""
    elif rtf[0] >= target:
        verdict = "met"
    elif rtf[2] < target:
        verdict = "bound by the evaluations (step count x cost of one)"
    elif rtf[1] < target:
        verdict = "bound by the kernels' own work (integrator arithmetic)"
    else:
        verdict = "bound by the Python outside the kernels"
    print(f"{name:24s} {r.stats['method']:4s} {len(cm.numeric.state_names):3d} states  steps {r.stats['nsteps']:6d}"
          f"  evaluations {nfev:6d} x {one * 1e6:5.3f} us  segments {r.stats['n_segments']:4d}"
          f"  wall {wall * 1e3:8.2f} ms (kernels {kern * 1e3:7.2f}, evaluations {evals * 1e3:7.2f})", flush=True)
    print(f"{'':24s} real-time factor: now {rtf[0]:8.0f}x  kernels only {rtf[1]:8.0f}x  evaluations only "
          f"{rtf[2]:8.0f}x" + (f"  target {target:6.0f}x: {verdict}" if target else ""), flush=True)


_ORIGINALS = {}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--models", nargs="+", default=list(TARGETS))
    args = ap.parse_args(argv)
    from acausal.simulate import _jit_bdf, _jit_kernels
    for kmod, kname in _kernel_entries():
        _ORIGINALS[(kmod.__name__, kname)] = getattr(kmod, kname)
    print(f"acausal from {ROOT}; {time.strftime('%Y-%m-%d %H:%M:%S')}; best of {args.repeat} warm calls", flush=True)
    for name in args.models:
        budget(name, args.repeat)


if __name__ == "__main__":
    main()
