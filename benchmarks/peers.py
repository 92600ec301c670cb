"""Benchmark against peers: acausal vs hand-written CasADi (SX + CVODES) vs hand-written numpy/scipy.

    python benchmarks/peers.py [--sizes 10 100 1000] [--repeat 3] [--quick] [--no-models]

The problems are B1 and B4 of the shared benchmark README, stated once here:

* B1, chain of N inertias: J = 0.01 kg m^2 each, spring-dampers c = 1e4 N m/rad, d = 1 N m s/rad between
  neighbours and from inertia N to ground; inertia 1 driven by tau = 10 sin(2 pi 5 t) N m; everything at
  rest at t = 0; 0 <= t <= 1 s. Error: the larger of max|phi - phi_ref| / max|phi_ref| and
  max|w - w_ref| / max|w_ref| at t = 1 s, the reference being the matrix exponential of the linear system
  augmented with the sine generator (computed here, independent of every tool).
* B4, two inertias with a stick-slip clutch: J1 = 0.01 driven by 4 + 30 sin(2 pi 5 t), w1(0) = 100 rad/s;
  J2 = 0.02, w2(0) = 0, viscous load d = 0.05 to ground; clutch normal force 500 min(t, 1) N, torque capacity
  mu Fn R, R = 0.1 m, mu = 0.30 sliding, 0.35 static. Reference (README): final w1 = w2 = 70.178203 rad/s,
  mode changes at 0.58725, 0.61077, 0.74183, 0.79075, 0.81722, 0.92744 s.

acausal rows: "acausal" is method="compiled" (B1: CVODES with Adams-Moulton formulas; B4: the event loop
with the lean RK45 segments, CVODES does not apply), "acausal_cvodes" method="CVODES" (BDF, as the
hand-written CasADi peer), "acausal_rk45" the default method="RK45" (the event loop, segments by
`acausal.simulate.segment.solve_segment`), "acausal_solve_ivp" the same event loop on `solve_ivp` itself
(the class scipy.integrate.RK45), "acausal_bdf" (--with-bdf) acausal's Python BDF.

rtol = 1e-6, atol = 1e-8 everywhere they can be set. Every figure is the median of `--repeat` fresh
processes (this script runs itself with --child): build = import of the tool + model construction +
compilation (acausal: `compile_model` with a fresh cache directory; CasADi: the SX graph and the CVODES
integrator), sim = the first integration in the process ("sim1"; for acausal it includes building the
CasADi graph of the compiled path) and a second one ("sim2", warm); B4 also "best", the least wall time of
`BEST_OF` further warm calls in the process (the figure least disturbed by other jobs on the machine).
Ratios are acausal / CasADi (B1) and acausal / numpy (B4). At the end the real-time factor (simulated time /
warm wall time) of every bundled model (`acausal.models.*` RUN settings) with the default method and with
method="compiled": of the second call in the process, and the median and the best of up to `BEST_OF` further
warm calls (as many as fit in about 2 s).

``--quick``: one process per figure, N = 10 and 100 only, B4, no bundled models. ``--model-repeat``:
processes per bundled-model figure (default 1). ``--only NAME ...``: the bundled models to time. The full
run takes about 10 min on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

RTOL, ATOL = 1e-6, 1e-8
J, C, D, AMP, FREQ = 0.01, 1e4, 1.0, 10.0, 5.0
B4_W_END = 70.178203
B4_SWITCHES = (0.58725, 0.61077, 0.74183, 0.79075, 0.81722, 0.92744)
BEST_OF = 10            # warm calls per process for the "best" figures (B4, bundled models)


# -- B1 -----------------------------------------------------------------------------------------------

def chain_exact(N: int) -> np.ndarray:
    """[phi_1..phi_N, w_1..w_N] at t = 1 s: matrix exponential of the chain augmented with the sine
    generator s' = om c, c' = -om s (s(0) = 0, c(0) = 1), so tau = AMP s."""
    from scipy.linalg import expm
    n = 2 * N
    A = np.zeros((n + 2, n + 2))
    for k in range(N):
        A[k, N + k] = 1.0
    for k in range(N):                        # spring-damper k: from inertia k to k + 1 (ground for the last)
        pair = [(k, 1.0)] + ([(k + 1, -1.0)] if k + 1 < N else [])
        for row, sr in pair:                  # torque -(c (phi_k - phi_k+1) + d (w_k - w_k+1)) on k, + on k + 1
            for col, sc in pair:
                A[N + row, col] -= sr * sc * C / J
                A[N + row, N + col] -= sr * sc * D / J
    om = 2 * math.pi * FREQ
    A[N + 0, n] = AMP / J
    A[n, n + 1] = om
    A[n + 1, n] = -om
    y0 = np.zeros(n + 2)
    y0[n + 1] = 1.0
    return (expm(A) @ y0)[:n]


def chain_error(y: np.ndarray, ref: np.ndarray) -> float:
    N = len(ref) // 2
    return max(float(np.max(np.abs(y[:N] - ref[:N])) / np.max(np.abs(ref[:N]))),
               float(np.max(np.abs(y[N:] - ref[N:])) / np.max(np.abs(ref[N:]))))


def b1_acausal(N, method):
    t0 = time.perf_counter()
    import acausal as ac
    from acausal.library.rotational import Fixed, Inertia, SpringDamper, Torque
    m = ac.Model(f"chain{N}")
    src = m.add(Torque("src", tau=AMP * ac.sin(2 * ac.pi * FREQ * ac.t)))
    js = [m.add(Inertia(f"j{k}", J=J)) for k in range(1, N + 1)]
    sds = [m.add(SpringDamper(f"sd{k}", c=C, d=D)) for k in range(1, N + 1)]
    ground = m.add(Fixed("ground"))
    m.connect(src.flange, js[0].flange_a)
    for k in range(N):
        m.connect(js[k].flange_b, sds[k].flange_a)
        m.connect(sds[k].flange_b, js[k + 1].flange_a if k + 1 < N else ground.flange)
    with tempfile.TemporaryDirectory() as tmp:
        cm = ac.compile_model(m, cache=True, cache_dir=tmp)
        build = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = ac.simulate(cm, 1.0, rtol=RTOL, atol=ATOL, method=method, t_eval=[0.0, 1.0])
    sim1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = ac.simulate(cm, 1.0, rtol=RTOL, atol=ATOL, method=method, t_eval=[0.0, 1.0])
    sim2 = time.perf_counter() - t0
    y = np.array([res[f"j{k}.phi"][-1] for k in range(1, N + 1)] + [res[f"j{k}.w"][-1] for k in range(1, N + 1)])
    return {"build": build, "sim1": sim1, "sim2": sim2, "y": y.tolist(), "steps": res.stats["nsteps"],
            "method": res.stats["method"]}


def b1_casadi(N):
    """Hand-written: absolute angles and speeds, vectorised SX, CVODES with its defaults for the Jacobian."""
    t0 = time.perf_counter()
    import casadi as ca
    phi, w, t = ca.SX.sym("phi", N), ca.SX.sym("w", N), ca.SX.sym("t")
    phi_next = ca.vertcat(phi[1:], 0)
    w_next = ca.vertcat(w[1:], 0)
    tau = C * (phi - phi_next) + D * (w - w_next)          # spring-damper k, acting on k (-) and k+1 (+)
    tau_prev = ca.vertcat(0, tau[:-1])
    drive = ca.vertcat(AMP * ca.sin(2 * math.pi * FREQ * t), ca.SX.zeros(N - 1))
    dw = (drive + tau_prev - tau) / J
    F = ca.integrator("chain", "cvodes", {"x": ca.vertcat(phi, w), "t": t, "ode": ca.vertcat(w, dw)}, 0.0, 1.0,
                      {"reltol": RTOL, "abstol": ATOL, "max_num_steps": 10 ** 7})
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = F(x0=np.zeros(2 * N))
    sim1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = F(x0=np.zeros(2 * N))
    sim2 = time.perf_counter() - t0
    return {"build": build, "sim1": sim1, "sim2": sim2, "y": np.asarray(out["xf"]).ravel().tolist(),
            "steps": int(F.stats()["nsteps"])}


def _chain_numpy_rhs(N):
    def f(t, y):
        phi, w = y[:N], y[N:]
        phi_n = np.append(phi[1:], 0.0)
        w_n = np.append(w[1:], 0.0)
        tau = C * (phi - phi_n) + D * (w - w_n)
        dw = -tau
        dw[1:] += tau[:-1]
        dw[0] += AMP * math.sin(2 * math.pi * FREQ * t)
        return np.concatenate([w, dw / J])
    return f


def b1_numpy(N):
    t0 = time.perf_counter()
    from scipy.integrate import solve_ivp
    f = _chain_numpy_rhs(N)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, 1.0), np.zeros(2 * N), method="RK45", rtol=RTOL, atol=ATOL)
    sim1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, 1.0), np.zeros(2 * N), method="RK45", rtol=RTOL, atol=ATOL)
    sim2 = time.perf_counter() - t0
    return {"build": build, "sim1": sim1, "sim2": sim2, "y": sol.y[:, -1].tolist(), "steps": len(sol.t) - 1}


# -- B4 -----------------------------------------------------------------------------------------------

def b4_acausal(method):
    t0 = time.perf_counter()
    import acausal as ac
    from acausal.library.rotational import Clutch, Damper, Fixed, Inertia, Torque
    m = ac.Model("stick_slip")
    src = m.add(Torque("src", tau=4.0 + 30.0 * ac.sin(2 * ac.pi * 5.0 * ac.t)))
    j1, j2 = m.add(Inertia("j1", J=0.01)), m.add(Inertia("j2", J=0.02))
    clutch = m.add(Clutch("clutch", mu_pos=((0.0, 0.30),), peak=0.35 / 0.30, cgeo=0.1, fn_max=500.0,
                          f_normalized=ac.Min(ac.t / 1.0, 1.0)))
    load, fixed = m.add(Damper("load", d=0.05)), m.add(Fixed("fixed"))
    m.connect(src.flange, j1.flange_a)
    m.connect(j1.flange_b, clutch.flange_a)
    m.connect(clutch.flange_b, j2.flange_a)
    m.connect(j2.flange_b, load.flange_a)
    m.connect(load.flange_b, fixed.flange)
    with tempfile.TemporaryDirectory() as tmp:
        cm = ac.compile_model(m, cache=True, cache_dir=tmp)
        build = time.perf_counter() - t0
    x0 = {"j1.w": 100.0, "j2.w": 0.0}
    kw = dict(x0=x0, rtol=RTOL, atol=ATOL, method=method)
    t0 = time.perf_counter()
    res = ac.simulate(cm, 1.0, **kw)
    sim1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = ac.simulate(cm, 1.0, **kw)
    sim2 = time.perf_counter() - t0
    best = _best_of(lambda: ac.simulate(cm, 1.0, **kw))
    switches = sorted({round(float(e.t), 9) for e in res.events if e.component == "clutch" and e.t > 0})
    return {"build": build, "sim1": sim1, "sim2": sim2, "best": best, "w1": float(res["j1.w"][-1]),
            "w2": float(res["j2.w"][-1]),
            "switches": switches, "method": res.stats["method"] if method is not _scipy_rk45() else "solve_ivp RK45"}


def _b4_numpy_run():
    """Hand-written stick-slip: slipping (w1 != w2, torque -sign(w1 - w2) mu_s Fn R) or stuck (one body,
    clutch torque from the joint acceleration, breaks loose when it exceeds mu_0 Fn R)."""
    from scipy.integrate import solve_ivp
    J1, J2, d, R, mu, mu0 = 0.01, 0.02, 0.05, 0.1, 0.30, 0.35

    def tau(t):
        return 4.0 + 30.0 * math.sin(2 * math.pi * 5.0 * t)

    def fn(t):
        return 500.0 * min(t, 1.0)

    def slip(sgn):
        def f(t, y):
            tc = sgn * mu * fn(t) * R
            return [(tau(t) - tc) / J1, (tc - d * y[1]) / J2]

        def stick(t, y):
            return y[0] - y[1]
        stick.terminal, stick.direction = True, -sgn
        return f, [stick]

    def stuck_f(t, y):
        a = (tau(t) - d * y[0]) / (J1 + J2)
        return [a, a]

    def stuck_torque(t, y):                  # clutch torque needed to keep both together
        a = (tau(t) - d * y[0]) / (J1 + J2)
        return tau(t) - J1 * a

    def breakaway_pos(t, y):
        return stuck_torque(t, y) - mu0 * fn(t) * R

    def breakaway_neg(t, y):
        return stuck_torque(t, y) + mu0 * fn(t) * R
    breakaway_pos.terminal = breakaway_neg.terminal = True
    breakaway_pos.direction, breakaway_neg.direction = 1, -1

    t, y, mode, switches = 0.0, [100.0, 0.0], 1, []
    while t < 1.0:
        if mode == 0:
            sol = solve_ivp(stuck_f, (t, 1.0), y, method="RK45", rtol=RTOL, atol=ATOL,
                            events=[breakaway_pos, breakaway_neg])
        else:
            f, ev = slip(mode)
            sol = solve_ivp(f, (t, 1.0), y, method="RK45", rtol=RTOL, atol=ATOL, events=ev)
        t, y = float(sol.t[-1]), list(sol.y[:, -1])
        if sol.status != 1:
            break
        switches.append(t)
        if mode == 0:
            mode = 1 if len(sol.t_events[0]) else -1
        else:                                # speeds equal: stick, unless static friction cannot hold them
            y = [y[0], y[0]]
            need, cap = stuck_torque(t, y), mu0 * fn(t) * R
            mode = 0 if abs(need) <= cap else (1 if need > 0 else -1)
    return y, switches


def b4_numpy():
    t0 = time.perf_counter()
    import scipy.integrate  # noqa: F401
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    y, switches = _b4_numpy_run()
    sim1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    y, switches = _b4_numpy_run()
    sim2 = time.perf_counter() - t0
    best = _best_of(_b4_numpy_run)
    return {"build": build, "sim1": sim1, "sim2": sim2, "best": best, "w1": y[0], "w2": y[1], "switches": switches}


def _walls(run, k):
    """The wall times of `k` warm calls of run()."""
    out = []
    for _ in range(k):
        t0 = time.perf_counter()
        run()
        out.append(time.perf_counter() - t0)
    return out


def _best_of(run, k=None):
    """The least wall time of `k` further warm calls of run() (default `BEST_OF`): the figure least disturbed by
    whatever else the machine is doing."""
    best = math.inf
    for _ in range(BEST_OF if k is None else k):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best


# -- bundled models -------------------------------------------------------------------------------------

def bundled_models():
    """(short name, module name) of every bundled model with a `model()` and RUN settings."""
    import importlib
    import pkgutil
    import acausal.models as models
    out = []
    for info in pkgutil.walk_packages(models.__path__, "acausal.models."):
        if info.ispkg or ".params" in info.name:
            continue
        mod = importlib.import_module(info.name)
        if hasattr(mod, "model") and hasattr(mod, "RUN"):
            out.append((info.name.split(".", 2)[-1], info.name))
    return out


def model_rtf(modname, method):
    """Real-time factor of one bundled model with its RUN settings (second call of the process)."""
    import importlib
    import acausal as ac
    from acausal.cli import simulate_kwargs
    from acausal.simulate.compiled import applicability
    mod = importlib.import_module(modname)
    cm = ac.compile_model(mod.model())
    if method == "compiled" and applicability(cm) is not None:       # it would time the fallback again
        return {"rtf": float("nan"), "wall": float("nan"), "method": "-", "fallback": applicability(cm)}
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    if method is not None:
        opts["method"] = method
    ac.simulate(cm, t_end, **opts)
    t0 = time.perf_counter()
    res = ac.simulate(cm, t_end, **opts)
    wall = time.perf_counter() - t0
    span = t_end - opts.get("t_start", 0.0)
    walls = _walls(lambda: ac.simulate(cm, t_end, **opts), max(1, min(BEST_OF, int(2.0 / max(wall, 1e-3)))))
    return {"rtf": span / wall, "wall": wall, "rtf_best": span / min(min(walls), wall),
            "rtf_median": span / float(np.median(walls)), "warm_calls": len(walls), "method": res.stats["method"],
            "fallback": res.stats.get("compiled_fallback")}


# -- driver -----------------------------------------------------------------------------------------------

def _scipy_rk45():
    from scipy.integrate import RK45
    return RK45                            # the class: acausal's event loop on solve_ivp itself


def child(argv):
    kind = argv[0]
    if kind == "b1":
        tool, N = argv[1], int(argv[2])
        out = {"acausal": lambda: b1_acausal(N, "compiled"), "acausal_cvodes": lambda: b1_acausal(N, "CVODES"),
               "acausal_rk45": lambda: b1_acausal(N, "RK45"), "acausal_bdf": lambda: b1_acausal(N, "BDF"),
               "casadi": lambda: b1_casadi(N), "numpy": lambda: b1_numpy(N)}[tool]()
    elif kind == "b4":
        tool = argv[1]
        out = {"acausal": lambda: b4_acausal("compiled"), "acausal_rk45": lambda: b4_acausal("RK45"),
               "acausal_solve_ivp": lambda: b4_acausal(_scipy_rk45()), "numpy": b4_numpy}[tool]()
    else:
        out = model_rtf(argv[1], None if argv[2] == "default" else argv[2])
    print("RESULT " + json.dumps(out))


def run_child(args, timeout=1200):
    p = subprocess.run([sys.executable, __file__, "--child", *map(str, args)], capture_output=True, text=True,
                       timeout=timeout, cwd=ROOT)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{args}: {p.stderr[-2000:]}")


def median_of(args, repeat):
    runs = [run_child(args) for _ in range(repeat)]
    keys = ("build", "sim1", "sim2", "best", "rtf", "wall", "rtf_best")
    med = {k: statistics.median([r[k] for r in runs])
           for k in keys if k in runs[0]}
    return {**runs[-1], **med}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        return child(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-models", action="store_true", help="skip the real-time factors of the bundled models")
    ap.add_argument("--no-b4", action="store_true")
    ap.add_argument("--no-b1", action="store_true")
    ap.add_argument("--with-bdf", action="store_true", help="also time acausal's Python path (method='BDF') on B1")
    ap.add_argument("--model-repeat", type=int, default=1, help="processes per bundled-model figure")
    ap.add_argument("--only", nargs="+", default=None, help="bundled models to time (short names), default all")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([10, 100] if args.quick else [10, 100, 1000])
    repeat = 1 if args.quick else args.repeat
    log = lambda msg: print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)  # noqa: E731
    import casadi
    import scipy
    print(f"peers: rtol {RTOL:g}, atol {ATOL:g}, median of {repeat} fresh processes per figure; "
          f"casadi {casadi.__version__}, scipy {scipy.__version__}, numpy {np.__version__}, "
          f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs)")
    if not args.no_b1:
        print("\nB1 chain: build / sim1 (first call) / sim2 (warm) [s], error vs matrix exponential, steps")
    tools = ["acausal", "acausal_cvodes", "acausal_rk45", "casadi", "numpy"]
    tools += ["acausal_bdf"] if args.with_bdf else []
    results = {"b1": {}, "b4": {}, "models": {}}
    for N in ([] if args.no_b1 else sizes):
        ref = chain_exact(N)
        rows = {}
        for tool in tools:
            log(f"B1 N = {N}: {tool}")
            r = median_of(["b1", tool, N], repeat)
            r["err"] = chain_error(np.array(r["y"]), ref)
            rows[tool] = r
            results["b1"].setdefault(N, {})[tool] = r
            print(f"  N = {N:5d} {tool:12s} {r['build']:8.3f} / {r['sim1']:8.4f} / {r['sim2']:8.4f}   "
                  f"err {r['err']:.2e}   steps {r['steps']}" + (f"   ({r['method']})" if "method" in r else ""))
        c = rows["casadi"]
        for tool in ("acausal", "acausal_cvodes", "acausal_rk45"):
            a = rows[tool]
            print(f"  N = {N:5d} ratio {tool}/CasADi: build {a['build'] / c['build']:.1f}x, sim1 "
                  f"{a['sim1'] / c['sim1']:.2f}x, sim2 {a['sim2'] / c['sim2']:.2f}x; error "
                  f"{a['err']:.2e} vs {c['err']:.2e} ({'no worse' if a['err'] <= c['err'] else 'WORSE'})")
    if not args.no_b4:
        print(f"\nB4 stick-slip clutch: build / sim1 / sim2 [s], final w1, w2 (reference {B4_W_END}), switch times")
        rows = {}
        for tool in ("acausal", "acausal_rk45", "acausal_solve_ivp", "numpy"):
            log(f"B4: {tool}")
            r = median_of(["b4", tool], repeat)
            rows[tool] = r
            results["b4"][tool] = r
            dev = max((abs(a - b) for a, b in zip(r["switches"], B4_SWITCHES)), default=float("nan"))
            print(f"  {tool:12s} {r['build']:8.3f} / {r['sim1']:8.4f} / {r['sim2']:8.4f} (best {r['best']:.4f})   w1 {r['w1']:.6f} "
                  f"w2 {r['w2']:.6f} (rel. err {abs(r['w1'] - B4_W_END) / B4_W_END:.1e})   {len(r['switches'])} "
                  f"switches, max |t - t_ref| {dev:.1e} s" + (f"   ({r['method']})" if "method" in r else ""))
        print(f"  ratio acausal/numpy best of {BEST_OF} warm calls: {rows['acausal']['best'] / rows['numpy']['best']:.2f}x, "
              f"default {rows['acausal_rk45']['best'] / rows['numpy']['best']:.2f}x")
        print(f"  ratio acausal/numpy sim2: {rows['acausal']['sim2'] / rows['numpy']['sim2']:.2f}x "
              f"(target 1/3); default (RK45, lean segments) / numpy "
              f"{rows['acausal_rk45']['sim2'] / rows['numpy']['sim2']:.2f}x; lean / solve_ivp event loop "
              f"{rows['acausal_rk45']['sim2'] / rows['acausal_solve_ivp']['sim2']:.2f}x")
    if not args.no_models and not args.quick:
        print(f"\nReal-time factor of the bundled models (simulated time / warm wall time of the second run in a "
              f"process, median of {args.model_repeat} processes)")
        for short, modname in bundled_models():
            if args.only and short not in args.only:
                continue
            for method in ("default", "compiled"):
                log(f"model {short}: {method}")
                try:
                    r = median_of(["model", modname, method], args.model_repeat)
                    results["models"][(short, method)] = r
                except Exception as exc:         # noqa: BLE001 - reported, the run goes on
                    print(f"  {short:36s} {method:9s} failed: {str(exc).splitlines()[-1][:100]}")
                    continue
                if math.isnan(r["rtf"]):
                    print(f"  {short:36s} {method:9s}          -   (does not apply: {r['fallback']})")
                    continue
                print(f"  {short:36s} {method:9s} {r['rtf']:10.3g}x   (wall {r['wall']:.4f} s, {r['method']}; "
                      f"{r['warm_calls']} further warm calls: median {r['rtf_median']:.3g}x, "
                      f"best {r['rtf_best']:.3g}x)")
    return results


if __name__ == "__main__":
    main()
