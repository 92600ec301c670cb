"""The compiled RK45 segments (`acausal.simulate.jit`), which the default method="RK45" uses where they apply.

Checked against the Python segment integrator (`segment.solve_segment`, itself compared step for step with
scipy's RK45 in test_segment.py) with ACAUSAL_JIT=0: the same steps, events and modes on the stick-slip
clutch of benchmark B4, on MSL CoupledClutches and on the 3-4 upshift; against closed forms (a free
oscillator over segments longer than the kernel's output buffer, on both output modes) and against the B4
reference values of the shared benchmark README; and where they do not apply, that the Python path runs and
says why.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import acausal as ac
from acausal.library.rotational import Fixed, Inertia, Spring, Torque
from acausal.simulate.jit import applicability, numba_available
import b4
from b4 import stick_slip

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")



def _both(monkeypatch, cm, t_end, **kw):
    """(Python path, compiled path) results of one simulation."""
    monkeypatch.setenv("ACAUSAL_JIT", "0")
    a = ac.simulate(cm, t_end, **kw)
    monkeypatch.setenv("ACAUSAL_JIT", "1")
    b = ac.simulate(cm, t_end, **kw)
    assert "segments_compiled" not in a.stats and a.stats["jit_fallback"].startswith("switched off")
    assert b.stats["segments_compiled"] > 0
    return a, b


def _runs(modes):
    """The mode sequence of one component (run-length encoded per output point)."""
    out = []
    for m in modes:
        if not out or out[-1] != m:
            out.append(m)
    return out


def _same_run(cm, a, b, rtol=1e-7):
    """Same steps, events and modes; states to `rtol` of their nominal values. The two paths sum the stages
    in a different order, and RK45's error estimate is a difference of nearly equal sums, so its round-off
    moves step sizes by up to ~1e-8 relative: times and states agree to that level, not bit for bit."""
    assert abs(a.stats["nsteps"] - b.stats["nsteps"]) <= max(2, 0.005 * a.stats["nsteps"])
    assert [(e.component, e.from_mode, e.to_mode, e.guard) for e in a.events] == \
        [(e.component, e.from_mode, e.to_mode, e.guard) for e in b.events]
    np.testing.assert_allclose([e.t for e in b.events], [e.t for e in a.events], rtol=1e-7, atol=1e-10)
    nom = np.asarray(cm.runtime.state_nominal, dtype=float)
    for k, name in enumerate(cm.numeric.state_names):
        assert abs(b[name][-1] - a[name][-1]) <= rtol * max(nom[k], abs(a[name][-1])), name
    for comp in a.modes:
        assert _runs(a.modes[comp]) == _runs(b.modes[comp]), comp


def test_stick_slip_same_as_python_and_reference(monkeypatch):
    cm = stick_slip()
    kw = dict(x0={"j1.w": 100.0, "j2.w": 0.0}, rtol=1e-6, atol=1e-8)
    a, b = _both(monkeypatch, cm, 1.0, **kw)
    _same_run(cm, a, b)
    switches = sorted({round(float(e.t), 5) for e in b.events if e.component == "clutch" and e.t > 0})
    assert switches == list(b4.SWITCHES)
    assert abs(b["j1.w"][-1] - b4.W_END) < 1e-5 * b4.W_END       # global error at rtol = 1e-6
    assert abs(b["j2.w"][-1] - b4.W_END) < 1e-5 * b4.W_END


def test_coupled_clutches_same_as_python(monkeypatch):
    from acausal.models.msl import coupled_clutches as mod
    from acausal.cli import simulate_kwargs
    cm = ac.compile_model(mod.model())
    kw = simulate_kwargs(mod)
    a, b = _both(monkeypatch, cm, kw.pop("t_end"), **kw)
    _same_run(cm, a, b)
    assert len(b.events) >= 8


def test_upshift_same_as_python(monkeypatch):
    """The 3-4 upshift (torn clutch loop solved in the kernel, 28 mode guards and 67 relations), 0.5 s."""
    from acausal.models import dct_shift as mod
    from acausal.cli import simulate_kwargs
    cm = ac.compile_model(mod.model())
    kw = simulate_kwargs(mod)
    kw.pop("t_end")
    a, b = _both(monkeypatch, cm, 0.5, **kw)
    _same_run(cm, a, b)


def _oscillator():
    """J = 0.01 on a spring c = 100 to ground: phi = phi0 cos(w0 t), w0 = 100 rad/s."""
    m = ac.Model("oscillator")
    j = m.add(Inertia("j", J=0.01))
    s = m.add(Spring("s", c=100.0))
    f = m.add(Fixed("f"))
    m.connect(j.flange_b, s.flange_a)
    m.connect(s.flange_b, f.flange)
    return ac.compile_model(m)


@pytest.mark.parametrize("n_points", [None, 3001])
def test_long_segment_closed_form(monkeypatch, n_points):
    """3000 steps in one segment, the kernel's first output buffer held to 64 rows (its rows run out and it is
    called again, many times): the closed form at every output point, and the Python path's points."""
    from acausal.simulate import jit as jit_mod
    monkeypatch.setattr(jit_mod, "_capacity", lambda t0, t1, max_step: 64)
    cm = _oscillator()
    kw = dict(x0={"j.phi": 0.1, "j.w": 0.0}, rtol=1e-9, atol=1e-12, max_step=1e-3)
    if n_points:
        kw["t_eval"] = np.linspace(0.0, 3.0, n_points)
    a, b = _both(monkeypatch, cm, 3.0, **kw)
    assert b.stats["nsteps"] >= 3000
    _same_run(cm, a, b)
    np.testing.assert_allclose(b["j.phi"], 0.1 * np.cos(100.0 * b.t), atol=1e-8)
    np.testing.assert_allclose(b["j.w"], -10.0 * np.sin(100.0 * b.t), atol=1e-6)
    if n_points:
        np.testing.assert_array_equal(b.t, kw["t_eval"])


