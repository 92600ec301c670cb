"""Cross-domain actuators of the transmission hydraulics: the variable force solenoid (a direct-acting
proportional pressure valve), the on/off solenoid valve and the clutch pack seen from its piston.

INFERRED models (shared/physics/dct_physics.md sections 3.3-3.5):

- `ProportionalSolenoid`: force characteristic over current.
- `VariableForceSolenoid`: current lag, transport delay, spool with spring and feedback area, damper chamber.
- `OnOffSolenoidValve`: exact switching delay and first-order opening.
- `ClutchPack`: wet clutch pack seen from its actuating piston: return spring, clearance and pack stiffness.

The piston travel x (the flange position, 0 at rest against the piston's seat) first compresses the preloaded
return spring only (the fill phase: the clearance x_gap between piston and plates is taken up), then also
the plate pack, whose stiffness hardens as the friction linings and separator plates flatten. The pack force
is the clutch normal force F_n, an output to drive a friction clutch. INFERRED law, dct_physics.md
section 3.4:

    F_rs = F_rs0 + k_rs*x,     F_pack = k1*delta + k3*delta**3 (+ clipped damping) for delta = x - x_gap > 0,
    flange force F_rs + F_pack,  F_n = F_pack.

In steady state after the fill, F_n = p*A_p - F_rs0 - k_rs*x (pressure p on a piston of area A_p).
"""

from __future__ import annotations

import math

from acausal import Component, Composite, Eq, Input, Option, Output, Parameter, TranslationalFlange, Variable, der, sqrt
from acausal.errors import ModelError
from acausal.lang.functions import check_table, interp_table, reg_sqrt
from acausal.lang.modes import Mode, Transition
from acausal.library.blocks import FirstOrder
from acausal.library.hydraulic import (PartialFluid, Piston, PistonChamber, Port, Restriction, SpoolValve,
                                       contact_force, positive_part)

Flange = TranslationalFlange


class ProportionalSolenoid(Component):
    """Solenoid whose force is a characteristic curve over current: F_m = table(i), pushing the flange in +s.

    The table (rows current [A], force [N]) is interpolated linearly and continued linearly outside (the MSL
    table rule); the force-stroke dependence of a VFS magnet is neglected (designs aim at a flat
    force-stroke curve over the working stroke).
    """

    flange = Flange(doc="Armature / push pin (receives +F_m)")
    force_table = Option(doc="Rows (current [A], force [N]), currents increasing")
    i = Input(unit="A", doc="Coil current")
    F_m = Variable(unit="N", doc="Magnetic force")

    def setup(self):
        self._tab = check_table(self.force_table, f"ProportionalSolenoid '{self.name}' force_table")

    def structure_key(self):
        return (tuple(map(tuple, self._tab.tolist())),)

    def equations(self):
        return [*super().equations(), Eq(self.F_m, interp_table(self._tab, self.i)), Eq(self.flange.f, -self.F_m)]


