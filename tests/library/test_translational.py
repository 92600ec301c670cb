"""acausal.library.translational against closed forms and the MSL definitions
(shared/reference/msl/README.md section 2, "Translational components" and "Friction state machine"):
masses, springs and dampers, the ElastoGap contact law and impacts, end stops, the friction brake
(sliding to rest, breakaway, free), sources, sensors, the energy balance of a mixed model and the
parameter checks.
"""

import inspect
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, cumulative_trapezoid
from scipy.linalg import expm

import acausal as ac
from acausal import Component
from acausal.errors import ParameterError
from acausal.library import translational as tr
from acausal.library.translational import (AccSensor, Brake, ConstantForce, Damper, ElastoGap, Fixed, Force,
                                           ForceSensor, Mass, MassWithStops, MultiSensor, Position,
                                           PositionSensor, PowerSensor, RelAccSensor, RelPositionSensor,
                                           RelSpeedSensor, Rod, Speed, SpeedSensor, Spring, SpringDamper, Stop)

TIGHT = dict(rtol=1e-10, atol=1e-12)


def event_times(res):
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


def grounded(name, *elements, m=1.0, L=0.0):
    """fixed (s = 0) -> element(s) in parallel -> mass."""
    mdl = ac.Model(name)
    fixed = mdl.add(Fixed("fixed"))
    mass = mdl.add(Mass("mass", m=m, L=L))
    for el in elements:
        mdl.add(el)
        mdl.connect(fixed.flange, el.flange_a)
        mdl.connect(el.flange_b, mass.flange_a)
    return mdl


# -- mass, rod, spring, damper --------------------------------------------------------------------------------
def test_mass_with_constant_force_and_rod_offsets():
    F, m, L = 3.0, 2.0, 0.4
    mdl = ac.Model("mass_force")
    src = mdl.add(ConstantForce("src", f_constant=F))
    mass = mdl.add(Mass("mass", m=m, L=L))
    rod = mdl.add(Rod("rod", L=1.5))
    mdl.connect(src.flange, mass.flange_a)
    mdl.connect(mass.flange_b, rod.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"mass.s": 0.5, "mass.v": -1.0}, n_points=11, **TIGHT)
    t = res.t
    s = 0.5 - t + F * t ** 2 / (2 * m)
    assert np.max(np.abs(res["mass.s"] - s)) <= 1e-10
    assert np.max(np.abs(res["mass.flange_a.s"] - (s - L / 2))) <= 1e-10
    assert np.max(np.abs(res["mass.flange_b.s"] - (s + L / 2))) <= 1e-10
    assert np.max(np.abs(res["rod.flange_b.s"] - (s + L / 2 + 1.5))) <= 1e-10     # a free rod end moves along
    assert np.all(res["src.f"] == F) and np.max(np.abs(res["src.v"] - res["mass.v"])) <= 1e-12


def test_spring_mass_oscillation():
    """m s'' = -c (s - s_rel0): s(t) = s_rel0 + A cos(omega t), omega = sqrt(c/m)."""
    c, m = 400.0, 0.25
    cm = ac.compile_model(grounded("spring_mass", Spring("spring", c=c, s_rel0=1.0), m=m))
    res = ac.simulate(cm, 0.5, x0={"mass.s": 1.2, "mass.v": 0.0}, n_points=51, **TIGHT)
    om = math.sqrt(c / m)
    assert np.max(np.abs(res["mass.s"] - (1.0 + 0.2 * np.cos(om * res.t)))) <= 1e-9
    assert np.max(np.abs(res["spring.f"] - c * (res["spring.s_rel"] - 1.0))) <= 1e-9


