"""What sets a bundled model's step count at its RUN settings, and what one evaluation costs (issues 16, 17).

    python benchmarks/step_bounds.py [--models dct_shift clutch_hydraulics ...] [--loose 100]

Per model (default: the models issues 16 and 17 set a real-time factor for):

* the steps at RUN, at RUN with rtol (and atol) `--loose` times larger, and without max_step: when a much
  looser tolerance saves few steps, the steps are set by the method's stability (an explicit method) or by
  max_step, not by accuracy; the share of steps as long as max_step;
* the linearisation's modes (`ac.linearize`) at 30 %, 60 % and 90 % of the run: the two fastest, with the
  state each is largest in and |lambda| times the median step (near 3 for RK45 at its stability limit on the
  real axis; an implicit method steps over fast damped modes), and the two fastest lightly damped ones
  (damping ratio below 0.3) with the median steps per period (about 10 or more: the method resolves that
  oscillation, which at RUN's rtol it must);
* one evaluation's parts: the time of the final function (x', guards, relations) and of each run-time stage
  (a torn loop's matrix or residual) on the work vector of the run's longest kernel segment, in a numba loop
  as the kernels call them (least of 5 x 20 000 calls).

The linearisation is taken in the modes held at the point, with the run's parameters.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import acausal as ac  # noqa: E402
from acausal.cli import simulate_kwargs  # noqa: E402

DEFAULT_MODELS = ["dct_driveline", "dct_shift", "msl.coupled_clutches", "clutch_hydraulics",
                  "synchroniser_actuation", "dct_shift_15dof"]


def steps(cm, t_end, opts):
    res = ac.simulate(cm, t_end, **opts)
    return res, int(res.stats["nsteps"])


def modes_at(cm, res, t):
    """(eigenvalue, frequency [Hz], damping ratio, dominant state) of every mode at time t, fastest first, one
    entry per conjugate pair."""
    lin = ac.linearize(cm, res.at(t), t=t)
    ev, V = np.linalg.eig(np.asarray(lin.A, dtype=float))
    out = []
    for i in np.argsort(-np.abs(ev)):
        lam = ev[i]
        if lam.imag < 0:
            continue                           # the conjugate of a pair: listed once, with lambda.imag > 0
        mag = abs(lam)
        zeta = -lam.real / mag if mag > 0 else 0.0
        out.append((lam, lam.imag / (2 * np.pi), zeta, lin.state_names[int(np.argmax(np.abs(V[:, i])))]))
    return out


def evaluation_parts(cm, t_end, opts):
    """[(part, ns per call)] of one evaluation on the work vector of the run's longest kernel call."""
    from numba import njit
    from acausal.simulate import jit as J
    from acausal.simulate._jit_kernels import call_llvm

    grabbed = []
    kernel = "_bdf_kernel" if opts.get("method") == "BDF" else "_kernel"
    orig = getattr(J.JitSegments, kernel)

    def grab(self, t_span, *a, **k):
        grabbed.append((float(t_span[1]) - float(t_span[0]), self.ev.W.copy()))
        return orig(self, t_span, *a, **k)
    setattr(J.JitSegments, kernel, grab)
    try:
        ac.simulate(cm, t_end, **opts)
    finally:
        setattr(J.JitSegments, kernel, orig)
    if not grabbed:
        return []
    W = max(grabbed, key=lambda g: g[0])[1]

    @njit
    def loop(count, fp, fu, out, W):
        for _ in range(count):
            call_llvm(fp, out, W, fu)

    def cost(f, n_out):
        fp, fu = J._address(f)
        out = np.zeros(max(n_out, 1))
        Wc = W.copy()
        loop(10, fp, fu, out, Wc)
        best = np.inf
        for _ in range(5):
            c0 = time.perf_counter()
            loop(20000, fp, fu, out, Wc)
            best = min(best, (time.perf_counter() - c0) / 20000)
        return best * 1e9

    num = cm.numeric
    parts = [("final function", cost(num.final, num.n_states + num.n_guards + num.n_relations))]
    for s in num.stages:
        k = len(s.slots)
        f = getattr(s, "Ab", None) or s.residual
        parts.append((f"{type(s).__name__} {', '.join(s.names)}", cost(f, k * k + 3 * k)))
    return parts


def report(name, loose):
    mod = importlib.import_module("acausal.models." + name)
    run = simulate_kwargs(mod)
    t_end = run.pop("t_end")
    t0 = run.get("t_start", 0.0)
    cm = ac.compile_model(mod.model())
    res, n_run = steps(cm, t_end, run)
    lo = dict(run, rtol=run.get("rtol", 1e-6) * loose)
    if run.get("atol") is not None:
        lo["atol"] = np.asarray(run["atol"]) * loose
    _, n_loose = steps(cm, t_end, lo)
    ms = run.get("max_step", np.inf)
    dt = np.diff(res.t)
    dt = dt[dt > 0]
    line = f"{name}: {run.get('method', 'RK45')}, rtol {run.get('rtol', 1e-6):g}, max_step {ms:g}: {n_run} steps"
    line += f"; rtol x {loose:g}: {n_loose} steps"
    if np.isfinite(ms):
        _, n_free = steps(cm, t_end, dict(run, max_step=np.inf))
        share = float(np.mean(dt >= ms * (1 - 1e-9))) if dt.size else 0.0
        line += f"; no max_step: {n_free} steps; {100 * share:.0f} % of RUN's steps are max_step long"
    print(line)
    h_med = float(np.median(dt)) if dt.size else float("nan")
    print(f"  median step {h_med:.3g} s")
    for frac in (0.3, 0.6, 0.9):
        t = t0 + frac * (t_end - t0)
        try:
            modes = modes_at(cm, res, t)
        except Exception as exc:            # noqa: BLE001 - reported, the script goes on
            print(f"  t = {t:.3g} s: no linearisation ({type(exc).__name__}: {str(exc).splitlines()[0][:80]})")
            continue
        light = [m for m in modes if m[1] > 0 and m[2] < 0.3]
        text = "; ".join(f"{lam.real:.3g}{lam.imag:+.3g}j ({s}, |lambda| h {abs(lam) * h_med:.2g})"
                         for lam, f, z, s in modes[:2])
        text += " | lightly damped: " + ("; ".join(
            f"{f:.0f} Hz, zeta {z:.2f} ({s}, {1 / (f * h_med):.0f} median steps per period)"
            for lam, f, z, s in light[:2]) or "none")
        print(f"  t = {t:.3g} s: fastest {text}")
    parts = evaluation_parts(cm, t_end, run)
    if parts:
        print("  one evaluation: " + ", ".join(f"{p} {ns:.0f} ns" for p, ns in parts))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="*", default=DEFAULT_MODELS)
    ap.add_argument("--loose", type=float, default=100.0, help="factor on rtol (and atol) of the looser run")
    args = ap.parse_args(argv)
    print(f"acausal {ac.__version__}; {time.strftime('%Y-%m-%d %H:%M:%S')}")
    for name in args.models:
        report(name, args.loose)
    return 0


if __name__ == "__main__":
    sys.exit(main())