class VariableForceSolenoid(PartialFluid, Composite):
    """Direct-acting proportional pressure valve driven by a variable force solenoid (VFS).

    Signal path: i_cmd -> current lag T_i (coil current, `current.y`) -> transport delay T_d (`delay_k`) ->
    force characteristic F_m(i) (`magnet`) on the spool. Spool (`spool`, a `Piston`):
        m*a = F_m - k*(s + x0) - d*v - p_A*A_fb + p_d*A_d + F_flow + F_stops,
    where x0 is the spring preload travel, p_A the control pressure acting on the feedback area A_fb
    (`feedback` chamber on the control port) and p_d the pressure of the damper chamber (`damper`, volume
    V_d + A_d*s), which breathes to the tank through the laminar damping restriction (d_damp, L_damp): a
    velocity-proportional damping force A_d**2/G_damp*v at low frequency. In steady state (p_d = 0) and with
    negligible flow force
        p_A = (F_m(i) - k*(s + x0))/A_fb          (dct_physics.md section 3.3),
    a straight line over current where F_m is linear. The metering edges P->A (s > 0) and A->T (s < 0) are a
    `SpoolValve` with overlaps x_ov_PA, x_ov_AT, leakage and steady flow forces.

    Transport delay: a chain of n_delay equal first-order lags of time constant T_d/n_delay (n_delay = 0: no
    delay). Its transfer function (1 + s*T_d/n)**-n has the exact mean delay T_d; against the pure delay
    exp(-s*T_d) its phase lag is n*atan(w*T_d/n) instead of w*T_d (for n = 4: 0.5 % short at w*T_d = 0.5, 2 % at
    w*T_d = 1) and its gain (1 + (w*T_d/n)**2)**(-n/2) instead of 1 (0.97 at w*T_d = 0.5, 0.89 at w*T_d = 1), the
    current lag T_i being exact; a step arrives spread over a time of standard
    deviation T_d/sqrt(n) around T_d, without the overshoot or the negative undershoot a Pade approximation
    gives. The current lag and the delay are INFERRED placeholders (dct_physics.md section 3.3, items 1-2).

        i_cmd -> [current] -> [delay_1 .. delay_n] -> [magnet] => spool;  P -[valve: P->A, A->T]- T
        spool <= [feedback: p_A on A_fb] (port A),   spool <= [damper chamber] -(restriction)- T
    """

    port_P = Port(doc="Supply (line pressure)")
    port_A = Port(doc="Control port (to the clutch)")
    port_T = Port(doc="Tank (exhaust)")
    i_cmd = Input(unit="A", doc="Commanded coil current")
    force_table = Option(doc="Magnet force characteristic: rows (current [A], force [N])")
    n_delay = Option(4, doc="Number of first-order lags approximating the transport delay (0: no delay)")
    T_i = Parameter(unit="s", doc="Time constant of the coil current", min=0.0, min_exclusive=True)
    T_d = Parameter(unit="s", doc="Transport delay (mean delay of the lag chain)", min=0.0, min_exclusive=True)
    m = Parameter(unit="kg", doc="Moving mass (spool and armature)", min=0.0, min_exclusive=True)
    d = Parameter(unit="N*s/m", doc="Viscous friction of the spool", default=0.0, min=0.0)
    k = Parameter(unit="N/m", doc="Spool spring stiffness", min=0.0)
    x0 = Parameter(unit="m", doc="Spring preload travel (spring force k*x0 at s = 0)", min=0.0)
    s_min = Parameter(unit="m", doc="Lower end of the spool stroke (A->T fully open)")
    s_max = Parameter(unit="m", doc="Upper end of the spool stroke (P->A fully open)")
    c_stop = Parameter(unit="N/m", doc="Stiffness of the spool end stops", min=0.0)
    d_stop = Parameter(unit="N*s/m", doc="Damping of the spool end stops", min=0.0)
    w = Parameter(unit="m", doc="Area gradient of the metering edges", min=0.0, min_exclusive=True)
    x_ov_PA = Parameter(unit="m", doc="Overlap (> 0) / underlap (< 0) of edge P->A", default=0.0)
    x_ov_AT = Parameter(unit="m", doc="Overlap (> 0) / underlap (< 0) of edge A->T", default=0.0)
    Cd = Parameter(unit="1", doc="Discharge coefficient of the metering edges", min=0.0, min_exclusive=True)
    G_leak = Parameter(unit="m**3/(s*Pa)", doc="Leakage conductance of each metering edge", default=0.0, min=0.0)
    theta = Parameter(unit="rad", doc="Jet angle of the steady flow forces", default=69.0 * math.pi / 180.0)
    dp_small = Parameter(unit="Pa", doc="Regularisation pressure of the edge flows", default=1e3, min=0.0,
                         min_exclusive=True)
    x_smooth = Parameter(unit="m", doc="Rounding of the metering edges (see hydraulic.soft_ramp)", default=1e-6,
                         min=0.0, min_exclusive=True)
    A_fb = Parameter(unit="m**2", doc="Feedback area (control pressure pushes the spool to -s)", min=0.0,
                     min_exclusive=True)
    V_fb = Parameter(unit="m**3", doc="Feedback chamber volume at s = 0 (> A_fb*s_max)", min=0.0,
                     min_exclusive=True)
    A_d = Parameter(unit="m**2", doc="Spool area in the damper chamber", min=0.0, min_exclusive=True)
    V_d = Parameter(unit="m**3", doc="Damper chamber volume at s = 0 (> -A_d*s_min)", min=0.0, min_exclusive=True)
    d_damp = Parameter(unit="m", doc="Diameter of the damping restriction", min=0.0, min_exclusive=True)
    L_damp = Parameter(unit="m", doc="Length of the damping restriction", min=0.0, min_exclusive=True)
    rho = Parameter(unit="kg/m**3", doc="Fluid density", min=0.0, min_exclusive=True)
    beta = Parameter(unit="Pa", doc="Effective bulk modulus", min=0.0, min_exclusive=True)
    mu = Parameter(unit="Pa*s", doc="Dynamic viscosity", min=0.0, min_exclusive=True)

    def setup(self):
        n = self.n_delay
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise ModelError(f"VariableForceSolenoid '{self.name}': n_delay must be an integer >= 0, got {n!r}")
        super().setup()

    def build(self):
        cur = self.add(FirstOrder("current", T=self.T_i))
        self.connect(self.i_cmd, cur.u)
        last = cur
        for k in range(1, self.n_delay + 1):
            lag = self.add(FirstOrder(f"delay_{k}", T=self.T_d / self.n_delay))
            self.connect(last.y, lag.u)
            last = lag
        magnet = self.add(ProportionalSolenoid("magnet", force_table=self.force_table))
        self.connect(last.y, magnet.i)
        spool = self.add(Piston("spool", m=self.m, d=self.d, k=self.k, s_k0=-self.x0, s_min=self.s_min,
                                s_max=self.s_max, c_stop=self.c_stop, d_stop=self.d_stop))
        valve = self.add(SpoolValve("valve", w=self.w, x_ov_PA=self.x_ov_PA, x_ov_AT=self.x_ov_AT, Cd=self.Cd,
                                    rho=self.rho, G_leak=self.G_leak, theta=self.theta, dp_small=self.dp_small,
                                    x_smooth=self.x_smooth))
        fb = self.add(PistonChamber("feedback", direction=-1, A=self.A_fb, V_dead=self.V_fb, beta=self.beta))
        damper = self.add(PistonChamber("damper", direction=1, A=self.A_d, V_dead=self.V_d, beta=self.beta))
        vent = self.add(Restriction("damping_restriction", d=self.d_damp, L=self.L_damp, mu=self.mu))
        self.connect(magnet.flange, spool.flange_a)
        self.connect(spool.flange_b, valve.flange, fb.flange, damper.flange)
        self.connect(self.port_P, valve.port_P)
        self.connect(self.port_A, valve.port_A, fb.port)
        self.connect(damper.port, vent.port_a)
        self.connect(vent.port_b, valve.port_T, self.port_T)


