"""A friction element that breaks away while another element of its rank-deficient stuck group still holds
the body slides at zero speed at its torque limit; its stick guard must not fire on the dense output's
round-off (the case `REDUNDANT_STUCK_PAIR` of tests/reference/test_generated_topologies.py, which chattered).

Model: j0 (J = 1 kg m^2, w0 = 1 rad/s) -- spring c = 10 N m/rad -- j1 (J = 1) -- IdealGear ratio -2 -- j2 (J = 1);
clutch g0 from j1 to ground, clutch g1 from j2 to ground, each mu = 0.5, fn = 1 N, cgeo = 1 m (capacity
0.5 N m). Closed form, by hand: while j1 and j2 are held, j0 oscillates on the spring, phi = sin(W t) / W,
spring torque tau = c phi = sqrt(10) sin(W t), W = sqrt(c / J) = sqrt(10) rad/s. The clutches hold j1
against tau with g0's torque t0 on j1 and g1's t1 on j2, t0 + t1 / 2 = tau up to signs (the gear: a torque t1
on j2 is t1 / 2 on j1); the stuck pair is split by minimum norm, |t0| = 0.8 |tau|, |t1| = 0.4 |tau|. So g0
reaches its capacity 0.5 at |tau| = 0.625 and breaks away; then it transmits 0.5 sliding at zero speed while
g1 holds the rest, |t1| = 2 (|tau| - 0.5), until |tau| = 0.5 + 0.5 / 2 = 0.75, the pair's capacity: g1 breaks
away and the body moves. Energy: the initial kinetic energy 0.5 J is the kinetic and spring energy at the end
plus the clutches' dissipation.
"""

from __future__ import annotations

import math

import numpy as np

import acausal as ac
from acausal.library.rotational import Clutch, Fixed, IdealGear, Inertia, SpringDamper

W = math.sqrt(10.0)


def pair():
    m = ac.Model("held_pair")
    j0, j1, j2 = (m.add(Inertia(f"j{k}", J=1.0)) for k in range(3))
    spring = m.add(SpringDamper("spring", c=10.0, d=0.0))
    gear = m.add(IdealGear("gear", ratio=-2.0))
    m.connect(j0.flange_b, spring.flange_a)
    m.connect(spring.flange_b, j1.flange_a)
    m.connect(j1.flange_b, gear.flange_a)
    m.connect(gear.flange_b, j2.flange_a)
    for k, j in ((0, j1), (1, j2)):
        c = m.add(Clutch(f"g{k}", mu_pos=((0.0, 0.5), (50.0, 0.5)), fn_max=1.0, cgeo=1.0, f_normalized=1.0))
        f = m.add(Fixed(f"fix{k}"))
        m.connect(j.flange_b, c.flange_a)
        m.connect(c.flange_b, f.flange)
    return ac.compile_model(m)


def test_held_element_slides_at_its_limit_until_the_pair_breaks_away():
    cm = pair()
    res = ac.simulate(cm, 0.1, x0={"j0.w": 1.0, "j1.w": 0.0}, rtol=1e-7, atol=1e-9, n_points=4001)
    t1 = math.asin(0.625 / W) / W              # g0 at its capacity under the minimum-norm split
    t2 = math.asin(0.75 / W) / W               # the pair's capacity
    ev = [(e.component, e.from_mode, e.to_mode) for e in res.events]
    assert [c for c, *_ in ev] == ["g0", "g1"] and all(a == "stuck" for _, a, _ in ev), ev
    assert abs(res.events[0].t - t1) < 1e-7 and abs(res.events[1].t - t2) < 1e-7
    t = res.t
    tau = np.abs(res["spring.tau"])
    before = (t > 0.01) & (t < t1 - 1e-4)
    assert np.allclose(np.abs(res["g0.tau"][before]), 0.8 * tau[before], rtol=1e-9, atol=1e-12)
    assert np.allclose(tau[before], W * np.sin(W * t[before]), rtol=1e-6)
    between = (t > t1 + 1e-4) & (t < t2 - 1e-4)
    assert between.sum() > 100
    assert np.allclose(np.abs(res["g0.tau"][between]), 0.5, rtol=1e-12)        # sliding at its limit
    assert np.allclose(np.abs(res["g1.tau"][between]), 2.0 * (tau[between] - 0.5), rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(res["j1.w"][between])) < 1e-12                         # held at rest
    assert np.allclose(tau[between], W * np.sin(W * t[between]), rtol=1e-6)
    after = t > t2 + 1e-3
    assert np.min(np.abs(res["j1.w"][after])) > 0                               # both slide
    # energy: kinetic + spring at the end + dissipated = 0.5 J at the start
    J = 1.0
    kin = 0.5 * J * (res["j0.w"] ** 2 + res["j1.w"] ** 2 + res["j2.w"] ** 2)
    spring = 0.5 * 10.0 * res["spring.phi_rel"] ** 2
    loss = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (
        (res["g0.loss_power"] + res["g1.loss_power"])[1:] + (res["g0.loss_power"] + res["g1.loss_power"])[:-1]))])
    total = kin + spring + loss
    assert abs(total[0] - 0.5) < 1e-12
    assert loss[-1] > 1e-5                                   # it did dissipate (1.4e-5 J after t2)
    assert np.max(np.abs(total - 0.5)) < 1e-3 * loss[-1]     # balance to 0.1 % of the dissipation
    assert np.min(res["g0.loss_power"] + res["g1.loss_power"]) > -1e-15                # no clutch makes energy
