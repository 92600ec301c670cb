"""Benchmark: cases per second of `ac.sweep` on a driveline model, serial vs local processes vs a LocalCluster.

    python benchmarks/sweep.py [--cases 1000] [--t-end 0.4] [--workers 2] [--only serial processes cluster]

The DCT driveline in 3rd gear (`acausal.models.dct_driveline`, its RUN settings with BDF, as measured
before RUN moved to RK45: rtol 1e-7, max_step 2 ms) takes a 150 N*m throttle tip-in at 0.2 s; the sweep varies the half-shaft stiffness over
0.5..1.5 x its placeholder value (`--cases` values, one case each) and records three metrics per case (peak
half-shaft and dual-mass-flywheel torque, final vehicle speed). It runs

* ``scheduler="serial"``: in this process,
* ``scheduler=N``: N local worker processes (their start-up, from a fork server that imports acausal once,
  is part of the sweep's time),
* a ``distributed.Client`` on a ``LocalCluster`` of N worker processes with one thread each (the cluster's
  start-up is shown apart; the first sweep on it also imports acausal in each worker),

and prints wall time, cases per second, the speed-up over serial, whether the metric table is identical
(bit for bit) to the serial one, the workers' CPU seconds per case and their share of the worker cores (on a
shared machine the other processes' load shows there).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import acausal as ac
from acausal.cli import simulate_kwargs
from acausal.models import dct_driveline
from acausal.models.params.transmission import TRANSMISSION
from acausal.simulate.sweep import final, maximum

METRICS = {"half_shaft_tau_max": maximum("half_shaft.tau", absolute=True),
           "dmf_tau_max": maximum("dmf.tau", absolute=True),
           "vehicle_w_end": final("vehicle.w")}


def study(n_cases: int):
    return {"half_shaft.c": np.linspace(0.5, 1.5, n_cases) * TRANSMISSION.gearbox.c_half_shaft}


def load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--t-end", type=float, default=0.4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", nargs="*", default=["serial", "processes", "cluster"],
                    choices=["serial", "processes", "cluster"])
    args = ap.parse_args(argv)
    run = simulate_kwargs(dct_driveline)
    run["t_end"] = args.t_end
    run["method"] = "BDF"      # the method of the figures in benchmarks/README.md and docs/studies.md (RUN has RK45 now)
    t0 = time.perf_counter()
    cm = ac.compile_model(dct_driveline.model())
    print(f"model {cm.name}: {len(cm.state_names)} states, compiled in {time.perf_counter() - t0:.2f} s"
          f"{' (from cache)' if cm.from_cache else ''}; {args.cases} cases of {args.t_end:g} s, "
          f"{run['method']} rtol {run['rtol']:g} max_step {run['max_step']:g}; cpus {os.cpu_count()}, "
          f"load {load()}")
    params = study(args.cases)
    rows, ref = [], None
    for name in args.only:
        extra = ""
        if name == "cluster":
            from distributed import Client, LocalCluster
            s = time.perf_counter()
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            client = Client(cluster)
            extra = f"cluster start-up {time.perf_counter() - s:.1f} s"
            try:
                sw = ac.sweep(cm, params, scheduler=client, metrics=METRICS, progress=False, **run)
            finally:
                client.close()
                cluster.close()
        else:
            sched = "serial" if name == "serial" else args.workers
            sw = ac.sweep(cm, params, scheduler=sched, metrics=METRICS, progress=False, **run)
        df = sw.to_pandas()
        if ref is None and name == "serial":
            ref = df
        same = "-" if ref is None or name == "serial" else ("yes" if df.equals(ref) else "NO")
        st = sw.stats
        rows.append((name, st["n_workers"], len(sw), st["n_failed"], st["wall_time"], st["cases_per_second"],
                     same, extra, st["cpu_time"] / len(sw), st["cpu_time"] / (st["wall_time"] * st["n_workers"])))
    serial = next((r for r in rows if r[0] == "serial"), None)
    print(f"{'scheduler':10s} {'workers':>7s} {'cases':>6s} {'failed':>6s} {'wall [s]':>9s} {'cases/s':>8s} "
          f"{'speed-up':>8s} {'identical':>9s} {'CPU s/case':>10s} {'CPU share':>9s}  notes")
    for name, nw, n, nf, wall, rate, same, extra, cpu, share in rows:
        up = f"{rate / serial[5]:.2f}" if serial else "-"
        print(f"{name:10s} {nw:7d} {n:6d} {nf:6d} {wall:9.2f} {rate:8.1f} {up:>8s} {same:>9s} {cpu:10.3f} "
              f"{share:9.2f}  {extra}")
    print("CPU s/case: CPU time the workers spent per case; CPU share: that time over wall time x workers "
          "(below 1 when other processes hold the cores)")
    print(f"load after: {load()}")
    return rows


if __name__ == "__main__":
    main()
