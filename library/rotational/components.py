"""Components: inertia, springs and dampers, the fixed support and elasto-backlash (MSL Rotational.Components)."""

from __future__ import annotations

from acausal import Abs, Component, Eq, Parameter, Piecewise, Variable, der
from .interfaces import Flange, PartialCompliant, PartialCompliantWithRelativeStates, PartialTwoFlanges


class Inertia(PartialTwoFlanges):
    """Rigid rotating body: J * a = flange_a.tau + flange_b.tau."""

    J = Parameter(unit="kg*m**2", doc="Moment of inertia", min=0.0, role="inertia")
    phi = Variable(unit="rad", doc="Absolute rotation angle of both flanges", role="angle")
    w = Variable(unit="rad/s", doc="Absolute angular velocity (= der(phi))", role="speed")
    a = Variable(unit="rad/s**2", doc="Absolute angular acceleration (= der(w))")

    def equations(self):
        return [*super().equations(),
                Eq(self.flange_a.phi, self.phi), Eq(self.flange_b.phi, self.phi),
                Eq(self.w, der(self.phi)), Eq(self.a, der(self.w)),
                Eq(self.J * self.a, self.flange_a.tau + self.flange_b.tau)]


class Spring(PartialCompliant):
    """Linear torsional spring: tau = c * (phi_rel - phi_rel0)."""

    c = Parameter(unit="N*m/rad", doc="Spring constant", min=0.0, role="stiffness")
    phi_rel0 = Parameter(unit="rad", doc="Unstretched relative angle", default=0.0)

    def equations(self):
        return [*super().equations(), Eq(self.tau, self.c * (self.phi_rel - self.phi_rel0))]


class Damper(PartialCompliantWithRelativeStates):
    """Linear torsional damper: tau = d * w_rel."""

    d = Parameter(unit="N*m*s/rad", doc="Damping constant", min=0.0, role="damping")
    loss_power = Variable(unit="W", doc="Power dissipated (>= 0)")

    def equations(self):
        return [*super().equations(), Eq(self.tau, self.d * self.w_rel),
                Eq(self.loss_power, self.tau * self.w_rel)]


class SpringDamper(PartialCompliantWithRelativeStates):
    """Linear torsional spring and damper in parallel: tau = c*(phi_rel - phi_rel0) + d*w_rel."""

    c = Parameter(unit="N*m/rad", doc="Spring constant", min=0.0, role="stiffness")
    d = Parameter(unit="N*m*s/rad", doc="Damping constant", min=0.0, role="damping")
    phi_rel0 = Parameter(unit="rad", doc="Unstretched relative angle", default=0.0)
    loss_power = Variable(unit="W", doc="Power dissipated by the damper (>= 0)")

    def equations(self):
        tau_d = self.d * self.w_rel
        return [*super().equations(), Eq(self.tau, self.c * (self.phi_rel - self.phi_rel0) + tau_d),
                Eq(self.loss_power, tau_d * self.w_rel)]


class Fixed(Component):
    """Flange fixed in the housing at angle phi0."""

    flange = Flange(doc="Flange fixed in the housing")
    phi0 = Parameter(unit="rad", doc="Fixed offset angle of the housing", default=0.0)

    def equations(self):
        return [*super().equations(), Eq(self.flange.phi, self.phi0)]

#: Backlash below which ElastoBacklash is a plain spring-damper (MSL b_min; keeps the event count finite)
B_MIN = 1e-10


def _max(x, y):
    """max(x, y) written with Abs: continuous, no event, and symbolically differentiable with respect to
    unrelated unknowns (symengine leaves d/dz Max(x, y) unevaluated)."""
    return (x + y + Abs(x - y)) / 2


def _min(x, y):
    """min(x, y) written with Abs (see `_max`)."""
    return (x + y - Abs(x - y)) / 2


def backlash_contact_pieces(tau_c, tau_d, above: bool):
    """(torque, extra condition) pieces of the MSL ElastoBacklash contact above (D > b/2, tau_c > 0) or below
    (D < -b/2) the gap: tau = max(0, tau_c + min(tau_c, tau_d)) resp. min(0, tau_c + max(tau_c, tau_d)), i.e.
    pushes only, and the damping never larger than the spring torque (continuous: no events)."""
    if above:
        return [(_max(0, tau_c + _min(tau_c, tau_d)), True)]
    return [(_min(0, tau_c + _max(tau_c, tau_d)), True)]


