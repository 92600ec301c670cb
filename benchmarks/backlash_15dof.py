"""Solver choice for the 15-DOF backlash runs: the tips of acausal.models.dct_backlash (plant='15dof') and the 3-4
shift with mesh backlash of acausal.models.dct_shift_15dof (`model(backlash=...)`), RK45 (through the compiled
segment kernel) against acausal's BDF (its compiled numba kernel), without backlash and with the record's.

Per case: compile time (from the cache after the first call), the first simulation (includes the kernel's JIT
build on a cold cache), the best of `--repeat` warm simulations, steps, rhs calls, Jacobians, whether the segment
kernel ran, the real-time factor (simulated / wall time), and the difference of the two methods' output
(driveline torque of the tips; half-shaft torque of the shift) on a common grid (relative to its peak).

    python benchmarks/backlash_15dof.py [--repeat 3] [--t-end 1.2] [--cases tips,shift]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import acausal as ac
from acausal.models import dct_backlash as bl
from acausal.models import dct_shift_15dof as s15


def _timed(cm, t_end, x0, opts, repeat):
    walls, res = [], None
    for _ in range(repeat + 1):
        res = ac.simulate(cm, t_end, x0=x0, **opts)
        walls.append(res.stats["wall_time"])
    return res, dict(first=walls[0], warm=min(walls[1:]), steps=res.stats["nsteps"], nfev=res.stats["nfev"],
                     njev=res.stats.get("njev", 0), kernel=res.stats.get("segments_compiled", 0) > 0)


def one(scenario, backlash, method, t_end, repeat):
    t0 = time.perf_counter()
    cm = ac.compile_model(bl.model(scenario=scenario, backlash=backlash, plant="15dof"))
    t_compile = time.perf_counter() - t0
    x0 = bl.initial_state(scenario, backlash=backlash, plant="15dof")
    res, st = _timed(cm, t_end, x0, {**bl.solver_of("15dof"), "method": method}, repeat)
    return res, dict(compile=t_compile, **st)


def one_shift(backlash, method, repeat):
    """The 3-4 'shift' scenario of dct_shift_15dof (its run options, method overridden)."""
    t0 = time.perf_counter()
    cm = ac.compile_model(s15.model(scenario="shift", shift="3-4", backlash=backlash))
    t_compile = time.perf_counter() - t0
    x0 = s15.initial_state("shift", "3-4", backlash=backlash)
    res, st = _timed(cm, s15.t_end_of("shift"), x0, {**s15.run_options(), "method": method}, repeat)
    return res, dict(compile=t_compile, **st)


def _diff(out, signal, t_end):
    grid = np.linspace(0.0, t_end, 4001)
    y = {}
    for m, (res, _) in out.items():
        u, i = np.unique(res.t, return_index=True)
        y[m] = np.interp(grid, u, np.asarray(signal(res))[i])
    return float(np.max(np.abs(y["RK45"] - y["BDF"])) / np.max(np.abs(y["BDF"])))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=bl.BACKLASH.t_end, help="stop time of the tips [s]")
    ap.add_argument("--cases", default="tips,shift", help="comma-separated: tips, shift")
    args = ap.parse_args(argv)
    cases = set(args.cases.split(","))
    print("| case | backlash | method | compile [s] | first sim [s] | warm sim [s] | real-time factor | steps | "
          "rhs calls | Jacobians | kernel | RK45 vs BDF output |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|")

    def rows(label, backlash, out, t_end, signal):
        diff = _diff(out, signal, t_end)
        for m, (_, s) in out.items():
            print(f"| {label} | {backlash} | {m} | {s['compile']:.2f} | {s['first']:.2f} | {s['warm']:.3f} | "
                  f"{t_end / s['warm']:.2f} | {s['steps']} | {s['nfev']} | {s['njev']} | {s['kernel']} | "
                  f"{diff:.1e} |")
    if "tips" in cases:
        print(f"(tips: t_end = {args.t_end} s, rtol/max_step of bl.solver_of('15dof') = {bl.solver_of('15dof')})")
        for scenario in ("tip_in", "tip_out"):
            for backlash in (None, 1.0):
                out = {m: one(scenario, backlash, m, args.t_end, args.repeat) for m in ("RK45", "BDF")}
                rows(scenario, backlash, out, args.t_end, bl.driveline_torque)
    if "shift" in cases:
        t_end = s15.t_end_of("shift")
        print(f"(shift 3-4: t_end = {t_end} s, rtol/max_step of s15.run_options() = {s15.run_options()})")
        for backlash in (None, 1.0):
            out = {m: one_shift(backlash, m, args.repeat) for m in ("RK45", "BDF")}
            rows("shift 3-4", backlash, out, t_end, lambda r: r["half_shaft_l.tau"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
