"""Gears: ideal, with backlash, lossy (MSL LossyGear) and the ideal planetary set."""

from __future__ import annotations

from acausal import Abs, Component, Composite, Eq, Option, Parameter, Piecewise, Variable, der
from acausal.errors import ParameterError
from acausal.lang.functions import check_table, interp_table
from acausal.lang.modes import Mode, Transition
from .components import ElastoBacklash, _max, _min
from .friction import _ROUNDING, _rest_mode, _sliding_decision
from .interfaces import Flange, PartialTwoFlanges, PartialWithSupport


def _check_ratio(gear, kind):
    """A gear ratio of 0 locks flange_a and leaves flange_b undetermined (singular equations): reject it."""
    r = gear.value("ratio")
    if isinstance(r, float) and r == 0.0:
        raise ParameterError(f"{kind} '{gear.name}': ratio = 0 is not a gear ratio",
                             problems=[f"{gear.name}.ratio = 0 (flange_a.phi = ratio * flange_b.phi)"],
                             hint="give the ratio flange_a.phi / flange_b.phi, e.g. 3.5 (negative reverses)")


class IdealGear(PartialTwoFlanges, PartialWithSupport):
    """Massless, lossless gear: flange_a.phi - phi_support = ratio * (flange_b.phi - phi_support)."""

    ratio = Parameter(unit="1", doc="Transmission ratio (flange_a.phi / flange_b.phi), not 0")

    def setup(self):
        _check_ratio(self, "IdealGear")

    def equations(self):
        ps = self.phi_support()
        eqs = [*super().equations(),
               Eq(self.flange_a.phi - ps, self.ratio * (self.flange_b.phi - ps)),
               Eq(0, self.ratio * self.flange_a.tau + self.flange_b.tau)]
        if self.use_support:
            eqs.append(Eq(self.support.tau, -self.flange_a.tau - self.flange_b.tau))
        return eqs


class BacklashGear(Composite, PartialWithSupport):
    """Ideal gear with an elasto-backlash in the mesh, on the flange_b side.

        flange_a -> [gear: IdealGear(ratio)] -> [backlash: ElastoBacklash(c, d, b)] -> flange_b

    The backlash b, stiffness c and damping d are those of the mesh as seen at flange_b (output angle);
    a mesh stiffness c_a seen at flange_a corresponds to c = c_a * ratio**2. Contact events at
    phi_rel = +-b/2 of `backlash`. STYLE.md (a): a gear with backlash is a composite.
    """

    flange_a = Flange(doc="Input flange (gear side a)")
    flange_b = Flange(doc="Output flange (behind the backlash)")
    ratio = Parameter(unit="1", doc="Transmission ratio (flange_a.phi / gear output angle)")
    c = Parameter(unit="N*m/rad", doc="Mesh stiffness seen at flange_b (> 0)", min=0.0, min_exclusive=True)
    d = Parameter(unit="N*m*s/rad", doc="Mesh damping seen at flange_b", min=0.0)
    b = Parameter(unit="rad", doc="Total backlash seen at flange_b (>= 0)", default=0.0, min=0.0)
    phi_rel0 = Parameter(unit="rad", doc="Unstretched mesh angle", default=0.0)

    #: Class of the mesh contact 'backlash', built with (name, c, d, b, phi_rel0): `ElastoBacklash` or a
    #: subclass of it (a subclass of this gear may name one with more outputs and connect them in its build).
    contact_class = ElastoBacklash

    def build(self):
        gear = self.add(IdealGear("gear", ratio=self.ratio, use_support=self.use_support))
        backlash = self.add(self.contact_class("backlash", c=self.c, d=self.d, b=self.b, phi_rel0=self.phi_rel0))
        self.connect(self.flange_a, gear.flange_a)
        self.connect(gear.flange_b, backlash.flange_a)
        self.connect(backlash.flange_b, self.flange_b)
        if self.use_support:
            self.connect(self.support, gear.support)