def test_damper_and_spring_damper_decay():
    m, d, c = 2.0, 3.0, 50.0
    res = ac.simulate(ac.compile_model(grounded("damper_mass", Damper("damper", d=d), m=m)), 1.0,
                      x0={"mass.s": 0.0, "mass.v": 2.0}, n_points=21, **TIGHT)
    assert np.max(np.abs(res["mass.v"] - 2.0 * np.exp(-d * res.t / m))) <= 1e-9
    assert np.max(np.abs(res["damper.loss_power"] - d * res["mass.v"] ** 2)) <= 1e-9
    # underdamped: s = e^(-zeta w t) (A cos(wd t) + B sin(wd t))
    res = ac.simulate(ac.compile_model(grounded("sd_mass", SpringDamper("sd", c=c, d=d), m=m)), 2.0,
                      x0={"mass.s": 0.1, "mass.v": 0.0}, n_points=41, **TIGHT)
    A = np.array([[0.0, 1.0], [-c / m, -d / m]])
    expected = [(expm(A * t) @ np.array([0.1, 0.0]))[0] for t in res.t]
    assert np.max(np.abs(res["mass.s"] - expected)) <= 1e-9


# -- ElastoGap ------------------------------------------------------------------------------------------------
def gap_law(s_rel, v_rel, c, d, s_rel0, n):
    """README section 2, ElastoGap."""
    if not s_rel < s_rel0:
        return 0.0
    fc = -c * abs(s_rel - s_rel0) ** n
    return fc + min(max(d * v_rel, fc), -fc)


@pytest.mark.parametrize("n", [1.0, 2.0])
def test_elasto_gap_force_law(n):
    """A flange driven through +-0.3 m around the contact point s_rel0 = 0.1 (filtered Position source)."""
    c, d, s0 = 200.0, 40.0, 0.1
    mdl = ac.Model(f"gap_law_{int(n)}")
    fixed = mdl.add(Fixed("fixed"))
    gap = mdl.add(ElastoGap("gap", c=c, d=d, s_rel0=s0, n=n))
    pos = mdl.add(Position("pos", f_crit=20.0, s_ref=0.3 * ac.sin(5 * ac.t)))
    mdl.connect(fixed.flange, gap.flange_a)
    mdl.connect(gap.flange_b, pos.flange)
    res = ac.simulate(ac.compile_model(mdl), 2.0, n_points=1001, **TIGHT)
    s, v, f = res["gap.s_rel"], res["gap.v_rel"], res["gap.f"]
    expected = np.array([gap_law(a, b, c, d, s0, n) for a, b in zip(s, v)])
    assert np.max(np.abs(f - expected)) <= 1e-9 * np.max(np.abs(expected))
    inside = s < s0
    assert np.all(res["gap.contact"] == inside.astype(float))
    assert np.all(f <= 1e-12) and np.all(f[~inside] == 0)                       # only pushes
    clipped = inside & (np.abs(d * v) > np.abs(res["gap.f_c"]))
    assert np.any(clipped) and np.any(inside & (np.abs(f) <= 1e-12))             # damping limited
    assert np.all(res["gap.loss_power"] >= -1e-12)


def gap_impact(name, n, c, d=0.0):
    """A unit mass at s = 1 moving down at 2 m/s onto a gap that closes at s = 0.5 (fixed flange_a at 0)."""
    cm = ac.compile_model(grounded(name, ElastoGap("gap", c=c, d=d, s_rel0=0.5, n=n)))
    return ac.simulate(cm, 1.0, x0={"mass.s": 1.0, "mass.v": -2.0}, n_points=201, **TIGHT)


def test_elasto_gap_linear_impact_closed_form():
    """n = 1, d = 0: contact at t1 = 0.25 s, half a period pi/omega of the contact spring, rebound at +2 m/s."""
    c = 1e4
    res = gap_impact("gap_impact_n1", 1.0, c)
    om = math.sqrt(c)
    t1, t2 = 0.25, 0.25 + math.pi / om
    ev = event_times(res)
    assert len(ev) == 2 and ev[0] == pytest.approx(t1, abs=1e-9) and ev[1] == pytest.approx(t2, abs=1e-9)
    t = res.t
    contact = (t > t1) & (t < t2)
    assert np.max(np.abs(res["mass.s"][contact] - (0.5 - 2.0 / om * np.sin(om * (t[contact] - t1))))) <= 1e-8
    after = t > t2
    assert np.max(np.abs(res["mass.v"][after] - 2.0)) <= 1e-8
    assert np.max(np.abs(res["gap.f"][~contact])) <= 1e-9 * c          # 0 outside (rounding at the event rows)