def elasto_backlash_law(D, tau_d, c, b, contact_pieces=backlash_contact_pieces):
    """(tau_c, tau) of the MSL ElastoBacklash law at the angle D from the gap centre, the damping torque tau_d,
    stiffness c and total backlash b: |b| <= B_MIN the plain spring-damper (tau_c = c*D, tau = c*D + tau_d);
    D > b/2 and D < -b/2 (state events) the contact pieces `contact_pieces(tau_c, tau_d, above)` at
    tau_c = c*(D -+ b/2); 0 inside the gap. Shared by ElastoBacklash and the Synchroniser's meshed dog teeth
    (acausal.library.synchroniser). Source: MSL 4.0 Rotational.Components.ElastoBacklash."""
    b_max = b / 2
    plain = Abs(b) <= B_MIN
    # The contact relations D > b_max and D < -b_max share the root D = 0 when b = 0, and two relations
    # switching at one instant make the event iteration chatter. Their values do not matter then (the
    # plain branch comes first), so their guards are multiplied by b (>= 0): identically 0 for b = 0, so
    # they never cross; for b > 0 the same roots D = +-b_max as D > b_max and D < -b_max.
    above, below = b * (D - b_max) > 0, b * (-D - b_max) > 0
    tc_hi, tc_lo = c * (D - b_max), c * (D + b_max)
    # one flat Piecewise (conditions joined with &), so that no branch is a Piecewise itself
    pieces = [(c * D + tau_d, plain)]
    for tc, is_above, cond in ((tc_hi, True, above), (tc_lo, False, below)):
        pieces += [(val, cond if cc is True else cond & cc) for val, cc in contact_pieces(tc, tau_d, is_above)]
    pieces.append((0, True))
    return Piecewise((c * D, plain), (tc_hi, above), (tc_lo, below), (0, True)), Piecewise(*pieces)


class ElastoBacklash(PartialCompliantWithRelativeStates):
    """Spring-damper with a total backlash b: pushes only, never pulls.

    With b_max = b/2, D = phi_rel - phi_rel0 and tau_d = d*w_rel:
        |b| <= 1e-10:  tau = c*D + tau_d                                   (plain spring-damper)
        D > b_max:     tau_c = c*(D - b_max);  tau = max(0, tau_c + min(tau_c, tau_d))
        D < -b_max:    tau_c = c*(D + b_max);  tau = min(0, tau_c + max(tau_c, tau_d))
        otherwise:     tau = 0                                              (inside the gap)
    i.e. zero torque when the contact would pull (tau_c + tau_d of the wrong sign), and damping never larger
    than the spring torque. Events: D crossing +-b_max (state events); the inner sign tests and the min/max
    limit are continuous and make none, as in the MSL.

    Dropped MSL detail: during initialisation the MSL replaces the curve by a strictly increasing one
    (slope c/3 inside +-1.5*b_max), only so that an initial equilibrium through the gap has a unique
    solution. Here initial states are given directly (simulate(x0=...)) and never solved through this
    curve, so the after-initialisation law is used throughout (identical whenever |D| > 1.5*b_max, as in
    the MSL Backlash example).

    loss_power = (tau - tau_c)*w_rel: the damping power plus the elastic energy released without work when
    the no-pulling law opens the contact, so that d/dt(c/2*(|D| - b_max)**2) + loss_power = tau*w_rel.
    Source: MSL 4.0 Rotational.Components.ElastoBacklash (shared/reference/msl/README.md section 2).
    """

    c = Parameter(unit="N*m/rad", doc="Spring constant (> 0)", min=0.0, min_exclusive=True, role="stiffness")
    d = Parameter(unit="N*m*s/rad", doc="Damping constant", min=0.0, role="damping")
    b = Parameter(unit="rad", doc="Total backlash (>= 0)", default=0.0, min=0.0)
    phi_rel0 = Parameter(unit="rad", doc="Unstretched spring angle", default=0.0)
    tau_c = Variable(unit="N*m", doc="Spring torque (0 inside the gap)")
    tau_d = Variable(unit="N*m", doc="Damping torque d*w_rel (before the contact law)")
    loss_power = Variable(unit="W", doc="Power dissipated (= (tau - tau_c)*w_rel >= 0)")

    def _contact_pieces(self, tau_c, tau_d, above: bool):
        """(torque, extra condition) pieces in contact above (D > b_max) or below (D < -b_max) the gap."""
        return backlash_contact_pieces(tau_c, tau_d, above)

    def equations(self):
        tau_c, tau = elasto_backlash_law(self.phi_rel - self.phi_rel0, self.tau_d, self.c, self.b,
                                         self._contact_pieces)
        return [*super().equations(),
                Eq(self.tau_d, self.d * self.w_rel),
                Eq(self.tau_c, tau_c),
                Eq(self.tau, tau),
                Eq(self.loss_power, (self.tau - self.tau_c) * self.w_rel)]


class ElastoBacklash2(ElastoBacklash):
    """ElastoBacklash whose damping is not limited (MSL ElastoBacklash2).

    In contact tau = tau_c + tau_d, or 0 where that would pull. The sign tests tau_c + tau_d <= 0 (above the
    gap) and >= 0 (below) are relations on the state and make state events, as in MSL 4.0
    Rotational.Components.ElastoBacklash2 (README section 2).
    """

    def _contact_pieces(self, tau_c, tau_d, above: bool):
        total = tau_c + tau_d
        if above:
            return [(0, total <= 0), (total, True)]
        return [(0, total >= 0), (total, True)]


__all__ = ['Inertia', 'Spring', 'Damper', 'SpringDamper', 'Fixed', 'B_MIN', 'ElastoBacklash', 'ElastoBacklash2',
           'backlash_contact_pieces', 'elasto_backlash_law']
