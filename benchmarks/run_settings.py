"""What a bundled model's RUN settings cost and buy: the RUN method and max_step against the alternatives, each
with its CPU time, real-time factor, steps, error and events.

    python benchmarks/run_settings.py [--models dct_driveline msl.coupled_clutches dct_shift] [--repeat 15]

Per model and setting (RUN as it is; RUN with method "RK45" and "BDF"; each also without max_step): the least
CPU time (`time.process_time`, less disturbed by other jobs than wall time) of `--repeat` warm `ac.simulate`
calls, the real-time factor from it, steps, the end-state error against a reference run (RK45 at rtol 1e-11,
max_step a quarter of RUN's: the largest |difference| of a state's final value over max(1, its largest
|value|)), the number of events and the largest difference of the event instants from the reference's (or
"count" when the events differ in number). Used to choose a model's RUN method: the fastest setting whose
error is no worse than the RUN setting's and whose events are the reference's.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np

import acausal as ac
from acausal.cli import simulate_kwargs

DEFAULT_MODELS = ["dct_driveline", "msl.coupled_clutches", "dct_shift"]


def _cpu(cm, t_end, opts, repeat):
    res = ac.simulate(cm, t_end, **opts)
    best = float("inf")
    for _ in range(repeat):
        c0 = time.process_time()
        res = ac.simulate(cm, t_end, **opts)
        best = min(best, time.process_time() - c0)
    return res, best


def settings(run: dict) -> list:
    """(label, options) of the settings compared: RUN, then each method with RUN's max_step and without."""
    out = [("RUN", dict(run))]
    for method in ("RK45", "BDF"):
        for ms in (run.get("max_step", np.inf), np.inf):
            if method == run.get("method", "RK45") and ms == run.get("max_step", np.inf):
                continue
            o = dict(run, method=method, max_step=ms)
            out.append((f"{method} max_step={'inf' if ms == np.inf else f'{ms:g}'}", o))
    return out


def measure(name: str, repeat: int) -> list:
    mod = importlib.import_module("acausal.models." + name)
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    cm = ac.compile_model(mod.model())
    ref_opts = dict(run, method="RK45", rtol=1e-11, max_step=run.get("max_step", 1e-3) / 4)
    ref = ac.simulate(cm, t_end, **ref_opts)
    span = t_end - run.get("t_start", 0.0)
    rows = []
    for label, opts in settings(run):
        res, cpu = _cpu(cm, t_end, opts, repeat)
        err = max(abs(res[s][-1] - ref[s][-1]) / max(1.0, float(np.max(np.abs(ref[s])))) for s in cm.state_names)
        a, b = [e.t for e in res.events], [e.t for e in ref.events]
        dev = max((abs(x - y) for x, y in zip(a, b)), default=0.0) if len(a) == len(b) else None
        rows.append(dict(model=name, setting=label, cpu=cpu, rtf=span / cpu, steps=res.stats["nsteps"], err=err,
                         events=len(a), event_dev=dev))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=DEFAULT_MODELS)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    print(f"acausal {ac.__version__}; {time.strftime('%Y-%m-%d %H:%M:%S')}; load {_load()}")
    print(f"{'model':22s} {'setting':22s} {'CPU [ms]':>9s} {'RTF':>8s} {'steps':>6s} {'error':>8s} {'events':>6s} "
          f"{'dt_events [s]':>13s}")
    out = []
    for name in args.models:
        for r in measure(name, args.repeat):
            dev = "count" if r["event_dev"] is None else f"{r['event_dev']:.1e}"
            print(f"{r['model']:22s} {r['setting']:22s} {r['cpu'] * 1e3:9.2f} {r['rtf']:8.0f} {r['steps']:6d} "
                  f"{r['err']:8.1e} {r['events']:6d} {dev:>13s}")
            out.append(r)
    return out


def _load():
    try:
        import os
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except (OSError, AttributeError):
        return "?"


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