def test_elasto_gap_nonlinear_impact_conserves_energy():
    """n = 2, d = 0: 1/2 m v^2 + c |penetration|^3 / 3 is constant and the mass rebounds at +2 m/s."""
    c = 1e6
    res = gap_impact("gap_impact_n2", 2.0, c)
    pen = np.maximum(0.5 - res["mass.s"], 0.0)
    energy = 0.5 * res["mass.v"] ** 2 + c * pen ** 3 / 3
    assert np.max(np.abs(energy - 2.0)) <= 1e-7
    assert res.final("mass.v") == pytest.approx(2.0, rel=1e-8)
    pen_max = (3 * 2.0 / c) ** (1 / 3)                                    # deepest penetration
    assert 0.9 * pen_max < np.max(pen) <= pen_max * (1 + 1e-9)


# -- end stops ------------------------------------------------------------------------------------------------
def test_mass_with_stops_bounces_between_them():
    """Centre starts at 0 with 1 m/s between stops at -0.5 and +0.5 (c = 1e4, d = 0): each impact lasts
    pi/100 s and reverses the speed; impacts start at 0.5, 1.5 + pi/100, 2.5 + 2 pi/100 s."""
    mdl = ac.Model("mass_stops")
    mdl.add(MassWithStops("stops", m=1.0, L=0.2, s_min=-0.5, s_max=0.5, c=1e4, d=0.0))
    res = ac.simulate(ac.compile_model(mdl), 2.7, x0={"stops.mass.s": 0.0, "stops.mass.v": 1.0}, n_points=271,
                      **TIGHT)
    h = math.pi / 100
    expected = [0.5, 0.5 + h, 1.5 + h, 1.5 + 2 * h, 2.5 + 2 * h, 2.5 + 3 * h]
    assert np.max(np.abs(event_times(res) - expected)) <= 1e-8
    s = res["stops.mass.s"]
    assert -0.5 - 0.011 < np.min(s) and np.max(s) < 0.5 + 0.011                # penetration v/omega = 0.01
    free = np.abs(s) < 0.5 - 1e-9
    assert np.max(np.abs(np.abs(res["stops.mass.v"][free]) - 1.0)) <= 1e-8
    assert np.all(res["stops.stop.f"][free] == 0.0)


def test_stop_damping_is_limited_and_dissipates():
    """A damped stop never pulls (force sign fixed by the side) and dissipates the rebound energy."""
    mdl = grounded("stop_damped", Stop("stop", s_min=-0.5, s_max=0.5, c=1e4, d=150.0))
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"mass.s": 0.0, "mass.v": 1.5}, n_points=1001, **TIGHT)
    s, f = res["stop.s_rel"], res["stop.f"]
    assert np.all(f[s > 0.5] >= -1e-12) and np.all(f[s < -0.5] <= 1e-12)
    assert np.all(res["stop.loss_power"] >= -1e-12)
    assert 0 < abs(res["mass.v"][-1]) < 1.5                                   # slower after the impacts


# -- brake ----------------------------------------------------------------------------------------------------
def braked(name, force=None, **brake):
    mdl = ac.Model(name)
    mass = mdl.add(Mass("mass", m=2.0))
    br = mdl.add(Brake("brake", fn_max=10.0, **brake))
    mdl.connect(mass.flange_b, br.flange_a)
    if force is not None:
        src = mdl.add(Force("src", f=force))
        mdl.connect(src.flange, mass.flange_a)
    return ac.compile_model(mdl)


