"""The meshed dog teeth of acausal.library.synchroniser with backlash (b_teeth > 0: the MSL ElastoBacklash law)
against closed forms and an independent model.

Rig: a free hub inertia J_h -- a synchroniser started engaged (sleeve held on its end stop) -- a free gear
inertia J_g, optionally a constant torque T on the gear. Relative angle D = phi_rel - phi_lock (phi_lock = 0
at the start). Checks: (a) free flight through the gap at constant relative speed, contact at the closed-form
instant (b/2 - D0) / w_rel0, a located event; (b) an undamped impact is elastic: the relative speed reverses
with the same magnitude after the closed-form contact time pi sqrt(J_eff / c) (J_eff = J_h (J_g + J_ring) /
(J_h + J_g), derived from the component's equations), energy conserved; (c) with damping and a driving torque
the gear rattles and settles on the drive flank: each flight through the gap follows the ballistic closed
form between located events, the contact never pulls, the energy balance work = stored + dissipated closes
(the no-pulling law's released energy inside loss_power), the final teeth torque is T J_h / (J_h + J_g);
(d) b_teeth = 0 is the plain spring-damper: the same trajectory as hub -- SpringDamper(c, d) -- gear.
"""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import acausal as ac
from acausal.lang.modes import Mode
from acausal.library.rotational import ConstantTorque, Inertia, SpringDamper
from acausal.library.synchroniser import PHASES, Synchroniser
from acausal.library.translational import Force

J_H, J_G, C, B = 0.02, 0.01, 1.0e5, 0.02
#: blocker-ring inertia of the energy checks: negligible (the component takes the ring relative to the hub, exact
#: for a hub at constant speed only; J_ring = 0 exactly makes the engaged equations singular)
JR0 = 1e-9
TIGHT = dict(rtol=1e-10, atol=1e-12, max_step=2e-4)


class MeshedSynchroniser(Synchroniser):
    """A Synchroniser that starts engaged (as dct_shift_15dof.EngagedSynchroniser)."""

    phase = Mode(*PHASES, start="engaged", doc="Engagement phase (starts engaged)")


def rig(T=0.0, name="dog_rig"):
    """hub inertia -- meshed synchroniser (runtime c_teeth, d_teeth, b_teeth, J_ring) -- gear inertia, torque T on
    the gear; the sleeve held on its end stop by 100 N (no detent)."""
    m = ac.Model(name)
    hub = m.add(Inertia("hub", J=J_H))
    sy = m.add(MeshedSynchroniser("sync", c_teeth=C, d_teeth=0.0, b_teeth=B, J_ring=JR0, F_detent=0.0))
    gear = m.add(Inertia("gear", J=J_G))
    drive = m.add(ConstantTorque("drive", tau_constant=T))
    hold = m.add(Force("hold", f=100.0))
    m.connect(hub.flange_b, sy.hub)
    m.connect(sy.gear, gear.flange_a)
    m.connect(gear.flange_b, drive.flange)
    m.connect(hold.flange, sy.sleeve)
    return ac.compile_model(m)


def start(D0, w0, w_hub=100.0):
    """x0: engaged (s = s_end, v = 0), teeth at D0 from the gap centre, relative speed w0."""
    return {"sync.s": Synchroniser("x").value("s_end"), "sync.v": 0.0, "sync.phi_rel": D0, "sync.w_rel": w0,
            "hub.phi": 0.0, "hub.w": w_hub}


def events(res):
    """Indices i of located events: res.t[i] == res.t[i + 1]."""
    return np.flatnonzero(np.diff(res.t) == 0)


def angle(res):
    return res["sync.phi_rel"] - res["sync.phi_lock"]


@pytest.fixture(scope="module")
def free_rig():
    return rig(0.0)


@pytest.fixture(scope="module")
def driven_rig():
    return rig(20.0, name="dog_rig_driven")


# -- (a) free flight ----------------------------------------------------------------------------------------------
def test_free_flight_through_the_gap_meets_the_flank_at_the_closed_form_instant(free_rig):
    D0, w0 = -0.004, 3.0
    res = ac.simulate(free_rig, 0.01, x0=start(D0, w0), **TIGHT)
    assert set(res.modes["sync"]) == {"engaged"}
    t_hit = (B / 2 - D0) / w0                                     # 4.667 ms
    gap = res.t < t_hit - 1e-9
    # in the gap: no teeth torque, both bodies coast (constant speeds)
    assert np.all(res["sync.tau_teeth"][gap] == 0.0)
    assert np.allclose(res["sync.w_rel"][gap], w0, rtol=0, atol=1e-12)
    assert np.allclose(res["hub.w"][gap], 100.0, rtol=0, atol=1e-12)
    ev = events(res)
    assert len(ev) >= 1
    assert res.t[ev[0]] == pytest.approx(t_hit, abs=1e-10)
    assert angle(res)[ev[0]] == pytest.approx(B / 2, abs=1e-10)
    # after it the teeth push (gear leads: tau_teeth > 0 decelerates the gear, accelerates the hub)
    after = res.t > t_hit + 1e-6
    assert np.all(res["sync.tau_teeth"][after & (angle(res) > B / 2)] > 0)


