"""MSL Magnetic.FluxTubes.Examples.SolenoidActuator.ComparisonPullInStroke, its SimpleSolenoid half.

    source (12 V step at t = 0) --[R = 10 Ohm]--[coil N = 957]-- source, ground
    coil.port_p -> (working gap || pole leakage) -> pole -> pole bottom -> yoke side -> yoke bottom
               -> (parasitic radial gap || leakage 1 || leakage 2) -[magnetic ground]- armature iron -> coil.port_n
    armature (mass, stoppers at x_min and x_max) == load mass;  both force tubes act on the armature

A 12 V step pulls the armature (x = working air gap) from x_max = 5 mm to the lower stopper at 0.25 mm, where it
bounces on the stiff (c = 1e11, n = 2) ElastoGap stopper and comes to rest. Iron parts are nonlinear (steel
9SMnPb28). Rebuilt from shared/reference/msl/README.md section 3.13 (MSL 4.0.0): the names follow the MSL
model where the README gives them (simpleSolenoid.coil.Phi, simpleSolenoid.armature.stopper_xMax.v_rel); the
armature position x is `simpleSolenoid.armature.mass.s`.
"""

from __future__ import annotations

import math

import acausal as ac
from acausal import Composite, Parameter, Pin, TranslationalFlange
from acausal.library.electrical import Ground, Resistor, VoltageSource
from acausal.library.magnetic import (STEEL_9SMnPb28, AxialAirGap, ElectroMagneticConverter,
                                      HollowCylinderAxialFlux, HollowCylinderRadialFlux, LeakageAroundPoles,
                                      MagneticGround, QuarterCylinder, QuarterHollowCylinder)
from acausal.library.translational import ElastoGap, Fixed, Mass

#: MSL experiment: stop time 0.05 s; the reference was made with tolerance 1e-8 and output interval 1e-5 s.
RUN = dict(t_end=0.05, method="BDF", rtol=1e-8, atol=1e-12, max_step=2e-5,
           x0={"simpleSolenoid.armature.mass.s": 5e-3, "simpleSolenoid.armature.mass.v": 0.0,
               "simpleSolenoid.coil.Phi": 0.0},
           plot=[["simpleSolenoid.armature.mass.s"], ["simpleSolenoid.coil.Phi"], ["simpleSolenoid.coil.i"],
                 ["simpleSolenoid.armature.stopper_xMax.v_rel"]])

RHO_STEEL = 7853.0                          # kg/m**3 (README)
R_ARMATURE, L_ARMATURE = 5e-3, 0.026        # m: armature radius and length (mass 0.0160361 kg)


class ArmatureAndStopper(Composite):
    """Armature mass between two ElastoGap stoppers (MSL FluxTubes.Examples.Utilities.TranslatoryArmatureAndStopper).

    stopper_xMin (flange_a fixed at x_min, flange_b on the armature) pushes for x < x_min; stopper_xMax
    (flange_a on the armature, flange_b fixed at x_max) pushes back for x > x_max, so its v_rel = -v.
    """

    flange_a = TranslationalFlange(doc="Armature flange towards the magnetic forces")
    flange_b = TranslationalFlange(doc="Armature flange towards the load")
    m = Parameter(unit="kg", doc="Armature mass", min=0.0, min_exclusive=True)
    x_min = Parameter(unit="m", doc="Position of the lower stopper", min=0.0)
    x_max = Parameter(unit="m", doc="Position of the upper stopper", min=0.0)
    c = Parameter(unit="N/m**n", doc="Stopper stiffness", min=0.0)
    d = Parameter(unit="N*s/m", doc="Stopper damping", min=0.0)
    n = Parameter(unit="1", doc="Exponent of the stopper spring law", min=1.0)

    def build(self):
        mass = self.add(Mass("mass", m=self.m))
        lo = self.add(ElastoGap("stopper_xMin", c=self.c, d=self.d, n=self.n))
        hi = self.add(ElastoGap("stopper_xMax", c=self.c, d=self.d, n=self.n))
        fix_lo = self.add(Fixed("limit_xMin", s0=self.x_min))
        fix_hi = self.add(Fixed("limit_xMax", s0=self.x_max))
        self.connect(self.flange_a, mass.flange_a, hi.flange_a)
        self.connect(mass.flange_b, self.flange_b, lo.flange_b)
        self.connect(fix_lo.flange, lo.flange_a)
        self.connect(hi.flange_b, fix_hi.flange)