def test_brake_slides_to_rest_and_stays_stuck():
    """v0 = 3 m/s, sliding force mu fn = 5 N on m = 2 kg: v = 3 - 2.5 t until t = 1.2 s, then stuck at
    s = 3^2 / (2 * 2.5) = 1.8 m."""
    res = ac.simulate(braked("brake_stop", f_normalized=1.0), 2.0, x0={"mass.s": 0.0, "mass.v": 3.0},
                      n_points=201, **TIGHT)
    t = res.t
    ev = res.events.for_component("brake")
    assert [(e.from_mode, e.to_mode) for e in ev] == [("forward", "stuck")]
    assert ev[0].t == pytest.approx(1.2, abs=1e-9)
    sliding = t < 1.2
    assert np.max(np.abs(res["mass.v"][sliding] - (3.0 - 2.5 * t[sliding]))) <= 1e-9
    assert np.max(np.abs(res["mass.v"][t > 1.2])) <= 1e-12
    assert res.final("mass.s") == pytest.approx(1.8, abs=1e-9)
    assert np.max(np.abs(res["brake.loss_power"] - res["brake.f"] * res["mass.v"])) <= 1e-12


def test_brake_breakaway_under_a_growing_force():
    """F = 4 t against mu fn = 5 N with peak 1.5: stuck until 4 t = 7.5 N (t_b = 1.875 s), then
    m v' = 4 t - 5, v = (2 (t^2 - t_b^2) - 5 (t - t_b)) / m."""
    res = ac.simulate(braked("brake_breakaway", force=4.0 * ac.t, f_normalized=1.0, peak=1.5), 3.0,
                      x0={"mass.s": 0.0, "mass.v": 0.0}, n_points=301, **TIGHT)
    tb = 1.875
    ev = res.events.for_component("brake")
    assert [(e.from_mode, e.to_mode) for e in ev] == [("stuck", "forward")]
    assert ev[0].t == pytest.approx(tb, abs=1e-9)
    t = res.t
    assert np.max(np.abs(res["mass.v"][t < tb])) <= 1e-12
    assert np.max(np.abs(res["brake.s_a"][t < tb] - 4.0 * t[t < tb])) <= 1e-9     # the constraint force
    after = t > tb
    v = (2 * (t[after] ** 2 - tb ** 2) - 5 * (t[after] - tb)) / 2.0
    assert np.max(np.abs(res["mass.v"][after] - v)) <= 1e-9


def test_brake_is_free_without_normal_force():
    res = ac.simulate(braked("brake_free", f_normalized=0.0), 1.0, x0={"mass.s": 0.0, "mass.v": 3.0},
                      n_points=11, **TIGHT)
    assert np.all(res.modes["brake"] == "free") and np.all(res["brake.f"] == 0.0)
    assert np.max(np.abs(res["mass.s"] - 3.0 * res.t)) <= 1e-12


# -- sources --------------------------------------------------------------------------------------------------
def test_force_with_support_conserves_momentum():
    mdl = ac.Model("force_support")
    a, b = mdl.add(Mass("a", m=1.0)), mdl.add(Mass("b", m=3.0))
    src = mdl.add(Force("src", f=2.0 + ac.sin(3 * ac.t), use_support=True))
    mdl.connect(src.flange, a.flange_b)
    mdl.connect(src.support, b.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"a.s": 0.0, "a.v": 0.0, "b.s": 0.0, "b.v": 0.0}, n_points=11,
                      **TIGHT)
    t = res.t
    assert np.max(np.abs(1.0 * res["a.v"] + 3.0 * res["b.v"])) <= 1e-12
    assert np.max(np.abs(res["a.v"] - (2 * t + (1 - np.cos(3 * t)) / 3))) <= 1e-9


