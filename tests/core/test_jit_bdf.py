"""The compiled BDF segments (`acausal.simulate._jit_bdf`), which method="BDF" uses where the kernels apply.

Checked against the Python BDF (`acausal.simulate.bdf.BDF`, itself compared with scipy's BDF and closed forms
in test_bdf.py) with ACAUSAL_JIT=0: the same step, Jacobian and LU counts with the compiled Jacobian, with
the chain through a torn loop (implicit function theorem) and with differenced Jacobians (the kernel
factorises dense instead of by band, so the iterates agree to round-off); the chained Jacobian against the
Python StageJacobian's values; against closed forms (a damped oscillator over segments longer than the
output buffer, on both output modes) and against the B4 reference values of the shared benchmark README.
"""

from __future__ import annotations

import numpy as np
import pytest

import acausal as ac
from acausal.library.rotational import Fixed, Inertia, SpringDamper
from acausal.simulate.jit import applicability, numba_available
import b4
from b4 import stick_slip

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")


def _both(monkeypatch, cm, t_end, **kw):
    """(Python BDF, compiled BDF) results of one simulation."""
    kw.setdefault("method", "BDF")
    monkeypatch.setenv("ACAUSAL_JIT", "0")
    a = ac.simulate(cm, t_end, **kw)
    monkeypatch.setenv("ACAUSAL_JIT", "1")
    b = ac.simulate(cm, t_end, **kw)
    assert a.stats["jit_fallback"].startswith("switched off") and "segments_compiled" not in a.stats
    assert b.stats["segments_compiled"] > 0 and b.stats["segments_python"] == 0
    return a, b


def _events(res):
    return [(e.component, e.from_mode, e.to_mode, e.guard) for e in res.events]


def _runs(modes):
    """The mode sequence of one component (run-length encoded per output point)."""
    out = []
    for m in modes:
        if not out or out[-1] != m:
            out.append(m)
    return out


def _oscillator(d=0.2):
    """J = 0.01 on a spring-damper c = 100, d to ground: an underdamped oscillator, w0 = 100 rad/s."""
    m = ac.Model("damped_oscillator")
    j = m.add(Inertia("j", J=0.01))
    s = m.add(SpringDamper("s", c=100.0, d=d))
    f = m.add(Fixed("f"))
    m.connect(j.flange_b, s.flange_a)
    m.connect(s.flange_b, f.flange)
    return ac.compile_model(m)


def _closed_form(t, phi0=0.1, J=0.01, c=100.0, d=0.2):
    w0 = np.sqrt(c / J)
    zeta = d / (2 * np.sqrt(c * J))
    wd = w0 * np.sqrt(1 - zeta ** 2)
    a = zeta * w0
    phi = phi0 * np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    w = -phi0 * np.exp(-a * t) * (w0 ** 2 / wd) * np.sin(wd * t)
    return phi, w


@pytest.mark.parametrize("n_points", [None, 2001])
def test_long_segment_same_steps_and_closed_form(monkeypatch, n_points):
    """One segment of thousands of steps (the output buffer grows, the kernel resumes its BDF state): the same
    steps, Jacobians and factorisations as the Python BDF (both take the compiled Jacobian), the closed form
    at every output point. The kernel's first output buffer is held to 64 rows, so it runs out many times."""
    from acausal.simulate import jit as jit_mod
    monkeypatch.setattr(jit_mod, "_capacity", lambda t0, t1, max_step: 64)
    cm = _oscillator()
    assert cm.numeric.jac_fun is not None and not cm.numeric.stages
    kw = dict(x0={"j.phi": 0.1, "j.w": 0.0}, rtol=1e-8, atol=1e-11, max_step=2e-3)
    if n_points:
        kw["t_eval"] = np.linspace(0.0, 2.0, n_points)
    a, b = _both(monkeypatch, cm, 2.0, **kw)
    assert b.stats["nsteps"] > 1000
    for k in ("nsteps", "njev", "nlu"):
        assert abs(b.stats[k] - a.stats[k]) <= max(2, 0.005 * a.stats[k]), k
    phi, w = _closed_form(b.t)
    np.testing.assert_allclose(b["j.phi"], phi, atol=2e-7)
    np.testing.assert_allclose(b["j.w"], w, atol=2e-5)
    np.testing.assert_allclose(b["j.phi"][-1], a["j.phi"][-1], atol=1e-9)
    if n_points:
        np.testing.assert_array_equal(b.t, kw["t_eval"])
    else:
        assert len(b.t) == b.stats["nsteps"] + 1


def test_stick_slip_events_and_reference(monkeypatch):
    """B4 on BDF: the clutch's six mode changes at the reference instants, the same events as the Python BDF,
    the final common speed of the reference."""
    cm = stick_slip()
    a, b = _both(monkeypatch, cm, 1.0, x0=dict(b4.X0), rtol=1e-7, atol=1e-9)
    assert _events(a) == _events(b)
    np.testing.assert_allclose([e.t for e in b.events], [e.t for e in a.events], rtol=1e-6, atol=1e-9)
    switches = sorted({round(float(e.t), 5) for e in b.events if e.component == "clutch" and e.t > 0})
    assert switches == list(b4.SWITCHES)
    assert abs(b["j1.w"][-1] - b4.W_END) < 1e-5 * b4.W_END
    assert abs(b["j2.w"][-1] - b4.W_END) < 1e-5 * b4.W_END