# -- (b) elastic impact -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("J_ring", [JR0, 5e-4])
def test_undamped_impact_is_elastic(free_rig, J_ring):
    D0, w0 = 0.0, 2.0
    J_eff = J_H * (J_G + J_ring) / (J_H + J_G)
    t_in = (B / 2) / w0
    t_contact = math.pi * math.sqrt(J_eff / C)
    t_end = t_in + t_contact + 0.003
    res = ac.simulate(free_rig, t_end, x0=start(D0, w0), params={"sync.J_ring": J_ring}, **TIGHT)
    ev = events(res)
    hits = [float(res.t[i]) for i in ev]
    assert len(hits) == 2, hits                               # contact made, contact lost
    assert hits[0] == pytest.approx(t_in, abs=1e-10)
    assert hits[1] - hits[0] == pytest.approx(t_contact, rel=1e-6)
    # relative speed reversed, same magnitude; flying back through the gap at constant speed
    back = res.t > hits[1] + 1e-6
    assert np.allclose(res["sync.w_rel"][back], -w0, rtol=1e-6)
    assert np.all(res["sync.tau_teeth"][back] == 0.0)
    # momentum of hub, gear and ring (J_h w_h + J_g w_g + J_ring w_rel) is conserved by the component's equations
    p = J_H * res["hub.w"] + J_G * res["gear.w"] + J_ring * res["sync.w_rel"]
    assert np.ptp(p) < 1e-9 * abs(p[0])
    if J_ring == JR0:
        # energy: kinetic + teeth spring energy c/2 (|D| - b/2)^2 constant, no loss
        E = (0.5 * J_H * res["hub.w"] ** 2 + 0.5 * J_G * res["gear.w"] ** 2
             + 0.5 * C * np.maximum(np.abs(angle(res)) - B / 2, 0.0) ** 2)
        assert np.ptp(E) < 1e-8 * E[0]
        assert np.max(np.abs(res["sync.loss_power"])) < 1e-6
        assert np.allclose(0.5 * C * res["sync.teeth_deflection"] ** 2,
                           0.5 * C * np.maximum(np.abs(angle(res)) - B / 2, 0.0) ** 2, rtol=1e-12, atol=1e-15)


# -- (c) damping, rattle, energy balance --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rattle(driven_rig):
    """T = 20 N m on the gear from the gap centre, the gear lagging by 8 rad/s; d_teeth = 10 (zeta ~ 0.2):
    it crosses the gap to the coast flank (T decelerates the lag: it arrives at sqrt(64 - 2 (T/J_g) b/2) =
    4.9 rad/s), bounces off, crosses to the drive flank, rattles there and settles."""
    return ac.simulate(driven_rig, 0.1, x0=start(0.0, -8.0), params={"sync.d_teeth": 10.0}, **TIGHT)


def test_rattle_follows_ballistic_flights_and_never_pulls(rattle):
    res = rattle
    D, w = angle(res), res["sync.w_rel"]
    ev = events(res)
    assert len(ev) >= 6                                       # several contact changes
    assert np.allclose(np.abs(D[ev]), B / 2, rtol=0, atol=1e-10)
    # the located instants bracket the flights: from a loss (or the start) to the next regain, with no teeth
    # torque the relative acceleration is T / J_g (the hub coasts): D(t) = D_l + w_l s + T/(2 J_g) s^2
    a_gap = 20.0 / J_G
    marks = [0] + list(ev)
    flights = 0
    for i0, i1 in zip(marks[:-1], marks[1:]):
        inside = slice(i0 + 1, i1 + 1)
        if not np.all(np.abs(D[inside]) <= B / 2 + 1e-10):
            continue                                          # a contact phase
        s_ = res.t[i1] - res.t[i0]
        D1 = D[i0] + w[i0] * s_ + 0.5 * a_gap * s_ ** 2
        # (to 1e-5 of b/2: the integration error of the located instants; a 1 % error of the acceleration over
        # a 1 ms flight would be 1e-5 rad)
        assert D1 == pytest.approx(D[i1], abs=1e-7)
        assert w[i1] == pytest.approx(w[i0] + a_gap * s_, abs=1e-5)
        flights += 1
    assert flights >= 3
    # the first flight ends on the coast flank at the closed-form speed
    assert D[ev[0]] < 0 and w[ev[0]] == pytest.approx(-math.sqrt(8.0 ** 2 - 2 * a_gap * B / 2), rel=1e-6)
    # pushes only
    assert np.all(res["sync.tau_teeth"][D > B / 2] >= -1e-9) and np.all(res["sync.tau_teeth"][D < -B / 2] <= 1e-9)
    # damping never larger than the spring torque: |tau| <= 2 |tau_c| in contact
    tc = C * res["sync.teeth_deflection"]
    assert np.all(np.abs(res["sync.tau_teeth"]) <= 2 * np.abs(tc) + 1e-9)
    # settled on the drive flank: the teeth pass the hub its share of T, T J_h / (J_h + J_g) (common
    # acceleration T / (J_h + J_g))
    assert D[-1] > B / 2
    assert res["sync.tau_teeth"][-1] == pytest.approx(20.0 * J_H / (J_H + J_G), rel=1e-4)
    # contact lost on both flanks: the coast flank (first landing) and the drive flank (bounces)
    assert np.any(D[ev] < 0) and np.any(D[ev] > 0)


