"""Friction: the MSL friction state machine, clutch, brake, bearing friction and the one-way clutch."""

from __future__ import annotations

import math

from acausal import Component, Eq, Input, Option, Parameter, Piecewise, Variable, der
from acausal.lang.functions import check_table, interp_table
from acausal.lang.modes import Mode, Transition
from .components import _max
from .interfaces import PartialCompliantWithRelativeStates, PartialTwoFlanges, PartialWithSupport


_FRICTION_MODES = ("forward", "stuck", "backward", "free")

#: MSL integer codes of the modes (Modelica.Mechanics.Rotational: Forward=1, Stuck=0, Backward=-1, Free=2)
MSL_MODE_CODES = {"forward": 1, "stuck": 0, "backward": -1, "free": 2}


class PartialFriction(Component):
    """The friction state machine shared by Clutch, Brake and BearingFriction (MSL PartialFriction).

    Modes forward/stuck/backward/free. With slip speed w, its acceleration a, the friction torque tau0 at w = 0
    and the breakaway torque tau0_max = peak * tau0, one set of equations serves every mode through the
    auxiliary unknown s_a (the MSL "path parameter"):

        stuck:    a = 0,               tau = s_a      (s_a is the constraint torque)
        forward:  a = s_a - tau0_max,  tau = +(sliding torque at w)
        backward: a = s_a + tau0_max,  tau = -(sliding torque at -w)
        free:     a = s_a,             tau = 0

    Transitions: sliding -> stuck when w crosses 0 (w is then set to exactly 0, so a stuck element does not
    creep); stuck -> sliding when |s_a| exceeds tau0_max (the torque then drops to the sliding value at w = 0);
    any -> free when the normal force falls to 0, free -> sliding in the direction of w when it rises again.
    Source: MSL 4.0 Rotational.Interfaces.PartialFriction, as restated in shared/reference/msl/README.md.
    """

    mode = Mode(*_FRICTION_MODES, doc="Friction mode: forward/backward sliding, stuck, or free")
    s_a = Variable(unit="1", doc="Path parameter: constraint torque when stuck, shifted acceleration otherwise")
    tau0 = Variable(unit="N*m", doc="Friction torque at zero slip speed, sliding forward")
    tau0_max = Variable(unit="N*m", doc="Breakaway torque (= peak * tau0)")

    # subclasses define: slip speed `_w()`, its acceleration `_a()`, friction torque symbol `_tau()`,
    # sliding torque law `_sliding(w)` (>= 0 for w >= 0), and `_free_condition()` (normal force)

    def mode_equations(self, mode):
        a, tau, s_a, tmax = self._a(), self._tau(), self.s_a, self.tau0_max
        w = self._w()
        return {"stuck": [Eq(a, 0), Eq(tau, s_a)],
                "forward": [Eq(a, s_a - tmax), Eq(tau, self._sliding(w))],
                "backward": [Eq(a, s_a + tmax), Eq(tau, -self._sliding(-w))],
                "free": [Eq(a, s_a), Eq(tau, 0)]}[mode]

    def transitions(self):
        w, s_a, tmax, fn = self._w(), self.s_a, self.tau0_max, self._normal_force()
        return [Transition("forward", "stuck", -w, reinit={self._w_name(): 0}, name="w falls to 0"),
                Transition("backward", "stuck", w, reinit={self._w_name(): 0}, name="w rises to 0"),
                Transition("stuck", "forward", s_a - tmax, name="breakaway forward"),
                Transition("stuck", "backward", -s_a - tmax, name="breakaway backward"),
                Transition("forward", "free", -fn, name="normal force falls to 0"),
                Transition("backward", "free", -fn, name="normal force falls to 0"),
                Transition("stuck", "free", -fn, name="normal force falls to 0"),
                Transition("free", "forward", fn, name="normal force rises")]

    def probes(self):
        return {"w": self._w(), "a": self._a(), "s_a": self.s_a, "tau0_max": self.tau0_max,
                "fn": self._normal_force(), "fn_scale": self._normal_force_scale()}

    def decide(self, mode, v, initial):
        w = v["w"]
        # a speed within round-off of 0 (e.g. +-5e-15 after a re-initialisation) counts as 0
        engage = "stuck" if abs(w) <= _W_ROUNDING else "forward" if w > 0 else "backward"
        if v.fired == "normal force rises":          # engages now, even if fn is still 0 at the crossing
            return engage
        # An engaged element whose normal force rose from 0 at this time (its guard fired at this or an earlier
        # event instant at this time) and is 0 up to round-off stays engaged, with its capacity of ~0: the
        # normal force rises, it has not fallen. Two clutches whose normal forces rise from exactly 0 at t = 0
        # are engaged one per event instant; the one engaged first went free again (fn = 0) when the other
        # engaged, or when it broke away at its zero capacity, and they chattered (51 events at t = 0). A
        # normal force that falls to 0 (its guard fires) or is 0 at a time event (stepped or ramped to 0)
        # frees it, as the MSL's free = fn <= 0.
        rose = (mode != "free" and not initial and "normal force rises" in getattr(v, "fired_at_t", ())
                and v["fn"] >= -1e-9 * abs(v["fn_scale"]))
        if (v["fn"] <= 0 and not rose) or v.fired == "normal force falls to 0":
            return "free"
        if mode == "free" and not initial and v["fn"] <= 1e-9 * abs(v["fn_scale"]):
            return "free"          # round-off at the instant the normal force reached 0 does not re-engage
        if initial or mode == "free":
            return engage
        if mode == "stuck":
            # a constraint torque at its capacity up to round-off holds (its guard fires if it grows)
            tol = _ROUNDING * (abs(v["s_a"]) + abs(v["tau0_max"]))
            if v.fired == "breakaway forward" or v["s_a"] > v["tau0_max"] + tol:
                return "forward"
            if v.fired == "breakaway backward" or v["s_a"] < -v["tau0_max"] - tol:
                return "backward"
            return "stuck"
        # sliding ends when w crosses 0 (its guard), has the wrong sign beyond round-off (the tolerance of
        # LossyGear and OneWayClutch), or is 0 with the acceleration clearly pointing back (a speed source
        # driving the other way: the element slides the other way, not forward); just after a breakaway w = 0
        # and the acceleration is 0 up to round-off, so the element keeps sliding (MSL startForward). The
        # acceleration test needs a capacity: when the normal force reaches 0 while stuck, the breakaway guard
        # fires at s_a = tau0_max = 0 with a sliding acceleration < 0, and sticking again would undo it forever
        # (an infinite acceleration tolerance switches the test off).
        if mode in ("forward", "backward"):
            held = v["fn"] > 1e-9 * abs(v["fn_scale"])
            a_tol = _ROUNDING * (abs(v["s_a"]) + abs(v["tau0_max"])) if held else math.inf
            return _sliding_decision(mode, v, w, v["a"], a_tol)
        return mode

    def rest_mode(self, mode, v):
        """At an event, an element sliding at zero speed with zero acceleration (held at its torque limit by
        another element on the same body) offers `stuck` to the event loop, which takes it when the stuck
        combination is consistent (docs/modes_and_events.md, "Statically indeterminate stuck elements")."""
        return _rest_mode(mode, v, _ROUNDING * (abs(v["s_a"]) + abs(v["tau0_max"])))

    def _normal_force(self):
        return 1

    def _normal_force_scale(self):
        return 1