class OnOffSolenoidValve(PartialFluid):
    """On/off solenoid valve with an exact switching delay and a first-order opening.

    The command u is on when u > 0.5. After the command switches on, the valve starts to open t_on later (after
    it switches off, it starts to close t_off later); the opening y in [0, 1] then follows T_v*der(y) = y_target - y
    (dct_physics.md section 3.5: tau_v*dA/dt = A_max*u(t - tau_sw) - A). A command withdrawn within the delay
    cancels the switching. Flows: P->A through area A_max*y, and (three_way=True, a 3/2 valve) A->T through
    A_max*(1 - y); each q = Cd*A*sqrt(2/rho)*reg_sqrt(dp, dp_small) + G_leak*dp. A 2/2 valve (three_way=False)
    has no T port and is normally closed.

    Modes: off -> switching_on (command on) -> on (timer = t_on) -> switching_off (command off) -> off
    (timer = t_off); the delay timer is a state reset to 0 when a delay starts, so the delay ends at an exact
    state event.
    """

    port_P = Port(doc="Pressure (inlet) port")
    port_A = Port(doc="Consumer port")
    port_T = Port(doc="Tank port (three_way=True)", enabled_by="three_way")
    three_way = Option(True, doc="True: 3/2 valve P->A / A->T; False: 2/2 valve P->A")
    u = Input(unit="1", doc="Command: energised when u > 0.5")
    A_max = Parameter(unit="m**2", doc="Flow area when fully open", min=0.0, min_exclusive=True)
    Cd = Parameter(unit="1", doc="Discharge coefficient", min=0.0, min_exclusive=True)
    rho = Parameter(unit="kg/m**3", doc="Fluid density", min=0.0, min_exclusive=True)
    t_on = Parameter(unit="s", doc="Switching delay after the command turns on", min=0.0)
    t_off = Parameter(unit="s", doc="Switching delay after the command turns off", min=0.0)
    T_v = Parameter(unit="s", doc="Time constant of the opening and closing", min=0.0, min_exclusive=True)
    G_leak = Parameter(unit="m**3/(s*Pa)", doc="Leakage conductance of each passage", default=0.0, min=0.0)
    dp_small = Parameter(unit="Pa", doc="Regularisation pressure of the orifice law", default=1e3, min=0.0,
                         min_exclusive=True)
    y = Variable(unit="1", doc="Opening of the passage P->A (0 closed, 1 open)", prefer_state=True)
    timer = Variable(unit="s", doc="Time since the current switching delay started", prefer_state=True,
                     nominal=1e-3)
    q_PA = Variable(unit="m**3/s", doc="Flow P->A", nominal=1e-5)
    q_AT = Variable(unit="m**3/s", doc="Flow A->T (0 for a 2/2 valve)", nominal=1e-5)
    mode = Mode("off", "switching_on", "on", "switching_off", doc="Switching state of the valve")

    def equations(self):
        k = self.Cd * self.A_max * sqrt(2 / self.rho)
        dpa = self.port_P.p - self.port_A.p
        eqs = [*super().equations(),
               Eq(self.q_PA, k * self.y * reg_sqrt(dpa, self.dp_small) + self.G_leak * dpa),
               Eq(self.port_P.q, self.q_PA)]
        if self.three_way:
            dat = self.port_A.p - self.port_T.p
            eqs += [Eq(self.q_AT, k * (1 - self.y) * reg_sqrt(dat, self.dp_small) + self.G_leak * dat),
                    Eq(self.port_T.q, -self.q_AT)]
        else:
            eqs.append(Eq(self.q_AT, 0))
        eqs.append(Eq(self.port_A.q, self.q_AT - self.q_PA))
        return eqs

    def mode_equations(self, mode):
        target = 1 if mode in ("on", "switching_off") else 0
        timing = 1 if mode in ("switching_on", "switching_off") else 0
        return [Eq(self.T_v * der(self.y), target - self.y), Eq(der(self.timer), timing)]

    def transitions(self):
        on, off = self.u - 0.5, 0.5 - self.u
        return [Transition("off", "switching_on", on, reinit={"timer": 0}, name="command on"),
                Transition("switching_on", "off", off, name="command withdrawn"),
                Transition("switching_on", "on", self.timer - self.t_on, name="delay t_on elapsed"),
                Transition("on", "switching_off", off, reinit={"timer": 0}, name="command off"),
                Transition("switching_off", "on", on, name="command restored"),
                Transition("switching_off", "off", self.timer - self.t_off, name="delay t_off elapsed")]

    decides_at_start_only = True        # (decide() below returns None after the start)

    def probes(self):
        return {"u": self.u}

    def decide(self, mode, values, initial):
        if initial:
            return "on" if values["u"] > 0.5 else "off"
        return None


