"""Cone synchroniser of a manual/dual-clutch transmission: sleeve, blocker ring, cone clutch, dog teeth.

    shift fork --> sleeve (m_sleeve, detent)  ==chamfers==>  blocker ring (J_ring) ==cone==> gear cone
       hub  (splined to its shaft, turns with the sleeve)          gear (cone + dog teeth)  --> gear flange

One component, one compiled system: the engagement phases are the modes of `phase` and every mode has the
same number of equations (fixed incidence, the MSL friction formulation), so a simulation moves through

    first_free_fly --(s = s_ring)--> synchronising --(w_rel = 0)--> unblocking --(ring chamfer passed)-->
    second_free_fly --(s = s_dog)--> indexing --(dog chamfer passed)--> meshing --(s = s_end)--> engaged
    synchronising --(tau_index > tau_cone)--> clash --(s = s_dog)--> tooth_clash      (a design that does not block)
    synchronising --(axial load < 0)--> first_free_fly                                 (pulled back while blocked)
    engaged --(sleeve pulled off its stop)--> disengaging --(s = s_dog)--> neutral --(s = s_ring)--> synchronising

Equations (dct_physics.md sections 4.2-4.3, INFERRED from Socin & Walters SAE 680008 and Lovas et al. 2006;
the forms T = mu F R / sin(alpha) and the strut detent are FOUND in the MapleSim cone clutch and the
Modelica_TDL Synchronizer3 documentation). Slip speed w_rel = gear.w - hub.w, sleeve travel s (towards the
gear), axial force F_a = sleeve.f (positive pushes the sleeve towards the gear), axial reaction F_ax of
whatever the sleeve presses on, slip direction sigma = sign(w_rel) when the cone is loaded:

    sleeve (always)    m_sleeve * der(v) = F_a - F_det(s) - d_sleeve * v - F_ax
    detent (always)    F_det = F_detent * (s/s_detent) * exp((1 - (s/s_detent)**2)/2)   (peak F_detent at s_detent;
                       a smooth, conservative stand-in for the Modelica_TDL Self_Lock law: potential
                       E_det = F_detent * s_detent * exp(1/2) * (1 - exp(-(s/s_detent)**2/2)), no events)
    cone torque        tau_cone  = n_cones * mu_cone_eff * F_ax * r_cone / sin(alpha_cone)
    index torque       tau_index = F_ax * r_chamfer * (1 - mu_chamfer tan(beta)) / (mu_chamfer + tan(beta))
    synchronising      der(v) = 0 (blocked), gear gets -sigma * tau_cone, ring on its index stop (turns with hub)
    unblocking         cone stuck; r_chamfer * d(phi_rel) = -sigma * tan(beta_chamfer) * ds; the chamfer turns
                       ring + gear back with torque sigma * tau_index (index torque on the chamfer load F_ax)
    clash              tau_index > tau_cone while slipping: the sleeve slides through the ring chamfer with the
                       same kinematics while the cone keeps slipping; J_ring * tan(beta) * der(v) / r_chamfer =
                       tau_index - tau_cone; the flag `clash` becomes 1 and stays 1
    indexing           compliant dog-chamfer contact (the "second bump"): penetration
                       delta = (s - s_dog) + dog_side * r_dog * (phi_rel - phi_rel at contact) / tan(beta_dog),
                       F_ax = max(0, c_dog * max(delta, 0) + d_dog * der(delta)), gear turned by
                       -dog_side * F_ax * r_dog * (1 - mu_dog tan(beta_dog)) / (mu_dog + tan(beta_dog));
                       it ends when the gear has turned out of the tooth's way, by (1 - dog_offset) * w_dog
                       at r_dog (a condition on the rotation, so the contact's compliance cannot let the
                       sleeve through without turning the gear)
    meshing / engaged  teeth in mesh, at D = phi_rel - phi_lock from the gap centre (phi_lock = phi_rel at
    / disengaging      meshing): b_teeth = 0 a spring-damper, tau_teeth = c_teeth * D + d_teeth * w_rel;
                       b_teeth > 0 the MSL ElastoBacklash law (`acausal.library.rotational.elasto_backlash_law`,
                       MSL 4.0 Rotational.Components.ElastoBacklash): zero torque in the gap |D| <= b_teeth/2,
                       in contact tau_c = c_teeth * (D -+ b_teeth/2), tau_teeth = max(0, tau_c + min(tau_c,
                       d_teeth w_rel)) (D > b/2; mirrored below): pushes only, the damping never larger than
                       the spring torque; the contacts D = +-b_teeth/2 are state events (relation crossings,
                       not phases: res.events does not list them); engaged = sleeve on its end stop
                       (der(v) = 0); disengaging = sliding back, teeth in mesh

The relative tooth position at the dog-chamfer contact is the parameter pair `dog_offset` (0: tip on tip, 1:
tooth enters the gap without touching) and `dog_side` (+1/-1: which chamfer face), so the alignment study
can vary it (Lovas et al. explain the spread of the second-bump force this way, FOUND, dct_physics.md 4.3).
With the option dog_alignment="angle" (thesis chapter 6: the alignment follows the gear's rotation) the pair
is instead computed at the contact from the relative angle: psi = psi_0 + phi_rel wrapped to one tooth pitch
2 pi/n_dog (psi = 0: tip on tip), dog_offset = min(|psi| r_dog / w_dog, 1), dog_side = -sign(psi) (the chamfer
turns the gear away from the tip), held in the discretes dog_offset_c, dog_side_c. INFERRED geometry: the
chamfer faces of both tooth rows meet for |psi| < w_dog/r_dog, outside that the tooth enters the gap.

Modelling assumptions (documented, INFERRED): the blocker ring's inertia is taken relative to the hub (exact
for a hub turning at constant speed, the usual case: the hub is tied to the vehicle); the ring rests on its
index stop in first_free_fly, synchronising and tooth_clash, is stuck to the gear cone from unblocking on;
the cone axial load equals the chamfer reaction F_ax (the detent struts' pre-synchronisation load is left
out); impacts are plastic: the sleeve stops on the ring chamfers, on the dog teeth (clash) and on its end
stop, and the kinetic energy lost there is added to the discrete `E_impact`, so the energy balance closes:
actuator work + hub/gear work = change of kinetic and potential energy + integral of loss_power + E_impact
(E_impact books the synchroniser's own sleeve mass: a mass rigidly attached outside, such as a fork, stops at
the same impacts and its kinetic energy is not booked; put it into m_sleeve instead).
The meshed teeth store c_teeth/2 * teeth_deflection**2, teeth_deflection = (|D| - b_teeth/2) sign(D) beyond
the gap (D itself for b_teeth = 0); their loss_power is (tau_teeth - c_teeth * teeth_deflection) * w_rel: the
damping power plus the elastic energy the no-pulling law releases when a contact opens (as ElastoBacklash).
Not modelled: the oil film (hydrodynamic) stage of the cone and a reverse path out of the
unblocking/second_free_fly/indexing phases (pulling back there keeps the phase).

Every default value is a PLACEHOLDER (not the thesis' Tables 4.1-4.4, which are MISSING), sourced in its
docstring: Modelica_TDL Synchronizer3 (repo wubonian/Modelica_TDL, TDL_v1/Transmission/Synchronizer, FOUND,
dct_physics.md 4.3), MathWorks Simscape DCT (repo mathworks/Simscape-Dual-Clutch, DCT_Model_PARAM.m, FOUND,
4.3) or INFERRED (dct_physics.md 4.4 ranges). The same numbers are the record
acausal.models.params.synchroniser.SynchroniserGeometry (a test keeps the two equal).
"""

