"""Synchroniser actuation of a DCT (thesis ch. 3, figs 3.20-3.23): on/off solenoids moving a shift fork.

    supply --P[sequencer]A-- gallery --P[fill_a]A-- chamber a --P[vent_a]A-- tank
                   T                 \\--P[fill_b]A-- chamber b --P[vent_b]A-- tank
                  tank                   shift cylinder: [chamber a | piston + fork | chamber b] -> fork

The sequencing solenoid (a 3/2 on/off valve) connects the line pressure to the gallery of the four on/off
solenoids (2/2, normally closed), two per chamber of the double-acting shift cylinder: one fills the chamber
from the gallery, one vents it to the tank. A shift to +s (engage gear "A") opens fill_a and vent_b; a shift
to -s (gear "B") opens fill_b and vent_a; closing all four holds the fork, with the oil trapped. Every valve
has an exact switching delay and a first-order opening (acausal.library.actuators.OnOffSolenoidValve), so the
plots show the delay between command and pressure rise, the chamber filling and the fork travel to its stop.

The valve arrangement is INFERRED from the thesis' list of figures (four on/off solenoids and a sequencing
solenoid feeding a double-acting shift cylinder); all numbers are PLACEHOLDERS
(acausal.models.params.hydraulics), NOT the thesis' Tables 3.1-3.2.
"""

from __future__ import annotations

import acausal as ac
from acausal import Piecewise, t
from acausal.library.hydraulic import DoubleActingCylinder, PressureSource, Tank, Volume
from acausal.library.actuators import OnOffSolenoidValve
from acausal.models.params.hydraulics import HYDRAULICS, ClutchHydraulics

#: Command schedule [s]: (on, off) instants of each solenoid.
SCHEDULE = {
    "sequencer": (0.01, 0.70),
    "fill_a": (0.03, 0.22), "vent_b": (0.03, 0.22),      # shift to +s (gear A)
    "fill_b": (0.30, 0.60), "vent_a": (0.30, 0.60),      # shift through neutral to -s (gear B)
}

# No max_step: the events are time events, and without a step limit BDF takes 1410 steps instead of 1971 with
# end-state and trajectory errors no larger (`benchmarks/run_settings.py --models synchroniser_actuation`).
RUN = dict(t_end=0.75, method="BDF", rtol=1e-6,
           plot=[["sequencer.u", "fill_a.u", "fill_b.u"],
                 ["sequencer.y", "fill_a.y", "vent_a.y", "fill_b.y", "vent_b.y"],
                 ["gallery.p", "shift.chamber_a.p", "shift.chamber_b.p"],
                 ["shift.piston.s"], ["shift.piston.v"]])


def window(t_on: float, t_off: float):
    """The command 1 for t_on <= t < t_off, else 0 (an expression of time: its switching instants are time events)."""
    return Piecewise((0, t < t_on), (1, t < t_off), (0, True))


