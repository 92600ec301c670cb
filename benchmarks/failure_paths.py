"""How long the failure paths take: the speed claims that used to be wall-clock assertions in the tests.

    python benchmarks/failure_paths.py [--repeat 3]

Each case must end with the error it is built for; the script reports the wall time (best of N, compile
excluded) against the limit the test once asserted, with PASS/MISS. The tests themselves only guard
against a hang (tests/conftest.py `hang_guard`, 120 s), because a shared machine makes any tighter wall-clock
limit flaky. The cases:

* `chattering` (tests/core/test_hybrid.py, Flicker): two transitions that undo each other; ChatteringError.
* `zeno` (BouncingStop, e = 0.5): impacts accumulating at 1.3546 s; ChatteringError.
* `relay` (Relay): a relation on a speed that is zero on both sides at t = 1 s; ChatteringError.
* `bdf_blowup` (tests/core/test_bdf.py): y' = y^2, y(0) = 1 with acausal's BDF; status -1 before t = 1.
* `bdf_nan_start`: a right-hand side that is NaN at t0; ValueError.
* `coupled_clutches_baseline` (tests/reference/test_baselines.py): the hand-written CoupledClutches at
  rtol 1e-6 (not a failure path; its old limit was 2 s).
* `rk45_stalled`, `rk45_stalled_python` (tests/core/test_errors.py, session 11): an inertia on a damper of
  1e28 N*m*s/rad on RK45, compiled kernel and Python loop (ACAUSAL_JIT=0); SimulationError once the segment's
  100 000 steps project to more than 1e9 (`segment.stalled`). No test ever asserted a limit; 10 s is the
  budget set for them. The script prints the error's first line.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import acausal as ac  # noqa: E402
from acausal.simulate.bdf import BDF  # noqa: E402
from acausal.library.rotational import Inertia  # noqa: E402
from benchmarks.baselines.coupled_clutches import simulate_coupled_clutches  # noqa: E402


def _test_module(name):
    spec = importlib.util.spec_from_file_location("_" + name, ROOT / "tests" / "core" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _one_body_with(component):
    m = ac.Model(component.name)
    j = m.add(Inertia("j", J=1.0))
    c = m.add(component)
    m.connect(j.flange_b, c.flange)
    return ac.compile_model(m)


def cases():
    """name -> (limit [s] once asserted in a test, prepared callable that must raise/return as expected)."""
    th = _test_module("test_hybrid")
    flicker = _one_body_with(th.Flicker("flicker"))
    relay = _one_body_with(th.Relay("relay"))
    zeno = th._bouncing(0.5)

    def expect(exc_type, fn):
        def run():
            try:
                fn()
            except exc_type:
                return
            raise AssertionError(f"expected {exc_type.__name__}")
        return run

    stiff = _test_module("test_errors").stiff_damped_model()

    def stalled(jit):
        def run():
            old = os.environ.get("ACAUSAL_JIT")
            os.environ["ACAUSAL_JIT"] = jit
            try:
                ac.simulate(stiff, 1.0, x0={"j.w": 1.0})
            except ac.SimulationError as exc:
                run.message = str(exc).splitlines()[0]
                return
            finally:
                if old is None:
                    os.environ.pop("ACAUSAL_JIT")
                else:
                    os.environ["ACAUSAL_JIT"] = old
            raise AssertionError("expected SimulationError")
        return run

    def blowup():
        sol = solve_ivp(lambda t, y: y * y, (0.0, 2.0), [1.0], method=BDF)
        assert sol.status == -1 and sol.t[-1] < 1.0

    return {
        "chattering": (10.0, expect(ac.ChatteringError, lambda: ac.simulate(flicker, 1.0))),
        "zeno": (20.0, expect(ac.ChatteringError, lambda: ac.simulate(
            zeno, 3.0, x0={"j.phi": 1.0, "j.w": 0.0}, rtol=1e-10, atol=1e-12))),
        "relay": (10.0, expect(ac.ChatteringError, lambda: ac.simulate(relay, 2.0, x0={"j.w": 1.0}))),
        "bdf_blowup": (5.0, blowup),
        "bdf_nan_start": (5.0, expect(ValueError, lambda: solve_ivp(
            lambda t, y: [np.nan, -y[1]], (0, 1), [1.0, 1.0], method=BDF))),
        "coupled_clutches_baseline": (2.0, lambda: simulate_coupled_clutches(rtol=1e-6)),
        "rk45_stalled": (10.0, stalled("1")),
        "rk45_stalled_python": (10.0, stalled("0")),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=None)
    a = ap.parse_args(argv)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'case':<28} {'best [s]':>9} {'limit [s]':>10}  status")
    for name, (limit, fn) in cases().items():
        if a.only and name not in a.only:
            continue
        best = float("inf")
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        print(f"{name:<28} {best:>9.3f} {limit:>10.1f}  {'PASS' if best < limit else 'MISS'}"
              + (f"  ({fn.message})" if hasattr(fn, "message") else ""))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
