"""Benchmark: acausal's BDF against scipy's BDF (and Radau) on every bundled model.

    python benchmarks/models_bdf.py [--repeat 2] [--only NAME ...] [--scan]

For each model of `acausal.models` with a RUN dictionary, the compiled model is simulated with its own
tolerances and step limit by

* ``method="BDF"``: acausal's solver (`acausal.simulate.bdf.BDF`),
* ``method=scipy.integrate.BDF``: scipy's, on the same compiled model and Jacobian,
* ``method="Radau"``,

and the table gives wall time (best of --repeat), steps, rhs calls, Jacobian evaluations, LU factorisations,
events, and the end-state error against a Radau run at a 1000x tighter rtol (max over states of
|x - x_ref| / max|x_ref|). A failed run is shown with its error message.

``--scan``: work against accuracy instead. acausal's BDF at the model's rtol and 10x and 100x tighter, Radau
at the model's rtol and 10x and 100x looser (the other RUN settings kept, max_step included), each with its
steps, rhs calls and end-state error against the same Radau reference: which method reaches an accuracy
with fewer right-hand-side evaluations.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import time

import numpy as np
from scipy.integrate import BDF as ScipyBDF

import acausal as ac
import acausal.models as models
from acausal.cli import simulate_kwargs


def model_modules(only=None):
    for m in pkgutil.walk_packages(models.__path__, "acausal.models."):
        if m.ispkg or ".params" in m.name:
            continue
        short = m.name.split(".", 2)[-1]
        if only and short not in only:
            continue
        mod = importlib.import_module(m.name)
        if hasattr(mod, "model") and hasattr(mod, "RUN"):
            yield short, mod


def run(cm, t_end, opts, method, repeat):
    best, res = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = ac.simulate(cm, t_end, method=method, **opts)
        best = min(best, time.perf_counter() - t0)
    return best, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--scan", action="store_true", help="each method at three tolerances: evaluations against accuracy")
    args = ap.parse_args(argv)
    head = f"{'model':30s} {'method':10s} {'time [s]':>9s} {'steps':>7s} {'nfev':>7s} {'njev':>5s} {'nlu':>6s} " \
           f"{'events':>6s} {'end error':>10s}"
    print(head)
    print("-" * len(head))
    for name, mod in model_modules(args.only):
        cm = ac.compile_model(mod.model())
        opts = simulate_kwargs(mod)
        t_end = opts.pop("t_end")
        opts.pop("method", None)                  # each solver in turn
        rtol = opts.get("rtol", 1e-6)
        ref = ac.simulate(cm, t_end, method="Radau", **{**opts, "rtol": rtol * 1e-3,
                                                        "atol": None if opts.get("atol") is None
                                                        else np.asarray(opts["atol"]) * 1e-3})
        scale = np.max(np.abs(ref.x), axis=0) + 1e-300
        runs = ((("acausal", "BDF", 1.0), ("scipy", ScipyBDF, 1.0), ("Radau", "Radau", 1.0)) if not args.scan else
                (("BDF", "BDF", 1.0), ("BDF", "BDF", 0.1), ("BDF", "BDF", 0.01), ("Radau", "Radau", 100.0),
                 ("Radau", "Radau", 10.0), ("Radau", "Radau", 1.0)))
        for label, method, k in runs:
            if args.scan:
                label = f"{label}@{k:g}x"
            o = {**opts, "rtol": rtol * k}
            try:
                t, res = run(cm, t_end, o, method, args.repeat)
            except ac.SimulationError as exc:
                print(f"{name:30s} {label:10s} failed: {str(exc).splitlines()[0][:90]}")
                continue
            st = res.stats
            err = float(np.max(np.abs(res.x[-1] - ref.x[-1]) / scale)) if len(scale) else 0.0
            print(f"{name:30s} {label:10s} {t:9.3f} {st['nsteps']:7d} {st['nfev']:7d} {st['njev']:5d} "
                  f"{st.get('nlu', 0):6d} {st['n_events']:6d} {err:10.1e}")


if __name__ == "__main__":
    main()