def circuit(m: ac.Model, *, schedule: dict = SCHEDULE, p: ClutchHydraulics = HYDRAULICS,
            s_max: float | None = None, runtime_line_pressure: bool = False) -> DoubleActingCylinder:
    """Add the solenoids, gallery and shift cylinder to `m`; returns the cylinder (its `flange` is the fork).

    `s_max` moves the cylinder's upper end stop (e.g. beyond a synchroniser's own end stop);
    `runtime_line_pressure` feeds the supply from a Constant block "line_pressure" (its `k` a runtime parameter,
    so a sweep can vary the line pressure without recompiling)."""
    fl, v, sc = p.fluid, p.onoff, p.shift
    valve = dict(fluid=fl, A_max=v.A_max, Cd=v.Cd, t_on=v.t_on, t_off=v.t_off, T_v=v.T_v)
    if runtime_line_pressure:
        from acausal.library.blocks import Constant
        supply = m.add(PressureSource("supply"))
        line = m.add(Constant("line_pressure", k=p.line_pressure))
        m.connect(line.y, supply.p_ref)
    else:
        supply = m.add(PressureSource("supply", p_ref=p.line_pressure))
    tank = m.add(Tank("tank"))
    seq = m.add(OnOffSolenoidValve("sequencer", u=window(*schedule["sequencer"]), **valve))
    gallery = m.add(Volume("gallery", fluid=fl, V=sc.V_gallery))
    onoff = {name: m.add(OnOffSolenoidValve(name, three_way=False, u=window(*schedule[name]), **valve))
             for name in ("fill_a", "vent_a", "fill_b", "vent_b")}
    shift = m.add(DoubleActingCylinder("shift", fluid=fl, A_a=sc.A_a, A_b=sc.A_b, V_a0=sc.V_a0, V_b0=sc.V_b0,
                                       m=sc.m, d=sc.d, k=sc.k, s_min=sc.s_min,
                                       s_max=sc.s_max if s_max is None else s_max, c_stop=sc.c_stop,
                                       d_stop=sc.d_stop))
    m.connect(supply.port, seq.port_P)
    m.connect(seq.port_T, tank.port, onoff["vent_a"].port_A, onoff["vent_b"].port_A)
    m.connect(seq.port_A, gallery.port, onoff["fill_a"].port_P, onoff["fill_b"].port_P)
    m.connect(onoff["fill_a"].port_A, onoff["vent_a"].port_P, shift.port_a)
    m.connect(onoff["fill_b"].port_A, onoff["vent_b"].port_P, shift.port_b)
    return shift


def model(*, schedule: dict = SCHEDULE, p: ClutchHydraulics = HYDRAULICS, synchroniser=None,
          gear: int = 3) -> ac.Model:
    """The shift cylinder circuit with its five solenoids commanded by `schedule` (name -> (t_on, t_off)).

    synchroniser=None (default): the fork travels stop to stop (s_min/s_max of the cylinder). A
    SynchroniserGeometry (acausal.models.params.synchroniser), or True for the placeholder one, puts the real
    synchroniser load on the +s side instead: the fork pushes the sleeve of a Synchroniser "sync" for gear A
    (= `gear` preselected at an upshift: free side and hub speed of acausal.models.synchroniser_engagement),
    the cylinder's +s stop moves 1 mm beyond the synchroniser's end stop, and the shift back through neutral
    is the synchroniser's reverse path (engaged -> disengaging -> neutral). The -s side (gear B) keeps the
    stop-to-stop travel. The cylinder mass (piston, rod, fork and sleeve) and the synchroniser's own sleeve
    mass both count (the sleeve's 0.05 kg is small against 0.6 kg).
    """
    m = ac.Model("synchroniser_actuation")
    if synchroniser is None:
        circuit(m, schedule=schedule, p=p)
        return m
    from acausal.library.blocks import Constant
    from acausal.library.rotational import ConstantTorque, Speed
    from acausal.library.synchroniser import Synchroniser
    from acausal.models.params.synchroniser import ENGAGEMENT, GEOMETRY
    from acausal.models.synchroniser_engagement import PresetInertia
    geometry = GEOMETRY if synchroniser is True else synchroniser
    e = ENGAGEMENT
    w_gear0, w_hub = e.speeds(gear, "up")
    shift = circuit(m, schedule=schedule, p=p, s_max=geometry.s_end + 1e-3)
    sync = m.add(Synchroniser("sync", **geometry.kwargs()))
    free = m.add(PresetInertia("free_side", J=e.J_free(gear), w_start=w_gear0))
    drag = m.add(ConstantTorque("drag", tau_constant=-e.drag_torque))
    hub_speed = m.add(Constant("hub_speed", k=w_hub))
    hub = m.add(Speed("hub", exact=True))
    m.connect(hub_speed.y, hub.w_ref)
    m.connect(hub.flange, sync.hub)
    m.connect(sync.gear, free.flange_a)
    m.connect(free.flange_b, drag.flange)
    m.connect(shift.flange, sync.sleeve)
    return m