class ClutchPack(Component):
    """Return spring with preload, pack clearance and hardening pack stiffness: F_n from piston travel.

    The body on `flange` (the piston) is pushed back by F_rs + F_pack. The pack contact (delta > 0) is a state
    event; its damping d_pack is clipped as in the MSL ElastoGap (`contact_force`), so the pack never pulls.
    The spring acts over the whole travel; the piston's seat (its lower stop) carries the preload at rest.
    """

    flange = Flange(doc="Piston (position = travel x from the rest position)")
    F_rs0 = Parameter(unit="N", doc="Return spring preload at x = 0", min=0.0)
    k_rs = Parameter(unit="N/m", doc="Return spring stiffness", min=0.0)
    x_gap = Parameter(unit="m", doc="Pack clearance (travel before the plates touch)", min=0.0)
    k1 = Parameter(unit="N/m", doc="Linear pack stiffness", min=0.0, min_exclusive=True)
    k3 = Parameter(unit="N/m**3", doc="Cubic (hardening) pack stiffness", default=0.0, min=0.0)
    d_pack = Parameter(unit="N*s/m", doc="Pack damping (clipped: never exceeds the pack spring force)",
                       default=0.0, min=0.0)
    x = Variable(unit="m", doc="Piston travel (= flange.s)")
    delta = Variable(unit="m", doc="Pack compression max(x - x_gap, 0)")
    F_rs = Variable(unit="N", doc="Return spring force")
    F_el = Variable(unit="N", doc="Elastic part of the pack force")
    f_n = Output(unit="N", doc="Clutch normal force (= pack force, >= 0)")

    def equations(self):
        pen = self.x - self.x_gap
        return [*super().equations(), Eq(self.x, self.flange.s), Eq(self.delta, positive_part(pen)),
                Eq(self.F_rs, self.F_rs0 + self.k_rs * self.x),
                Eq(self.F_el, self.k1 * self.delta + self.k3 * self.delta ** 3),
                Eq(self.f_n, contact_force(pen, der(self.x), self.d_pack, self.F_el)),
                Eq(self.flange.f, self.F_rs + self.f_n)]


__all__ = ["ProportionalSolenoid", "VariableForceSolenoid", "OnOffSolenoidValve", "ClutchPack"]
