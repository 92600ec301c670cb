"""The compiled integration path (method="CVODES" / "compiled": CVODES through CasADi) and the linear-cost
initial values, checked against closed forms: the matrix exponential of a chain, the damped free vibration
(and its energy balance), a torque step on a damped inertia; and against the Python path for the fallback.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

import acausal as ac
from acausal.library.rotational import (Clutch, Damper, Fixed, Inertia, SpringDamper, Torque, TorqueStep)
from acausal.simulate.initial import _state_dependencies

pytest.importorskip("casadi")

J, C, D = 0.01, 1e4, 1.0
AMP, OM = 10.0, 2 * math.pi * 5.0


def chain(N):
    m = ac.Model(f"chain{N}")
    src = m.add(Torque("src", tau=AMP * ac.sin(OM * ac.t)))
    js = [m.add(Inertia(f"j{k}", J=J)) for k in range(1, N + 1)]
    sds = [m.add(SpringDamper(f"sd{k}", c=C, d=D)) for k in range(1, N + 1)]
    ground = m.add(Fixed("ground"))
    m.connect(src.flange, js[0].flange_a)
    for k in range(N):
        m.connect(js[k].flange_b, sds[k].flange_a)
        m.connect(sds[k].flange_b, js[k + 1].flange_a if k + 1 < N else ground.flange)
    return ac.compile_model(m)


def chain_exact(N, t, cs=None):
    """[phi_1..phi_N, w_1..w_N](t) from rest: matrix exponential with the sine generator appended."""
    cs = [C] * N if cs is None else cs
    n = 2 * N
    A = np.zeros((n + 2, n + 2))
    for k in range(N):
        A[k, N + k] = 1.0
        pair = [(k, 1.0)] + ([(k + 1, -1.0)] if k + 1 < N else [])
        for row, sr in pair:
            for col, sc in pair:
                A[N + row, col] -= sr * sc * cs[k] / J
                A[N + row, N + col] -= sr * sc * D / J
    A[N, n] = AMP / J
    A[n, n + 1], A[n + 1, n] = OM, -OM
    y0 = np.zeros(n + 2)
    y0[n + 1] = 1.0
    return (expm(A * t) @ y0)[:n]


def chain_error(res, N, exact):
    phi = np.array([res[f"j{k}.phi"][-1] for k in range(1, N + 1)])
    w = np.array([res[f"j{k}.w"][-1] for k in range(1, N + 1)])
    return max(np.max(np.abs(phi - exact[:N])) / np.max(np.abs(exact[:N])),
               np.max(np.abs(w - exact[N:])) / np.max(np.abs(exact[N:])))


@pytest.fixture(scope="module")
def chain4():
    return chain(4)


def test_cvodes_chain_matches_matrix_exponential(chain4):
    res = ac.simulate(chain4, 0.3, method="CVODES", rtol=1e-10, atol=1e-12, n_points=31)
    assert res.stats["method"] == "CVODES" and res.stats["nsteps"] > 100
    assert res.t[0] == 0.0 and res.t[-1] == 0.3 and len(res.t) == 31
    assert chain_error(res, 4, chain_exact(4, 0.3)) < 1e-6
    # at an intermediate output time too
    k = 15
    ex = chain_exact(4, res.t[k])
    assert abs(res["j2.w"][k] - ex[4 + 1]) < 1e-6 * np.max(np.abs(ex[4:]))


def test_parameter_change_does_not_rebuild_and_is_exact(chain4):
    ac.simulate(chain4, 0.2, method="CVODES", rtol=1e-9, atol=1e-11, t_eval=[0.0, 0.2])
    graph = chain4._memo["casadi"]["system"]
    n_int = len(chain4._memo["casadi"]["integrators"])
    cs = [C, 2.5e4, C, 5e3]
    res = ac.simulate(chain4, 0.2, method="CVODES", rtol=1e-9, atol=1e-11, t_eval=[0.0, 0.2],
                      params={"sd2.c": cs[1], "sd4.c": cs[3]})
    assert chain4._memo["casadi"]["system"] is graph
    assert len(chain4._memo["casadi"]["integrators"]) == n_int          # same options and grid: same integrator
    assert chain_error(res, 4, chain_exact(4, 0.2, cs)) < 1e-6
    assert chain_error(res, 4, chain_exact(4, 0.2)) > 1e-2           # the change mattered


def test_compiled_model_still_pickles_after_a_compiled_run(chain4):
    """A sweep sends the compiled model to worker processes: the CasADi graph stays behind and is rebuilt."""
    import pickle
    ref = ac.simulate(chain4, 0.05, method="CVODES", t_eval=[0.0, 0.05])
    assert "system" in chain4._memo["casadi"]
    clone = pickle.loads(pickle.dumps(chain4))
    assert "system" not in clone._memo["casadi"]
    again = ac.simulate(clone, 0.05, method="CVODES", t_eval=[0.0, 0.05])
    assert np.array_equal(again.x, ref.x)


def test_one_atol_per_state_is_honoured(chain4):
    """CasADi takes one scalar atol: the states are scaled so that each gets its own. With the angles tight
    and the speeds loose the answer is close to the closed form (as with all tight) in fewer steps (than all
    tight), while all loose is far off: neither the smallest nor the largest entry alone was used."""
    is_phi = np.array([n.endswith("phi_rel") for n in chain4.state_names])
    exact = chain_exact(4, 0.2)

    def run(atol):
        return ac.simulate(chain4, 0.2, method="CVODES", rtol=1e-10, atol=atol, t_eval=[0.0, 0.2])
    mixed, tight, loose = run(np.where(is_phi, 1e-15, 1e-4)), run(1e-15), run(1e-4)
    assert chain_error(mixed, 4, exact) < 1e-5 and chain_error(tight, 4, exact) < 1e-6
    assert chain_error(loose, 4, exact) > 1e-2
    assert mixed.stats["nsteps"] < 0.8 * tight.stats["nsteps"]


def oscillator():
    m = ac.Model("osc")
    j, sd, g = m.add(Inertia("j", J=0.5)), m.add(SpringDamper("sd", c=200.0, d=1.5)), m.add(Fixed("g"))
    m.connect(j.flange_b, sd.flange_a)
    m.connect(sd.flange_b, g.flange)
    return ac.compile_model(m)


def test_damped_free_vibration_closed_form_and_energy_balance():
    cm = oscillator()
    res = ac.simulate(cm, 2.0, method="CVODES", x0={"j.w": 1.0, "j.phi": 0.0}, rtol=1e-10, atol=1e-12,
                      n_points=4001)
    Jv, c, d = 0.5, 200.0, 1.5
    delta = d / (2 * Jv)
    wd = math.sqrt(c / Jv - delta ** 2)
    t = res.t
    w_exact = np.exp(-delta * t) * (np.cos(wd * t) - delta / wd * np.sin(wd * t))
    phi_exact = np.exp(-delta * t) * np.sin(wd * t) / wd
    assert np.max(np.abs(res["j.w"] - w_exact)) < 1e-7
    assert np.max(np.abs(res["j.phi"] - phi_exact)) < 1e-8
    # energy: initial kinetic = final kinetic + final elastic + dissipated (loss_power integrated)
    e0 = 0.5 * Jv * 1.0 ** 2
    e1 = 0.5 * Jv * res["j.w"][-1] ** 2 + 0.5 * c * res["j.phi"][-1] ** 2
    lost = np.trapezoid(res["sd.loss_power"], t) if hasattr(np, "trapezoid") else np.trapz(res["sd.loss_power"], t)
    assert abs(e0 - e1 - lost) < 1e-5 * e0


def test_time_event_is_an_integration_boundary():
    m = ac.Model("step_on_damped_inertia")
    src = m.add(TorqueStep("src", step_torque=2.0, offset_torque=0.0, start_time=0.3))
    j, dmp, g = m.add(Inertia("j", J=0.1)), m.add(Damper("dmp", d=0.4)), m.add(Fixed("g"))
    m.connect(src.flange, j.flange_a)
    m.connect(j.flange_b, dmp.flange_a)
    m.connect(dmp.flange_b, g.flange)
    cm = ac.compile_model(m)
    res = ac.simulate(cm, 1.0, method="compiled", x0={"j.w": 0.0}, rtol=1e-10, atol=1e-12, n_points=101)
    assert res.stats["method"] == "CVODES" and res.stats["n_segments"] == 2
    t = res.t
    w_exact = np.where(t > 0.3, 2.0 / 0.4 * (1 - np.exp(-0.4 * (t - 0.3) / 0.1)), 0.0)
    assert np.max(np.abs(res["j.w"] - w_exact)) < 1e-8
    assert np.all(res["j.w"][t <= 0.3] == 0.0)
    # without t_eval the event instant is a row before and a row after the step, as on the Python path,
    # also when the evenly spaced output points miss it (start_time = 0.3 + 1e-13)
    src_t0 = 0.3 + 1e-13
    res = ac.simulate(cm, 1.0, method="compiled", x0={"j.w": 0.0}, params={"src.start_time": src_t0},
                      rtol=1e-10, atol=1e-12)
    hits = np.nonzero(res.t == src_t0)[0]
    assert len(hits) == 2 and hits[1] == hits[0] + 1
    assert res["src.tau"][hits[0]] == 0.0 and res["src.tau"][hits[1]] == 2.0
    assert res.stats["method"] == "CVODES"


def stick_slip():
    m = ac.Model("stick_slip")
    src = m.add(Torque("src", tau=4.0 + 30.0 * ac.sin(2 * ac.pi * 5.0 * ac.t)))
    j1, j2 = m.add(Inertia("j1", J=0.01)), m.add(Inertia("j2", J=0.02))
    clutch = m.add(Clutch("clutch", mu_pos=((0.0, 0.30),), peak=0.35 / 0.30, cgeo=0.1, fn_max=500.0,
                          f_normalized=ac.Min(ac.t, 1.0)))
    load, fixed = m.add(Damper("load", d=0.05)), m.add(Fixed("fixed"))
    m.connect(src.flange, j1.flange_a)
    m.connect(j1.flange_b, clutch.flange_a)
    m.connect(clutch.flange_b, j2.flange_a)
    m.connect(j2.flange_b, load.flange_a)
    m.connect(load.flange_b, fixed.flange)
    return ac.compile_model(m)


def test_hybrid_model_falls_back_to_the_python_path_with_the_same_answer():
    """B4 of the shared benchmarks: six mode changes (reference instants from solve_ivp/DOP853 at rtol 1e-11)."""
    cm = stick_slip()
    kw = dict(x0={"j1.w": 100.0, "j2.w": 0.0}, rtol=1e-8, atol=1e-10)
    res = ac.simulate(cm, 1.0, method="compiled", **kw)
    assert res.stats["method"] == "RK45" and "modes" in res.stats["compiled_fallback"]
    py = ac.simulate(cm, 1.0, method="RK45", **kw)
    assert np.array_equal(res.t, py.t) and np.array_equal(res.x, py.x)
    switches = sorted({e.t for e in res.events if e.component == "clutch" and e.t > 0})
    ref = (0.58725, 0.61077, 0.74183, 0.79075, 0.81722, 0.92744)
    assert len(switches) == 6 and max(abs(a - b) for a, b in zip(switches, ref)) < 1e-5
    assert res["j1.w"][-1] == pytest.approx(70.178203, abs=2e-4)
    with pytest.raises(ac.ModelError, match=r"method='CVODES' cannot integrate model 'stick_slip'.*modes"):
        ac.simulate(cm, 1.0, method="CVODES", **kw)


def test_bad_method_name_lists_the_compiled_methods(chain4):
    with pytest.raises(ac.ModelError, match=r"CVODES, compiled"):
        ac.simulate(chain4, 0.1, method="cvode")


def test_initial_value_targets_move_only_the_states_they_depend_on():
    cm = chain(3)
    # MSL state selection: the spring-dampers' phi_rel/w_rel are the states; j3 is tied to ground by sd3
    assert _state_dependencies(cm, ["j3.w"]) == {"sd3.w_rel"}
    assert _state_dependencies(cm, ["j1.w"]) == {"sd1.w_rel", "sd2.w_rel", "sd3.w_rel"}
    assert _state_dependencies(cm, ["j2.phi"]) == {"sd2.phi_rel", "sd3.phi_rel"}
    res = ac.simulate(cm, 1e-3, x0={"j3.w": 2.0, "j1.phi": 0.1}, method="CVODES", t_eval=[0.0, 1e-3])
    x = dict(zip(cm.state_names, res.x[0]))
    assert res["j3.w"][0] == pytest.approx(2.0, abs=1e-12) and res["j1.phi"][0] == pytest.approx(0.1, abs=1e-12)
    assert x["sd1.w_rel"] == 0.0 and x["sd2.w_rel"] == 0.0           # j3.w needs sd3.w_rel only
    assert x["sd3.w_rel"] == pytest.approx(-2.0, abs=1e-12)


def test_functions_of_the_graph_against_quadrature():
    """A torque built from the functions the CasADi conversion handles, on a free inertia: w(T) is the
    integral of tau / J, computed independently by quadrature (the kink of Max(t, 0.4) is a time event).
    At rtol 1e-12: at 1e-10 CVODES's global error at t = 1 is 1e-8 to 2.3e-8 depending on the order in which
    the graph sums the terms (round-off that moves its step sizes), too close to the bound to say anything
    about the conversion; at 1e-12 it is 2e-9 in either order."""
    from scipy.integrate import quad

    def tau_num(t):
        return (2 * math.exp(-t) + math.sqrt(1 + t) + math.tanh(t) + math.atan2(t, 2.0) + max(t, 0.4)
                + abs(math.cos(3 * t)) ** 3 + math.log(2 + t) * math.sinh(0.5 * t))

    tau = (2 * ac.exp(-ac.t) + ac.sqrt(1 + ac.t) + ac.tanh(ac.t) + ac.atan2(ac.t, 2.0) + ac.Max(ac.t, 0.4)
           + ac.Abs(ac.cos(3 * ac.t)) ** 3 + ac.log(2 + ac.t) * ac.sinh(0.5 * ac.t))
    m = ac.Model("free_inertia")
    src, j = m.add(Torque("src", tau=tau)), m.add(Inertia("j", J=0.5))
    m.connect(src.flange, j.flange_a)
    cm = ac.compile_model(m)
    res = ac.simulate(cm, 1.0, method="CVODES", x0={"j.w": 0.0, "j.phi": 0.0}, rtol=1e-12, atol=1e-12,
                      t_eval=[0.0, 0.25, 1.0])
    for tk, wk in zip(res.t, res["j.w"]):
        exact = quad(tau_num, 0.0, tk, points=[0.4] if tk > 0.4 else None, epsabs=1e-13)[0] / 0.5
        assert abs(wk - exact) < 1e-8, (tk, wk, exact)


def test_fresh_and_cached_models_build_the_same_graph(tmp_path):
    """MSL ElasticBearing on CVODES: the model just compiled and the same model from the cache give the same
    run, bit for bit. A sum's terms enter the CasADi graph in the order of their hashes, which a pickle round
    trip keeps; symengine's own order of them reverses on every round trip (before, the two runs differed in
    round-off)."""
    import pickle

    import symengine as se
    from acausal.cli import simulate_kwargs
    from acausal.models.msl import elastic_bearing as mod
    from acausal.simulate.compiled import _canonical
    a, x, y = se.symbols("a x y")
    e = a * x + 2 * y + se.sin(a) * x + 0.5
    back = pickle.loads(pickle.dumps(e))
    assert list(back.args) != list(e.args) and _canonical(back.args) == _canonical(e.args)
    fresh = ac.compile_model(mod.model(), cache_dir=tmp_path)
    cached = ac.compile_model(mod.model(), cache_dir=tmp_path)
    assert cached.from_cache and not fresh.from_cache
    opts = simulate_kwargs(mod)
    t_end = opts.pop("t_end")
    opts["method"] = "CVODES"
    r1, r2 = (ac.simulate(cm, t_end, **opts) for cm in (fresh, cached))
    assert np.array_equal(r1.t, r2.t)
    assert all(np.array_equal(r1[s], r2[s]) for s in fresh.state_names)
