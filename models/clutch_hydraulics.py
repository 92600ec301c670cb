"""Clutch actuation hydraulics of a DCT (thesis ch. 3, figs 3.12-3.19): VFS valves filling two clutch pistons.

    command_k -> vfs_k.i_cmd                       (k = 1, 2: the odd and the even clutch)
    supply (line pressure) --P[vfs_k]A-- feed_k (orifice) -- clutch_k (piston chamber | piston) -- pack_k
                                  T
                                  tank

Each VFS regulates its control pressure in proportion to the coil current (after the current lag and the
transport delay, see acausal.library.actuators.VariableForceSolenoid). The clutch piston first travels
against its preloaded return spring until it takes up the pack clearance (the *fill phase*: pressure stays
near the spring pressure F_rs0/A_p while the chamber fills), then the pack is squeezed and the pressure
rises to the regulated value; pack_k.f_n is the clutch normal force. The thesis' figure captions drive clutch 1
with current steps of 0.6 A and 0.7 A (Figures 3.15, 3.16), clutch 2 with 0.6 A and 1.4 A (Figures 3.17, 3.18)
and clutch 1 with a ramp (Figure 3.19); `SCENARIOS` runs them in pairs, clutch 1 from 0.05 s and clutch 2 from
0.35 s.

All numbers are PLACEHOLDERS (`ClutchHydraulics` in acausal.models.params.hydraulics, part of the transmission
record acausal.models.params.transmission: INFERRED magnitudes and one FOUND public MathWorks value), NOT the
thesis' Tables 3.1-3.2.
"""

from __future__ import annotations

import acausal as ac
from acausal.library.blocks import Ramp, Step
from acausal.library.actuators import ClutchPack
from acausal.library.hydraulic import Cylinder, Orifice, PressureSource, Tank
from acausal.library.actuators import VariableForceSolenoid
from acausal.models.params.hydraulics import HYDRAULICS, ClutchHydraulics

#: The thesis' input cases (figure captions 3.15-3.19): (kind, current [A]) for clutch 1 (from 0.05 s) and
#: clutch 2 (from 0.35 s; run them with t_end = 0.7 s). The two circuits are identical up to the clutch packs,
#: so the same command at the same instant would make their state events coincide exactly.
SCENARIOS = {
    "step_0.6A": dict(command1=("step", 0.6), command2=("step", 0.6), t_start=(0.05, 0.35)),      # 3.15, 3.17
    "step_0.7A_1.4A": dict(command1=("step", 0.7), command2=("step", 1.4), t_start=(0.05, 0.35)),  # 3.16, 3.18
    "ramp": dict(command1=("ramp", 1.4), command2=("ramp", 1.4), t_start=(0.05, 0.35), ramp_duration=0.25),  # 3.19
}

RUN = dict(t_end=0.5, method="BDF", rtol=1e-6, max_step=2e-3,
           # at rest: spools on their lower stops, pistons pressed into their seats by the return-spring preload
           x0={"vfs1.spool.s": HYDRAULICS.vfs.s_min, "vfs2.spool.s": HYDRAULICS.vfs.s_min,
               "clutch1.piston.s": -HYDRAULICS.clutch1.F_rs0 / HYDRAULICS.clutch1.c_stop,
               "clutch2.piston.s": -HYDRAULICS.clutch2.F_rs0 / HYDRAULICS.clutch2.c_stop},
           plot=[["command1.y", "vfs1.current.y", "vfs1.magnet.i", "command2.y", "vfs2.current.y", "vfs2.magnet.i"],
                 ["vfs1.spool.s", "vfs2.spool.s"],
                 ["vfs1.feedback.p", "clutch1.chamber.p", "vfs2.feedback.p", "clutch2.chamber.p"],
                 ["clutch1.piston.s", "clutch2.piston.s"],
                 ["pack1.f_n", "pack2.f_n"]])


def model(*, command1=("step", 0.7), command2=("ramp", 1.4), t_start=(0.05, 0.05), ramp_duration: float = 0.3,
          p: ClutchHydraulics = HYDRAULICS) -> ac.Model:
    """Both clutch circuits; `command_k` is ("step", current) or ("ramp", final current), applied at
    t_start[k - 1] [s]."""
    m = ac.Model("clutch_hydraulics")
    supply = m.add(PressureSource("supply", p_ref=p.line_pressure))
    tank = m.add(Tank("tank"))
    for k, (cmd, c, t0) in enumerate(((command1, p.clutch1, t_start[0]), (command2, p.clutch2, t_start[1])),
                                     start=1):
        kind, current = cmd
        if kind == "step":
            src = m.add(Step(f"command{k}", height=current, start_time=t0))
        elif kind == "ramp":
            src = m.add(Ramp(f"command{k}", height=current, duration=ramp_duration, start_time=t0))
        else:
            raise ac.ModelError(f"clutch_hydraulics: command{k} kind {kind!r} is not 'step' or 'ramp'")
        vfs = m.add(VariableForceSolenoid(f"vfs{k}", fluid=p.fluid, **p.vfs.kwargs()))
        feed = m.add(Orifice(f"feed{k}", fluid=p.fluid, Cd=c.Cd_feed, A=c.A_feed))
        cyl = m.add(Cylinder(f"clutch{k}", fluid=p.fluid, A=c.A_p, V_dead=c.V_dead, m=c.m_p, d=c.d_p,
                             stroke=c.stroke, c_stop=c.c_stop, d_stop=c.d_stop))
        pack = m.add(ClutchPack(f"pack{k}", F_rs0=c.F_rs0, k_rs=c.k_rs, x_gap=c.x_gap, k1=c.k1, k3=c.k3,
                                d_pack=c.d_pack))
        m.connect(src.y, vfs.i_cmd)
        m.connect(supply.port, vfs.port_P)
        m.connect(vfs.port_T, tank.port)
        m.connect(vfs.port_A, feed.port_a)
        m.connect(feed.port_b, cyl.port_a)
        m.connect(cyl.flange, pack.flange)
    return m


def scenario(name: str, **kw) -> ac.Model:
    """The model for one of the thesis' input cases (`SCENARIOS`)."""
    if name not in SCENARIOS:
        raise ac.ModelError(f"clutch_hydraulics: no scenario {name!r}", hint=f"one of {', '.join(SCENARIOS)}")
    return model(**{**SCENARIOS[name], **kw})
