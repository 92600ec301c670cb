"""The lean RK45 segment integrator (`acausal.simulate.segment.solve_segment`) that the default
method="RK45" (and method="compiled" where CVODES does not apply) uses: against closed forms (exponential
decay and its event instant), against
`scipy.integrate.solve_ivp(method="RK45")` step for step (an independent implementation of the same
formulas), and on the stick-slip clutch of benchmark B4 against the solve_ivp event loop (same event
instants, mode sequence and states) and against the hand-derived physics (the energy balance).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import RK45, solve_ivp

import acausal as ac
from acausal.simulate.segment import solve_segment
import b4
from b4 import stick_slip


def test_decay_and_event_instant_closed_form():
    """y' = -y, y(0) = 1: y(t) = exp(-t); the event y = 0.25 is at t = ln 4."""
    def ev(t, y):
        return y[0] - 0.25
    ev.terminal, ev.direction = True, -1.0
    sol = solve_segment(lambda t, y: -y, (0.0, 5.0), [1.0], rtol=1e-10, atol=1e-12, events=[ev])
    assert sol.status == 1
    assert abs(sol.t_events[0][0] - math.log(4.0)) < 1e-9
    assert abs(sol.y_events[0][0][0] - 0.25) < 1e-10
    assert np.max(np.abs(sol.y[0] - np.exp(-sol.t))) < 1e-9
    assert sol.t[-1] == sol.t_events[0][0]


@pytest.mark.parametrize("with_t_eval", [False, True])
def test_same_steps_as_solve_ivp(with_t_eval):
    """A forced oscillator with a terminal and a non-terminal event: the same points, roots and counts as
    solve_ivp's RK45 (to round-off: the same arithmetic)."""
    def f(t, y):
        return np.array([y[1], -4.0 * y[0] - 0.1 * y[1] + math.sin(3.0 * t)])

    def up(t, y):
        return y[0] - 0.2
    up.terminal, up.direction = True, 1.0
    calls = {"n": 0}

    def count(t, y):
        calls["n"] += 1
        return 1.0
    count.terminal, count.direction = False, 0.0

    def cross(t, y):                       # non-terminal, both directions: y' = 0
        return y[1]
    cross.terminal = False
    te = np.linspace(0.0, 20.0, 57) if with_t_eval else None
    kw = dict(rtol=1e-7, atol=1e-9, max_step=0.7, t_eval=te)
    a = solve_ivp(f, (0.0, 20.0), [0.0, 0.0], method="RK45", events=[up, count, cross], **kw)
    na, calls["n"] = calls["n"], 0
    b = solve_segment(f, (0.0, 20.0), [0.0, 0.0], events=[up, count, cross], **kw)
    assert b.status == a.status == 1
    assert calls["n"] == na and b.nfev == a.nfev
    assert np.array_equal(a.t, b.t) and np.allclose(a.y, b.y, rtol=0, atol=1e-14)
    for k in range(3):
        assert np.allclose(a.t_events[k], b.t_events[k], rtol=0, atol=1e-14)
    assert len(b.t_events[2]) >= 1


def test_reaches_the_end_without_events():
    sol = solve_segment(lambda t, y: np.array([math.cos(t)]), (0.0, 3.0), [0.0], rtol=1e-9, atol=1e-12)
    assert sol.status == 0 and sol.t[-1] == 3.0
    assert abs(sol.y[0, -1] - math.sin(3.0)) < 1e-8


def test_other_methods_are_refused():
    with pytest.raises(ValueError, match="RK45"):
        solve_segment(lambda t, y: -y, (0.0, 1.0), [1.0], method="BDF")


def test_stick_slip_same_as_the_solve_ivp_event_loop(monkeypatch):
    """B4 on the lean RK45 segments (method="compiled" falls back to them, the default runs them; the
    compiled segments of acausal.simulate.jit are switched off here, tests/core/test_jit.py compares them)
    against the solve_ivp RK45 event loop:
    the same mode sequence at the same instants, the same states; the reference of the shared benchmark
    README: final w = 70.178203 rad/s and six clutch switches at 0.58725 ... 0.92744 s."""
    monkeypatch.setenv("ACAUSAL_JIT", "0")
    cm = stick_slip()
    kw = dict(x0={"j1.w": 100.0, "j2.w": 0.0}, rtol=1e-6, atol=1e-8)
    a = ac.simulate(cm, 1.0, method=RK45, **kw)            # the class: solve_ivp itself
    b = ac.simulate(cm, 1.0, method="compiled", **kw)
    c = ac.simulate(cm, 1.0, **kw)                           # the default, "RK45": solve_segment
    assert "modes" in b.stats["compiled_fallback"]
    assert np.array_equal(b.t, c.t) and np.array_equal(b["j1.w"], c["j1.w"])
    assert [(e.component, e.from_mode, e.to_mode) for e in a.events] == \
        [(e.component, e.from_mode, e.to_mode) for e in b.events]
    assert np.allclose([e.t for e in a.events], [e.t for e in b.events], rtol=0, atol=1e-12)
    assert np.array_equal(a.t, b.t)
    assert np.allclose(a["j1.w"], b["j1.w"], rtol=1e-12, atol=1e-9)
    assert b.stats["nfev"] == a.stats["nfev"]
    switches = sorted({round(float(e.t), 5) for e in b.events if e.component == "clutch" and e.t > 0})
    assert np.allclose(switches, b4.SWITCHES, atol=2e-5)
    assert abs(b["j1.w"][-1] - b4.W_END) / b4.W_END < 1e-5


def test_stick_slip_energy_balance():
    """Source work = kinetic energy change + clutch and damper dissipation, on the lean path's result
    (integrated with the trapezoidal rule on a fine output grid)."""
    cm = stick_slip()
    res = ac.simulate(cm, 1.0, method="compiled", x0={"j1.w": 100.0, "j2.w": 0.0}, rtol=1e-8, atol=1e-10,
                      t_eval=np.linspace(0.0, 1.0, 20001))
    t, w1, w2 = res.t, res["j1.w"], res["j2.w"]
    tau = 4.0 + 30.0 * np.sin(2 * np.pi * 5.0 * t)
    work = np.trapezoid(tau * w1, t)
    clutch_loss = np.trapezoid(res["clutch.tau"] * res["clutch.w_rel"], t)      # tau on flange_b, w_b - w_a
    assert clutch_loss > 0
    damper_loss = np.trapezoid(0.05 * w2 ** 2, t)
    dE = 0.5 * 0.01 * (w1[-1] ** 2 - w1[0] ** 2) + 0.5 * 0.02 * (w2[-1] ** 2 - w2[0] ** 2)
    assert abs(work - dE - clutch_loss - damper_loss) < 1e-6 * (abs(work) + abs(dE))
