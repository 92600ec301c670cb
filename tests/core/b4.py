"""Benchmark B4 of the shared benchmark README (benchmarks/peers.py states it): two inertias and a stick-slip
clutch with a normal-force ramp, and the README's reference values. Used by the segment, guard-vector and
compiled-segment tests."""

from __future__ import annotations

import acausal as ac
from acausal.library.rotational import Clutch, Damper, Fixed, Inertia, Torque

W_END = 70.178203                                              # final w1 = w2 [rad/s]
SWITCHES = (0.58725, 0.61077, 0.74183, 0.79075, 0.81722, 0.92744)  # clutch mode changes [s]
X0 = {"j1.w": 100.0, "j2.w": 0.0}


def stick_slip():
    """J1 = 0.01 driven by 4 + 30 sin(2 pi 5 t); J2 = 0.02 with a viscous load d = 0.05 to ground; clutch
    normal force 500 min(t, 1) N, R = 0.1 m, mu = 0.30 sliding, 0.35 static."""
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
    return ac.compile_model(m)
