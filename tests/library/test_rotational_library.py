"""The rotational components of issue 4 against closed forms and the MSL definitions
(shared/reference/msl/README.md section 2): elasto-backlash laws, backlash gear, lossy gear (ratio,
efficiency, bearing friction, stuck/forward/backward), planetary gear (Willis equation), one-way clutch
(free-wheeling direction), sources, sensors, the dual mass flywheel, the energy balance of a mixed
driveline and the parameter checks.
"""

import inspect
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, cumulative_trapezoid, solve_ivp
from scipy.linalg import expm

import acausal as ac
from acausal import Component
from acausal.errors import ParameterError
from acausal.library import rotational
from acausal.library.rotational import (Accelerate, AccSensor, AngleSensor, BacklashGear, Clutch,
                                        ConstantTorque, Damper, DualMassFlywheel, ElastoBacklash,
                                        ElastoBacklash2, Fixed, IdealGear, IdealPlanetary, Inertia, LossyGear,
                                        MultiSensor, OneWayClutch, Position, PowerSensor,
                                        QuadraticSpeedDependentTorque, RelAccSensor, RelAngleSensor,
                                        RelSpeedSensor, Speed, SpeedSensor, Spring, SpringDamper, Torque,
                                        TorqueSensor, TorqueStep)

TIGHT = dict(rtol=1e-10, atol=1e-12)
MODE_CODES = {"forward": 1, "stuck": 0, "backward": -1, "free": 2}


def event_times(res):
    """Repeated output times (event instants)."""
    t = res.t
    return np.unique(t[1:][t[1:] == t[:-1]])