class IdealPlanetary(Component):
    """Ideal planetary gear set: (1 + ratio)*carrier.phi = sun.phi + ratio*ring.phi, ratio = z_ring/z_sun.

    Torques: ring.tau = ratio*sun.tau, carrier.tau = -(1 + ratio)*sun.tau (massless and lossless, so the
    power sun.tau*w_sun + carrier.tau*w_carrier + ring.tau*w_ring is 0). Speeds obey the Willis equation
    w_sun + ratio*w_ring = (1 + ratio)*w_carrier. MSL 4.0 Rotational.Components.IdealPlanetary.
    """

    sun = Flange(doc="Sun gear flange")
    carrier = Flange(doc="Planet carrier flange")
    ring = Flange(doc="Ring gear flange")
    ratio = Parameter(unit="1", doc="Number of ring teeth / number of sun teeth (> 0)", min=0.0,
                      min_exclusive=True)

    def equations(self):
        return [*super().equations(),
                Eq((1 + self.ratio) * self.carrier.phi, self.sun.phi + self.ratio * self.ring.phi),
                Eq(self.ring.tau, self.ratio * self.sun.tau),
                Eq(self.carrier.tau, -(1 + self.ratio) * self.sun.tau)]


class LossyGear(PartialTwoFlanges, PartialWithSupport):
    """Gear with mesh efficiency and bearing friction, with stuck/forward/backward modes (MSL LossyGear).

    Kinematics phi_a = ratio*phi_b (relative to the support), torque 0 = flange_b.tau + ratio*(flange_a.tau -
    tau_loss). loss_table rows [|w_a|, eta_mf1, eta_mf2, tau_bf1, tau_bf2] give the mesh efficiency when
    flange_a drives (1) or flange_b drives (2) and the bearing friction torques, read at |w_a| (no events).
    With tau_a = flange_a.tau and tau_bf_a the bearing friction referred to side a:

        stuck:     der(w_a) = 0,              tau_loss = s_a   (s_a is the constraint torque)
        forward:   der(w_a) = s_a - tau_loss, tau_loss = q1 if tau_a - tau_bf_a >= 0 else q2
        backward:  der(w_a) = s_a - tau_loss, tau_loss = q4 if tau_a + tau_bf_a >= 0 else q3
        free:      der(w_a) = s_a,            tau_loss = 0     (ideal table [0, 1, 1, 0, 0])

    with q1 = (1 - eta_mf1)*tau_a + tau_bf1, q2 = (1 - 1/eta_mf2)*tau_a + tau_bf2,
    q3 = (1 - eta_mf1)*tau_a - tau_bf1, q4 = (1 - 1/eta_mf2)*tau_a - tau_bf2. The MSL's driving-side test is
    eta_pos = (tau_eta >= 0), tau_eta = tau_a -+ tau_bf_a when sliding forward/backward. tau_bf_a =
    (tau_bf1 - tau_bf2)/(eta_mf1 - 1/eta_mf2) is where the lines q1, q2 (and q3, q4) cross, and q1 - q2 =
    (1/eta_mf2 - eta_mf1)*(tau_a - tau_bf_a), so that test picks max(q1, q2) forward and min(q3, q4)
    backward: acausal writes the loss so (continuous in tau_a, no relation and no event at the switch; a
    relation there flipped at every step when a gear at rest sat on its switching surface). tau_eta is kept
    as an observed value.

    Unit efficiency (eta_mf1 = eta_mf2 = 1 in every row): q1 = tau_bf1 and q2 = tau_bf2 are parallel lines.
    The MSL then switches at tau_bf_a = tau_bf1/2, which with tau_bf1 != tau_bf2 breaks the max property and
    leaves the mixed system with no solution or two, depending on the inertias around the gear (two coasting
    inertias J0 = 1, J1 = 3 on ratio 1 with [0, 1, 1, 0.5, 2]: q1 gives tau_a = 0.125 < 0.25, q2 gives
    tau_a = 0.5 > 0.25). acausal keeps the sliding loss max(tau_bf1, tau_bf2) forward and
    -max(tau_bf1, tau_bf2) backward, the limit of the MSL's loss for eta -> 1 (no driving-side relation,
    tau_eta held at 1); with tau_bf1 = tau_bf2 this is the MSL's loss. In the stuck and free modes the MSL's tau_eta = tau_a is unused; it is held at 1
    there, so that a gear at rest with no torque does not sit on its switching surface. Transitions: sliding ->
    stuck when w_a crosses 0; stuck -> forward when s_a > tau_lossMax_p, stuck -> backward when
    s_a < tau_lossMin_m (the limits at w = 0). Started at w_a = 0 the gear is stuck and the first event
    iteration decides its direction. Source: MSL 4.0 Rotational.Components.LossyGear, as restated in
    shared/reference/msl/README.md ("LossyGear"); Pelchen, Schweiger, Otter, "Modeling and Simulating the
    Efficiency of Gearboxes and of Planetary Gearboxes", 2nd Modelica Conference 2002.
    """

    ratio = Parameter(unit="1", doc="Transmission ratio (flange_a.phi / flange_b.phi)")
    loss_table = Option(((0.0, 1.0, 1.0, 0.0, 0.0),),
                        doc="Rows [|w_a|, eta_mf1, eta_mf2, tau_bf1, tau_bf2], |w_a| strictly increasing; "
                            "efficiencies in (0, 1], friction torques in N*m")
    mode = Mode("forward", "stuck", "backward", "free", doc="Gear mode: forward/backward sliding, stuck, free")
    phi_a = Variable(unit="rad", doc="Angle of flange_a relative to the support")
    w_a = Variable(unit="rad/s", doc="Angular velocity of flange_a relative to the support (= der(phi_a))")
    a_a = Variable(unit="rad/s**2", doc="Angular acceleration of flange_a relative to the support")
    tau_loss = Variable(unit="N*m", doc="Torque loss referred to flange_a")
    s_a = Variable(unit="1", doc="Path parameter: constraint torque when stuck, shifted acceleration otherwise")
    tau_eta = Variable(unit="N*m", doc="Driving-side test: tau_a -+ tau_bf_a when sliding forward/backward, "
                                       "flange_a drives if >= 0 (held at 1 when stuck or free, where it is unused)")
    loss_power = Variable(unit="W", doc="Power dissipated (= tau_loss * w_a)")

    def setup(self):
        _check_ratio(self, "LossyGear")
        where = f"LossyGear '{self.name}' loss_table"
        tab = check_table(self.loss_table, where, columns=5)
        problems = []
        if tab[0, 0] < 0:
            problems.append(f"first column (|w_a|) starts at {tab[0, 0]:g} < 0")
        for col, nm in ((1, "eta_mf1"), (2, "eta_mf2")):
            bad = [v for v in tab[:, col] if not 0 < v <= 1]
            if bad:
                problems.append(f"{nm} = {bad[0]:g} is outside (0, 1]")
        if problems:
            raise ParameterError(f"{where}: invalid values", problems=problems,
                                 hint="efficiencies must satisfy 0 < eta <= 1, speeds must be >= 0")
        tab[:, 3:] = abs(tab[:, 3:])
        self._tab = tab
        self._ideal = tab.shape[0] == 1 and tuple(tab[0]) == (0.0, 1.0, 1.0, 0.0, 0.0)

    def structure_key(self):
        return (tuple(map(tuple, self._tab.tolist())), self.use_support)

    # table values at speed w (sympy expressions; at w = 0 plain numbers)
    def _table_values(self, w):
        eta1, eta2, bf1, bf2 = (interp_table(self._tab, w, column=k) for k in (1, 2, 3, 4))
        return eta1, eta2, bf1, bf2

    @staticmethod
    def _bf_a(eta1, eta2, bf1, bf2, all_one):
        return bf1 / 2 if all_one else (bf1 - bf2) / (eta1 - 1 / eta2)

    def _all_one(self):
        """Unit mesh efficiency in every row of the table (see the class docstring)."""
        return bool((self._tab[:, 1:3] == 1).all())

    def _losses(self, w):
        eta1, eta2, bf1, bf2 = self._table_values(w)
        tau_a = self.flange_a.tau
        all_one = self._all_one()
        bf_a = self._bf_a(eta1, eta2, bf1, bf2, all_one)
        q1, q2 = (1 - eta1) * tau_a + bf1, (1 - 1 / eta2) * tau_a + bf2
        q3, q4 = (1 - eta1) * tau_a - bf1, (1 - 1 / eta2) * tau_a - bf2
        return q1, q2, q3, q4, bf_a

    def _limits(self):
        """tau_lossMax_p and tau_lossMin_m, the loss limits at w = 0 that decide sticking (no events)."""
        eta1, eta2, bf1, bf2 = (float(self._tab[0, k]) if len(self._tab) == 1 else
                                float(interp_table(self._tab, 0.0, column=k)) for k in (1, 2, 3, 4))
        tau_a = self.flange_a.tau
        all_one = eta1 == 1 and eta2 == 1
        if all_one:
            return max(bf1, bf2), -max(bf1, bf2)          # parallel lines: the larger friction (class docstring)
        l1, l2 = (1 - eta1) * tau_a + bf1, (1 - 1 / eta2) * tau_a + bf2
        l3, l4 = (1 - eta1) * tau_a - bf1, (1 - 1 / eta2) * tau_a - bf2
        # the two lines cross at tau_a = +-bf_a0 and l1 - l2 grows with tau_a: the branch is the max / min
        return _max(l1, l2), _min(l3, l4)

    def equations(self):
        ps = self.phi_support()
        eqs = [*super().equations(),
               Eq(self.phi_a, self.flange_a.phi - ps), Eq(self.phi_a, self.ratio * (self.flange_b.phi - ps)),
               Eq(self.w_a, der(self.phi_a)), Eq(self.a_a, der(self.w_a)),
               Eq(0, self.flange_b.tau + self.ratio * (self.flange_a.tau - self.tau_loss)),
               Eq(self.loss_power, self.tau_loss * self.w_a)]
        if self.use_support:
            eqs.append(Eq(self.support.tau, -self.flange_a.tau - self.flange_b.tau))
        return eqs

    def mode_equations(self, mode):
        a, s_a, loss, eta = self.a_a, self.s_a, self.tau_loss, self.tau_eta
        if mode == "stuck":
            return [Eq(a, 0), Eq(loss, s_a), Eq(eta, 1)]
        if mode == "free":
            return [Eq(a, s_a), Eq(loss, 0), Eq(eta, 1)]
        q1, q2, q3, q4, bf_a = self._losses(Abs(self.w_a))
        tau_a = self.flange_a.tau
        if self._all_one():
            # q1 = tau_bf1, q2 = tau_bf2 (functions of |w_a| only): the larger one, no driving-side test
            if mode == "forward":
                return [Eq(a, s_a - loss), Eq(loss, _max(q1, q2)), Eq(eta, 1)]
            return [Eq(a, s_a - loss), Eq(loss, _min(q3, q4)), Eq(eta, 1)]
        # the MSL's eta_pos = (tau_eta >= 0) picks q1 / q4 when flange_a drives; since q1 - q2 and q3 - q4 are
        # (1/eta_mf2 - eta_mf1)*(tau_a -+ tau_bf_a), that choice is max(q1, q2) / min(q3, q4): written so, the
        # loss is continuous in tau_a with no relation to switch (a gear at rest on the switching surface of
        # eta_pos made the relation flip at every step); tau_eta stays as the MSL's driving-side value
        if mode == "forward":
            return [Eq(a, s_a - loss), Eq(loss, _max(q1, q2)), Eq(eta, tau_a - bf_a)]
        return [Eq(a, s_a - loss), Eq(loss, _min(q3, q4)), Eq(eta, tau_a + bf_a)]

    def transitions(self):
        w, s_a = self.w_a, self.s_a
        lmax, lmin = self._limits()
        return [Transition("forward", "stuck", -w, reinit={"w_a": 0}, name="w falls to 0"),
                Transition("backward", "stuck", w, reinit={"w_a": 0}, name="w rises to 0"),
                Transition("stuck", "forward", s_a - lmax, name="breakaway forward"),
                Transition("stuck", "backward", lmin - s_a, name="breakaway backward")]

    def probes(self):
        lmax, lmin = self._limits()
        return {"w": self.w_a, "a": self.a_a, "s_a": self.s_a, "tau_loss": self.tau_loss, "loss_max": lmax,
                "loss_min": lmin}

    def decide(self, mode, v, initial):
        if self._ideal:
            return "free"
        w, a = v["w"], v["a"]
        if initial or mode == "free":
            return "forward" if w > 0 else "backward" if w < 0 else "stuck"
        if mode == "stuck":
            tol = _ROUNDING * (abs(v["s_a"]) + abs(v["loss_max"]) + abs(v["loss_min"]))   # round-off holds
            if v.fired == "breakaway forward" or v["s_a"] > v["loss_max"] + tol:
                return "forward"
            if v.fired == "breakaway backward" or v["s_a"] < v["loss_min"] - tol:
                return "backward"
            return "stuck"
        return _sliding_decision(mode, v, w, a, _ROUNDING * (abs(v["s_a"]) + abs(v["tau_loss"])))

    def rest_mode(self, mode, v):
        """`stuck` offered at an event when sliding at rest, held by another element (see PartialFriction)."""
        if self._ideal:
            return None
        return _rest_mode(mode, v, _ROUNDING * (abs(v["s_a"]) + abs(v["tau_loss"])))


__all__ = ['IdealGear', 'BacklashGear', 'IdealPlanetary', 'LossyGear']
