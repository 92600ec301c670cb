"""The event loop's time outside the integrator (issue 17): warm simulation time of hybrid models, and where it
goes.

    python benchmarks/event_overhead.py [--models b4 dct_shift msl.coupled_clutches] [--repeat 20] [--profile]
    python benchmarks/event_overhead.py --phases [--models ...]
    python benchmarks/event_overhead.py --first-call [--models ...]
    python benchmarks/event_overhead.py --instants [--models ...]

Per model (B4 of the shared benchmark README, `tests/core/b4.py`, or a bundled model with its RUN settings):
the least wall time and the least CPU time (`time.process_time`, less disturbed by other jobs on a shared
machine than wall time) of `--repeat` warm calls of `ac.simulate` after a first one in the same process, the
real-time factor from the least wall time, and the number of segments. ``--profile``: cProfile of the same
calls, the time split into the kernel (`_jit_kernels.segment`), initial values (`initial.initial_state`),
event instants (`HybridRunner._event_instant`), guard set-up (`HybridRunner._guard_functions`), output
assembly (`HybridRunner._assemble`) and the rest. ``--phases``: the same split in milliseconds per call, timed by
wrappers with `time.perf_counter` around those methods and the kernel calls (`jit.JitSegments._kernel` and
`_bdf_kernel`, which include building the kernels' arrays) instead of cProfile, which inflates many small
Python calls; nested times are inclusive (a segment includes its guard set-up and its kernel call), with the
calls per simulation. ``--instants``: what ends the segments of one run: time events, crossings of a
relation's guard (a condition on a continuous variable) after which no mode changed, relation crossings with
a mode change, and mode-guard crossings (the instants a compiled relation toggle could take over from the
Python event iteration are the second kind). ``--first-call``: a fresh process per model, the first call
split into numba's import, the first call of the kernels (numba's load of their on-disk cache) and the rest
(after a garbage collection, so that the imports' garbage is not collected inside the timed call).

To compare two versions of the library on one machine, run this script from each checkout in turn (it
imports acausal from the checkout it is in; for a checkout from before session 12 beside an editable install
of another clone, through `benchmarks/in_checkout.py`), alternating, so that both see the same load.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import importlib
import json
import pstats
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
if str(ROOT / "tests" / "core") not in sys.path:
    sys.path.insert(0, str(ROOT / "tests" / "core"))

PARTS = (("kernel", "_jit_kernels.py", "segment"), ("initial values", "initial.py", "initial_state"),
         ("event instants", "events.py", "_event_instant"), ("guard set-up", "events.py", "_guard_functions"),
         ("output assembly", "events.py", "_assemble"))


def case(name):
    """(compiled model, t_end, simulate options)."""
    import acausal as ac
    if name == "b4":
        import b4
        return b4.stick_slip(), 1.0, dict(x0=b4.X0, rtol=1e-6, atol=1e-8)
    from acausal.cli import simulate_kwargs
    mod = importlib.import_module("acausal.models." + name)
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    return ac.compile_model(mod.model()), t_end, opts


def warm(name, repeat, profile):
    import acausal as ac
    cm, t_end, opts = case(name)
    res = ac.simulate(cm, t_end, **opts)
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        ac.simulate(cm, t_end, **opts)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    span = t_end - opts.get("t_start", 0.0)
    out = {"model": name, "wall": min(walls), "cpu": min(cpus), "rtf": span / min(walls),
           "segments": res.stats["n_segments"], "events": len(res.events)}
    if profile:
        pr = cProfile.Profile()
        pr.enable()
        for _ in range(repeat):
            ac.simulate(cm, t_end, **opts)
        pr.disable()
        st = pstats.Stats(pr).stats
        total = max(v[3] for k, v in st.items() if k[2] == "simulate" and k[0].endswith("simulation.py"))
        split = {}
        for label, file, func in PARTS:
            split[label] = sum(v[3] for k, v in st.items() if k[0].endswith(file) and k[2] == func) / total
        out["profile"] = split
    return out


PHASES = (("initial values", "simulation", None, "initial_state"),
          ("segments", "events", "HybridRunner", "_segment"),
          ("  guard set-up", "events", "HybridRunner", "_guard_functions"),
          ("  kernel call", "jit", "JitSegments", "_kernel"), ("  kernel call (BDF)", "jit", "JitSegments", "_bdf_kernel"),
          ("event instants", "events", "HybridRunner", "_event_instant"),
          ("  event iteration", "events", "HybridRunner", "_iterate"),
          ("output assembly", "events", "HybridRunner", "_assemble"))


def phases(name, repeat):
    """{label: (ms per simulate, calls per simulate)} of PHASES, from perf_counter wrappers."""
    import importlib as il
    import acausal as ac
    cm, t_end, opts = case(name)
    ac.simulate(cm, t_end, **opts)
    acc, cnt, undo = {}, {}, []
    for label, mod, cls, fn in PHASES:
        owner = il.import_module("acausal.simulate." + mod)
        owner = getattr(owner, cls) if cls else owner
        f = getattr(owner, fn)

        def wrapped(*a, _f=f, _label=label, **k):
            t0 = time.perf_counter()
            try:
                return _f(*a, **k)
            finally:
                acc[_label] = acc.get(_label, 0.0) + time.perf_counter() - t0
                cnt[_label] = cnt.get(_label, 0) + 1
        setattr(owner, fn, wrapped)
        undo.append((owner, fn, f))
    try:
        t0 = time.perf_counter()
        for _ in range(repeat):
            ac.simulate(cm, t_end, **opts)
        whole = time.perf_counter() - t0
    finally:
        for owner, fn, f in reversed(undo):
            setattr(owner, fn, f)
    out = {"simulate (whole)": (whole / repeat * 1e3, 1.0)}
    out.update({label: (acc[label] / repeat * 1e3, cnt[label] / repeat) for label, *_ in PHASES if label in acc})
    return out


def instants(name):
    """{kind: count} of the event instants of one run (see the module docstring), with the hybrid components'
    and relations' numbers."""
    import acausal as ac
    from acausal.simulate import events
    cm, t_end, opts = case(name)
    orig = events.HybridRunner._event_instant
    log = []

    def wrapped(self, t, x, d, fired, tmid, stops, t1):
        d_new, x_new = orig(self, t, x, d, fired, tmid, stops, t1)
        log.append((fired[0] if fired is not None else None, any(d_new[k] != d[k] for k in self._mode_k)))
        return d_new, x_new
    events.HybridRunner._event_instant = wrapped
    try:
        ac.simulate(cm, t_end, **opts)
    finally:
        events.HybridRunner._event_instant = orig
    return {"instants": len(log), "time events": sum(f is None for f, _ in log),
            "relation (no mode change)": sum(f == "rel" and not m for f, m in log),
            "relation (mode change)": sum(f == "rel" and m for f, m in log),
            "mode guard": sum(f not in (None, "rel", "rearm") for f, _ in log),
            "re-armed round-off guard": sum(f == "rearm" for f, _ in log),
            "hybrid components": len(cm.runtime.hybrid), "relations": cm.numeric.n_relations}


