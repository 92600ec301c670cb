"""Where the cold compile of the chain goes, per compiler pass, and how each pass grows with N; the cold compile
of bundled models.

    python benchmarks/compile_profile.py [--sizes 250 500 1000] [--cprofile 1000] [--top 25]
    python benchmarks/compile_profile.py --models dct_shift dct_shift_15dof dct_shift_15dof:backlash=1.0
    python benchmarks/compile_profile.py --cprofile-model dct_shift_15dof [--top 25]

For each N: `compile_model` of the B1 chain (`benchmarks/chain.py`'s `build_chain`) into a fresh cache
directory: wall and CPU time of the whole compile, the CPU time of every pass (the pass functions of
`acausal.api` wrapped with `time.process_time` in this process only: signature (the cache key: every
component's equation template), flatten, aliases, incidence, structure, reduce, codegen, cache_store), then
a compile from that cache (wall): in the same process ("cached") and in a new one ("fresh hit": a script's
first compile, whose cache key builds every component's template; the model is built before the clock
starts; nan if it did not come from the cache). CPU time is the figure to compare on a machine shared with
other jobs: their load inflates wall times, not this process's CPU time. Then the growth
exponent of each pass between consecutive sizes, log(t2 / t1) / log(N2 / N1): about 1 for a linear pass, 2 for
a quadratic one. With ``--cprofile N`` the top functions of one cold compile at that N by own time and by
cumulative time (cProfile roughly doubles the times; read the shares, not the figures).

``--models``: bundled models (`acausal.models.NAME`, built by `model()`; ``NAME:key=value,...`` passes
keyword options, values as Python literals), each compiled cold (a fresh cache directory) in a process of its
own, after the same warm-up compile, so that no model reuses another's component templates: CPU time of the
whole compile and of every pass, the numbers of states and relations, the wall time of a compile from that
cache in the same process, and in a fresh process (a script's or a sweep worker's first compile: the cache key
builds every component's equation template, which the first process had in memory). ``--cprofile-model NAME[:key=value,...]``: the top functions of one cold compile of that model.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import pstats
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

PASSES = ("signature", "flatten", "aliases", "incidence", "structure", "reduce", "codegen", "cache_store")
_WRAPPED = {"signature": "template_signature", "flatten": "flatten", "aliases": "eliminate_aliases", "incidence": "build_incidence",
            "structure": "analyze_structure", "reduce": "reduce_system", "codegen": "generate"}
CPU: dict = {}


def _instrument():
    """Wrap the passes that acausal.api chains (and the cache store) with CPU timers (this process only)."""
    import acausal.api as api

    def wrap(label, fn):
        def timed(*a, **k):
            c0 = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                CPU[label] = CPU.get(label, 0.0) + time.process_time() - c0
        return timed
    for label, attr in _WRAPPED.items():
        setattr(api, attr, wrap(label, getattr(api, attr)))
    api._cache.store = wrap("cache_store", api._cache.store)


def one_compile(N, fresh=False):
    """Cold compile of the chain into a fresh cache directory, then from that cache in this process and
    (`fresh`) in a new one: (cold wall, cold CPU, cached wall, CPU per pass, fresh-process hit wall or nan)."""
    import acausal as ac
    from benchmarks.chain import build_chain
    model = build_chain(N)
    CPU.clear()
    hit = float("nan")
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        ac.compile_model(model, cache=True, cache_dir=tmp)
        cold, cold_cpu = time.perf_counter() - t0, time.process_time() - c0
        passes = dict(CPU)
        model = build_chain(N)
        t0 = time.perf_counter()
        ac.compile_model(model, cache=True, cache_dir=tmp)
        cached = time.perf_counter() - t0
        if fresh:
            import json
            import subprocess
            out = subprocess.run([sys.executable, __file__, "--hit-chain", str(N), "--cache-dir", tmp],
                                 capture_output=True, text=True, check=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            hit = r["hit"] if r["from_cache"] else float("nan")
    return cold, cold_cpu, cached, passes, hit


def chain_cache_hit(N, cache_dir):
    """The chain compiled from the cache in a fresh process (imports and the model's construction not
    timed): wall time, and whether it did come from the cache."""
    import acausal as ac
    from benchmarks.chain import build_chain
    model = build_chain(N)
    t0 = time.perf_counter()
    cm = ac.compile_model(model, cache=True, cache_dir=cache_dir)
    return {"hit": time.perf_counter() - t0, "from_cache": cm.from_cache}


def _model_spec(spec):
    """`NAME:key=value,...` -> (NAME, {key: value})."""
    import ast
    name, _, opts = spec.partition(":")
    kwargs = {}
    for item in filter(None, opts.split(",")):
        key, _, value = item.partition("=")
        kwargs[key.strip()] = ast.literal_eval(value.strip())
    return name, kwargs


def one_model(spec, cache_dir):
    """The cold compile of one bundled model in this (warmed) process into `cache_dir`, as a dict."""
    import importlib

    import acausal as ac
    name, kwargs = _model_spec(spec)
    build = importlib.import_module("acausal.models." + name).model
    model = build(**kwargs)
    CPU.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    cm = ac.compile_model(model, cache=True, cache_dir=cache_dir)
    cold, cold_cpu = time.perf_counter() - t0, time.process_time() - c0
    passes = dict(CPU)
    model = build(**kwargs)
    t0 = time.perf_counter()
    ac.compile_model(model, cache=True, cache_dir=cache_dir)
    cached = time.perf_counter() - t0
    return {"model": spec, "wall": cold, "cpu": cold_cpu, "cached": cached, "passes": passes,
            "states": cm.numeric.n_states, "relations": cm.numeric.n_relations}


def cache_hit(spec, cache_dir):
    """A compile of the model from the cache in a fresh process (its imports and the model's construction
    not timed): wall time and the cache key's part of it."""
    import importlib

    import acausal as ac
    name, kwargs = _model_spec(spec)
    model = importlib.import_module("acausal.models." + name).model(**kwargs)
    t0 = time.perf_counter()
    cm = ac.compile_model(model, cache=True, cache_dir=cache_dir)
    return {"hit": time.perf_counter() - t0, "key": cm.timings.get("signature", float("nan"))}