class Clutch(PartialCompliantWithRelativeStates, PartialFriction):
    """Dry-friction clutch between two flanges: sliding torque cgeo * fn * mu(w_rel), fn = fn_max * f_normalized.

    Slip speed w = w_rel. Free when fn <= 0. MSL Modelica.Mechanics.Rotational.Components.Clutch.
    """

    mu_pos = Option(((0.0, 0.5),), doc="Table [w_rel, mu] of the friction coefficient for w_rel >= 0")
    peak = Parameter(unit="1", doc="Breakaway torque / sliding torque at w_rel = 0 (>= 1)", default=1.0, min=1.0)
    cgeo = Parameter(unit="m", doc="Geometry constant: radius times number of friction faces", default=1.0,
                     min=0.0)
    fn_max = Parameter(unit="N", doc="Maximum normal force", min=0.0)
    f_normalized = Input(unit="1", doc="Normalised normal force (fn = fn_max * f_normalized)")
    fn = Variable(unit="N", doc="Normal force")
    loss_power = Variable(unit="W", doc="Power dissipated (= tau * w_rel)")

    def setup(self):
        self._mu = check_table(self.mu_pos, f"Clutch '{self.name}' mu_pos")

    def structure_key(self):
        return (tuple(map(tuple, self._mu.tolist())),)

    def equations(self):
        return [*super().equations(), Eq(self.fn, self.fn_max * self.f_normalized),
                Eq(self.tau0, interp_table(self._mu, 0.0) * self.cgeo * self.fn),
                Eq(self.tau0_max, self.peak * self.tau0), Eq(self.loss_power, self.tau * self.w_rel)]

    def _w(self):
        return self.w_rel

    def _w_name(self):
        return "w_rel"

    def _a(self):
        return self.a_rel

    def _tau(self):
        return self.tau

    def _sliding(self, w):
        return self.cgeo * self.fn * interp_table(self._mu, w)

    def _normal_force(self):
        return self.fn

    def _normal_force_scale(self):
        return self.fn_max