@pytest.mark.parametrize("method", ["RK45", "BDF"])
def test_newton_loop_runs_in_the_kernel_as_in_python(monkeypatch, method):
    """MSL LossyGearDemo1 has a run-time Newton block (the gear's mesh-friction loop, gear.s_a and
    gear.flange_a.tau, with a compiled Jacobian): the kernels iterate it themselves (`_jit_kernels._newton`,
    the Python stage's iteration and elimination); the BDF kernel's Jacobian goes through the loop by the
    implicit function theorem (`StageJacobian`). Same steps, events, modes and states as the Python path."""
    from acausal.models.msl import lossy_gear_demo1 as mod
    from acausal.cli import simulate_kwargs
    from acausal.compiler.stages import NewtonStage
    cm = ac.compile_model(mod.model())
    assert any(isinstance(s, NewtonStage) and s.jacobian is not None for s in cm.numeric.stages)
    assert applicability(cm) is None
    kw = simulate_kwargs(mod)
    t_end = kw.pop("t_end")
    kw["method"] = method
    a, b = _both(monkeypatch, cm, t_end, **kw)
    assert b.stats["segments_python"] == 0 and len(b.events) >= 4
    _same_run(cm, a, b, rtol=1e-9)


def test_not_applicable_runs_python_and_says_why():
    """An external input keeps the Python segments, with the reason."""
    m = ac.Model("driven")
    src = m.add(Torque("src"))
    j = m.add(Inertia("j", J=0.5))
    m.connect(src.flange, j.flange_a)
    cm = ac.compile_model(m, inputs=["src.tau"])
    assert "external inputs" in applicability(cm)
    res = ac.simulate(cm, 1.0, inputs={"src.tau": lambda t: 2.0 * t}, x0={"j.phi": 0.0, "j.w": 0.0})
    assert abs(res["j.w"][-1] - 2.0) < 1e-6                 # w = t^2 / J = 2 rad/s at t = 1 s
    assert "external inputs" in res.stats["jit_fallback"]


def test_energy_balance_on_the_kernel():
    """B4 on the compiled segments: source work = kinetic energy change + clutch and damper losses."""
    cm = stick_slip()
    res = ac.simulate(cm, 1.0, x0={"j1.w": 100.0, "j2.w": 0.0}, rtol=1e-8, atol=1e-10, n_points=20001)
    assert res.stats["segments_compiled"] > 0
    t = res.t
    w1, w2 = res["j1.w"], res["j2.w"]
    tau = 4.0 + 30.0 * np.sin(2 * math.pi * 5.0 * t)
    p_src = tau * w1
    p_loss = res["clutch.loss_power"] + res["load.loss_power"]
    np.testing.assert_allclose(res["load.loss_power"], 0.05 * w2 ** 2, rtol=1e-12)     # d w^2 by hand
    trap = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))
    dE = 0.5 * 0.01 * (w1[-1] ** 2 - w1[0] ** 2) + 0.5 * 0.02 * (w2[-1] ** 2 - w2[0] ** 2)
    work = trap(p_src)
    assert abs(work - dE - trap(p_loss)) < 2e-4 * abs(work)