def test_position_and_speed_sources():
    m = 0.5
    # exact position: the mass follows s_ref; the source pushes with m s_ref'' (a spare mass keeps a state)
    mdl = ac.Model("position_exact")
    pos, mass = mdl.add(Position("pos", exact=True, s_ref=0.2 * ac.sin(4 * ac.t))), mdl.add(Mass("mass", m=m))
    spare, push = mdl.add(Mass("spare", m=1.0)), mdl.add(ConstantForce("push", f_constant=1.0))
    mdl.connect(pos.flange, mass.flange_a)
    mdl.connect(push.flange, spare.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"spare.s": 0.0, "spare.v": 0.0}, n_points=21, **TIGHT)
    t = res.t
    assert np.max(np.abs(res["mass.s"] - 0.2 * np.sin(4 * t))) <= 1e-12
    assert np.max(np.abs(res["pos.flange.f"] - m * 3.2 * np.sin(4 * t))) <= 1e-10
    # filtered position: the critically damped second-order filter as a linear ODE
    mdl = ac.Model("position_filter")
    pos, mass = mdl.add(Position("pos", f_crit=3.0, s_ref=1.0)), mdl.add(Mass("mass", m=m))
    mdl.connect(pos.flange, mass.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 0.5, x0={"pos.s": 0.0, "pos.v": 0.0}, n_points=26, **TIGHT)
    wc, af, bf = 2 * math.pi * 3.0, 1.3617, 0.6180
    A = np.array([[0.0, 1.0], [-wc ** 2 / bf, -af * wc / bf]])
    expected = [1.0 + (expm(A * tt) @ np.array([-1.0, 0.0]))[0] for tt in res.t]
    assert np.max(np.abs(res["mass.s"] - expected)) <= 1e-9
    # exact speed: v = v_ref (differentiated for the mass's acceleration)
    mdl = ac.Model("speed_exact")
    sp, mass = mdl.add(Speed("sp", exact=True, v_ref=2.0 * ac.cos(3 * ac.t))), mdl.add(Mass("mass", m=m))
    mdl.connect(sp.flange, mass.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"mass.s": 0.5}, n_points=21, **TIGHT)
    assert np.max(np.abs(res["mass.s"] - (0.5 + 2.0 / 3 * np.sin(3 * res.t)))) <= 1e-9
    assert np.max(np.abs(res["sp.flange.f"] - m * 6.0 * np.sin(3 * res.t))) <= 1e-9
    # filtered speed: v' = 2 pi f_crit (v_ref - v)
    mdl = ac.Model("speed_filter")
    sp, mass = mdl.add(Speed("sp", f_crit=2.0, v_ref=3.0)), mdl.add(Mass("mass", m=m))
    mdl.connect(sp.flange, mass.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 0.5, x0={"sp.s": 0.0, "sp.v": 0.0}, n_points=26, **TIGHT)
    assert np.max(np.abs(res["mass.v"] - 3.0 * (1 - np.exp(-4 * math.pi * res.t)))) <= 1e-9


# -- sensors --------------------------------------------------------------------------------------------------
def test_sensors_on_a_uniformly_accelerated_mass():
    F, m = 3.0, 0.5
    mdl = ac.Model("sensors_tr")
    src = mdl.add(ConstantForce("src", f_constant=F))
    fs, ps, ms = mdl.add(ForceSensor("fs")), mdl.add(PowerSensor("ps")), mdl.add(MultiSensor("ms"))
    mass, fixed = mdl.add(Mass("mass", m=m)), mdl.add(Fixed("fixed"))
    absolute = [mdl.add(PositionSensor("pos")), mdl.add(SpeedSensor("speed")), mdl.add(AccSensor("acc"))]
    relative = [mdl.add(RelPositionSensor("rel_pos")), mdl.add(RelSpeedSensor("rel_speed")),
                mdl.add(RelAccSensor("rel_acc"))]
    mdl.connect(src.flange, fs.flange_a)
    mdl.connect(fs.flange_b, ps.flange_a)
    mdl.connect(ps.flange_b, ms.flange_a)
    mdl.connect(ms.flange_b, mass.flange_a)
    for s in absolute:
        mdl.connect(mass.flange_b, s.flange)
    for s in relative:
        mdl.connect(fixed.flange, s.flange_a)
        mdl.connect(mass.flange_b, s.flange_b)
    res = ac.simulate(ac.compile_model(mdl), 1.0, x0={"mass.s": 0.0, "mass.v": 0.0}, n_points=11, **TIGHT)
    t = res.t
    s, v, a = F * t ** 2 / (2 * m), F * t / m, F / m + 0 * t
    for name, exp in (("pos.s", s), ("speed.v", v), ("acc.a", a), ("rel_pos.s_rel", s), ("rel_speed.v_rel", v),
                      ("rel_acc.a_rel", a), ("fs.f", F + 0 * t), ("ms.f", F + 0 * t), ("ms.v", v),
                      ("ps.power", F * v), ("ms.power", F * v)):
        assert np.max(np.abs(res[name] - exp)) <= 1e-9 * max(1.0, np.max(np.abs(exp))), name