class PartialRigidFriction(PartialTwoFlanges, PartialWithSupport, PartialFriction):
    """A rigid shaft through a housing with friction between them (Brake, BearingFriction)."""

    phi = Variable(unit="rad", doc="Angle of the shaft relative to the support")
    w = Variable(unit="rad/s", doc="Angular velocity of the shaft relative to the support")
    a = Variable(unit="rad/s**2", doc="Angular acceleration of the shaft relative to the support")
    tau = Variable(unit="N*m", doc="Friction torque taken out of the shaft (= flange_a.tau + flange_b.tau)")
    loss_power = Variable(unit="W", doc="Power dissipated (= tau * w)")

    def equations(self):
        eqs = [*super().equations(), Eq(self.phi, self.flange_a.phi - self.phi_support()),
               Eq(self.flange_b.phi, self.flange_a.phi), Eq(self.w, der(self.phi)), Eq(self.a, der(self.w)),
               Eq(self.flange_a.tau + self.flange_b.tau, self.tau), Eq(self.loss_power, self.tau * self.w)]
        if self.use_support:
            eqs.append(Eq(self.support.tau, -self.tau))
        return eqs

    def _w(self):
        return self.w

    def _w_name(self):
        return "w"

    def _a(self):
        return self.a

    def _tau(self):
        return self.tau


class Brake(PartialRigidFriction):
    """Brake: friction between a shaft and its housing, sliding torque cgeo * fn * mu(w).

    MSL Modelica.Mechanics.Rotational.Components.Brake."""

    mu_pos = Option(((0.0, 0.5),), doc="Table [w, mu] of the friction coefficient for w >= 0")
    peak = Parameter(unit="1", doc="Breakaway torque / sliding torque at w = 0 (>= 1)", default=1.0, min=1.0)
    cgeo = Parameter(unit="m", doc="Geometry constant: radius times number of friction faces", default=1.0,
                     min=0.0)
    fn_max = Parameter(unit="N", doc="Maximum normal force", min=0.0)
    f_normalized = Input(unit="1", doc="Normalised normal force (fn = fn_max * f_normalized)")
    fn = Variable(unit="N", doc="Normal force")

    def setup(self):
        self._mu = check_table(self.mu_pos, f"Brake '{self.name}' mu_pos")

    def structure_key(self):
        return (tuple(map(tuple, self._mu.tolist())), self.use_support)

    def equations(self):
        return [*super().equations(), Eq(self.fn, self.fn_max * self.f_normalized),
                Eq(self.tau0, interp_table(self._mu, 0.0) * self.cgeo * self.fn),
                Eq(self.tau0_max, self.peak * self.tau0)]

    def _sliding(self, w):
        return self.cgeo * self.fn * interp_table(self._mu, w)

    def _normal_force(self):
        return self.fn

    def _normal_force_scale(self):
        return self.fn_max


