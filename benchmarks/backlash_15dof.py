"""Solver choice for the 15-DOF backlash runs (acausal.models.dct_backlash, plant='15dof'): RK45 (the default, through
the compiled segment kernel) against acausal's BDF on tip-in and tip-out, without backlash and with the record's.

Per case: compile time (from the cache after the first call), the first simulation (includes the kernel's JIT
build on a cold cache), the best of `--repeat` warm simulations, steps, rhs calls, Jacobians, whether the segment
kernel ran, the real-time factor (simulated / wall time), and the difference of the two methods' driveline torque
on a common grid (relative to its peak).

    python benchmarks/backlash_15dof.py [--repeat 3] [--t-end 1.2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import acausal as ac
from acausal.models import dct_backlash as bl


def one(scenario, backlash, method, t_end, repeat):
    t0 = time.perf_counter()
    cm = ac.compile_model(bl.model(scenario=scenario, backlash=backlash, plant="15dof"))
    t_compile = time.perf_counter() - t0
    x0 = bl.initial_state(scenario, backlash=backlash, plant="15dof")
    opts = {**bl.solver_of("15dof"), "method": method}
    walls, res = [], None
    for _ in range(repeat + 1):
        res = ac.simulate(cm, t_end, x0=x0, **opts)
        walls.append(res.stats["wall_time"])
    return res, dict(compile=t_compile, first=walls[0], warm=min(walls[1:]), steps=res.stats["nsteps"],
                     nfev=res.stats["nfev"], njev=res.stats.get("njev", 0),
                     kernel=res.stats.get("segments_compiled", 0) > 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=bl.BACKLASH.t_end)
    args = ap.parse_args(argv)
    print(f"t_end = {args.t_end} s, rtol/max_step of bl.solver_of('15dof') = {bl.solver_of('15dof')}")
    print("| scenario | backlash | method | compile [s] | first sim [s] | warm sim [s] | real-time factor | steps | "
          "rhs calls | Jacobians | kernel | RK45 vs BDF driveline torque |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|")
    for scenario in ("tip_in", "tip_out"):
        for backlash in (None, 1.0):
            out = {m: one(scenario, backlash, m, args.t_end, args.repeat) for m in ("RK45", "BDF")}
            grid = np.linspace(0.0, args.t_end, 4001)
            y = {}
            for m, (res, _) in out.items():
                u, i = np.unique(res.t, return_index=True)
                y[m] = np.interp(grid, u, bl.driveline_torque(res)[i])
            diff = float(np.max(np.abs(y["RK45"] - y["BDF"])) / np.max(np.abs(y["BDF"])))
            for m, (_, s) in out.items():
                print(f"| {scenario} | {backlash} | {m} | {s['compile']:.2f} | {s['first']:.2f} | {s['warm']:.3f} | "
                      f"{args.t_end / s['warm']:.2f} | {s['steps']} | {s['nfev']} | {s['njev']} | {s['kernel']} | "
                      f"{diff:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
