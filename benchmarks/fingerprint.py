"""Fingerprints of the bundled models' compiled form and RUN simulations, to show that a change to the compiler or
the event loop leaves every result bit for bit the same (or which ones it changes).

    python benchmarks/fingerprint.py --out after.json [MODEL ...]
    python benchmarks/fingerprint.py --compare before.json after.json

Per model (`acausal.models.NAME`, `model()`, compiled cold into a fresh cache directory, simulated with its RUN
settings): a short hash of its relation texts (in their order, which numbers them), of its time events, of its
state names, of the output times, of every state at every output point, of the events and of the discrete
values, with the numbers of steps, events, right-hand sides, Jacobians, factorisations, segments and guard
samples, and the CPU time of the compile and of the first simulation (the fields after the event count are
new in session 13; `--compare` compares the fields the BEFORE file has). To compare two versions of the library,
run the script from each checkout (it imports acausal from the checkout it is in), then `--compare`. For
a checkout from before session 12 in an environment with an editable install of another clone, run it
through `benchmarks/in_checkout.py CHECKOUT CHECKOUT/benchmarks/fingerprint.py --out ...`: such a checkout
would take `acausal.library` and `acausal.models` from the installed clone.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MODELS = ["msl.first", "msl.friction", "msl.coupled_clutches", "msl.backlash", "msl.elastic_bearing",
          "msl.lossy_gear_demo1", "msl.simple_solenoid", "msl.translational_elastogap",
          "msl.translational_oscillator", "dct_driveline", "dct_shift", "dct_shift_control", "clutch_hydraulics",
          "synchroniser_actuation", "synchroniser_engagement", "chamfer_control", "dct_powertrain_4dof",
          "dct_powertrain_15dof", "dct_backlash", "dct_shift_15dof"]
TIMES = ("compile_cpu", "sim_cpu")


def _hash(data) -> str:
    return hashlib.sha1(data if isinstance(data, bytes) else data.encode()).hexdigest()[:12]


def fingerprint(name):
    import numpy as np

    import acausal as ac
    from acausal.cli import simulate_kwargs
    mod = importlib.import_module("acausal.models." + name)
    c0 = time.process_time()
    cm = ac.compile_model(mod.model())
    compile_cpu = time.process_time() - c0
    num = cm.numeric
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    c0 = time.process_time()
    res = ac.simulate(cm, t_end, **opts)
    sim_cpu = time.process_time() - c0
    return {"relations": _hash("|".join(num.relation_texts)), "n_relations": num.n_relations,
            "time_events": _hash(repr([str(a) for a, _ in num.time_events])),
            "states": _hash("|".join(num.state_names)),
            "t": _hash(np.ascontiguousarray(res.t).tobytes()), "x": _hash(np.ascontiguousarray(res.x).tobytes()),
            "steps": res.stats["nsteps"], "events": len(res.events),
            "event_list": _hash("|".join(str(e) for e in res.events)),
            "discrete": _hash(b"".join(np.ascontiguousarray(res._discrete[k]).tobytes() for k in sorted(res._discrete))),
            "nfev": res.stats["nfev"], "njev": res.stats["njev"], "nlu": res.stats["nlu"],
            "segments": res.stats["n_segments"], "guard_samples": res.stats.get("guard_samples"),
            "compile_cpu": round(compile_cpu, 2), "sim_cpu": round(sim_cpu, 2)}


def compare(a_path, b_path) -> int:
    a, b = json.loads(Path(a_path).read_text()), json.loads(Path(b_path).read_text())
    differ = 0
    for name in b:
        if name not in a:
            print(f"{name:<30} only in {b_path}")
            continue
        diff = [k for k in a[name] if k not in TIMES and a[name][k] != b[name].get(k)]
        differ += bool(diff)
        print(f"{name:<30} {'identical' if not diff else 'differs: ' + ', '.join(diff)}"
              f"   (compile CPU {a[name]['compile_cpu']} -> {b[name]['compile_cpu']} s)")
    print(f"{len(b) - differ} of {len(b)} identical")
    return 1 if differ else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", default=None)
    ap.add_argument("--out", default=None, help="write the fingerprints here (JSON)")
    ap.add_argument("--compare", nargs=2, default=None, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    os.environ["ACAUSAL_CACHE_DIR"] = tempfile.mkdtemp(prefix="acausal_fingerprint_")
    out = {}
    for name in args.models or MODELS:
        out[name] = fingerprint(name)
        print(name, out[name], flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