def _cprofile_compile(model, what, top, limit):
    """The top functions of one cold compile of `model` (a fresh cache directory), by own and by cumulative
    time."""
    import acausal as ac
    pr = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        pr.enable()
        ac.compile_model(model, cache=True, cache_dir=tmp)
        pr.disable()
    for key in ("tottime", "cumulative"):
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats(key).print_stats(top)
        print(f"\ncProfile of one cold compile {what}, by {key}")
        print("\n".join(line for line in s.getvalue().splitlines() if line.strip())[:limit])


def _cprofile_model(spec, top):
    import importlib
    name, kwargs = _model_spec(spec)
    _cprofile_compile(importlib.import_module("acausal.models." + name).model(**kwargs), f"of {spec}", top, 8000)


def _models(specs):
    import json
    import os
    import subprocess
    print(f"cold compile of bundled models (fresh cache dir, one process each), load average "
          f"{os.getloadavg()[0]:.2f}; CPU [s] of the compile and per pass, wall [s] from the cache")
    print("  (cached: from the cache in the same process; fresh hit / key: from the cache in a new process, and "
          "the cache key's part of it)")
    print(f"{'model':<36} {'states':>6} {'rel':>4} {'CPU':>7} " + " ".join(f"{p:>11}" for p in PASSES)
          + f" {'cached':>7} {'fresh hit':>9} {'key':>6}")

    def child(*args):
        out = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True, check=True).stdout
        return json.loads(out.strip().splitlines()[-1])
    for spec in specs:
        with tempfile.TemporaryDirectory() as tmp:
            r = child("--one-model", spec, "--cache-dir", tmp)
            h = child("--hit", spec, "--cache-dir", tmp)
        tm = r["passes"]
        print(f"{spec:<36} {r['states']:6d} {r['relations']:4d} {r['cpu']:7.2f} "
              + " ".join(f"{tm.get(p, float('nan')):11.3f}" for p in PASSES)
              + f" {r['cached']:7.3f} {h['hit']:9.3f} {h['key']:6.3f}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000])
    ap.add_argument("--cprofile", type=int, default=None, metavar="N")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--models", nargs="+", default=None, metavar="NAME[:key=value,...]")
    ap.add_argument("--one-model", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--hit", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--hit-chain", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cache-dir", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cprofile-model", default=None, metavar="NAME[:key=value,...]")
    args = ap.parse_args(argv)
    if args.models:
        _models(args.models)
        return
    if args.cprofile_model:
        _cprofile_model(args.cprofile_model, args.top)
        return
    import os
    import acausal  # noqa: F401  (import time is not part of the compile figures)
    if args.hit:
        import json
        print(json.dumps(cache_hit(args.hit, args.cache_dir)))
        return
    if args.hit_chain:
        import json
        print(json.dumps(chain_cache_hit(args.hit_chain, args.cache_dir)))
        return
    _instrument()
    one_compile(10)                                         # warm the process (LLVM, symengine, imports)
    if args.one_model:
        import json
        print(json.dumps(one_model(args.one_model, args.cache_dir)))
        return
    print(f"cold compile of the chain (fresh cache dir), load average {os.getloadavg()[0]:.2f}; "
          "wall and CPU [s] of the compile, CPU [s] per pass, wall [s] from the cache")
    print(f"{'N':>6} {'wall':>7} {'CPU':>7} " + " ".join(f"{p:>11}" for p in PASSES) + f" {'cached':>7}"
          + f" {'fresh hit':>9}")
    rows = {}
    for N in args.sizes:
        cold, cpu, cached, tm, hit = one_compile(N, fresh=True)
        rows[N] = (cpu, tm)
        print(f"{N:6d} {cold:7.2f} {cpu:7.2f} " + " ".join(f"{tm.get(p, float('nan')):11.3f}" for p in PASSES)
              + f" {cached:7.3f} {hit:9.3f}", flush=True)
    sizes = sorted(rows)
    for a, b in zip(sizes[:-1], sizes[1:]):
        def k(ta, tb):
            return math.log(tb / ta) / math.log(b / a) if ta > 0 and tb > 0 else float("nan")
        print(f"growth {a} -> {b} (CPU): total {k(rows[a][0], rows[b][0]):.2f}; "
              + ", ".join(f"{p} {k(rows[a][1].get(p, 0), rows[b][1].get(p, 0)):.2f}" for p in PASSES))
    if args.cprofile:
        from benchmarks.chain import build_chain
        _cprofile_compile(build_chain(args.cprofile), f"at N = {args.cprofile}", args.top, 6000)


if __name__ == "__main__":
    main()