def first_call(name):
    t0 = time.perf_counter()
    import acausal as ac
    cm, t_end, opts = case(name)
    t1 = time.perf_counter()
    import numba  # noqa: F401
    t2 = time.perf_counter()
    from acausal.simulate import _jit_kernels
    gc.collect()                  # the imports' garbage, so that no collection of it lands in the timed call
    pr = cProfile.Profile()
    pr.enable()
    t3 = time.perf_counter()
    ac.simulate(cm, t_end, **opts)
    t4 = time.perf_counter()
    pr.disable()
    st = pstats.Stats(pr).stats
    load = sum(v[3] for k, v in st.items() if k[2] == "_compile_for_args" and "numba" in k[0])
    t5 = time.perf_counter()
    ac.simulate(cm, t_end, **opts)
    t6 = time.perf_counter()
    del _jit_kernels
    return {"model": name, "import+build": t1 - t0, "numba import": t2 - t1, "first call": t4 - t3,
            "kernel cache load": load, "first call without it": t4 - t3 - load, "second call": t6 - t5}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["b4", "dct_shift", "msl.coupled_clutches"])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--first-call", action="store_true")
    ap.add_argument("--phases", action="store_true")
    ap.add_argument("--instants", action="store_true")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print("RESULT " + json.dumps(first_call(args.child)))
        return
    print(f"acausal from {ROOT}; {time.strftime('%Y-%m-%d %H:%M:%S')}")
    for name in args.models:
        if args.first_call:
            p = subprocess.run([sys.executable, __file__, "--child", name], capture_output=True, text=True,
                               cwd=ROOT)
            line = next((ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")), None)
            if line is None:
                print(f"  {name}: failed: {p.stderr[-500:]}")
                continue
            r = json.loads(line[7:])
            print(f"  {name:24s} " + ", ".join(f"{k} {v:.3f} s" for k, v in r.items() if k != "model"))
            continue
        if args.instants:
            print(f"  {name:24s} " + ", ".join(f"{k} {v}" for k, v in instants(name).items()), flush=True)
            continue
        if args.phases:
            print(f"  {name}: ms per simulate (calls per simulate)")
            for label, (ms, calls) in phases(name, args.repeat).items():
                print(f"    {label:22s} {ms:8.3f} ms  ({calls:g})")
            continue
        r = warm(name, args.repeat, args.profile)
        line = (f"  {name:24s} wall {r['wall'] * 1e3:8.2f} ms  cpu {r['cpu'] * 1e3:8.2f} ms  real-time factor "
                f"{r['rtf']:8.1f}x  segments {r['segments']}  events {r['events']}")
        if "profile" in r:
            line += "\n      profile: " + ", ".join(f"{k} {v:.0%}" for k, v in r["profile"].items())
        print(line, flush=True)


if __name__ == "__main__":
    main()