# -- energy balance -------------------------------------------------------------------------------------------
def test_energy_balance_of_a_mixed_model():
    """Work of the force = kinetic + potential energy change + integral of every element's loss_power.

        force -> m1 =[elastoGap]= m2 =[springDamper]= fixed, stop fixed -> m1, brake on m2, damper m1 -> fixed
    """
    mdl = ac.Model("energy_tr")
    src = mdl.add(Force("src", f=40.0 * ac.sin(6 * ac.t)))
    m1, m2 = mdl.add(Mass("m1", m=1.0)), mdl.add(Mass("m2", m=0.5))
    gap = mdl.add(ElastoGap("gap", c=5e3, d=20.0, s_rel0=0.3, n=1.5))
    sd = mdl.add(SpringDamper("sd", c=200.0, d=1.0, s_rel0=-0.35))
    stop = mdl.add(Stop("stop", s_min=-0.4, s_max=0.4, c=1e4, d=30.0))
    brake = mdl.add(Brake("brake", fn_max=8.0, peak=1.2, f_normalized=0.6 + 0.4 * ac.sin(2 * ac.t)))
    damper = mdl.add(Damper("damper", d=0.5))
    fixed = mdl.add(Fixed("fixed"))
    mdl.connect(src.flange, m1.flange_a)
    mdl.connect(m1.flange_b, gap.flange_a, stop.flange_b, damper.flange_b)
    mdl.connect(gap.flange_b, m2.flange_a)
    mdl.connect(m2.flange_b, sd.flange_a, brake.flange_a)
    mdl.connect(sd.flange_b, fixed.flange, stop.flange_a, damper.flange_a)
    res = ac.simulate(ac.compile_model(mdl), 2.0, x0={"m1.s": 0.0, "m1.v": 0.0, "m2.s": 0.35, "m2.v": 0.0},
                      t_eval=np.linspace(0, 2.0, 40001), method="DOP853", **TIGHT)
    t = res.t
    assert {"stuck", "forward", "backward"} <= set(res.modes["brake"])
    assert np.any(res["gap.contact"] == 1) and np.any(res["stop.f"] != 0)
    kinetic = 0.5 * 1.0 * res["m1.v"] ** 2 + 0.5 * 0.5 * res["m2.v"] ** 2
    pen = np.maximum(0.3 - res["gap.s_rel"], 0.0)
    s_stop = res["stop.s_rel"]
    over = np.maximum(s_stop - 0.4, 0.0) + np.maximum(-0.4 - s_stop, 0.0)
    potential = 5e3 * pen ** 2.5 / 2.5 + 0.5 * 1e4 * over ** 2 + 0.5 * 200.0 * (res["sd.s_rel"] + 0.35) ** 2
    work = cumulative_integral(t, res["src.f"] * res["m1.v"])
    dissipative = ("gap", "sd", "stop", "brake", "damper")
    for n in dissipative:
        assert np.min(res[f"{n}.loss_power"]) >= -1e-9, n
    losses = sum(cumulative_integral(t, res[f"{n}.loss_power"]) for n in dissipative)
    balance = work - (kinetic - kinetic[0]) - (potential - potential[0]) - losses
    assert abs(balance[-1]) <= 1e-6 * np.max(np.abs(work))
    assert losses[-1] > 0.1 * np.max(np.abs(work))
    # the same balance as powers, at every output point (no quadrature: the contact laws' kinks, which make no
    # events, limit the quadrature above to about 1e-6 of the work between the output points)
    v_gap, v_stop, v_sd = res["gap.v_rel"], res["stop.v_rel"], res["sd.v_rel"]
    d_potential = (-5e3 * pen ** 1.5 * v_gap + 1e4 * (np.maximum(s_stop - 0.4, 0.0) - np.maximum(-0.4 - s_stop, 0.0))
                   * v_stop + 200.0 * (res["sd.s_rel"] + 0.35) * v_sd)
    d_kinetic = 1.0 * res["m1.v"] * res["m1.a"] + 0.5 * res["m2.v"] * res["m2.a"]
    p_loss = sum(res[f"{n}.loss_power"] for n in dissipative)
    p_balance = res["src.f"] * res["m1.v"] - d_kinetic - d_potential - p_loss
    assert np.max(np.abs(p_balance)) <= 1e-9 * np.max(np.abs(res["src.f"] * res["m1.v"]))


