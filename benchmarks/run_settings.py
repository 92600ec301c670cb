"""What a bundled model's RUN settings cost and buy: the RUN method and max_step against the alternatives, each
with its CPU time, real-time factor, steps, error and events.

    python benchmarks/run_settings.py [--models dct_driveline msl.coupled_clutches dct_shift] [--repeat 15]
                                      [--points 2001] [--rtols 1e-5 1e-4]

Per model and setting (RUN as it is; RUN with method "RK45" and "BDF"; each also without max_step): the least
CPU time (`time.process_time`, less disturbed by other jobs than wall time) of `--repeat` warm `ac.simulate`
calls, the real-time factor from it, steps, the end-state error against a reference run (RK45 at rtol 1e-11,
max_step a quarter of RUN's: the largest |difference| of a state's final value over max(1, its largest
|value|)), the trajectory error (the same measure over the whole run: every state on `--points` evenly spaced
output times, each run's own dense output there, the largest |difference| over max(1, the state's largest
|value|)), the number of events and the largest difference of the event instants from the reference's (or
"count" when the events differ in number). Used to choose a model's RUN method and max_step: the fastest
setting whose end-state and trajectory errors are no worse than the RUN setting's, whose events are the
reference's (as many, instants within 1e-9 s or RUN's deviation) and which saves at least 5 % of RUN's CPU
time (`choice`; it prints its choice per model).
``--rtols``: RUN at other rtol values too (atol scaled with rtol), to show what a looser tolerance would buy.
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


def settings(run: dict, rtols=()) -> list:
    """(label, options) of the settings compared: RUN, then each method with RUN's max_step and without, then
    RUN with each of `rtols` instead of its rtol (atol scaled with it: the trade-off, shown, never chosen
    unless its errors are no worse)."""
    out = [("RUN", dict(run))]
    for method in ("RK45", "BDF"):
        for ms in (run.get("max_step", np.inf), np.inf):
            if method == run.get("method", "RK45") and ms == run.get("max_step", np.inf):
                continue
            label = f"{method} max_step={'inf' if ms == np.inf else f'{ms:g}'}"
            if any(lab == label for lab, _ in out):         # RUN without max_step: one setting, not two
                continue
            out.append((label, dict(run, method=method, max_step=ms)))
    for r in rtols:
        o = dict(run, rtol=r)
        if run.get("atol") is not None:
            o["atol"] = np.asarray(run["atol"]) * (r / run.get("rtol", 1e-6))
        out.append((f"RUN rtol={r:g}", o))
    return out


def _trajectory_error(cm, t_end, opts, ref_grid, grid):
    """Largest scaled |difference| of any state from the reference on the output grid (dense output)."""
    res = ac.simulate(cm, t_end, **dict(opts, t_eval=grid))
    a, b = _on_grid(res, grid), _on_grid(ref_grid, grid)
    return max(float(np.max(np.abs(res[s][a] - ref_grid[s][b]))) / max(1.0, float(np.max(np.abs(ref_grid[s][b]))))
               for s in cm.state_names)


def _on_grid(res, grid):
    """Row of each output time in a result (an event's instant is output twice, before and after it: the row
    after)."""
    rows = np.searchsorted(res.t, grid, side="right") - 1
    if not np.array_equal(res.t[rows], grid):
        raise RuntimeError("run_settings: a result's output times are not the grid's")
    return rows


def measure(name: str, repeat: int, points: int = 2001, rtols=()) -> list:
    mod = importlib.import_module("acausal.models." + name)
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    cm = ac.compile_model(mod.model())
    ref_opts = dict(run, method="RK45", rtol=1e-11, max_step=run.get("max_step", 1e-3) / 4)
    ref = ac.simulate(cm, t_end, **ref_opts)
    span = t_end - run.get("t_start", 0.0)
    grid = np.linspace(run.get("t_start", 0.0), t_end, points)
    ref_grid = ac.simulate(cm, t_end, **dict(ref_opts, t_eval=grid))
    rows = []
    for label, opts in settings(run, rtols):
        res, cpu = _cpu(cm, t_end, opts, repeat)
        err = max(abs(res[s][-1] - ref[s][-1]) / max(1.0, float(np.max(np.abs(ref[s])))) for s in cm.state_names)
        a, b = [e.t for e in res.events], [e.t for e in ref.events]
        dev = max((abs(x - y) for x, y in zip(a, b)), default=0.0) if len(a) == len(b) else None
        traj = _trajectory_error(cm, t_end, opts, ref_grid, grid)
        rows.append(dict(model=name, setting=label, cpu=cpu, rtf=span / cpu, steps=res.stats["nsteps"], err=err,
                         traj=traj, events=len(a), event_dev=dev))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=DEFAULT_MODELS)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--points", type=int, default=2001, help="output times of the trajectory error")
    ap.add_argument("--rtols", type=float, nargs="*", default=(), help="also RUN at these rtol values")
    args = ap.parse_args(argv)
    print(f"acausal {ac.__version__}; {time.strftime('%Y-%m-%d %H:%M:%S')}; load {_load()}")
    print(f"{'model':22s} {'setting':22s} {'CPU [ms]':>9s} {'RTF':>8s} {'steps':>6s} {'error':>8s} {'traj.err':>8s} "
          f"{'events':>6s} {'dt_events [s]':>13s}")
    out = []
    for name in args.models:
        rows = measure(name, args.repeat, args.points, args.rtols)
        for r in rows:
            dev = "count" if r["event_dev"] is None else f"{r['event_dev']:.1e}"
            print(f"{r['model']:22s} {r['setting']:22s} {r['cpu'] * 1e3:9.2f} {r['rtf']:8.0f} {r['steps']:6d} "
                  f"{r['err']:8.1e} {r['traj']:8.1e} {r['events']:6d} {dev:>13s}")
            out.append(r)
        best = choice(rows)
        print(f"{name:22s} the rule chooses: {best['setting']}")
    return out


#: A setting replaces RUN only when it takes at least this much less CPU time (repeated timings of one setting
#: on this machine differ by a few per cent)
MARGIN = 0.05
#: Event instants that differ from the reference's by no more than this [s] count as the reference's
EVENT_TOL = 1e-9


def choice(rows: list) -> dict:
    """The fastest setting whose end-state and trajectory errors are no worse than RUN's (rows[0]), whose events
    are the reference's (as many, each instant within `EVENT_TOL` of it or no farther than RUN's) and which
    takes at least `MARGIN` less CPU time than RUN; else RUN. A setting with RUN's steps and errors (max_step
    sets every step, or a method and limit that come to the same) computes the same numbers: its time
    differs only by noise, so it is not taken."""
    run = rows[0]
    if run["event_dev"] is None:
        return run                         # RUN's own events are not the reference's: nothing to compare
    ev_tol = max(run["event_dev"], EVENT_TOL)
    ok = [r for r in rows[1:] if r["err"] <= run["err"] and r["traj"] <= run["traj"]
          and r["event_dev"] is not None and r["event_dev"] <= ev_tol and r["cpu"] <= (1.0 - MARGIN) * run["cpu"]
          and (r["steps"], r["err"], r["traj"]) != (run["steps"], run["err"], run["traj"])]
    return min(ok, key=lambda r: r["cpu"]) if ok else run


def _load():
    try:
        import os
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except (OSError, AttributeError):
        return "?"


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