class BearingFriction(PartialRigidFriction):
    """Bearing friction: torque tau_pos(w) for w >= 0 (table), never free.

    MSL Modelica.Mechanics.Rotational.Components.BearingFriction."""

    tau_pos = Option(((0.0, 1.0),), doc="Table [w, tau] of the friction torque for w >= 0")
    peak = Parameter(unit="1", doc="Breakaway torque / friction torque at w = 0 (>= 1)", default=1.0, min=1.0)

    def setup(self):
        self._tab = check_table(self.tau_pos, f"BearingFriction '{self.name}' tau_pos")

    def structure_key(self):
        return (tuple(map(tuple, self._tab.tolist())), self.use_support)

    def equations(self):
        return [*super().equations(), Eq(self.tau0, interp_table(self._tab, 0.0)),
                Eq(self.tau0_max, self.peak * self.tau0)]

    def _sliding(self, w):
        return interp_table(self._tab, w)

    def transitions(self):
        return [t for t in super().transitions() if "normal force" not in t.name]

#: Relative size of an acceleration that is zero up to rounding, in decide() (see LossyGear.decide)
_ROUNDING = 1e-9

#: Speed [rad/s] that is zero up to rounding at an event (a re-initialised speed lands within it)
_W_ROUNDING = 1e-10


def _sliding_decision(mode, v, w, a, a_tol):
    """Whether a sliding element (mode forward or backward) sticks at an event: when its own zero-crossing
    guard fired ("w falls to 0" / "w rises to 0"), when w has the wrong sign, or, at w == 0 (up to rounding),
    when the acceleration clearly points back. Just after a breakaway w = 0 and the acceleration is 0 up to
    rounding (the guard was located at its root), which keeps the start (as the MSL startForward does)."""
    zero = abs(w) <= _W_ROUNDING
    if mode == "forward":
        stick = v.fired == "w falls to 0" or (w < 0 and not zero) or (zero and a < -a_tol)
    else:
        stick = v.fired == "w rises to 0" or (w > 0 and not zero) or (zero and a > a_tol)
    return "stuck" if stick else mode


def _rest_mode(mode, v, a_tol):
    """`stuck` for a sliding element at rest (w and its acceleration zero up to rounding), else None."""
    if mode in ("forward", "backward") and abs(v["w"]) <= _W_ROUNDING and abs(v["a"]) <= a_tol:
        return "stuck"
    return None