from __future__ import annotations

import math

import numpy as np
import sympy

from acausal import (Abs, Component, Discrete, Eq, Option, Parameter, RotationalFlange,
                     TranslationalFlange, Variable, atan2, cos, der, exp, pre, sign, sin, tan)
from acausal.errors import ParameterError
from acausal.lang.functions import check_table, interp_table
from acausal.lang.modes import Mode, Transition
from acausal.library.rotational.components import elasto_backlash_law

#: The engagement phases, in the order of a normal engagement, then the failure and reverse paths
PHASES = ("first_free_fly", "synchronising", "unblocking", "second_free_fly", "indexing", "meshing", "engaged",
          "clash", "tooth_clash", "disengaging", "neutral")
#: Phases in which the blocker ring is stuck to the gear cone (its inertia moves with the gear)
_RING_WITH_GEAR = ("unblocking", "second_free_fly", "indexing", "meshing", "engaged", "disengaging")
#: Phases in which the dog teeth are in mesh
_MESHED = ("meshing", "engaged", "disengaging")
#: Phases in which the sleeve does not touch anything axially (F_ax = 0)
_FREE = ("first_free_fly", "second_free_fly", "meshing", "disengaging", "neutral")
#: Phases in which the sleeve is stopped axially (der(v) = 0)
_BLOCKED = ("synchronising", "tooth_clash", "engaged")


def _pos(x):
    """max(x, 0) written with Abs: continuous, no event."""
    return (x + Abs(x)) / 2


def _clip(x, lo, hi):
    """min(max(x, lo), hi) for lo <= hi, written with Abs (continuous, no event)."""
    m = (x + lo + Abs(x - lo)) / 2
    return (m + hi - Abs(m - hi)) / 2


def chamfer_factor(mu, beta):
    """Index torque per unit axial force and radius, (1 - mu tan(beta)) / (mu + tan(beta)) (dct_physics 4.2)."""
    symbolic = any(isinstance(x, sympy.Basic) for x in (mu, beta))
    tb = tan(beta) if symbolic else np.tan(beta)
    return (1 - mu * tb) / (mu + tb)