# -- parameter checks -----------------------------------------------------------------------------------------
def compile_one(component):
    mdl = ac.Model("bad")
    mdl.add(component)
    return ac.compile_model(mdl)


@pytest.mark.parametrize("make, where", [
    (lambda: Mass("m", m=-1.0), r"m\.m = -1 kg violates m >= 0 kg"),
    (lambda: Spring("s", c=-5.0), r"s\.c = -5 N/m violates c >= 0 N/m"),
    (lambda: Damper("dp", d=-1.0), r"dp\.d"),
    (lambda: ElastoGap("g", c=1e3, d=1.0, n=0.5), r"g\.n = 0\.5 violates n >= 1"),
    (lambda: Stop("st", s_min=0.0, s_max=1.0, c=-1.0, d=0.0), r"st\.c"),
    (lambda: MassWithStops("ms", m=-2.0, s_min=0.0, s_max=1.0, c=1.0, d=0.0), r"ms\.m"),
    (lambda: Brake("b", fn_max=-1.0, f_normalized=1.0), r"b\.fn_max"),
    (lambda: Brake("b", fn_max=1.0, peak=0.5, f_normalized=1.0), r"b\.peak = 0\.5 violates peak >= 1"),
])
def test_out_of_bounds_parameters_raise_parameter_error_naming_the_component(make, where):
    with pytest.raises(ParameterError, match=where):
        compile_one(make())


def test_stop_limits_and_friction_table_are_checked():
    with pytest.raises(ParameterError, match=r"Stop 'st': s_min = 1 must be below s_max = 0\.5"):
        Stop("st", s_min=1.0, s_max=0.5, c=1.0, d=0.0)
    with pytest.raises(ParameterError, match=r"Brake 'b' mu_pos.*strictly increasing"):
        Brake("b", fn_max=1.0, mu_pos=((1.0, 0.5), (0.0, 0.4)))


# -- declarations ---------------------------------------------------------------------------------------------
CLASSES = [c for _, c in inspect.getmembers(tr, inspect.isclass)
           if issubclass(c, Component) and c.__module__ == tr.__name__]


def test_classes_are_exported():
    names = {c.__name__ for c in CLASSES}
    assert {"Mass", "Rod", "Fixed", "Spring", "Damper", "SpringDamper", "ElastoGap", "Stop", "MassWithStops",
            "Brake", "Force", "ConstantForce", "Position", "Speed", "PositionSensor", "SpeedSensor", "AccSensor",
            "ForceSensor", "PowerSensor", "MultiSensor", "RelPositionSensor", "RelSpeedSensor",
            "RelAccSensor"} <= names <= set(tr.__all__)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_declarations_have_units_docs_and_generated_sections(cls):
    assert cls._own_doc
    for name, decl in cls._declarations.items():
        assert decl.doc.strip(), f"{cls.__name__}.{name}"
        if isinstance(decl, ac.Connector):
            assert all(f.unit and f.doc for f in type(decl).fields().values())
        else:
            assert isinstance(decl.unit, str) and decl.unit.strip(), f"{cls.__name__}.{name} has no unit"
        assert f"\n{name} : " in "\n" + cls.__doc__, f"{cls.__name__}.{name} missing from the generated doc"