def cumulative_integral(t, y):
    """Cumulative integral of y(t) by Simpson's rule, restarted at every repeated (event) time, so jumps at
    events are not smeared (the trapezoidal rule's h**2 error on stiff contacts exceeds solver tolerance)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    out = np.zeros_like(y)
    cuts = np.nonzero(t[1:] == t[:-1])[0] + 1
    acc = 0.0
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(t)]):
        if b - a >= 3:
            seg = cumulative_simpson(y[a:b], x=t[a:b], initial=0.0)
        else:
            seg = cumulative_trapezoid(y[a:b], t[a:b], initial=0.0)
        out[a:b] = acc + seg
        acc = out[b - 1]
    return out


# -- elasto-backlash ------------------------------------------------------------------------------------------
def backlash_law(D, w, c, d, b, limited=True):
    """README section 2, ElastoBacklash (limited=True) and ElastoBacklash2 (limited=False)."""
    bm, td = b / 2, d * w
    if abs(b) <= 1e-10:
        return c * D + td
    if D > bm:
        tc = c * (D - bm)
        return 0.0 if tc + td <= 0 else tc + (min(tc, td) if limited else td)
    if D < -bm:
        tc = c * (D + bm)
        return 0.0 if tc + td >= 0 else tc + (max(tc, td) if limited else td)
    return 0.0


def driven_backlash(name, cls, *, b, c=100.0, d=30.0):
    """fixed -> element -> flange driven through a filtered Position source: phi_rel(t) sweeps +-0.5 rad."""
    m = ac.Model(name)
    f = m.add(Fixed("fixed"))
    el = m.add(cls("el", c=c, d=d, b=b))
    pos = m.add(Position("pos", f_crit=20.0, phi_ref=0.5 * ac.sin(3 * ac.t)))
    m.connect(f.flange, el.flange_a)
    m.connect(el.flange_b, pos.flange)
    return ac.compile_model(m)


@pytest.mark.parametrize("cls, limited", [(ElastoBacklash, True), (ElastoBacklash2, False)])
def test_elasto_backlash_torque_law(cls, limited):
    c, d, b = 100.0, 30.0, 0.4
    res = ac.simulate(driven_backlash(f"bl_law_{cls.__name__}", cls, b=b), 3.0, n_points=1501, **TIGHT)
    D, w, tau = res["el.phi_rel"], res["el.w_rel"], res["el.tau"]
    expected = np.array([backlash_law(x, y, c, d, b, limited) for x, y in zip(D, w)])
    assert np.max(np.abs(tau - expected)) <= 1e-9 * np.max(np.abs(expected))
    # every branch is exercised: the gap, both contacts, the no-pulling cut-off and (limited) the damping limit
    bm = b / 2
    assert np.any(np.abs(D) < bm) and np.any(D > bm) and np.any(D < -bm)
    contact = np.abs(D) > bm
    assert np.any(contact & (np.abs(tau) <= 1e-12))                             # would pull: released
    tc = np.where(D > bm, c * (D - bm), c * (D + bm))
    if limited:
        assert np.any(contact & (np.abs(d * w) > np.abs(tc)) & (tau != 0))      # damping limited to tau_c
        assert np.all(np.abs(tau[contact] - tc[contact]) <= np.abs(tc[contact]) + 1e-12)
    # the contact only pushes: tau has the sign of the deflection (up to rounding)
    assert np.all(tau[D > bm] >= -1e-12) and np.all(tau[D < -bm] <= 1e-12) and np.all(tau[~contact] == 0)
    assert np.all(res["el.loss_power"] >= -1e-9)


def test_elasto_backlash_without_backlash_is_a_spring_damper():
    """b <= 1e-10: the plain spring-damper law, which also pulls (README: |b| <= b_min)."""
    c, d = 100.0, 30.0
    cm = driven_backlash("bl_zero", ElastoBacklash, b=0.0)
    for b in (0.0, 1e-11):
        res = ac.simulate(cm, 3.0, n_points=301, params={"el.b": b}, **TIGHT)
        D, w = res["el.phi_rel"], res["el.w_rel"]
        assert np.max(np.abs(res["el.tau"] - (c * D + d * w))) <= 1e-9 * c
        assert np.min(res["el.tau"] * D) < 0                                    # it does pull somewhere


def test_elasto_backlash_free_flight_and_contact_time():
    """An inertia crossing the gap at constant speed: no torque inside, contact exactly at phi = b/2."""
    m = ac.Model("bl_flight")
    f = m.add(Fixed("fixed"))
    el = m.add(ElastoBacklash("el", c=1e4, d=10.0, b=0.2))
    j = m.add(Inertia("j", J=2.0))
    m.connect(f.flange, el.flange_a)
    m.connect(el.flange_b, j.flange_a)
    w0 = 0.5
    res = ac.simulate(ac.compile_model(m), 0.3, x0={"j.phi": 0.0, "j.w": w0}, n_points=301, **TIGHT)
    t_contact = 0.1 / w0
    before = res.t < t_contact
    assert np.max(np.abs(res["j.w"][before] - w0)) == 0.0 and np.all(res["el.tau"][before] == 0)
    ev = event_times(res)
    assert ev[0] == pytest.approx(t_contact, abs=1e-9)
    # after the impact the undamped-contact rebound leaves the inertia moving back (speed about -w0)
    assert res.final("j.w") < 0


# -- backlash gear --------------------------------------------------------------------------------------------
def test_backlash_gear_closes_the_gap_then_transmits_with_the_ratio():
    """flange_a turns at w_a; the load stays at rest until the mesh backlash (seen at flange_b) is closed at
    t_c = (b/2) * ratio / w_a; in steady state the load turns at w_a/ratio with the static torque ratio."""
    ratio, w_a, b, c, d_load = 4.0, 2.0, 0.1, 2e3, 3.0
    m = ac.Model("backlash_gear")
    drive = m.add(Speed("drive", exact=True, w_ref=w_a))
    bg = m.add(BacklashGear("bg", ratio=ratio, c=c, d=40.0, b=b))
    load = m.add(Inertia("load", J=0.05))
    damper = m.add(Damper("damper", d=d_load))
    fixed = m.add(Fixed("fixed"))
    m.connect(drive.flange, bg.flange_a)
    m.connect(bg.flange_b, load.flange_a)
    m.connect(load.flange_b, damper.flange_a)
    m.connect(damper.flange_b, fixed.flange)
    res = ac.simulate(ac.compile_model(m), 1.5, x0={"load.phi": 0.0, "load.w": 0.0}, n_points=301, **TIGHT)
    t_c = (b / 2) * ratio / w_a
    assert event_times(res)[0] == pytest.approx(t_c, abs=1e-9)
    before = res.t < t_c
    assert np.all(res["load.w"][before] == 0.0) and np.all(res["bg.backlash.tau"][before] == 0.0)
    # static ratio: the gear input torque is the mesh torque / ratio, at every instant
    assert np.max(np.abs(ratio * res["bg.gear.flange_a.tau"] + res["bg.backlash.tau"])) <= 1e-9
    # steady state: load speed w_a/ratio, mesh torque d_load*w_b, deflection b/2 + torque/c
    w_b = w_a / ratio
    assert res.final("load.w") == pytest.approx(w_b, rel=1e-6)
    assert res.final("bg.backlash.tau") == pytest.approx(-d_load * w_b, rel=1e-6)
    assert res.final("bg.backlash.phi_rel") == pytest.approx(-(b / 2 + d_load * w_b / c), rel=1e-6)


# -- lossy gear -----------------------------------------------------------------------------------------------
def lossy_drive(name, table, *, ratio=3.0, J1=0.2, J2=1.5):
    """torque1 (input tau_in) -> J1 -> LossyGear -> J2 <- torque2 (input tau_load); both start at rest."""
    m = ac.Model(name)
    t1 = m.add(Torque("torque1"))
    j1 = m.add(Inertia("J1", J=J1))
    g = m.add(LossyGear("gear", ratio=ratio, loss_table=table))
    j2 = m.add(Inertia("J2", J=J2))
    t2 = m.add(Torque("torque2"))
    m.connect(t1.flange, j1.flange_a)
    m.connect(j1.flange_b, g.flange_a)
    m.connect(g.flange_b, j2.flange_a)
    m.connect(j2.flange_b, t2.flange)
    return ac.compile_model(m, inputs=["torque1.tau", "torque2.tau"])


def gear_acceleration(tau_in, tau_load, k, bf, ratio=3.0, J1=0.2, J2=1.5):
    """Closed form for sliding with a constant loss law tau_b = -ratio*(k*tau_a - bf):
    J1*a1 = tau_in - tau_a, J2*a1/ratio = ratio*(k*tau_a - bf) + tau_load."""
    return (ratio * k * tau_in - ratio * bf + tau_load) / (J2 / ratio + ratio * k * J1)


TABLE = ((0.0, 0.8, 0.7, 0.5, 0.5),)        # eta_mf1, eta_mf2, bearing friction 0.5 N*m both ways


@pytest.fixture(scope="module")
def lossy():
    return lossy_drive("lossy_gear", TABLE)


@pytest.mark.parametrize("tau_in, tau_load, mode, k, bf", [
    (10.0, -4.0, "forward", 0.8, 0.5),          # flange_a drives forward: eta_mf1, tau_bf1
    (0.0, 6.0, "forward", 1 / 0.7, 0.5),        # flange_b drives forward: 1/eta_mf2, tau_bf2
    (-10.0, 4.0, "backward", 0.8, -0.5),        # flange_a drives backward
    (0.0, -6.0, "backward", 1 / 0.7, -0.5),     # flange_b drives backward
])
def test_lossy_gear_sliding_closed_form(lossy, tau_in, tau_load, mode, k, bf):
    res = ac.simulate(lossy, 1.0, inputs={"torque1.tau": tau_in, "torque2.tau": tau_load}, n_points=11,
                      **TIGHT)
    a1 = gear_acceleration(tau_in, tau_load, k, bf)
    assert np.all(res.modes["gear"] == mode)
    assert np.max(np.abs(res["J1.w"] - a1 * res.t)) <= 1e-9 * abs(a1)
    assert np.max(np.abs(res["J2.w"] - a1 * res.t / 3.0)) <= 1e-9 * abs(a1)       # kinematic ratio
    tau_a = tau_in - 0.2 * a1
    eta1, eta2, bf1, bf2 = 0.8, 0.7, 0.5, 0.5
    # README: forward q1 if tau_a >= tau_bf_a else q2; backward q4 if tau_a >= -tau_bf_a else q3 (tau_bf_a = 0)
    loss = {("forward", True): (1 - eta1) * tau_a + bf1, ("forward", False): (1 - 1 / eta2) * tau_a + bf2,
            ("backward", True): (1 - 1 / eta2) * tau_a - bf2, ("backward", False): (1 - eta1) * tau_a - bf1}
    expected = loss[(mode, tau_a >= 0)]
    assert np.max(np.abs(res["gear.tau_loss"] - expected)) <= 1e-9
    assert np.all(res["gear.loss_power"] >= 0)


@pytest.mark.parametrize("eta1, eta2", [(0.8, 0.7), (0.95, 0.5)])
def test_lossy_gear_static_efficiency(eta1, eta2):
    """Without bearing friction: power out / power in = eta_mf1 when flange_a drives, eta_mf2 when flange_b
    drives, at every instant (the inertias' own power is excluded by measuring at the gear flanges)."""
    cm = lossy_drive(f"lossy_eff_{eta1}_{eta2}", ((0.0, eta1, eta2, 0.0, 0.0),))
    for tau_in, tau_load, eta in ((5.0, -1.0, eta1), (0.0, 4.0, eta2)):
        res = ac.simulate(cm, 0.5, inputs={"torque1.tau": tau_in, "torque2.tau": tau_load}, n_points=11,
                          **TIGHT)
        w_a, w_b = res["gear.w_a"][1:], res["J2.w"][1:]
        p_a = res["gear.flange_a.tau"][1:] * w_a          # power into the gear at flange_a
        p_b = res["gear.flange_b.tau"][1:] * w_b          # power into the gear at flange_b
        p_in, p_out = (p_a, -p_b) if tau_in > 0 else (p_b, -p_a)
        assert np.max(np.abs(p_out / p_in - eta)) <= 1e-9
        assert np.max(np.abs(res["J1.w"] - 3.0 * res["J2.w"])) <= 1e-10


def test_lossy_gear_stays_stuck_below_breakaway(lossy):
    """Breakaway threshold of flange_a alone: tau_in*eta_mf1 = tau_bf1, i.e. tau_in* = 0.625 N*m."""
    res = ac.simulate(lossy, 1.0, inputs={"torque1.tau": 0.6, "torque2.tau": 0.0}, n_points=11, **TIGHT)
    assert np.all(res.modes["gear"] == "stuck") and np.all(res["J1.w"] == 0.0)
    assert np.max(np.abs(res["gear.s_a"] - 0.6)) <= 1e-12             # the constraint torque holds tau_in
    assert not res.events
    res = ac.simulate(lossy, 1.0, inputs={"torque1.tau": 0.7, "torque2.tau": 0.0}, n_points=11, **TIGHT)
    assert res.modes["gear"][-1] == "forward"
    assert res.final("J1.w") == pytest.approx(gear_acceleration(0.7, 0.0, 0.8, 0.5), rel=1e-9)


def test_lossy_gear_sticks_when_the_speed_crosses_zero(lossy):
    """Coasting forward against a load: sliding decelerates, sticks exactly when w_a reaches 0, stays (the
    load -1 N*m needs a loss torque of 1/3 N*m at flange_a to hold, below the bearing friction 0.5 N*m)."""
    w0, tau_load = 3.0, -1.0
    res = ac.simulate(lossy, 2.0, x0={"J1.w": w0}, inputs={"torque1.tau": 0.0, "torque2.tau": tau_load},
                      n_points=201, **TIGHT)
    # J1's inertia drives the braked load: flange_a drives (tau_a = -J1*a1 > 0), eta_mf1 and tau_bf1
    a1 = gear_acceleration(0.0, tau_load, 0.8, 0.5)
    t_stop = -w0 / a1
    ev = res.events.for_component("gear")
    assert [(e.from_mode, e.to_mode) for e in ev] == [("forward", "stuck")]
    assert ev[0].t == pytest.approx(t_stop, abs=1e-9)
    stuck = res.t > t_stop
    assert np.all(res["J1.w"][stuck] == 0.0)
    assert np.max(np.abs(res["J1.w"][res.t < t_stop] - (w0 + a1 * res.t[res.t < t_stop]))) <= 1e-9


def test_lossy_gear_with_ideal_table_is_an_ideal_gear():
    cm = lossy_drive("lossy_ideal", ((0.0, 1.0, 1.0, 0.0, 0.0),))
    res = ac.simulate(cm, 1.0, inputs={"torque1.tau": 2.0, "torque2.tau": -1.0}, n_points=11, **TIGHT)
    assert np.all(res.modes["gear"] == "free")
    a1 = gear_acceleration(2.0, -1.0, 1.0, 0.0)
    assert np.max(np.abs(res["J1.w"] - a1 * res.t)) <= 1e-10
    assert np.all(res["gear.tau_loss"] == 0)


def test_lossy_gear_speed_dependent_efficiency():
    """eta falls linearly from 0.9 at rest to 0.6 at |w_a| = 10 rad/s: the closed-form ODE
    (J2/i + i*eta(w)*J1) dw/dt = i*eta(w)*tau_in + tau_load, solved independently with scipy."""
    table = ((0.0, 0.9, 0.9, 0.0, 0.0), (10.0, 0.6, 0.6, 0.0, 0.0))
    cm = lossy_drive("lossy_table", table)
    res = ac.simulate(cm, 2.0, inputs={"torque1.tau": 5.0, "torque2.tau": -1.0}, n_points=41, **TIGHT)

    def rhs(t, y):
        eta = 0.9 - 0.03 * abs(y[0])
        return [(3 * eta * 5.0 - 1.0) / (1.5 / 3 + 3 * eta * 0.2)]
    ref = solve_ivp(rhs, (0, 2.0), [0.0], t_eval=res.t, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(res["J1.w"] - ref.y[0])) <= 1e-8 * np.max(ref.y[0])


# -- planetary gear -------------------------------------------------------------------------------------------
def test_ideal_planetary_willis_equation_and_torques():
    i = 2.5
    m = ac.Model("planetary")
    pg = m.add(IdealPlanetary("pg", ratio=i))
    js, jc, jr = (m.add(Inertia(n, J=v)) for n, v in (("sun", 0.01), ("carrier", 0.3), ("ring", 0.1)))
    src = m.add(Torque("src", tau=2.0 + ac.sin(5 * ac.t)))
    load = m.add(Torque("load", tau=-1.0))
    m.connect(src.flange, js.flange_a)
    m.connect(js.flange_b, pg.sun)
    m.connect(pg.carrier, jc.flange_a)
    m.connect(pg.ring, jr.flange_a)
    m.connect(jr.flange_b, load.flange)
    res = ac.simulate(ac.compile_model(m), 1.0, x0={"ring.w": 1.0, "carrier.w": 0.5, "ring.phi": 0.0,
                                                    "carrier.phi": 0.0}, n_points=101, **TIGHT)
    ws, wc, wr = res["sun.w"], res["carrier.w"], res["ring.w"]
    assert np.max(np.abs(ws + i * wr - (1 + i) * wc)) <= 1e-9
    assert np.max(np.abs(res["pg.ring.tau"] - i * res["pg.sun.tau"])) <= 1e-9
    assert np.max(np.abs(res["pg.carrier.tau"] + (1 + i) * res["pg.sun.tau"])) <= 1e-9
    power = res["pg.sun.tau"] * ws + res["pg.carrier.tau"] * wc + res["pg.ring.tau"] * wr
    assert np.max(np.abs(power)) <= 1e-9 * np.max(np.abs(res["pg.sun.tau"] * ws))
    # the internal torques cancel: d/dt(total momentum) = external torques
    momentum = 0.01 * ws + 0.3 * wc + 0.1 * wr
    t = res.t
    external = 2.0 * t + (1 - np.cos(5 * t)) / 5 - 1.0 * t
    assert np.max(np.abs(momentum - momentum[0] - external)) <= 1e-8 * np.max(np.abs(momentum))


def test_ideal_planetary_with_fixed_ring_is_a_reduction():
    """Ring held: w_sun = (1 + i) w_carrier; from rest a_carrier = tau/(J_sun (1+i) + J_carrier/(1+i))."""
    i, T, Js, Jc = 3.0, 4.0, 0.02, 0.5
    m = ac.Model("planetary_fixed_ring")
    pg = m.add(IdealPlanetary("pg", ratio=i))
    js, jc, fixed = m.add(Inertia("sun", J=Js)), m.add(Inertia("carrier", J=Jc)), m.add(Fixed("fixed"))
    src = m.add(ConstantTorque("src", tau_constant=T))
    m.connect(src.flange, js.flange_a)
    m.connect(js.flange_b, pg.sun)
    m.connect(pg.carrier, jc.flange_a)
    m.connect(pg.ring, fixed.flange)
    res = ac.simulate(ac.compile_model(m), 1.0, x0={"carrier.phi": 0.0, "carrier.w": 0.0}, n_points=11, **TIGHT)
    a_c = T / (Js * (1 + i) + Jc / (1 + i))
    assert np.max(np.abs(res["carrier.w"] - a_c * res.t)) <= 1e-10
    assert np.max(np.abs(res["sun.w"] - (1 + i) * res["carrier.w"])) <= 1e-10


# -- one-way clutch -------------------------------------------------------------------------------------------
def freewheel(name, u, fn_max=1.0):
    """J_a = 1 driven by +2 N*m, -2 N*m from t = 0.5 and +2 N*m again from t = 1; J_b = 2 behind a one-way
    clutch (flange_a on J_a, flange_b on J_b) whose friction clutch has f_normalized = u."""
    m = ac.Model(name)
    s1 = m.add(TorqueStep("s1", step_torque=-4.0, offset_torque=2.0, start_time=0.5))
    s2 = m.add(TorqueStep("s2", step_torque=4.0, start_time=1.0))
    ja, jb = m.add(Inertia("ja", J=1.0)), m.add(Inertia("jb", J=2.0))
    owc = m.add(OneWayClutch("owc", fn_max=fn_max, f_normalized=u))
    m.connect(s1.flange, s2.flange, ja.flange_a)
    m.connect(ja.flange_b, owc.flange_a)
    m.connect(owc.flange_b, jb.flange_a)
    return ac.compile_model(m)


def test_one_way_clutch_locks_one_way_and_free_wheels_the_other():
    res = ac.simulate(freewheel("owc_open", 0.0), 2.0, x0={"ja.phi": 0.0, "ja.w": 0.0, "jb.w": 0.0},
                      n_points=201, **TIGHT)
    t, wa, wb = res.t, res["ja.w"], res["jb.w"]
    w_half = 2.0 * 0.5 / 3.0
    locked1, free, locked2 = t < 0.5, (t > 0.5) & (t < 1.5), t > 1.5
    # driving: locked, both accelerate together with 2/(1 + 2); the clutch carries tau < 0 (locking direction)
    assert np.max(np.abs(wa[locked1] - 2.0 * t[locked1] / 3.0)) <= 1e-10
    assert np.max(np.abs(wb[locked1] - wa[locked1])) <= 1e-12
    assert np.max(np.abs(res["owc.tau"][locked1 & (t > 0)] + 2.0 * 2.0 / 3.0)) <= 1e-9
    # braking the driver: the load free-wheels at constant speed (clutch open), w_rel = w_b - w_a > 0
    assert np.max(np.abs(wb[free] - w_half)) <= 1e-10
    assert np.max(np.abs(wa[free] - (w_half - 2.0 * np.minimum(t[free] - 0.5, 0.5)
                                     + 2.0 * np.maximum(t[free] - 1.0, 0.0)))) <= 1e-9
    assert np.all(res["owc.w_rel"][free] > 0) and np.all(res["owc.tau"][free] == 0)
    # driving again: the driver catches up at t = 1.5 (w_rel crosses 0) and the freewheel locks
    ev = [(e.t, e.from_mode, e.to_mode) for e in res.events.for_component("owc")]
    assert [e[1:] for e in ev] == [("stuck", "forward"), ("forward", "stuck")]
    assert ev[0][0] == pytest.approx(0.5, abs=1e-12) and ev[1][0] == pytest.approx(1.5, abs=1e-9)
    assert np.max(np.abs(wb[locked2] - (w_half + 2.0 * (t[locked2] - 1.5) / 3.0))) <= 1e-9
    assert np.max(np.abs(wa[locked2] - wb[locked2])) <= 1e-12


def test_one_way_clutch_slips_with_the_clutch_torque_when_closed():
    """f_normalized = 1: while overrunning, the clutch drags with cgeo*fn_max*mu = 0.5 N*m."""
    res = ac.simulate(freewheel("owc_closed", 1.0), 1.0, x0={"ja.phi": 0.0, "ja.w": 0.0, "jb.w": 0.0},
                      n_points=101, **TIGHT)
    t = res.t
    slip = t > 0.5
    w_half = 1.0 / 3.0
    assert np.max(np.abs(res["ja.w"][slip] - (w_half + (-2.0 + 0.5) * (t[slip] - 0.5)))) <= 1e-9
    assert np.max(np.abs(res["jb.w"][slip] - (w_half - 0.5 / 2.0 * (t[slip] - 0.5)))) <= 1e-9
    assert np.max(np.abs(res["owc.loss_power"][slip] - 0.5 * res["owc.w_rel"][slip])) <= 1e-12


# -- sources --------------------------------------------------------------------------------------------------
def on_inertia(name, source, J=0.5, spare_state=False):
    """source -> inertia j. `spare_state` adds an unrelated inertia with a constant torque: a model whose
    motion is fully prescribed has no state, which the simulator cannot run yet."""
    m = ac.Model(name)
    m.add(source)
    j = m.add(Inertia("j", J=J))
    m.connect(source.flange, j.flange_a)
    if spare_state:
        spare, push = m.add(Inertia("spare", J=1.0)), m.add(ConstantTorque("push", tau_constant=1.0))
        m.connect(push.flange, spare.flange_a)
    return ac.compile_model(m)


def test_constant_torque_and_torque_step():
    res = ac.simulate(on_inertia("const_torque", ConstantTorque("src", tau_constant=3.0)), 1.0,
                      x0={"j.phi": 0.0, "j.w": 1.0}, n_points=11, **TIGHT)
    assert np.max(np.abs(res["j.w"] - (1.0 + 3.0 * res.t / 0.5))) <= 1e-10
    assert np.all(res["src.tau"] == 3.0) and np.max(np.abs(res["src.w"] - res["j.w"])) <= 1e-12
    # with a support on a free housing the reaction turns the housing back: J_h w_h + J w stays 0
    m = ac.Model("const_torque_support")
    src, j, housing = m.add(ConstantTorque("src", tau_constant=3.0, use_support=True)), \
        m.add(Inertia("j", J=0.5)), m.add(Inertia("housing", J=2.0))
    m.connect(src.flange, j.flange_a)
    m.connect(src.support, housing.flange_a)
    res = ac.simulate(ac.compile_model(m), 1.0, x0={"j.phi": 0.0, "j.w": 0.0, "housing.phi": 0.0,
                                                    "housing.w": 0.0}, n_points=11, **TIGHT)
    assert np.max(np.abs(0.5 * res["j.w"] + 2.0 * res["housing.w"])) <= 1e-12
    assert np.max(np.abs(res["j.w"] - res["housing.w"] - res["src.w"])) <= 1e-12      # w relative to support
    assert np.max(np.abs(res["j.w"] - 3.0 * res.t / 0.5)) <= 1e-10
    res = ac.simulate(on_inertia("torque_step", TorqueStep("src", step_torque=2.0, offset_torque=-1.0,
                                                           start_time=0.3)),
                      1.0, x0={"j.phi": 0.0, "j.w": 0.0}, t_eval=np.linspace(0, 1, 11), **TIGHT)
    w = np.where(res.t <= 0.3, -res.t, -0.3 + (res.t - 0.3)) / 0.5
    assert np.max(np.abs(res["j.w"] - w)) <= 1e-10


@pytest.mark.parametrize("direction, w0, expected", [
    (False, 20.0, lambda t: 20.0 / (1 + 0.8 * t)),       # brakes forward motion ...
    (False, -20.0, lambda t: -20.0 / (1 + 0.8 * t)),     # ... and backward motion
    (True, 20.0, lambda t: 20.0 / (1 + 0.8 * t)),
    (True, -10.0, lambda t: -10.0 / (1 - 0.4 * t)),      # same torque direction: speeds the backward motion up
])
def test_quadratic_speed_dependent_torque(direction, w0, expected):
    """J w' = tau_nominal * (w/w_nominal)**2 (or * sign(w)); tau_nominal = -2, w_nominal = 10, J = 0.5."""
    cm = on_inertia(f"quad_{direction}", QuadraticSpeedDependentTorque("src", tau_nominal=-2.0, w_nominal=10.0,
                                                                        torque_direction=direction))
    res = ac.simulate(cm, 1.0, x0={"j.phi": 0.0, "j.w": w0}, n_points=21, **TIGHT)
    w = expected(res.t)
    assert np.max(np.abs(res["j.w"] - w)) <= 1e-8 * np.max(np.abs(w))


def test_position_exact_and_accelerate():
    cm = on_inertia("position_exact", Position("src", exact=True, phi_ref=0.3 * ac.sin(4 * ac.t)), J=0.5,
                    spare_state=True)
    res = ac.simulate(cm, 1.0, x0={"spare.phi": 0.0, "spare.w": 0.0}, n_points=21, **TIGHT)
    t = res.t
    assert np.max(np.abs(res["j.phi"] - 0.3 * np.sin(4 * t))) <= 1e-12
    assert np.max(np.abs(res["j.a"] + 4.8 * np.sin(4 * t))) <= 1e-10          # phi_ref differentiated twice
    assert np.max(np.abs(res["src.flange.tau"] - 0.5 * 4.8 * np.sin(4 * t))) <= 1e-10
    cm = on_inertia("accelerate", Accelerate("src", a_ref=2.0))
    res = ac.simulate(cm, 1.0, x0={"src.phi": 1.0, "src.w": -1.0}, n_points=11, **TIGHT)
    assert np.max(np.abs(res["j.phi"] - (1.0 - res.t + res.t ** 2))) <= 1e-10
    assert np.max(np.abs(res["src.flange.tau"] + 0.5 * 2.0)) <= 1e-10


def test_position_filtered_step_response():
    """exact=False: the critically damped filter a = ((phi_ref - phi) w_c - af w) w_c / bf, as a linear ODE."""
    fc = 3.0
    cm = on_inertia("position_filter", Position("src", f_crit=fc, phi_ref=1.0))
    res = ac.simulate(cm, 0.5, x0={"src.phi": 0.0, "src.w": 0.0}, n_points=26, **TIGHT)
    wc, af, bf = 2 * math.pi * fc, 1.3617, 0.6180
    A = np.array([[0.0, 1.0], [-wc ** 2 / bf, -af * wc / bf]])
    expected = [1.0 + (expm(A * t) @ np.array([-1.0, 0.0]))[0] for t in res.t]
    assert np.max(np.abs(res["j.phi"] - expected)) <= 1e-9


# -- sensors --------------------------------------------------------------------------------------------------
def test_sensors_on_a_uniformly_accelerated_inertia():
    """Constant torque T through torque/power/multi sensors into J: phi = T t^2/(2J), w = T t/J, a = T/J."""
    T, J = 3.0, 0.5
    m = ac.Model("sensors")
    src = m.add(ConstantTorque("src", tau_constant=T))
    ts, ps, ms = m.add(TorqueSensor("ts")), m.add(PowerSensor("ps")), m.add(MultiSensor("ms"))
    j = m.add(Inertia("j", J=J))
    fixed = m.add(Fixed("fixed"))
    sensors = [m.add(AngleSensor("angle")), m.add(SpeedSensor("speed")), m.add(AccSensor("acc"))]
    rel = [m.add(RelAngleSensor("rel_angle")), m.add(RelSpeedSensor("rel_speed")), m.add(RelAccSensor("rel_acc"))]
    m.connect(src.flange, ts.flange_a)
    m.connect(ts.flange_b, ps.flange_a)
    m.connect(ps.flange_b, ms.flange_a)
    m.connect(ms.flange_b, j.flange_a)
    for s in sensors:
        m.connect(j.flange_b, s.flange)
    for s in rel:
        m.connect(fixed.flange, s.flange_a)
        m.connect(j.flange_b, s.flange_b)
    res = ac.simulate(ac.compile_model(m), 1.0, x0={"j.phi": 0.0, "j.w": 0.0}, n_points=11, **TIGHT)
    t = res.t
    phi, w, a = T * t ** 2 / (2 * J), T * t / J, T / J + 0 * t
    for name, exp in (("angle.phi", phi), ("speed.w", w), ("acc.a", a), ("rel_angle.phi_rel", phi),
                      ("rel_speed.w_rel", w), ("rel_acc.a_rel", a), ("ts.tau", T + 0 * t), ("ms.tau", T + 0 * t),
                      ("ms.w", w), ("ps.power", T * w), ("ms.power", T * w)):
        assert np.max(np.abs(res[name] - exp)) <= 1e-9 * max(1.0, np.max(np.abs(exp))), name


# -- dual mass flywheel ---------------------------------------------------------------------------------------
DMF = dict(J_primary=0.1, J_secondary=0.05, c1=300.0, c2=2000.0, phi_knee=0.2, d=0.0, tau_friction=0.0)


def test_dual_mass_flywheel_first_stage_natural_frequency():
    """No friction, no damping, |phi_rel| < phi_knee: a two-inertia oscillator with
    omega = sqrt(c1 (J1 + J2) / (J1 J2)); phi_rel(t) = (w2(0) - w1(0)) / omega * sin(omega t)."""
    m = ac.Model("dmf_free")
    m.add(DualMassFlywheel("dmf", **DMF))
    cm = ac.compile_model(m)
    dw = 1.0
    res = ac.simulate(cm, 0.5, x0={"dmf.primary.phi": 0.0, "dmf.primary.w": 0.0, "dmf.arc_spring.phi_rel": 0.0,
                                   "dmf.secondary.w": dw}, n_points=101, **TIGHT)
    om = math.sqrt(300.0 * 0.15 / (0.1 * 0.05))
    assert np.max(np.abs(res["dmf.arc_spring.phi_rel"] - dw / om * np.sin(om * res.t))) <= 1e-9
    assert dw / om < 0.2                                       # stayed in the first stage


def dmf_loaded(name, steps, **kw):
    """Torque steps on the primary side of a DMF whose secondary side is held; heavy damping (overdamped)."""
    m = ac.Model(name)
    dmf = m.add(DualMassFlywheel("dmf", **{**DMF, "d": 100.0, **kw}))
    fixed = m.add(Fixed("fixed"))
    srcs = [m.add(TorqueStep(f"step{k}", step_torque=h, start_time=t0)) for k, (t0, h) in enumerate(steps)]
    m.connect(*[s.flange for s in srcs], dmf.flange_a)
    m.connect(dmf.flange_b, fixed.flange)
    return ac.compile_model(m)


def spring_angle(tau, c1=300.0, c2=2000.0, k=0.2):
    """Inverse of the two-stage characteristic: the angle where the arc spring carries tau (phi_rel = -...)."""
    if abs(tau) <= c1 * k:
        return tau / c1
    return math.copysign(k + (abs(tau) - c1 * k) / c2, tau)


def test_dual_mass_flywheel_two_stage_characteristic():
    """No friction: the overdamped primary creeps to the angle where the arc spring carries the torque,
    first stage (45 N*m: 45/c1) then second stage (150 N*m: phi_knee + (150 - c1*phi_knee)/c2)."""
    cm = dmf_loaded("dmf_no_friction", [(0.0, 45.0), (8.0, 105.0)])
    res = ac.simulate(cm, 9.0, x0={"dmf.primary.phi": 0.0, "dmf.primary.w": 0.0}, t_eval=[8.0, 9.0], **TIGHT)
    phi = -res["dmf.arc_spring.phi_rel"]                  # primary ahead of the held secondary: phi_rel < 0
    assert phi[res.t == 8.0][0] == pytest.approx(spring_angle(45.0), rel=1e-7)
    assert res.final("dmf.arc_spring.phi_rel") == pytest.approx(-spring_angle(150.0), rel=1e-7)
    assert spring_angle(45.0) < 0.2 < spring_angle(150.0)


def test_dual_mass_flywheel_friction_hysteresis():
    """Loading to T = 150: the spring ends at T - tau_f (the friction slides with the motion); unloading by
    15 N*m (< 2 tau_f): the friction sticks and holds the angle; unloading to 110 N*m: it slides back to
    T2 + tau_f. The torque-angle loop is 2 tau_f wide."""
    tf = 10.0
    cm = dmf_loaded("dmf_hysteresis", [(0.0, 150.0), (1.0, -15.0), (2.0, -25.0)], tau_friction=tf)
    grid = np.linspace(0.0, 3.0, 301)
    res = ac.simulate(cm, 3.0, x0={"dmf.primary.phi": 0.0, "dmf.primary.w": 0.0}, t_eval=grid, **TIGHT)
    phi = -res["dmf.arc_spring.phi_rel"]
    t = res.t

    def at(tq):
        return phi[np.nonzero(t <= tq)[0][-1]]
    assert at(1.0) == pytest.approx(spring_angle(150.0 - tf), rel=1e-7)
    held = (t > 1.05) & (t < 2.0)
    assert np.all(res.modes["dmf.arc_spring"][held] == "stuck")
    assert np.all(phi[held] == phi[held][0]) and phi[held][0] == pytest.approx(at(1.0), rel=1e-7)
    assert at(3.0) == pytest.approx(spring_angle(110.0 + tf), rel=1e-7)
    # w_rel = w_secondary - w_primary < 0 while loading: the friction slides "backward" first
    ev = [(e.from_mode, e.to_mode) for e in res.events.for_component("dmf.arc_spring")]
    assert ev == [("backward", "stuck"), ("stuck", "forward")]


# -- energy balance -------------------------------------------------------------------------------------------
def test_energy_balance_of_a_mixed_driveline():
    """Work of the source = kinetic + potential energy change + integral of every element's loss_power.

    src -> DMF (primary =[arc spring + friction]= secondary) -> J2 -> gear -> J3 =[backlash]= J4
        =[springDamper]= fixed, with a damper primary -> fixed and a one-way clutch J3 -> J5 (clutch closed).
    Integrals by Simpson's rule on a 5e-5 s grid. (The lossy gear has its own balance test below.)"""
    m = ac.Model("energy_rot")
    src = m.add(Torque("src", tau=30.0 * ac.sin(7 * ac.t) + 5.0))
    dmf = m.add(DualMassFlywheel("dmf", J_primary=0.3, J_secondary=0.1, c1=400.0, c2=3000.0, phi_knee=0.05,
                                 d=0.5, tau_friction=2.0, peak=1.2))
    J = {n: m.add(Inertia(n, J=v)) for n, v in (("J2", 0.2), ("J3", 0.4), ("J4", 0.3), ("J5", 0.2))}
    bl = m.add(ElastoBacklash("bl", c=2e3, d=5.0, b=0.05))
    gear = m.add(IdealGear("gear", ratio=2.0))
    sd = m.add(SpringDamper("sd", c=500.0, d=2.0))
    damper = m.add(Damper("damper", d=0.5))
    owc = m.add(OneWayClutch("owc", fn_max=2.0, f_normalized=1.0))
    fixed = m.add(Fixed("fixed"))
    m.connect(src.flange, dmf.flange_a, damper.flange_a)
    m.connect(damper.flange_b, fixed.flange, sd.flange_b)
    m.connect(dmf.flange_b, J["J2"].flange_a)
    m.connect(J["J2"].flange_b, gear.flange_a)
    m.connect(gear.flange_b, J["J3"].flange_a)
    m.connect(J["J3"].flange_b, bl.flange_a, owc.flange_a)
    m.connect(owc.flange_b, J["J5"].flange_a)
    m.connect(bl.flange_b, J["J4"].flange_a)
    m.connect(J["J4"].flange_b, sd.flange_a)
    cm = ac.compile_model(m)
    res = ac.simulate(cm, 1.0, x0={"dmf.primary.phi": 0.0, "dmf.primary.w": 0.0, "dmf.secondary.phi": 0.0,
                                     "dmf.secondary.w": 0.0, "J4.phi": 0.0, "J4.w": 0.0, "J5.w": 0.0},
                      t_eval=np.linspace(0, 1.0, 20001), method="DOP853", **TIGHT)
    t = res.t
    for name in ("owc", "dmf.arc_spring"):
        assert {"stuck", "forward"} <= set(res.modes[name]), name       # every element switches modes
    inertias = {"dmf.primary": 0.3, "dmf.secondary": 0.1, "J2": 0.2, "J3": 0.4, "J4": 0.3, "J5": 0.2}
    kinetic = sum(0.5 * Jv * res[f"{n}.w"] ** 2 for n, Jv in inertias.items())
    D, p = res["bl.phi_rel"], res["dmf.arc_spring.phi_rel"]
    arc = np.where(np.abs(p) <= 0.05, 0.5 * 400.0 * p ** 2,
                   0.5 * 400.0 * 0.05 ** 2 + 400.0 * 0.05 * (np.abs(p) - 0.05) + 0.5 * 3000.0 * (np.abs(p) - 0.05) ** 2)
    potential = (0.5 * 2e3 * np.where(np.abs(D) > 0.025, np.abs(D) - 0.025, 0.0) ** 2
                 + 0.5 * 500.0 * res["sd.phi_rel"] ** 2 + arc)
    work = cumulative_integral(t, res["src.tau"] * res["dmf.primary.w"])
    dissipative = ("bl", "sd", "damper", "owc", "dmf.arc_spring")
    for n in dissipative:
        assert np.min(res[f"{n}.loss_power"]) >= -1e-9, n
    losses = sum(cumulative_integral(t, res[f"{n}.loss_power"]) for n in dissipative)
    balance = work - (kinetic - kinetic[0]) - (potential - potential[0]) - losses
    assert abs(balance[-1]) <= 1e-6 * np.max(np.abs(work))
    assert losses[-1] > 0.1 * np.max(np.abs(work))            # the losses are a real part of the balance
    # the same balance as powers, at every output point (no quadrature)
    w_bl, w_arc, w_sd = res["bl.w_rel"], res["dmf.arc_spring.w_rel"], res["sd.w_rel"]
    tau_arc = np.where(np.abs(p) <= 0.05, 400.0 * p, np.sign(p) * (400.0 * 0.05 + 3000.0 * (np.abs(p) - 0.05)))
    d_potential = (2e3 * np.sign(D) * np.maximum(np.abs(D) - 0.025, 0.0) * w_bl + tau_arc * w_arc
                   + 500.0 * res["sd.phi_rel"] * w_sd)
    d_kinetic = sum(Jv * res[f"{n}.w"] * res[f"{n}.a"] for n, Jv in inertias.items())
    p_src = res["src.tau"] * res["dmf.primary.w"]
    p_balance = p_src - d_kinetic - d_potential - sum(res[f"{n}.loss_power"] for n in dissipative)
    assert np.max(np.abs(p_balance)) <= 1e-9 * np.max(np.abs(p_src))


def test_energy_balance_of_the_lossy_gear():
    """LossyGearDemo1 (eta = 0.5, stuck / backward / forward phases, both driving sides): the gear's
    loss_power is the power flowing into it, tau_a*w_a + tau_b*w_b, at every instant, and over the run the
    work of both torque sources = kinetic energy gained + integral of loss_power."""
    from acausal.models.msl import lossy_gear_demo1 as demo
    res = ac.simulate(ac.compile_model(demo.model()), 0.5, x0=demo.RUN["x0"], t_eval=np.linspace(0, 0.5, 10001),
                      max_step=demo.RUN["max_step"], **TIGHT)
    assert {"stuck", "forward", "backward"} <= set(res.modes["gear"])
    w1, w2 = res["Inertia1.w"], res["Inertia2.w"]
    inflow = res["gear.flange_a.tau"] * w1 + res["gear.flange_b.tau"] * w2
    assert np.max(np.abs(res["gear.loss_power"] - inflow)) <= 1e-12
    assert np.min(res["gear.loss_power"]) >= -1e-12
    t = res.t
    work = cumulative_integral(t, res["torque1.tau"] * w1 + res["torque2.tau"] * w2)
    kinetic = 0.5 * 1.0 * w1 ** 2 + 0.5 * 1.5 * w2 ** 2
    losses = cumulative_integral(t, res["gear.loss_power"])
    assert np.max(np.abs(work - kinetic - losses)) <= 1e-6 * np.max(np.abs(work))
    assert losses[-1] > 0.3 * np.max(np.abs(work))
    p_src = res["torque1.tau"] * w1 + res["torque2.tau"] * w2
    p_balance = p_src - 1.0 * w1 * res["Inertia1.a"] - 1.5 * w2 * res["Inertia2.a"] - res["gear.loss_power"]
    assert np.max(np.abs(p_balance)) <= 1e-9 * np.max(np.abs(p_src))


# -- parameter checks -----------------------------------------------------------------------------------------
def compile_one(component, name="bad"):
    m = ac.Model(name)
    m.add(component)
    return ac.compile_model(m)


@pytest.mark.parametrize("make, where", [
    (lambda: Inertia("j", J=-1.0), r"j\.J = -1 kg\*m\*\*2 violates J >= 0 kg\*m\*\*2"),
    (lambda: Spring("s", c=-5.0), r"s\.c"),
    (lambda: ElastoBacklash("bl", c=1e3, d=1.0, b=-0.1), r"bl\.b = -0\.1 rad violates b >= 0 rad"),
    (lambda: ElastoBacklash("bl", c=0.0, d=1.0, b=0.1), r"bl\.c = 0 N\*m/rad violates c > 0 N\*m/rad"),
    (lambda: BacklashGear("bg", ratio=2.0, c=1e3, d=1.0, b=-0.1), r"bg\.b"),
    (lambda: IdealPlanetary("pg", ratio=0.0), r"pg\.ratio"),
    (lambda: DualMassFlywheel("dmf", **{**DMF, "c2": -1.0}), r"dmf\.c2"),
    (lambda: DualMassFlywheel("dmf", **{**DMF, "J_primary": -0.1}), r"dmf\.J_primary"),
])
def test_out_of_bounds_parameters_raise_parameter_error_naming_the_component(make, where):
    with pytest.raises(ParameterError, match=where):
        compile_one(make())


@pytest.mark.parametrize("table, match", [
    (((0.0, 1.2, 0.9, 0.0, 0.0),), r"eta_mf1 = 1\.2 is outside \(0, 1\]"),
    (((0.0, 0.9, 0.0, 0.0, 0.0),), r"eta_mf2 = 0 is outside \(0, 1\]"),
    (((0.0, 0.9, 0.9, 0.0, 0.0), (5.0, 0.8, 0.8, 0.0, 0.0), (2.0, 0.7, 0.7, 0.0, 0.0)), "strictly increasing"),
    (((-1.0, 0.9, 0.9, 0.0, 0.0), (5.0, 0.8, 0.8, 0.0, 0.0)), r"starts at -1 < 0"),
    (((0.0, 0.9, 0.9, 0.0),), "5 columns"),
])
def test_lossy_gear_table_is_checked(table, match):
    with pytest.raises(ParameterError, match=r"LossyGear 'g' loss_table") as err:
        LossyGear("g", ratio=2.0, loss_table=table)
    assert err.match(match)


def test_one_way_clutch_table_is_checked():
    with pytest.raises(ParameterError, match=r"OneWayClutch 'owc' mu_pos.*strictly increasing"):
        OneWayClutch("owc", fn_max=1.0, mu_pos=((1.0, 0.5), (0.0, 0.4)))


# -- declarations ---------------------------------------------------------------------------------------------
NEW_CLASSES = [ElastoBacklash, ElastoBacklash2, BacklashGear, IdealPlanetary, LossyGear, OneWayClutch,
               ConstantTorque, TorqueStep, QuadraticSpeedDependentTorque, Position, Accelerate, AngleSensor,
               SpeedSensor, AccSensor, RelAngleSensor, RelSpeedSensor, RelAccSensor, TorqueSensor, PowerSensor,
               MultiSensor, rotational.ArcSpring, DualMassFlywheel]


def test_new_classes_are_exported():
    assert {c.__name__ for c in NEW_CLASSES} <= set(rotational.__all__)
    members = {c for _, c in inspect.getmembers(rotational, inspect.isclass) if issubclass(c, Component)}
    assert set(NEW_CLASSES) <= members


@pytest.mark.parametrize("cls", NEW_CLASSES, ids=lambda c: c.__name__)
def test_declarations_have_units_docs_and_generated_sections(cls):
    assert cls._own_doc and len(cls._own_doc.splitlines()[0]) < 100
    for name, decl in cls._declarations.items():
        assert decl.doc.strip(), f"{cls.__name__}.{name}"
        assert f"\n{name} : " in "\n" + cls.__doc__, f"{cls.__name__}.{name} missing from the generated doc"