class Synchroniser(Component):
    """Cone synchroniser with blocker ring and dog teeth; phases as modes.

    Ports: ``hub`` (rotational flange of the hub, splined to its shaft), ``gear`` (rotational flange of the
    gear's cone and dog teeth), ``sleeve`` (translational flange where the shift fork pushes; a positive
    force moves the sleeve towards the gear). Observables: tau_cone, tau_index, tau_teeth, w_rel, s, v,
    F_ax, loss_power, the flag clash, E_impact; the phase over time is ``res.modes[<name>]`` (labels) or
    ``res[<name>.phase]`` (index into PHASES), and every change of phase is a row of ``res.events``. Equations and assumptions: see the module docstring.
    """

    hub = RotationalFlange(doc="Hub flange (splined to its shaft; the sleeve turns with it)")
    gear = RotationalFlange(doc="Gear flange (the gear's friction cone and dog teeth)")
    sleeve = TranslationalFlange(doc="Sleeve flange (shift fork); positive force pushes towards the gear")

    # -- friction and geometry of the cone (PLACEHOLDERS: Modelica_TDL Synchronizer3 defaults, D4) ---------
    mu_cone = Parameter(unit="1", default=0.3, min=0.0, min_exclusive=True,
                        doc="Cone friction coefficient at the reference slip and temperature (PLACEHOLDER 0.3: "
                            "Modelica_TDL Synchronizer3, FOUND, dct_physics.md 4.3; brass/oil 0.08-0.12, 4.4)")
    r_cone = Parameter(unit="m", default=0.022, min=0.0, min_exclusive=True,
                       doc="Mean cone radius (PLACEHOLDER 22 mm: Modelica_TDL, FOUND, dct_physics.md 4.3)")
    alpha_cone = Parameter(unit="rad", default=math.radians(4.4381), min=0.0, max=math.pi / 2,
                           min_exclusive=True, max_exclusive=True,
                           doc="Cone half-angle (PLACEHOLDER 4.4381 deg: Modelica_TDL, FOUND, dct_physics.md 4.3)")
    n_cones = Parameter(unit="1", default=1.0, min=1.0,
                        doc="Number of friction cones in series (multi-cone; PLACEHOLDER 1: single cone)")
    T_oil = Parameter(unit="K", default=353.15, min=0.0, min_exclusive=True,
                      doc="Oil temperature at which the temperature table is read (PLACEHOLDER 80 degC, INFERRED)")
    mu_cone_slip = Option(((0.0, 1.0),), doc="Table [|w_rel| rad/s, factor] on mu_cone over the slip speed "
                                             "(default: constant 1)")
    mu_cone_temperature = Option(((353.15, 1.0),), doc="Table [T K, factor] on mu_cone over the oil "
                                                       "temperature T_oil (default: constant 1)")

    # -- blocker-ring chamfers (PLACEHOLDERS: Modelica_TDL tooth pitch radius and angle, D5) ----------------
    mu_chamfer = Parameter(unit="1", default=0.1, min=0.0,
                           doc="Chamfer friction coefficient (PLACEHOLDER 0.1: D5 / INFERRED range 0.08-0.15, "
                               "dct_physics.md 4.4)")
    r_chamfer = Parameter(unit="m", default=0.028, min=0.0, min_exclusive=True,
                          doc="Pitch radius of the ring chamfers (PLACEHOLDER 28 mm: Modelica_TDL, FOUND, 4.3)")
    beta_chamfer = Parameter(unit="rad", default=math.radians(56.0), min=0.0, max=math.pi / 2,
                             min_exclusive=True, max_exclusive=True,
                             doc="Ring chamfer angle, from the shaft axis (PLACEHOLDER 56 deg: Modelica_TDL "
                                 "tooth angle, FOUND, 4.3)")
    w_chamfer = Parameter(unit="m", default=1.0e-3, min=0.0, min_exclusive=True,
                          doc="Circumferential width of the ring chamfer face swept while unblocking "
                              "(PLACEHOLDER 1 mm, INFERRED: about a sixth of the 6.5 mm tooth pitch of 27 "
                              "teeth on 28 mm)")
    s_ring = Parameter(unit="m", default=3.0e-3, min=0.0, min_exclusive=True,
                       doc="Sleeve travel from neutral to the ring chamfer contact (PLACEHOLDER 3 mm: "
                           "Modelica_TDL ring gap, FOUND, 4.3)")
    J_ring = Parameter(unit="kg*m**2", default=5.0e-4, min=0.0,
                       doc="Blocker-ring inertia (PLACEHOLDER 5e-4: Modelica_TDL, FOUND, 4.3)")

    # -- dog teeth -------------------------------------------------------------------------------------
    mu_dog = Parameter(unit="1", default=0.1, min=0.0,
                       doc="Dog-tooth chamfer friction (PLACEHOLDER 0.1, INFERRED as mu_chamfer)")
    r_dog = Parameter(unit="m", default=0.028, min=0.0, min_exclusive=True,
                      doc="Pitch radius of the dog teeth (PLACEHOLDER 28 mm: Modelica_TDL, FOUND, 4.3)")
    beta_dog = Parameter(unit="rad", default=math.radians(56.0), min=0.0, max=math.pi / 2,
                         min_exclusive=True, max_exclusive=True,
                         doc="Dog-tooth chamfer angle, from the axis (PLACEHOLDER 56 deg: Modelica_TDL, FOUND)")
    w_dog = Parameter(unit="m", default=1.0e-3, min=0.0, min_exclusive=True,
                      doc="Circumferential width of a dog chamfer face (PLACEHOLDER 1 mm, INFERRED as w_chamfer)")
    s_dog = Parameter(unit="m", default=6.12e-3, min=0.0, min_exclusive=True,
                      doc="Sleeve travel to the dog-chamfer contact (PLACEHOLDER 6.12 mm: Modelica_TDL idle-"
                          "wheel gap, FOUND, 4.3)")
    s_end = Parameter(unit="m", default=10.4e-3, min=0.0, min_exclusive=True,
                      doc="Sleeve travel to its end stop (PLACEHOLDER 10.4 mm: Modelica_TDL end-stop gap, FOUND)")
    dog_offset = Parameter(unit="1", default=0.5, min=0.0, max=1.0,
                           doc="Relative tooth position at the dog contact: 0 tip on tip, 1 no contact "
                               "(PLACEHOLDER 0.5: mid-face)")
    dog_side = Parameter(unit="1", default=1.0, min=-1.0, max=1.0,
                         doc="Which dog chamfer face is met: +1 or -1 (PLACEHOLDER +1)")
    c_dog = Parameter(unit="N/m", default=1.0e8, min=0.0, min_exclusive=True,
                      doc="Axial stiffness of the dog-chamfer contact (PLACEHOLDER 1e8: Modelica_TDL gear dog "
                          "contact, FOUND, 4.3)")
    d_dog = Parameter(unit="N*s/m", default=1.0e3, min=0.0,
                      doc="Damping of the dog-chamfer contact (PLACEHOLDER 1e3: Modelica_TDL gear dog, FOUND)")
    c_teeth = Parameter(unit="N*m/rad", default=1.0e6, min=0.0, min_exclusive=True,
                        doc="Torsional stiffness of the meshed dog teeth (PLACEHOLDER 1e6, INFERRED: softer "
                            "than Modelica_TDL's 1e9 so the solver does not need microsecond steps)")
    d_teeth = Parameter(unit="N*m*s/rad", default=50.0, min=0.0,
                        doc="Torsional damping of the meshed dog teeth (PLACEHOLDER 50, INFERRED)")
    b_teeth = Parameter(unit="rad", default=0.0, min=0.0,
                        doc="Total circumferential backlash of the meshed dog teeth, an elasto-backlash "
                            "(PLACEHOLDER 0: no backlash, a spring-damper; Modelica_TDL uses a 7 deg rotational "
                            "range, FOUND, 4.3)")

    # -- sleeve and detent ------------------------------------------------------------------------------
    m_sleeve = Parameter(unit="kg", default=0.05, min=0.0, min_exclusive=True,
                         doc="Sleeve mass (PLACEHOLDER 0.05 kg: Modelica_TDL, FOUND, 4.3)")
    d_sleeve = Parameter(unit="N*s/m", default=100.0, min=0.0,
                         doc="Viscous damping of the sleeve and linkage (PLACEHOLDER 100: MathWorks DCT "
                             "shift-linkage damping, FOUND, 4.3)")
    F_detent = Parameter(unit="N", default=66.0, min=0.0,
                         doc="Peak detent (strut) force (PLACEHOLDER 66 N: Modelica_TDL Self_Lock "
                             "c = 3.3e4 N/m at l2/2 = 2 mm, FOUND, 4.2)")
    s_detent = Parameter(unit="m", default=1.0e-3, min=0.0, min_exclusive=True,
                         doc="Travel of the detent force peak (PLACEHOLDER 1 mm, INFERRED: inside Modelica_TDL's "
                             "0.5-2 mm detent band, FOUND, 4.2; the smooth law falls to 5 % of the peak at 3 mm)")

    dog_alignment = Option("parameter", doc="'parameter': the dog contact's alignment is dog_offset/dog_side; "
                                            "'angle': computed at the contact from psi_0 + phi_rel (chapter 6)")
    psi_0 = Parameter(unit="rad", default=0.0, doc="dog_alignment='angle': tooth position at phi_rel = 0, "
                                                   "from tip on tip (PLACEHOLDER 0)")
    n_dog = Parameter(unit="1", default=27.0, min=1.0, doc="dog_alignment='angle': number of dog teeth "
                                                           "(PLACEHOLDER 27, INFERRED as w_chamfer)")

    phase = Mode(*PHASES, start="first_free_fly", doc="Engagement phase of the synchroniser")

    s = Variable(unit="m", doc="Sleeve travel from neutral (towards the gear)")
    v = Variable(unit="m/s", doc="Sleeve velocity (= der(s))")
    a = Variable(unit="m/s**2", doc="Sleeve acceleration (= der(v))")
    F_a = Variable(unit="N", doc="Actuation force on the sleeve (= sleeve.f)")
    F_det = Variable(unit="N", doc="Detent force resisting the sleeve")
    F_ax = Variable(unit="N", doc="Axial reaction on the sleeve (ring chamfers, dog chamfers, end stop)")
    sp = Variable(unit="1", doc="Path parameter of the sleeve: der(v) where the sleeve is free, F_ax where blocked")
    phi_rel = Variable(unit="rad", doc="Gear angle minus hub angle", prefer_state=True)
    w_rel = Variable(unit="rad/s", doc="Slip speed, gear minus hub (= der(phi_rel))", prefer_state=True)
    a_rel = Variable(unit="rad/s**2", doc="Relative acceleration (= der(w_rel))")
    w_ring = Variable(unit="rad/s", doc="Blocker-ring speed relative to the hub")
    a_ring = Variable(unit="rad/s**2", doc="Blocker-ring acceleration relative to the hub")
    mu_eff = Variable(unit="1", doc="Cone friction coefficient at the present slip speed and oil temperature")
    F_cone = Variable(unit="N", doc="Axial load on the cone")
    tau_cone = Variable(unit="N*m", doc="Cone friction torque (its sliding capacity; transmitted while slipping)")
    tau_index = Variable(unit="N*m", doc="Index torque of the chamfer in contact (ring or dog teeth)")
    tau_teeth = Variable(unit="N*m", doc="Torque carried by the meshed dog teeth (gear to hub)")
    delta_dog = Variable(unit="m", doc="Penetration of the dog-chamfer contact (indexing)")
    teeth_deflection = Variable(unit="rad", doc="Deflection of the meshed teeth beyond the backlash, "
                                                "(|D| - b_teeth/2) sign(D) in contact, 0 in the gap")
    loss_power = Variable(unit="W", doc="Power dissipated (cone slip, chamfer friction, dampers)")
    sigma = Discrete(unit="1", doc="Slip direction sign(w_rel) when the cone was loaded", start=1.0)
    phi_contact = Discrete(unit="rad", doc="phi_rel at the dog-chamfer contact", start=0.0)
    phi_lock = Discrete(unit="rad", doc="phi_rel when the dog teeth went into mesh", start=0.0)
    clash = Discrete(unit="1", doc="1 once the ring failed to block (the sleeve went through with slip)",
                     start=0.0)
    E_impact = Discrete(unit="J", doc="Energy lost in plastic impacts and released contacts so far", start=0.0)
    dog_offset_c = Discrete(unit="1", doc="dog_alignment='angle': dog_offset at the last dog contact", start=0.5)
    dog_side_c = Discrete(unit="1", doc="dog_alignment='angle': dog_side at the last dog contact", start=1.0)

    def setup(self):
        where = f"Synchroniser '{self.name}'"
        if self.dog_alignment not in ("parameter", "angle"):
            raise ParameterError(f"{where}: dog_alignment = {self.dog_alignment!r} is not 'parameter' or 'angle'",
                                 hint="dog_alignment='angle' computes the dog contact's alignment from psi_0 + phi_rel")
        self._slip = check_table(self.mu_cone_slip, f"{where} mu_cone_slip")
        self._temp = check_table(self.mu_cone_temperature, f"{where} mu_cone_temperature")
        if np.any(self._slip[:, 1] <= 0) or np.any(self._temp[:, 1] <= 0):
            raise ParameterError(f"{where}: the friction factor tables must be positive",
                                 hint="each row is [abscissa, factor > 0]")
        val = {k: self.value(k) for k in self.declarations(Parameter)}
        if not all(isinstance(x, float) for x in val.values()):
            return                      # expressions: checked only by their bounds at run time
        problems = []
        ring_clear = val["s_ring"] + val["w_chamfer"] / math.tan(val["beta_chamfer"])
        dog_clear = val["s_dog"] + val["w_dog"] / math.tan(val["beta_dog"])
        if ring_clear >= val["s_dog"]:
            problems.append(f"{self.name}.s_dog = {val['s_dog']:g} m must exceed the travel at which the ring "
                            f"chamfer is passed, s_ring + w_chamfer/tan(beta_chamfer) = {ring_clear:g} m")
        if dog_clear >= val["s_end"]:
            problems.append(f"{self.name}.s_end = {val['s_end']:g} m must exceed the travel at which the dog "
                            f"chamfer is passed, s_dog + w_dog/tan(beta_dog) = {dog_clear:g} m")
        if val["dog_side"] not in (-1.0, 1.0):
            problems.append(f"{self.name}.dog_side = {val['dog_side']:g} must be +1 or -1")
        if val["mu_chamfer"] * math.tan(val["beta_chamfer"]) >= 1:
            problems.append(f"{self.name}.mu_chamfer = {val['mu_chamfer']:g}: mu_chamfer*tan(beta_chamfer) >= 1 "
                            "means the chamfer is self-locking (no index torque)")
        if val["mu_dog"] * math.tan(val["beta_dog"]) >= 1:
            problems.append(f"{self.name}.mu_dog = {val['mu_dog']:g}: mu_dog*tan(beta_dog) >= 1 means the dog "
                            "chamfer is self-locking")
        if problems:
            raise ParameterError(f"{where} has an impossible geometry", problems=problems,
                                 hint="travels must grow: s_ring < ring chamfer passed < s_dog < dog chamfer "
                                      "passed < s_end")

    def structure_key(self):
        return (tuple(map(tuple, self._slip.tolist())), tuple(map(tuple, self._temp.tolist())), self.dog_alignment)

    def _side(self):
        return self.dog_side if self.dog_alignment == "parameter" else self.dog_side_c

    def _offset(self):
        return self.dog_offset if self.dog_alignment == "parameter" else self.dog_offset_c

    def dog_psi(self):
        """psi_0 + phi_rel wrapped to (-pitch/2, pitch/2], pitch = 2 pi / n_dog (0: tip on tip)."""
        x = self.n_dog * (self.psi_0 + self.phi_rel)
        return atan2(sin(x), cos(x)) / self.n_dog

    # -- lever arms and helpers -------------------------------------------------------------------------
    def _cone_lever(self):
        """tau_cone / F_cone: n_cones * mu_eff * r_cone / sin(alpha_cone)."""
        return self.n_cones * self.mu_eff * self.r_cone / sin(self.alpha_cone)

    def _ring_lever(self):
        """tau_index / F_ax on the ring chamfers."""
        return self.r_chamfer * chamfer_factor(self.mu_chamfer, self.beta_chamfer)

    def _dog_lever(self):
        return self.r_dog * chamfer_factor(self.mu_dog, self.beta_dog)

    def teeth_angle(self):
        """D [rad]: the meshed teeth's angle from the centre of their backlash gap, phi_rel - phi_lock (a
        subclass started in mesh adds its start offset)."""
        return self.phi_rel - self.phi_lock

    def _teeth_deflection(self):
        """D beyond the backlash +-b_teeth/2, the deflection tau_c / c_teeth of the contact (a dead zone written
        with Abs: no events)."""
        x, h = self.teeth_angle(), self.b_teeth / 2
        return x - _clip(x, -h, h)

    def _teeth_torque(self):
        """tau_teeth of the meshed phases: the MSL ElastoBacklash law at D (the plain spring-damper
        c_teeth * D + d_teeth * w_rel for b_teeth = 0)."""
        return elasto_backlash_law(self.teeth_angle(), self.d_teeth * self.w_rel, self.c_teeth, self.b_teeth)[1]

    def _chamfer_loss(self, mu, beta):
        """Friction power per (F_ax * v) on a chamfer slid down at the chamfer kinematics."""
        return mu * (1 + tan(beta) ** 2) / (mu + tan(beta))

    def equations(self):
        s_rel = self.s / self.s_detent
        slip = self.sigma * self.w_rel
        return [*super().equations(),
                Eq(self.sleeve.s, self.s), Eq(self.v, der(self.s)), Eq(self.a, der(self.v)),
                Eq(self.F_a, self.sleeve.f),
                Eq(self.F_det, self.F_detent * s_rel * exp((1 - s_rel ** 2) / 2)),
                Eq(self.m_sleeve * self.a, self.F_a - self.F_det - self.d_sleeve * self.v - self.F_ax),
                Eq(self.phi_rel, self.gear.phi - self.hub.phi), Eq(self.w_rel, der(self.phi_rel)),
                Eq(self.a_rel, der(self.w_rel)),
                Eq(self.hub.tau + self.gear.tau, self.J_ring * self.a_ring),
                Eq(self.mu_eff, self.mu_cone * interp_table(self._slip, Abs(slip))
                   * interp_table(self._temp, self.T_oil)),
                Eq(self.tau_cone, self._cone_lever() * self.F_cone),
                Eq(self.teeth_deflection, self._teeth_deflection()),
                Eq(self.delta_dog, (self.s - self.s_dog)
                   + self._side() * self.r_dog * (self.phi_rel - self.phi_contact) / tan(self.beta_dog))]

    def mode_equations(self, mode):
        sig, tb, tbd = self.sigma, tan(self.beta_chamfer), tan(self.beta_dog)
        F_ax, a, v = self.F_ax, self.a, self.v
        damp = self.d_sleeve * v ** 2
        ring_speed_clash = -sig * tb * v / self.r_chamfer          # ring turned back by the sleeve
        teeth = self._teeth_torque()
        if mode in _FREE:
            axial = [Eq(F_ax, 0), Eq(self.sp, a)]
        elif mode in _BLOCKED:
            axial = [Eq(a, 0), Eq(F_ax, self.sp)]
        elif mode == "unblocking":
            axial = [Eq(self.r_chamfer * self.a_rel, -sig * tb * a), Eq(F_ax, self.sp)]
        elif mode == "clash":
            axial = [Eq(self.J_ring * tb * a, self.r_chamfer * F_ax * (self._ring_lever() - self._cone_lever())),
                     Eq(self.sp, a)]
        else:                                                        # indexing: compliant dog-chamfer contact
            ddot = v + self._side() * self.r_dog * self.w_rel / tbd
            axial = [Eq(F_ax, _pos(self.c_dog * _pos(self.delta_dog) + self.d_dog * ddot)), Eq(self.sp, a)]
        # torque law (on the gear or the hub flange), ring motion, cone load, index torque, teeth, losses
        if mode in ("synchronising", "clash"):
            law = Eq(self.gear.tau, sig * self.tau_cone)
        elif mode == "unblocking":
            law = Eq(self.hub.tau, -sig * self.tau_index)
        elif mode == "indexing":
            law = Eq(self.hub.tau, -self._side() * self.tau_index)
        elif mode in _MESHED:
            law = Eq(self.hub.tau, -self.tau_teeth)
        else:
            law = Eq(self.gear.tau, 0)
        if mode in _RING_WITH_GEAR:
            ring = [Eq(self.w_ring, self.w_rel), Eq(self.a_ring, self.a_rel)]
        elif mode == "clash":
            ring = [Eq(self.w_ring, ring_speed_clash), Eq(self.a_ring, -sig * tb * a / self.r_chamfer)]
        else:
            ring = [Eq(self.w_ring, 0), Eq(self.a_ring, 0)]
        cone = Eq(self.F_cone, F_ax if mode in ("synchronising", "unblocking", "clash") else 0)
        if mode in ("synchronising", "unblocking", "clash"):
            index = Eq(self.tau_index, self._ring_lever() * F_ax)
        elif mode == "indexing":
            index = Eq(self.tau_index, self._dog_lever() * F_ax)
        else:
            index = Eq(self.tau_index, 0)
        tooth = Eq(self.tau_teeth, teeth if mode in _MESHED else 0)
        if mode == "synchronising":
            loss = self.tau_cone * sig * self.w_rel
        elif mode == "unblocking":
            loss = F_ax * v * self._chamfer_loss(self.mu_chamfer, self.beta_chamfer)
        elif mode == "clash":
            loss = (self.tau_cone * (sig * self.w_rel + tb * v / self.r_chamfer)
                    + F_ax * v * self._chamfer_loss(self.mu_chamfer, self.beta_chamfer))
        elif mode == "indexing":
            ddot = v + self._side() * self.r_dog * self.w_rel / tbd
            loss = (F_ax * v + self._side() * self.tau_index * self.w_rel
                    - self.c_dog * _pos(self.delta_dog) * ddot)
        elif mode in _MESHED:            # damping + the energy released by the no-pulling law (ElastoBacklash)
            loss = (self.tau_teeth - self.c_teeth * self.teeth_deflection) * self.w_rel
        else:
            loss = 0
        return [*axial, law, *ring, cone, index, tooth, Eq(self.loss_power, loss + damp)]

    def transitions(self):
        half_mv2 = self.m_sleeve * pre(self.v) ** 2 / 2
        ring_clear = self.s_ring + self.w_chamfer / tan(self.beta_chamfer)
        # the sleeve tooth is in front of the gap once the chamfer has turned the gear out of its way
        gear_turned = -self._side() * self.r_dog * (self.phi_rel - self.phi_contact)
        dog_clear = gear_turned - (1 - self._offset()) * self.w_dog
        dog_contact = {"phi_contact": self.phi_rel}
        if self.dog_alignment == "angle":
            # no contact (offset 1): the guard is positive at once, the teeth go straight into mesh
            dog_clear = dog_clear + self.w_dog * _pos(self.dog_offset_c - 0.999) / 0.001     # no relation
            psi = self.dog_psi()
            dog_contact.update(dog_offset_c=_clip(Abs(psi) * self.r_dog / self.w_dog, 0, 1),
                               dog_side_c=-sign(psi + 1e-12))     # exactly -1 or 1 (psi + 1e-12 != 0)
        stop = {"v": 0, "E_impact": pre(self.E_impact) + half_mv2}
        contact = {"v": 0, "sigma": sign(pre(self.w_rel)), "E_impact": pre(self.E_impact) + half_mv2}
        ring_ke = self.J_ring * (tan(self.beta_chamfer) * pre(self.v) / self.r_chamfer) ** 2 / 2
        spring = self.c_teeth * pre(self.teeth_deflection) ** 2 / 2
        return [
            Transition("first_free_fly", "synchronising", self.s - self.s_ring, reinit=contact,
                       name="sleeve meets ring chamfers"),
            Transition("neutral", "synchronising", self.s - self.s_ring, reinit=contact,
                       name="sleeve meets ring chamfers"),
            Transition("synchronising", "clash", self.tau_index - self.tau_cone, reinit={"clash": 1},
                       name="index torque exceeds cone torque"),
            Transition("synchronising", "unblocking", -self.sigma * self.w_rel, reinit={"w_rel": 0},
                       name="speeds synchronised"),
            Transition("synchronising", "first_free_fly", -self.F_ax, name="sleeve pulled back"),
            Transition("unblocking", "second_free_fly", self.s - ring_clear, name="ring chamfer passed"),
            Transition("clash", "tooth_clash", self.s - self.s_dog,
                       reinit={"v": 0, "E_impact": pre(self.E_impact) + half_mv2 + ring_ke},
                       name="sleeve hits dog teeth with slip"),
            Transition("second_free_fly", "indexing", self.s - self.s_dog, reinit=dog_contact,
                       name="sleeve meets dog chamfers"),
            Transition("indexing", "meshing", dog_clear,
                       reinit={"phi_lock": self.phi_rel,
                               "E_impact": pre(self.E_impact) + self.c_dog * _pos(pre(self.delta_dog)) ** 2 / 2},
                       name="dog chamfer passed"),
            Transition("meshing", "engaged", self.s - self.s_end, reinit=stop, name="sleeve on end stop"),
            Transition("engaged", "disengaging", -self.F_ax, name="sleeve pulled off end stop"),
            Transition("disengaging", "neutral", self.s_dog - self.s,
                       reinit={"E_impact": pre(self.E_impact) + spring + self.J_ring * pre(self.w_rel) ** 2 / 2},
                       name="dog teeth out of mesh"),
        ]

    def probes(self):
        return {"v": self.v, "ring_gap": self.s - self.s_ring, "sigma": self.sigma}

    def decide(self, mode, values, initial):
        """The declared transitions, except: a sleeve moving back over the ring (neutral, after a
        disengagement) does not meet the ring chamfers, only a forward-moving sleeve does; and a sleeve that
        meets the ring without any slip (sigma = 0: nothing drags the ring onto its index stop) is not
        blocked and goes straight on (second_free_fly)."""
        if mode == "neutral" and values["ring_gap"] >= 0 and values["v"] <= 0:
            return "neutral"
        if mode == "synchronising" and values["sigma"] == 0:
            return "second_free_fly"
        return None