class OneWayClutch(PartialCompliantWithRelativeStates):
    """Freewheel in parallel with a friction clutch: locks whenever w_rel would become negative.

    stuck:   a_rel = 0,           tau = s_a  (carries any torque in the locking direction, tau < 0)
    forward: a_rel = s_a - tau0,  tau = cgeo*fn*mu(w_rel)  (0 when the clutch is open, f_normalized <= 0)

    fn = fn_max*max(f_normalized, 0); tau0 = mu(0)*cgeo*fn. Transitions: forward -> stuck when w_rel crosses 0
    (w_rel set to 0); stuck -> forward when s_a exceeds tau0_max = peak2*tau0 (peak2 = max(peak, 1 + 1e-4)), or
    eps0*mu(0)*cgeo*fn_max with eps0 = 1e-4 when the clutch is open, i.e. when the torque tries to overrun
    the freewheel. Source: MSL 4.0 Rotational.Components.OneWayClutch (shared/reference/msl/README.md).
    """

    mu_pos = Option(((0.0, 0.5),), doc="Table [w_rel, mu] of the friction coefficient for w_rel >= 0")
    peak = Parameter(unit="1", doc="Breakaway torque / sliding torque at w_rel = 0 (>= 1)", default=1.0,
                     min=1.0)
    cgeo = Parameter(unit="m", doc="Geometry constant: radius times number of friction faces", default=1.0,
                     min=0.0)
    fn_max = Parameter(unit="N", doc="Maximum normal force", min=0.0)
    w_small = Parameter(unit="rad/s", doc="Relative speed above which a stuck freewheel is released at an "
                                          "event (after a speed jump)", default=1e10, min=0.0)
    f_normalized = Input(unit="1", doc="Normalised normal force of the clutch (fn = fn_max * f_normalized)")
    mode = Mode("forward", "stuck", doc="Freewheel mode: forward (overrunning or slipping) or stuck (locked)")
    fn = Variable(unit="N", doc="Normal force (0 when f_normalized <= 0)")
    s_a = Variable(unit="1", doc="Path parameter: constraint torque when stuck, shifted acceleration otherwise")
    tau0 = Variable(unit="N*m", doc="Friction torque at w_rel = 0")
    tau0_max = Variable(unit="N*m", doc="Breakaway torque of the locked freewheel")
    loss_power = Variable(unit="W", doc="Power dissipated (= tau * w_rel; 0 when stuck)")

    EPS0 = 1e-4

    def setup(self):
        self._mu = check_table(self.mu_pos, f"OneWayClutch '{self.name}' mu_pos")

    def structure_key(self):
        return (tuple(map(tuple, self._mu.tolist())),)

    def equations(self):
        u = self.f_normalized
        mu0 = interp_table(self._mu, 0.0)
        peak2 = _max(self.peak, 1 + self.EPS0)
        return [*super().equations(),
                Eq(self.fn, self.fn_max * _max(u, 0)),
                Eq(self.tau0, mu0 * self.cgeo * self.fn),
                Eq(self.tau0_max, Piecewise((self.EPS0 * mu0 * self.cgeo * self.fn_max, u <= 0),
                                            (peak2 * self.tau0, True))),
                Eq(self.loss_power, self.tau * self.w_rel)]

    def mode_equations(self, mode):
        if mode == "stuck":
            return [Eq(self.a_rel, 0), Eq(self.tau, self.s_a)]
        return [Eq(self.a_rel, self.s_a - self.tau0),
                Eq(self.tau, self.cgeo * self.fn * interp_table(self._mu, self.w_rel))]

    def transitions(self):
        return [Transition("forward", "stuck", -self.w_rel, reinit={"w_rel": 0}, name="w falls to 0"),
                Transition("stuck", "forward", self.s_a - self.tau0_max, name="breakaway forward")]

    def probes(self):
        return {"w": self.w_rel, "a": self.a_rel, "s_a": self.s_a, "tau0": self.tau0, "tau0_max": self.tau0_max,
                "w_small": self.w_small}

    def decide(self, mode, v, initial):
        w, a = v["w"], v["a"]
        if initial:
            return "forward" if w > 0 else "stuck"
        if mode == "stuck":
            if v.fired == "breakaway forward" or v["s_a"] > v["tau0_max"] or w > v["w_small"]:
                return "forward"
            return "stuck"
        return _sliding_decision(mode, v, w, a, _ROUNDING * (abs(v["s_a"]) + abs(v["tau0"])))


__all__ = ['MSL_MODE_CODES', 'PartialFriction', 'Clutch', 'PartialRigidFriction', 'Brake', 'BearingFriction', 'OneWayClutch']