def test_torn_loop_model_same_steps(monkeypatch):
    """The 4-DOF powertrain (a torn clutch loop): the kernel chains the compiled partial derivatives through
    the loop by the implicit function theorem as the Python StageJacobian does, so both take the same steps,
    Jacobians and factorisations, and the final states agree to round-off."""
    from acausal.cli import simulate_kwargs
    from acausal.models import dct_powertrain_4dof as mod
    cm = ac.compile_model(mod.model())
    assert cm.numeric.stages and applicability(cm) is None
    assert type(cm.numeric.jac_fun).__name__ == "StageJacobian"
    kw = simulate_kwargs(mod)
    kw.pop("t_end")
    assert kw["method"] == "BDF"
    a, b = _both(monkeypatch, cm, 0.3, **kw)
    for k in ("nsteps", "njev", "nlu"):
        assert abs(b.stats[k] - a.stats[k]) <= max(2, 0.005 * a.stats[k]), k
    assert _events(a) == _events(b)
    nom = np.asarray(cm.runtime.state_nominal, dtype=float)
    for k, name in enumerate(cm.numeric.state_names):
        assert abs(b[name][-1] - a[name][-1]) <= 1e-9 * max(nom[k], abs(a[name][-1])), name


def test_stage_jacobian_values():
    """The kernel's chain through the loops against the Python StageJacobian at random states of the
    upshift model (one torn clutch loop, StageJacobian partials compiled)."""
    from acausal.models import dct_shift as mod
    from acausal.simulate import _jit_bdf as K
    from acausal.simulate import _jit_kernels as KK
    from acausal.simulate.evaluator import RhsEvaluator, parameter_vector
    from acausal.simulate.jit import JitSegments
    cm = ac.compile_model(mod.model())
    num = cm.numeric
    d0 = np.concatenate([np.array(cm.runtime.discrete_start, dtype=float), np.zeros(num.n_relations)])
    ev = RhsEvaluator(cm, parameter_vector(cm, None), {}, d0)
    seg = JitSegments(cm, ev)
    jac, sj, rows, cols, group, n_groups = seg._jacobian()
    assert jac[0] != 0 and jac[2] > 0
    n = num.n_states
    rng = np.random.default_rng(5)
    nom = np.asarray(cm.runtime.state_nominal, dtype=float)
    for _ in range(10):
        x = rng.normal(size=n) * nom
        ref = np.zeros((n, n))
        ref[num.jac_rows, num.jac_cols] = ev.jac_values(0.2, x)
        J = np.zeros((n, n))
        C = np.zeros(4, dtype=np.int64)
        out = np.empty(int(seg.fin[2]))
        buf = np.empty(max(int(seg.fin[3]), 1))
        ok = K._jacobian(0.2, x, J, jac, sj, rows, cols, group, n_groups, np.full(n, 1e-10), ev.W, seg.fin,
                         seg.st, seg.st_k, seg.st_off, seg.st_slots, buf, out, np.empty(rows.size), C)
        assert ok
        np.testing.assert_allclose(J, ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref)))


def test_differenced_jacobian_same_steps(monkeypatch):
    """Without a compiled Jacobian both paths difference on the pattern with the same increments: the same
    steps and Jacobians on the damped oscillator, and its closed form."""
    cm = _oscillator()
    cm.numeric.jac_fun = None                  # this in-memory copy only
    kw = dict(x0={"j.phi": 0.1, "j.w": 0.0}, rtol=1e-8, atol=1e-11, max_step=2e-3)
    a, b = _both(monkeypatch, cm, 1.0, **kw)
    for k in ("nsteps", "njev", "nlu"):
        assert abs(b.stats[k] - a.stats[k]) <= max(2, 0.005 * a.stats[k]), k
    phi, w = _closed_form(b.t)
    np.testing.assert_allclose(b["j.phi"], phi, atol=2e-7)


def test_counts_reported():
    """The compiled BDF reports its Jacobians and factorisations, and the Python BDF's reason is given where
    it runs."""
    cm = _oscillator()
    res = ac.simulate(cm, 0.1, method="BDF", x0={"j.phi": 0.1, "j.w": 0.0})
    assert res.stats["njev"] >= 1 and res.stats["nlu"] >= 1 and res.stats["segments_compiled"] == 1
    res = ac.simulate(cm, 0.1, method="BDF", x0={"j.phi": 0.1, "j.w": 0.0}, progress=True)
    assert "progress" in res.stats["jit_fallback"]


def test_large_models_keep_the_python_bdf():
    """Above BDF_MAX_STATES the Python BDF (band LU) runs, and says why; the answer is the same model's."""
    from acausal.simulate.jit import BDF_MAX_STATES
    n = BDF_MAX_STATES // 2 + 5
    m = ac.Model("long_chain")
    js = [m.add(Inertia(f"j{k}", J=0.01)) for k in range(n)]
    sds = [m.add(SpringDamper(f"sd{k}", c=100.0, d=0.2)) for k in range(n)]
    f = m.add(Fixed("f"))
    for k in range(n):
        m.connect(js[k].flange_b, sds[k].flange_a)
        m.connect(sds[k].flange_b, js[k + 1].flange_a if k + 1 < n else f.flange)
    cm = ac.compile_model(m)
    assert cm.numeric.n_states > BDF_MAX_STATES
    res = ac.simulate(cm, 0.01, method="BDF", x0={"j0.w": 1.0})
    assert "states" in res.stats["jit_fallback"] and "segments_compiled" not in res.stats
    assert res.success