def cone_torque(F, *, mu_cone, r_cone, alpha_cone, n_cones=1):
    """Cone torque n * mu * F * r / sin(alpha) [N*m] (dct_physics.md 4.2; D4, D6)."""
    return n_cones * mu_cone * F * r_cone / math.sin(alpha_cone)


def index_torque(F, *, mu_chamfer, r_chamfer, beta_chamfer):
    """Index torque F * r * (1 - mu tan(beta)) / (mu + tan(beta)) [N*m] (dct_physics.md 4.2; D5, D6)."""
    return F * r_chamfer * chamfer_factor(mu_chamfer, beta_chamfer)


def mean_cone_radius(r_outer, r_inner):
    """Mean friction radius of a cone band under uniform pressure, (2/3)(ro**3 - ri**3)/(ro**2 - ri**2) [m];
    r_cone = mean_cone_radius(...) gives tau_cone / (mu F) = R_m / sin(alpha), the MapleSim cone clutch
    geometry constant (do**3 - di**3) / (3 sin(alpha) (do**2 - di**2)) (dct_physics.md D15, FOUND form)."""
    if not r_outer > r_inner > 0:
        raise ParameterError(f"mean_cone_radius: need r_outer > r_inner > 0, got {r_outer!r}, {r_inner!r}")
    return 2 * (r_outer ** 3 - r_inner ** 3) / (3 * (r_outer ** 2 - r_inner ** 2))


def blocks(*, mu_cone, r_cone, alpha_cone, mu_chamfer, r_chamfer, beta_chamfer, n_cones=1) -> bool:
    """The blocking condition tau_cone >= tau_index (independent of the force, dct_physics.md 4.2)."""
    return (cone_torque(1.0, mu_cone=mu_cone, r_cone=r_cone, alpha_cone=alpha_cone, n_cones=n_cones)
            >= index_torque(1.0, mu_chamfer=mu_chamfer, r_chamfer=r_chamfer, beta_chamfer=beta_chamfer))


__all__ = ["Synchroniser", "PHASES", "chamfer_factor", "cone_torque", "index_torque", "mean_cone_radius", "blocks"]