def test_rattle_energy_balance(rattle):
    res = rattle

    def integral(y):
        return cumulative_trapezoid(y, res.t, initial=0.0)[-1]
    work = integral(20.0 * res["gear.w"])
    E = (0.5 * J_H * res["hub.w"] ** 2 + 0.5 * J_G * res["gear.w"] ** 2
         + 0.5 * C * np.maximum(np.abs(angle(res)) - B / 2, 0.0) ** 2)
    diss = integral(res["sync.loss_power"])
    assert diss > 0.1                         # the relative kinetic energy at the start is 0.5 J_eff w0^2 = 0.21 J
    assert abs(work - (E[-1] - E[0]) - diss) < 1e-6 * work
    # the loss power is never negative (damping + energy released by the no-pulling law)
    assert np.min(res["sync.loss_power"]) > -1e-9


def test_no_pulling_law_releases_energy_into_the_loss(driven_rig):
    """A heavily damped contact (d_teeth = 2000, zeta ~ 40) opening: the damping would pull, the law gives zero
    torque while the teeth are still deflected; the spring energy they lose then is in loss_power."""
    x0 = start(B / 2 + 2e-4, -5.0)            # in contact, deflected 0.2 mrad, separating at 5 rad/s
    res = ac.simulate(driven_rig, 1e-4, x0=x0, params={"sync.d_teeth": 2000.0}, **dict(TIGHT, max_step=1e-6))
    D = angle(res)
    opening = D > B / 2
    assert opening.sum() > 3
    assert np.max(np.abs(res["sync.tau_teeth"][opening])) < 1e-9 * C * 2e-4     # 0 up to round-off
    released = res["sync.loss_power"][opening]
    assert np.allclose(released, -C * (D[opening] - B / 2) * res["sync.w_rel"][opening], rtol=1e-9)
    assert np.all(released > 0)


# -- (d) b_teeth = 0: the plain spring-damper -----------------------------------------------------------------------
def test_zero_backlash_is_the_spring_damper():
    cm = rig(20.0, name="dog_rig_zero")
    pd = {"sync.b_teeth": 0.0, "sync.d_teeth": 3.0}
    grid = np.linspace(0.0, 0.05, 2001)
    res = ac.simulate(cm, 0.05, x0=start(1e-3, -3.0), params=pd, t_eval=grid, **TIGHT)
    m = ac.Model("spring_damper_rig")
    hub = m.add(Inertia("hub", J=J_H))
    sd = m.add(SpringDamper("sd", c=C, d=3.0))
    gear = m.add(Inertia("gear", J=J_G))
    drive = m.add(ConstantTorque("drive", tau_constant=20.0))
    m.connect(hub.flange_b, sd.flange_a)
    m.connect(sd.flange_b, gear.flange_a)
    m.connect(gear.flange_b, drive.flange)
    ref = ac.simulate(ac.compile_model(m), 0.05, x0={"sd.phi_rel": 1e-3, "sd.w_rel": -3.0, "hub.phi": 0.0,
                                                      "hub.w": 100.0}, t_eval=grid, **TIGHT)
    assert len(events(res)) == 0                              # no contact events without backlash
    assert len(res.t) == len(ref.t) == len(grid)
    for a, b in (("sync.phi_rel", "sd.phi_rel"), ("sync.w_rel", "sd.w_rel"), ("hub.w", "hub.w"),
                 ("gear.w", "gear.w")):
        ya, yb = res[a], ref[b]
        # two independent integrations of the same ODE (30 periods at rtol 1e-10)
        assert np.max(np.abs(ya - yb)) < 1e-6 * np.max(np.abs(yb)), a
    # the teeth torque is the spring-damper's torque (both c (phi_gear - phi_hub) + d w_rel)
    assert np.allclose(res["sync.tau_teeth"], ref["sd.tau"],
                       rtol=0, atol=1e-5 * np.max(np.abs(ref["sd.tau"])))
    assert np.allclose(res["sync.loss_power"], 3.0 * res["sync.w_rel"] ** 2, rtol=1e-9, atol=1e-9)