def test_kernel_evaluation_for_the_implicit_methods(monkeypatch):
    """Radau on a model with a torn clutch loop (the 4-DOF powertrain): its right-hand-side calls through the
    kernel (`RhsEvaluator.attach_kernel`) give the Python stages' values bit for bit (the small solves are
    the same arithmetic), so the whole run is identical; and single evaluations agree at random states.
    (BDF runs its compiled segments there: test_bdf_segments_on_a_torn_loop.)"""
    from acausal.cli import simulate_kwargs
    from acausal.models import dct_powertrain_4dof as mod
    from acausal.simulate.evaluator import RhsEvaluator, parameter_vector
    cm = ac.compile_model(mod.model())
    assert cm.numeric.stages and applicability(cm) is None
    kw = simulate_kwargs(mod)
    kw.pop("t_end")
    assert kw["method"] == "BDF"
    kw["method"] = "Radau"
    monkeypatch.setenv("ACAUSAL_JIT", "0")
    a = ac.simulate(cm, 0.3, **kw)
    monkeypatch.setenv("ACAUSAL_JIT", "1")
    b = ac.simulate(cm, 0.3, **kw)
    assert a.stats["nfev"] == b.stats["nfev"] and a.stats["nsteps"] == b.stats["nsteps"] > 10
    np.testing.assert_array_equal(a.x, b.x)
    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    py, ker = (RhsEvaluator(cm, parameter_vector(cm, None), {}, d0) for _ in range(2))
    ker.attach_kernel(cm)
    assert ker._kfull is not None and py._kfull is None
    rng = np.random.default_rng(3)
    nom = np.asarray(cm.runtime.state_nominal, dtype=float)
    for _ in range(20):
        x = rng.normal(size=num.n_states) * nom
        np.testing.assert_array_equal(ker.full(0.1, x), py.full(0.1, x))


def test_kernel_caches_go_stale_with_the_sources_compiled_into_them(tmp_path):
    """numba keys a cached function by its own file only; the BDF kernels compile `_jit_kernels.evaluate`
    (and the guard scan) into themselves, the RK45 kernels the tableau of `segment`. Their cache stamps hold
    the hashes of those files too (`_jit_kernels.depend_on_sources`): an index written under today's stamps
    loads, and the same index read with another hash of a dependency is stale (before, an edit of
    `_jit_kernels.py` left the old `evaluate` in the BDF kernels' cache, silently)."""
    import hashlib
    import os
    from numba.core import caching
    from acausal.simulate import _jit_bdf, _jit_kernels
    for fn, deps in ((_jit_bdf.bdf_segment, {"_jit_kernels.py", "bdf.py", "segment.py", "crossings.py"}),
                     (_jit_kernels.segment, {"segment.py", "crossings.py"}),
                     (_jit_kernels.segment_toggling, {"segment.py", "crossings.py"})):
        stamp = fn._cache._cache_file._source_stamp
        own, extra = stamp
        assert {name for name, _ in extra} == deps
        folder = os.path.dirname(_jit_kernels.__file__)
        for name, digest in extra:
            with open(os.path.join(folder, name), "rb") as f:
                assert digest == hashlib.sha256(f.read()).hexdigest()
        written = caching.IndexDataCacheFile(str(tmp_path), fn.__name__, stamp)
        written.save(("signature",), "machine code")
        assert caching.IndexDataCacheFile(str(tmp_path), fn.__name__, stamp).load(("signature",)) == "machine code"
        edited = (own, tuple((n, "0" * 64 if n == sorted(deps)[0] else h) for n, h in extra))
        assert caching.IndexDataCacheFile(str(tmp_path), fn.__name__, edited).load(("signature",)) is None


def test_bdf_kernel_description_is_made_once_per_model_and_process():
    """The BDF kernel's Jacobian description (address, column groups) is memoised with the model's kernel
    arrays: a second run finds it, the list of compiled functions kept alive does not grow with the runs, and
    the runs are the same to the bit."""
    m = ac.Model("two_mass_bdf")
    j1, j2 = m.add(Inertia("j1", J=1.0)), m.add(Inertia("j2", J=2.0))
    s, g = m.add(Spring("s", c=1e4)), m.add(Spring("g", c=5e3))
    f = m.add(Fixed("f"))
    m.connect(j1.flange_b, s.flange_a)
    m.connect(s.flange_b, j2.flange_a)
    m.connect(j2.flange_b, g.flange_a)
    m.connect(g.flange_b, f.flange)
    cm = ac.compile_model(m, cache=False)
    kw = dict(method="BDF", x0={"j1.w": 1.0})
    first = ac.simulate(cm, 0.05, **kw)
    memo = cm._memo["kernel_arrays"]
    keep = memo["arrays"][5]
    assert first.stats["segments_compiled"] > 0 and memo.get("jacobian") is not None
    n_keep, jac = len(keep), memo["jacobian"]
    for _ in range(3):
        again = ac.simulate(cm, 0.05, **kw)
        assert np.array_equal(again["j1.w"], first["j1.w"]) and np.array_equal(again.t, first.t)
    assert len(keep) == n_keep and memo["jacobian"] is jac
