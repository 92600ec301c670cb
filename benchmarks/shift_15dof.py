"""Real-time factor of the 15-DOF shift transients (acausal.models.dct_shift_15dof) against the 4-DOF shift.

    python benchmarks/shift_15dof.py                 # every case, best of 2 warm runs
    python benchmarks/shift_15dof.py --only combined_34_hydraulic --repeat 1
    python benchmarks/shift_15dof.py --only combined_34_hydraulic --repeat 1 --method RK45   # another method

Each case is compiled once (not timed), then simulated `--repeat` times from its quasi-static start; the
real-time factor is simulated time / wall time of the integration (`res.stats["wall_time"]`, the best run).
Printed, never asserted: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import sys

import acausal as ac
from acausal.models import dct_shift_15dof as s15
from acausal.models import dct_shift_control as dsc

CASES = {
    "combined_34_hydraulic": ("combined", "3-4", "hydraulic"),
    "combined_43_hydraulic": ("combined", "4-3", "hydraulic"),
    "shift_34_force": ("shift", "3-4", "force"),
    "preselect_34_hydraulic": ("preselect", "3-4", "hydraulic"),
    "4dof_34": None,
}


def run_case(name: str, repeat: int, method: str | None = None) -> tuple:
    """(states, steps, events, simulated time, best wall time, real-time factor) of one case."""
    spec = CASES[name]
    if spec is None:
        cm = ac.compile_model(dsc.model(shift="3-4"))
        t_end, x0, opts = dsc.t_end_of(), dsc.initial_state("3-4"), dict(method="RK45", rtol=1e-6, max_step=2e-3)
    else:
        scenario, shift, act = spec
        cm = ac.compile_model(s15.model(scenario=scenario, shift=shift, sync_actuation=act))
        t_end, x0, opts = s15.t_end_of(scenario), s15.initial_state(scenario, shift), s15.run_options()
    if method:
        opts = dict(opts, method=method)
    best = None
    for _ in range(repeat):
        res = ac.simulate(cm, t_end, x0=x0, **opts)
        if best is None or res.stats["wall_time"] < best.stats["wall_time"]:
            best = res
    wall = best.stats["wall_time"]
    return (len(cm.reduced.states), best.stats["nsteps"], best.stats["n_events"], t_end, wall, t_end / wall)


def main(argv=None) -> list:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=list(CASES), help=f"cases: {', '.join(CASES)}")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--method", default=None, help="instead of each case's RUN method (e.g. RK45, BDF)")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'case':24s} {'states':>6s} {'steps':>7s} {'events':>6s} {'t_end [s]':>9s} {'wall [s]':>9s} "
          f"{'RTF':>7s}")
    for name in args.only:
        if name not in CASES:
            ap.error(f"unknown case {name!r}: one of {', '.join(CASES)}")
        row = run_case(name, args.repeat, args.method)
        rows.append((name, *row))
        n, steps, events, t_end, wall, rtf = row
        print(f"{name:24s} {n:6d} {steps:7d} {events:6d} {t_end:9.2f} {wall:9.2f} {rtf:7.3f}", flush=True)
    return rows


if __name__ == "__main__":
    main()
    sys.exit(0)