class SimpleSolenoid(Composite):
    """Lifting magnet with a single magnetic loop, nonlinear iron and two position-dependent flux tubes.

    Geometry and material: shared/reference/msl/README.md section 3.13 (MSL 4.0 SolenoidActuator.Components.
    SimpleSolenoid). The passive flux tubes are oriented so that each carries the flux -coil.Phi.
    """

    p = Pin(doc="Positive coil terminal")
    n = Pin(doc="Negative coil terminal")
    flange = TranslationalFlange(doc="Armature, to the load")
    R = Parameter(unit="Ohm", doc="Coil resistance", default=10.0, min=0.0)
    N = Parameter(unit="1", doc="Number of turns", default=957.0, min=0.0, min_exclusive=True)
    x_min = Parameter(unit="m", doc="Lower armature stop", default=0.25e-3, min=0.0)
    x_max = Parameter(unit="m", doc="Upper armature stop", default=5e-3, min=0.0)

    def build(self):
        mm = 1e-3
        iron = dict(material=STEEL_9SMnPb28)
        res = self.add(Resistor("r", R=self.R))
        coil = self.add(ElectroMagneticConverter("coil", N=self.N))
        g_work = self.add(AxialAirGap("g_mAirWork", r_o=R_ARMATURE))
        g_leak = self.add(LeakageAroundPoles("g_mLeakWork", w=2 * math.pi * (5 + 1.5) * mm, r=3 * mm))
        pole = self.add(HollowCylinderAxialFlux("g_mFePole", l=6.5 * mm, r_o=5 * mm, **iron))
        pole_bottom = self.add(HollowCylinderRadialFlux("g_mFePoleBot", l=3.5 * mm, r_i=5 * mm, r_o=13.5 * mm,
                                                        **iron))
        yoke_side = self.add(HollowCylinderAxialFlux("g_mFeYokeSide", l=31.5 * mm, r_i=13.5 * mm, r_o=15 * mm,
                                                     **iron))
        yoke_bottom = self.add(HollowCylinderRadialFlux("g_mFeYokeBot", l=3.5 * mm, r_i=5.65 * mm, r_o=13.5 * mm,
                                                        **iron))
        g_par = self.add(HollowCylinderRadialFlux("g_mAirPar", l=3.5 * mm, r_i=5 * mm, r_o=5.65 * mm))
        leak1 = self.add(QuarterCylinder("g_mLeak1", l=2 * math.pi * 5.325 * mm))
        leak2 = self.add(QuarterHollowCylinder("g_mLeak2", l=2 * math.pi * 5 * mm, ratio=8.0))
        arm_fe = self.add(HollowCylinderAxialFlux("g_mFeArm", l=22.375 * mm, r_o=5 * mm, **iron))
        ground = self.add(MagneticGround("ground"))
        m_arm = RHO_STEEL * L_ARMATURE * math.pi * R_ARMATURE ** 2
        arm = self.add(ArmatureAndStopper("armature", m=m_arm, x_min=self.x_min, x_max=self.x_max, c=1e11,
                                          d=400.0, n=2.0))
        self.connect(self.p, res.p)
        self.connect(res.n, coil.p)
        self.connect(coil.n, self.n)
        self.connect(coil.port_p, g_work.port_p, g_leak.port_p)
        self.connect(g_work.port_n, g_leak.port_n, pole.port_p)
        self.connect(pole.port_n, pole_bottom.port_p)
        self.connect(pole_bottom.port_n, yoke_side.port_p)
        self.connect(yoke_side.port_n, yoke_bottom.port_p)
        self.connect(yoke_bottom.port_n, g_par.port_p, leak1.port_p, leak2.port_p)
        self.connect(g_par.port_n, leak1.port_n, leak2.port_n, arm_fe.port_p, ground.port)
        self.connect(arm_fe.port_n, coil.port_n)
        self.connect(g_work.flange, g_leak.flange, arm.flange_a)
        self.connect(arm.flange_b, self.flange)


def model(*, V: float = 12.0, m_load: float = 0.01) -> ac.Model:
    """The SimpleSolenoid pulling a load mass m_load after a voltage step V at t = 0."""
    m = ac.Model("ComparisonPullInStroke")
    src = m.add(VoltageSource("stepVoltage", v_ref=V))
    ground = m.add(Ground("ground"))
    sol = m.add(SimpleSolenoid("simpleSolenoid"))
    load = m.add(Mass("load", m=m_load))
    m.connect(src.p, sol.p)
    m.connect(sol.n, src.n, ground.p)
    m.connect(sol.flange, load.flange_a)
    return m


__all__ = ["RUN", "model", "SimpleSolenoid", "ArmatureAndStopper"]
